"""The paper's incremental search for the number of hidden neurons Nh, batched.

Nh grows from `nh_start` by `nh_step`; each Nh is trained `repeats` (Na) times to a fixed `epochs`
(Ne) and the validation MAE averaged; the search stops when the mean validation MAE stops
decreasing, a quadratic through the last three points gives the optimum Nh (rounded, clipped to the
searched range), and the optimum is retrained `retrains` times, the best by validation MAE kept and
all of them kept as an ensemble (Scharl & Mavris 2001, "Selecting network architecture").
With `reuse_search` the search's networks at the optimum count among the retrains where they
trained as a retrain would (a saving of the dynamic training profile; the paper retrains all).

Batching: each tensor run trains `block` consecutive Nh values times their Na repeats together
(default block=1: the Na repeats of one Nh per run, no padding); the retrains are one run. Every
network has its own seed, derived from (seed, Nh, repeat), so results do not depend on `block`.
Measured on this 2-core CPU (benchmarks/training.py), larger blocks gave no speed-up: the batched
products are memory-bound once a block holds a few networks.

Precision: the search (ranking Nh) trains in float32 by default (`dtype`), the retrained networks
that are kept in float64 (`retrain_dtype`; None = `dtype`). Measured on CL from physics.aero
(15 inputs, 3,000 cases, Nh = 20, 3,000 SCG epochs): float32 1.3-2x faster, validation MAE
0.0152 against 0.0130 in float64 (R 0.99977 against 0.99982). Weights are stored and evaluated in
float64 either way.
"""

from __future__ import annotations

import sys
import time
import types
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
import torch

from vehicle_assets.metamodels.error_metrics import error_metrics_batch
from vehicle_assets.metamodels.network import (
    BatchedNetwork,
    MapMinMax,
    Network,
    parameter_count,
    seed_generator,
)
from vehicle_assets.metamodels.trainers import (
    MAX_HIDDEN,
    MAX_NETWORKS,
    SlopeTargets,
    TrainingDataWarning,
    as_number_array,
    check_training_data,
    check_training_options,
    check_validation_data,
    count_argument,
    finish_network,
    train_batch,
)

RETRAIN_KEY = 1_000_000
SEARCH_DTYPE = torch.float32
RETRAIN_DTYPE = torch.float64


@dataclass
class NhSearchResult:
    """Outcome of an Nh search.

    best: the retrained network with the lowest validation MAE; ensemble: all retrained networks
    (best first is not implied: `best_index` says which); curve: one row per searched Nh (mean,
    std, min of the validation MAE over the repeats, mean training MAE, mean validation R, wall
    time, d = weights and biases, `before_stop` False for Nh trained in the same block after the
    stop); records: one row per trained network (phase "search" or "retrain", hidden, repeat,
    seed keys, val_mae, val_r, train_mae, train_r, wall_time_s of its tensor run, batch_size,
    epochs_run, stop_reason, `reused`: a search network kept as a retrain, recorded in both
    phases, its retrain row at wall time 0); histories: per-epoch training MSE (scaled units)
    keyed by (phase, hidden, repeat), the same keys as the records; quadratic: the fit of the last
    three points (coefficients, points, vertex, how the optimum was chosen).
    """

    best: Network
    ensemble: list[Network]
    best_index: int
    optimum_hidden: int
    curve: pd.DataFrame
    records: pd.DataFrame
    histories: dict[tuple[str, int, int], np.ndarray]
    quadratic: dict
    options: dict
    wall_time_s: float
    stop_reason: str = ""

    def predict_ensemble(self, X: np.ndarray) -> np.ndarray:
        """Mean prediction of the ensemble (n,)."""
        return np.mean([net.predict(X) for net in self.ensemble], axis=0)


def quadratic_optimum(
    hidden: Sequence[float], error: Sequence[float], bounds: tuple[int, int] | None = None
) -> tuple[int, dict]:
    """Nh at the minimum of the quadratic through the last three (Nh, error) points.

    The vertex is rounded to an integer and clipped to `bounds` (default: the range of `hidden`).
    With fewer than three points, or a curve that is not convex through them, the Nh of the
    smallest error among the last three is returned. The dict records how it was chosen.
    """
    h = np.asarray(hidden, dtype=np.float64)
    e = np.asarray(error, dtype=np.float64)
    lo, hi = bounds if bounds is not None else (int(h.min()), int(h.max()))
    last_h, last_e = h[-3:], e[-3:]
    info: dict = {"points_hidden": last_h.tolist(), "points_error": last_e.tolist()}
    if len(h) >= 3:
        a, b, c = np.polyfit(last_h, last_e, 2)
        info.update(a=float(a), b=float(b), c=float(c))
        if a > 0:
            vertex = -b / (2.0 * a)
            info.update(vertex=float(vertex), method="quadratic vertex")
            return int(np.clip(np.rint(vertex), lo, hi)), info
        info["method"] = "not convex: smallest of the last three"
    else:
        info["method"] = "fewer than three points: smallest"
    return int(last_h[int(np.argmin(last_e))]), info


def _batch_metrics(
    net: BatchedNetwork, theta: torch.Tensor, xs: torch.Tensor, y: np.ndarray
) -> dict[str, np.ndarray]:
    """Error metrics per network (physical units) from one batched forward pass."""
    out = net.forward(theta, xs)[0].to(torch.float64).numpy()
    return error_metrics_batch(y, net.y_scaling.reverse(out.T).T)


def _slope_errors(
    net: BatchedNetwork,
    xv: torch.Tensor,
    slopes: SlopeTargets | None,
    slopes_val: np.ndarray | None,
) -> np.ndarray:
    """Per network: the RMS error of its validation slopes over their RMS, averaged over the
    slopes, on the validation cases whose slopes are all finite (a NaN row: a case outside the
    slopes' region; NaN without slope targets)."""
    if slopes is None or slopes_val is None:
        return np.full(len(net), np.nan)
    truth = np.asarray(slopes_val, dtype=np.float64)
    kept = np.isfinite(truth).all(axis=1)
    if not kept.any():
        return np.full(len(net), np.nan)
    columns = list(slopes.columns)
    at = torch.as_tensor(np.flatnonzero(kept), dtype=torch.long)
    scaled = net.slopes(net.theta, xv[at], columns).to(torch.float64).numpy()
    gain_x = np.ravel(net.x_scaling.gain)[columns]
    gain_y = float(np.ravel(net.y_scaling.gain)[0])
    predicted = scaled * gain_x / gain_y  # (B, n, m) physical units
    truth = truth[kept][None]
    rms_error = np.sqrt(((predicted - truth) ** 2).mean(axis=1))
    rms = np.sqrt((truth**2).mean(axis=1))
    return (rms_error / np.where(rms > 0, rms, 1.0)).mean(axis=1)


def nh_search(
    X_train: np.ndarray,
    y_train: np.ndarray,
    X_val: np.ndarray,
    y_val: np.ndarray,
    *,
    nh_start: int = 5,
    nh_step: int = 5,
    nh_max: int = 60,
    repeats: int = 3,
    epochs: int = 3000,
    retrains: int = 10,
    algorithm: str = "scg",
    seed: int = 0,
    block: int = 1,
    dtype: torch.dtype = SEARCH_DTYPE,
    retrain_dtype: torch.dtype | None = RETRAIN_DTYPE,
    max_fail: int | None = None,
    input_names: Sequence[str] | None = None,
    output_name: str = "target",
    progress: Callable[[str, dict], None] | None = None,
    num_threads: int | None = 1,
    slopes: SlopeTargets | None = None,
    slopes_val: np.ndarray | None = None,
    slopes_in_search: bool = True,
    reuse_search: bool = False,
    **trainer_options: float,
) -> NhSearchResult:
    """The paper's Nh search on (X_train, y_train), judged on (X_val, y_val); see the module doc.

    progress(stage, info), if given, is called after each tensor run ("search" with the Nh values
    and their mean validation MAE, then "retrain"), e.g. to log to MLflow while the search runs.
    num_threads: torch threads during the search (default 1: on a shared 2-core CPU two threads
    stalled in bursts up to 10x slower; None leaves torch's setting).
    slopes: derivative targets of the training cases (derivative-augmented training, see
    trainers.SlopeTargets); slopes_val (n_val, m): the validation cases' slopes, against which
    every network's slope error is recorded (`val_slope_error`: the RMS slope error over the RMS
    slope, averaged over the slopes; rows of NaN, cases outside the slopes' region, are left out).
    slopes_in_search=False: the search's networks train on the
    values alone (the Nh is chosen on them) and only the retrains on the slopes too.
    reuse_search: where the optimum is an Nh the search trained, and the search's networks train
    as a retrain would (the retrains' precision is the search's, and they learn the same slopes),
    its networks at that Nh are the first members of the ensemble (their records and histories
    marked `reused`) and only the rest of the `retrains` are trained (with their own seeds, by
    member index); otherwise it changes nothing.
    """
    start = time.perf_counter()
    nh_start, nh_step, nh_max, repeats, retrains, block = (
        count_argument(name, value, 1, high)
        for name, value, high in (
            ("nh_start", nh_start, MAX_HIDDEN),
            ("nh_step", nh_step, MAX_HIDDEN),
            ("nh_max", nh_max, MAX_HIDDEN),
            ("repeats", repeats, MAX_NETWORKS),
            ("retrains", retrains, MAX_NETWORKS),
            ("block", block, None),
        )
    )
    epochs = check_training_options(algorithm, epochs, seed)
    if nh_start < 1 or nh_step < 1 or nh_max < nh_start:
        raise ValueError(
            f"need 1 <= nh_start <= nh_max and nh_step >= 1, got nh_start={nh_start}, "
            f"nh_step={nh_step}, nh_max={nh_max}"
        )
    if repeats < 1 or retrains < 1 or block < 1:
        raise ValueError(
            f"repeats, retrains and block must be >= 1, got {repeats}, {retrains}, {block}"
        )
    X_train = as_number_array("X_train", X_train)
    m, k = X_train.shape if X_train.ndim == 2 else (len(X_train), 0)
    grid = list(range(nh_start, nh_max + 1, nh_step))
    feasible = [h for h in grid if parameter_count(h, k) <= m]
    if not feasible:
        feasible = [nh_start]
    elif len(feasible) < len(grid):
        warnings.warn(
            f"{m} training cases cannot support Nh {grid[len(feasible) :]} (more weights than "
            f"cases); the search stops at Nh = {feasible[-1]}",
            TrainingDataWarning,
            stacklevel=2,
        )
    X_train, y_train = check_training_data(X_train, y_train, feasible, input_names, output_name)
    X_val, y_val = check_validation_data(X_val, y_val, k)
    grid = feasible
    x_scaling, y_scaling = MapMinMax.fit(X_train), MapMinMax.fit(y_train)
    options = dict(
        nh_start=nh_start,
        nh_step=nh_step,
        nh_max=nh_max,
        repeats=repeats,
        epochs=epochs,
        retrains=retrains,
        algorithm=algorithm,
        seed=seed,
        block=block,
        dtype=str(dtype),
        retrain_dtype=str(retrain_dtype or dtype),
        max_fail=max_fail,
        reuse_search=bool(reuse_search),
        **trainer_options,
    )
    if slopes is not None:
        options["slope_weight"] = slopes.weight
        options["slopes_in_search"] = bool(slopes_in_search)
        options["slope_cases"] = len(slopes.values)
    val_args = {"X_val": X_val, "y_val": y_val} if max_fail is not None else {}

    records: list[dict] = []
    histories: dict[tuple[str, int, int], np.ndarray] = {}

    # per searched Nh: its tensor run, training result, slope errors and, per network, its batch
    # index and the index of its record
    search_runs: dict[int, tuple[BatchedNetwork, object, np.ndarray, list[tuple[int, int]]]] = {}
    retrain_precision = retrain_dtype if retrain_dtype is not None else dtype
    trains_like_retrain = retrain_precision == dtype and (slopes is None or slopes_in_search)

    def keep(
        net: BatchedNetwork, i: int, result: object, slope_error: np.ndarray, reused: bool
    ) -> Network:
        """Network i of a trained batch, finished as a kept member (with its slope error)."""
        network = finish_network(net, i, result, algorithm, epochs, X_train, y_train, X_val, y_val)
        if slopes is not None:
            network.info["validation_slope_error"] = float(slope_error[i])
            network.info["slope_weight"] = slopes.weight
        if reused:
            network.info["reused_from_search"] = True
        return network

    def run(phase: str, keys: list[tuple[int, int]]) -> tuple[BatchedNetwork, list[Network]]:
        precision = retrain_precision if phase == "retrain" else dtype
        net = BatchedNetwork([h for h, _ in keys], k, x_scaling, y_scaling, precision)
        repeat_key = (lambda r: RETRAIN_KEY + r) if phase == "retrain" else (lambda r: r)
        net.initialize([seed_generator(seed, h, repeat_key(r)) for h, r in keys])
        learns_slopes = phase == "retrain" or slopes_in_search
        result = train_batch(
            net,
            X_train,
            y_train,
            algorithm=algorithm,
            epochs=epochs,
            max_fail=max_fail,
            num_threads=num_threads,
            slopes=slopes if learns_slopes else None,
            **val_args,
            **trainer_options,
        )
        xv = net.scaled_data(X_val)[0]
        slope_error = _slope_errors(net, xv, slopes, slopes_val)
        xt = net.scaled_data(X_train)[0]
        validation = _batch_metrics(net, net.theta, xv, y_val)
        train = _batch_metrics(net, net.theta, xt, y_train)
        networks = []
        for i, (h, r) in enumerate(keys):
            histories[(phase, h, r)] = result.history[i]
            records.append(
                {
                    "phase": phase,
                    "hidden": h,
                    "repeat": r,
                    "seed": seed,
                    "seed_key": repeat_key(r),
                    "n_parameters": parameter_count(h, k),
                    "val_mae": float(validation["mae"][i]),
                    "val_r": float(validation["r"][i]),
                    "train_mae": float(train["mae"][i]),
                    "train_r": float(train["r"][i]),
                    "wall_time_s": result.wall_time_s,
                    "batch_size": len(keys),
                    "epochs_run": int(result.epochs_run[i]),
                    "stop_reason": result.stop_reason[i],
                    "val_slope_error": float(slope_error[i]),
                    "reused": False,
                }
            )
            if phase == "search":
                entry = search_runs.setdefault(h, (net, result, slope_error, []))
                entry[3].append((i, len(records) - 1))
            if phase == "retrain":
                networks.append(keep(net, i, result, slope_error, reused=False))
        return net, networks

    def _reused(hidden: int, count: int) -> list[Network]:
        """The search's networks at `hidden` (at most `count`) as the first retrained members:
        each also recorded as a retrain (`reused`, wall time 0: trained once, in the search)."""
        if hidden not in search_runs:
            return []
        net, result, slope_error, indices = search_runs[hidden]
        members = []
        for member, (i, record) in enumerate(indices[:count]):
            found = records[record]
            records.append(
                found | {"phase": "retrain", "repeat": member, "reused": True, "wall_time_s": 0.0}
            )
            histories[("retrain", hidden, member)] = histories[("search", hidden, found["repeat"])]
            members.append(keep(net, i, result, slope_error, reused=True))
        return members

    searched: list[int] = []
    means: list[float] = []
    stop_reason = f"reached nh_max = {grid[-1]} with the validation MAE still decreasing"
    stopped = False
    for first in range(0, len(grid), block):
        chunk = grid[first : first + block]
        run("search", [(h, r) for h in chunk for r in range(repeats)])
        for h in chunk:
            maes = [
                rec["val_mae"] for rec in records if rec["phase"] == "search" and rec["hidden"] == h
            ]
            searched.append(h)
            means.append(float(np.mean(maes)))
            if len(means) >= 2 and means[-1] >= means[-2]:
                stop_reason = (
                    f"mean validation MAE stopped decreasing at Nh = {h} "
                    f"({means[-1]:.6g} >= {means[-2]:.6g} at Nh = {searched[-2]})"
                )
                stopped = True
                break
        if progress is not None:
            progress("search", {"hidden": chunk, "val_mae_mean": means[-len(chunk) :]})
        if stopped:
            break
    optimum, quad = quadratic_optimum(searched, means, (searched[0], searched[-1]))
    ensemble = _reused(optimum, retrains) if reuse_search and trains_like_retrain else []
    if len(ensemble) < retrains:
        ensemble += run("retrain", [(optimum, r) for r in range(len(ensemble), retrains)])[1]
    if progress is not None:
        progress(
            "retrain",
            {"hidden": optimum, "val_mae": [n.info["validation"]["mae"] for n in ensemble]},
        )
    best_index = int(np.argmin([n.info["validation"]["mae"] for n in ensemble]))

    frame = pd.DataFrame(records)
    search = frame[frame["phase"] == "search"]
    curve = search.groupby("hidden").agg(
        val_mae_mean=("val_mae", "mean"),
        val_mae_std=("val_mae", "std"),
        val_mae_min=("val_mae", "min"),
        train_mae_mean=("train_mae", "mean"),
        val_r_mean=("val_r", "mean"),
        wall_time_s=("wall_time_s", "first"),
        n_parameters=("n_parameters", "first"),
    )
    curve["before_stop"] = curve.index.isin(searched)
    return NhSearchResult(
        best=ensemble[best_index],
        ensemble=ensemble,
        best_index=best_index,
        optimum_hidden=optimum,
        curve=curve,
        records=frame,
        histories=histories,
        quadratic=quad,
        options=options,
        wall_time_s=time.perf_counter() - start,
        stop_reason=stop_reason,
    )


class _CallableModule(types.ModuleType):
    """Importing this submodule binds `nh_search` on the package to the module, shadowing the
    function of the same name that the package loads on first use (its `_LAZY` table, kept for a
    measured import cost: see the package docstring); calling the module calls the function, so
    `metamodels.nh_search(...)` works either way."""

    def __call__(self, *args, **kwargs) -> NhSearchResult:
        return nh_search(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
