"""A metamodel error model on the modal metrics, calibrated against the physics-backed vehicle.

Eq. 3's constant offsets on each coefficient hardly move the modes, which depend on the
coefficients' derivatives (Cn_beta, Cl_beta, Cm_alpha, drag and thrust against speed). This model
puts the error where it acts: on each handling-quality metric, fitted from the residuals of
``dynamic_model_validation`` (the network-backed against the physics-backed vehicle on fresh
designs), so that it carries every derivative error at once, in its net effect on the modes.

Form (METRIC_ERROR_FORMS), per flight condition:

- frequencies, CAP and the roll root: a relative error, physics = network * exp(e) (their
  errors scale with the value; the log keeps the sign and the ratio positive);
- damping ratios and the spiral root: an absolute error, physics = network + e (they cross
  zero, where a relative error means nothing);
- the joint draw is an empirical-residual bootstrap: each sample takes the whole residual
  vector of one calibration design, which keeps the correlation between metrics (one Cn_beta
  error moves the dutch-roll frequency and damping and the spiral together), the bias (a network
  that is high on average is corrected toward the physics) and the residuals' shape (heavy tails,
  not a normal), with no distribution assumed;
- the 90 % interval of a metric is the split-conformal one of the same (standardised)
  residuals (ranks floor((n+1) a/2) and ceil((n+1)(1 - a/2)), Lei et al. 2018), which covers a
  new exchangeable design with probability >= 1 - a; infinite where too few designs give the
  ranks.

Heteroscedastic in one justified feature (SCALE_FEATURE): the network's dutch-roll frequency, the
square root of the directional stiffness. Residual = s_j(x) z with s_j(x) = (x / x_ref)^b_j, one
robust (Theil-Sen) exponent per metric, bounded, and x clipped to the calibration designs' range;
the z rows are what is bootstrapped and what the conformal ranks bound. On the paper-scale
validation designs a constant spread covers the stiffest third of the designs at 90-100 % and
the softest at 70-85 %; the scale law evens that out (80-100 % in every third) and narrows the
median interval up to four times (dutch-roll damping at cruise: 0.25 to 0.07), at the same
overall coverage (88-95 %).

Coverage (`cross_validated_coverage`): the designs are split in K folds; each fold's intervals
come from the residuals of the other folds, so no design's interval saw the design; the share of
held-out designs whose physics-backed metric lies inside, per metric and condition, with its
Clopper-Pearson interval. The roll and spiral time constants are -1/root, so their coverage is
the roots'.

Pure numpy/scipy/pandas: no Dagster, no MLflow, no torch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from vehicle_assets.uncertainty.hq_metrics import METRIC_COLUMNS

METRIC_ERROR_FORMS: dict[str, str] = {
    "short_period_wn_rad_s": "relative",
    "short_period_zeta": "absolute",
    "short_period_cap_1_per_g_s2": "relative",
    "phugoid_wn_rad_s": "relative",
    "phugoid_zeta": "absolute",
    "dutch_roll_wn_rad_s": "relative",
    "dutch_roll_zeta": "absolute",
    "roll_eigenvalue_real": "relative",
    "spiral_eigenvalue_real": "absolute",
}
"""The error form of each handling-quality metric (hq_metrics.METRIC_COLUMNS, in its order)."""

EQUIVALENT_METRICS = {
    "roll_eigenvalue_real": "roll_time_constant_s",
    "spiral_eigenvalue_real": "spiral_time_constant_s",
}
"""Validation metrics whose coverage is a root's: time constant = -1/root, monotone on each side
of zero, so an interval of the root holds the physics exactly when its image holds the time
constant."""

INTERVAL_LEVEL = 0.90
COVERAGE_TARGET = (0.80, 0.97)
"""The held-out coverage of the 90 % intervals that issue 10 asks of every modal metric."""
MIN_CALIBRATION_DESIGNS = 3
"""Fewer complete designs than this at a condition give no calibrated model there: 3 is the fewest
that give a scale exponent (fit_slope). A finite 90 % interval needs 19 (conformal_ranks); with
fewer its bounds are infinite, its coverage 100 %, and the coverage check says so."""
DEFAULT_FOLDS = 5


class CalibrationError(ValueError):
    """Residuals or options that cannot define or check a calibrated metric error model."""


def _check_level(level: float) -> float:
    if not (isinstance(level, int | float) and 0.0 < level < 1.0):
        raise CalibrationError(f"level = {level!r}; allowed: a number in (0, 1)")
    return float(level)


def transformed(values: np.ndarray, form: str) -> np.ndarray:
    """The metric in the space its error adds in: log|x| (relative) or x (absolute)."""
    values = np.asarray(values, dtype=float)
    if form == "relative":
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.log(np.abs(values))
    if form == "absolute":
        return values
    raise CalibrationError(f"form = {form!r}; allowed 'relative' or 'absolute'")


def corrected(network: np.ndarray, error: np.ndarray, form: str) -> np.ndarray:
    """network ⊕ error: network * exp(error) (relative) or network + error (absolute)."""
    network = np.asarray(network, dtype=float)
    if form == "relative":
        return network * np.exp(error)
    return network + error


def metric_residuals(network: np.ndarray, physics: np.ndarray, form: str) -> np.ndarray:
    """What turns the network's metric into the physics': log(physics/network) (relative; NaN
    where the two differ in sign or either is zero) or physics - network (absolute)."""
    network = np.asarray(network, dtype=float)
    physics = np.asarray(physics, dtype=float)
    if form == "relative":
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = physics / network
            return np.where(ratio > 0, np.log(ratio), np.nan)
    if form == "absolute":
        return physics - network
    raise CalibrationError(f"form = {form!r}; allowed 'relative' or 'absolute'")


def residual_table(frame: pd.DataFrame, metrics: Sequence[str] = METRIC_COLUMNS) -> pd.DataFrame:
    """Per design of a compare_vehicles frame (one condition): the residual of every metric
    (metric_residuals, in METRIC_ERROR_FORMS) where both vehicles trimmed, NaN elsewhere; the
    index is the frame's `design` column when it has one."""
    unknown = [m for m in metrics if m not in METRIC_ERROR_FORMS]
    if unknown:
        raise CalibrationError(
            f"metrics {unknown} have no error form; allowed {list(METRIC_ERROR_FORMS)}"
        )
    missing = [
        f"{m}_{side}"
        for m in metrics
        for side in ("network", "physics")
        if f"{m}_{side}" not in frame.columns
    ]
    if "valid" not in frame.columns:
        missing.append("valid")
    if missing:
        raise CalibrationError(f"the validation frame lacks columns {missing}")
    if "condition" in frame.columns and frame["condition"].nunique() > 1:
        raise CalibrationError(
            "residual_table takes one condition; the frame has "
            f"{sorted(frame['condition'].unique())}"
        )
    both = frame["valid"].to_numpy(bool)
    columns = {}
    for m in metrics:
        network = pd.to_numeric(frame[f"{m}_network"], errors="coerce").to_numpy(float)
        physics = pd.to_numeric(frame[f"{m}_physics"], errors="coerce").to_numpy(float)
        columns[m] = np.where(
            both, metric_residuals(network, physics, METRIC_ERROR_FORMS[m]), np.nan
        )
    index = frame["design"].to_numpy() if "design" in frame.columns else np.arange(len(frame))
    table = pd.DataFrame(columns, index=pd.Index(index, name="design"))
    return table


def conformal_ranks(n: int, level: float = INTERVAL_LEVEL) -> tuple[int, int]:
    """The 1-based ranks (lower, upper) of n sorted residuals that bound a two-sided
    split-conformal interval of coverage >= level; 0 or n + 1 where the bound is infinite."""
    alpha = 1.0 - _check_level(level)
    lower = int(math.floor((n + 1) * alpha / 2.0 + 1e-9))
    upper = int(math.ceil((n + 1) * (1.0 - alpha / 2.0) - 1e-9))
    return lower, min(upper, n + 1)


def _bounds(residuals: np.ndarray, level: float) -> tuple[float, float]:
    values = np.sort(residuals[np.isfinite(residuals)])
    lower, upper = conformal_ranks(values.size, level)
    low = float(values[lower - 1]) if lower >= 1 else -math.inf
    high = float(values[upper - 1]) if upper <= values.size else math.inf
    return low, high


SCALE_FEATURE = "dutch_roll_wn_rad_s"
"""The design feature the error's spread follows: the network's dutch-roll frequency, the square
root of the directional stiffness (wn_dr^2 ~ Cn_beta q S b / Izz). A fixed Cn_beta error moves
wn_dr by a share ~ 1 / (2 Cn_beta) ~ wn_dr^-2, so near-neutral designs get the large errors (issue
10's finding); on the paper-scale validation designs every mode's error grows at low wn_dr
(Spearman -0.15 to -0.6 of |residual| against it, except the roll root)."""
SLOPE_LIMITS = (-3.0, 3.0)
"""Bounds on each metric's fitted exponent of the scale law (the physical one of wn_dr is -2)."""


def fit_slope(residuals: np.ndarray, feature: np.ndarray) -> float:
    """The exponent b of |residual| ~ feature^b: the Theil-Sen slope of log|r| on log(feature)
    (robust to the near-zero residuals that make log|r| heavy-tailed), clipped to SLOPE_LIMITS;
    0 where fewer than 3 designs or no spread in the feature."""
    r = np.abs(np.asarray(residuals, dtype=float))
    x = np.asarray(feature, dtype=float)
    keep = np.isfinite(r) & np.isfinite(x) & (x > 0)
    if keep.sum() < 3 or np.ptp(np.log(x[keep])) == 0.0:
        return 0.0
    floor = 1e-6 * max(float(np.median(r[keep])), 1e-300)
    slope = stats.theilslopes(np.log(np.maximum(r[keep], floor)), np.log(x[keep])).slope
    return float(np.clip(slope, *SLOPE_LIMITS))


@dataclass(frozen=True)
class MetricErrorModel:
    """The calibrated metric error of the network-backed vehicle at one flight condition.

    `residuals` (n designs x k metrics) are what turned each calibration design's network
    metrics into its physics metrics (metric_residuals). Their spread follows a scale law in the
    network's `feature` (None: constant): residual = s_j(x) z, s_j(x) = (x / x_ref)^b_j with x
    clipped to the calibration designs' range and x_ref their median, `slopes` the b_j. A draw
    takes one calibration design's whole row of z, scaled at the sample's own x.
    """

    condition: str
    metrics: tuple[str, ...]
    residuals: np.ndarray
    designs: tuple[int, ...]
    feature: str | None = None
    feature_values: np.ndarray | None = None
    slopes: tuple[float, ...] | None = None

    def __post_init__(self):
        residuals = np.asarray(self.residuals, dtype=float)
        if residuals.ndim != 2 or residuals.shape[1] != len(self.metrics):
            raise CalibrationError(
                f"{self.condition}: residuals have shape {residuals.shape}; expected "
                f"(designs, {len(self.metrics)}) for metrics {list(self.metrics)}"
            )
        n = residuals.shape[0]
        if n < MIN_CALIBRATION_DESIGNS:
            raise CalibrationError(
                f"{self.condition}: {n} calibration designs; need at least "
                f"{MIN_CALIBRATION_DESIGNS} trimmed by both vehicles with every metric finite"
            )
        if not np.isfinite(residuals).all():
            raise CalibrationError(f"{self.condition}: residuals must all be finite")
        if len(self.designs) != n:
            raise CalibrationError(f"{self.condition}: {len(self.designs)} design ids for {n} rows")
        if self.feature is None:
            values, slopes = np.ones(n), (0.0,) * len(self.metrics)
        else:
            values = np.asarray(self.feature_values, dtype=float).ravel()
            slopes = tuple(float(b) for b in self.slopes)
            if values.shape != (n,) or not (np.isfinite(values).all() and (values > 0).all()):
                raise CalibrationError(
                    f"{self.condition}: feature_values of {self.feature} must be {n} positive "
                    "finite numbers, one per calibration design"
                )
            if len(slopes) != len(self.metrics):
                raise CalibrationError(
                    f"{self.condition}: {len(slopes)} slopes for {len(self.metrics)} metrics"
                )
        object.__setattr__(self, "residuals", residuals)
        object.__setattr__(self, "feature_values", values)
        object.__setattr__(self, "slopes", slopes)
        object.__setattr__(self, "_standardised", residuals / self.scales(values))

    @property
    def n(self) -> int:
        return int(self.residuals.shape[0])

    @property
    def forms(self) -> tuple[str, ...]:
        return tuple(METRIC_ERROR_FORMS[m] for m in self.metrics)

    @property
    def standardised(self) -> np.ndarray:
        """The residuals divided by their scale at their own design (n x k): what is drawn."""
        return self._standardised

    def scales(self, feature: np.ndarray) -> np.ndarray:
        """s_j(x) of each metric (columns) at each feature value (rows): 1 without a feature."""
        x = np.asarray(feature, dtype=float).reshape(-1, 1)
        if self.feature is None:
            return np.ones((x.shape[0], len(self.metrics)))
        known = self.feature_values
        clipped = np.clip(x, known.min(), known.max())
        return (clipped / np.median(known)) ** np.asarray(self.slopes)[None, :]

    def _feature_of(self, frame: pd.DataFrame) -> np.ndarray:
        if self.feature is None:
            return np.ones(len(frame))
        if self.feature not in frame.columns:
            raise CalibrationError(
                f"{self.condition}: the error's scale follows {self.feature}, which the metric "
                f"frame lacks (columns {list(frame.columns)})"
            )
        return frame[self.feature].to_numpy(float)

    def describe(self) -> str:
        """One sentence for the report: what the model is and what it was fitted on."""
        spread = (
            "constant spread"
            if self.feature is None
            else f"spread scaled by the network's {self.feature} (exponents "
            + ", ".join(f"{m} {b:+.2f}" for m, b in zip(self.metrics, self.slopes, strict=True))
            + ")"
        )
        return (
            f"calibrated metric error ({self.condition}): empirical-residual bootstrap of "
            f"{self.n} validation designs (network against physics), relative on frequencies, "
            f"CAP and the roll root, absolute on damping ratios and the spiral root, {spread}; "
            "added to each sample's metrics before Levels are rated, on top of Eq. 3's "
            "coefficient offsets"
        )

    def bounds(self, level: float = INTERVAL_LEVEL) -> pd.DataFrame:
        """Per metric: the split-conformal lower and upper standardised residual (z) of the
        level's interval (times s_j(x) at a design: its residual bounds)."""
        z = self.standardised
        rows = {m: _bounds(z[:, j], level) for j, m in enumerate(self.metrics)}
        return pd.DataFrame.from_dict(rows, orient="index", columns=["low", "high"])

    def interval(
        self, network: pd.DataFrame, level: float = INTERVAL_LEVEL
    ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The level's interval of the physics metric given the network's, per metric present
        in `network` (columns named as the metrics, and the feature): (low, high) arrays."""
        out = {}
        bounds = self.bounds(level)
        scales = self.scales(self._feature_of(network))
        for j, (m, form) in enumerate(zip(self.metrics, self.forms, strict=True)):
            if m not in network.columns:
                continue
            values = network[m].to_numpy(float)
            low, high = bounds.loc[m, "low"], bounds.loc[m, "high"]
            with np.errstate(invalid="ignore"):
                ends = np.stack(
                    [
                        corrected(values, low * scales[:, j], form),
                        corrected(values, high * scales[:, j], form),
                    ]
                )
            out[m] = (ends.min(axis=0), ends.max(axis=0))
        return out

    def draw_rows(self, samples: int, seed: int) -> np.ndarray:
        """Which calibration design's residuals each of `samples` draws takes (uniform)."""
        if not (isinstance(samples, int | np.integer) and samples >= 0):
            raise CalibrationError(f"samples = {samples!r}; allowed an integer >= 0")
        return np.random.default_rng(seed).integers(0, self.n, size=int(samples))

    def apply(
        self,
        metrics: pd.DataFrame,
        seed: int | None = None,
        rows: np.ndarray | None = None,
    ) -> pd.DataFrame:
        """The metric frame with each row's metrics moved by one drawn design's standardised
        residuals (the same design for every metric of a row) at the row's own scale (its
        feature before the move). `rows` fixes the draws (common random numbers, one per row);
        else `seed` draws them. Columns the model does not know are kept."""
        if rows is None:
            if seed is None:
                raise CalibrationError("apply needs a seed or the drawn rows")
            rows = self.draw_rows(len(metrics), seed)
        rows = np.asarray(rows, dtype=int)
        if rows.shape != (len(metrics),):
            raise CalibrationError(f"rows has shape {rows.shape}; expected ({len(metrics)},)")
        scales = self.scales(self._feature_of(metrics))
        out = metrics.copy()
        for j, (m, form) in enumerate(zip(self.metrics, self.forms, strict=True)):
            if m in out.columns:
                values = out[m].to_numpy(float)
                out[m] = corrected(values, scales[:, j] * self.standardised[rows, j], form)
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: condition, metrics, their forms, design ids, residual rows and the scale
        law (feature, its value per design, the exponents)."""
        return {
            "condition": self.condition,
            "metrics": list(self.metrics),
            "forms": list(self.forms),
            "designs": [int(d) for d in self.designs],
            "residuals": self.residuals.tolist(),
            "feature": self.feature,
            "feature_values": None if self.feature is None else self.feature_values.tolist(),
            "slopes": None if self.feature is None else list(self.slopes),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> MetricErrorModel:
        """The model `as_dict` wrote (its stored forms must be METRIC_ERROR_FORMS')."""
        metrics = tuple(data["metrics"])
        forms = tuple(data.get("forms", ()))
        expected = tuple(METRIC_ERROR_FORMS.get(m, "?") for m in metrics)
        if forms != expected:
            raise CalibrationError(
                f"{data.get('condition', '?')}: stored forms {list(forms)} are not "
                f"{list(expected)}, the forms of {list(metrics)}"
            )
        feature = data.get("feature")
        return cls(
            condition=str(data["condition"]),
            metrics=metrics,
            residuals=np.asarray(data["residuals"], dtype=float).reshape(-1, len(metrics)),
            designs=tuple(int(d) for d in data["designs"]),
            feature=feature,
            feature_values=None if feature is None else np.asarray(data["feature_values"], float),
            slopes=None if feature is None else tuple(float(b) for b in data["slopes"]),
        )


def complete_residuals(
    frame: pd.DataFrame, metrics: Sequence[str] = METRIC_COLUMNS
) -> pd.DataFrame:
    """residual_table's designs with every metric's residual finite (what a joint draw needs)."""
    table = residual_table(frame, metrics)
    return table[np.isfinite(table.to_numpy(float)).all(axis=1)]


def _complete_mask(
    frame: pd.DataFrame, metrics: Sequence[str], feature: str | None
) -> tuple[np.ndarray, pd.DataFrame]:
    table = residual_table(frame, metrics)
    mask = np.isfinite(table.to_numpy(float)).all(axis=1)
    if feature is not None:
        column = f"{feature}_network"
        if column not in frame.columns:
            raise CalibrationError(
                f"the scale feature {feature!r} needs the column {column!r}, which the "
                "validation frame lacks; give feature=None for a constant spread"
            )
        x = pd.to_numeric(frame[column], errors="coerce").to_numpy(float)
        mask &= np.isfinite(x) & (x > 0)
    return mask, table


def fit_metric_error(
    frame: pd.DataFrame,
    metrics: Sequence[str] = METRIC_COLUMNS,
    condition: str | None = None,
    feature: str | None = SCALE_FEATURE,
) -> MetricErrorModel:
    """The calibrated metric error of one condition's compare_vehicles frame: the residuals of
    the designs trimmed by both vehicles with every metric (and the feature) finite, each
    metric's scale exponent in the network's `feature` (fit_slope; None: constant spread)."""
    frame = frame.reset_index(drop=True)
    mask, table = _complete_mask(frame, metrics, feature)
    table = table[mask]
    if condition is None:
        names = frame["condition"].unique() if "condition" in frame.columns else ["condition"]
        condition = str(names[0]) if len(names) else "condition"
    values = slopes = None
    if feature is not None:
        values = frame.loc[mask, f"{feature}_network"].to_numpy(float)
        slopes = tuple(fit_slope(table[m].to_numpy(float), values) for m in metrics)
    return MetricErrorModel(
        condition=condition,
        metrics=tuple(metrics),
        residuals=table.to_numpy(float),
        designs=tuple(int(d) for d in table.index),
        feature=feature,
        feature_values=values,
        slopes=slopes,
    )


def fit_metric_errors(
    frame: pd.DataFrame,
    metrics: Sequence[str] = METRIC_COLUMNS,
    feature: str | None = SCALE_FEATURE,
) -> dict[str, MetricErrorModel | str]:
    """fit_metric_error per condition of a validate_designs frame: the model, or the reason
    there is none (too few complete designs)."""
    out: dict[str, MetricErrorModel | str] = {}
    for name in dict.fromkeys(frame["condition"]):
        part = frame[frame["condition"] == name].reset_index(drop=True)
        try:
            out[str(name)] = fit_metric_error(part, metrics, str(name), feature)
        except CalibrationError as error:
            out[str(name)] = str(error)
    return out


def clopper_pearson(successes: int, n: int, confidence: float = 0.99) -> tuple[float, float]:
    """The exact (Clopper-Pearson 1934) confidence interval of a binomial proportion."""
    _check_level(confidence)
    if not (0 <= successes <= n):
        raise CalibrationError(f"successes = {successes}; allowed 0..n = 0..{n}")
    if n == 0:
        return math.nan, math.nan
    tail = (1.0 - confidence) / 2.0
    low = 0.0 if successes == 0 else float(stats.beta.ppf(tail, successes, n - successes + 1))
    high = 1.0 if successes == n else float(stats.beta.ppf(1 - tail, successes + 1, n - successes))
    return low, high


def fold_assignment(n: int, folds: int, seed: int) -> np.ndarray:
    """A fold (0..folds-1) per design, as even as possible, in a seeded random order."""
    if not (isinstance(folds, int | np.integer) and folds >= 2):
        raise CalibrationError(f"folds = {folds!r}; allowed an integer >= 2")
    order = np.random.default_rng(seed).permutation(n)
    assignment = np.empty(n, dtype=int)
    assignment[order] = np.arange(n) % int(folds)
    return assignment


def held_out_intervals(
    frame: pd.DataFrame,
    metrics: Sequence[str] = METRIC_COLUMNS,
    folds: int = DEFAULT_FOLDS,
    level: float = INTERVAL_LEVEL,
    seed: int = 0,
    feature: str | None = SCALE_FEATURE,
) -> pd.DataFrame:
    """K-fold over one condition's complete designs: per design and metric, the interval of a
    model fitted (fit_metric_error, scale exponents included) on the other folds, the physics
    value and whether it lies inside. One row per (design, metric): design, fold, metric,
    network, physics, low, high, covered, calibration_designs."""
    frame = frame.reset_index(drop=True)
    mask, _ = _complete_mask(frame, metrics, feature)
    part = frame[mask].reset_index(drop=True)
    n = len(part)
    if n < 2:
        raise CalibrationError(f"{n} complete designs; K-fold needs at least 2")
    k = min(int(folds), n)
    assignment = fold_assignment(n, k, seed)
    designs = part["design"].to_numpy() if "design" in part.columns else np.flatnonzero(mask)
    rows = []
    for fold in range(k):
        held = assignment == fold
        model = fit_metric_error(part[~held], metrics, "fold", feature)
        network = pd.DataFrame({m: pd.to_numeric(part[f"{m}_network"]) for m in metrics})[held]
        if feature is not None:
            network[feature] = pd.to_numeric(part[f"{feature}_network"]).to_numpy(float)[held]
        intervals = model.interval(network, level)
        for m in metrics:
            low, high = intervals[m]
            physics = pd.to_numeric(part[f"{m}_physics"]).to_numpy(float)[held]
            for d, nv, pv, a, b in zip(
                designs[held], network[m].to_numpy(float), physics, low, high, strict=True
            ):
                rows.append(
                    {
                        "design": int(d),
                        "fold": fold,
                        "metric": m,
                        "network": float(nv),
                        "physics": float(pv),
                        "low": float(a),
                        "high": float(b),
                        "covered": bool(a <= pv <= b),
                        "calibration_designs": model.n,
                    }
                )
    return pd.DataFrame(rows)


def coverage_table(intervals: pd.DataFrame, confidence: float = 0.99) -> pd.DataFrame:
    """Per metric of held_out_intervals: n, covered, coverage, its Clopper-Pearson interval,
    whether it lies in COVERAGE_TARGET, and the median interval width relative to the
    network's value (relative metrics) or absolute (the others)."""
    rows = {}
    for metric, part in intervals.groupby("metric", sort=False):
        n, k = len(part), int(part["covered"].sum())
        low, high = clopper_pearson(k, n, confidence)
        width = part["high"] - part["low"]
        if METRIC_ERROR_FORMS[metric] == "relative":
            width = width / part["network"].abs()
        coverage = k / n if n else math.nan
        rows[metric] = {
            "n": n,
            "covered": k,
            "coverage": coverage,
            "cp_low": low,
            "cp_high": high,
            "in_target": bool(COVERAGE_TARGET[0] <= coverage <= COVERAGE_TARGET[1]),
            "median_width": float(width.median()),
            "width_kind": "relative" if METRIC_ERROR_FORMS[metric] == "relative" else "absolute",
            "equivalent": EQUIVALENT_METRICS.get(metric, ""),
        }
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "metric"
    table.attrs["confidence"] = confidence
    return table


def held_out_coverage(
    frame: pd.DataFrame,
    metrics: Sequence[str] = METRIC_COLUMNS,
    folds: int = DEFAULT_FOLDS,
    level: float = INTERVAL_LEVEL,
    seed: int = 0,
    confidence: float = 0.99,
    feature: str | None = SCALE_FEATURE,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """held_out_intervals and their coverage_table at every condition of a validate_designs
    frame, each with a `condition` column: (intervals, one coverage row per (condition,
    metric)); a condition with fewer than 2 complete designs has none."""
    intervals, tables = [], []
    for name in dict.fromkeys(frame["condition"]):
        part = frame[frame["condition"] == name].reset_index(drop=True)
        try:
            held = held_out_intervals(part, metrics, folds, level, seed, feature)
        except CalibrationError:
            continue
        intervals.append(held.assign(condition=str(name)))
        tables.append(coverage_table(held, confidence).assign(condition=str(name)))
    if not tables:
        empty = pd.DataFrame(
            columns=["condition", "metric", "n", "covered", "coverage", "cp_low", "cp_high"]
        )
        return pd.DataFrame(columns=["condition", "design", "metric", "covered"]), empty
    coverage = pd.concat(tables).reset_index()
    coverage = coverage[["condition", *[c for c in coverage.columns if c != "condition"]]]
    return pd.concat(intervals, ignore_index=True), coverage


def cross_validated_coverage(
    frame: pd.DataFrame,
    metrics: Sequence[str] = METRIC_COLUMNS,
    folds: int = DEFAULT_FOLDS,
    level: float = INTERVAL_LEVEL,
    seed: int = 0,
    confidence: float = 0.99,
    feature: str | None = SCALE_FEATURE,
) -> pd.DataFrame:
    """The coverage table of held_out_coverage: one row per (condition, metric) with n,
    covered, coverage, its Clopper-Pearson interval at `confidence` and in_target."""
    return held_out_coverage(frame, metrics, folds, level, seed, confidence, feature)[1]


def coverage_misses(coverage: pd.DataFrame) -> dict[str, str]:
    """The (condition, metric) pairs whose held-out coverage lies outside COVERAGE_TARGET:
    'condition: metric' -> what and by how much (empty when all lie inside)."""
    misses = {}
    for row in coverage.itertuples(index=False):
        if not (COVERAGE_TARGET[0] <= row.coverage <= COVERAGE_TARGET[1]):
            misses[f"{row.condition}: {row.metric}"] = (
                f"{row.condition}: {row.metric} held-out coverage {100 * row.coverage:.3g} % "
                f"({row.covered} of {row.n}) outside {100 * COVERAGE_TARGET[0]:g}-"
                f"{100 * COVERAGE_TARGET[1]:g} %"
            )
    return misses
