"""Probabilistic handling-quality report: polynomial-chaos expansion of each metric, Sobol indices,
Level probabilities by Monte Carlo and by the surrogate, figures and a Markdown page.

The orchestration layer supplies three things and gets an :class:`HQReport` back from
:func:`probabilistic_hq_report`:

- ``metric_fn(inputs: DataFrame) -> DataFrame``: samples of the joint distribution (columns named
  as the distribution's variables) to handling-quality metrics (one column per metric, e.g. the
  names in :data:`HQ_METRICS`), with optional ``valid``/``reason`` columns for failed trims;
- ``distribution``: a chaospy joint distribution, best from
  :func:`vehicle_assets.uncertainty.joint_distribution` so that its variables have names;
- ``levels_fn(metrics: DataFrame) -> {mode: levels}``: the MIL-F-8785C classifier (Category
  bound in), e.g. :func:`vehicle_assets.uncertainty.mil_f_8785c_levels`.

The parts, each readable and testable alone:

- ``build``: the computation (propagation, Level tables by Monte Carlo and by the surrogate);
- ``result``: :class:`HQReport`, what the report says and the data it says it from;
- ``tables``: the tables built from the propagation and the samples;
- ``markdown``: the Markdown page;
- ``figures``: the four figures, with the MIL-F-8785C limits of
  ``dynamics.handling_qualities.CRITERIA`` drawn on them (drawn only: the Levels come from
  levels_fn);
- ``html``: the page as one self-contained HTML file (figures inline);
- ``files``: the page, the HTML page, tables, samples and figures written to a folder, and the
  page with its figures inline for a viewer of Markdown alone.
"""

from vehicle_assets.uncertainty.report.build import probabilistic_hq_report
from vehicle_assets.uncertainty.report.figures import (
    HQ_METRICS,
    level_probability_figure,
    mode_distribution_figure,
    mode_plane_figure,
    sobol_figure,
)
from vehicle_assets.uncertainty.report.files import inline_markdown, write_report
from vehicle_assets.uncertainty.report.html import render_html
from vehicle_assets.uncertainty.report.markdown import render_markdown
from vehicle_assets.uncertainty.report.result import HQReport
from vehicle_assets.uncertainty.report.tables import (
    level_summary,
    moments_table,
    recompute_level_probabilities,
)

__all__ = [
    "HQ_METRICS",
    "HQReport",
    "inline_markdown",
    "level_probability_figure",
    "level_summary",
    "mode_distribution_figure",
    "mode_plane_figure",
    "moments_table",
    "probabilistic_hq_report",
    "recompute_level_probabilities",
    "render_html",
    "render_markdown",
    "sobol_figure",
    "write_report",
]
