"""The report's four figures: metric distributions and mode planes with the MIL-F-8785C limits,
Sobol indices, and P(Level 1) by Monte Carlo and by the surrogate.

The limits are those of ``dynamics.handling_qualities.CRITERIA`` (through ``column_limits``), the
one table the classifier reads; they are drawn only. Two imports wait until a figure or a limit
is asked for: matplotlib (about 0.7-1.1 s) and the dynamics package, which imports torch (about
2-3.5 s; both measured on the development machine), so that ``import vehicle_assets.uncertainty``
stays light for analytic models.
"""

from __future__ import annotations

import base64
import io
import math
from typing import Any

import numpy as np
import pandas as pd

HQ_METRICS: dict[str, str] = {
    "short_period_wn_rad_s": "short-period natural frequency (rad/s)",
    "short_period_zeta": "short-period damping ratio",
    "phugoid_wn_rad_s": "phugoid natural frequency (rad/s)",
    "phugoid_zeta": "phugoid damping ratio",
    "dutch_roll_wn_rad_s": "Dutch-roll natural frequency (rad/s)",
    "dutch_roll_zeta": "Dutch-roll damping ratio",
    "roll_time_constant_s": "roll-mode time constant (s)",
    "roll_eigenvalue_real": "roll-mode eigenvalue (1/s; -1/time constant)",
    "spiral_eigenvalue_real": "spiral-mode eigenvalue (1/s; > 0 divergent)",
    "spiral_time_constant_s": "spiral-mode time constant (s; negative if divergent)",
    "spiral_time_to_double_s": "spiral-mode time to double amplitude (s)",
    "short_period_cap_1_per_g_s2": "control anticipation parameter (1/(g s^2))",
}
"""Axis labels of the mode columns (``dynamics.modes.MODE_COLUMNS`` names) a report may hold."""

LEVEL_COLOURS = {1: "tab:green", 2: "tab:orange", 3: "tab:red"}
MAX_FIGURE_WIDTH_PX = 860
"""The widest a figure is saved: it then fits Dagster's metadata dialog and MLflow's viewer."""
FIGURE_DPI = 110


def figure_png(fig, max_width_px: int = MAX_FIGURE_WIDTH_PX, dpi: float = FIGURE_DPI) -> bytes:
    """The figure as PNG at `dpi`, or less where that keeps it within `max_width_px`."""
    width_in = float(fig.get_size_inches()[0])
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=min(dpi, max_width_px / width_in))
    return buffer.getvalue()


def png_data_uri(png: bytes) -> str:
    """A PNG as a `data:` URI, for an image inline in Markdown or HTML."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def category_limits(category: str | None) -> dict[str, dict[int, tuple[float, float]]]:
    """The limits drawn for a MIL-F-8785C category: column -> Level -> (low, high); none for
    None. Raises ValueError for a category that MIL-F-8785C's table does not have."""
    if category is None:
        return {}
    from vehicle_assets.dynamics.handling_qualities import CATEGORIES, column_limits

    if category not in CATEGORIES:
        raise ValueError(f"category must be one of {sorted(CATEGORIES)} or None, got {category!r}")
    return column_limits(category)


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _limit_lines(ax, limits: dict[int, tuple[float, float]] | None, vertical: bool = True) -> None:
    """Dashed lines at a metric's finite limits, coloured by Level (each value drawn once)."""
    drawn = set()
    for level, (low, high) in (limits or {}).items():
        for value in (low, high):
            if not math.isfinite(value) or value in drawn or (value == 0.0 and level > 1):
                continue
            drawn.add(value)
            line = ax.axvline if vertical else ax.axhline
            line(value, color=LEVEL_COLOURS[level], ls="--", lw=1.2, label=f"Level {level} limit")


def mode_distribution_figure(
    samples: pd.DataFrame, surrogate: pd.DataFrame, category: str | None = None
):
    """Histogram of each metric (Monte Carlo) with the surrogate's density and the Level limits."""
    limits = category_limits(category)
    metrics = list(surrogate.columns)
    cols = min(3, len(metrics))
    rows = math.ceil(len(metrics) / cols)
    fig = _figure(4.6 * cols, 3.4 * rows)
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    valid = samples["valid"].to_numpy(dtype=bool)
    for ax, metric in zip(axes, metrics, strict=False):
        mc = samples.loc[valid, metric].to_numpy(dtype=float)
        pce = surrogate[metric].to_numpy(dtype=float)
        lo, hi = np.percentile(np.concatenate([mc, pce]), [0.1, 99.9])
        bins = np.linspace(lo, hi, 50) if hi > lo else 10
        ax.hist(mc, bins=bins, density=True, color="tab:gray", alpha=0.6, label="Monte Carlo")
        ax.hist(pce, bins=bins, density=True, histtype="step", color="k", lw=1.2, label="PCE")
        _limit_lines(ax, limits.get(metric))
        ax.set_xlabel(HQ_METRICS.get(metric, metric))
        ax.set_ylabel("density")
        handles, labels = ax.get_legend_handles_labels()
        unique = dict(zip(labels, handles, strict=True))
        ax.legend(unique.values(), unique.keys(), fontsize=7)
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    fig.suptitle(
        "Mode distributions" + (f" on MIL-F-8785C Category {category} limits" if category else "")
    )
    return fig


def mode_plane_figure(samples: pd.DataFrame, category: str | None = None):
    """Samples in the Dutch-roll (zeta, wn) plane and the short-period (zeta, CAP) plane with the
    Level 1 boundaries; None when neither pair of metrics is present."""
    limits = category_limits(category)
    valid = samples["valid"].to_numpy(dtype=bool)
    pairs = []
    if {"dutch_roll_zeta", "dutch_roll_wn_rad_s"} <= set(samples.columns):
        pairs.append(("dutch_roll_zeta", "dutch_roll_wn_rad_s"))
    if {"short_period_zeta", "short_period_cap_1_per_g_s2"} <= set(samples.columns):
        pairs.append(("short_period_zeta", "short_period_cap_1_per_g_s2"))
    elif {"short_period_zeta", "short_period_wn_rad_s"} <= set(samples.columns):
        pairs.append(("short_period_zeta", "short_period_wn_rad_s"))
    if not pairs:
        return None
    fig = _figure(5.2 * len(pairs), 4.4)
    axes = np.atleast_1d(fig.subplots(1, len(pairs)))
    for ax, (xm, ym) in zip(axes, pairs, strict=True):
        mode = xm.rsplit("_", 1)[0]
        level_col = f"level_{mode}" if f"level_{mode}" in samples.columns else "level_airplane"
        x = samples.loc[valid, xm].to_numpy(dtype=float)
        y = samples.loc[valid, ym].to_numpy(dtype=float)
        lv = samples.loc[valid, level_col].to_numpy(dtype=float)
        colours = np.array([LEVEL_COLOURS.get(int(v), "k") if np.isfinite(v) else "k" for v in lv])
        ax.scatter(x, y, s=3, c=colours, alpha=0.4)
        _limit_lines(ax, limits.get(xm), vertical=True)
        _limit_lines(ax, limits.get(ym), vertical=False)
        if xm == "dutch_roll_zeta" and category is not None:
            limit = limits["dutch_roll_zeta_wn_rad_s"][1][0]
            zeta = np.linspace(max(x.min(), 1e-3), max(x.max(), 0.2), 200)
            ax.plot(zeta, limit / zeta, color=LEVEL_COLOURS[1], lw=1.2, label=f"zeta wn = {limit}")
            ax.set_ylim(0.0, max(y.max(), 0.5) * 1.1)
        if ym == "short_period_cap_1_per_g_s2":
            ax.set_yscale("log")
        ax.set_xlabel(HQ_METRICS.get(xm, xm))
        ax.set_ylabel(HQ_METRICS.get(ym, ym))
        ax.set_title(
            "samples coloured by the airplane's Level (green 1, orange 2, red 3)", fontsize=8
        )
    return fig


def sobol_figure(first: pd.DataFrame, total: pd.DataFrame):
    """Bar chart per metric: total (light) and first-order (dark) Sobol index of each input."""
    metrics = list(first.columns)
    cols = min(3, len(metrics))
    rows = math.ceil(len(metrics) / cols)
    height = max(2.6, 0.28 * len(first.index) + 1.2)
    fig = _figure(4.8 * cols, height * rows)
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    ypos = np.arange(len(first.index))
    for ax, metric in zip(axes, metrics, strict=False):
        ax.barh(ypos, total[metric].to_numpy(), color="tab:blue", alpha=0.35, label="total")
        ax.barh(ypos, first[metric].to_numpy(), height=0.5, color="tab:blue", label="first order")
        ax.set_yticks(ypos, [str(i) for i in first.index], fontsize=7)
        ax.invert_yaxis()
        ax.set_xlim(0.0, 1.0)
        ax.set_title(metric, fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    fig.suptitle("Sobol indices: which uncertainty drives each metric")
    return fig


def level_probability_figure(comparison: pd.DataFrame):
    """P(Level 1) per mode and for the airplane: Monte Carlo with its interval, and the PCE."""
    fig = _figure(max(4.0, 1.1 * len(comparison) + 2), 3.6)
    ax = fig.subplots()
    x = np.arange(len(comparison))
    mc = comparison["p_level1_mc"].to_numpy(dtype=float)
    err = np.vstack(
        [mc - comparison["p_level1_mc_low"].to_numpy(), comparison["p_level1_mc_high"] - mc]
    )
    ax.bar(x, mc, color="tab:green", alpha=0.6, label="Monte Carlo")
    ax.errorbar(x, mc, yerr=err, fmt="none", ecolor="k", capsize=4)
    ax.scatter(x, comparison["p_level1_pce"], color="k", marker="D", zorder=3, label="PCE")
    ax.set_xticks(x, list(comparison.index), rotation=20)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("P(Level 1)")
    ax.legend(fontsize=8)
    return fig


def report_figures(
    samples: pd.DataFrame,
    surrogate: pd.DataFrame,
    first: pd.DataFrame,
    total: pd.DataFrame,
    comparison: pd.DataFrame,
    category: str | None,
) -> dict[str, Any]:
    """The report's figures by name (the mode planes only where their metrics are present)."""
    figures = {
        "mode_distributions": mode_distribution_figure(samples, surrogate, category),
        "sobol_indices": sobol_figure(first, total),
        "level_probabilities": level_probability_figure(comparison),
    }
    plane = mode_plane_figure(samples, category)
    if plane is not None:
        figures["mode_planes"] = plane
    return figures
