"""The lattice's derivatives by central differences, as the lateral runs record them."""

import numpy as np
import pandas as pd
import pytest

from vehicle_assets import design_space
from vehicle_assets.physics import aero

LATERAL = ("beta_deg", "aileron_deg", "rudder_deg", "p_hat", "r_hat")


@pytest.fixture(scope="module")
def cases() -> tuple[pd.DataFrame, pd.DataFrame]:
    design = design_space.baseline()
    designs = pd.DataFrame([design, design])
    conditions = pd.DataFrame(
        {
            "mach": [0.78, 0.25],
            "alpha_deg": [2.0, 6.0],
            "beta_deg": [3.0, -2.0],
            "flap_deg": [0.0, 30.0],
            "elevator_deg": [-1.0, -4.0],
            "aileron_deg": [5.0, 0.0],
            "rudder_deg": [-10.0, 4.0],
            "p_hat": [0.01, 0.0],
            "r_hat": [0.0, -0.01],
        }
    )
    return designs, conditions


def test_slopes_are_central_differences_of_evaluate_batch(cases):
    """Each slope equals (C(x + h) - C(x - h)) / 2h from two separate evaluate_batch calls to
    1e-12, and the values equal evaluate_batch's to 1e-14 (the stacked call sums in another
    order)."""
    designs, conditions = cases
    result = aero.evaluate_with_derivatives_batch(designs, conditions, ["beta_deg", "mach"])
    base = aero.evaluate_batch(designs, conditions)
    assert result["valid"].all()
    np.testing.assert_allclose(result["Cn"].to_numpy(), base["Cn"].to_numpy(), rtol=0, atol=1e-14)
    for name in ("beta_deg", "mach"):
        h = aero.DERIVATIVE_STEPS[name]
        plus = aero.evaluate_batch(designs, conditions.assign(**{name: conditions[name] + h}))
        minus = aero.evaluate_batch(designs, conditions.assign(**{name: conditions[name] - h}))
        for c in ("Cn", "Cl", "CL"):
            expected = (plus[c] - minus[c]).to_numpy() / (2 * h)
            got = result[aero.derivative_column(c, name)].to_numpy()
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_stability_derivatives_in_symmetric_flight(cases):
    """zero_at takes the slopes at beta = p = r = aileron = rudder = 0 (explicit zeros give the
    same to 1e-15, and so do absent columns, which read as 0); the baseline is directionally
    stable (Cn_beta > 0), has dihedral effect (Cl_beta < 0) and yaw damping (Cn_r < 0)."""
    designs, conditions = cases
    wanted = ["Cn", "Cl", "CY"]
    symmetric = aero.evaluate_with_derivatives_batch(
        designs, conditions, LATERAL, wanted, zero_at=LATERAL
    )
    zeroed = conditions.assign(**{name: 0.0 for name in LATERAL})
    explicit = aero.evaluate_with_derivatives_batch(designs, zeroed, LATERAL, wanted)
    absent = aero.evaluate_with_derivatives_batch(
        designs, conditions.drop(columns=list(LATERAL)), LATERAL, wanted
    )
    for name in LATERAL:
        column = aero.derivative_column("Cn", name)
        np.testing.assert_allclose(symmetric[column], explicit[column], rtol=0, atol=1e-15)
        np.testing.assert_allclose(absent[column], explicit[column], rtol=0, atol=1e-15)
    assert (symmetric[aero.derivative_column("Cn", "beta_deg")] > 0).all()
    assert (symmetric[aero.derivative_column("Cl", "beta_deg")] < 0).all()
    assert (symmetric[aero.derivative_column("Cn", "r_hat")] < 0).all()


def test_bad_derivative_requests_are_named(cases):
    designs, conditions = cases
    with pytest.raises(design_space.DesignSpaceError, match="unknown condition 'betta'"):
        aero.evaluate_with_derivatives_batch(designs, conditions, ["betta"])
    with pytest.raises(design_space.DesignSpaceError, match="unknown coefficient 'CX'"):
        aero.evaluate_with_derivatives_batch(designs, conditions, ["beta_deg"], ["CX"])
    out_of_range = conditions.assign(beta_deg=[3.0, 50.0])
    result = aero.evaluate_with_derivatives_batch(designs, out_of_range, ["beta_deg"])
    assert result["valid"].tolist() == [True, False]
    assert "beta_deg" in result["reason"].iloc[1]


LONGITUDINAL = ("elevator_deg", "q_hat")


def test_elevator_and_pitch_rate_slopes_and_values_at_zero(cases):
    """With zero_at = elevator, q_hat (as the longitudinal runs take them) each slope equals
    (C(x0 + h) - C(x0 - h)) / 2h at elevator = q_hat = 0 from separate evaluate_batch calls to
    1e-12, and values_at_zero's columns equal evaluate_batch there to 1e-14 while the values stay
    the case's; the baseline's elevator is a pitch-down control (Cm_de < 0, CL_de > 0) and its
    pitch damping Cm_q < 0."""
    designs, conditions = cases
    conditions = conditions.assign(q_hat=[0.004, -0.002])
    wanted = ["CL", "Cm"]
    result = aero.evaluate_with_derivatives_batch(
        designs, conditions, LONGITUDINAL, wanted, zero_at=LONGITUDINAL, values_at_zero=True
    )
    assert result["valid"].all()
    zeroed = conditions.assign(elevator_deg=0.0, q_hat=0.0)
    at_zero = aero.evaluate_batch(designs, zeroed)
    at_case = aero.evaluate_batch(designs, conditions)
    for c in wanted:
        np.testing.assert_allclose(
            result[aero.value_at_zero_column(c)], at_zero[c], rtol=0, atol=1e-14
        )
        np.testing.assert_allclose(result[c], at_case[c], rtol=0, atol=1e-14)
        assert np.abs(result[c] - result[aero.value_at_zero_column(c)]).min() > 1e-3
    for name in LONGITUDINAL:
        h = aero.DERIVATIVE_STEPS[name]
        plus = aero.evaluate_batch(designs, zeroed.assign(**{name: h}))
        minus = aero.evaluate_batch(designs, zeroed.assign(**{name: -h}))
        for c in wanted:
            expected = (plus[c] - minus[c]).to_numpy() / (2 * h)
            got = result[aero.derivative_column(c, name)].to_numpy()
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    assert (result[aero.derivative_column("Cm", "elevator_deg")] < 0).all()
    assert (result[aero.derivative_column("CL", "elevator_deg")] > 0).all()
    assert (result[aero.derivative_column("Cm", "q_hat")] < 0).all()
