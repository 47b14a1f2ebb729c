"""The report's computation: the expansion of every metric checked against Monte Carlo, the Level
tables by Monte Carlo and by the surrogate, then the tables, figures, page and files."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd

from vehicle_assets.uncertainty.distributions import distribution_names
from vehicle_assets.uncertainty.levels import (
    compare_level_probabilities,
    level_probabilities,
    surrogate_level_probabilities,
)
from vehicle_assets.uncertainty.propagation import propagate
from vehicle_assets.uncertainty.report.figures import category_limits, report_figures
from vehicle_assets.uncertainty.report.files import write_report
from vehicle_assets.uncertainty.report.markdown import render_markdown
from vehicle_assets.uncertainty.report.result import HQReport
from vehicle_assets.uncertainty.report.tables import (
    levels_of_valid,
    moments_table,
    sample_table,
    sobol_tables,
)

NO_METRIC_ERROR = "Eq. 3 coefficient offsets only (no calibrated metric error)"


class MetricError(Protocol):
    """An error added to the metric samples before their Levels are rated (e.g.
    uncertainty.calibration.MetricErrorModel)."""

    def apply(self, metrics: pd.DataFrame, seed: int | None = None) -> pd.DataFrame: ...

    def describe(self) -> str: ...


def probabilistic_hq_report(
    metric_fn: Callable[[pd.DataFrame], pd.DataFrame],
    distribution,
    levels_fn: Callable[[pd.DataFrame], Mapping[str, Any] | pd.DataFrame],
    *,
    output_dir: str | Path | None = None,
    title: str = "Probabilistic handling qualities",
    category: str | None = None,
    order: int | None = None,
    samples: int | None = None,
    rule: str = "sobol",
    seed: int = 0,
    mc_samples: int = 10_000,
    surrogate_samples: int = 100_000,
    confidence: float = 0.95,
    strict: bool = False,
    figures: bool = True,
    metric_error: MetricError | None = None,
    **propagate_options: Any,
) -> HQReport:
    """PCE per metric, Sobol indices, Level probabilities (MC and PCE) and a Markdown report.

    Writes report.md, moments.csv, level_probabilities.csv, sobol_first.csv, sobol_total.csv,
    samples.parquet (every Monte Carlo sample, failed ones with their reason) and the figures
    into ``output_dir`` when given. ``category`` ("B"/"C") chooses the limits drawn on figures.

    ``metric_error``: a calibrated error of the metrics (MetricError), added to every Monte Carlo
    and surrogate sample's metrics before their Levels are rated; the Level tables are then the
    calibrated ones, ``level_probabilities_mc_uncalibrated`` keeps the Levels of the metrics
    without it (Eq. 3 alone), and the samples carry both (``calibrated_<metric>``,
    ``uncalibrated_level_<mode>``). The expansion, moments and Sobol indices are the metrics'
    without it (the error is independent of the inputs and added after).
    """
    names = distribution_names(distribution) or tuple(f"x{i}" for i in range(len(distribution)))
    category_limits(category)  # an unknown category fails here, before the propagation

    def model(x: np.ndarray) -> pd.DataFrame:
        return metric_fn(pd.DataFrame(x, columns=list(names)))

    model.input_names = names
    result = propagate(
        model,
        distribution,
        order=order,
        samples=samples,
        rule=rule,
        seed=seed,
        mc_samples=mc_samples,
        strict=strict,
        **propagate_options,
    )
    mc_eval = result.monte_carlo.evaluation
    mc_metrics = pd.DataFrame(mc_eval.outputs, columns=list(result.output_names))
    network_levels = levels_of_valid(levels_fn, mc_metrics, mc_eval.valid)
    if metric_error is None:
        rated_metrics, mc_levels, rating_fn = mc_metrics, network_levels, levels_fn
    else:
        rated_metrics = metric_error.apply(mc_metrics, seed=seed + 2)
        mc_levels = levels_of_valid(levels_fn, rated_metrics, mc_eval.valid)

        def rating_fn(frame: pd.DataFrame):
            return levels_fn(metric_error.apply(frame, seed=seed + 3))

    table_mc = level_probabilities(mc_levels, confidence)
    table_pce, pce_metrics = surrogate_level_probabilities(
        result, rating_fn, n=surrogate_samples, seed=seed + 1, confidence=confidence
    )
    stored = sample_table(
        pd.DataFrame(mc_eval.inputs, columns=list(names)),
        mc_metrics,
        mc_levels,
        mc_eval.valid,
        mc_eval.reasons,
    )
    uncalibrated = None
    if metric_error is not None:
        uncalibrated = level_probabilities(network_levels, confidence)
        for column in mc_metrics.columns:
            stored[f"calibrated_{column}"] = rated_metrics[column].to_numpy(float)
        for mode, values in network_levels.items():
            stored[f"uncalibrated_level_{mode}"] = values
    sobol_first, sobol_total = sobol_tables(result, names)
    report = HQReport(
        title=title,
        category=category,
        propagation=result,
        moments=moments_table(result),
        sobol_first=sobol_first,
        sobol_total=sobol_total,
        level_probabilities_mc=table_mc,
        level_probabilities_pce=table_pce,
        level_comparison=compare_level_probabilities(table_mc, table_pce),
        samples=stored,
        excluded=result.excluded,
        markdown="",
        surrogate_samples=surrogate_samples,
        error_model=NO_METRIC_ERROR if metric_error is None else metric_error.describe(),
        level_probabilities_mc_uncalibrated=uncalibrated,
    )
    if figures:
        report.figures = report_figures(
            stored, pce_metrics, sobol_first, sobol_total, report.level_comparison, category
        )
    report.markdown = render_markdown(report, figure_names=list(report.figures))
    if output_dir is not None:
        report.files = write_report(report, output_dir)
    return report
