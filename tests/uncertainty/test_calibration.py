"""The calibrated metric error model on synthetic validation frames whose error is known:
held-out coverage of the 90 % intervals, intervals that widen with the residuals, draws that
reproduce the physics, and the report rating Levels with it."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from vehicle_assets.uncertainty import calibration, joint_distribution
from vehicle_assets.uncertainty.calibration import (
    METRIC_ERROR_FORMS,
    CalibrationError,
    MetricErrorModel,
    clopper_pearson,
    cross_validated_coverage,
    fit_metric_error,
    held_out_intervals,
)
from vehicle_assets.uncertainty.hq_metrics import METRIC_COLUMNS
from vehicle_assets.uncertainty.report import probabilistic_hq_report

NOMINAL = {
    "short_period_wn_rad_s": 1.6,
    "short_period_zeta": 0.33,
    "short_period_cap_1_per_g_s2": 0.14,
    "phugoid_wn_rad_s": 0.06,
    "phugoid_zeta": 0.02,
    "dutch_roll_wn_rad_s": 1.0,
    "dutch_roll_zeta": 0.10,
    "roll_eigenvalue_real": -1.5,
    "spiral_eigenvalue_real": -0.01,
}
SPREAD = {"relative": 0.08, "absolute": 0.02}
"""The known error: log-ratio std 0.08 (relative metrics), std 0.02 (absolute ones)."""


def synthetic_frame(
    designs: int,
    seed: int,
    *,
    scale: float = 1.0,
    bias: float = 0.0,
    heavy_tails: bool = False,
    exponent: float = 0.0,
    condition: str = "cruise",
) -> pd.DataFrame:
    """A compare_vehicles-like frame: network metrics scattered over designs, and physics =
    network (+) a known error (normal, or Student t with 3 degrees of freedom; correlated across
    the metrics through one shared factor), times `scale`, shifted by `bias` std, and times
    (network dutch-roll frequency / its nominal)^`exponent` (heteroscedastic)."""
    rng = np.random.default_rng(seed)
    shared = rng.standard_normal(designs)
    networks = {m: v * np.exp(0.2 * rng.standard_normal(designs)) for m, v in NOMINAL.items()}
    spread = (networks["dutch_roll_wn_rad_s"] / NOMINAL["dutch_roll_wn_rad_s"]) ** exponent
    out = {"design": np.arange(designs), "valid": np.ones(designs, bool), "condition": condition}
    for metric, network in networks.items():
        form = METRIC_ERROR_FORMS[metric]
        own = (
            rng.standard_t(3, designs) / np.sqrt(3.0)
            if heavy_tails
            else rng.standard_normal(designs)
        )
        unit = 0.6 * shared + 0.8 * own
        error = scale * spread * SPREAD[form] * (unit + bias)
        out[f"{metric}_network"] = network
        out[f"{metric}_physics"] = calibration.corrected(network, error, form)
    return pd.DataFrame(out)


@pytest.mark.parametrize("heavy_tails", [False, True], ids=["normal", "student_t3"])
def test_held_out_coverage_of_the_90_percent_interval_is_within_its_binomial_interval(
    heavy_tails,
):
    """300 designs whose physics is the network plus a known error (normal, or heavy-tailed and
    correlated): the 5-fold held-out coverage of each metric's 90 % interval is within the
    99 % Clopper-Pearson interval around the count, i.e. 0.90 lies in it, for every metric; and
    the 50 % interval covers about half (it is not trivially wide)."""
    frame = synthetic_frame(300, seed=11, heavy_tails=heavy_tails)
    table = cross_validated_coverage(frame, folds=5, level=0.9, seed=0, confidence=0.99)
    assert list(table["metric"]) == list(METRIC_COLUMNS)
    assert (table["n"] == 300).all()
    for row in table.itertuples():
        low, high = clopper_pearson(row.covered, row.n, 0.99)
        assert (row.cp_low, row.cp_high) == pytest.approx((low, high), abs=1e-12)
        assert low <= 0.90 <= high, (row.metric, row.coverage, low, high)
    half = cross_validated_coverage(frame, folds=5, level=0.5, seed=0, confidence=0.99)
    for row in half.itertuples():
        assert row.cp_low <= 0.5 <= row.cp_high, (row.metric, row.coverage)


def test_a_spread_that_follows_the_directional_stiffness_is_recovered_and_covered():
    """300 designs whose error's spread goes as wn_dr^-2 (a fixed Cn_beta error): every metric's
    fitted exponent is -2 +- 0.9 (their mean -2 +- 0.25), and the held-out 90 % intervals cover
    0.90 (99 % Clopper-Pearson) in the softer and in the stiffer half of the designs alike; a
    constant spread over-covers the stiff half (its interval's lower end above 0.90) and
    under-covers the soft one (its upper end below 0.90)."""
    frame = synthetic_frame(300, seed=21, exponent=-2.0)
    model = fit_metric_error(frame)
    assert model.feature == "dutch_roll_wn_rad_s"
    # Theil-Sen on log|r| (std ~1.1 for a normal) against log(x) (std 0.2): about 0.3 per metric
    assert np.mean(model.slopes) == pytest.approx(-2.0, abs=0.25), model.slopes
    assert np.allclose(model.slopes, -2.0, atol=0.9), model.slopes
    stiff = frame["dutch_roll_wn_rad_s_network"] > frame["dutch_roll_wn_rad_s_network"].median()
    stiff_designs = set(frame.loc[stiff, "design"])
    for feature, check in (("dutch_roll_wn_rad_s", "covers"), (None, "misses")):
        intervals = held_out_intervals(frame, folds=5, seed=0, feature=feature)
        half = intervals["design"].isin(stiff_designs)
        for name, part in (("stiff", intervals[half]), ("soft", intervals[~half])):
            k, n = int(part["covered"].sum()), len(part)
            low, high = clopper_pearson(k, n, 0.99)
            if check == "covers":
                assert low <= 0.90 <= high, (feature, name, k / n)
            elif name == "stiff":
                assert low > 0.90, (feature, name, k / n)
            else:
                assert high < 0.90, (feature, name, k / n)


def test_every_held_out_interval_comes_from_a_fit_that_did_not_see_the_design():
    """Each design's interval is the one of the residuals of the other folds: refitting on those
    designs alone gives the same bounds, and the design's own residual is not among them."""
    frame = synthetic_frame(40, seed=3)
    intervals = held_out_intervals(frame, folds=4, seed=1)
    assert set(intervals.groupby("design")["fold"].nunique()) == {1}
    design, fold = 7, int(intervals.loc[intervals["design"] == 7, "fold"].iloc[0])
    others = frame[~frame["design"].isin(intervals.loc[intervals["fold"] == fold, "design"])]
    model = fit_metric_error(others)
    assert design not in model.designs and model.n == 30
    row = frame[frame["design"] == design][[f"{m}_network" for m in METRIC_COLUMNS]]
    row.columns = list(METRIC_COLUMNS)
    expected = model.interval(row)
    for metric, (low, high) in expected.items():
        got = intervals[(intervals["design"] == design) & (intervals["metric"] == metric)]
        assert float(got["low"].iloc[0]) == pytest.approx(float(low[0]), rel=1e-12)
        assert float(got["high"].iloc[0]) == pytest.approx(float(high[0]), rel=1e-12)


def test_the_interval_widens_when_the_residuals_widen():
    """The same designs with the error scaled by 0.5, 1, 2 and 4: every metric's interval at
    every design is wider at each step, by exactly the factor (1e-9: the bounds of the absolute
    metrics and the log-bounds of the relative ones), the fitted scale law unchanged."""
    widths = []
    for scale in (0.5, 1.0, 2.0, 4.0):
        frame = synthetic_frame(60, seed=5, scale=scale)
        model = fit_metric_error(frame)
        network = frame[[f"{m}_network" for m in METRIC_COLUMNS]].set_axis(
            list(METRIC_COLUMNS), axis=1
        )
        intervals = model.interval(network)
        widths.append(
            [
                np.abs(
                    calibration.transformed(intervals[m][1], METRIC_ERROR_FORMS[m])
                    - calibration.transformed(intervals[m][0], METRIC_ERROR_FORMS[m])
                )
                for m in METRIC_COLUMNS
            ]
        )
    widths = np.array(widths)
    assert (np.diff(widths, axis=0) > 0).all()
    assert widths[3] / widths[0] == pytest.approx(np.full(widths[0].shape, 8.0), rel=1e-9)


def test_a_draw_of_a_design_own_residuals_gives_its_physics_and_rows_stay_joint():
    """apply with the row of design i turns design i's network metrics into its physics ones
    (1e-12), every metric from the same design; the JSON round trip keeps the model exactly."""
    frame = synthetic_frame(12, seed=2)
    model = fit_metric_error(frame)
    network = frame[[f"{m}_network" for m in METRIC_COLUMNS]].set_axis(list(METRIC_COLUMNS), axis=1)
    physics = frame[[f"{m}_physics" for m in METRIC_COLUMNS]].to_numpy()
    moved = model.apply(network.assign(valid=True), rows=np.arange(12))
    assert np.allclose(moved[list(METRIC_COLUMNS)].to_numpy(), physics, rtol=1e-12, atol=1e-15)
    assert moved["valid"].all()
    back = MetricErrorModel.from_dict(json.loads(json.dumps(model.as_dict())))
    assert np.array_equal(back.residuals, model.residuals) and back.designs == model.designs
    assert back.slopes == model.slopes and np.array_equal(back.standardised, model.standardised)
    assert np.array_equal(back.draw_rows(50, 4), model.draw_rows(50, 4))


def test_too_few_designs_and_bad_options_are_refused_by_name():
    frame = synthetic_frame(2, seed=0)
    with pytest.raises(CalibrationError, match="2 calibration designs; need at least 3"):
        fit_metric_error(frame)
    assert "need at least 3" in calibration.fit_metric_errors(frame)["cruise"]
    few = fit_metric_error(synthetic_frame(18, seed=0)).bounds(0.9)
    assert np.isneginf(few["low"]).all() and np.isposinf(few["high"]).all()
    assert np.isfinite(fit_metric_error(synthetic_frame(19, seed=0)).bounds(0.9)).all(axis=None)
    with pytest.raises(CalibrationError, match=r"level = 1.5; allowed: a number in \(0, 1\)"):
        calibration.conformal_ranks(10, 1.5)
    with pytest.raises(CalibrationError, match="no error form"):
        calibration.residual_table(frame, ["alpha_deg"])
    with pytest.raises(CalibrationError, match="lacks columns"):
        calibration.residual_table(frame.drop(columns=["valid"]))
    model = fit_metric_error(synthetic_frame(8, seed=0))
    with pytest.raises(CalibrationError, match="follows dutch_roll_wn_rad_s, which the metric"):
        model.apply(pd.DataFrame({"short_period_zeta": [0.3]}), seed=0)


def test_untrimmed_designs_and_sign_changes_are_left_out_of_the_fit():
    """A design not trimmed by both, or whose relative metric changes sign, gives no residual."""
    frame = synthetic_frame(10, seed=1)
    frame.loc[2, "valid"] = False
    frame.loc[5, "roll_eigenvalue_real_physics"] = 0.3
    model = fit_metric_error(frame)
    assert model.designs == (0, 1, 3, 4, 6, 7, 8, 9)


def test_the_paper_clopper_pearson_interval_is_exact():
    """Clopper-Pearson 99 % for 54 of 60: the beta quantiles, and it covers p at >= 99 %."""
    low, high = clopper_pearson(54, 60, 0.99)
    assert low == pytest.approx(stats.beta.ppf(0.005, 54, 7), rel=1e-12)
    assert high == pytest.approx(stats.beta.ppf(0.995, 55, 6), rel=1e-12)
    assert clopper_pearson(0, 10, 0.99)[0] == 0.0 and clopper_pearson(10, 10, 0.99)[1] == 1.0


DR_LEVEL1 = 0.08


def _metrics(inputs: pd.DataFrame) -> pd.DataFrame:
    """A biased network's dutch roll: zeta 0.06 + a small Eq. 3-like scatter (Level 2 mostly)."""
    zeta = 0.06 + inputs["eps"].to_numpy()
    return pd.DataFrame({"dutch_roll_zeta": zeta, "valid": True, "reason": ""})


def _levels(metrics: pd.DataFrame) -> dict:
    zeta = metrics["dutch_roll_zeta"].to_numpy()
    return {"dutch_roll": np.select([zeta >= DR_LEVEL1, zeta >= 0.02, zeta >= 0.0], [1, 2, 3], 4)}


def test_the_report_rates_levels_with_the_calibrated_error_toward_the_physics(tmp_path):
    """The network's dutch-roll damping is 0.04 low against the physics (0.10: Level 1): without
    the calibrated error P(Level 1) is about 0 (the normal of std 0.005 above 0.08 at 4 sigma),
    with it about 1 (0.10 +- 0.005 +- the residuals' 0.005), and the report says so, keeping
    both; its stored levels are those of the calibrated metrics."""
    rng = np.random.default_rng(0)
    network = 0.06 + 0.002 * rng.standard_normal(40)
    physics = network + 0.04 + 0.005 * rng.standard_normal(40)
    frame = pd.DataFrame(
        {
            "design": np.arange(40),
            "valid": True,
            "condition": "cruise",
            "dutch_roll_zeta_network": network,
            "dutch_roll_zeta_physics": physics,
        }
    )
    model = fit_metric_error(frame, metrics=["dutch_roll_zeta"], feature=None)
    distribution = joint_distribution({"eps": ("normal", 0.0, 0.005)})
    kwargs = {"order": 1, "mc_samples": 2000, "surrogate_samples": 4000, "figures": False}
    before = probabilistic_hq_report(_metrics, distribution, _levels, **kwargs)
    after = probabilistic_hq_report(
        _metrics, distribution, _levels, metric_error=model, output_dir=tmp_path, **kwargs
    )
    p_before = before.level_probabilities_mc.loc["dutch_roll", "p_level1"]
    p_after = after.level_probabilities_mc.loc["dutch_roll", "p_level1"]
    assert p_before < 0.01 and p_after > 0.97
    assert after.level_probabilities_pce.loc["dutch_roll", "p_level1"] > 0.97
    assert after.level_probabilities_mc_uncalibrated.loc["dutch_roll", "p_level1"] == p_before
    assert before.error_model.startswith("Eq. 3 coefficient offsets only")
    assert after.error_model == model.describe()
    assert "calibrated metric error (cruise)" in after.markdown
    summary = after.summary()["levels"]["dutch_roll"]["p_level1"]
    assert summary["mc"] == p_after and summary["mc_uncalibrated"] == p_before
    stored = after.samples
    rated = _levels(stored[["calibrated_dutch_roll_zeta"]].set_axis(["dutch_roll_zeta"], axis=1))
    assert np.array_equal(stored["level_dutch_roll"].to_numpy(), rated["dutch_roll"])
    assert (stored["calibrated_dutch_roll_zeta"] - stored["dutch_roll_zeta"]).mean() == (
        pytest.approx(0.04, abs=0.003)
    )
    assert after.files["level_probabilities_uncalibrated"].exists()
