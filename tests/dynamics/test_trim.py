"""Trim: wings-level, climbing and turning flight; batches; conditions that cannot be trimmed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_assets.dynamics import (
    MassProperties,
    StabilityDerivativeAero,
    TrimError,
    Vehicle,
    coordinated_turn,
    trim,
    trim_batch,
)
from vehicle_assets.dynamics.eom import StandardAtmosphere, evaluate
from vehicle_assets.testing.stand_ins import SimplePropulsion
from vehicle_assets.units import G_FPS2

WEIGHT = 150_000.0
S_REF = 1300.0


def transport(**changes) -> Vehicle:
    """A 737-class derivative model (values typical of Roskam's jet transport examples)."""
    values = {
        "S_ref_ft2": S_REF,
        "c_ref_ft": 13.0,
        "b_ref_ft": 112.0,
        "CL_ref": 0.45,
        "CD_ref": 0.026,
        "alpha_ref_rad": math.radians(2.0),
        "CL_alpha": 5.6,
        "CL_q": 7.0,
        "CL_de": 0.40,
        "CL_alphadot": 2.5,
        "Cm_ref": 0.02,
        "Cm_alpha": -1.3,
        "Cm_q": -22.0,
        "Cm_alphadot": -7.0,
        "Cm_de": -1.25,
        "induced_drag_factor": 0.045,
        "CY_beta": -0.85,
        "Cl_beta": -0.18,
        "Cl_p": -0.42,
        "Cl_r": 0.15,
        "Cl_da": -0.06,
        "Cl_dr": 0.01,
        "Cn_beta": 0.16,
        "Cn_p": -0.04,
        "Cn_r": -0.22,
        "Cn_da": -0.004,
        "Cn_dr": -0.10,
        "CL_max": 1.6,
    } | {k: v for k, v in changes.items() if k not in ("max_thrust_lbf",)}
    aero = StabilityDerivativeAero(**values)
    mass = MassProperties(WEIGHT, 1.0e6, 2.5e6, 3.3e6, 5.0e4)
    thrust = SimplePropulsion(changes.get("max_thrust_lbf", 50_000.0), density_exponent=0.8)
    return Vehicle(aero, thrust, mass, StandardAtmosphere())


def test_climb_satisfies_the_flight_path_angle():
    """A 3 deg climb: theta = alpha + gamma, h_dot = V sin(gamma), residuals < 1e-8 of the
    forces (Etkin & Reid Sec. 4.2 kinematics of steady flight)."""
    vehicle = transport()
    gamma = math.radians(3.0)
    point = trim(vehicle, speed_fps=500.0, altitude_ft=10_000.0, gamma_rad=gamma)
    assert point.state[7] == pytest.approx(point.alpha_rad + gamma, abs=1e-12)
    xdot = evaluate(vehicle, _t(point.state), _t(point.controls))["derivative"][0].numpy()
    assert xdot[11] == pytest.approx(500.0 * math.sin(gamma), rel=1e-10)
    assert point.force_residual < 1e-8 and point.moment_residual < 1e-8
    assert 0.0 < point.controls[3] < 1.0


def _t(x):
    import torch

    return torch.as_tensor(np.atleast_2d(x), dtype=torch.float64)


def test_coordinated_turn_load_factor_and_side_force():
    """A steady level coordinated turn at 30 deg bank: no side force (beta = 0 and, with
    CY_dr = CY_p = CY_r = 0, none from rudder or rates), level flight (h_dot = 0), and the
    non-gravitational force equals m sqrt(g^2 + (V Omega)^2) (horizontal circle of radius
    V/Omega). V Omega / g = tan(bank) within 0.5 % (exact for alpha -> 0)."""
    vehicle = transport()
    bank = math.radians(30.0)
    point = coordinated_turn(vehicle, speed_fps=450.0, altitude_ft=5_000.0, bank_rad=bank)
    out = evaluate(vehicle, _t(point.state), _t(point.controls))
    xdot = out["derivative"][0].numpy()
    omega = xdot[8]
    m = WEIGHT / G_FPS2
    phi, theta = point.state[6], point.state[7]
    gravity = WEIGHT * np.array(
        [-math.sin(theta), math.cos(theta) * math.sin(phi), math.cos(theta) * math.cos(phi)]
    )
    specific = out["force_lbf"][0].numpy() - gravity
    assert abs(point.beta_rad) < 1e-12 and abs(specific[1]) < 1e-8 * WEIGHT
    assert abs(xdot[11]) < 1e-8
    expected = m * math.sqrt(G_FPS2**2 + (450.0 * omega) ** 2)
    assert np.linalg.norm(specific) == pytest.approx(expected, rel=1e-9)
    assert 450.0 * omega / G_FPS2 == pytest.approx(math.tan(bank), rel=5e-3)
    assert point.force_residual < 1e-8


def test_turn_at_given_rate_inverts_turn_at_given_bank():
    """Trimming at the turn rate that a 25 deg bank gives returns that bank (to 1e-9 rad)."""
    vehicle = transport()
    banked = coordinated_turn(vehicle, 420.0, 8_000.0, bank_rad=math.radians(25.0))
    rate = evaluate(vehicle, _t(banked.state), _t(banked.controls))["derivative"][0, 8].item()
    by_rate = coordinated_turn(vehicle, 420.0, 8_000.0, turn_rate_radps=rate)
    assert by_rate.state[6] == pytest.approx(math.radians(25.0), abs=1e-9)


def test_batched_trim_equals_single_trims():
    """Five speeds trimmed at once equal five separate trims (alpha, elevator, throttle 1e-10)."""
    vehicle = transport()
    speeds = np.array([380.0, 430.0, 480.0, 530.0, 580.0])
    batch = trim_batch(vehicle, speeds, 12_000.0)
    assert all(r == "" for r in batch.reason)
    for i, v in enumerate(speeds):
        single = trim(vehicle, float(v), 12_000.0)
        np.testing.assert_allclose(batch.controls[i], single.controls, atol=1e-10)
        assert batch.point(i).alpha_rad == pytest.approx(single.alpha_rad, abs=1e-10)


def test_chord_steps_reach_newtons_trim_with_fewer_jacobians(monkeypatch):
    """Reusing the last Jacobian once the residual is below CHORD_BELOW lands on the trim of
    Newton throughout (controls 1e-10, states 1e-8, residual accelerations below 1e-9 g) with
    fewer Jacobians, in level flight and banked turns."""
    import importlib

    trim_module = importlib.import_module("vehicle_assets.dynamics.trim")
    taken = []
    jacobian = trim_module._jacobian

    def counted(*args, **kwargs):
        taken.append(1)
        return jacobian(*args, **kwargs)

    monkeypatch.setattr(trim_module, "_jacobian", counted)
    vehicle = transport()
    speeds = np.linspace(380.0, 600.0, 12)
    for turn in ({}, {"bank_rad": np.radians(np.linspace(0.0, 40.0, 12))}):
        counts, batches = [], []
        for chord_below in (0.0, trim_module.CHORD_BELOW):
            taken.clear()
            batches.append(trim_batch(vehicle, speeds, 12_000.0, chord_below=chord_below, **turn))
            counts.append(len(taken))
        newton, chord = batches
        assert all(r == "" for r in (*newton.reason, *chord.reason))
        np.testing.assert_allclose(chord.controls, newton.controls, atol=1e-10)
        np.testing.assert_allclose(chord.state, newton.state, atol=1e-8)
        assert np.abs(chord.residuals).max() < 1e-9 * G_FPS2
        assert counts[1] < counts[0], counts


@pytest.mark.parametrize("value", [-1e-5, math.nan, math.inf])
def test_chord_threshold_must_be_finite_and_not_negative(value):
    with pytest.raises(ValueError, match="chord_below"):
        trim_batch(transport(), 500.0, 10_000.0, chord_below=value)


def test_symmetric_airplane_trims_with_zero_lateral_controls():
    """Wings-level trim of a symmetric airplane has beta = aileron = rudder = 0 exactly."""
    point = trim(transport(), 500.0, 20_000.0)
    assert point.beta_rad == 0.0 and point.controls[1] == 0.0 and point.controls[2] == 0.0


@pytest.mark.parametrize(
    ("changes", "speed", "altitude", "gamma", "message"),
    [
        ({}, 150.0, 0.0, 0.0, "beyond maximum lift"),
        ({"max_thrust_lbf": 5_000.0}, 500.0, 10_000.0, 0.0, r"throttle = .* > 1"),
        ({}, 500.0, 10_000.0, math.radians(20.0), r"throttle = .* > 1"),
        ({"Cm_ref": 0.6}, 500.0, 10_000.0, 0.0, "elevator_deg = .* outside its range"),
        ({"ranges": {"mach": (0.0, 0.9)}}, 960.0, 20_000.0, 0.0, r"mach = 0\.9.* outside"),
        (
            {"ranges": {"alpha_rad": (-0.26, 0.26)}, "CL_max": None},
            230.0,
            0.0,
            0.0,
            "alpha_deg = .* outside the model's range",
        ),
        ({}, -10.0, 0.0, 0.0, "speed_fps = -10.0 must be finite and > 0"),
        ({}, 500.0, 200_000.0, 0.0, "altitude_ft = 200000.0 outside the atmosphere"),
    ],
)
def test_untrimmable_conditions_raise_trim_error_naming_why(
    changes, speed, altitude, gamma, message
):
    """Each condition that cannot be held raises TrimError with the reason (never a silently
    wrong trim): 150 ft/s needs CL = 4.3 > CL_max 1.6; 5,000 lbf of thrust or a 20 deg climb need
    more than full throttle; Cm_ref = 0.6 needs 29 deg of elevator (limit 20); Mach 0.93 is outside
    the stated range; 230 ft/s at sea level needs alpha beyond 15 deg of the stated range."""
    with pytest.raises(TrimError, match=message):
        trim(transport(**changes), speed, altitude, gamma)


def test_batch_flags_failures_without_losing_the_good_cases():
    """trim_batch keeps valid trims and gives each failed case its reason."""
    batch = trim_batch(transport(), np.array([150.0, 500.0]), 0.0)
    assert "beyond maximum lift" in batch.reason[0] and batch.reason[1] == ""
    assert list(batch.valid) == [False, True]
    with pytest.raises(TrimError):
        batch.point(0)


class NumpyAero:
    """The transport's derivative model behind a numpy-only interface (not differentiable by
    torch): what a table-lookup or external aerodynamic code would look like."""

    accepts_torch = False

    def __init__(self, torch_model):
        self.inner = torch_model
        self.S_ref_ft2, self.c_ref_ft, self.b_ref_ft = (
            torch_model.S_ref_ft2,
            torch_model.c_ref_ft,
            torch_model.b_ref_ft,
        )
        self.CL_max = torch_model.CL_max

    def coefficients(self, **kw):
        import torch

        def t(v):
            return {k: t(x) for k, x in v.items()} if isinstance(v, dict) else torch.as_tensor(v)

        out = self.inner.coefficients(**{k: t(v) for k, v in kw.items()})
        return {k: np.asarray(v) for k, v in out.items()}


def test_non_torch_model_trims_and_linearises_by_central_differences():
    """A numpy-only aerodynamic model trims (finite-difference Newton) to the same controls as its
    torch twin (1e-8), linearises by central differences to the twin's autograd A (1e-6 of each
    column), and method='autograd' refuses it with a clear error."""
    from vehicle_assets.dynamics import linearize

    twin = transport()
    plain = Vehicle(NumpyAero(twin.aero), twin.propulsion, twin.mass, twin.atmosphere)
    p_twin, p_plain = trim(twin, 500.0, 10_000.0), trim(plain, 500.0, 10_000.0)
    np.testing.assert_allclose(p_plain.controls, p_twin.controls, atol=1e-8)
    a_twin = linearize(twin, p_twin).A
    a_plain = linearize(plain, p_plain, method="central").A
    assert np.all(np.abs(a_plain - a_twin) <= 1e-6 * (np.abs(a_twin).max(0) + 1e-12))
    with pytest.raises(ValueError, match="method='central'"):
        linearize(plain, p_plain)
