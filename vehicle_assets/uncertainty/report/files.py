"""The report on disk: its Markdown page, CSV tables, samples and figures in one folder."""

from __future__ import annotations

from pathlib import Path

from vehicle_assets.uncertainty.report.result import HQReport


def write_report(report: HQReport, output_dir: str | Path) -> dict[str, Path]:
    """Write the Markdown page, its CSV tables, the samples and the figures; return the paths."""
    folder = Path(output_dir)
    folder.mkdir(parents=True, exist_ok=True)
    files = {
        "report": folder / "report.md",
        "moments": folder / "moments.csv",
        "level_probabilities": folder / "level_probabilities.csv",
        "level_probabilities_pce": folder / "level_probabilities_pce.csv",
        "sobol_first": folder / "sobol_first.csv",
        "sobol_total": folder / "sobol_total.csv",
        "samples": folder / "samples.parquet",
    }
    files["report"].write_text(report.markdown)
    report.moments.to_csv(files["moments"])
    report.level_probabilities_mc.to_csv(files["level_probabilities"])
    report.level_probabilities_pce.to_csv(files["level_probabilities_pce"])
    report.sobol_first.to_csv(files["sobol_first"])
    report.sobol_total.to_csv(files["sobol_total"])
    report.samples.to_parquet(files["samples"], index=False)
    if report.level_probabilities_mc_uncalibrated is not None:
        files["level_probabilities_uncalibrated"] = folder / "level_probabilities_uncalibrated.csv"
        report.level_probabilities_mc_uncalibrated.to_csv(files["level_probabilities_uncalibrated"])
    for name, fig in report.figures.items():
        path = folder / f"{name}.png"
        fig.savefig(path, dpi=110)
        files[f"figure_{name}"] = path
    return files
