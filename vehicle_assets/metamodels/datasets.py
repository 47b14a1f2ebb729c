"""Training sets: one per metamodel output, split as the paper split its data."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from vehicle_assets.design_space import (
    CLEAN_CRUISE_CASE_ID_START,
    FLIGHT_REGION_CASE_ID_START,
    METAMODEL_INPUTS,
)
from vehicle_assets.metamodels.outputs import OUTPUT_SOURCES, SLOPE_INPUTS, VALUES_AT_ZERO

TARGET = "target"
TARGET_AT_ZERO = f"{TARGET}_at_zero"
"""Training-set column of the target at the case with its slope inputs set to 0 (outputs in
VALUES_AT_ZERO: the base term of a structured metamodel)."""
SPLIT = "split"
SLOPE_PREFIX = f"d{TARGET}_d"
"""Training-set columns of the target's slopes: `dtarget_d<input>` = d target / d input."""


def slope_column(input_name: str) -> str:
    """The training-set column of the target's slope with respect to `input_name`."""
    return f"{SLOPE_PREFIX}{input_name}"


class TrainingSetError(ValueError):
    """A run that cannot give the training set its split asks for."""


def split_counts(valid_cases: int, train: int, validation: int) -> tuple[int, int]:
    """The paper's split: the first `train` valid cases train, the last `validation` validate.

    With fewer valid cases than train + validation (the paper discarded 6-10 %), validation keeps
    its count and training takes what is left, so the two never overlap.
    """
    if valid_cases < validation + 2:
        raise TrainingSetError(
            f"{valid_cases} valid cases cannot give a validation set of {validation} and a "
            "training set"
        )
    return min(train, valid_cases - validation), validation


def build_training_set(
    output: str,
    run: pd.DataFrame,
    train: int,
    validation: int,
    inputs: Sequence[str] | None = None,
    flight_region: bool = False,
    clean_cruise: bool = False,
) -> pd.DataFrame:
    """Inputs, target and split of one output, from the valid cases of its run, in case order;
    with the target's slopes (`slope_column`) with respect to the inputs SLOPE_INPUTS names for
    the output, from the run's derivative columns (`d<column>_d<input>`), and for the outputs
    VALUES_AT_ZERO names the target with those inputs at 0 (TARGET_AT_ZERO, from the run's
    `<column>_at_zero`). inputs: the network's
    inputs (default METAMODEL_INPUTS[output], the paper's; a training policy may add some).
    The run's flight-region cases (case_id from design_space.FLIGHT_REGION_CASE_ID_START) and
    clean-cruise cases (from CLEAN_CRUISE_CASE_ID_START) stay out of the paper's split, which the
    Table 1 cases alone make: they train too where `flight_region` and `clean_cruise` are set,
    else they are marked unused; validation is always Table 1's."""
    source = OUTPUT_SOURCES[output]
    inputs = list(METAMODEL_INPUTS[output] if inputs is None else inputs)
    slope_sources = {name: f"d{source.column}_d{name}" for name in SLOPE_INPUTS.get(output, ())}
    at_zero = [f"{source.column}_at_zero"] if output in VALUES_AT_ZERO else []
    needed = [*inputs, source.column, "valid", *slope_sources.values(), *at_zero]
    missing = [c for c in needed if c not in run]
    if missing:
        raise TrainingSetError(f"run {source.run} lacks columns {missing} needed for {output}")
    usable = run["valid"].astype(bool) & np.isfinite(run[source.column].to_numpy(dtype=float))
    cases = run.loc[usable].sort_values("case_id") if "case_id" in run else run.loc[usable]
    ids = cases["case_id"].to_numpy() if "case_id" in cases else np.arange(len(cases))
    # in case order the flight-region and clean-cruise cases (the largest ids) come after Table 1's
    table1 = int((ids < FLIGHT_REGION_CASE_ID_START).sum())
    n_train, n_validation = split_counts(table1, train, validation)
    frame = cases[[*inputs]].astype(float).reset_index(drop=True)
    frame[TARGET] = cases[source.column].to_numpy(dtype=float)
    for name, column in slope_sources.items():
        frame[slope_column(name)] = cases[column].to_numpy(dtype=float)
    for column in at_zero:
        frame[TARGET_AT_ZERO] = cases[column].to_numpy(dtype=float)
    frame["case_id"] = ids
    frame[SPLIT] = "unused"
    frame.loc[: n_train - 1, SPLIT] = "train"
    frame.loc[table1 - n_validation : table1 - 1, SPLIT] = "validation"
    clean = ids >= CLEAN_CRUISE_CASE_ID_START
    region = (ids >= FLIGHT_REGION_CASE_ID_START) & ~clean
    frame.loc[(region & flight_region) | (clean & clean_cruise), SPLIT] = "train"
    return frame


def input_names(training_set: pd.DataFrame) -> list[str]:
    """The input columns of a training set, in its column order."""
    return [
        c
        for c in training_set.columns
        if c not in (TARGET, TARGET_AT_ZERO, SPLIT, "case_id") and not c.startswith(SLOPE_PREFIX)
    ]


def slope_names(training_set: pd.DataFrame) -> list[str]:
    """The inputs whose target slopes the training set holds, in its column order."""
    return [c[len(SLOPE_PREFIX) :] for c in training_set.columns if c.startswith(SLOPE_PREFIX)]


def slope_arrays(training_set: pd.DataFrame, split: str) -> tuple[list[int], np.ndarray]:
    """(input column indices, slopes (n, m)) of one split: the slopes' positions among the
    inputs and their values, for trainers.SlopeTargets."""
    inputs = input_names(training_set)
    names = slope_names(training_set)
    part = training_set[training_set[SPLIT] == split]
    values = part[[slope_column(n) for n in names]].to_numpy(dtype=float)
    return [inputs.index(n) for n in names], values


def arrays(training_set: pd.DataFrame, split: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(X, y, input names) of one split of a training set."""
    inputs = input_names(training_set)
    part = training_set[training_set[SPLIT] == split]
    return part[inputs].to_numpy(dtype=float), part[TARGET].to_numpy(dtype=float), inputs
