"""Malformed input for the property-based fuzz: the values and the mutations of a good point.

Every fuzzed call must end in one of two ways: a ValueError subclass whose message names the
variable at fault, or a result that is finite where it says valid (rows of a batch kept with
`valid = False` and a reason otherwise). Hypothesis fails a test on anything else: a TypeError,
KeyError or IndexError escaping, a NaN marked valid, a bad value accepted.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from vehicle_assets import design_space

FUZZ = settings(
    deadline=None,
    database=None,  # no example database written into the checkout
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

NASTY = st.one_of(
    st.sampled_from(
        [math.nan, math.inf, -math.inf, None, "abc", "120", "", True, False, 1e300, -1e300, -1.0]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.text(max_size=4),
    st.lists(st.floats(), max_size=2),
    st.just({"value": 1.0}),
    st.just(np.float64(np.nan)),
)
"""Values a caller should not pass for a real variable (and a few that may be in range)."""

UNKNOWN_NAMES = st.sampled_from(["alpha", "Mach", "wing_area", "", "altitude", "x"])


def in_range(name: str) -> st.SearchStrategy[float]:
    """A finite value inside the variable's allowed range."""
    var = design_space.variable(name)
    return st.floats(min_value=var.low, max_value=var.high, allow_nan=False)


@st.composite
def mutated(
    draw: st.DrawFn,
    good: Mapping[str, float],
    names: Sequence[str],
    max_changes: int = 3,
    may_drop: bool = True,
    may_add: bool = True,
) -> tuple[dict[str, object], set[str]]:
    """(point, touched names): `good` with up to `max_changes` of `names` set to in-range, nasty
    or out-of-range values, some dropped and an unknown name added."""
    point: dict[str, object] = dict(good)
    touched: set[str] = set()
    for name in draw(st.lists(st.sampled_from(list(names)), max_size=max_changes, unique=True)):
        action = draw(
            st.sampled_from(["in_range", "nasty", "drop"] if may_drop else ["in_range", "nasty"])
        )
        touched.add(name)
        if action == "drop":
            point.pop(name, None)
        elif action == "nasty":
            point[name] = draw(NASTY)
        else:
            point[name] = draw(in_range(name))
    if may_add and draw(st.booleans()) and draw(st.booleans()):
        extra = draw(UNKNOWN_NAMES)
        point[extra] = draw(st.one_of(NASTY, st.floats(0, 1)))
        touched.add(extra)
    return point, touched


def is_good_number(value: object, low: float, high: float) -> bool:
    """Whether `value` is what a validated variable accepts: a real (not a bool), finite, in
    [low, high]."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real | np.number):
        return False
    return math.isfinite(float(value)) and low <= float(value) <= high


def point_is_good(
    point: Mapping[str, object],
    required: Sequence[str],
    ranges: Mapping[str, tuple[float, float]],
) -> bool:
    """The oracle: every required name present, no unknown name, every value good."""
    return all(name in point for name in required) and all(
        name in ranges and is_good_number(value, *ranges[name]) for name, value in point.items()
    )


def ranges_of(names: Sequence[str]) -> dict[str, tuple[float, float]]:
    return {n: (design_space.variable(n).low, design_space.variable(n).high) for n in names}


def names_one_of(message: str, names: set[str] | Sequence[str]) -> bool:
    """Whether an error message names at least one of `names` (the variables at fault)."""
    return any((name if name else "''") in message for name in names)


def fuzz(examples: int) -> settings:
    """The fuzz settings with `examples` generated cases."""
    return settings(FUZZ, max_examples=examples)
