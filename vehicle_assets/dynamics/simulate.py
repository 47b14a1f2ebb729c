"""Time simulation of the nonlinear equations of motion (scipy solve_ivp) from a trim point.

inputs maps an input name (elevator, aileron, rudder: rad; throttle: fraction) to a function of
time giving the increment over the trim setting; `doublet` and `step` make the usual ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
import torch
from scipy.integrate import solve_ivp

from vehicle_assets.dynamics.eom import DTYPE, INPUT_NAMES, STATE_NAMES, evaluate
from vehicle_assets.units import G_FPS2

InputFunction = Callable[[float], float]


def doublet(amplitude: float, start_s: float = 1.0, width_s: float = 1.0) -> InputFunction:
    """+amplitude for width_s from start_s, then -amplitude for width_s, then zero."""

    def signal(t: float) -> float:
        if start_s <= t < start_s + width_s:
            return amplitude
        if start_s + width_s <= t < start_s + 2 * width_s:
            return -amplitude
        return 0.0

    signal.breakpoints = (start_s, start_s + width_s, start_s + 2 * width_s)  # type: ignore[attr-defined]
    return signal


def step(amplitude: float, start_s: float = 1.0) -> InputFunction:
    """amplitude from start_s on."""

    def signal(t: float) -> float:
        return amplitude if t >= start_s else 0.0

    signal.breakpoints = (start_s,)  # type: ignore[attr-defined]
    return signal


def simulate(
    vehicle: Any,
    point: Any,
    inputs: Mapping[str, InputFunction] | None = None,
    t_final: float = 20.0,
    *,
    initial_state: Sequence[float] | None = None,
    dt_output: float = 0.05,
    method: str = "DOP853",
    rtol: float = 1e-9,
    atol: float = 1e-9,
) -> pd.DataFrame:
    """Time history from the trim point (or initial_state with the point's controls).

    Returns a DataFrame indexed by time_s with the 12 states, the 4 inputs, speed_fps, alpha_rad,
    beta_rad, mach and the load factor n_z (g, positive up). A batch of one of `simulate_batch`.
    """
    (frame,) = simulate_batch(
        vehicle,
        point,
        [inputs],
        [t_final],
        initial_states=None if initial_state is None else [initial_state],
        dt_output=dt_output,
        method=method,
        rtol=rtol,
        atol=atol,
    )
    return frame


def simulate_batch(
    vehicle: Any,
    point: Any,
    inputs: Sequence[Mapping[str, InputFunction] | None],
    t_final: float | Sequence[float] = 20.0,
    *,
    initial_states: Sequence[Sequence[float]] | None = None,
    dt_output: float = 0.05,
    method: str = "DOP853",
    rtol: float = 1e-9,
    atol: float = 1e-9,
) -> list[pd.DataFrame]:
    """One time history (as `simulate` gives) per entry of `inputs`, all from the trim point (or
    their `initial_states`) with the point's controls, integrated together as one system so that
    each right-hand side evaluates the vehicle once for all cases. Each case ends at its own
    `t_final` (one value for all, or one per case).

    The integrator's step and error control are then shared: each case's error stays within the
    tolerances in the root-mean-square over all cases, not on its own, so a batch's histories
    differ from those simulated one at a time by the order of the tolerances.
    """
    if isinstance(inputs, Mapping):
        raise TypeError(
            f"inputs must hold one mapping (or None) per case, got one mapping {dict(inputs)!r}: "
            "pass [inputs] for a single case"
        )
    cases = [dict(case or {}) for case in inputs]
    n = len(cases)
    if n == 0:
        raise ValueError("inputs holds no case: give one mapping (or None) per simulation")
    finals = np.asarray(t_final, float).reshape(-1)
    if finals.size not in (1, n):
        raise ValueError(f"t_final holds {finals.size} values for {n} cases: give one or {n}")
    finals = np.broadcast_to(finals, (n,)).copy()
    if not np.all(np.isfinite(finals)) or np.any(finals <= 0.0):
        raise ValueError(f"t_final must be finite and > 0 s for every case, got {finals.tolist()}")
    if not (math.isfinite(dt_output) and dt_output > 0.0):
        raise ValueError(f"dt_output must be finite and > 0 s, got {dt_output!r}")
    for case in cases:
        unknown = set(case) - set(INPUT_NAMES)
        if unknown:
            raise ValueError(f"unknown inputs {sorted(unknown)}; allowed {INPUT_NAMES}")
    if initial_states is None:
        x0 = np.tile(np.asarray(point.state, float), (n, 1))
    else:
        x0 = np.array(initial_states, dtype=float)
        if x0.shape != (n, len(STATE_NAMES)):
            raise ValueError(
                f"initial_states must hold {n} rows of {len(STATE_NAMES)} states, "
                f"got shape {x0.shape}"
            )
    u_trim = np.asarray(point.controls, float)

    def controls_at(case: int, t: float) -> np.ndarray:
        u = u_trim.copy()
        for name, fn in cases[case].items():
            u[INPUT_NAMES.index(name)] += fn(t)
        return u

    def rhs_of(active: np.ndarray, t1: float) -> Callable[[float, np.ndarray], np.ndarray]:
        """The right-hand side on the segment [t0, t1) of the cases `active`. Its inputs are read
        just before t1 where the integrator evaluates t1 itself: an input that jumps at the
        breakpoint t1 belongs to the next segment, and reading it here made every last step of
        a segment straddle the jump (about 600 evaluations per breakpoint at rtol 1e-9)."""
        before_t1 = float(np.nextafter(t1, -np.inf))

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            t_input = min(t, before_t1)
            u = np.array([controls_at(case, t_input) for case in active])
            with torch.no_grad():
                out = evaluate(
                    vehicle,
                    torch.as_tensor(x.reshape(len(active), -1), dtype=DTYPE),
                    torch.as_tensor(u, dtype=DTYPE),
                )
            return out["derivative"].numpy().reshape(-1)

        return rhs

    t_end = float(finals.max())
    breaks = sorted(
        {
            b
            for case in cases
            for fn in case.values()
            for b in getattr(fn, "breakpoints", ())
            if 0.0 < b < t_end
        }
        | set(finals.tolist())
        | {0.0}
    )
    times = np.arange(0.0, t_end + 0.5 * dt_output, dt_output)
    pieces: list[tuple[list, list]] = [([], []) for _ in range(n)]
    x = x0.copy()
    for t0, t1 in zip(breaks[:-1], breaks[1:], strict=True):
        active = np.flatnonzero(finals > t0)
        # every t_final is a break: a case's last segment ends at it, and keeps it
        kept = {
            case: times[(times >= t0) & ((times <= t1) if t1 == finals[case] else (times < t1))]
            for case in active
        }
        grid = np.unique(np.concatenate([*kept.values(), [t1]]))
        sol = solve_ivp(
            rhs_of(active, t1),
            (t0, t1),
            x[active].reshape(-1),
            method=method,
            t_eval=grid,
            rtol=rtol,
            atol=atol,
        )
        if not sol.success:
            raise RuntimeError(f"simulation failed at t = {sol.t[-1]:.3f} s: {sol.message}")
        states = sol.y.reshape(len(active), len(STATE_NAMES), -1)
        for row, case in enumerate(active):
            keep = np.isin(sol.t, kept[case])
            pieces[case][0].append(sol.t[keep])
            pieces[case][1].append(states[row][:, keep].T)
        x[active] = states[:, :, -1]
    return [
        _history(vehicle, np.concatenate(ts), np.concatenate(xs), lambda t, c=c: controls_at(c, t))
        for c, (ts, xs) in enumerate(pieces)
    ]


def _history(
    vehicle: Any, t: np.ndarray, xs: np.ndarray, controls_at: Callable[[float], np.ndarray]
) -> pd.DataFrame:
    """The frame of one simulated case: states at times t, its inputs and the derived columns."""
    us = np.array([controls_at(ti) for ti in t])
    with torch.no_grad():
        out = evaluate(vehicle, torch.as_tensor(xs, dtype=DTYPE), torch.as_tensor(us, dtype=DTYPE))
    frame = pd.DataFrame(xs, columns=list(STATE_NAMES), index=pd.Index(t, name="time_s"))
    for j, name in enumerate(INPUT_NAMES):
        frame[name] = us[:, j]
    for key in ("speed_fps", "alpha_rad", "beta_rad", "mach"):
        frame[key] = out[key].numpy()
    aero_thrust_z = out["force_lbf"][:, 2].numpy() - _gravity_z(xs, out)
    frame["n_z"] = -aero_thrust_z / (out["mass_slug"].numpy() * G_FPS2)
    return frame


def _gravity_z(xs: np.ndarray, out: Mapping[str, Any]) -> np.ndarray:
    weight = out["mass_slug"].numpy() * G_FPS2
    return weight * np.cos(xs[:, 7]) * np.cos(xs[:, 6])


def plot_time_history(
    frame: pd.DataFrame,
    columns: Sequence[str] = ("alpha_rad", "q", "theta", "speed_fps"),
    degrees: bool = True,
    title: str | None = None,
) -> Any:
    """One panel per column against time (angles and rates in degrees when degrees=True);
    returns the matplotlib Figure."""
    import matplotlib.pyplot as plt

    angular = {
        "alpha_rad",
        "beta_rad",
        "p",
        "q",
        "r",
        "phi",
        "theta",
        "psi",
        "elevator",
        "aileron",
        "rudder",
    }
    fig, axes = plt.subplots(
        len(columns), 1, figsize=(7, 1.8 * len(columns)), sharex=True, squeeze=False
    )
    for ax, col in zip(axes[:, 0], columns, strict=True):
        y = frame[col].to_numpy()
        label = col
        if degrees and col in angular:
            y = np.degrees(y)
            label = f"{col} (deg{'/s' if col in ('p', 'q', 'r') else ''})"
        ax.plot(frame.index.to_numpy(), y)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
