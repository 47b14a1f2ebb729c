"""Structured metamodels: a coefficient as a sum of networks, each times one of its inputs,
plus (for the longitudinal coefficients) a base network.

A lateral coefficient of the vortex lattice is odd in the antisymmetric variables (sideslip, roll
and yaw rate, aileron, rudder): it vanishes in symmetric flight and is close to linear in them,

    C(s, x) = sum_k D_k(s) x_k,   D_k = dC/dx_k at x = 0,

with s the symmetric variables (the design, Mach, alpha, flap, elevator). The stability and
control derivatives D_k are what the dutch roll, roll and spiral modes depend on. A network fitted
to C over all of Table 1 spends its accuracy on the large rudder and sideslip effects and gets the
small slopes near neutral directional stability wrong by 10-20 % of their spread; one network per
derivative, trained on the lattice's own derivatives at x = 0 (physics.aero, central differences
in the runs), fits them to R >= 0.9998 (the note of issue 10 measures both).

CL and Cm are close to linear in elevator and pitch rate (outputs.LINEAR_LONGITUDINAL_INPUTS),

    C(s, x) = C0(s) + sum_k D_k(s) x_k,   C0 = C at x = 0,

with s the other inputs (design, Mach, alpha, flap): the base term C0 is a network of s trained
on the lattice's value at x = 0 (the runs', outputs.VALUES_AT_ZERO), each D_k on the lattice's
slope there. Trim elevator and pitch damping then come from networks of their own rather than
from a value network that also spends its accuracy on the large elevator effect.

A `StructuredModel` answers as a `Model` does (input_names, predict, predict_torch, save), so
the dynamic model and the registry take it unchanged. It is stored as a folder: structure.json
(the terms, checksummed) and one ordinary Model folder per term (its own weights.npz and
metadata.json, checksummed as every Model).
"""

from __future__ import annotations

import hashlib
import json
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vehicle_assets.design_space import METAMODEL_INPUTS
from vehicle_assets.metamodels.model import (
    CHECKSUM_KEY,
    Model,
    ModelIntegrityError,
    input_matrix,
)
from vehicle_assets.metamodels.outputs import SLOPES_AT_ZERO, VALUES_AT_ZERO

STRUCTURE_FILE = "structure.json"
STRUCTURE_FORMAT = "vehicle_assets.metamodels.StructuredModel"

STRUCTURED_OUTPUTS: tuple[str, ...] = tuple(SLOPES_AT_ZERO)
"""The outputs a structured metamodel can represent: the lateral ones (zero in symmetric flight)
and CL, Cm (a base term plus their elevator and pitch-rate terms)."""
BASE = "1"
"""The multiplier of the base term (C0): the constant 1, stored as such in structure.json."""
BASE_TARGETS: tuple[str, ...] = ("at_zero", "residual")
"""What the base term learns: the lattice's value at x = 0 (`at_zero`), or the value less the
slope terms at the case (`residual`: C - sum_k D_k x_k, which folds the coefficient's
nonlinearity in x into C0 on average)."""


def term_name(output: str, multiplier: str) -> str:
    """The name of the term of `output` that `multiplier` multiplies: its derivative's name, or
    `<output>_0` for the base term."""
    return f"{output}_0" if multiplier == BASE else f"d{output}_d{multiplier}"


def symmetric_inputs(output: str, inputs: Sequence[str] | None = None) -> list[str]:
    """The inputs of each term's network: the output's inputs (default METAMODEL_INPUTS[output])
    less its multipliers (the antisymmetric ones for a lateral output)."""
    names = METAMODEL_INPUTS[output] if inputs is None else inputs
    return [n for n in names if n not in SLOPES_AT_ZERO[output]]


def multipliers(output: str, inputs: Sequence[str] | None = None) -> list[str]:
    """The inputs of `output` (default METAMODEL_INPUTS[output]) that multiply a term, in their
    order: one term each (the antisymmetric ones for a lateral output; elevator and q_hat for
    CL and Cm)."""
    names = METAMODEL_INPUTS[output] if inputs is None else inputs
    return [n for n in names if n in SLOPES_AT_ZERO[output]]


def has_base(output: str) -> bool:
    """Whether `output`'s structured metamodel has a base term (it does not vanish at x = 0)."""
    return output in VALUES_AT_ZERO


@dataclass
class StructuredModel:
    """C = sum over terms of term_model(other inputs) * multiplier, with named inputs; a term
    whose multiplier is BASE is added as it is (the base term C0)."""

    output_name: str
    input_names: list[str]
    terms: dict[str, Model]
    term_multipliers: dict[str, str]
    metadata: dict

    def __post_init__(self) -> None:
        self.input_names = [str(n) for n in self.input_names]
        if set(self.terms) != set(self.term_multipliers):
            raise ValueError(
                f"terms {sorted(self.terms)} and multipliers {sorted(self.term_multipliers)} "
                "must name the same terms"
            )
        for name, model in self.terms.items():
            unknown = [*model.input_names]
            if self.term_multipliers[name] != BASE:
                unknown.append(self.term_multipliers[name])
            unknown = [n for n in unknown if n not in self.input_names]
            if unknown:
                raise ValueError(f"term {name} needs inputs {unknown} outside {self.input_names}")
        self._columns = {
            name: [self.input_names.index(n) for n in model.input_names]
            for name, model in self.terms.items()
        }
        self._multiplier = {
            name: None if m == BASE else self.input_names.index(m)
            for name, m in self.term_multipliers.items()
        }

    def __repr__(self) -> str:
        return f"StructuredModel({self.output_name!r}, terms={list(self.terms)})"

    def _matrix(self, frame: Any) -> np.ndarray:
        return input_matrix(frame, self.input_names, self.output_name)

    def predict(self, frame: pd.DataFrame | Mapping | np.ndarray) -> np.ndarray:
        """Predictions (n,) for the named input columns of `frame` (or an (n, k) array)."""
        X = self._matrix(frame)
        total = np.zeros(len(X))
        for name, model in self.terms.items():
            term = model.network.predict(X[:, self._columns[name]])
            column = self._multiplier[name]
            total += term if column is None else term * X[:, column]
        return total

    __call__ = predict

    def predict_torch(self, x: Any) -> Any:
        """Differentiable prediction (...,) for x (..., k) in input_names order, physical units."""
        total = None
        for name, model in self.terms.items():
            term = model.network.predict_torch(x[..., self._columns[name]])
            column = self._multiplier[name]
            term = term if column is None else term * x[..., column]
            total = term if total is None else total + term
        return total

    def term_values(self, frame: pd.DataFrame | Mapping | np.ndarray) -> dict[str, np.ndarray]:
        """Each term's network output (n,: its derivative, or C0 for the base term) at the
        inputs of `frame`."""
        X = self._matrix(frame)
        return {
            name: model.network.predict(X[:, self._columns[name]])
            for name, model in self.terms.items()
        }

    def _definition(self) -> dict:
        return {
            "format": STRUCTURE_FORMAT,
            "output_name": self.output_name,
            "input_names": self.input_names,
            "terms": {name: self.term_multipliers[name] for name in self.terms},
        }

    def save(self, directory: str | Path) -> Path:
        """structure.json (terms, multipliers, metadata; the definition checksummed) and one
        Model folder per term under `directory`."""
        path = Path(directory)
        path.mkdir(parents=True, exist_ok=True)
        for name, model in self.terms.items():
            model.save(path / name)
        definition = self._definition()
        document = {
            **definition,
            "metadata": json.loads(json.dumps(self.metadata, default=float, allow_nan=True)),
            CHECKSUM_KEY: _checksum(definition),
        }
        (path / STRUCTURE_FILE).write_text(json.dumps(document, indent=2, allow_nan=True))
        return path

    @classmethod
    def load_directory(cls, directory: str | Path) -> StructuredModel:
        """Read a model written by save; ModelIntegrityError names the file at fault (each term
        is checked as Model.load_directory checks a model)."""
        path = Path(directory)
        structure_file = path / STRUCTURE_FILE
        try:
            document = json.loads(structure_file.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise ModelIntegrityError(f"{structure_file}: unreadable ({error})") from error
        if not isinstance(document, dict) or document.get("format") != STRUCTURE_FORMAT:
            raise ModelIntegrityError(f"{structure_file} is not a {STRUCTURE_FORMAT} file")
        definition = {k: document.get(k) for k in ("format", "output_name", "input_names", "terms")}
        if document.get(CHECKSUM_KEY) != _checksum(definition):
            raise ModelIntegrityError(
                f"{structure_file}: the terms, inputs or output do not match their checksum "
                "(changed since the model was saved)"
            )
        terms = {name: Model.load_directory(path / name) for name in definition["terms"]}
        try:
            return cls(
                definition["output_name"],
                definition["input_names"],
                terms,
                dict(definition["terms"]),
                document.get("metadata", {}),
            )
        except ValueError as error:
            raise ModelIntegrityError(f"{structure_file}: {error}") from error


def _checksum(definition: Mapping[str, Any]) -> str:
    text = json.dumps(definition, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def load_any(directory: str | Path) -> Model | StructuredModel:
    """The model stored in `directory`: a StructuredModel where it (or exactly one folder below
    it, as in a downloaded MLflow model) holds structure.json, else a Model
    (Model.load_directory's rules)."""
    path = Path(directory)
    if (path / STRUCTURE_FILE).is_file():
        return StructuredModel.load_directory(path)
    found = sorted(path.rglob(STRUCTURE_FILE)) if path.is_dir() else []
    if len(found) == 1:
        return StructuredModel.load_directory(found[0].parent)
    if len(found) > 1:
        raise ModelIntegrityError(f"{path}: {len(found)} {STRUCTURE_FILE} files below it, not one")
    return Model.load_directory(path)


def assemble(
    output: str,
    term_models: Mapping[str, Model],
    metadata: Mapping[str, Any] | None = None,
    inputs: Sequence[str] | None = None,
) -> StructuredModel:
    """The structured model of `output` from its terms' models ({multiplier: Model}), on the
    inputs `inputs` (default METAMODEL_INPUTS[output])."""
    names = {term_name(output, m): model for m, model in term_models.items()}
    return StructuredModel(
        output,
        list(METAMODEL_INPUTS[output] if inputs is None else inputs),
        names,
        {term_name(output, m): m for m in term_models},
        dict(metadata or {}),
    )


def structured_training_set(
    training_set: pd.DataFrame, multiplier: str, output: str, base_target: str = "at_zero"
) -> pd.DataFrame:
    """The training set of one term of `output`: the inputs less its multipliers, the term's
    target, the split. A derivative term's target is the training set's slope column
    `dtarget_d<multiplier>` (at x = 0); the base term's (multiplier BASE) is the value at x = 0
    (TARGET_AT_ZERO) for base_target 'at_zero', or the value less the slope terms at the case
    for 'residual' (BASE_TARGETS)."""
    from vehicle_assets.metamodels.datasets import (
        SPLIT,
        TARGET,
        TARGET_AT_ZERO,
        input_names,
        slope_column,
    )

    full = input_names(training_set)
    inputs = symmetric_inputs(output, full)
    if multiplier == BASE:
        if base_target not in BASE_TARGETS:
            raise ValueError(f"base_target {base_target!r} is not one of {BASE_TARGETS}")
        if base_target == "at_zero":
            if TARGET_AT_ZERO not in training_set:
                raise ValueError(f"the training set of {output} has no {TARGET_AT_ZERO!r} column")
            target = training_set[TARGET_AT_ZERO].to_numpy(float)
        else:
            target = training_set[TARGET].to_numpy(float).copy()
            for m in multipliers(output, full):
                column = structured_training_set(training_set, m, output)[TARGET].to_numpy()
                target -= column * training_set[m].to_numpy(float)
    else:
        column = slope_column(multiplier)
        if column not in training_set:
            raise ValueError(
                f"the training set has no slope column {column!r} for term {multiplier}"
            )
        target = training_set[column].to_numpy(float)
    frame = training_set[inputs].copy()
    frame[TARGET] = target
    for extra in ("case_id", SPLIT):
        if extra in training_set:
            frame[extra] = training_set[extra].to_numpy()
    return frame


def slope_region_mask(
    frame: pd.DataFrame, region: Mapping[str, tuple[float, float]] | None
) -> np.ndarray:
    """Which rows of `frame` lie inside `region` (low <= value <= high for every named column;
    None: every row). A region naming a column `frame` lacks is an error, not an empty mask."""
    inside = np.ones(len(frame), dtype=bool)
    for name, (low, high) in (region or {}).items():
        if name not in frame:
            raise ValueError(
                f"slope region names {name!r}, which is not a column; columns: {list(frame)}"
            )
        values = frame[name].to_numpy(float)
        inside &= (values >= low) & (values <= high)
    return inside


def _base_slope_targets(
    output: str,
    training_set: pd.DataFrame,
    inputs: list[str],
    weight: float,
    region: Mapping[str, tuple[float, float]] | None,
) -> dict[str, Any]:
    """nh_search's slope arguments for `output`'s base term: its alpha and Mach slopes at the
    training cases inside `region` (SlopeTargets with their rows; None: every case) and the
    validation cases' slopes, NaN outside it. Empty, with a TrainingDataWarning, where no training
    case lies inside (the base term then learns its values only)."""
    from vehicle_assets.metamodels.datasets import SPLIT, slope_column
    from vehicle_assets.metamodels.outputs import BASE_SLOPE_INPUTS
    from vehicle_assets.metamodels.trainers import SlopeTargets, TrainingDataWarning

    part = {s: training_set[training_set[SPLIT] == s] for s in ("train", "validation")}
    inside = {s: slope_region_mask(f, region) for s, f in part.items()}
    if not inside["train"].any():
        warnings.warn(
            f"no training case of {output} lies in the base term's slope region "
            f"{dict(region or {})}: the base term learns its values only",
            TrainingDataWarning,
            stacklevel=3,
        )
        return {}
    wrt = [n for n in BASE_SLOPE_INPUTS.get(output, ()) if n in inputs]
    columns = [slope_column(n) for n in wrt]
    values_val = np.array(part["validation"][columns].to_numpy(float))
    values_val[~inside["validation"]] = np.nan
    targets = SlopeTargets(
        tuple(inputs.index(n) for n in wrt),
        part["train"][columns].to_numpy(float)[inside["train"]],
        weight,
        rows=None if region is None else np.flatnonzero(inside["train"]),
    )
    return {"slopes": targets, "slopes_val": values_val}


CHAMPIONS = ("best", "mean")
"""How a structured search picks the model it returns: each term's best retrain, or their mean."""


@dataclass
class StructuredSearchResult:
    """The structured metamodel of one output: the best network of each term's Nh search
    assembled (`best`), the retrains assembled member by member (`ensemble`), and each term's
    search (`terms`, by multiplier)."""

    best: StructuredModel
    ensemble: list[StructuredModel]
    terms: dict[str, Any]
    wall_time_s: float


def structured_search(
    output: str,
    training_set: pd.DataFrame,
    *,
    seed: Callable[[str], int],
    progress: Callable[[str, dict], None] | None = None,
    base_target: str = "at_zero",
    base_slope_weight: float = 0.0,
    base_slopes_in_search: bool = False,
    base_slope_region: Mapping[str, tuple[float, float]] | None = None,
    base_search: Mapping[str, Any] | None = None,
    champion: str = "best",
    **search: Any,
) -> StructuredSearchResult:
    """An Nh search (metamodels.nh_search, with `search`'s grid, counts, trainer and epochs) for
    every term of `output` on its targets (the base term first where `output` has one, on
    `base_target`'s values; with base_slope_weight > 0 also on the training set's slopes of the base
    term's inputs (outputs.BASE_SLOPE_INPUTS, a derivative-augmented loss of that weight,
    trainers.SlopeTargets), in its retrains only unless base_slopes_in_search (its Nh is chosen on
    the values: with the slopes in the search too, the paper-scale Cm base term's search chose Nh 31
    against 34 and Cm's validation MAE was 0.0081 against 0.0073), at the cases inside
    base_slope_region only (bounds by input name, `slope_region_mask`; None: every case);
    base_search: entries of `search` the base term overrides, e.g. a wider Nh grid), the terms'
    networks assembled into the output's StructuredModel (`champion` "best": each term's best
    network; "mean": the mean of each term's retrains, network.mean_network, which is the mean of
    the assembled retrains since the model is linear in its terms); seed(term name) gives each
    term's search seed."""
    import time

    from vehicle_assets.metamodels.datasets import arrays, input_names
    from vehicle_assets.metamodels.network import mean_network
    from vehicle_assets.metamodels.nh_search import nh_search

    if champion not in CHAMPIONS:
        raise ValueError(f"champion must be one of {CHAMPIONS}, got {champion!r}")
    start = time.perf_counter()
    full_inputs = input_names(training_set)
    results, names = {}, {}
    for multiplier in [*([BASE] if has_base(output) else []), *multipliers(output, full_inputs)]:
        name = term_name(output, multiplier)
        frame = structured_training_set(training_set, multiplier, output, base_target)
        X, y, inputs = arrays(frame, "train")
        X_val, y_val, _ = arrays(frame, "validation")
        slopes = {}
        if multiplier == BASE and base_slope_weight > 0:
            slopes = _base_slope_targets(
                output, training_set, inputs, base_slope_weight, base_slope_region
            )
            slopes = slopes and {**slopes, "slopes_in_search": base_slopes_in_search}
        results[multiplier] = nh_search(
            X,
            y,
            X_val,
            y_val,
            seed=seed(name),
            input_names=inputs,
            output_name=name,
            progress=(lambda stage, info, n=name: progress(stage, {"term": n, **info}))
            if progress
            else None,
            **slopes,
            **(search | dict(base_search or {}) if multiplier == BASE else search),
        )
        names[multiplier] = inputs

    def assembled(pick: Callable[[Any], Any], **meta: Any) -> StructuredModel:
        models = {
            m: Model(pick(r), names[m], term_name(output, m), meta) for m, r in results.items()
        }
        return assemble(output, models, meta, full_inputs)

    retrains = min(len(r.ensemble) for r in results.values())
    if champion == "mean" and retrains < 2:
        raise ValueError(f"champion 'mean' needs at least 2 retrains per term, got {retrains}")
    if champion == "best":
        best = assembled(lambda r: r.best)
    else:
        best = assembled(
            lambda r: mean_network(r.ensemble[:retrains]),
            champion=f"mean of {retrains} retrains",
        )
    return StructuredSearchResult(
        best=best,
        ensemble=[
            assembled(lambda r, i=i: r.ensemble[i], ensemble_member=i) for i in range(retrains)
        ],
        terms=results,
        wall_time_s=time.perf_counter() - start,
    )
