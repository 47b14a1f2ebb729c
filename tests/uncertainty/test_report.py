"""The probabilistic handling-quality report on an analytic stand-in whose Level probabilities
have a closed form."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm

from vehicle_assets.dynamics.handling_qualities import column_limits
from vehicle_assets.uncertainty import joint_distribution
from vehicle_assets.uncertainty.report import (
    probabilistic_hq_report,
    recompute_level_probabilities,
)

S_SP, S_WN, S_DR = 0.06, 0.1, 0.03
ZETA_SP, ZETA_DR, WN_SP = 0.38, 0.12, 1.5
TRIM_FAILED = "trim failed: no equilibrium at this CG"


def stand_in_metrics(inputs: pd.DataFrame) -> pd.DataFrame:
    """Second-order modes with Gaussian errors: zeta_sp = 0.38 + e1, wn_sp = 1.5 exp(e2),
    zeta_dr = 0.12 + e3, wn_dr = 1.2 (1 + e2/2); 'trim' fails when the CG shift exceeds 0.97
    (1.5 % of samples; the metrics do not depend on it, so conditioning changes nothing)."""
    e1, e2, e3 = (inputs[c].to_numpy() for c in ("eps_zeta_sp", "eps_wn", "eps_zeta_dr"))
    failed = inputs["cg_shift"].to_numpy() > 0.97
    frame = pd.DataFrame(
        {
            "short_period_zeta": ZETA_SP + e1,
            "short_period_wn_rad_s": WN_SP * np.exp(e2),
            "dutch_roll_zeta": ZETA_DR + e3,
            "dutch_roll_wn_rad_s": 1.2 * (1 + 0.5 * e2),
        }
    )
    frame.loc[failed, :] = np.nan
    frame["valid"] = ~failed
    frame["reason"] = np.where(failed, TRIM_FAILED, "")
    return frame


def stand_in_levels(metrics: pd.DataFrame) -> dict:
    """Category B damping criteria only: short period 0.30-2.0 / 0.20-2.0 / >= 0.15 and Dutch
    roll >= 0.08 / 0.02 / 0 (MIL-F-8785C 3.2.2.1.2, 3.3.1.1)."""
    z = metrics["short_period_zeta"].to_numpy()
    d = metrics["dutch_roll_zeta"].to_numpy()
    sp = np.select([(z >= 0.3) & (z <= 2.0), (z >= 0.2) & (z <= 2.0), z >= 0.15], [1, 2, 3], 4)
    dr = np.select([d >= 0.08, d >= 0.02, d >= 0.0], [1, 2, 3], 4)
    return {"short_period": sp, "dutch_roll": dr}


def exact_probabilities() -> dict:
    """Closed forms from the normal CDF; the airplane's is the product (independent modes)."""
    sp = {
        1: norm.cdf((2.0 - ZETA_SP) / S_SP) - norm.cdf((0.3 - ZETA_SP) / S_SP),
        2: norm.cdf((2.0 - ZETA_SP) / S_SP) - norm.cdf((0.2 - ZETA_SP) / S_SP),
        3: norm.sf((0.15 - ZETA_SP) / S_SP),
    }
    dr = {k: norm.sf((t - ZETA_DR) / S_DR) for k, t in ((1, 0.08), (2, 0.02), (3, 0.0))}
    return {"short_period": sp, "dutch_roll": dr, "airplane": {k: sp[k] * dr[k] for k in sp}}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    dist = joint_distribution(
        {
            "eps_zeta_sp": ("normal", 0.0, S_SP),
            "eps_wn": ("normal", 0.0, S_WN),
            "eps_zeta_dr": ("normal", 0.0, S_DR),
            "cg_shift": ("uniform", -1.0, 1.0),
        }
    )
    out = tmp_path_factory.mktemp("hq_report")
    return probabilistic_hq_report(
        stand_in_metrics, dist, stand_in_levels, output_dir=out, category="B", seed=0
    )


def test_level_probabilities_match_closed_form(report):
    """MC 99.9 % Wilson-style check: |MC - exact| within 3.3 binomial se; PCE estimate (1e5
    surrogate samples) within 4 binomial se of the exact value."""
    exact = exact_probabilities()
    mc = report.level_probabilities_mc
    pce = report.level_probabilities_pce
    for mode, probs in exact.items():
        for level, column in ((1, "p_level1"), (2, "p_level_le2"), (3, "p_level_le3")):
            p = probs[level]
            n = mc.loc[mode, "n"]
            assert abs(mc.loc[mode, column] - p) <= 3.3 * math.sqrt(p * (1 - p) / n) + 1e-12
            assert abs(pce.loc[mode, column] - p) <= 4 * math.sqrt(p * (1 - p) / 1e5) + 1e-12


def test_moments_and_sobol_indices_of_stand_in(report):
    """wn_sp = 1.5 exp(e2): mean 1.5 exp(s^2/2), std 1.5 sqrt((e^{s^2}-1) e^{s^2}) (lognormal);
    zeta_sp depends on e1 alone (S1 = 1). PCE within 2 % (mean) and 5 % (std) of exact and of MC;
    first-order sums at most 1 + 1e-9."""
    m = report.moments
    mean = WN_SP * math.exp(S_WN**2 / 2)
    std = WN_SP * math.sqrt((math.exp(S_WN**2) - 1) * math.exp(S_WN**2))
    assert m.loc["short_period_wn_rad_s", "pce_mean"] == pytest.approx(mean, rel=0.02)
    assert m.loc["short_period_wn_rad_s", "pce_std"] == pytest.approx(std, rel=0.05)
    assert m["mean_within_2pct"].all() and m["std_within_5pct"].all()
    assert report.sobol_first.loc["eps_zeta_sp", "short_period_zeta"] == pytest.approx(1, abs=0.02)
    assert report.sobol_total.loc["cg_shift"].max() < 0.01
    assert (report.sobol_first.sum(axis=0) <= 1 + 1e-9).all()
    assert report.converged


def test_failed_trims_counted_and_reported(report):
    """Every failed sample is counted by reason, in the result and on the report page."""
    stored = report.samples
    n_failed_mc = int((~stored["valid"]).sum())
    assert 0.005 * len(stored) < n_failed_mc < 0.03 * len(stored)
    assert set(stored.loc[~stored["valid"], "reason"]) == {TRIM_FAILED}
    assert report.excluded[TRIM_FAILED] >= n_failed_mc
    assert f"- {report.excluded[TRIM_FAILED]}: {TRIM_FAILED}" in report.markdown
    assert report.level_probabilities_mc.loc["airplane", "n_excluded"] == n_failed_mc


def test_report_numbers_recomputed_from_stored_samples(report):
    """The Level table on disk and in memory is what the stored samples say."""
    stored = pd.read_parquet(report.files["samples"])
    again = recompute_level_probabilities(stored)
    pd.testing.assert_frame_equal(again, report.level_probabilities_mc)
    on_disk = pd.read_csv(report.files["level_probabilities"], index_col="mode")
    assert np.allclose(on_disk["p_level1"], again["p_level1"], rtol=0, atol=1e-12)
    assert report.files["report"].read_text() == report.markdown
    for name in ("mode_distributions", "sobol_indices", "level_probabilities", "mode_planes"):
        assert report.files[f"figure_{name}"].stat().st_size > 10_000


def test_category_limits_follow_reference_table():
    """MIL-F-8785C limits drawn on the figures (reference/mil_f_8785c_class_iii.csv)."""
    limits = {category: column_limits(category) for category in ("B", "C")}
    assert limits["B"]["short_period_zeta"][1] == (0.30, 2.0)
    assert limits["C"]["short_period_zeta"][1] == (0.35, 1.30)
    assert limits["B"]["spiral_time_to_double_s"][1][0] == 20.0
    assert limits["C"]["dutch_roll_zeta_wn_rad_s"][1][0] == 0.10
    with pytest.raises(ValueError, match="category must be one of"):
        probabilistic_hq_report(
            stand_in_metrics,
            joint_distribution({"a": ("normal", 0, 1)}),
            stand_in_levels,
            category="A",
        )


def test_summary_is_json_and_matches_tables(report):
    """The metadata digest serialises and carries the same numbers as the tables."""
    import json

    digest = json.loads(json.dumps(report.summary()))
    air = digest["levels"]["airplane"]["p_level1"]
    assert air["mc"] == report.level_probabilities_mc.loc["airplane", "p_level1"]
    assert air["pce"] == report.level_probabilities_pce.loc["airplane", "p_level1"]
    wn = digest["propagation"]["outputs"]["short_period_wn_rad_s"]
    assert wn["mean"] == report.moments.loc["short_period_wn_rad_s", "pce_mean"]
    assert digest["propagation"]["excluded"] == report.excluded


def test_figures_draw_the_criteria_limits():
    """The distribution figure draws, on each metric's axis, the MIL-F-8785C limits of that
    metric for the category (Category B short-period zeta: Level 1 0.30-2.0 green, Level 2 0.20
    orange, Level 3 0.15 red; Category C: 0.35, 1.30, 0.25, 2.0, 0.15), and none for a metric
    without limits (phugoid wn) or without a category."""
    from vehicle_assets.uncertainty.report.figures import LEVEL_COLOURS, mode_distribution_figure

    rng = np.random.default_rng(0)
    frame = pd.DataFrame(
        {
            "short_period_zeta": rng.normal(0.4, 0.1, 200),
            "phugoid_wn_rad_s": rng.normal(0.07, 0.01, 200),
        }
    )
    samples = frame.assign(valid=True)

    def lines(category):
        fig = mode_distribution_figure(samples, frame, category)
        return [
            {(float(line.get_xdata()[0]), line.get_color()) for line in ax.lines}
            for ax in fig.axes[:2]
        ]

    colour = LEVEL_COLOURS
    assert lines("B") == [
        {(0.30, colour[1]), (2.0, colour[1]), (0.20, colour[2]), (0.15, colour[3])},
        set(),
    ]
    assert lines("C")[0] == {
        (0.35, colour[1]),
        (1.30, colour[1]),
        (0.25, colour[2]),
        (2.0, colour[2]),
        (0.15, colour[3]),
    }
    assert lines(None) == [set(), set()]


def test_markdown_table_and_level_summary_alone():
    """Markdown cells: floats to 4 significant figures, integers as such, booleans yes/no, NaN
    empty; the Level summary prints each MC estimate with its interval beside the PCE value."""
    from vehicle_assets.uncertainty.report.markdown import markdown_table
    from vehicle_assets.uncertainty.report.tables import level_summary

    frame = pd.DataFrame(
        {"x": [0.123456, np.nan], "ok": [True, False], "n": [3, 4]},
        index=pd.Index(["a", "b"], name="metric"),
    )
    assert markdown_table(frame).splitlines() == [
        "| metric | x | ok | n |",
        "|---|---|---|---|",
        "| a | 0.1235 | yes | 3 |",
        "| b |  | no | 4 |",
    ]
    mc = pd.DataFrame(
        {
            "n": [100],
            "n_excluded": [2],
            **{
                f"{e}{s}": [v]
                for e in ("p_level1", "p_level_le2", "p_level_le3")
                for s, v in (("", 0.9), ("_low", 0.8), ("_high", 0.95))
            },
        },
        index=pd.Index(["airplane"], name="mode"),
    )
    pce = mc[["p_level1", "p_level_le2", "p_level_le3"]] + 0.01
    row = level_summary(mc, pce).loc["airplane"]
    assert row["P(L1) MC"] == "0.9000 [0.8000, 0.9500]"
    assert row["P(L<=3) PCE"] == "0.9100"
    assert row["n"] == 100 and row["excluded"] == 2


def test_figure_labels_name_mode_columns():
    """Every labelled metric is a mode column of the dynamics (one naming for both)."""
    from vehicle_assets.dynamics.modes import MODE_COLUMNS
    from vehicle_assets.uncertainty.report import HQ_METRICS

    assert set(HQ_METRICS) <= set(MODE_COLUMNS)


def test_the_written_report_renders_without_its_folder(report, tmp_path):
    """report.html holds every figure inline; report.md links them where told (else beside
    it); every figure is at most MAX_FIGURE_WIDTH_PX wide; no table has over 6 value columns."""
    import base64
    import re
    import struct

    from vehicle_assets.uncertainty.report import inline_markdown, write_report
    from vehicle_assets.uncertainty.report.figures import MAX_FIGURE_WIDTH_PX

    def width(png: bytes) -> int:
        return struct.unpack(">I", png[16:20])[0]

    links = {
        name: f"https://mlflow.example/get-artifact?path={name}.png" for name in report.figures
    }
    files = write_report(report, tmp_path, figure_links=links)
    markdown = files["report"].read_text()
    for name, link in links.items():
        assert f"![{name}]({link})" in markdown
        assert 300 < width(files[f"figure_{name}"].read_bytes()) <= MAX_FIGURE_WIDTH_PX
    page = files["html"].read_text()
    inline = re.findall(r'<img src="data:image/png;base64,([^"]+)"', page)
    assert len(inline) == len(report.figures) >= 3
    assert all(width(base64.b64decode(data)) <= MAX_FIGURE_WIDTH_PX for data in inline)
    assert inline_markdown(report, tmp_path).count("data:image/png;base64,") == len(inline)
    for line in markdown.splitlines():
        if line.startswith("|"):
            assert line.count("|") - 2 <= 6, line


def test_writing_the_report_again_draws_no_figure_again(report, tmp_path, monkeypatch):
    """A second write (as the asset's, with MLflow links) saves the PNGs the first one drew,
    byte for byte, without drawing a figure again: each figure is drawn once."""
    import dataclasses

    from matplotlib.figure import Figure

    from vehicle_assets.uncertainty.report import write_report

    fresh = dataclasses.replace(report, figure_pngs={})
    drawn = []
    savefig = Figure.savefig
    monkeypatch.setattr(
        Figure, "savefig", lambda fig, *a, **k: drawn.append(fig) or savefig(fig, *a, **k)
    )
    first = write_report(fresh, tmp_path / "first")
    second = write_report(
        fresh, tmp_path / "second", figure_links={n: f"{n}.png" for n in fresh.figures}
    )
    assert sorted(map(id, drawn)) == sorted(map(id, fresh.figures.values()))
    for name in fresh.figures:
        key = f"figure_{name}"
        assert second[key].read_bytes() == first[key].read_bytes()
        assert second[key].read_bytes().startswith(b"\x89PNG")


def test_many_distinct_reasons_are_listed_up_to_twelve(report):
    """A reason that quotes its sample's numbers is one per sample: the page lists the twelve
    most frequent and counts the rest, so it stays short."""
    from dataclasses import replace

    from vehicle_assets.uncertainty.report import render_markdown

    excluded = {f"trim: needs beta_deg = {5 + i / 1000:.3f}": 1 for i in range(40)}
    excluded["trim failed"] = 7
    page = render_markdown(replace(report, excluded=excluded))
    listed = [line for line in page.splitlines() if line.startswith("- ") and "trim" in line]
    assert listed[0] == "- 7: trim failed"
    assert len(listed) == 12
    assert "- 29: 29 other reasons" in page
