"""Fuzz of the disciplinary entry points: aero.evaluate(_batch), friction.evaluate(_batch),
sizing.size(_batch) and the engine deck, on malformed designs and conditions.

The lattice runs on a one-panel mesh and the sizing sees mostly bad designs (a good one costs an
Aviary sizing), so that each test stays at a few seconds.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from tests.fuzz.strategies import (
    NASTY,
    fuzz,
    is_good_number,
    mutated,
    names_one_of,
    point_is_good,
    ranges_of,
)
from vehicle_assets import design_space
from vehicle_assets.physics import aero, friction, sizing
from vehicle_assets.physics.propulsion import EngineDeck, EngineEnvelopeError

DESIGN = list(design_space.DESIGN_VARIABLES)
BASELINE = design_space.baseline()
TINY_MESH = {"wing": (5, 1), "htail": (3, 1), "vtail": (3, 1)}  # the fewest panels it takes
AERO_CONDITION = {"mach": 0.5, "alpha_deg": 2.0, "beta_deg": 0.0, "q_hat": 0.0}
AERO_RANGES = ranges_of([*DESIGN, *aero.CONDITION_COLUMNS])
FRICTION_CONDITION = {"mach": 0.6, "altitude_ft": 20000.0}
FRICTION_RANGES = {
    **ranges_of(DESIGN),
    "mach": (math.nextafter(0.0, 1.0), design_space.OPERATING_VARIABLES["mach"].high),
    "altitude_ft": friction.ALTITUDE_RANGE_FT,
}
COEFFICIENTS = ["CL", "CDi", "Cm", "CY", "Cl", "Cn"]


def _condition_point(good: dict, names: list[str]):
    return mutated(good, names, may_drop=True)


def _bad_names(row: dict, required: list[str], ranges: dict) -> set[str]:
    """The names of a frame row's bad cells: required and missing, unknown, or not a finite
    number in range (a cell a frame shows as missing is a NaN: not finite)."""
    bad = {n for n in required if n not in row}
    return bad | {n for n, v in row.items() if n not in ranges or not is_good_number(v, *ranges[n])}


def _check_batch(frame: pd.DataFrame, outputs: list[str], bad_names: list[set[str]]):
    """Rows: a bad input flagged with a reason naming it, a valid row finite, any invalid row
    with a reason."""
    assert len(frame) == len(bad_names)
    for row, bad in enumerate(bad_names):
        valid, reason = bool(frame["valid"].iloc[row]), frame["reason"].iloc[row]
        if bad:
            assert not valid and names_one_of(reason, bad), (reason, bad)
        if valid:
            assert np.isfinite(frame[outputs].iloc[row].to_numpy(dtype=float)).all()
        else:
            assert reason


def _rows(frame: pd.DataFrame) -> list[dict]:
    return [
        dict(zip(frame.columns, values, strict=True)) for values in frame.itertuples(index=False)
    ]


@st.composite
def bad_aero_cases(draw):
    """A design and condition with at least one bad value (a good case costs a lattice solve)."""
    design, condition = (
        draw(mutated(BASELINE, DESIGN, max_changes=2)),
        draw(mutated(AERO_CONDITION, list(aero.CONDITION_COLUMNS))),
    )
    assume(
        not point_is_good(design[0], DESIGN, AERO_RANGES)
        or not point_is_good(condition[0], [], AERO_RANGES)
    )
    return design, condition


@fuzz(700)
@given(bad_aero_cases())
def test_aero_evaluate_names_the_bad_variable(cases):
    (design, design_touched), (condition, condition_touched) = cases
    with pytest.raises(design_space.DesignSpaceError) as raised:
        aero.evaluate(design, condition, mesh=TINY_MESH)
    assert names_one_of(str(raised.value), design_touched | condition_touched)


@fuzz(150)
@given(
    mutated(BASELINE, DESIGN, max_changes=2), mutated(AERO_CONDITION, list(aero.CONDITION_COLUMNS))
)
def test_aero_evaluate(design_case, condition_case):
    (design, design_touched), (condition, condition_touched) = design_case, condition_case
    condition_ok = point_is_good(condition, [], AERO_RANGES)
    if point_is_good(design, DESIGN, AERO_RANGES) and condition_ok:
        try:
            result = aero.evaluate(design, condition, mesh=TINY_MESH)
        except RuntimeError as failure:  # a physical failure of a good case, named
            assert "aerodynamic case failed" in str(failure)
            return
        assert all(math.isfinite(result[k]) for k in COEFFICIENTS)
        return
    with pytest.raises(design_space.DesignSpaceError) as raised:
        aero.evaluate(design, condition, mesh=TINY_MESH)
    assert names_one_of(str(raised.value), design_touched | condition_touched)


@st.composite
def frames(draw, good: dict, names: list[str], rows: int = 3, max_changes: int = 2):
    cases = [
        draw(mutated(good, names, max_changes=max_changes, may_add=False)) for _ in range(rows)
    ]
    frame = pd.DataFrame([point for point, _ in cases])
    return frame, [touched for _, touched in cases], [point for point, _ in cases]


@fuzz(150)
@given(frames(BASELINE, DESIGN), frames(AERO_CONDITION, list(aero.CONDITION_KEYS)))
def test_aero_evaluate_batch(design_frames, condition_frames):
    designs, conditions = design_frames[0], condition_frames[0]
    bad = [
        _bad_names(d, DESIGN, AERO_RANGES) | _bad_names(c, [], AERO_RANGES)
        for d, c in zip(_rows(designs), _rows(conditions), strict=True)
    ]
    frame = aero.evaluate_batch(designs, conditions, mesh=TINY_MESH)
    _check_batch(frame, COEFFICIENTS, bad)


@fuzz(200)
@given(
    st.one_of(
        NASTY,
        st.dictionaries(st.sampled_from(["wing", "htail", "vtail", "fin"]), NASTY, max_size=3),
    )
)
def test_aero_mesh_is_refused_by_name(mesh):
    assume(mesh is not None)
    with pytest.raises(design_space.DesignSpaceError, match="mesh"):
        aero.evaluate(BASELINE, AERO_CONDITION, mesh=mesh)


@fuzz(900)
@given(
    mutated(BASELINE, DESIGN, max_changes=2),
    mutated(FRICTION_CONDITION, ["mach", "altitude_ft"]),
    st.one_of(
        st.none(),
        st.dictionaries(
            st.sampled_from([*friction.COMPONENTS, "tail"]),
            st.one_of(NASTY, st.floats(0, 1)),
            max_size=2,
        ),
        NASTY,
    ),
)
def test_friction_evaluate(design_case, condition_case, transition):
    (design, design_touched), (condition, condition_touched) = design_case, condition_case
    transition_ok = transition is None or (
        isinstance(transition, dict)
        and all(
            k in friction.COMPONENTS and is_good_number(v, 0.0, 1.0) for k, v in transition.items()
        )
    )
    good = (
        point_is_good(design, DESIGN, FRICTION_RANGES)
        and point_is_good(condition, ["mach", "altitude_ft"], FRICTION_RANGES)
        and transition_ok
    )
    if good:
        result = friction.evaluate(design, condition, transition)
        assert math.isfinite(result["CDf"]) and result["CDf"] > 0
        return
    with pytest.raises(design_space.DesignSpaceError) as raised:
        friction.evaluate(design, condition, transition)
    assert names_one_of(str(raised.value), design_touched | condition_touched | {"transition"})


@fuzz(100)
@given(frames(BASELINE, DESIGN), frames(FRICTION_CONDITION, ["mach", "altitude_ft"]))
def test_friction_evaluate_batch(design_frames, condition_frames):
    designs, conditions = design_frames[0], condition_frames[0]
    bad = [
        _bad_names(d, DESIGN, FRICTION_RANGES)
        | _bad_names(c, ["mach", "altitude_ft"], FRICTION_RANGES)
        for d, c in zip(_rows(designs), _rows(conditions), strict=True)
    ]
    frame = friction.evaluate_batch(designs, conditions)
    _check_batch(frame, ["CDf"], bad)


SIZING_OUTPUTS = ["gross_weight_lb", "empty_weight_lb", "fuel_weight_lb", "cg_x_ft", "Iyy_slugft2"]


@st.composite
def bad_designs(draw):
    """A design with at least one bad variable (a good one costs a whole Aviary sizing)."""
    design, touched = draw(mutated(BASELINE, DESIGN, max_changes=3))
    assume(not point_is_good(design, DESIGN, ranges_of(DESIGN)))
    return design, touched


@fuzz(995)
@given(bad_designs())
def test_sizing_size_names_the_bad_variable(case):
    design, touched = case
    with pytest.raises(design_space.DesignSpaceError) as raised:
        sizing.size(design)
    assert names_one_of(str(raised.value), touched)


@fuzz(5)
@given(frames(BASELINE, DESIGN, rows=2, max_changes=1))
def test_sizing_size_batch_flags_bad_rows_and_sizes_good_ones(design_frames):
    designs = design_frames[0]
    bad = [_bad_names(d, DESIGN, ranges_of(DESIGN)) for d in _rows(designs)]
    frame = sizing.size_batch(designs)
    _check_batch(frame, SIZING_OUTPUTS, bad)


DECK = EngineDeck.load()
QUERY = st.one_of(
    st.floats(-1.0, 2.0),
    st.floats(0.0, 50000.0),
    NASTY.filter(lambda v: not isinstance(v, dict)),
    st.lists(st.floats(0.0, 1.0), min_size=1, max_size=3),
)


@fuzz(1000)
@given(
    QUERY, QUERY, QUERY, st.booleans(), st.sampled_from(["net_thrust_lbf", "fuel_flow_lbh", "tsfc"])
)
def test_engine_deck_answers_inside_its_envelope_or_names_the_argument(
    mach, altitude, throttle, extrapolate, output
):
    query = getattr(DECK, output)
    try:
        answer = np.asarray(query(mach, altitude, throttle, extrapolate=extrapolate), dtype=float)
    except EngineEnvelopeError as error:
        assert names_one_of(str(error), ["mach", "altitude_ft", "throttle"])
        return
    except ValueError as error:  # arrays that do not broadcast together
        assert "broadcast" in str(error) or "shape" in str(error), error
        return
    assert np.isfinite(answer).all()
    if answer.size == 0:  # an empty query broadcasts to an empty answer
        return
    m, t = (np.asarray(v, dtype=float) for v in (mach, throttle))
    assert (t >= 0).all() and (t <= 1).all()
    low, high = DECK.envelope["mach"]
    assert (m >= low).all() and (m <= high).all()
