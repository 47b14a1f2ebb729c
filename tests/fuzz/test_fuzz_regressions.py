"""The defects the fuzz found, each pinned by the exact input that showed it."""

from __future__ import annotations

import contextlib
import io

import pandas as pd
import pytest

from vehicle_assets import cli, design_space
from vehicle_assets.orchestration import concurrency
from vehicle_assets.physics import aero, friction


def test_sample_names_bounds_that_are_not_numbers():  # was TypeError: '<=' float and dict
    with pytest.raises(design_space.DesignSpaceError, match="bounds of wing_position"):
        design_space.sample(1, ["wing_position"], bounds={"wing_position": ({"value": 1.0}, 0.0)})


def test_sample_refuses_bounds_of_a_variable_it_does_not_sample():  # was silently ignored
    with pytest.raises(design_space.DesignSpaceError, match="bounds: unknown .* 'mach'"):
        design_space.sample(2, ["wing_position"], bounds={"mach": (0.1, 0.5)})


@pytest.mark.parametrize(
    ("arguments", "named"),
    [({"n": True}, "n = True"), ({"seed": -1}, "seed = -1"), ({"seed": "abc"}, "seed = 'abc'")],
)
def test_sample_names_a_boolean_count_and_a_bad_seed(arguments, named):  # TypeError / numpy's
    with pytest.raises(design_space.DesignSpaceError, match=named):
        design_space.sample(**{"n": 2, **arguments})


def test_sample_refuses_a_repeated_name():  # was a frame with two columns of one name
    with pytest.raises(design_space.DesignSpaceError, match="'mach' more than once"):
        design_space.sample(2, ["mach", "mach"])


def test_a_frame_cell_holding_a_list_is_a_flagged_row():  # was "truth value of an empty array"
    designs = pd.DataFrame([design_space.baseline()] * 2)
    conditions = pd.DataFrame({"mach": [0.6, []], "altitude_ft": [20000.0, 20000.0]})
    frame = friction.evaluate_batch(designs, conditions)
    assert frame["valid"].tolist() == [True, False]
    assert frame["reason"].iloc[1].startswith("mach = [] is not a number")


@pytest.mark.parametrize("value", ["abc", "0", "-2", "2.5"])
def test_max_concurrent_names_the_variable(monkeypatch, value):  # int('abc') / 0 accepted
    monkeypatch.setenv(concurrency.MAX_CONCURRENT_ENV, value)
    with pytest.raises(ValueError, match=f"VEHICLE_ASSETS_MAX_CONCURRENT = '{value}'"):
        concurrency.max_concurrent_steps()


@pytest.mark.parametrize("port", ["70000", "-1", "0"])
def test_a_ui_port_outside_1_to_65535_is_refused(port):  # was accepted as any integer
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), pytest.raises(SystemExit) as exit_:
        cli.main(["ui", "--dagster-port", port])
    assert exit_.value.code == 2 and "is not a TCP port" in stderr.getvalue()


def test_a_mesh_with_fewer_spanwise_panels_than_control_intervals_is_refused_by_surface():
    """Was a bare ValueError from the lattice ("n_span = 1 is below the 5 control intervals")
    naming neither the surface nor the mesh."""
    assert [aero.min_spanwise_panels(s) for s in ("wing", "htail", "vtail")] == [5, 3, 3]
    mesh = {"wing": (5, 1), "htail": (1, 1), "vtail": (3, 1)}
    with pytest.raises(design_space.DesignSpaceError, match=r"mesh\['htail'\] = \(1, 1\) has 1"):
        aero.evaluate(design_space.baseline(), {"mach": 0.5}, mesh=mesh)
    fewest = {s: (aero.min_spanwise_panels(s), 1) for s in ("wing", "htail", "vtail")}
    assert (
        abs(
            aero.evaluate(design_space.baseline(), {"mach": 0.5, "alpha_deg": 2.0}, mesh=fewest)[
                "CL"
            ]
        )
        > 0.05
    )
