"""The report on disk: its Markdown page, a self-contained HTML page, CSV tables, samples and
figures in one folder."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from vehicle_assets.uncertainty.report.figures import png_data_uri
from vehicle_assets.uncertainty.report.html import render_html
from vehicle_assets.uncertainty.report.markdown import render_markdown
from vehicle_assets.uncertainty.report.result import HQReport


def write_report(
    report: HQReport, output_dir: str | Path, figure_links: Mapping[str, str] | None = None
) -> dict[str, Path]:
    """Write the Markdown page, the HTML page, its CSV tables, the samples and the figures (each
    at most MAX_FIGURE_WIDTH_PX wide); return the paths.

    report.md references each figure by `figure_links[name]` where given (a viewer that cannot
    read the folder, such as MLflow's, needs a URL), else by its file name beside the page;
    report.html holds the figures inline and needs nothing beside it.
    """
    folder = Path(output_dir)
    folder.mkdir(parents=True, exist_ok=True)
    files = {
        "report": folder / "report.md",
        "html": folder / "report.html",
        "moments": folder / "moments.csv",
        "level_probabilities": folder / "level_probabilities.csv",
        "level_probabilities_pce": folder / "level_probabilities_pce.csv",
        "sobol_first": folder / "sobol_first.csv",
        "sobol_total": folder / "sobol_total.csv",
        "samples": folder / "samples.parquet",
    }
    names = list(report.figures)
    markdown = (
        report.markdown
        if figure_links is None
        else render_markdown(report, names, figure_links=figure_links)
    )
    files["report"].write_text(markdown)
    report.moments.to_csv(files["moments"])
    report.level_probabilities_mc.to_csv(files["level_probabilities"])
    report.level_probabilities_pce.to_csv(files["level_probabilities_pce"])
    report.sobol_first.to_csv(files["sobol_first"])
    report.sobol_total.to_csv(files["sobol_total"])
    report.samples.to_parquet(files["samples"], index=False)
    if report.level_probabilities_mc_uncalibrated is not None:
        files["level_probabilities_uncalibrated"] = folder / "level_probabilities_uncalibrated.csv"
        report.level_probabilities_mc_uncalibrated.to_csv(files["level_probabilities_uncalibrated"])
    inline = {}
    for name in report.figures:
        path = folder / f"{name}.png"
        png = report.figure_png(name)
        path.write_bytes(png)
        files[f"figure_{name}"] = path
        inline[name] = png_data_uri(png)
    page = render_markdown(report, names, figure_links=inline)
    files["html"].write_text(render_html(page, report.title))
    return files


def inline_markdown(report: HQReport, folder: str | Path) -> str:
    """The report page with its figures inline (`data:` URIs of the PNGs `write_report` wrote
    into `folder`), for a viewer that shows Markdown alone, such as Dagster's metadata."""
    links = {
        name: png_data_uri((Path(folder) / f"{name}.png").read_bytes()) for name in report.figures
    }
    return render_markdown(report, list(report.figures), figure_links=links)
