"""The design space of the 150-passenger transport: Table 1 of Scharl & Mavris (AIAA 2001-4373).

Design variables are the paper's Table 1 geometric variables; operating variables are its flight
conditions and control deflections plus our extensions (body rates, throttle, altitude to the
engine deck's ceiling). Fixed parameters describe everything the paper held constant: the
150-passenger fuselage, thickness ratios, dihedral, the vertical-tail taper and sweep, the control
surfaces' span and chord fractions, and the nacelles.
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
from scipy.stats import qmc


class DesignSpaceError(ValueError):
    """A design or condition value that is missing, non-numeric, non-finite or out of range."""


@dataclass(frozen=True)
class Variable:
    """A sampled variable with its allowed range."""

    name: str
    low: float
    high: float
    unit: str
    symbol: str
    description: str

    def contains(self, value: float) -> bool:
        return self.low <= value <= self.high


@dataclass(frozen=True)
class Parameter:
    """A quantity held fixed across the design space."""

    name: str
    value: float
    unit: str
    description: str


def _variables(rows: Iterable[tuple[str, float, float, str, str, str]]) -> dict[str, Variable]:
    return {row[0]: Variable(*row) for row in rows}


DESIGN_VARIABLES: dict[str, Variable] = _variables(
    [
        (
            "wing_position",
            0.30,
            0.55,
            "fraction of fuselage length",
            "Xw",
            "x of the wing root leading edge from the nose, as a fraction of fuselage length",
        ),
        ("wing_root_chord_ft", 18.0, 25.0, "ft", "Crw", "wing root chord at the centreline"),
        ("wing_tip_chord_ft", 3.0, 7.5, "ft", "Ctw", "wing tip chord"),
        ("wing_span_ft", 100.0, 140.0, "ft", "bw", "wing span, tip to tip"),
        ("wing_sweep_deg", 28.0, 40.0, "deg", "Lw", "wing leading-edge sweep"),
        (
            "htail_position",
            0.65,
            0.82,
            "fraction of fuselage length",
            "XH",
            "x of the horizontal tail root leading edge, as a fraction of fuselage length",
        ),
        ("htail_root_chord_ft", 9.0, 15.0, "ft", "CrH", "horizontal tail root chord"),
        ("htail_tip_chord_ft", 1.5, 5.0, "ft", "CtH", "horizontal tail tip chord"),
        ("htail_span_ft", 38.0, 50.0, "ft", "bH", "horizontal tail span, tip to tip"),
        ("htail_sweep_deg", 35.0, 40.0, "deg", "LH", "horizontal tail leading-edge sweep"),
        (
            "vtail_position",
            0.70,
            0.80,
            "fraction of fuselage length",
            "XV",
            "x of the vertical tail root leading edge, as a fraction of fuselage length",
        ),
        ("vtail_root_chord_ft", 18.0, 21.0, "ft", "CrV", "vertical tail root chord"),
        ("vtail_span_ft", 16.0, 18.0, "ft", "bV", "vertical tail height, root to tip"),
    ]
)
"""Table 1's geometric variables (reference/table1_design_space.csv), with the paper's ranges."""

OPERATING_VARIABLES: dict[str, Variable] = _variables(
    [
        (
            "mach",
            0.0,
            0.9,
            "-",
            "M",
            "free-stream Mach number; friction drag is sampled from 0.1 (its Reynolds number "
            "vanishes at Mach 0)",
        ),
        (
            "altitude_ft",
            0.0,
            43000.0,
            "ft",
            "h",
            "pressure altitude; Table 1 stops at 30,000 ft, we extend it to the engine deck's "
            "43,000 ft ceiling so that a 35,000 ft cruise lies inside the model",
        ),
        ("alpha_deg", -15.0, 15.0, "deg", "alpha", "angle of attack"),
        ("beta_deg", -5.0, 5.0, "deg", "beta", "angle of sideslip"),
        ("flap_deg", 0.0, 40.0, "deg", "df", "trailing-edge flap, trailing edge down positive"),
        ("elevator_deg", -20.0, 20.0, "deg", "de", "elevator, trailing edge down positive"),
        (
            "aileron_deg",
            -20.0,
            20.0,
            "deg",
            "da",
            "aileron, positive = right aileron trailing edge down, left up",
        ),
        ("rudder_deg", -30.0, 30.0, "deg", "dr", "rudder, positive = trailing edge left"),
        (
            "p_hat",
            -0.10,
            0.10,
            "-",
            "pb/2V",
            "non-dimensional roll rate. 0.10 bounds the wing-tip helix angle of a transport: "
            "MIL-F-8785C's Class III roll requirement (30 deg in 2.5-3.0 s) at approach speed "
            "gives "
            "p b/2V of about 0.05-0.07, and 0.10 leaves room for gusts and upsets",
        ),
        (
            "q_hat",
            -0.03,
            0.03,
            "-",
            "qc/2V",
            "non-dimensional pitch rate. A 2.5 g pull-up at 230 ft/s with c = 14 ft gives "
            "q c/2V of about 0.02; 0.03 covers it",
        ),
        (
            "r_hat",
            -0.05,
            0.05,
            "-",
            "rb/2V",
            "non-dimensional yaw rate. A 30 deg bank coordinated turn at approach speed gives "
            "r b/2V near 0.02 and a dutch-roll oscillation of 5 deg sideslip stays below 0.03; "
            "0.05 covers both",
        ),
        ("throttle", 0.0, 1.0, "-", "PLA", "throttle, idle (0) to maximum thrust (1)"),
    ]
)
"""Flight conditions and control deflections: Table 1's operating rows plus our extensions."""

FIXED_PARAMETERS: dict[str, Parameter] = {
    p.name: p
    for p in [
        Parameter("passengers", 150.0, "-", "design passenger count, two-class"),
        Parameter(
            "fuselage_length_ft",
            125.0,
            "ft",
            "737-800 / A320 class: 737-800 fuselage 124.8 ft, A320 123.2 ft",
        ),
        Parameter(
            "fuselage_diameter_ft",
            12.5,
            "ft",
            "equivalent circular diameter: 737 12.3 ft wide, A320 13.0 ft",
        ),
        Parameter("fuselage_nose_length_ft", 20.0, "ft", "ogive nose to the constant section"),
        Parameter("fuselage_tail_length_ft", 38.0, "ft", "tail cone from the constant section"),
        Parameter("wing_z_ft", 3.5, "ft", "wing root below the fuselage axis (z down): a low wing"),
        Parameter("wing_dihedral_deg", 5.0, "deg", "737-800 wing dihedral is 6 deg"),
        Parameter("wing_thickness_ratio", 0.12, "-", "mean t/c of the wing (root 0.15, tip 0.10)"),
        Parameter("wing_twist_deg", -3.0, "deg", "tip washout, linear in span"),
        Parameter(
            "wing_camber_cl0",
            0.25,
            "-",
            "two-dimensional zero-alpha lift coefficient of the wing sections (supercritical "
            "section camber); the vortex lattice applies it as a zero-lift angle",
        ),
        Parameter("htail_z_ft", 2.0, "ft", "horizontal tail root above the fuselage axis (z up)"),
        Parameter("htail_dihedral_deg", 7.0, "deg", "737-800 tailplane dihedral"),
        Parameter("htail_thickness_ratio", 0.10, "-", "horizontal tail t/c"),
        Parameter("htail_incidence_deg", -1.5, "deg", "fixed stabiliser incidence"),
        Parameter("vtail_z_ft", 5.0, "ft", "vertical tail root above the fuselage axis"),
        Parameter("vtail_taper", 0.32, "-", "vertical tail tip chord / root chord"),
        Parameter("vtail_sweep_deg", 40.0, "deg", "vertical tail leading-edge sweep"),
        Parameter("vtail_thickness_ratio", 0.11, "-", "vertical tail t/c"),
        Parameter("flap_eta_inner", 0.10, "-", "flap inner edge, fraction of wing semispan"),
        Parameter("flap_eta_outer", 0.60, "-", "flap outer edge, fraction of wing semispan"),
        Parameter("flap_chord_fraction", 0.30, "-", "flap chord / local wing chord"),
        Parameter("aileron_eta_inner", 0.70, "-", "aileron inner edge, fraction of semispan"),
        Parameter("aileron_eta_outer", 0.95, "-", "aileron outer edge, fraction of semispan"),
        Parameter("aileron_chord_fraction", 0.25, "-", "aileron chord / local wing chord"),
        Parameter("elevator_eta_inner", 0.05, "-", "elevator inner edge, fraction of semispan"),
        Parameter("elevator_eta_outer", 0.95, "-", "elevator outer edge, fraction of semispan"),
        Parameter("elevator_chord_fraction", 0.30, "-", "elevator chord / local tail chord"),
        Parameter("rudder_eta_inner", 0.05, "-", "rudder lower edge, fraction of tail height"),
        Parameter("rudder_eta_outer", 0.90, "-", "rudder upper edge, fraction of tail height"),
        Parameter("rudder_chord_fraction", 0.32, "-", "rudder chord / local fin chord"),
        Parameter("engines", 2.0, "-", "wing-mounted turbofans"),
        Parameter("nacelle_eta", 0.34, "-", "nacelle spanwise station, fraction of semispan"),
        Parameter("nacelle_length_ft", 15.0, "ft", "CFM56-7 class nacelle length"),
        Parameter("nacelle_diameter_ft", 6.9, "ft", "CFM56-7 class nacelle diameter"),
    ]
}
"""Everything Table 1 leaves fixed, with the source or reason of each value."""

_BASELINE: dict[str, float] = {
    "wing_position": 0.32,
    "wing_root_chord_ft": 20.0,
    "wing_tip_chord_ft": 4.0,
    "wing_span_ft": 112.0,
    "wing_sweep_deg": 30.0,
    "htail_position": 0.78,
    "htail_root_chord_ft": 12.0,
    "htail_tip_chord_ft": 4.0,
    "htail_span_ft": 46.0,
    "htail_sweep_deg": 36.0,
    "vtail_position": 0.80,
    "vtail_root_chord_ft": 21.0,
    "vtail_span_ft": 18.0,
}


def baseline() -> dict[str, float]:
    """The 150-passenger baseline: a 737-800/A320-class layout inside Table 1's ranges.

    Wing 1,344 ft^2 and 112 ft span (737-800: 1,341 ft^2, 112.6 ft), horizontal tail 368 ft^2
    (737-800: 353 ft^2), vertical tail 250 ft^2 at the top of all three of Table 1's fin ranges:
    they cap it below the 737-800's 285 ft^2. With the fin on the body (DATCOM 5.3.1.1 in
    physics.aero) its Cn_beta at Mach 0.78 is about +0.34/rad against the body's -0.08/rad.
    The wing root leading edge at 0.32 of the fuselage length puts the sized CG near 20 % of the
    MAC, inside the 15-30 % band of transports; at 0.40 it would lie ahead of the MAC.
    """
    return dict(_BASELINE)


def fixed(name: str) -> float:
    """The value of a fixed parameter."""
    return FIXED_PARAMETERS[name].value


def variable(name: str) -> Variable:
    """A design or operating variable by name."""
    if name in DESIGN_VARIABLES:
        return DESIGN_VARIABLES[name]
    if name in OPERATING_VARIABLES:
        return OPERATING_VARIABLES[name]
    raise DesignSpaceError(
        f"unknown variable {name!r}; known: "
        f"{sorted(DESIGN_VARIABLES) + sorted(OPERATING_VARIABLES)}"
    )


def _as_finite_number(name: str, value: object, var: Variable) -> float:
    allowed = f"allowed range [{var.low:g}, {var.high:g}] {var.unit}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real | np.number):
        raise DesignSpaceError(f"{name} = {value!r} is not a number ({allowed})")
    number = float(value)
    if not math.isfinite(number):
        raise DesignSpaceError(f"{name} = {number} is not finite ({allowed})")
    if not var.contains(number):
        raise DesignSpaceError(f"{name} = {number:g} is outside the {allowed}")
    return number


def validate(
    point: Mapping[str, object], required: Sequence[str] | None = None
) -> dict[str, float]:
    """Check a design or condition and return it as floats.

    Every key must be a known variable, numeric, finite and inside its range; every name in
    `required` (default: all design variables) must be present. Raises `DesignSpaceError`
    naming the variable, its value and the allowed range.
    """
    if not isinstance(point, Mapping):
        raise DesignSpaceError(
            f"a design point must be a mapping of names to values, got {point!r}"
        )
    required = list(DESIGN_VARIABLES) if required is None else list(required)
    for name in required:
        if name not in point:
            var = variable(name)
            raise DesignSpaceError(
                f"{name} is missing (allowed range [{var.low:g}, {var.high:g}] {var.unit})"
            )
    return {name: _as_finite_number(name, value, variable(name)) for name, value in point.items()}


def check_names(names: Iterable[object], allowed: Sequence[str], what: str, where: str) -> None:
    """Refuse the first name outside `allowed` (a misspelt column, condition key, mesh surface or
    friction component): DesignSpaceError naming where it came from, the name and the allowed
    ones."""
    for name in names:
        if name not in allowed:
            raise DesignSpaceError(
                f"{where}: unknown {what} {name!r}; allowed: {', '.join(allowed)}"
            )


def check_columns(frame: object, role: str = "frame", allowed: Sequence[str] | None = None) -> None:
    """Refuse a frame whose columns cannot be read by name: not a DataFrame, a duplicated
    column, or (where `allowed` is given) a column outside `allowed`. Raises DesignSpaceError
    naming the column and the rule; `role` says which argument the frame is."""
    if not isinstance(frame, pd.DataFrame):
        raise DesignSpaceError(f"{role} must be a pandas DataFrame, got {type(frame).__name__}")
    duplicated = frame.columns[frame.columns.duplicated()]
    if len(duplicated):
        raise DesignSpaceError(
            f"{role} has the column {duplicated[0]!r} more than once; each column must be unique"
        )
    if allowed is not None:
        check_names(frame.columns, allowed, "column", role)


def _missing(value: object) -> bool:
    """Whether a frame cell shows a missing value (None, NaN, pd.NA, NaT); a list, tuple,
    mapping or array in a cell is present (and not a number)."""
    if isinstance(value, list | tuple | dict | set | np.ndarray | pd.Series):
        return False
    return bool(pd.isna(value))


def non_numeric_rows(column: pd.Series) -> np.ndarray:
    """True where a column holds a present value that `validate` would call not a number: a
    boolean, a string or any other non-real object (missing values, None and NaN, are not)."""
    if column.dtype == bool:
        return np.ones(len(column), dtype=bool)
    if column.dtype.kind in "iuf":
        return np.zeros(len(column), dtype=bool)
    raw = column.to_numpy(dtype=object)
    return np.array(
        [
            not _missing(value)
            and (isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real))
            if not isinstance(value, np.number)
            else False
            for value in raw
        ],
        dtype=bool,
    )


def check_frame(frame: pd.DataFrame, required: Sequence[str]) -> pd.Series:
    """Per-row failure reasons of a frame of cases ('' where the row is valid).

    The batched twin of `validate`: rows are flagged, not raised on, so that a run keeps every
    case with its reason; booleans and strings are not numbers here either. A frame with a
    duplicated column raises DesignSpaceError (`check_columns`).
    """
    check_columns(frame)
    reasons = pd.Series("", index=frame.index, dtype=object)
    for name in required:
        var = variable(name)
        allowed = f"allowed range [{var.low:g}, {var.high:g}] {var.unit}"
        if name not in frame.columns:
            reasons[:] = reasons.where(reasons != "", f"{name} is missing ({allowed})")
            continue
        not_a_number = non_numeric_rows(frame[name])
        values = pd.to_numeric(frame[name].where(~not_a_number), errors="coerce").to_numpy(
            dtype=float
        )
        was_nan = frame[name].isna().to_numpy() & ~not_a_number
        open_rows = (reasons == "").to_numpy()
        messages = {
            "non_numeric": open_rows & np.isnan(values) & ~was_nan,
            "non_finite": open_rows & ~np.isfinite(values) & ~(np.isnan(values) & ~was_nan),
            "out_of_range": open_rows
            & np.isfinite(values)
            & ((values < var.low) | (values > var.high)),
        }
        raw = frame[name].to_numpy()
        for row in np.flatnonzero(messages["non_numeric"]):
            reasons.iat[row] = f"{name} = {raw[row]!r} is not a number ({allowed})"
        for row in np.flatnonzero(messages["non_finite"]):
            reasons.iat[row] = f"{name} = {values[row]} is not finite ({allowed})"
        for row in np.flatnonzero(messages["out_of_range"]):
            reasons.iat[row] = f"{name} = {values[row]:g} is outside the {allowed}"
    return reasons


def _checked_bounds(
    bounds: Mapping[str, tuple[float, float]] | None, names: Sequence[str]
) -> dict[str, tuple[float, float]]:
    """Sampling bounds as {name: (low, high)} floats: a mapping of sampled names to pairs of
    real numbers; raises DesignSpaceError naming the variable and the rule otherwise."""
    if bounds is None:
        return {}
    if not isinstance(bounds, Mapping):
        raise DesignSpaceError(f"bounds = {bounds!r} must map sampled names to (low, high)")
    check_names(bounds, list(names), "variable (not sampled)", "bounds")
    checked = {}
    for name, pair in bounds.items():
        values = tuple(pair) if isinstance(pair, Sequence) and not isinstance(pair, str) else ()
        if len(values) != 2 or not all(
            isinstance(v, numbers.Real | np.number) and not isinstance(v, bool | np.bool_)
            for v in values
        ):
            raise DesignSpaceError(
                f"sampling bounds of {name} = {pair!r} must be a (low, high) pair of numbers"
            )
        checked[name] = (float(values[0]), float(values[1]))
    return checked


def sample(
    n: int,
    names: Sequence[str] | None = None,
    method: str = "random",
    seed: int = 0,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> pd.DataFrame:
    """Draw `n` points of the named variables (default: all design variables).

    `method` is "random" (the paper's plain random sampling), "lhs" (Latin hypercube) or "sobol"
    (scrambled Sobol); the same seed gives the same frame. `bounds` narrows a variable's sampling
    range inside its allowed range (friction drag samples Mach from 0.1).
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise DesignSpaceError(f"n = {n!r} must be a positive integer")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise DesignSpaceError(f"seed = {seed!r} must be a non-negative integer")
    names = list(DESIGN_VARIABLES) if names is None else list(names)
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise DesignSpaceError(f"names lists {repeated[0]!r} more than once; each must be unique")
    bounds = _checked_bounds(bounds, names)
    lows, highs = [], []
    for name in names:
        var = variable(name)
        low, high = bounds.get(name, (var.low, var.high))
        if not (var.low <= low <= high <= var.high):
            raise DesignSpaceError(
                f"sampling bounds of {name} ({low:g}, {high:g}) must lie inside the allowed range "
                f"[{var.low:g}, {var.high:g}] {var.unit}"
            )
        lows.append(low)
        highs.append(high)
    d = len(names)
    if method == "random":
        unit = np.random.default_rng(seed).random((n, d))
    elif method == "lhs":
        unit = qmc.LatinHypercube(d=d, seed=seed).random(n)
    elif method == "sobol":
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            unit = qmc.Sobol(d=d, scramble=True, seed=seed).random(n)
    else:
        raise DesignSpaceError(f"method = {method!r} must be one of 'random', 'lhs', 'sobol'")
    values = qmc.scale(unit, lows, highs) if d else unit
    return pd.DataFrame(values, columns=names)


_DESIGN_NAMES = list(DESIGN_VARIABLES)
_LONGITUDINAL_DESIGN = _DESIGN_NAMES[:10]
_LATERAL_DESIGN = _DESIGN_NAMES[:10] + ["vtail_root_chord_ft", "vtail_span_ft"]

CASE_VARIABLES: dict[str, list[str]] = {
    "longitudinal_aero": _LONGITUDINAL_DESIGN
    + ["mach", "alpha_deg", "flap_deg", "elevator_deg", "q_hat"],
    "lateral_aero": _LATERAL_DESIGN
    + [
        "mach",
        "alpha_deg",
        "beta_deg",
        "flap_deg",
        "elevator_deg",
        "aileron_deg",
        "rudder_deg",
        "p_hat",
        "r_hat",
    ],
    "friction_drag": _DESIGN_NAMES + ["mach", "altitude_ft"],
    "sizing": _DESIGN_NAMES,
    "propulsion": ["mach", "altitude_ft", "throttle"],
}
"""The variables each kind of disciplinary case varies: Table 1's columns plus the body rates
(q_hat for the longitudinal set, p_hat and r_hat for the lateral set); everything else is held at
the baseline design and at zero rates and deflections."""

FRICTION_MIN_MACH = 0.1
"""Friction drag is sampled from Mach 0.1: its Reynolds number vanishes at Mach 0."""

CASE_SAMPLING_BOUNDS: dict[str, dict[str, tuple[float, float]]] = {
    "friction_drag": {"mach": (0.1, 0.9), "altitude_ft": (0.0, 43000.0)},
}

METAMODEL_INPUTS: dict[str, list[str]] = {
    **{output: CASE_VARIABLES["longitudinal_aero"] for output in ("CL", "CDi", "Cm")},
    **{output: CASE_VARIABLES["lateral_aero"] for output in ("CY", "Cl", "Cn")},
    "CDf": CASE_VARIABLES["friction_drag"],
    **{output: CASE_VARIABLES["propulsion"] for output in ("thrust", "sfc")},
    **{
        output: CASE_VARIABLES["sizing"]
        for output in (
            "empty_weight",
            "fuel_weight",
            "gross_weight",
            "cg_x_ft",
            "Ixx",
            "Iyy",
            "Izz",
            "Ixz",
        )
    },
}
"""Each metamodel's inputs, in the order its network takes them."""


def case_variables(kind: str, extra: Sequence[str] = ()) -> list[str]:
    """The variables `kind`'s cases vary: CASE_VARIABLES[kind] with the design variables `extra`
    added among its design variables, in Table 1's order (then the operating ones)."""
    if kind not in CASE_VARIABLES:
        raise DesignSpaceError(f"case kind {kind!r} is not one of {sorted(CASE_VARIABLES)}")
    check_names(extra, tuple(DESIGN_VARIABLES), "design variable", f"extra variables of {kind}")
    varied = set(CASE_VARIABLES[kind]) | set(extra)
    return [n for n in DESIGN_VARIABLES if n in varied] + [
        n for n in CASE_VARIABLES[kind] if n not in DESIGN_VARIABLES
    ]


def metamodel_inputs(output: str, extra: Sequence[str] = ()) -> list[str]:
    """`output`'s network inputs: METAMODEL_INPUTS[output] with the design variables `extra`
    added among its design inputs, in Table 1's order."""
    base = METAMODEL_INPUTS[output]
    check_names(extra, tuple(DESIGN_VARIABLES), "design variable", f"extra inputs of {output}")
    wanted = set(base) | set(extra)
    return [n for n in DESIGN_VARIABLES if n in wanted] + [
        n for n in base if n not in DESIGN_VARIABLES
    ]


def sample_cases(
    kind: str, n: int, method: str = "random", seed: int = 0, extra: Sequence[str] = ()
) -> pd.DataFrame:
    """`n` cases of a disciplinary run: the kind's variables sampled, the rest at baseline or zero.

    Columns are every design variable, then the operating variables the kind needs, then
    `case_id`; the paper sampled plainly at random, which stays the default. extra: design
    variables varied beyond the paper's columns for this kind (`case_variables`).
    """
    varied = case_variables(kind, extra) if extra else CASE_VARIABLES.get(kind)
    if varied is None:
        raise DesignSpaceError(f"case kind {kind!r} is not one of {sorted(CASE_VARIABLES)}")
    drawn = sample(n, varied, method=method, seed=seed, bounds=CASE_SAMPLING_BOUNDS.get(kind))
    frame = pd.DataFrame(index=range(n))
    if kind != "propulsion":
        for name, value in baseline().items():
            frame[name] = drawn.get(name, value)
    for name in varied:
        if name in OPERATING_VARIABLES:
            frame[name] = drawn[name]
    frame.insert(0, "case_id", np.arange(n))
    return frame


FLIGHT_REGIONS: dict[str, tuple[dict[str, tuple[float, float]], ...]] = {
    "longitudinal_aero": (
        {
            "mach": (0.5, 0.88),
            "alpha_deg": (-2.0, 6.0),
            "flap_deg": (0.0, 2.0),
            "elevator_deg": (-8.0, 4.0),
            "q_hat": (-0.005, 0.005),
        },
        {
            "mach": (0.15, 0.35),
            "alpha_deg": (-2.0, 10.0),
            "flap_deg": (15.0, 40.0),
            "elevator_deg": (-10.0, 4.0),
            "q_hat": (-0.005, 0.005),
        },
    ),
}
"""Where trimmed flight lives inside Table 1's operating ranges, per case kind: clean cruise and
climb (Mach 0.5-0.88, flap 0-2 deg) and flapped approach and take-off (Mach 0.15-0.35, flap
15-40 deg), each at small alpha, elevator and pitch rate. A uniform sample of Table 1 puts about
0.5 % of its cases in the cruise box, so a value network fitted to it spends its accuracy on the
large flap and alpha effects and misses the cruise CDi by about a third (the trim throttle by
0.07, issue 10) and the cruise Cm by enough to move the trim elevator by 1 deg;
`sample_flight_region_cases` adds cases here for the outputs a training profile names
(training_policy.TrainingPolicy.flight_region_outputs)."""
FLIGHT_REGION_CASE_ID_START = 1_000_000
"""The first case_id of the flight-region cases, after any Table 1 sample's ids."""

CLEAN_CRUISE_REGIONS: dict[str, tuple[dict[str, tuple[float, float]], ...]] = {
    "longitudinal_aero": (
        {
            "mach": (0.5, 0.88),
            "alpha_deg": (-2.0, 6.0),
            "flap_deg": (0.0, 0.0),
            "elevator_deg": (-8.0, 4.0),
            "q_hat": (-0.005, 0.005),
        },
    ),
}
"""Clean cruise itself, per case kind: the cruise flight region with the flaps retracted (flap 0,
the edge of Table 1's flap range, where every cruise trim is flown). The flight region spreads its
cases over flap 0-2 deg, and a CDi network trained on them was 4.1 % low at flap 0 and 0.6 % high
at flap 2 (issue 10); `sample_clean_cruise_cases` adds cases here for the outputs a training
profile names (training_policy.TrainingPolicy.clean_cruise_outputs)."""
CLEAN_CRUISE_CASE_ID_START = 2_000_000
"""The first case_id of the clean-cruise cases, after the flight-region cases' ids."""


def _regions_inside(
    kind: str, table: Mapping[str, Sequence[Mapping[str, tuple[float, float]]]], label: str
) -> list[dict[str, tuple[float, float]]]:
    """`kind`'s regions in `table` clipped to the airplane's allowed ranges, less those that lie
    outside them. A range bound is kept where it overlaps its variable's range by more than a
    point, a point bound (low == high) where the point lies inside it. DesignSpaceError names the
    kind and the variables where no region is left."""
    regions = table.get(kind)
    if not regions:
        raise DesignSpaceError(f"case kind {kind!r} has no {label}s; known: {sorted(table)}")
    kept, outside = [], []
    for bounds in regions:
        clipped, empty = {}, []
        for name, (low, high) in bounds.items():
            var = variable(name)
            clipped[name] = (max(low, var.low), min(high, var.high))
            point = low == high
            inside = var.low <= low <= var.high if point else clipped[name][0] < clipped[name][1]
            if not inside:
                empty.append(
                    f"{name} region {bounds[name]} against allowed [{var.low}, {var.high}]"
                )
        if empty:
            outside.extend(empty)
        else:
            kept.append(clipped)
    if not kept:
        raise DesignSpaceError(
            f"no {label} of {kind!r} overlaps the airplane's ranges: {'; '.join(outside)}"
        )
    return kept


def flight_region_bounds(kind: str) -> list[dict[str, tuple[float, float]]]:
    """`kind`'s FLIGHT_REGIONS clipped to the airplane's allowed ranges (an aircraft config may
    narrow them), less the regions that lie outside them: a region whose bound on any variable
    does not overlap that variable's range is left out. DesignSpaceError names the kind and
    the variables where no region is left."""
    return _regions_inside(kind, FLIGHT_REGIONS, "flight region")


def clean_cruise_bounds(kind: str) -> list[dict[str, tuple[float, float]]]:
    """`kind`'s CLEAN_CRUISE_REGIONS inside the airplane's allowed ranges, as
    `flight_region_bounds` clips its flight regions (flap 0 must be an allowed flap)."""
    return _regions_inside(kind, CLEAN_CRUISE_REGIONS, "clean-cruise region")


def _sample_regions(
    kind: str,
    regions: Sequence[Mapping[str, tuple[float, float]]],
    n: int,
    seed: int,
    extra: Sequence[str],
    first_id: int,
) -> pd.DataFrame:
    """`n` cases of `kind` split evenly between `regions`: the design variables sampled over
    Table 1 as in sample_cases (seed + 2 i for region i), the operating variables inside the
    region's bounds (seed + 2 i + 1; a point bound sets its variable), case_id from `first_id`."""
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < len(regions):
        raise DesignSpaceError(
            f"n = {n!r} must be an integer of at least {len(regions)} (one per region)"
        )
    counts = [n // len(regions) + (i < n % len(regions)) for i in range(len(regions))]
    frames = []
    for i, (bounds, count) in enumerate(zip(regions, counts, strict=True)):
        frame = sample_cases(kind, count, seed=seed + 2 * i, extra=extra)
        ranges = {name: b for name, b in bounds.items() if b[0] < b[1]}
        drawn = sample(count, list(ranges), seed=seed + 2 * i + 1, bounds=ranges)
        for name, (low, _) in bounds.items():
            frame[name] = drawn[name].to_numpy() if name in ranges else float(low)
        frames.append(frame)
    out = pd.concat(frames, ignore_index=True)
    out["case_id"] = first_id + np.arange(n)
    return out


def sample_flight_region_cases(
    kind: str, n: int, seed: int = 0, extra: Sequence[str] = ()
) -> pd.DataFrame:
    """`n` cases of `kind` in its flight regions (`flight_region_bounds`: FLIGHT_REGIONS inside
    the allowed ranges), split evenly between them: the design variables sampled over Table 1 as
    in sample_cases (seed + 2 i for region i), the operating variables inside the region's bounds
    (seed + 2 i + 1), case_id from FLIGHT_REGION_CASE_ID_START."""
    regions = flight_region_bounds(kind)
    return _sample_regions(kind, regions, n, seed, extra, FLIGHT_REGION_CASE_ID_START)


def sample_clean_cruise_cases(
    kind: str, n: int, seed: int = 0, extra: Sequence[str] = ()
) -> pd.DataFrame:
    """`n` cases of `kind` in clean cruise (`clean_cruise_bounds`), sampled as
    `sample_flight_region_cases` samples its regions, the flaps at 0, case_id from
    CLEAN_CRUISE_CASE_ID_START."""
    regions = clean_cruise_bounds(kind)
    return _sample_regions(kind, regions, n, seed, extra, CLEAN_CRUISE_CASE_ID_START)


DEFAULT_ENGINE_DECK = "turbofan_28k"
"""The engine deck of the 150-passenger transport: the FLOPS-derived deck shipped with Aviary."""


@dataclass(frozen=True)
class Airplane:
    """The airplane the module's tables describe: ranges, fixed values, baseline, engine deck and
    design mission (the Mission's fields; empty: physics.sizing.Mission's defaults).

    `configured` swaps it in for a block; `aircraft.AircraftConfig` builds and checks one from a
    file. The variable names never change: the parametrisation stays Table 1's.
    """

    design_ranges: Mapping[str, tuple[float, float]]
    operating_ranges: Mapping[str, tuple[float, float]]
    fixed: Mapping[str, float]
    baseline: Mapping[str, float]
    engine_deck: str = DEFAULT_ENGINE_DECK
    mission: Mapping[str, float] = field(default_factory=dict)


_ACTIVE_EXTRAS: dict[str, object] = {"engine_deck": DEFAULT_ENGINE_DECK, "mission": {}}
_LISTENERS: list[Callable[[], None]] = []


def current_airplane() -> Airplane:
    """The airplane the tables describe now (Table 1's unless inside `configured`)."""
    return Airplane(
        design_ranges={n: (v.low, v.high) for n, v in DESIGN_VARIABLES.items()},
        operating_ranges={n: (v.low, v.high) for n, v in OPERATING_VARIABLES.items()},
        fixed={n: p.value for n, p in FIXED_PARAMETERS.items()},
        baseline=dict(_BASELINE),
        engine_deck=str(_ACTIVE_EXTRAS["engine_deck"]),
        mission=dict(_ACTIVE_EXTRAS["mission"]),  # type: ignore[call-overload]
    )


TABLE1_AIRPLANE = current_airplane()
"""Table 1's airplane, as the tables say it at import (before any `configured`)."""


def engine_deck() -> str:
    """The active engine deck: an Aviary deck name or the path of a deck file."""
    return str(_ACTIVE_EXTRAS["engine_deck"])


def design_mission() -> dict[str, float]:
    """The active design mission's fields (empty: physics.sizing.Mission's defaults)."""
    return dict(_ACTIVE_EXTRAS["mission"])  # type: ignore[call-overload]


def on_airplane_change(listener: Callable[[], None]) -> None:
    """Call `listener` after every change of airplane: modules that derive a value from the
    tables at import (a cached fuselage model, a cabin station) refresh it there."""
    _LISTENERS.append(listener)


def _install(airplane: Airplane) -> None:
    """Write `airplane` into the module's tables in place, so that every importer sees it."""
    for table, ranges in (
        (DESIGN_VARIABLES, airplane.design_ranges),
        (OPERATING_VARIABLES, airplane.operating_ranges),
    ):
        check_names(ranges, list(table), "variable", "airplane ranges")
        for name, (low, high) in ranges.items():
            table[name] = replace(table[name], low=float(low), high=float(high))
    check_names(airplane.fixed, list(FIXED_PARAMETERS), "fixed parameter", "airplane")
    for name, value in airplane.fixed.items():
        FIXED_PARAMETERS[name] = replace(FIXED_PARAMETERS[name], value=float(value))
    check_names(airplane.baseline, _DESIGN_NAMES, "design variable", "airplane baseline")
    _BASELINE.update({name: float(value) for name, value in airplane.baseline.items()})
    mach, altitude = OPERATING_VARIABLES["mach"], OPERATING_VARIABLES["altitude_ft"]
    CASE_SAMPLING_BOUNDS["friction_drag"] = {
        "mach": (max(FRICTION_MIN_MACH, mach.low), mach.high),
        "altitude_ft": (altitude.low, altitude.high),
    }
    _ACTIVE_EXTRAS["engine_deck"] = airplane.engine_deck
    _ACTIVE_EXTRAS["mission"] = dict(airplane.mission)
    for listener in _LISTENERS:
        listener()


@contextmanager
def configured(airplane: Airplane) -> Iterator[Airplane]:
    """Describe `airplane` for the duration of the block (ranges, fixed values, baseline, deck,
    mission), then restore the previous one, also when the block raises."""
    previous = current_airplane()
    _install(airplane)
    try:
        yield airplane
    finally:
        _install(previous)
