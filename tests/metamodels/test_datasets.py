"""The training sets: the paper's split of the Table 1 cases, and the flight-region cases."""

import numpy as np
import pandas as pd

from vehicle_assets import design_space
from vehicle_assets.metamodels.datasets import SPLIT, TARGET, build_training_set


def _run(table1: int, region: int) -> pd.DataFrame:
    """A longitudinal run of `table1` Table 1 cases then `region` flight-region ones, shuffled,
    its CDi a known function of the case id (so each row can be traced)."""
    uniform = design_space.sample_cases("longitudinal_aero", table1, seed=0)
    flight = design_space.sample_flight_region_cases("longitudinal_aero", region, seed=0)
    run = pd.concat([uniform, flight], ignore_index=True).sample(frac=1.0, random_state=3)
    for column in ("CL", "Cm"):
        run[column] = 0.0
    run["CDi"] = 1e-6 * run["case_id"]
    run["valid"] = True
    return run


def test_flight_region_cases_train_cdi_and_stay_out_of_the_papers_split():
    """The first `train` Table 1 cases train and the last `validation` validate, exactly as
    without the flight-region cases; those train too for an output that takes them and are
    unused for the others; no case is lost."""
    run = _run(60, 20)
    plain = build_training_set("CDi", run[run["case_id"] < 60], 40, 12)
    for flight_region in (True, False):
        frame = build_training_set("CDi", run, 40, 12, flight_region=flight_region)
        assert len(frame) == 80
        ids = frame["case_id"].to_numpy()
        region = ids >= design_space.FLIGHT_REGION_CASE_ID_START
        pd.testing.assert_frame_equal(frame.loc[~region].reset_index(drop=True), plain)
        assert (frame.loc[frame[SPLIT] == "validation", "case_id"] == np.arange(48, 60)).all()
        expected = "train" if flight_region else "unused"
        assert (frame.loc[region, SPLIT] == expected).all()
        np.testing.assert_allclose(frame[TARGET], 1e-6 * ids)


def test_clean_cruise_cases_train_only_the_outputs_that_take_them():
    """Clean-cruise cases train where clean_cruise is set and are unused otherwise, whatever
    flight_region says of the flight-region cases; the Table 1 split stays the paper's."""
    run = _run(60, 20)
    clean = design_space.sample_clean_cruise_cases("longitudinal_aero", 10, seed=0)
    clean["CL"], clean["Cm"], clean["valid"] = 0.0, 0.0, True
    clean["CDi"] = 1e-6 * clean["case_id"]
    run = pd.concat([run, clean], ignore_index=True).sample(frac=1.0, random_state=4)
    plain = build_training_set("CDi", run[run["case_id"] < 60], 40, 12)
    for flight_region in (True, False):
        for clean_cruise in (True, False):
            frame = build_training_set(
                "CDi", run, 40, 12, flight_region=flight_region, clean_cruise=clean_cruise
            )
            assert len(frame) == 90
            ids = frame["case_id"].to_numpy()
            table1 = ids < design_space.FLIGHT_REGION_CASE_ID_START
            is_clean = ids >= design_space.CLEAN_CRUISE_CASE_ID_START
            pd.testing.assert_frame_equal(frame.loc[table1].reset_index(drop=True), plain)
            expected = {True: "train", False: "unused"}
            assert (frame.loc[is_clean, SPLIT] == expected[clean_cruise]).all()
            assert (frame.loc[~table1 & ~is_clean, SPLIT] == expected[flight_region]).all()
            np.testing.assert_allclose(frame[TARGET], 1e-6 * ids)
