"""Fuzz of the pure core's entry points and the aircraft config file: metamodels.fit_network and
nh_search, dynamics.trim, linearize and modes, uncertainty.propagate and aircraft.loads/load.

Most examples are malformed and refused at the entry point; the valid ones are tiny (a 2-1-1
network of a few epochs on 20 rows, one trim of a textbook derivative model reused, a first-order
expansion of a linear model), so that each test costs a few seconds. Each test counts its
outcomes (`OUTCOMES`, printed at the end of the module with -s) and tags them with hypothesis
`event()` (shown by --hypothesis-show-statistics).
"""

from __future__ import annotations

import collections
import math
import warnings
from functools import cache, lru_cache

import numpy as np
import pandas as pd
import pytest
from hypothesis import event, given
from hypothesis import strategies as st

from tests.fuzz.strategies import NASTY, fuzz, names_one_of
from vehicle_assets.metamodels.trainers import (
    MAX_EPOCHS,
    MAX_HIDDEN,
    MAX_MAGNITUDE,
    MAX_NETWORKS,
)

OUTCOMES: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)


def _count(entry_point: str, outcome: str) -> None:
    OUTCOMES[entry_point][outcome] += 1
    event(outcome)


@pytest.fixture(scope="module", autouse=True)
def _report_outcomes():
    yield
    for entry_point, counts in OUTCOMES.items():
        print(f"\nfuzz {entry_point}: {sum(counts.values())} cases, {dict(counts)}")


def _refused(entry_point: str, call, names: set[str], errors=(ValueError,)) -> str:
    """Call `call`, which must raise one of `errors` whose message names one of `names`."""
    with pytest.raises(errors) as raised:
        call()
    assert not isinstance(raised.value, (KeyError, IndexError)), raised.value
    assert names_one_of(str(raised.value), names), (str(raised.value), names)
    _count(entry_point, "named error")
    return str(raised.value)


# ---------------------------------------------------------------------------------------------
# metamodels.fit_network and nh_search

RNG = np.random.default_rng(0)
GOOD_X = RNG.uniform(-1.0, 1.0, size=(20, 2))
GOOD_Y = GOOD_X[:, 0] + 0.5 * GOOD_X[:, 1] ** 2
VAL_X, VAL_Y = GOOD_X[:6] * 0.9, GOOD_Y[:6] * 0.9

ARRAY_NAMES = {
    "X": {"X", "input"},
    "y": {"y", "target"},
    "X_val": {"X_val", "validation"},
    "y_val": {"y_val", "validation"},
}


@st.composite
def arrays(draw, good: np.ndarray, vector: bool) -> tuple[object, bool]:
    """(value, good?): `good` or a malformed version of it (a bad cell, shape, type or size)."""
    action = draw(
        st.sampled_from(
            ["keep", "keep", "cell", "cells_nan", "empty", "shape", "rows", "none", "text", "frame"]
        )
    )
    if action == "keep":
        return good.copy(), True
    if action == "cell":
        value = good.astype(object)
        index = tuple(draw(st.integers(0, n - 1)) for n in good.shape)
        value[index] = draw(NASTY)
        cell = value[index]
        finite_number = (
            isinstance(cell, (int, float, np.floating))
            and not isinstance(cell, bool)
            and math.isfinite(float(cell))
            and abs(float(cell)) <= MAX_MAGNITUDE  # beyond it the squared errors overflow
        )
        return value, finite_number
    if action == "cells_nan":
        value = good.copy()
        value.flat[draw(st.integers(0, value.size - 1))] = draw(
            st.sampled_from([math.nan, math.inf, -math.inf])
        )
        return value, False
    if action == "empty":
        return np.empty((0,) if vector else (0, good.shape[1])), False
    if action == "shape":
        return (good[:, None] if vector else good[:, 0]), vector  # a column vector is a vector
    if action == "rows":  # a matrix gains rows, a vector loses them: their lengths differ
        if vector:
            return good[: draw(st.integers(0, len(good) - 1))], False
        return np.concatenate([good, good[: draw(st.integers(1, 3))]]), False
    if action == "none":
        return None, False
    if action == "text":
        return draw(st.sampled_from(["abc", "", "1.0"])), False
    columns = ["y"] if vector else ["a", "b"]
    frame = pd.DataFrame(good.reshape(len(good), -1), columns=columns)
    return (frame["y"] if vector else frame), True  # a frame of numbers is a matrix


def _mid_range_integer(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 5 <= value <= MAX_EPOCHS


NASTY_COUNT = st.one_of(
    NASTY.filter(lambda value: not _mid_range_integer(value)),
    st.sampled_from([MAX_HIDDEN + 1, MAX_NETWORKS + 1, MAX_EPOCHS + 1, 10**9, 10**12]),
)
"""Nasty values of a count (epochs, Nh, repeats): an integer between 5 and the largest allowed
count is left out, because it is a valid request whose training a fuzz cannot afford (10**9
epochs was a 24 GB history before counts had an upper bound)."""


def _count_or(value, low: int, high: int) -> st.SearchStrategy:
    return st.one_of(st.integers(low, high), NASTY_COUNT, st.integers(-3, 0))


def _is_count(value: object, low: int, high: int | None = None) -> bool:
    return (
        isinstance(value, (int, np.integer))
        and not isinstance(value, bool)
        and value >= low
        and (high is None or value <= high)
    )


@fuzz(1000)
@given(
    arrays(GOOD_X, vector=False),
    arrays(GOOD_Y, vector=True),
    st.one_of(st.integers(1, 2), NASTY, st.integers(-2, 0), st.just(10**6)),
    st.one_of(st.sampled_from(["scg", "lm", "lbfgs"]), NASTY),
    st.one_of(st.integers(1, 4), NASTY_COUNT, st.integers(-2, 0)),
    st.one_of(st.integers(0, 3), NASTY),
)
def test_fit_network_trains_or_names_the_bad_argument(
    x_case, y_case, hidden, algorithm, epochs, seed
):
    from vehicle_assets.metamodels import fit_network

    (X, x_good), (y, y_good) = x_case, y_case
    good = {
        "X": x_good,
        "y": y_good,
        "hidden": _is_count(hidden, 1, 4),  # 20 cases carry at most a 2-4-1 network
        "algorithm": isinstance(algorithm, str) and algorithm in ("scg", "lm", "lbfgs"),
        "epochs": _is_count(epochs, 1, MAX_EPOCHS),
        "seed": _is_count(seed, 0),
    }

    def call():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return fit_network(X, y, hidden=hidden, algorithm=algorithm, epochs=epochs, seed=seed)

    if all(good.values()):
        network = call()
        assert np.isfinite(network.predict(np.asarray(X, dtype=float))).all()
        assert math.isfinite(network.info["train"]["mae"])
        _count("fit_network", "trained")
        return
    names = set().union(*({n, *ARRAY_NAMES.get(n, ())} for n, ok in good.items() if not ok))
    _refused("fit_network", call, names)


@fuzz(1000)
@given(
    arrays(GOOD_X, vector=False),
    arrays(GOOD_Y, vector=True),
    arrays(VAL_X, vector=False),
    arrays(VAL_Y, vector=True),
    st.fixed_dictionaries(
        {
            "nh_start": _count_or(None, 1, 2),
            "nh_step": _count_or(None, 1, 2),
            "nh_max": _count_or(None, 2, 3),
            "repeats": _count_or(None, 1, 2),
            "retrains": _count_or(None, 1, 2),
            "epochs": _count_or(None, 1, 3),
            "block": _count_or(None, 1, 2),
            "seed": st.one_of(st.integers(0, 3), NASTY),
            "algorithm": st.one_of(st.sampled_from(["scg", "lm"]), NASTY),
        }
    ),
)
def test_nh_search_searches_or_names_the_bad_argument(x_case, y_case, xv_case, yv_case, options):
    from vehicle_assets.metamodels import nh_search

    arrays_given = dict(
        zip(("X", "y", "X_val", "y_val"), (x_case, y_case, xv_case, yv_case), strict=True)
    )
    good = {name: ok for name, (_, ok) in arrays_given.items()}
    highs = {"nh_start": MAX_HIDDEN, "nh_step": MAX_HIDDEN, "epochs": MAX_EPOCHS}
    highs |= {"repeats": MAX_NETWORKS, "retrains": MAX_NETWORKS, "block": None}
    for name, high in highs.items():
        good[name] = _is_count(options[name], 1, high)
    good["nh_max"] = _is_count(options["nh_max"], 1, MAX_HIDDEN) and (
        not good["nh_start"] or options["nh_max"] >= options["nh_start"]
    )
    good["seed"] = _is_count(options["seed"], 0)
    good["algorithm"] = isinstance(options["algorithm"], str) and options["algorithm"] in (
        "scg",
        "lm",
    )

    def call():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return nh_search(*(value for value, _ in arrays_given.values()), **options)

    if all(good.values()):
        result = call()
        assert np.isfinite(result.best.predict(GOOD_X)).all()
        assert np.isfinite(result.curve["val_mae_mean"].to_numpy()).all()
        _count("nh_search", "searched")
        return
    names = set().union(*({n, *ARRAY_NAMES.get(n, ())} for n, ok in good.items() if not ok))
    if not good["nh_max"]:
        names |= {"nh_start"}  # nh_max below nh_start names them both
    _refused("nh_search", call, names)


# ---------------------------------------------------------------------------------------------
# dynamics.trim, linearize, modes


def _transport():
    """A 737-class stability-derivative model (tests/dynamics/test_trim.py's), analytic and fast."""
    from vehicle_assets.dynamics import MassProperties, StabilityDerivativeAero, Vehicle
    from vehicle_assets.dynamics.eom import StandardAtmosphere
    from vehicle_assets.testing.stand_ins import SimplePropulsion

    aero = StabilityDerivativeAero(
        S_ref_ft2=1300.0,
        c_ref_ft=13.0,
        b_ref_ft=112.0,
        CL_ref=0.45,
        CD_ref=0.026,
        alpha_ref_rad=math.radians(2.0),
        CL_alpha=5.6,
        CL_q=7.0,
        CL_de=0.40,
        CL_alphadot=2.5,
        Cm_ref=0.02,
        Cm_alpha=-1.3,
        Cm_q=-22.0,
        Cm_alphadot=-7.0,
        Cm_de=-1.25,
        induced_drag_factor=0.045,
        CY_beta=-0.85,
        Cl_beta=-0.18,
        Cl_p=-0.42,
        Cl_r=0.15,
        Cl_da=-0.06,
        Cl_dr=0.01,
        Cn_beta=0.16,
        Cn_p=-0.04,
        Cn_r=-0.22,
        Cn_da=-0.004,
        Cn_dr=-0.10,
        CL_max=1.6,
    )
    mass = MassProperties(150_000.0, 1.0e6, 2.5e6, 3.3e6, 5.0e4)
    return Vehicle(
        aero, SimplePropulsion(50_000.0, density_exponent=0.8), mass, StandardAtmosphere()
    )


VEHICLE = _transport()
GOOD_SPEEDS, GOOD_ALTITUDES, GOOD_GAMMAS = (450.0, 550.0), (5000.0, 20000.0), (0.0, 0.03)


@cache
def _trimmed(speed: float, altitude: float, gamma: float):
    """The trim of a good condition, computed once per condition (a good trim is ~0.1 s)."""
    outcome, point = _trim_outcome(speed, altitude, gamma, None)
    assert outcome == "trimmed", point
    return point


TRIM_VALUE = st.one_of(  # finite values from a short list: each good condition is trimmed once
    st.sampled_from(
        [math.nan, math.inf, -math.inf, None, "abc", "120", "", True, {"value": 1.0}, []]
    ),
    st.sampled_from([-500.0, 0.0, 2e5, 1e300, -1e300, 4.0, 1.2, [500.0], np.float64(np.nan)]),
    st.text(max_size=3),
    st.just(np.array([500.0, 600.0])),
)


@cache
def _trim_outcome(speed: float, altitude: float, gamma: float, bank: float | None):
    """("trimmed", point) or ("refused", error) of one condition of good numbers, computed once."""
    from vehicle_assets.dynamics import TrimError, trim

    try:
        return "trimmed", trim(
            VEHICLE, speed_fps=speed, altitude_ft=altitude, gamma_rad=gamma, bank_rad=bank
        )
    except TrimError as failure:
        return "refused", failure


def _is_real(value: object) -> bool:
    return (
        isinstance(value, (int, float, np.floating, np.integer))
        and not isinstance(value, (bool, np.bool_))
        and math.isfinite(float(value))
    )


@fuzz(1000)
@given(
    st.one_of(st.sampled_from(GOOD_SPEEDS), TRIM_VALUE),
    st.one_of(st.sampled_from(GOOD_ALTITUDES), TRIM_VALUE),
    st.one_of(st.sampled_from(GOOD_GAMMAS), TRIM_VALUE),
    st.one_of(st.none(), st.none(), st.sampled_from([0.3, -0.5, 2.0]), TRIM_VALUE),
)
def test_trim_trims_or_names_why(speed, altitude, gamma, bank):
    from vehicle_assets.dynamics import TrimError, trim

    given_ = {"speed_fps": speed, "altitude_ft": altitude, "gamma_rad": gamma}
    if bank is not None:
        given_["bank_rad"] = bank
    given_ = {  # a one-element list is one number
        n: v[0] if isinstance(v, list) and len(v) == 1 else v for n, v in given_.items()
    }
    real = {name: _is_real(value) for name, value in given_.items()}
    inside = {  # the rules a finite number must keep (the standard atmosphere: 0-105,000 ft)
        "speed_fps": lambda v: v > 0,
        "altitude_ft": lambda v: 0 <= v <= 105_000,
        "gamma_rad": lambda v: abs(v) < math.pi / 2,
        "bank_rad": lambda v: abs(v) < math.pi / 2,
    }
    bad = {n for n, v in given_.items() if not real[n] or not inside[n](float(v))}
    if bad:
        errors = (ValueError,) if not all(real.values()) else (TrimError,)
        _refused("trim", lambda: trim(VEHICLE, **given_), bad, errors)
        return
    outcome, value = _trim_outcome(
        *(float(given_[n]) for n in ("speed_fps", "altitude_ft", "gamma_rad")),
        None if bank is None else float(given_["bank_rad"]),
    )
    if outcome == "refused":  # good numbers that cannot be trimmed: a physical reason
        assert isinstance(value, TrimError) and str(value)
        _count("trim", "named error")
        return
    assert np.isfinite(value.state).all() and np.isfinite(value.controls).all()
    assert value.force_residual < 1e-6 and 0.0 <= value.controls[3] <= 1.0
    _count("trim", "trimmed")


class _Point:
    """A stand-in trim point: any .state and .controls."""

    def __init__(self, state, controls):
        self.state, self.controls = state, controls


@st.composite
def points(draw):
    """(point, names of its bad parts or set())."""
    good = _trimmed(GOOD_SPEEDS[0], GOOD_ALTITUDES[0], GOOD_GAMMAS[0])
    action = draw(st.sampled_from(["good", "good", "none", "state", "controls", "shape", "text"]))
    if action == "good":
        return good, set()
    if action == "none":
        return None, {"point"}
    if action == "text":
        return "abc", {"point"}
    state, controls = good.state.astype(object), good.controls.astype(object)
    if action == "shape":
        which = draw(st.sampled_from(["state", "controls"]))
        shortened = (state if which == "state" else controls)[: draw(st.integers(0, 2))]
        return (
            _Point(shortened, controls) if which == "state" else _Point(state, shortened),
            {which},
        )
    value = draw(st.one_of(NASTY, st.floats(allow_nan=True, allow_infinity=True)))
    target = state if action == "state" else controls
    target[draw(st.integers(0, len(target) - 1))] = value
    if _is_real(value):
        return _Point(state.astype(float), controls.astype(float)), set()
    return _Point(state, controls), {action}


@fuzz(1000)
@given(points(), st.one_of(st.sampled_from(["autograd", "central"]), NASTY))
def test_linearize_names_a_bad_point_or_gives_finite_matrices(case, method):
    from vehicle_assets.dynamics import linearize

    point, bad = case
    if method not in ("autograd", "central"):
        bad = bad | {"method"}
    if bad:
        _refused("linearize", lambda: linearize(VEHICLE, point, method=method), bad)
        return
    try:
        lin = linearize(VEHICLE, point, method=method)
    except ValueError as error:  # a finite point the model cannot evaluate (no airspeed, say)
        assert names_one_of(str(error), {"state", "speed"}), error
        _count("linearize", "named error")
        return
    assert lin.A.shape == (12, 12) and lin.B.shape == (12, 4)
    assert np.isfinite(lin.A).all() and np.isfinite(lin.B).all()
    _count("linearize", "linearised")


NOT_A_NUMBER = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, None, "120", "", True, False, {"v": 1.0}, []]),
    st.text(max_size=3),
)


class _Linearization:
    def __init__(self, A, state):
        self.A, self.state = A, state


@lru_cache(maxsize=1)
def _good_linearization():
    from vehicle_assets.dynamics import linearize

    return linearize(VEHICLE, _trimmed(GOOD_SPEEDS[0], GOOD_ALTITUDES[0], GOOD_GAMMAS[0]))


@st.composite
def linearizations(draw):
    good = _good_linearization()
    action = draw(
        st.sampled_from(["good", "perturbed", "none", "A", "state", "shape", "speed", "cell"])
    )
    if action == "good":
        return good, set()
    if action == "none":
        return None, {"lin"}
    A, state = good.A.copy(), good.state.copy()
    if action == "perturbed":
        A[draw(st.integers(0, 7)), draw(st.integers(0, 7))] += draw(st.floats(-1.0, 1.0))
        return _Linearization(A, state), set()
    if action == "shape":
        return _Linearization(A[: draw(st.integers(0, 11))], state), {"A"}
    if action == "speed":
        state[:3] = 0.0
        return _Linearization(A, state), {"state", "speed"}
    if action == "cell":  # any cell of A or the state set to a value that is not a number
        which = draw(st.sampled_from(["A", "state"]))
        target = (A if which == "A" else state).astype(object)
        target.flat[draw(st.integers(0, target.size - 1))] = draw(NOT_A_NUMBER)
        return _Linearization(*((target, state) if which == "A" else (A, target))), {which}
    target = A if action == "A" else state
    target.flat[draw(st.integers(0, target.size - 1))] = draw(
        st.sampled_from([math.nan, math.inf, -math.inf])
    )
    return _Linearization(A, state), {action}


@fuzz(1000)
@given(linearizations())
def test_modes_names_a_bad_linearization_or_gives_finite_roots(case):
    from vehicle_assets.dynamics import modes

    lin, bad = case
    if bad:
        _refused("modes", lambda: modes(lin), bad)
        return
    result = modes(lin)
    for mode in ("short_period", "phugoid", "dutch_roll", "roll", "spiral"):
        root = result[mode]["eigenvalue"]
        assert math.isfinite(root.real) and math.isfinite(root.imag), (mode, root)
    assert math.isfinite(result["short_period"]["wn"])
    _count("modes", "modes")


# ---------------------------------------------------------------------------------------------
# uncertainty.propagate


def _linear(x: np.ndarray) -> np.ndarray:
    return x[:, 0] + 2.0 * x[:, 1]


MODELS = {
    "linear": (_linear, True),
    "nan_everywhere": (lambda x: np.full(len(x), np.nan), False),
    "wrong_length": (lambda x: _linear(x)[:-1], False),
    "text": (lambda x: np.full(len(x), "abc"), False),
    "none": (lambda x: None, False),
    "not_callable": ("abc", False),
}


@lru_cache(maxsize=1)
def _distributions():
    import chaospy

    two = chaospy.J(chaospy.Uniform(0.0, 1.0), chaospy.Uniform(-1.0, 1.0))
    return {"good": (two, True), "one_variable": (chaospy.Uniform(0.0, 1.0), False)}


@fuzz(1000)
@given(
    st.sampled_from(
        ["linear"] * 6 + ["nan_everywhere", "wrong_length", "text", "none", "not_callable"]
    ),
    st.sampled_from(["good"] * 4 + ["one_variable", "abc", "none"]),
    st.fixed_dictionaries(
        {
            "order": st.one_of(st.just(1), NASTY_COUNT, st.integers(-2, 0)),
            "rule": st.one_of(st.sampled_from(["sobol", "lhs"]), NASTY),
            "seed": st.one_of(st.integers(0, 3), NASTY),
            "mc_samples": st.one_of(st.just(0), st.just(16), NASTY_COUNT, st.integers(1, 9)),
            "oversampling": st.one_of(st.just(3.0), NASTY),
            "max_excluded_fraction": st.one_of(st.just(0.2), NASTY),
        }
    ),
)
def test_propagate_expands_or_names_the_bad_argument(model_name, distribution_name, options):
    from vehicle_assets.uncertainty import propagate
    from vehicle_assets.uncertainty.propagation import (
        MAX_ORDER,
        MAX_OVERSAMPLING,
        MAX_SAMPLES,
        RULES,
    )

    model, model_good = MODELS[model_name]
    distribution, distribution_good = _distributions().get(
        distribution_name, (None if distribution_name == "none" else "abc", False)
    )
    good = {
        "model": model_good,
        "distribution": distribution_good,
        "order": _is_count(options["order"], 1, MAX_ORDER),
        "rule": isinstance(options["rule"], str) and options["rule"] in RULES,
        "seed": _is_count(options["seed"], 0),
        "mc_samples": _is_count(options["mc_samples"], 0, MAX_SAMPLES)
        and not 0 < options["mc_samples"] < 10,
        "oversampling": _is_real(options["oversampling"])
        and 1.0 <= options["oversampling"] <= MAX_OVERSAMPLING,
        "max_excluded_fraction": _is_real(options["max_excluded_fraction"])
        and 0.0 <= options["max_excluded_fraction"] < 1.0,
    }

    def call():
        return propagate(model, distribution, **options)

    if all(good.values()):
        result = call()
        assert result.mean == pytest.approx([0.5], abs=1e-9)  # E[x0 + 2 x1], x1 ~ U(-1, 1)
        assert np.isfinite(result.std).all() and np.isfinite(result.sobol_total).all()
        _count("propagate", "expanded")
        return
    names = {n for n, ok in good.items() if not ok}
    if not good["model"]:
        names |= {"output", "shape", "samples"}  # a model's bad answer: named by what it gave
    _refused("propagate", call, names)


# ---------------------------------------------------------------------------------------------
# the aircraft config file


@lru_cache(maxsize=1)
def _example() -> dict:
    import tomllib
    from pathlib import Path

    return tomllib.loads(
        (Path(__file__).resolve().parents[2] / "examples" / "table1_150pax.toml").read_text()
    )


def _toml_value(value: object) -> str:
    """`value` in TOML (a minimal writer: what the fuzz puts in a config)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return (
            "nan"
            if math.isnan(value)
            else ("inf" if value > 0 else "-inf")
            if math.isinf(value)
            else repr(value)
        )
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f'"{k}" = {_toml_value(v)}' for k, v in value.items()) + "}"
    raise TypeError(type(value))


def _toml(data: dict) -> str:
    """A config mapping (top-level values, tables, the sample_sizes profiles) as TOML text."""
    lines = [f'"{k}" = {_toml_value(v)}' for k, v in data.items() if not isinstance(v, dict)]
    for key, table in data.items():
        if not isinstance(table, dict):
            continue
        subtables = {k: v for k, v in table.items() if isinstance(v, dict)}
        lines.append(f'["{key}"]')
        lines += [f'"{k}" = {_toml_value(v)}' for k, v in table.items() if k not in subtables]
        for name, values in subtables.items():
            lines.append(f'["{key}"."{name}"]')
            lines += [f'"{k}" = {_toml_value(v)}' for k, v in values.items()]
    return "\n".join(lines) + "\n"


CONFIG_NASTY = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, "abc", "", True, 1e300, -1e300, -1.0, 0, []]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**12), 10**12),
    st.lists(st.floats(-1e3, 1e3), max_size=3),
    st.just({"x": 1.0}),
)


@st.composite
def configs(draw):
    """(TOML text, the key path changed or None): the example with one key set, dropped or
    added."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in _example().items()}
    data["sample_sizes"] = {k: dict(v) for k, v in data["sample_sizes"].items()}
    action = draw(st.sampled_from(["set", "set", "set", "drop", "add", "garbage"]))
    if action == "garbage":
        return draw(st.sampled_from(["= 1", "[design_variables", "x = [1,", "\x00"])), None, action
    table = draw(st.sampled_from([None, *(k for k, v in data.items() if isinstance(v, dict))]))
    where = data if table is None else data[table]
    if table == "sample_sizes":
        profile = draw(st.sampled_from(list(where)))
        where, table = where[profile], f"sample_sizes.{profile}"
    if action == "add":
        key = draw(st.sampled_from(["wing_area_ft2", "x", "Mach"]))
    else:
        key = draw(st.sampled_from(sorted(k for k in where if not isinstance(where[k], dict))))
    path = key if table is None else f"{table}.{key}"
    if action == "drop":
        where.pop(key)
    else:
        where[key] = draw(CONFIG_NASTY)
    return _toml(data), path, action


@fuzz(1000)
@given(configs())
def test_the_config_file_loads_or_names_the_key(case):
    from vehicle_assets import aircraft

    text, path, action = case
    try:
        config = aircraft.loads(text, path="fuzzed.toml")
    except aircraft.AircraftConfigError as error:
        message = str(error)
        assert "fuzzed.toml" in message, message
        if action == "garbage":
            assert "not valid TOML" in message
        else:
            leaf = path.rsplit(".", 1)[-1]
            assert leaf in message or path.split(".")[0] in message, (message, path)
        _count("aircraft config", "named error")
        return
    assert action in ("set", "drop"), (action, path)  # an unknown key is never accepted
    content = config.content()
    for table in ("design_variables", "baseline", "fixed", "mission", "operating_variables"):
        values = np.asarray([v for v in _flat(content[table])], dtype=float)
        assert np.isfinite(values).all(), (table, content[table])
    _count("aircraft config", "loaded")


def _flat(table: dict) -> list[float]:
    out: list[float] = []
    for value in table.values():
        out += list(value) if isinstance(value, (list, tuple)) else [value]
    return out


def test_a_config_file_is_read_and_checked_by_path(tmp_path):
    """load(path) gives loads' answer for the file's text, and names a missing file."""
    from vehicle_assets import aircraft

    bad = tmp_path / "bad.toml"
    bad.write_text('[baseline]\nwing_span_ft = "abc"\n')
    with pytest.raises(aircraft.AircraftConfigError, match=r"baseline.wing_span_ft = 'abc'"):
        aircraft.load(bad)
    with pytest.raises(aircraft.AircraftConfigError, match="no aircraft config file"):
        aircraft.load(tmp_path / "missing.toml")
