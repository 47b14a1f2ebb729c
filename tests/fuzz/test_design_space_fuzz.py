"""Fuzz of design_space.validate (1,000 cases) and design_space.sample (1,000)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.fuzz.strategies import (
    NASTY,
    fuzz,
    mutated,
    names_one_of,
    point_is_good,
    ranges_of,
)
from vehicle_assets import design_space

DESIGN = list(design_space.DESIGN_VARIABLES)
ALL_RANGES = ranges_of([*DESIGN, *design_space.OPERATING_VARIABLES])


@fuzz(800)
@given(mutated(design_space.baseline(), DESIGN))
def test_validate_names_the_bad_variable_or_returns_the_point(case):
    point, touched = case
    if point_is_good(point, DESIGN, ALL_RANGES):
        assert design_space.validate(point) == {k: float(v) for k, v in point.items()}
        return
    with pytest.raises(design_space.DesignSpaceError) as raised:
        design_space.validate(point)
    assert names_one_of(str(raised.value), touched)


@fuzz(200)
@given(
    st.one_of(NASTY, st.lists(NASTY, max_size=2), st.sets(st.integers(), max_size=2)).filter(
        lambda point: not isinstance(point, dict)
    )
)
def test_validate_names_a_point_that_is_not_a_mapping(point):
    with pytest.raises(design_space.DesignSpaceError, match="mapping"):
        design_space.validate(point)


GOOD_METHODS = ("random", "lhs", "sobol")


@st.composite
def sample_arguments(draw: st.DrawFn) -> dict:
    # no huge n: sample would honestly try to draw 10**12 points
    n = draw(
        st.one_of(
            st.integers(-3, 9),
            NASTY.filter(lambda v: not isinstance(v, int) or isinstance(v, bool)),
        )
    )
    names = draw(
        st.one_of(
            st.none(),
            st.lists(
                st.sampled_from(DESIGN + ["mach", "alpha_deg"]), min_size=1, max_size=4, unique=True
            ),
            st.lists(st.sampled_from(DESIGN + ["not_a_variable"]), min_size=1, max_size=3),
        )
    )
    method = draw(st.one_of(st.sampled_from(GOOD_METHODS), NASTY, st.just("LHS")))
    seed = draw(st.one_of(st.integers(0, 2**32 - 1), NASTY))
    bounds = None
    if draw(st.booleans()):
        name = draw(st.sampled_from([*(names or DESIGN), "mach"]))
        pair = (draw(st.one_of(st.floats(-1e3, 1e3), NASTY)), draw(st.floats(-1e3, 1e3)))
        bounds = {name: draw(st.one_of(st.just(pair), NASTY))}
    return {"n": n, "names": names, "method": method, "seed": seed, "bounds": bounds}


def _bounds_good(names, bounds) -> bool:
    for name, pair in (bounds or {}).items():
        if name not in (names or DESIGN) or not isinstance(pair, tuple):
            return False
        low, high = pair
        var = design_space.variable(name)
        if isinstance(low, bool) or not isinstance(low, float | int):
            return False
        if not (var.low <= low <= high <= var.high):
            return False
    return True


@fuzz(1000)
@given(sample_arguments())
def test_sample_draws_in_range_frames_or_names_the_bad_argument(arguments):
    n, names, method, seed, bounds = (
        arguments[k] for k in ("n", "names", "method", "seed", "bounds")
    )
    good = (
        all(isinstance(v, int) and not isinstance(v, bool) for v in (n, seed))
        and n >= 1
        and seed >= 0
        and len(set(names or [])) == len(names or [])
        and method in GOOD_METHODS
        and all(name in ALL_RANGES for name in names or [])
        and _bounds_good(names, bounds)
    )
    if not good:
        with pytest.raises(design_space.DesignSpaceError) as raised:
            design_space.sample(**arguments)
        named = ["n =", "seed", "names", "method", "unknown variable", "bounds"]
        assert names_one_of(str(raised.value), named)
        return
    frame = design_space.sample(**arguments)
    columns = names or DESIGN
    assert list(frame.columns) == list(columns) and len(frame) == n
    values = frame.to_numpy(dtype=float)
    assert np.isfinite(values).all()
    for name in columns:
        low, high = (bounds or {}).get(name, ALL_RANGES[name])
        assert frame[name].between(low, high).all(), name
