"""Modes of motion from a linearisation, identified from eigenvectors, for one or many airplanes.

The eigenproblem is that of the eight states u, v, w, p, q, r, phi, theta: heading and position
(psi, x_N, y_E, h) are left out (flat earth, frozen altitude), as the textbooks do. Each
eigenvector is made non-dimensional (u/V, v/V, w/V, rates divided by max(|lambda|, 1e-3) so that
they compare with angles, phi, theta); its longitudinal content is the share of
|u|^2 + |w|^2 + |q|^2 + |theta|^2. The four most longitudinal roots are the longitudinal modes:

- short period: the pair (complex conjugates, or two real roots) with the larger alpha content
  |alpha|^2 / (|alpha|^2 + |u/V|^2); the phugoid is the other pair, which has large u and theta.
- dutch roll: of the four lateral roots, the pair with the larger sideslip content
  |beta|^2 / (|beta|^2 + |phi|^2); roll: the faster of the other two (real) roots; spiral: the
  slower. If the other two are complex (a coupled roll-spiral "lateral phugoid"), roll and spiral
  both report that pair, with "coupled": True.

A pair of real roots l1, l2 is reported with its equivalent wn = sqrt(|l1 l2|) and
zeta = -(l1 + l2) / (2 wn) (>= 1 for two stable roots). Pairs report eigenvalue (the root with
Im >= 0, or the slower real root), wn, zeta, eigenvalues (both), time_to_double_s (inf if
stable); real modes report eigenvalue, time_constant_s = -1/lambda, time_to_double_s =
ln 2 / lambda when unstable (inf if stable), time_to_half_s = -ln 2 / lambda when stable (inf
if unstable). The short period also reports n_alpha_per_rad (load factor per radian of alpha,
(V/g)(-Z_w/m) in stability axes) and cap_1_per_g_s2 = wn^2 / n_alpha.

The same metrics as table columns (`mode_frame`, named `<mode>_<metric>` as MODE_COLUMNS lists
them) are what the dynamics assets store and what the uncertainty package expands.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from vehicle_assets.dynamics.inputs import number_array
from vehicle_assets.units import G_FPS2

_MODE_STATES = (0, 1, 2, 3, 4, 5, 6, 7)
_LONG = (0, 2, 4, 7)
_PAIRINGS = (((0, 1), (2, 3)), ((0, 2), (1, 3)), ((0, 3), (1, 2)))
LN2 = math.log(2.0)


def time_to_double(rate: Any) -> np.ndarray:
    """ln 2 / rate: the seconds a root of real part `rate` (1/s) takes to double its amplitude,
    inf where it does not grow (rate <= 0, or NaN). The relation is its own inverse: for a time
    to double T it gives the largest real part that doubles no faster than T."""
    rate = np.asarray(rate, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rate > 0, LN2 / np.where(rate > 0, rate, 1.0), np.inf)


def time_constant(rate: Any) -> np.ndarray:
    """-1 / rate: the time constant (s) of a real root `rate` (1/s), negative when it diverges
    and inf at zero. Its own inverse: the root of a time constant."""
    rate = np.asarray(rate, float)
    with np.errstate(divide="ignore"):
        return np.where(rate != 0, -1.0 / np.where(rate != 0, rate, 1.0), np.inf)


def _as_batch(lin: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not (hasattr(lin, "A") and hasattr(lin, "state")):
        raise ValueError(f"lin = {lin!r} is not a linearisation (it needs .A and .state)")
    a = number_array("lin.A", lin.A)
    state = number_array("lin.state", lin.state)
    if a.ndim == 2:
        a, state = a[None], state[None]
    if a.ndim != 3 or a.shape[1:] != (12, 12) or state.shape != (a.shape[0], 12):
        raise ValueError(
            f"lin.A of shape {np.shape(lin.A)} and lin.state of shape {np.shape(lin.state)}: "
            "(12, 12) and (12,), or (n, 12, 12) and (n, 12), are needed"
        )
    speed = np.linalg.norm(state[:, :3], axis=1)
    alpha = np.arctan2(state[:, 2], state[:, 0])
    return a, speed, alpha


def _pair_split(values: np.ndarray, score: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For groups of four roots (n, 4): indices (n, 2) of the pair with the higher score and of the
    other pair, keeping complex conjugates together."""
    n = values.shape[0]
    best = np.full(n, -np.inf)
    hi = np.zeros((n, 2), int)
    lo = np.zeros((n, 2), int)
    tol = 1e-9 * (1.0 + np.abs(values).max(-1))
    is_complex = np.abs(values.imag) > tol[:, None]
    for first, second in _PAIRINGS:
        ok = np.ones(n, bool)
        for i, j in (first, second):
            both_real = ~is_complex[:, i] & ~is_complex[:, j]
            conj = np.abs(values[:, i] - np.conj(values[:, j])) <= 1e-6 * (
                1.0 + np.abs(values[:, i])
            )
            ok &= both_real | (conj & is_complex[:, i])
        s1 = score[:, list(first)].mean(-1)
        s2 = score[:, list(second)].mean(-1)
        gap = np.abs(s1 - s2) + np.where(ok, 0.0, -np.inf)
        better = gap > best
        best = np.where(better, gap, best)
        first_high = (s1 >= s2)[:, None]
        f, s = np.array(first), np.array(second)
        hi = np.where(better[:, None], np.where(first_high, f, s), hi)
        lo = np.where(better[:, None], np.where(first_high, s, f), lo)
    return hi, lo


def _pair_metrics(l1: np.ndarray, l2: np.ndarray) -> dict[str, np.ndarray]:
    complex_pair = np.abs(l1.imag) > 1e-12 * (1 + np.abs(l1))
    prod = (l1 * l2).real
    wn = np.sqrt(np.abs(prod))
    zeta = np.where(wn > 0, -(l1 + l2).real / (2 * np.where(wn > 0, wn, 1.0)), np.inf)
    slow = np.where(np.abs(l1) <= np.abs(l2), l1, l2)
    eig = np.where(complex_pair, np.where(l1.imag >= 0, l1, l2), slow)
    return {
        "eigenvalue": eig,
        "wn": wn,
        "zeta": zeta,
        "eigenvalues": np.stack([l1, l2], -1),
        "time_to_double_s": time_to_double(np.maximum(l1.real, l2.real)),
        "oscillatory": complex_pair,
    }


def _real_metrics(lam: np.ndarray) -> dict[str, np.ndarray]:
    re = lam.real
    return {
        "eigenvalue": lam,
        "time_constant_s": time_constant(re),
        "time_to_double_s": time_to_double(re),
        "time_to_half_s": time_to_double(-re),
    }


def modes_batch(lin: Any) -> dict[str, dict[str, np.ndarray]]:
    """Modes of n linearisations (A (n, 12, 12) and state (n, 12)): arrays per metric."""
    a_full, speed, alpha = _as_batch(lin)
    idx = np.array(_MODE_STATES)
    a = a_full[:, idx][:, :, idx]
    usable = np.isfinite(a).all(axis=(1, 2)) & np.isfinite(speed) & (speed > 0)
    if not usable.all():  # a case without a finite linearisation: its metrics are NaN
        a = np.where(usable[:, None, None], a, np.diag(-np.arange(1.0, 9.0)))
        speed = np.where(usable, speed, 1.0)
    values, vectors = np.linalg.eig(a)
    scale = np.maximum(np.abs(values), 1e-3)
    comp = vectors.copy()
    comp[:, 0:3, :] /= speed[:, None, None]
    comp[:, 3:6, :] /= scale[:, None, :]
    power = np.abs(comp) ** 2
    long_share = power[:, list(_LONG), :].sum(1) / power.sum(1)
    order = np.argsort(-long_share, axis=1, kind="stable")
    take = np.take_along_axis
    long_idx, lat_idx = order[:, :4], order[:, 4:]

    def group(ix):
        vals = take(values, ix, 1)
        p = np.stack([take(power[:, k, :], ix, 1) for k in range(8)], 1)
        return vals, p

    lv, lp = group(long_idx)
    alpha_score = lp[:, 2] / (lp[:, 2] + lp[:, 0] + 1e-300)
    sp, ph = _pair_split(lv, alpha_score)
    sp_m = _pair_metrics(take(lv, sp[:, :1], 1)[:, 0], take(lv, sp[:, 1:], 1)[:, 0])
    ph_m = _pair_metrics(take(lv, ph[:, :1], 1)[:, 0], take(lv, ph[:, 1:], 1)[:, 0])

    tv, tp = group(lat_idx)
    beta_score = tp[:, 1] / (tp[:, 1] + tp[:, 6] + 1e-300)
    dr, rest = _pair_split(tv, beta_score)
    dr_m = _pair_metrics(take(tv, dr[:, :1], 1)[:, 0], take(tv, dr[:, 1:], 1)[:, 0])
    r1, r2 = take(tv, rest[:, :1], 1)[:, 0], take(tv, rest[:, 1:], 1)[:, 0]
    coupled = np.abs(r1.imag) > 1e-12 * (1 + np.abs(r1))
    fast = np.where(np.abs(r1) >= np.abs(r2), r1, r2)
    slow = np.where(np.abs(r1) >= np.abs(r2), r2, r1)
    pos = np.where(r1.imag >= 0, r1, r2)
    roll = _real_metrics(np.where(coupled, pos, fast))
    spiral = _real_metrics(np.where(coupled, pos, slow))
    roll["coupled"] = spiral["coupled"] = coupled

    c, s = np.cos(alpha), np.sin(alpha)
    # -Z_w/m in stability axes: rotate the (u, w) block of A by alpha.
    a_uu, a_uw, a_wu, a_ww = a[:, 0, 0], a[:, 0, 2], a[:, 2, 0], a[:, 2, 2]
    a_ws_ws = s * s * a_uu - s * c * (a_uw + a_wu) + c * c * a_ww
    n_alpha = -a_ws_ws * speed / G_FPS2
    sp_m["n_alpha_per_rad"] = n_alpha
    sp_m["cap_1_per_g_s2"] = np.where(
        n_alpha > 0, sp_m["wn"] ** 2 / np.where(n_alpha > 0, n_alpha, 1.0), np.nan
    )
    found = {
        "short_period": sp_m,
        "phugoid": ph_m,
        "dutch_roll": dr_m,
        "roll": roll,
        "spiral": spiral,
    }
    if not usable.all():
        for metrics in found.values():
            for value in metrics.values():
                if value.dtype.kind in "fc":
                    value[~usable] = np.nan
    return found


def modes(lin: Any) -> dict[str, dict[str, Any]]:
    """Modes of one linearisation: mode -> metric -> value (complex eigenvalues, floats)."""
    a, speed, _ = _as_batch(lin)
    if not np.isfinite(number_array("lin.state", lin.state)).all():
        raise ValueError(f"lin.state = {np.asarray(lin.state).tolist()} is not finite")
    if a.shape[0] != 1:
        raise ValueError(f"lin holds {a.shape[0]} linearisations; modes is for one (modes_batch)")
    if not np.isfinite(a).all():
        raise ValueError(f"lin.A is not finite ({int((~np.isfinite(a)).sum())} NaN or inf terms)")
    if not (np.isfinite(speed[0]) and speed[0] > 0):
        raise ValueError(
            f"lin.state has airspeed {float(speed[0])!r}: the modes need speed_fps > 0"
        )
    batch = modes_batch(lin)
    out: dict[str, dict[str, Any]] = {}
    for mode, metrics in batch.items():
        out[mode] = {}
        for key, value in metrics.items():
            v = value[0]
            if key == "eigenvalues":
                out[mode][key] = tuple(complex(x) for x in v)
            elif key == "eigenvalue":
                out[mode][key] = complex(v)
            elif value.dtype == bool:
                out[mode][key] = bool(v)
            else:
                out[mode][key] = float(v)
    return out


def _mode_columns() -> dict[str, tuple[str, str]]:
    """Every mode's reported root (real and imaginary parts), then the metrics stored of it."""
    metrics = {
        "short_period": ("wn", "zeta", "cap_1_per_g_s2"),
        "phugoid": ("wn", "zeta"),
        "dutch_roll": ("wn", "zeta"),
        "roll": ("time_constant_s",),
        "spiral": ("time_constant_s", "time_to_double_s"),
    }
    columns: dict[str, tuple[str, str]] = {}
    for mode, keys in metrics.items():
        columns[f"{mode}_eigenvalue_real"] = (mode, "eigenvalue.real")
        columns[f"{mode}_eigenvalue_imag"] = (mode, "eigenvalue.imag")
        for key in keys:
            columns[column_name(mode, key)] = (mode, key)
    return columns


def column_name(mode: str, metric: str) -> str:
    """The column of a mode's metric: `<mode>_<metric>`, a frequency's with its unit (rad/s)."""
    return f"{mode}_{metric}_rad_s" if metric in ("wn", "zeta_wn") else f"{mode}_{metric}"


MODE_COLUMNS: dict[str, tuple[str, str]] = _mode_columns()
"""Column name -> (mode, key of the `modes` mapping; `eigenvalue.real`/`.imag` for the parts of
the reported root), in the order `mode_frame` writes them."""


def mode_frame(
    m: Mapping[str, Mapping[str, Any]], columns: Iterable[str] = tuple(MODE_COLUMNS)
) -> pd.DataFrame:
    """Modal metrics of a `modes`/`modes_batch` result as columns (MODE_COLUMNS names, in the
    order given); a metric the mapping lacks is NaN."""
    values: dict[str, np.ndarray] = {}
    for name in columns:
        mode, key = MODE_COLUMNS[name]
        if key.startswith("eigenvalue."):
            root = np.atleast_1d(np.asarray(m[mode]["eigenvalue"], dtype=complex))
            values[name] = root.real if key.endswith("real") else root.imag
        else:
            values[name] = np.atleast_1d(np.asarray(m[mode].get(key, np.nan), dtype=float))
    size = max(v.size for v in values.values())
    return pd.DataFrame({k: np.broadcast_to(v, (size,)).copy() for k, v in values.items()})
