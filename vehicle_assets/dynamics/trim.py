"""Trim: steady wings-level flight and steady coordinated turns, one airplane or many at once.

Wings-level flight at a given speed, altitude and flight-path angle solves u_dot = v_dot = w_dot =
p_dot = q_dot = r_dot = 0 for alpha, beta, elevator, aileron, rudder and throttle (beta, aileron and
rudder come out zero for a symmetric airplane), theta from the flight-path angle. A coordinated
turn (beta = 0) at a given bank angle solves for the turn rate instead of beta; at a given turn
rate, for the bank angle. All cases are one vectorised Newton iteration (Levenberg-Marquardt damped)
on stacked states with the Jacobian from torch autograd through the model, its last steps on the
Jacobian before (chord steps, `CHORD_BELOW`).

A condition that cannot be trimmed raises TrimError naming why (trim) or is flagged with its reason
(trim_batch): beyond maximum lift, throttle above 1 or below 0, a control beyond its limits, an
angle or Mach number outside the model's ranges, no convergence, or what a model says it could not
evaluate (failure_reasons, e.g. the physics-backed vehicle's sizing, lattice or engine deck).
Models that are not torch get central differences, all columns in one call where the models can
be stacked (dynamics.stacking).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch.func import jacrev

from vehicle_assets.dynamics.eom import (
    DTYPE,
    INPUT_NAMES,
    STATE_NAMES,
    StateAirData,
    as_tensor,
    evaluate,
    inertia_tensor,
)
from vehicle_assets.dynamics.inputs import case_array
from vehicle_assets.dynamics.stacking import clear_model_failures, model_reasons, repeat_vehicle
from vehicle_assets.units import G_FPS2

CHORD_BELOW = 1e-5
"""The scaled residual (accelerations in g, angular accelerations in rad/s^2) below which trim's
Newton iteration reuses its last Jacobian. A Jacobian costs about seven residuals (autograd) or
twelve (central differences); from 1e-5 a chord step on a Jacobian taken one Newton step before
cuts the residual by about 1e-3, so the last Newton step or two become chord steps."""


class TrimError(ValueError):
    """A flight condition that the vehicle cannot hold in steady flight, with the reason."""


@dataclass
class TrimBatch:
    """Trim of n cases: states (n, 12), controls (n, 4) and residual accelerations (n, 6).

    residuals: u_dot, v_dot, w_dot (ft/s^2), p_dot, q_dot, r_dot (rad/s^2) at the solution;
    force_residual: max |m a| / W; moment_residual: max |I omega_dot| / (q S c);
    reason: '' for a valid trim, otherwise why not.
    """

    state: np.ndarray
    controls: np.ndarray
    residuals: np.ndarray
    force_residual: np.ndarray
    moment_residual: np.ndarray
    mach: np.ndarray
    iterations: int
    reason: list[str]
    kind: str

    @property
    def valid(self) -> np.ndarray:
        return np.array([r == "" for r in self.reason])

    def __len__(self) -> int:
        return self.state.shape[0]

    def point(self, i: int = 0) -> TrimPoint:
        """Case i as a TrimPoint; raises TrimError if it did not trim."""
        if self.reason[i]:
            raise TrimError(self.reason[i])
        return TrimPoint(
            self.state[i].copy(),
            self.controls[i].copy(),
            self.residuals[i].copy(),
            float(self.force_residual[i]),
            float(self.moment_residual[i]),
            float(self.mach[i]),
            self.kind,
        )


@dataclass
class TrimPoint(StateAirData):
    """One trimmed flight condition: the state (12, STATE_NAMES) and controls (4, INPUT_NAMES)."""

    state: np.ndarray
    controls: np.ndarray
    residuals: np.ndarray
    force_residual: float
    moment_residual: float
    mach: float
    kind: str = "level"

    @property
    def altitude_ft(self) -> float:
        return float(self.state[11])

    def as_dict(self) -> dict[str, float]:
        """User-facing values (degrees)."""
        s, c = self.state, self.controls
        return {
            "speed_fps": self.speed_fps,
            "altitude_ft": self.altitude_ft,
            "mach": self.mach,
            "alpha_deg": math.degrees(self.alpha_rad),
            "beta_deg": math.degrees(self.beta_rad),
            "theta_deg": math.degrees(s[7]),
            "phi_deg": math.degrees(s[6]),
            "p_degps": math.degrees(s[3]),
            "q_degps": math.degrees(s[4]),
            "r_degps": math.degrees(s[5]),
            "elevator_deg": math.degrees(c[0]),
            "aileron_deg": math.degrees(c[1]),
            "rudder_deg": math.degrees(c[2]),
            "throttle": float(c[3]),
            "force_residual": self.force_residual,
            "moment_residual": self.moment_residual,
        }


def _build(
    z: torch.Tensor, kind: str, speed, altitude, gamma, given
) -> tuple[torch.Tensor, torch.Tensor]:
    alpha = z[:, 0]
    zero = torch.zeros_like(alpha)
    if kind == "level":
        beta, phi, omega = z[:, 1], zero, zero
    elif kind == "bank":
        beta, phi, omega = zero, given + zero, z[:, 1]
    else:
        beta, phi, omega = zero, z[:, 1], given + zero
    ca, sa, cb, sb = torch.cos(alpha), torch.sin(alpha), torch.cos(beta), torch.sin(beta)
    sph, cph = torch.sin(phi), torch.cos(phi)
    a_ = ca * cb
    b_ = sb * sph + sa * cb * cph
    theta = torch.atan2(b_, a_) + torch.asin(torch.sin(gamma) / torch.sqrt(a_ * a_ + b_ * b_))
    sth, cth = torch.sin(theta), torch.cos(theta)
    state = torch.stack(
        [
            speed * ca * cb,
            speed * sb,
            speed * sa * cb,
            -omega * sth,
            omega * sph * cth,
            omega * cph * cth,
            phi,
            theta,
            zero,
            zero,
            zero,
            altitude + zero,
        ],
        -1,
    )
    controls = torch.stack([z[:, 2], z[:, 3], z[:, 4], z[:, 5]], -1)
    return state, controls


def _scaled_residual(vehicle, state, controls) -> torch.Tensor:
    d = evaluate(vehicle, state, controls)["derivative"]
    return torch.cat([d[:, 0:3] / G_FPS2, d[:, 3:6]], -1)


def _check_condition(vehicle: Any, speed, altitude, gamma, load_factor) -> list[str]:
    n = speed.shape[0]
    reasons = [""] * n
    h = altitude.numpy()
    atm_reason = vehicle.atmosphere.check(h) if hasattr(vehicle.atmosphere, "check") else ""
    for i in range(n) if atm_reason else ():
        reasons[i] = vehicle.atmosphere.check(h[i : i + 1])
    bad_speed = ~np.isfinite(speed.numpy()) | (speed.numpy() <= 0.0)
    for i in np.flatnonzero(bad_speed):
        reasons[i] = f"speed_fps = {speed[i].item()} must be finite and > 0"
    if any(reasons):
        return reasons
    with torch.no_grad():
        rho = vehicle.atmosphere.density_slugft3(altitude)
        mach = (speed / vehicle.atmosphere.speed_of_sound_fps(altitude)).numpy()
        weight = as_tensor(vehicle.mass.weight_lb, n)
        S = as_tensor(vehicle.aero.S_ref_ft2, n)
        cl_needed = (load_factor * weight * torch.cos(gamma) / (0.5 * rho * speed**2 * S)).numpy()
    ranges = getattr(vehicle.aero, "ranges", {}) or {}
    if "mach" in ranges:
        lo, hi = ranges["mach"]
        for i in np.flatnonzero((mach < lo) | (mach > hi)):
            reasons[i] = f"mach = {mach[i]:.4f} outside the model's range [{lo}, {hi}]"
    if "altitude_ft" in ranges:
        lo, hi = ranges["altitude_ft"]
        for i in np.flatnonzero((h < lo) | (h > hi)):
            reasons[i] = f"altitude_ft = {h[i]:.1f} outside the model's range [{lo}, {hi}]"
    cl_max = None
    if hasattr(vehicle.aero, "max_lift_coefficient"):
        cl_max = vehicle.aero.max_lift_coefficient(mach, vehicle.flap_rad)
    if cl_max is not None:
        cl_max = np.broadcast_to(np.asarray(cl_max, float), (n,))
        for i in np.flatnonzero(cl_needed > cl_max):
            reasons[i] = reasons[i] or (
                f"beyond maximum lift: needs CL = {cl_needed[i]:.4f} > CL_max = {cl_max[i]:.4f} "
                f"(speed_fps = {speed[i].item():.2f}, altitude_ft = {h[i]:.0f})"
            )
    return reasons


def _check_angles(reasons: list[str], values: torch.Tensor, name: str, limit: float) -> None:
    """Flag the cases whose `name` is not finite or not inside (-limit, limit)."""
    v = values.numpy()
    for i in np.flatnonzero(~np.isfinite(v) | (np.abs(v) >= limit)):
        reasons[i] = reasons[i] or (
            f"{name} = {float(v[i])!r} must be finite"
            + (f" and inside (-{limit:.6g}, {limit:.6g})" if math.isfinite(limit) else "")
        )


def _initial_guess(vehicle, kind, speed, altitude, gamma, given) -> torch.Tensor:
    n = speed.shape[0]
    z = torch.zeros(n, 6, dtype=DTYPE)
    z[:, 5] = 0.5
    if kind == "bank":
        z[:, 1] = G_FPS2 * torch.tan(given) / speed
    elif kind == "turn_rate":
        z[:, 1] = torch.atan(given * speed / G_FPS2)
    with torch.no_grad():
        res = []
        for a in (0.0, 0.05):
            z[:, 0] = a
            s, c = _build(z, kind, speed, altitude, gamma, given)
            res.append(_scaled_residual(vehicle, s, c)[:, 2])
        slope = (res[1] - res[0]) / 0.05
        guess = torch.where(slope.abs() > 1e-9, -res[0] / slope, torch.zeros_like(slope))
        z[:, 0] = torch.clamp(guess, -0.2, 0.25)
    return z


def trim_batch(
    vehicle: Any,
    speed_fps: Any,
    altitude_ft: Any,
    gamma_rad: Any = 0.0,
    *,
    bank_rad: Any = None,
    turn_rate_radps: Any = None,
    max_iterations: int = 40,
    tolerance: float = 1e-12,
    chord_below: float = CHORD_BELOW,
) -> TrimBatch:
    """Trim n cases at once (n from the vehicle's batch and the condition arrays).

    Wings-level flight by default; a coordinated turn when bank_rad or turn_rate_radps is given.
    Newton's method on the scaled residual; once every unfinished case's residual is below
    `chord_below` and the last step cut it tenfold, the last Jacobian is reused (a chord step:
    a residual's cost, not a Jacobian's) until a step stops cutting it tenfold (0: Newton
    throughout).
    Returns a TrimBatch whose `reason` says, per case, why it failed ('' when trimmed).
    """
    if bank_rad is not None and turn_rate_radps is not None:
        raise ValueError("give bank_rad or turn_rate_radps, not both")
    if not (math.isfinite(chord_below) and chord_below >= 0.0):
        raise ValueError(f"chord_below = {chord_below!r} must be finite and >= 0")
    kind = (
        "level"
        if bank_rad is None and turn_rate_radps is None
        else ("bank" if bank_rad is not None else "turn_rate")
    )
    arrays = [
        case_array(name, x)
        for name, x in (
            ("speed_fps", speed_fps),
            ("altitude_ft", altitude_ft),
            ("gamma_rad", gamma_rad),
        )
    ]
    given_name = "bank_rad" if kind == "bank" else "turn_rate_radps"
    given = bank_rad if kind == "bank" else turn_rate_radps
    given_np = case_array(given_name, 0.0 if given is None else given)
    sizes = {a.size for a in (*arrays, given_np)} - {1}
    if len(sizes) > 1 or (sizes and vehicle.batch_size not in (1, *sizes)):
        raise ValueError(
            f"speed_fps, altitude_ft, gamma_rad and {given_name} hold "
            f"{[a.size for a in (*arrays, given_np)]} values for a vehicle of "
            f"{vehicle.batch_size}: give one value or one per case"
        )
    n = max(vehicle.batch_size, *(a.size for a in arrays), given_np.size)
    speed, altitude, gamma, given = (as_tensor(a, n) for a in (*arrays, given_np))
    if kind == "bank":
        load = 1.0 / torch.cos(given)
    elif kind == "turn_rate":
        load = torch.sqrt(1.0 + (given * speed / G_FPS2) ** 2)
    else:
        load = torch.ones(n, dtype=DTYPE)
    clear_model_failures(vehicle)
    angles = [""] * n  # an angle out of its range is the reason, before what it leads to
    _check_angles(angles, gamma, "gamma_rad", math.pi / 2)
    if kind != "level":
        _check_angles(angles, given, given_name, math.pi / 2 if kind == "bank" else math.inf)
    reasons = [
        a or r
        for a, r in zip(
            angles, _check_condition(vehicle, speed, altitude, gamma, load), strict=True
        )
    ]
    for i, why in enumerate(model_reasons(vehicle, n)):
        reasons[i] = reasons[i] or why
    skip = torch.as_tensor([bool(r) for r in reasons])

    z = _initial_guess(vehicle, kind, speed, altitude, gamma, given)

    def residual(zz: torch.Tensor, v: Any = vehicle, copies: int = 1) -> torch.Tensor:
        s, c = _build(
            zz, kind, *(t.repeat(copies) for t in (speed, altitude, gamma)), given.repeat(copies)
        )
        return _scaled_residual(v, s, c)

    stacked_vehicle = repeat_vehicle(vehicle, 2 * z.shape[1], n)
    stacked = None
    if stacked_vehicle is not None:

        def stacked(zz: torch.Tensor) -> torch.Tensor:
            return residual(zz, stacked_vehicle, 2 * z.shape[1])

    iterations = 0
    done = skip.clone()
    jac, last_norm = None, None
    for iterations in range(1, max_iterations + 1):  # noqa: B007 (the count is reported)
        with torch.no_grad():
            r = residual(z)
        norm = r.abs().amax(-1)
        done = done | (norm < tolerance) | ~torch.isfinite(norm)
        if bool(done.all()):
            break
        active = ~done
        chord = (
            jac is not None
            and bool((norm[active] < chord_below).all())
            and bool((norm[active] <= 0.1 * last_norm[active]).all())
        )
        if not chord:
            jac = _jacobian(vehicle, residual, z, stacked)
        jt = jac.transpose(1, 2)
        jtj = jt @ jac
        mu = 1e-14 * torch.diagonal(jtj, dim1=1, dim2=2).amax(-1).clamp_min(1e-30)
        step = torch.linalg.solve(
            jtj + mu[:, None, None] * torch.eye(6, dtype=DTYPE), -(jt @ r.unsqueeze(-1))
        ).squeeze(-1)
        last_norm = norm
        limit = torch.as_tensor([0.1, 0.1, 0.1, 0.1, 0.1, 0.5], dtype=DTYPE)
        scale = torch.clamp((step.abs() / limit).amax(-1), min=1.0)
        step = step / scale.unsqueeze(-1)
        z = torch.where(done.unsqueeze(-1), z, z + step).detach()

    with torch.no_grad():
        state, controls = _build(z, kind, speed, altitude, gamma, given)
        out = evaluate(vehicle, state, controls)
    d = out["derivative"]
    m = out["mass_slug"]
    weight = m * G_FPS2
    inertia_acc = torch.einsum("nij,nj->ni", inertia_tensor(vehicle.mass, n), d[:, 3:6])
    qsc = (
        out["dynamic_pressure_psf"]
        * as_tensor(vehicle.aero.S_ref_ft2, n)
        * as_tensor(vehicle.aero.c_ref_ft, n)
    )
    force_res = (m.unsqueeze(-1) * d[:, 0:3]).abs().amax(-1) / weight
    moment_res = inertia_acc.abs().amax(-1) / qsc
    state_np, controls_np = state.numpy(), controls.numpy()
    residual_np = d[:, 0:6].numpy()
    mach = out["mach"].numpy()
    scaled = np.abs(torch.cat([d[:, 0:3] / G_FPS2, d[:, 3:6]], -1).numpy()).max(-1)
    _post_check(
        vehicle, reasons, state_np, controls_np, scaled, max(tolerance * 1e3, 1e-9), iterations
    )
    for i, why in enumerate(model_reasons(vehicle, n)):
        if why and why not in reasons[i]:
            reasons[i] = f"{why}; {reasons[i]}" if reasons[i] else why
    return TrimBatch(
        state_np,
        controls_np,
        residual_np,
        force_res.numpy(),
        moment_res.numpy(),
        mach,
        iterations,
        reasons,
        kind,
    )


def _jacobian(vehicle: Any, residual: Any, z: torch.Tensor, stacked: Any = None) -> torch.Tensor:
    """d residual / d z, (n, 6, 6): autograd, or central differences for non-torch models (all
    columns in one call of `stacked`, the residual of 2 m stacked copies, when given)."""
    torch_models = all(
        getattr(m, "accepts_torch", True) for m in (vehicle.aero, vehicle.propulsion)
    )
    if torch_models:
        return jacrev(lambda zz: residual(zz).sum(0))(z).permute(1, 0, 2)
    if stacked is not None:
        n, m = z.shape
        dz = torch.zeros(2, m, n, m, dtype=z.dtype)
        columns = torch.arange(m)
        dz[0, columns, :, columns] = 1e-6
        dz[1, columns, :, columns] = -1e-6
        with torch.no_grad():
            r = stacked((z + dz).reshape(2 * m * n, m)).reshape(2, m, n, -1)
        return ((r[0] - r[1]) / 2e-6).permute(1, 2, 0)
    columns = []
    with torch.no_grad():
        for j in range(z.shape[1]):
            dz = torch.zeros_like(z)
            dz[:, j] = 1e-6
            columns.append((residual(z + dz) - residual(z - dz)) / 2e-6)
    return torch.stack(columns, -1)


def _post_check(vehicle, reasons, state, controls, scaled, tolerance, iterations) -> None:
    alpha = np.arctan2(state[:, 2], state[:, 0])
    beta = np.arcsin(np.clip(state[:, 1] / np.linalg.norm(state[:, :3], axis=1), -1, 1))
    ranges = getattr(vehicle.aero, "ranges", {}) or {}
    limits = vehicle.control_limits_rad
    for i in range(state.shape[0]):
        if reasons[i]:
            continue
        why = []
        for name, value in (("alpha_rad", alpha[i]), ("beta_rad", beta[i])):
            if name in ranges and not ranges[name][0] <= value <= ranges[name][1]:
                lo, hi = np.degrees(ranges[name])
                why.append(
                    f"needs {name[:-4]}_deg = {np.degrees(value):.3f} outside the model's "
                    f"range [{lo:g}, {hi:g}] deg"
                )
        if not np.isfinite(scaled[i]) or scaled[i] > tolerance:
            why.append(f"no trim found: residual {scaled[i]:.3g} after {iterations} iterations")
        if np.isfinite(controls[i]).all():
            t = controls[i, 3]
            if t > 1.0:
                why.append(f"needs throttle = {t:.4f} > 1 (more thrust than the engines give)")
            elif t < 0.0:
                why.append(f"needs throttle = {t:.4f} < 0 (drag below idle thrust)")
            for j, name in enumerate(INPUT_NAMES[:3]):
                lo, hi = limits.get(name, (-np.inf, np.inf))
                if not lo <= controls[i, j] <= hi:
                    why.append(
                        f"needs {name}_deg = {np.degrees(controls[i, j]):.3f} outside its "
                        f"range [{np.degrees(lo):g}, {np.degrees(hi):g}] deg"
                    )
        reasons[i] = "; ".join(why)


def trim(
    vehicle: Any,
    speed_fps: float,
    altitude_ft: float,
    gamma_rad: float = 0.0,
    *,
    bank_rad: float | None = None,
    turn_rate_radps: float | None = None,
    **options: Any,
) -> TrimPoint:
    """Steady wings-level flight (or a coordinated turn at bank_rad or turn_rate_radps).

    Raises TrimError naming why when the condition cannot be trimmed.
    """
    for name, value in (
        ("speed_fps", speed_fps),
        ("altitude_ft", altitude_ft),
        ("gamma_rad", gamma_rad),
        ("bank_rad", bank_rad),
        ("turn_rate_radps", turn_rate_radps),
    ):
        if value is not None and case_array(name, value).size != 1:
            raise ValueError(f"{name} = {value!r}: trim takes one number (trim_batch takes arrays)")
    batch = trim_batch(
        vehicle,
        speed_fps,
        altitude_ft,
        gamma_rad,
        bank_rad=bank_rad,
        turn_rate_radps=turn_rate_radps,
        **options,
    )
    if len(batch) != 1:
        raise ValueError(f"trim is for one case; this vehicle holds {len(batch)} (use trim_batch)")
    return batch.point(0)


def coordinated_turn(
    vehicle: Any,
    speed_fps: float,
    altitude_ft: float,
    *,
    bank_rad: float | None = None,
    turn_rate_radps: float | None = None,
    gamma_rad: float = 0.0,
) -> TrimPoint:
    """Steady coordinated (zero sideslip) turn at the given bank angle or turn rate."""
    if (bank_rad is None) == (turn_rate_radps is None):
        raise ValueError("give exactly one of bank_rad, turn_rate_radps")
    return trim(
        vehicle,
        speed_fps,
        altitude_ft,
        gamma_rad,
        bank_rad=bank_rad,
        turn_rate_radps=turn_rate_radps,
    )


__all__ = [
    "TrimBatch",
    "TrimError",
    "TrimPoint",
    "coordinated_turn",
    "trim",
    "trim_batch",
    "STATE_NAMES",
]
