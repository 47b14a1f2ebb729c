"""The report's Markdown page: method, excluded samples, moments, Level probabilities, Sobol
indices and the figures (referenced as ``<name>.png`` beside the page, or by the links given:
URLs, or ``data:`` URIs for a page that needs no folder). Numbers print to 4 significant figures
and a table wider than MAX_TABLE_COLUMNS value columns is split, so the page fits a viewer."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from vehicle_assets.uncertainty.report.result import HQReport
from vehicle_assets.uncertainty.report.tables import level_summary

MAX_TABLE_COLUMNS = 6
"""The most value columns of one table; a wider frame becomes several, each with the index."""
MAX_REASONS_LISTED = 12
"""The most distinct reasons for samples without a result that the page lists one by one."""


def _number(value: Any, digits: int = 4) -> str:
    """A number for the page's text: floats to `digits` significant figures."""
    if isinstance(value, float | np.floating):
        return f"{value:.{digits}g}"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_number(v, digits)}" for k, v in value.items()) + "}"
    return str(value)


def markdown_table(frame: pd.DataFrame, digits: int = 4, max_columns: int | None = None) -> str:
    """A frame as a Markdown table: its index first, floats to `digits` significant figures,
    booleans as yes/no and NaN as an empty cell. With `max_columns`, a wider frame becomes
    several tables of at most that many value columns (each with the index)."""
    if max_columns is not None and len(frame.columns) > max_columns:
        return "\n\n".join(
            markdown_table(frame.iloc[:, first : first + max_columns], digits)
            for first in range(0, len(frame.columns), max_columns)
        )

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


def _excluded_lines(excluded: Mapping[str, int]) -> list[str]:
    """The reasons samples gave no metrics, most frequent first, at most MAX_REASONS_LISTED
    of them (a reason that quotes its sample's numbers is one line per sample) and a line
    counting the rest."""
    ranked = sorted(excluded.items(), key=lambda item: (-item[1], item[0]))
    lines = [f"- {n}: {reason}" for reason, n in ranked[:MAX_REASONS_LISTED]]
    rest = ranked[MAX_REASONS_LISTED:]
    if rest:
        lines.append(
            f"- {sum(n for _, n in rest)}: {len(rest)} other reasons (each sample's reason is in "
            "the stored samples)"
        )
    return lines


def render_markdown(
    report: HQReport,
    figure_names: list[str] | None = None,
    figure_links: Mapping[str, str] | None = None,
) -> str:
    """The report page; each figure referenced by ``figure_links[name]`` where given, else as
    ``<name>.png`` beside the page."""
    links = dict(figure_links or {})
    wide = MAX_TABLE_COLUMNS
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
        + f"; criteria {_number(c['criteria'])}.",
        "",
    ]
    lines += error_model_lines(report)
    lines += ["## Samples without a result", ""]
    if report.excluded:
        lines.append(
            "These samples gave no metrics and are left out of every estimate (count: reason):"
        )
        lines.append("")
        lines += _excluded_lines(report.excluded)
        c_mc, c_col = c["excluded_monte_carlo"], c["excluded_collocation"]
        lines += [
            "",
            f"(Monte Carlo: {sum(c_mc.values())} of {mc.n_requested if mc else 0}; collocation "
            f"nodes: {sum(c_col.values())} of {r.samples_used}.)",
        ]
    else:
        lines.append("None: every sample gave finite metrics.")
    lines += [
        "",
        "## Metric moments (PCE vs Monte Carlo)",
        "",
        markdown_table(report.moments, max_columns=wide),
        "",
    ]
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
        markdown_table(summary, max_columns=wide),
        "",
        "## Sobol indices",
        "",
        "First-order (share of the variance from each input alone):",
        "",
        markdown_table(report.sobol_first, 3, max_columns=wide),
        "",
        "Total (including interactions):",
        "",
        markdown_table(report.sobol_total, 3, max_columns=wide),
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
        lines += [f"![{name}]({links.get(name, name + '.png')})" for name in figure_names]
        lines.append("")
    return "\n".join(lines)
