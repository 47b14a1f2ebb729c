"""The defects the fuzz found, each pinned by the exact input that showed it."""

from __future__ import annotations

import contextlib
import io

import numpy as np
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


# --- the core's entry points (tests/fuzz/test_core_fuzz.py) ---------------------------------

TINY_X = np.linspace(-1.0, 1.0, 40).reshape(20, 2)
TINY_Y = TINY_X[:, 0] + TINY_X[:, 1] ** 2


@pytest.mark.parametrize(
    ("arguments", "named"),
    [
        ({"hidden": "abc"}, "hidden = 'abc' must be an integer in 1..1,000"),  # was int('abc')
        ({"hidden": 2.5}, "hidden = 2.5 must be"),  # was trained silently at Nh 2
        ({"hidden": 0}, "hidden = 0 must be"),  # was a torch shape error
        ({"epochs": "3"}, "epochs = '3' must be an integer"),  # was a TypeError in the trainer
        ({"seed": -1}, "seed = -1 must be an integer >= 0"),  # was torch's "seed must be >= 0"
        ({"algorithm": ["scg"]}, "algorithm = \\['scg'\\] must be one of"),
    ],
)
def test_fit_network_names_a_bad_option(arguments, named):
    from vehicle_assets.metamodels import TrainingDataError, fit_network

    with pytest.raises(TrainingDataError, match=named):
        fit_network(TINY_X, TINY_Y, **{"hidden": 2, "epochs": 2, **arguments})


@pytest.mark.parametrize(
    ("X", "named"),
    [
        (np.array([[1.0, "abc"]] * 20, dtype=object), r"X\[0, 1\] = 'abc' is not a number"),
        (None, "X = None is not an array of numbers"),  # was a NaN row count of a 0-d array
        (np.empty((0, 2)), "no training cases"),  # was numpy's zero-size reduction error
        (TINY_X * 1e300, "beyond \\+-1e\\+100"),  # was trained to an infinite error, no word
    ],
)
def test_fit_network_names_bad_training_inputs(X, named):
    from vehicle_assets.metamodels import TrainingDataError, fit_network

    y = TINY_Y if X is None or len(X) else np.empty(0)
    with pytest.raises(TrainingDataError, match=named):
        fit_network(X, y, hidden=2, epochs=2)


def test_fit_network_checks_its_validation_set():  # a NaN validation row gave NaN metrics
    from vehicle_assets.metamodels import TrainingDataError, fit_network

    X_val = TINY_X[:4].copy()
    X_val[1, 0] = np.nan
    with pytest.raises(TrainingDataError, match=r"1 validation rows have NaN.*rows \[1\]"):
        fit_network(TINY_X, TINY_Y, hidden=2, epochs=2, X_val=X_val, y_val=TINY_Y[:4])


@pytest.mark.parametrize(
    ("options", "named"),
    [
        ({"nh_start": "1"}, "nh_start = '1' must be an integer"),  # was '<' str and int
        ({"repeats": None}, "repeats = None must be"),  # was '<' NoneType and int
        ({"epochs": 1.5}, "epochs = 1.5 must be"),
    ],
)
def test_nh_search_names_a_bad_option(options, named):
    from vehicle_assets.metamodels import TrainingDataError, nh_search

    with pytest.raises(TrainingDataError, match=named):
        nh_search(TINY_X, TINY_Y, TINY_X[:5], TINY_Y[:5], **{"nh_max": 2, **options})


def _derivative_vehicle():
    from tests.fuzz.test_core_fuzz import VEHICLE

    return VEHICLE


@pytest.mark.parametrize(
    ("condition", "error", "named"),
    [
        ({"speed_fps": "abc"}, ValueError, "speed_fps = 'abc' is not a number"),  # numpy's
        ({"speed_fps": "500"}, ValueError, "speed_fps = '500' is not a number"),  # accepted
        ({"altitude_ft": None}, ValueError, "altitude_ft = None is not a number"),  # nan'd
        (
            {"gamma_rad": float("nan")},
            "TrimError",
            "gamma_rad = nan must be finite",
        ),  # residual nan
        ({"bank_rad": 2.0}, "TrimError", r"bank_rad = 2.0 must be finite and inside"),  # CL_max
        ({"speed_fps": [500.0, 600.0]}, ValueError, "trim takes one number"),  # "holds 2"
    ],
)
def test_trim_names_a_bad_condition(condition, error, named):
    from vehicle_assets.dynamics import TrimError, trim

    error = TrimError if error == "TrimError" else error
    arguments = {"speed_fps": 500.0, "altitude_ft": 10_000.0, "gamma_rad": 0.0, **condition}
    with pytest.raises(error, match=named):
        trim(_derivative_vehicle(), **arguments)


def test_linearize_names_a_point_without_airspeed_or_state():
    from vehicle_assets.dynamics import linearize, trim

    vehicle = _derivative_vehicle()
    point = trim(vehicle, speed_fps=500.0, altitude_ft=10_000.0)
    with pytest.raises(ValueError, match="point = None is not a trim point"):  # AttributeError
        linearize(vehicle, None)
    point.state = point.state.copy()
    point.state[:3] = 0.0  # was an A full of NaN, returned as a linearisation
    with pytest.raises(ValueError, match="point.state has airspeed 0.0"):
        linearize(vehicle, point)


def test_modes_names_a_non_finite_linearisation_and_the_batch_flags_it():
    """modes raised numpy's LinAlgError ("Array must not contain infs or NaNs"); the batch now
    gives NaN metrics for that case and the others' modes unchanged."""
    from vehicle_assets.dynamics import linearize, modes, modes_batch, trim
    from vehicle_assets.dynamics.linearize import LinearizationBatch

    vehicle = _derivative_vehicle()
    lin = linearize(vehicle, trim(vehicle, speed_fps=500.0, altitude_ft=10_000.0))
    bad_A = lin.A.copy()
    bad_A[4, 4] = np.nan
    bad = LinearizationBatch(bad_A[None], lin.B[None], lin.state[None], lin.controls[None])
    with pytest.raises(ValueError, match="lin.A is not finite"):
        modes(bad[0])
    both = LinearizationBatch(
        np.stack([bad_A, lin.A]),
        np.stack([lin.B] * 2),
        np.stack([lin.state] * 2),
        np.stack([lin.controls] * 2),
    )
    found = modes_batch(both)
    assert np.isnan(found["short_period"]["wn"][0])
    assert found["short_period"]["wn"][1] == pytest.approx(
        modes(lin)["short_period"]["wn"], rel=1e-12
    )


@pytest.mark.parametrize(
    ("arguments", "named"),
    [
        ({"order": "abc"}, "order must be an integer in 1..12, got 'abc'"),  # int('abc')
        ({"order": True}, "order must be an integer in 1..12, got True"),  # was order 1
        ({"rule": ["sobol"]}, r"rule must be one of .*got \['sobol'\]"),  # unhashable list
        ({"oversampling": "abc"}, r"oversampling must be a number in \[1, 100\]"),  # '<' str, float
        ({"seed": -1}, "seed must be an integer >= 0, got -1"),  # scipy's
        ({"max_excluded_fraction": float("nan")}, "max_excluded_fraction must be a number"),
        ({"model": "abc"}, "model = 'abc' is not callable"),  # 'str' object is not callable
        ({"model": lambda x: np.full(len(x), "abc")}, "model output of dtype <U3"),  # numpy's
        ({"model": lambda x: x[:, 2]}, "model failed on inputs of shape .*2 variables"),
    ],
)
def test_propagate_names_a_bad_argument(arguments, named):
    import chaospy

    from vehicle_assets.uncertainty import propagate
    from vehicle_assets.uncertainty.propagation import UncertaintyInputError

    arguments = {"model": lambda x: x[:, 0] + x[:, 1], "order": 1, "mc_samples": 0, **arguments}
    distribution = chaospy.J(chaospy.Uniform(0.0, 1.0), chaospy.Uniform(0.0, 1.0))
    with pytest.raises(UncertaintyInputError, match=named):
        propagate(arguments.pop("model"), distribution, **arguments)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_a_non_finite_passenger_count_in_the_config_is_named(value):  # int(nan): ValueError
    from vehicle_assets import aircraft

    with pytest.raises(aircraft.AircraftConfigError, match=f"mission.first_class = {value}"):
        aircraft.loads(f"[mission]\nfirst_class = {value}\n", path="fuzzed.toml")


@pytest.mark.parametrize(
    ("argument", "value"),
    [("epochs", 10**9), ("hidden", 10**6), ("nh_max", 10**12), ("repeats", 10**9)],
)
def test_an_absurd_count_is_refused_before_anything_is_allocated(argument, value):
    # was a 24 GB loss history (epochs 1e9) or a grid list of 1e12 Nh values: the OOM killer
    from vehicle_assets.metamodels import fit_network, nh_search
    from vehicle_assets.metamodels.trainers import TrainingDataError

    rng = np.random.default_rng(0)
    X, y = rng.uniform(size=(20, 2)), rng.uniform(size=20)
    message = rf"{argument} = {value!r} must be an integer in 1\.\."
    with pytest.raises(TrainingDataError, match=message):
        if argument in ("epochs", "hidden"):
            fit_network(X, y, **{"hidden": 2, "epochs": 3, argument: value})
        else:
            nh_search(X, y, X[:5], y[:5], **{"nh_start": 1, "nh_max": 2, argument: value})


@pytest.mark.parametrize(
    ("option", "value"), [("order", 10**6), ("mc_samples", 10**12), ("oversampling", 1e300)]
)
def test_propagate_refuses_an_absurd_size_by_name(option, value):
    # order 1e6, 1e12 Monte Carlo samples or an oversampling of 1e300 were taken as asked
    import chaospy

    from vehicle_assets.uncertainty import propagate
    from vehicle_assets.uncertainty.propagation import UncertaintyInputError

    distribution = chaospy.J(chaospy.Uniform(0, 1), chaospy.Uniform(-1, 1))
    with pytest.raises(UncertaintyInputError, match=rf"^{option} must be .* in "):
        propagate(lambda x: x[:, :1] + 2 * x[:, 1:], distribution, **{option: value})
