"""How each metamodel output is trained: its algorithm, its epoch budget, its seed, and whether
its networks learn the physics' slopes as well as its values.

The scale profile gives the epoch budget of a run (the paper: 3,000); the policy says which
trainer each output gets and caps the budget of trainers that converge in far fewer epochs.
Two named policies (`TRAINING_PROFILES`): `paper`, the paper's configuration (values only, SCG,
its Nh search), kept so that its NN-against-RSE comparison and figures can be regenerated; and
`dynamic`, the default, whose lateral coefficients are structured metamodels of their
stability and control derivatives (metamodels.structured), fitted by Levenberg-Marquardt, and
whose other value networks (engine deck, CDf, masses, CDi) get a cheaper search of their own
(`ValueSearch`), chosen on the paper-scale training sets (benchmarks/training_budget.py); its
CDi, CL and Cm also train on cases drawn where trimmed flight lives (design_space.FLIGHT_REGIONS).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from vehicle_assets.metamodels.output_transforms import IDENTITY, OUTPUT_TRANSFORMS
from vehicle_assets.metamodels.outputs import OUTPUT_SOURCES, VALUES_AT_ZERO
from vehicle_assets.metamodels.trainers import TRAINING_ALGORITHMS

ALGORITHM_BY_OUTPUT: Mapping[str, str] = MappingProxyType({"thrust": "br", "sfc": "br", "Cm": "lm"})
"""The paper trained the aerodynamic and mass networks by scaled conjugate gradient and the
engine-deck network by Levenberg-Marquardt with Bayesian regularisation ("Propulsion" section).
Cm is the exception: at the paper's 3,000 SCG epochs its validation R stays at 0.9987, below the
0.999 floor, where trainlm reaches 0.9993 in 300 epochs (paper-scale training set, Nh 24)."""
DEFAULT_ALGORITHM = "scg"
EPOCH_LIMIT_BY_ALGORITHM: Mapping[str, int] = MappingProxyType({"lm": 300})
"""trainlm's epoch budget: it converges in tens to hundreds of iterations, and 3,000 of its
Jacobian solves per network would cost the Cm search about 20 minutes."""


RETRAIN_PRECISIONS = ("float64", "float32")
"""The floating-point types a policy may retrain its networks in."""


@dataclass(frozen=True)
class SearchBudget:
    """An Nh search's grid and counts where a policy overrides the scale profile's."""

    nh_start: int
    nh_step: int
    nh_max: int
    repeats: int
    retrains: int

    def fits(self, ceiling: object) -> bool:
        """Whether this search is no larger than `ceiling`'s (anything with the same fields,
        e.g. a scale profile): its largest Nh, repeats and retrains each at most the ceiling's."""
        fields = ("nh_max", "repeats", "retrains")
        return all(getattr(self, name) <= getattr(ceiling, name) for name in fields)


@dataclass(frozen=True)
class ValueSearch:
    """A value output's trainer and Nh search where a policy replaces the paper's: `algorithm`,
    its epoch cap `epochs` (None: the run's budget, capped by `epoch_limit_by_algorithm`) and the
    Nh grid and counts `search`."""

    algorithm: str
    search: SearchBudget
    epochs: int | None = None

    def __post_init__(self) -> None:
        if self.epochs is not None and self.epochs < 1:
            raise ValueError(f"ValueSearch epochs must be >= 1 or None, got {self.epochs}")


@dataclass(frozen=True)
class TrainingPolicy:
    """The trainer of each output (`default_algorithm` unless named in `algorithm_by_output`)
    and the most epochs each trainer may run (`epoch_limit_by_algorithm`; unlisted: no cap).

    structured_outputs: outputs trained as structured metamodels (one network per derivative
    term, metamodels.structured), each term by `structured_algorithm` with `structured_search`
    (None: the scale profile's search), the base term of CL and Cm over
    `structured_base_search`'s grid (None: the terms' search) and, for the outputs
    `structured_base_slope_weight` names, on its alpha and Mach slopes too (their weight in its
    loss), at the cases inside `structured_base_slope_region`'s bounds where it names the output
    (e.g. the cruise flight region: the slopes where the phugoid is judged, the values alone at
    approach), at every case where it does not;
    value_retrain_precision: value outputs whose retrains train in the named precision
    ("float32" or "float64"; unnamed: float64; their search ranks Nh in float32 either way);
    structured_mean_outputs: structured outputs whose champion is the mean of their retrains
    (structured_search's champion "mean") instead of the best of them; value_mean_outputs: the
    same for value outputs (network.mean_network of the retrains of the chosen Nh);
    slope_weight_by_output: outputs whose value networks learn their slopes too
    (derivative-augmented loss, trainers.SlopeTargets), with the slopes' weight in the loss;
    value_search: value outputs (not structured) whose trainer, epochs and Nh search replace the
    ones above and the scale profile's (`ValueSearch`);
    flight_region_share: per case kind, flight-region cases (design_space.FLIGHT_REGIONS) added
    to its Table 1 sample, as a share of that sample's size; flight_region_outputs: the outputs
    whose networks also train on them (the others' training sets keep them unused);
    clean_cruise_share and clean_cruise_outputs: the same for clean-cruise cases
    (design_space.CLEAN_CRUISE_REGIONS: the cruise region at flap 0);
    output_transforms: value outputs (not structured, not slope-weighted) whose networks are
    fitted to a transformation of their target (metamodels.output_transforms, e.g. "sqrt"), their
    Nh search and best retrain chosen on it, and read back through its inverse;
    blas_outputs: outputs trained by trainlm or trainbr whose Gram and solve go through numpy's
    BLAS and scipy's LAPACK in every precision (trainers.levenberg_marquardt's `blas`; the others:
    in float64 only, trainers.BLAS_DTYPES);
    reuse_search_outputs: outputs whose searches keep the networks they trained at the optimum Nh
    as the first retrains, where those trained as a retrain would (nh_search's `reuse_search`:
    the same precision and slopes), and train only the rest.
    """

    name: str = "paper"
    algorithm_by_output: Mapping[str, str] = field(default_factory=lambda: ALGORITHM_BY_OUTPUT)
    default_algorithm: str = DEFAULT_ALGORITHM
    epoch_limit_by_algorithm: Mapping[str, int] = field(
        default_factory=lambda: EPOCH_LIMIT_BY_ALGORITHM
    )
    structured_outputs: tuple[str, ...] = ()
    structured_algorithm: str = "lm"
    structured_search: SearchBudget | None = None
    structured_base_slope_weight: Mapping[str, float] = field(default_factory=dict)
    structured_base_search: SearchBudget | None = None
    structured_base_slope_region: Mapping[str, Mapping[str, tuple[float, float]]] = field(
        default_factory=dict
    )
    structured_retrain_precision: str = "float64"
    value_retrain_precision: Mapping[str, str] = field(default_factory=dict)
    structured_mean_outputs: tuple[str, ...] = ()
    value_mean_outputs: tuple[str, ...] = ()
    slope_weight_by_output: Mapping[str, float] = field(default_factory=dict)
    extra_case_variables: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    value_search: Mapping[str, ValueSearch] = field(default_factory=dict)
    flight_region_share: Mapping[str, float] = field(default_factory=dict)
    flight_region_outputs: tuple[str, ...] = ()
    clean_cruise_share: Mapping[str, float] = field(default_factory=dict)
    clean_cruise_outputs: tuple[str, ...] = ()
    output_transforms: Mapping[str, str] = field(default_factory=dict)
    blas_outputs: tuple[str, ...] = ()
    reuse_search_outputs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        weights = self.structured_base_slope_weight
        bad = {k: v for k, v in weights.items() if not (k in VALUES_AT_ZERO and 0.0 <= v < 1e6)}
        if bad:
            raise ValueError(
                f"structured_base_slope_weight {bad}: each must name an output with a base term "
                f"{sorted(VALUES_AT_ZERO)} and a weight in [0, 1e6)"
            )
        for output, region in self.structured_base_slope_region.items():
            if output not in weights:
                raise ValueError(
                    f"structured_base_slope_region names {output!r}, whose base term learns no "
                    f"slopes (structured_base_slope_weight: {dict(weights)})"
                )
            for name, bounds in region.items():
                if not (len(bounds) == 2 and all(map(math.isfinite, bounds))) or not (
                    bounds[0] < bounds[1]
                ):
                    raise ValueError(
                        f"structured_base_slope_region of {output}: {name} bounds {bounds!r} "
                        f"must be two finite numbers, low < high"
                    )
        for label, shares in (
            ("flight_region_share", self.flight_region_share),
            ("clean_cruise_share", self.clean_cruise_share),
        ):
            bad = {k: v for k, v in shares.items() if not 0.0 <= v <= 1.0}
            if bad:
                raise ValueError(f"{label} {bad} must lie in [0, 1]")
        if self.structured_retrain_precision not in RETRAIN_PRECISIONS:
            raise ValueError(
                f"structured_retrain_precision {self.structured_retrain_precision!r} is not one "
                f"of {list(RETRAIN_PRECISIONS)}"
            )
        bad = {k: v for k, v in self.value_retrain_precision.items() if v not in RETRAIN_PRECISIONS}
        if bad:
            raise ValueError(
                f"value_retrain_precision {bad}: each must be one of {list(RETRAIN_PRECISIONS)}"
            )
        for label, outputs in (
            ("value_retrain_precision", self.value_retrain_precision),
            ("reuse_search_outputs", self.reuse_search_outputs),
        ):
            unknown = sorted(set(outputs) - set(OUTPUT_SOURCES))
            if unknown:
                raise ValueError(
                    f"{label} names unknown outputs {unknown}; known: {sorted(OUTPUT_SOURCES)}"
                )
        structured = sorted(set(self.value_retrain_precision) & set(self.structured_outputs))
        if structured:
            raise ValueError(
                f"value_retrain_precision names structured outputs {structured}: their terms "
                "retrain in structured_retrain_precision"
            )
        named = {self.default_algorithm, self.structured_algorithm}
        named |= {*self.algorithm_by_output.values(), *self.epoch_limit_by_algorithm}
        named |= {search.algorithm for search in self.value_search.values()}
        unknown = sorted(named - set(TRAINING_ALGORITHMS))
        if unknown:
            raise ValueError(f"unknown training algorithms {unknown}; known: {TRAINING_ALGORITHMS}")
        unstructured = sorted(set(self.structured_mean_outputs) - set(self.structured_outputs))
        if unstructured:
            raise ValueError(
                f"structured_mean_outputs {unstructured} are not structured outputs "
                f"{list(self.structured_outputs)}"
            )
        structured = sorted(set(self.value_mean_outputs) & set(self.structured_outputs))
        if structured:
            raise ValueError(
                f"value_mean_outputs {structured} are structured outputs: name them in "
                "structured_mean_outputs"
            )
        both = sorted(set(self.structured_outputs) & set(self.slope_weight_by_output))
        if both:
            raise ValueError(f"outputs {both} cannot be both structured and slope-weighted")
        both = sorted(set(self.structured_outputs) & set(self.value_search))
        if both:
            raise ValueError(f"structured outputs {both} cannot have a value_search")
        for output, transform in self.output_transforms.items():
            if transform not in OUTPUT_TRANSFORMS:
                raise ValueError(
                    f"output_transforms: {output}'s {transform!r} is not one of "
                    f"{list(OUTPUT_TRANSFORMS)}"
                )
        not_lm = sorted(o for o in self.blas_outputs if self.algorithm(o) not in ("lm", "br"))
        if not_lm:
            raise ValueError(
                f"blas_outputs {not_lm} are not trained by trainlm or trainbr: their trainers "
                "have no Gram or solve to route"
            )
        both = sorted(
            set(self.output_transforms) & {*self.structured_outputs, *self.slope_weight_by_output}
        )
        if both:
            raise ValueError(
                f"output_transforms {both}: a structured or slope-weighted output cannot have "
                f"an output transform (its terms and slopes are of the untransformed output)"
            )

    def trainer_options(self, output: str) -> dict[str, bool]:
        """The options `output`'s trainer gets beyond its algorithm and epochs: `blas` for the
        blas_outputs."""
        return {"blas": True} if output in self.blas_outputs else {}

    def reuses_search(self, output: str) -> bool:
        """Whether `output`'s searches keep their networks at the optimum Nh as retrains."""
        return output in self.reuse_search_outputs

    def retrain_precision(self, output: str) -> str:
        """The floating-point type ("float64" or "float32") `output`'s retrained networks train
        in: a structured output's `structured_retrain_precision`, a value output's
        `value_retrain_precision` where it names it, else float64."""
        if self.structured(output):
            return self.structured_retrain_precision
        return self.value_retrain_precision.get(output, "float64")

    def structured(self, output: str) -> bool:
        """Whether `output` is trained as a structured metamodel."""
        return output in self.structured_outputs

    def case_extras(self, kind: str) -> tuple[str, ...]:
        """Design variables `kind`'s cases vary beyond the paper's Table 1 columns."""
        return tuple(self.extra_case_variables.get(kind, ()))

    def flight_region_cases(self, kind: str, table1_cases: int) -> int:
        """How many flight-region cases `kind`'s runs add to its `table1_cases` (0: none)."""
        share = float(self.flight_region_share.get(kind, 0.0))
        return max(2, round(share * table1_cases)) if share > 0.0 else 0

    def trains_on_flight_region(self, output: str) -> bool:
        """Whether `output`'s networks train on its run's flight-region cases too."""
        return output in self.flight_region_outputs

    def clean_cruise_cases(self, kind: str, table1_cases: int) -> int:
        """How many clean-cruise cases `kind`'s runs add to its `table1_cases` (0: none)."""
        share = float(self.clean_cruise_share.get(kind, 0.0))
        return max(1, round(share * table1_cases)) if share > 0.0 else 0

    def trains_on_clean_cruise(self, output: str) -> bool:
        """Whether `output`'s networks train on its run's clean-cruise cases too."""
        return output in self.clean_cruise_outputs

    def inputs(self, output: str) -> list[str]:
        """`output`'s network inputs: the paper's, plus its run's extra design variables."""
        from vehicle_assets.design_space import metamodel_inputs
        from vehicle_assets.metamodels.outputs import OUTPUT_SOURCES

        kind = OUTPUT_SOURCES[output].run.removesuffix("_runs")
        return metamodel_inputs(output, self.case_extras(kind))

    def base_slope_weight(self, output: str) -> float:
        """The weight of the alpha and Mach slopes in the loss of `output`'s structured base term
        (0: its values only)."""
        return float(self.structured_base_slope_weight.get(output, 0.0))

    def base_slope_region(self, output: str) -> dict[str, tuple[float, float]] | None:
        """The bounds (by input name) of the cases where `output`'s structured base term learns
        its slopes (None: at every case)."""
        region = self.structured_base_slope_region.get(output)
        return None if region is None else {k: tuple(v) for k, v in region.items()}

    def champion(self, output: str) -> str:
        """How `output`'s champion is made from its search (structured.CHAMPIONS): "mean" of the
        retrains for the structured_mean_outputs and value_mean_outputs, else the "best" of
        them."""
        means = {*self.structured_mean_outputs, *self.value_mean_outputs}
        return "mean" if output in means else "best"

    def output_transform(self, output: str) -> str:
        """The transformation `output`'s value networks are fitted to (output_transforms's,
        "identity" where it names none)."""
        return self.output_transforms.get(output, IDENTITY)

    def slope_weight(self, output: str) -> float:
        """The weight of `output`'s slopes in its networks' loss (0: values only)."""
        return float(self.slope_weight_by_output.get(output, 0.0))

    def algorithm(self, output: str) -> str:
        """The trainer of `output`'s networks (of each term, for a structured output)."""
        if self.structured(output):
            return self.structured_algorithm
        if output in self.value_search:
            return self.value_search[output].algorithm
        return self.algorithm_by_output.get(output, self.default_algorithm)

    def epochs(self, output: str, budget: int) -> int:
        """The epochs `output`'s networks train for, given a run's epoch `budget`."""
        override = self.value_search.get(output)
        limit = override.epochs if override is not None else None
        if limit is None:
            limit = self.epoch_limit_by_algorithm.get(self.algorithm(output))
        return budget if limit is None else min(budget, limit)

    def search(self, output: str, ceiling: object | None = None) -> SearchBudget | None:
        """The Nh grid and counts of `output`'s search where the policy sets them (a structured
        output's `structured_search`, a value output's `value_search`); None: the scale
        profile's. A value search larger than `ceiling` (the run's scale profile: a smoke run's
        search is smaller than the paper-scale economy) gives way to the ceiling's, None."""
        if self.structured(output):
            return self.structured_search
        override = self.value_search.get(output)
        if override is None or (ceiling is not None and not override.search.fits(ceiling)):
            return None
        return override.search

    @staticmethod
    def seed(output: str) -> int:
        """The seed of `output`'s Nh search: fixed per output name, independent of the run."""
        return zlib.crc32(output.encode()) % 100_000


PAPER_TRAINING_POLICY = TrainingPolicy()
"""The paper's configuration: values only, its trainers (Cm on trainlm), its Nh search."""

_LM_GRID = SearchBudget(nh_start=8, nh_step=8, nh_max=24, repeats=1, retrains=3)
DYNAMIC_VALUE_SEARCH: Mapping[str, ValueSearch] = MappingProxyType(
    {
        "sfc": ValueSearch(
            "lm", SearchBudget(nh_start=16, nh_step=8, nh_max=32, repeats=1, retrains=2), 1000
        ),
        "thrust": ValueSearch(
            "br", SearchBudget(nh_start=16, nh_step=4, nh_max=24, repeats=1, retrains=2)
        ),
        "CDi": ValueSearch(
            "lm", SearchBudget(nh_start=8, nh_step=8, nh_max=32, repeats=1, retrains=5)
        ),
        "CDf": ValueSearch("lm", _LM_GRID, epochs=150),
        "empty_weight": ValueSearch(
            "lm", SearchBudget(nh_start=8, nh_step=8, nh_max=16, repeats=1, retrains=3)
        ),
        **{
            output: ValueSearch("lm", _LM_GRID, epochs=100)
            for output in ("gross_weight", "fuel_weight", "cg_x_ft", "Ixx", "Iyy", "Izz", "Ixz")
        },
    }
)
"""The dynamic profile's value outputs' trainer and search at paper scale (every output but the
structured CY, Cl, Cn and CL, Cm): one training per Nh and three retrains (thrust and sfc: two);
trainlm over Nh 8, 16, 24 (empty_weight: 8, 16; CDi: 8 to 32 at trainlm's 300 epochs) with 100
(masses) or 150 (CDf) epochs; sfc by trainlm over Nh 16, 24, 32 at 1,000 epochs (300 left it at
1.7x the paper's trainbr error); thrust by the paper's trainbr at 3,000 epochs over Nh 16, 20, 24
(trainlm, even at 1,000 epochs, stayed at 1.6x). Chosen per output by
benchmarks/training_budget.py on the paper-scale training sets: validation R >= 0.999 where the
paper's champion had it and validation MAE at most 1.10x the champion's, then the fastest (times
within 25 % counted as equal, the lowest MAE of those). CDi trains on the flight-region cases too
(`DYNAMIC_TRAINING_POLICY.flight_region_outputs`): on a uniform Table 1 sample its SCG network
(the paper's search) missed the lattice's cruise CDi by +0.0024 median (a third of it; the trim
throttle then by 0.07) and its cruise phugoid damping, Level agreement and trim throttle moved
from one rebuild to the next (80 % and 44 % phugoid Level agreement in two). A retrain's seed
depends on its index only, so the first retrains are the same networks either way; in a
paper-scale rebuild the best of thrust's and of sfc's first two retrains was the best of their
three."""

CRUISE_SLOPE_REGION: Mapping[str, tuple[float, float]] = MappingProxyType(
    {"mach": (0.5, 0.88), "alpha_deg": (-2.0, 6.0), "flap_deg": (0.0, 2.0)}
)
"""The clean cruise flight region's bounds (design_space.FLIGHT_REGIONS["longitudinal_aero"][0]) on
the inputs of Cm's base term: where the phugoid is judged, and where the dynamic profile's Cm base
term learns its slopes."""

DYNAMIC_TRAINING_POLICY = TrainingPolicy(
    name="dynamic",
    structured_outputs=("CY", "Cl", "Cn", "CL", "Cm"),
    structured_search=SearchBudget(nh_start=8, nh_step=8, nh_max=24, repeats=1, retrains=3),
    structured_base_search=SearchBudget(nh_start=8, nh_step=8, nh_max=40, repeats=1, retrains=3),
    structured_base_slope_weight={"Cm": 0.003},
    structured_base_slope_region={"Cm": CRUISE_SLOPE_REGION},
    structured_retrain_precision="float32",
    structured_mean_outputs=("Cm", "CY", "Cl", "Cn"),
    extra_case_variables={"lateral_aero": ("vtail_position",)},
    value_search=DYNAMIC_VALUE_SEARCH,
    flight_region_share={"longitudinal_aero": 0.3},
    flight_region_outputs=("CDi", "CL", "Cm"),
    clean_cruise_share={"longitudinal_aero": 0.15},
    clean_cruise_outputs=("CDi",),
    output_transforms={"CDi": "fourth_root"},
    value_mean_outputs=("CDi",),
    blas_outputs=("CY", "Cl", "Cn"),
    value_retrain_precision={"CDi": "float32", "CDf": "float32"},
    reuse_search_outputs=("CY", "Cl", "Cn", "CL", "Cm", "CDi", "CDf"),
)
"""The default: the lateral coefficients as structured metamodels of their stability and control
derivatives (the dutch roll, roll and spiral modes depend on those, not on the values), each
derivative's network by trainlm (300 epochs) over Nh 8, 16, 24 with the paper's stopping rule and
three retrains; the fin's position, which the paper's Table 1 holds fixed in the lateral runs,
varied there and an input of the lateral networks (its arm sets Cn_beta: with it at the baseline,
the paper-scale structured Cn_beta matches the lattice's to about 1 % on fresh cruise designs; with
it varied as Table 1 varies it and unseen, both networks miss by 20-70 % on most designs and get the
sign wrong near neutral directional stability); CL and Cm structured too, as a base term at elevator
= q = 0 (its own grid, Nh 8 to 40) plus their elevator and pitch-rate derivatives (the lattice is
linear in both; the trim elevator and the phugoid depend on them); the value outputs by
`DYNAMIC_VALUE_SEARCH`; 30 % more longitudinal cases, in the flight regions where trimmed flight
lives (design_space.FLIGHT_REGIONS), which CDi, CL and Cm train on as well (CDi's cruise value sets
the trim throttle and the phugoid's damping, Cm's the trim elevator), and 15 % more in clean
cruise at flap 0 (design_space.CLEAN_CRUISE_REGIONS), which CDi alone trains on; Cm's base term
learns its alpha and Mach slopes too, in the cruise flight region only (CRUISE_SLOPE_REGION,
weight 0.003):
Cm by Mach, the Mach tuck that sets the phugoid's speed stiffness on designs of small static margin,
is a slope the values cannot pin down (Cm changes by about 0.02 across the cruise box, three times
the network's value MAE). On the paper-scale rebuild's training set (Cm's whole structured search,
its Nh chosen on the values and the slopes learnt in its retrains, swapped into
dynamic_model_validation's network side): the values alone gave a cruise phugoid frequency error
of 3.3 % median and 9.9 % p90 and an approach trim elevator error p90 of 0.41 deg; the slopes at
every case (weight 0.03) 1.6 and 8.75 % but 0.56 deg, for they move Cm's flapped low-speed values;
the slopes in the cruise region at weight 0.003 (Mach up to 0.9 there), on three search seeds,
0.9-1.7 % and 4.6-7.3 % with 0.38-0.41 deg and no approach goal missed (validation MAE
0.0067-0.0069 against 0.0073 and 0.0076), where weight 0.01 and 0.03 there missed the approach
trim elevator or short-period damping (the weight acts on slopes normalised by their mean square
in the region, which is small: the same weight presses harder than at every case), and the slopes
in the approach region as well made the phugoid worse (9.0 and 19 % p90 on two seeds). The
paper-scale rebuild with this profile gave 1.1 and 7.0 %, 0.32 and 0.43 deg, and an approach
short-period damping error p90 of 0.027 (goal 0.02, 0.015-0.020 offline): the retrains' spread
is as large as the goals' margins. Learning the slopes on the region's 540 cases instead of all
4,050 cut Cm's training step from 496 s to 265 s in the rebuild. Cm's, CY's, Cl's and Cn's
champions are the mean of their three retrains (`structured_mean_outputs`, network.mean_network),
which averages the retrains' fit errors out: on that rebuild's own retrains the cruise phugoid
frequency error p90 fell from 7.0 to 5.1 %, the approach short-period damping error p90 from 0.027
to 0.013 and the cruise dutch-roll frequency error p90 from 3.0 to 1.5 % (CL's mean: 5.9 % for
the phugoid, so it keeps its best; CDi's, fitted to its values then, a trim throttle error p90 of
0.042 against 0.030: its mean of five is the champion on CDi ** (1/4) with the clean-cruise cases).
CDi's value networks are fitted to CDi ** (1/4) (`output_transforms`; metamodels.output_transforms),
train on 525 clean-cruise cases at flap 0 as well (`clean_cruise_share`, `clean_cruise_outputs`:
design_space.CLEAN_CRUISE_REGIONS; CL's and Cm's training sets leave them unused), and their
champion is the mean of five retrains (`value_mean_outputs`). The whole trim-throttle error at
cruise is CDi's: the physics-backed vehicle with only its CDi swapped for the network's gives a p90
of 0.0302, against 0.0006 for CDf's network and 0.0001 for thrust's. The values' network's cruise
CDi was low by 1.8 % of the drag on average. Fitting sqrt(CDi) halved the fit's error on the cruise
flight-region cases (MAE 5.0e-4 to 2.4-2.8e-4); in a paper-scale rebuild it cut the cruise phugoid
damping error p90 from 0.0087 to 0.0017 and the trim throttle error p90 from 0.030 to 0.026 (0.026
to 0.027 on other seeds and Nh up to 40), with validation R 0.99942 (values: 0.99959). What sqrt
left was a bias at flap 0, the edge of Table 1's flap range, where cruise is flown and no training
case lay (the cruise region spreads its cases over flap 0-2 deg): on fresh cruise cases the sqrt
network was 4.1 % low at flap 0 and 0.6 % high at flap 2, and low on every one of the 60 cruise
trim states, by 7 % of CDi (benchmarks/error_sources.py). Measured offline on that rebuild's
training set, CDi's search alone swapped into its dynamic_model_validation (seed offsets 0, 1, 2):
- flap-0 cases alone do not remove it: sqrt with 525 of them gave 0.023, sqrt(CDi + c) 0.023 and
  0.024 (c 0.005, 0.02), 1,200 more cruise-region cases 0.021; holding the whole cruise region at
  flap 0 for CL and Cm too gave 0.021 in a full rebuild and moved the cruise phugoid frequency
  error p90 from 5.2 to 6.3 %;
- the stronger transformation with the flap-0 cases does: CDi ** (1/4), best of three retrains,
  0.015-0.017, but validation R 0.9986-0.9991 fails the values goal on two seeds of three (CDi **
  (1/3): 0.014-0.016 at R 0.9986-0.9990, and 0.030 without the flap-0 cases; log(CDi) without
  them 0.017-0.028 at R 0.994-0.996);
- the mean of the retrains averages their fit errors out: of three, R 0.99905-0.99911 and
  0.013-0.022; of five, R 0.99920-0.99925 and 0.016-0.017 (seeds 1, 2), and on the profile's own
  clean-cruise cases (seed 0) R 0.99931 and 0.0131, no goal missed at cruise or approach.
The five retrains cost CDi's search about 80 s more (190-200 s against 100-120 s, one thread).
In the paper-scale rebuild with this profile (CL's and Cm's networks the same as without the
clean-cruise cases, for their training sets are) the cruise trim throttle error p90 fell from 0.026
to 0.013 with no goal missed at cruise or approach, validation R 0.99931 and a fresh-case MAE 1.10x
the logged one; CDi's error at the 60 cruise trim states went from -6.9 % to -1.9 % on average.
The margin on R is thin. On search seeds offset by 1 and 2 (benchmarks/training_trials.py on that
rebuild) the profile's throttle p90 was 0.0167 and 0.0122 but its R 0.99857 and 0.99895 (the
search chose Nh 19 and 25); CDi's Nh searched over 24-40 gave R 0.99923, 0.99918 and 0.99892 with
0.0129, 0.0125 and 0.0139, for 1.6x the search time; sqrt(CDi) with the clean-cruise cases gave
0.0133, 0.0272 and 0.0266. The network_CDi asset check (validation R >= 0.999 at paper scale)
flags a fit below the goal.
Measured on the paper-scale training sets: Cn_beta in symmetric flight to
R 0.9998 (Nh 16) against 0.994 for the slope of the value network. The structured terms' three
retrains run in float32, as their search does: on the paper-scale dCY_dbeta and dCn_dbeta terms (Nh
22-23, 300 trainlm epochs, one thread) the retrain took 21 s against 40 s in float64, and the best
of the three reached a validation MAE of 5.20e-5 and 1.90e-5 against 5.41e-5 and 1.95e-5
(benchmarks/retrain_precision.py; the weights are stored in float64 either way).
CY's, Cl's and Cn's terms train with their float32 Gram and solve through numpy's BLAS and scipy's
LAPACK (`blas_outputs`; trainers.levenberg_marquardt's `blas`), 1.32x faster per trainlm epoch
than torch's at their shape (benchmarks/lm_epoch.py). Another draw of the same training: in a
paper-scale rebuild (benchmarks/full_rebuild.py) the three steps took 0.92x the time of CL's, Cm's
and CDi's (unchanged) against 1.08-1.22x in three rebuilds before, every other network came out
the same, the lateral validation R the same to 1e-5 (CY 0.99988, Cl 0.99996, Cn 0.99981), and no
dynamics goal missed: cruise dutch-roll frequency error p90 2.0 % (1.5 % before; goal 6 %), its
damping 0.0043 (0.0045; goal 0.01), roll time constant 0.24 % (0.29 %; goal 5 %), dutch-roll
Level agreement 0.967 (0.983; goal 0.95). The longitudinal outputs keep torch's float32 path: Cm's
cruise phugoid goal holds on some draws of its training and not on others (trainers.BLAS_DTYPES).
CDi's and CDf's retrains run in float32 too (`value_retrain_precision`). With CDi's five retrains,
the longest training of a rebuild, in float32 its whole search took 100 s against 167 s (the
paper-scale training set, one thread, benchmarks/training_trials.py `fourth-root-clean-float32`
against `fourth-root-clean`);
on search seeds offset by 0, 1 and 2 they gave validation R 0.99922, 0.99893 and 0.99889 (float64:
0.99931, 0.99857, 0.99895) and a cruise trim throttle error p90 of 0.0143, 0.0174 and 0.0123
(0.0131, 0.0167, 0.0122; goal 0.02), no goal missed at cruise or approach. CDf's three took 8.6 s
against 13.0 s at a validation MAE 0.95x float64's (benchmarks/retrain_precision.py); sfc's and
thrust's stay float64 (float32: 1.47x and 1.19x the MAE), and the masses' (about a second each to
gain). Where a search's optimum is an Nh it trained, in the retrains' precision and slopes, that
network is the first retrain and two more are trained (`reuse_search_outputs`; nh_search's
`reuse_search`): the lateral terms chose Nh 24, the searched maximum, for 6 of 15 terms in a
paper-scale rebuild, CL's base term Nh 40 and Cm's elevator and pitch-rate terms 24 (Cm's base
term learns its slopes in its retrains only, so it retrains all three). In float32 a member's
seed no longer makes it the same network: a batch of two and one of three part by rounding. Both
together, in two paper-scale rebuilds on one host in one session (benchmarks/full_rebuild.py):
933 s before, 897 s after, the networks' step time 1,250 s and 1,180 s (CDi's step 150 s and
110 s), no goal missed at cruise or approach; CL's validation MAE went from 0.00477 to 0.00512
(its base term's reused Nh-40 network took the place of the retrain that had been the best of
three), CDi's from 0.00175 to 0.00181, the others' within 0.3 %."""

TRAINING_PROFILES: Mapping[str, TrainingPolicy] = MappingProxyType(
    {"paper": PAPER_TRAINING_POLICY, "dynamic": DYNAMIC_TRAINING_POLICY}
)
"""The named training policies a rebuild can choose (orchestration's `training` resource)."""
DEFAULT_TRAINING_PROFILE = "dynamic"


def training_profile(name: str) -> TrainingPolicy:
    """The named training policy; ValueError naming the known ones."""
    if name not in TRAINING_PROFILES:
        raise ValueError(f"training profile {name!r} is not one of {sorted(TRAINING_PROFILES)}")
    return TRAINING_PROFILES[name]
