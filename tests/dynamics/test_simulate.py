"""Time simulation: the nonlinear response to small inputs equals the linear model's; helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vehicle_assets.dynamics import doublet, linearize, simulate, simulate_batch, step, trim
from vehicle_assets.dynamics.eom import INPUT_NAMES
from vehicle_assets.dynamics.simulate import plot_time_history
from vehicle_assets.units import FT_M

from .test_validation_747 import U0, etkin_747


@pytest.fixture(scope="module")
def b747():
    vehicle = etkin_747()
    point = trim(vehicle, speed_fps=U0 / FT_M, altitude_ft=40_000.0)
    return vehicle, point, linearize(vehicle, point)


def _linear_response(lin, name, signal, times):
    j = lin.input_names.index(name)

    def rhs(t, x):
        return lin.A @ x + lin.B[:, j] * signal(t)

    breaks = [0.0, *signal.breakpoints, times[-1]]
    xs, ts = [], []
    x = np.zeros(12)
    for t0, t1 in zip(breaks[:-1], breaks[1:], strict=True):
        grid = times[(times >= t0) & (times <= t1)]
        sol = solve_ivp(rhs, (t0, t1), x, t_eval=grid, rtol=1e-10, atol=1e-12, method="DOP853")
        xs.append(sol.y.T)
        ts.append(sol.t)
        x = sol.y[:, -1]
    t = np.concatenate(ts)
    keep = np.concatenate([[True], np.diff(t) > 0])
    return np.concatenate(xs)[keep]


@pytest.mark.parametrize(
    ("name", "state", "amplitude"),
    [("elevator", "q", 0.2), ("rudder", "r", 0.5), ("aileron", "p", 0.5)],
)
def test_small_doublet_response_matches_the_linear_model(b747, name, state, amplitude):
    """A 0.2-0.5 deg doublet: the nonlinear simulation's perturbation of the responding rate stays
    within 2 % of the peak of the linear model's (x_dot = A x + B u about the same trim), over
    20 s; the difference is second order in the amplitude (Etkin & Reid Sec. 5.2)."""
    vehicle, point, lin = b747
    signal = doublet(math.radians(amplitude), start_s=1.0, width_s=1.5)
    history = simulate(vehicle, point, {name: signal}, t_final=20.0, dt_output=0.1)
    linear = _linear_response(lin, name, signal, history.index.to_numpy())
    k = lin.state_names.index(state)
    nonlinear = history[state].to_numpy() - point.state[k]
    peak = np.abs(linear[:, k]).max()
    assert peak > 1e-4
    assert np.abs(nonlinear - linear[:, k]).max() < 0.02 * peak


def test_step_and_doublet_shapes():
    """doublet: +A, then -A, then 0; step: 0 before, A from its start."""
    d, s = doublet(2.0, start_s=1.0, width_s=0.5), step(-1.5, start_s=2.0)
    assert [d(t) for t in (0.9, 1.0, 1.49, 1.5, 1.99, 2.0)] == [0.0, 2.0, 2.0, -2.0, -2.0, 0.0]
    assert [s(t) for t in (1.99, 2.0, 50.0)] == [0.0, -1.5, -1.5]


def test_time_history_columns_and_plot(b747):
    """The time history holds states, inputs and air data; the unperturbed trim stays put (to
    1e-9 of the speed); the plot helper draws one panel per column."""
    vehicle, point, _ = b747
    history = simulate(vehicle, point, t_final=5.0, dt_output=0.5)
    assert {"u", "h", "elevator", "throttle", "alpha_rad", "speed_fps", "n_z"} <= set(
        history.columns
    )
    assert np.abs(history["speed_fps"] - point.speed_fps).max() < 1e-9 * point.speed_fps
    assert history["n_z"].to_numpy() == pytest.approx(1.0, abs=1e-9)
    fig = plot_time_history(history, ["alpha_rad", "q", "speed_fps"])
    assert len(fig.axes) == 3
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_a_batch_is_as_accurate_as_its_cases_simulated_one_at_a_time(b747):
    """Two doublets integrated as one system (elevator to 3 s, aileron to 2 s): each
    history ends at its own t_final on the output grid, and differs from a tightly integrated
    single simulation (rtol = atol = 1e-11) by no more than that case simulated alone at the
    default tolerances does, within a factor of 2 and 1e-9 of the state's peak."""
    vehicle, point, _ = b747
    amplitude = math.radians(2.0)
    finals = {"elevator": 3.0, "aileron": 2.0}
    inputs = [{name: doublet(amplitude, 1.0, 1.0)} for name in finals]
    histories = simulate_batch(vehicle, point, inputs, list(finals.values()), dt_output=0.1)
    for (name, t_final), case, batched in zip(finals.items(), inputs, histories, strict=True):
        alone = simulate(vehicle, point, case, t_final, dt_output=0.1)
        tight = simulate(vehicle, point, case, t_final, dt_output=0.1, rtol=1e-11, atol=1e-11)
        assert batched.index.equals(alone.index)
        assert batched.index[-1] == pytest.approx(t_final)
        states = list(alone.columns[:12])
        peak = tight[states].abs().max()
        error_batched = (batched[states] - tight[states]).abs().max()
        error_alone = (alone[states] - tight[states]).abs().max()
        assert (error_batched <= 2 * error_alone + 1e-9 * peak).all(), name
        for j, control in enumerate(INPUT_NAMES):  # its own doublet only, about the trim
            offset = batched[control].to_numpy() - point.controls[j]
            expected = amplitude if control == name else 0.0
            assert np.abs(offset).max() == pytest.approx(expected, abs=1e-15), (name, control)


def test_a_batch_names_what_it_cannot_simulate(b747):
    """One mapping where a list of them is due is a TypeError; no case, a t_final that is not
    positive or not one per case, an output step that is not positive, initial states of the
    wrong shape and an unknown input are ValueErrors; each message names what it refuses."""
    vehicle, point, _ = b747
    with pytest.raises(TypeError, match=r"one mapping \(or None\) per case, got one mapping"):
        simulate_batch(vehicle, point, {"elevator": step(0.1)})
    with pytest.raises(ValueError, match="inputs holds no case"):
        simulate_batch(vehicle, point, [])
    with pytest.raises(ValueError, match=r"t_final must be finite and > 0 s .*-1\.0"):
        simulate_batch(vehicle, point, [None, None], [5.0, -1.0])
    with pytest.raises(ValueError, match="t_final holds 3 values for 2 cases"):
        simulate_batch(vehicle, point, [None, None], [5.0, 4.0, 3.0])
    with pytest.raises(ValueError, match="dt_output must be finite and > 0 s, got 0.0"):
        simulate_batch(vehicle, point, [None], 5.0, dt_output=0.0)
    with pytest.raises(ValueError, match=r"initial_states must hold 2 rows of 12 states"):
        simulate_batch(vehicle, point, [None, None], 5.0, initial_states=[point.state])
    with pytest.raises(ValueError, match="unknown inputs \\['flap'\\]"):
        simulate_batch(vehicle, point, [None, {"flap": step(0.1)}], 5.0)


def test_an_input_that_jumps_at_a_breakpoint_is_not_read_before_it(b747, monkeypatch):
    """The 1 s of trim before a doublet starts at t = 1 s is one smooth segment: the integrator
    takes its 60-odd evaluations there, as it does with no input at all (within 20 %). Reading
    the doublet's +A at t = 1 s itself made the segment's last steps straddle the jump: 693
    evaluations before this was mended."""
    import importlib

    simulate_module = importlib.import_module("vehicle_assets.dynamics.simulate")  # the module
    vehicle, point, _ = b747
    calls = []
    counted = simulate_module.evaluate

    def counting(*args, **kwargs):
        calls.append(1)
        return counted(*args, **kwargs)

    monkeypatch.setattr(simulate_module, "evaluate", counting)
    simulate(vehicle, point, None, t_final=1.0, dt_output=0.1)
    without_input = len(calls)
    calls.clear()
    simulate(vehicle, point, {"elevator": doublet(math.radians(2.0), 1.0, 1.0)}, 1.0, dt_output=0.1)
    assert len(calls) <= 1.2 * without_input
