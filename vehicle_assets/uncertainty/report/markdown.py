"""The report's Markdown page: method, excluded samples, moments, Level probabilities, Sobol
indices and the figures (referenced as ``<name>.png`` beside the page)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from vehicle_assets.uncertainty.report.result import HQReport
from vehicle_assets.uncertainty.report.tables import level_summary


def markdown_table(frame: pd.DataFrame, digits: int = 4) -> str:
    """A frame as a Markdown table: its index first, floats to `digits` significant figures,
    booleans as yes/no and NaN as an empty cell."""

    def fmt(v: Any) -> str:
        if isinstance(v, (bool, np.bool_)):
            return "yes" if v else "no"
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        if isinstance(v, (float, np.floating)):
            return "" if np.isnan(v) else f"{v:.{digits}g}"
        return str(v)

    header = [frame.index.name or ""] + [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for idx, row in frame.iterrows():
        lines.append("| " + " | ".join([str(idx)] + [fmt(v) for v in row.to_numpy()]) + " |")
    return "\n".join(lines)


def error_model_lines(report: HQReport) -> list[str]:
    """The metamodel error model the Levels were rated with and, when a calibrated metric error
    was added, P(Level) by Monte Carlo with it and without it (Eq. 3 alone)."""
    lines = ["## Metamodel error model", "", f"Levels rated with: {report.error_model}.", ""]
    before = report.level_probabilities_mc_uncalibrated
    if before is not None:
        after = report.level_probabilities_mc
        columns = {
            "p_level1": after["p_level1"],
            "p_level1_uncalibrated": before["p_level1"].reindex(after.index),
            "p_level_le2": after["p_level_le2"],
            "p_level_le2_uncalibrated": before["p_level_le2"].reindex(after.index),
        }
        lines += [
            "Monte Carlo P(Level) with the calibrated metric error and without it (the metrics "
            "of Eq. 3's coefficient offsets alone):",
            "",
            markdown_table(pd.DataFrame(columns, index=after.index)),
            "",
        ]
    return lines


def render_markdown(report: HQReport, figure_names: list[str] | None = None) -> str:
    """The report page (figures referenced as ``<name>.png`` beside it)."""
    r = report.propagation
    c = r.check
    mc = r.monte_carlo
    lines = [f"# {report.title}", ""]
    if report.category:
        lines.append(f"MIL-F-8785C Class III, Category {report.category}.")
    lines += [
        "",
        "## Method",
        "",
        f"Polynomial-chaos expansion of order {r.order} by point collocation on "
        f"{r.samples_used} {c['criteria']['rule'].replace('_', '-')} nodes of the joint "
        f"distribution of {len(r.input_names)} variables ({', '.join(r.input_names)}), checked "
        f"against {mc.n if mc else 0} plain Monte Carlo samples.",
        f"Convergence check: {'passed' if r.converged else 'FAILED'}"
        + ("" if r.converged else f" ({c['reason']})")
        + f"; criteria {c['criteria']}.",
        "",
    ]
    lines += error_model_lines(report)
    lines += ["## Samples without a result", ""]
    if report.excluded:
        lines.append(
            "These samples gave no metrics and are left out of every estimate (count: reason):"
        )
        lines.append("")
        lines += [f"- {n}: {reason}" for reason, n in sorted(report.excluded.items())]
        c_mc, c_col = c["excluded_monte_carlo"], c["excluded_collocation"]
        lines += [
            "",
            f"(Monte Carlo: {sum(c_mc.values())} of {mc.n_requested if mc else 0}; collocation "
            f"nodes: {sum(c_col.values())} of {r.samples_used}.)",
        ]
    else:
        lines.append("None: every sample gave finite metrics.")
    lines += ["", "## Metric moments (PCE vs Monte Carlo)", "", markdown_table(report.moments), ""]
    failing = {m: o["reason"] for m, o in c.get("outputs", {}).items() if not o["converged"]}
    if failing:
        lines += [
            "Expansions that failed their check (use the Monte Carlo numbers for these; their "
            "PCE-based probabilities and Sobol indices are approximate):",
            "",
        ]
        lines += [f"- {m}: {why}" for m, why in failing.items()]
        lines.append("")
    conf = report.level_probabilities_mc.attrs.get("confidence", 0.95)
    summary = level_summary(report.level_probabilities_mc, report.level_probabilities_pce)
    lines += [
        "## Probability of each Level",
        "",
        f"Monte Carlo estimates with {100 * conf:.0f} % Wilson intervals, and the estimate from "
        f"the surrogate (the PCE sampled {report.surrogate_samples} times); `airplane` is the "
        "worst mode at each sample (Level 1 in every mode). The surrogate is fitted to the "
        "samples that gave metrics, so its probabilities are conditional on a result (trim "
        "found); the Monte Carlo ones leave the excluded samples out, counted above.",
        "",
        markdown_table(summary),
        "",
        "## Sobol indices",
        "",
        "First-order (share of the variance from each input alone):",
        "",
        markdown_table(report.sobol_first.round(4)),
        "",
        "Total (including interactions):",
        "",
        markdown_table(report.sobol_total.round(4)),
        "",
        "Sum of first-order indices per metric: "
        + ", ".join(
            f"{m} {s:.3f}" for m, s in zip(r.output_names, c["sobol_first_sum"], strict=True)
        )
        + " (at most 1 by construction of the orthonormal expansion).",
        "",
        "Largest contributor to each metric's variance (total index): "
        + "; ".join(
            f"{m}: {report.sobol_total[m].idxmax()} ({report.sobol_total[m].max():.2f})"
            for m in report.sobol_total.columns
        )
        + ".",
        "",
    ]
    if figure_names:
        lines += ["## Figures", ""]
        lines += [f"![{name}]({name}.png)" for name in figure_names]
        lines.append("")
    return "\n".join(lines)
