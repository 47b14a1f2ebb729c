"""The validation asset's pieces that need no rebuild: fresh designs, its Markdown and JSON."""

import math

import numpy as np
import pandas as pd
import pytest

from vehicle_assets.orchestration.assets.dynamics import DesignSweepConfig
from vehicle_assets.orchestration.assets.validation import (
    ValidationConfig,
    error_markdown,
    headline_metrics,
    json_ready,
    trim_markdown,
    validation_designs,
)
from vehicle_assets.orchestration.seeds import (
    CASE_SEEDS,
    CLEAN_CRUISE_SEEDS,
    FLIGHT_REGION_SEEDS,
    SWEEP_SEED,
    VALIDATION_SEED,
    training_seeds,
)


def test_the_validation_designs_are_fresh_latin_hypercube_designs():
    """The default seed is none of the training samples' nor the sweep's; a training sample's
    seed is refused by name; the designs are a Latin hypercube (one point per stratum of each
    variable)."""
    assert ValidationConfig().seed == VALIDATION_SEED
    every = [*training_seeds(), SWEEP_SEED, VALIDATION_SEED]
    # the two flight regions' and clean cruise's seeds (two each), the sweep's, the validation's
    assert len(set(every)) == len(every) == len(CASE_SEEDS) + 4 + 2 + 2
    assert DesignSweepConfig().seed == SWEEP_SEED
    with pytest.raises(ValueError, match="validation seed 404 is a training sample's"):
        validation_designs(6, CASE_SEEDS["sizing"])
    region_operating = FLIGHT_REGION_SEEDS["longitudinal_aero"] + 1
    clean_operating = CLEAN_CRUISE_SEEDS["longitudinal_aero"] + 1
    for seed in (region_operating, clean_operating):
        with pytest.raises(ValueError, match=f"validation seed {seed} is a training"):
            validation_designs(6, seed)
    from vehicle_assets import design_space

    designs = validation_designs(6, VALIDATION_SEED)
    assert len(designs) == 6
    for name, variable in design_space.DESIGN_VARIABLES.items():
        unit = (designs[name].to_numpy() - variable.low) / (variable.high - variable.low)
        assert sorted(np.floor(unit * 6).astype(int)) == list(range(6)), name


def test_the_error_table_reads_in_units_and_percent():
    """Absolute errors to three significant figures in the metric's unit, relative ones in %,
    '-' where a statistic does not exist; the headline metrics carry the same numbers."""
    table = pd.DataFrame(
        {
            "n": [4, 4],
            "median_abs": [0.123456, 0.0012345],
            "p90_abs": [0.5, 0.002],
            "worst_abs": [0.61, 0.003],
            "median_rel": [math.nan, 0.0812],
            "p90_rel": [math.nan, 0.24],
            "worst_rel": [math.nan, 0.28],
        },
        index=pd.Index(["elevator_deg", "dutch_roll_wn_rad_s"], name="metric"),
    )
    markdown = error_markdown(table)
    lines = markdown.splitlines()
    assert lines[2] == "| elevator_deg | deg | 4 | 0.123 | 0.5 | 0.61 | - | - | - |"
    assert lines[3] == (
        "| dutch_roll_wn_rad_s | rad/s | 4 | 0.00123 | 0.002 | 0.003 | 8.12 % | 24 % | 28 % |"
    )
    levels = pd.Series({"dutch_roll": 0.75, "modes": 0.958})
    summary = {
        "cruise": {
            "errors": table,
            "levels": levels,
            "trim": {"designs": 6, "trimmed_both": 4, "same_verdict": 4 / 6},
            "misses": {"elevator_deg": "..."},
        }
    }
    summary["cruise"]["trim"] |= {"trimmed_network": 4, "trimmed_physics": 6}
    assert trim_markdown(summary).splitlines()[2] == "| cruise | 6 | 4 | 6 | 4 | 66.7 % |"
    metrics = headline_metrics(summary)
    assert metrics["cruise.elevator_deg.p90_abs"] == 0.5
    assert "cruise.elevator_deg.p90_rel" not in metrics
    assert metrics["cruise.dutch_roll_wn_rad_s.p90_rel"] == 0.24
    assert metrics["cruise.level_agreement.modes"] == 0.958
    assert metrics["cruise.trim.trimmed_both_fraction"] == pytest.approx(4 / 6, rel=1e-15)
    assert metrics["cruise.threshold_misses"] == 1.0


def test_json_ready_has_no_nan():
    value = json_ready({"a": math.nan, "b": [1.0, np.float64(math.inf)], "c": np.int64(3)})
    assert value == {"a": None, "b": [1.0, None], "c": 3}
