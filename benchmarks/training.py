"""Training speed of the metamodels against the paper and scikit-learn; prints JSON.

    PYTHONPATH=. python benchmarks/training.py [--repeats 3] [--skip-search] [--skip-sklearn]
        [--only-equal-error]

1. One Nh = 20 network, 3,000 samples, 3,000 SCG epochs (the paper: about 15 minutes on a 1 GHz
   PC), float64 and float32: wall time (median of --repeats runs), validation MAE and R.
2. Batch throughput: wall time per network when 1, 3 or 9 Nh = 20 networks train as one batch.
3. One full Nh search (paper defaults: Nh from 5 by 5, Na = 3, Ne = 3000, 10 retrains, SCG) for
   CL: 15 inputs (the 10 longitudinal design variables of Table 1 and mach, alpha_deg,
   flap_deg, elevator_deg, q_hat), 3,000 training / 400 validation cases; --data aero (default)
   evaluates physics.aero on 3,500 random cases (the paper's split of the valid ones); --data
   synthetic uses a smooth lift model (lifting-line wing and tail slopes with Prandtl-Glauert,
   downwash, flap and elevator effectiveness, Polhamus vortex lift, pitch-rate lift).
4. scikit-learn MLPRegressor (tanh, lbfgs, alpha 0, same [-1, 1] scaling, same thread count) at
   the search's Nh, trained in warm-started chunks until its validation MAE reaches the MAE of our
   network of the same Nh after 3,000 SCG epochs (float32 and float64): the time ratio (a lower
   bound if it never gets there within --sklearn-budget-s).
5. Equal error, every trainer (the issue's target: >= 10x faster than MLPRegressor): the target is
   the validation MAE of one Nh = 20 float64 network after 3,000 SCG epochs (seed 0). A first run
   of each trainer records its validation MAE every epoch and gives E, the first epoch at or
   below the target; then fit_network(epochs=E) is timed --repeats times (no monitoring). sklearn
   (lbfgs, warm-started chunks as in 4: its L-BFGS-B stops on scipy's relative-reduction test
   after a few hundred iterations and MLPRegressor exposes no ftol) is timed to the same target
   --repeats times. Ratios: sklearn median / trainer median, from the same run; load averages
   are recorded with the timings. For reference, sklearn's optimiser without that stop (ftol
   patched to 0, one continuous run) is timed to the same target and its ratios reported too.

Timings are wall-clock on a shared machine (other jobs running): medians, noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vehicle_assets import design_space as ds  # noqa: E402
from vehicle_assets.metamodels.error_metrics import error_metrics  # noqa: E402
from vehicle_assets.metamodels.network import BatchedNetwork, MapMinMax  # noqa: E402
from vehicle_assets.metamodels.nh_search import nh_search  # noqa: E402
from vehicle_assets.metamodels.response_surface import ResponseSurface  # noqa: E402
from vehicle_assets.metamodels.trainers import (  # noqa: E402
    TrainingDataWarning,
    fit_network,
    lbfgs,
    levenberg_marquardt,
    scg,
    train_batch,
)
from vehicle_assets.physics import aero  # noqa: E402

INPUTS = {
    "wing_position": (0.30, 0.55),
    "wing_root_chord_ft": (18.0, 25.0),
    "wing_tip_chord_ft": (3.0, 7.5),
    "wing_span_ft": (100.0, 140.0),
    "wing_sweep_deg": (28.0, 40.0),
    "htail_position": (0.65, 0.82),
    "htail_root_chord_ft": (9.0, 15.0),
    "htail_tip_chord_ft": (1.5, 5.0),
    "htail_span_ft": (38.0, 50.0),
    "htail_sweep_deg": (35.0, 40.0),
    "mach": (0.1, 0.85),
    "alpha_deg": (-15.0, 15.0),
    "flap_deg": (0.0, 40.0),
    "elevator_deg": (-20.0, 20.0),
    "q_hat": (-0.03, 0.03),
}
FUSELAGE_LENGTH_FT = 120.0


def _lift_slope(span, root, tip, sweep_le_deg, mach):
    """Helmbold/DATCOM lift-curve slope per radian with Prandtl-Glauert, and the planform."""
    area = 0.5 * (root + tip) * span
    ar = span**2 / area
    taper = tip / root
    tan_c4 = np.tan(np.radians(sweep_le_deg)) - (1 - taper) / (ar * (1 + taper))
    beta = np.sqrt(1 - mach**2)
    slope = 2 * np.pi * ar / (2 + np.sqrt(4 + ar**2 * beta**2 * (1 + tan_c4**2 / beta**2)))
    return slope, area, ar, np.arctan(tan_c4)


def cl_like(X: np.ndarray) -> np.ndarray:
    """A smooth, nonlinear CL of the 15 inputs in INPUTS order (physical units)."""
    c = dict(zip(INPUTS, X.T, strict=True))
    a = np.radians(c["alpha_deg"])
    aw, sw, arw, sweep_w = _lift_slope(
        c["wing_span_ft"],
        c["wing_root_chord_ft"],
        c["wing_tip_chord_ft"],
        c["wing_sweep_deg"],
        c["mach"],
    )
    ah, sh, _, _ = _lift_slope(
        c["htail_span_ft"],
        c["htail_root_chord_ft"],
        c["htail_tip_chord_ft"],
        c["htail_sweep_deg"],
        c["mach"],
    )
    flap = 0.45 * np.sin(np.radians(c["flap_deg"])) * np.cos(sweep_w)
    downwash = 2 * aw / (np.pi * arw)
    arm = (c["htail_position"] - c["wing_position"]) * FUSELAGE_LENGTH_FT
    cbar = 0.5 * (c["wing_root_chord_ft"] + c["wing_tip_chord_ft"])
    tail = 0.9 * sh / sw * ah * (a * (1 - downwash) + 0.45 * np.radians(c["elevator_deg"]))
    vortex = 1.2 * np.sin(a) ** 2 * np.cos(a) * np.sign(a) * np.tan(sweep_w)
    pitch = 2 * 0.9 * ah * sh * arm / (sw * cbar) * c["q_hat"]
    return aw * (a + flap) + tail + vortex + pitch


def dataset(n_train: int = 3000, n_val: int = 400, seed: int = 0):
    rng = np.random.default_rng(seed)
    lo, hi = np.array(list(INPUTS.values())).T
    X = rng.uniform(lo, hi, (n_train + n_val, len(INPUTS)))
    y = cl_like(X)
    return X[:n_train], y[:n_train], X[n_train:], y[n_train:]


def aero_dataset(output: str = "CL", n_cases: int = 3500, seed: int = 0):
    """The paper's aero split on physics.aero (VLM) data: 3,500 random longitudinal cases, first
    3,000 valid ones train, last 400 valid ones validate. Returns arrays and a description."""
    cases = ds.sample_cases("longitudinal_aero", n_cases, seed=seed)
    names = ds.CASE_VARIABLES["longitudinal_aero"]
    operating = [c for c in cases.columns if c in ds.OPERATING_VARIABLES]
    start = time.perf_counter()
    out = aero.evaluate_batch(cases[list(ds.DESIGN_VARIABLES)], cases[operating])
    wall = time.perf_counter() - start
    valid = out["valid"].to_numpy(bool) & np.isfinite(out[output].to_numpy(float))
    X = cases.loc[valid, names].to_numpy(float)
    y = out.loc[valid, output].to_numpy(float)
    info = {
        "source": f"physics.aero.evaluate_batch, {output}",
        "cases": n_cases,
        "valid": int(valid.sum()),
        "evaluation_wall_time_s": wall,
        "inputs": names,
    }
    return (X[:3000], y[:3000], X[-400:], y[-400:]), info


def _single(X, y, Xv, yv, dtype, seed):
    start = time.perf_counter()
    net = fit_network(X, y, hidden=20, algorithm="scg", epochs=3000, seed=seed, dtype=dtype)
    wall = time.perf_counter() - start
    return wall, error_metrics(yv, net.predict(Xv))


def bench_single(data, repeats: int) -> dict:
    X, y, Xv, yv = data
    out = {}
    for name, dtype in (("float64", torch.float64), ("float32", torch.float32)):
        runs = [_single(X, y, Xv, yv, dtype, seed) for seed in range(repeats)]
        out[name] = {
            "wall_time_s_median": float(np.median([w for w, _ in runs])),
            "wall_time_s_runs": [round(w, 3) for w, _ in runs],
            "val_mae_median": float(np.median([m["mae"] for _, m in runs])),
            "val_r_median": float(np.median([m["r"] for _, m in runs])),
        }
    out["paper_wall_time_s"] = 15 * 60
    out["speedup_vs_paper_float64"] = 900.0 / out["float64"]["wall_time_s_median"]
    return out


def bench_batches(data, epochs: int = 300) -> dict:
    X, y, _, _ = data
    sx, sy = MapMinMax.fit(X), MapMinMax.fit(y)
    out = {}
    for size in (1, 3, 9):
        net = BatchedNetwork([20] * size, X.shape[1], sx, sy)
        net.initialize(list(range(size)))
        start = time.perf_counter()
        train_batch(net, X, y, algorithm="scg", epochs=epochs)
        wall = time.perf_counter() - start
        out[f"batch_{size}"] = {"wall_time_s": wall, "per_network_s": wall / size}
    out["epochs"] = epochs
    return out


def bench_search(data, **options) -> tuple[dict, object]:
    X, y, Xv, yv = data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        result = nh_search(X, y, Xv, yv, output_name="CL", **options)
    best = result.best.info["validation"]
    start = time.perf_counter()
    rse = ResponseSurface().fit(X, y)
    rse_time = time.perf_counter() - start
    rse_val = error_metrics(yv, rse.predict(Xv))
    curve = result.curve.reset_index()
    return {
        "wall_time_s": result.wall_time_s,
        "optimum_hidden": result.optimum_hidden,
        "stop_reason": result.stop_reason,
        "curve": curve[["hidden", "val_mae_mean", "train_mae_mean", "val_r_mean"]]
        .round(7)
        .to_dict(orient="list"),
        "best_val_mae": best["mae"],
        "best_val_r": best["r"],
        "ensemble_val_mae": float(np.mean(np.abs(result.predict_ensemble(Xv) - yv))),
        "networks_trained": len(result.records),
        "response_surface": {
            "val_mae": rse_val["mae"],
            "val_r": rse_val["r"],
            "fit_time_s": rse_time,
            "terms": rse.n_terms_,
            "rse_over_network_mae": rse_val["mae"] / best["mae"],
        },
        "options": result.options,
    }, result


def _sklearn_problem(data):
    """The training inputs and outputs scaled to [-1, 1] as fit_network scales them, and the
    validation MAE (physical units) of a fitted MLPRegressor: (Xs, ys, val_mae)."""
    X, y, Xv, yv = data
    sx, sy = MapMinMax.fit(X), MapMinMax.fit(y)
    Xs, Xvs = sx.apply(X), sx.apply(Xv)
    ys = np.ravel(sy.apply(y[:, None]))

    def val_mae(mlp) -> float:
        return float(np.mean(np.abs(np.ravel(sy.reverse(mlp.predict(Xvs)[:, None])) - yv)))

    return Xs, ys, val_mae


def _mlp(hidden: int, max_iter: int, warm_start: bool = False):
    """MLPRegressor as every comparison here runs it: one tanh layer, lbfgs, alpha 0, tol 0."""
    from sklearn.neural_network import MLPRegressor

    return MLPRegressor(
        hidden_layer_sizes=(hidden,),
        activation="tanh",
        solver="lbfgs",
        alpha=0.0,
        max_iter=max_iter,
        tol=0.0,
        warm_start=warm_start,
        random_state=0,
        max_fun=10**9,
    )


def bench_sklearn(data, hidden: int, budget_s: float, dtype: torch.dtype, chunk: int = 250) -> dict:
    from threadpoolctl import threadpool_limits

    X, y, Xv, yv = data
    start = time.perf_counter()
    ours = fit_network(X, y, hidden=hidden, algorithm="scg", epochs=3000, seed=0, dtype=dtype)
    our_time = time.perf_counter() - start
    target = error_metrics(yv, ours.predict(Xv))["mae"]
    Xs, ys, val_mae = _sklearn_problem(data)
    mlp = _mlp(hidden, chunk, warm_start=True)
    iterations, mae, elapsed, trace, at_our_time = 0, np.inf, 0.0, [], None
    with threadpool_limits(limits=torch.get_num_threads()):
        while elapsed < budget_s:
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                mlp.fit(Xs, ys)
            elapsed += time.perf_counter() - t0
            iterations += int(mlp.n_iter_)
            mae = val_mae(mlp)
            trace.append((iterations, round(elapsed, 2), round(mae, 6)))
            if at_our_time is None and elapsed >= our_time:
                at_our_time = mae
            if mae <= target:
                break
    reached = mae <= target
    return {
        "hidden": hidden,
        "ours_dtype": str(dtype),
        "ours_scg_3000_epochs_s": our_time,
        "ours_val_mae": target,
        "sklearn_reached_target": reached,
        "sklearn_time_s": elapsed,
        "sklearn_lbfgs_iterations": iterations,
        "sklearn_val_mae": mae,
        "sklearn_val_mae_when_ours_finished": at_our_time,
        "sklearn_trace_iter_s_mae": trace[:: max(1, len(trace) // 12)] + trace[-1:],
        "time_ratio_sklearn_over_ours": elapsed / our_time,
        "ratio_is_lower_bound": not reached,
        "method": "warm-started lbfgs chunks of 250 iterations (tol 0, alpha 0) until the "
        "validation MAE reaches ours; same [-1, 1] scaling and thread count",
    }


def _load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def validation_mae_curve(data, algorithm: str, epochs: int, dtype: torch.dtype, seed: int = 0):
    """Validation MAE (physical units) after every epoch of fit_network's training of one Nh = 20
    network: the same initialisation, scaling and optimiser call as `train_batch`, with a
    validation function that returns the MAE. Returns (epochs_run + 1,) values, index 0 = init."""
    X, y, Xv, yv = data
    net = BatchedNetwork([20], X.shape[1], MapMinMax.fit(X), MapMinMax.fit(y), dtype)
    net.initialize([seed])
    xs, ys = net.scaled_data(X, y)
    xs = net.expand_inputs(xs)
    xv, yvs = net.scaled_data(Xv, yv)
    gain = float(np.ravel(net.y_scaling.gain)[0])

    def val_mae(theta: torch.Tensor) -> torch.Tensor:
        return net.errors(theta, xv, yvs).abs().mean(dim=1) / gain

    def perf_grad(theta, rows=None):
        mse, grad = net.mse_and_grad(theta, xs, ys)
        return mse, grad * (net.mask if rows is None else net.mask[rows])

    common = {"validation": val_mae, "max_fail": None}
    if algorithm == "scg":
        result = scg(perf_grad, net.theta, epochs, net.real_params, **common)
    elif algorithm == "lbfgs":
        result = lbfgs(perf_grad, net.theta, epochs, **common)
    else:
        jacobian = torch.empty(len(net), len(ys), net.n_params, dtype=net.dtype)
        result = levenberg_marquardt(
            lambda th: net.errors_and_jacobian(th, xs, ys, out=jacobian),
            lambda th, rows=None: net.errors(th, xs, ys),
            net.theta,
            epochs,
            mask=net.mask,
            bayesian=algorithm == "br",
            **common,
        )
    return result.val_history[0, : int(result.epochs_run[0]) + 1]


def _sklearn_to_target(data, hidden: int, target: float, budget_s: float, chunk: int = 250):
    """MLPRegressor (tanh, lbfgs, alpha 0, tol 0) in warm-started chunks until its validation MAE
    is at or below target: (fit wall time, lbfgs iterations, fit calls, final MAE)."""
    Xs, ys, val_mae = _sklearn_problem(data)
    mlp = _mlp(hidden, chunk, warm_start=True)
    iterations, calls, mae, elapsed = 0, 0, np.inf, 0.0
    while elapsed < budget_s and mae > target:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mlp.fit(Xs, ys)
        elapsed += time.perf_counter() - t0
        iterations += int(mlp.n_iter_)
        calls += 1
        mae = val_mae(mlp)
    return elapsed, iterations, calls, mae


def _sklearn_without_ftol(data, hidden: int, target: float, repeats: int, max_iter: int = 4000):
    """MLPRegressor's own lbfgs fit with scipy's relative-reduction stop (ftol) set to 0, which
    MLPRegressor does not expose (patched into its scipy.optimize.minimize call): one continuous
    L-BFGS-B run, no warm restarts. A first run records the iterate after every iteration and
    gives I, the first at or below target; then max_iter = I is timed. (times, I, final MAE)."""
    import scipy.optimize

    Xs, ys, mae = _sklearn_problem(data)
    minimize, iterates = scipy.optimize.minimize, []

    def no_ftol(*args, record: bool = False, **kwargs):
        kwargs["options"] = {**kwargs["options"], "ftol": 0.0}
        if record:
            kwargs["callback"] = lambda xk: iterates.append(np.array(xk, copy=True))
        return minimize(*args, **kwargs)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scipy.optimize.minimize = lambda *a, **k: no_ftol(*a, record=True, **k)
            mlp = _mlp(hidden, max_iter)
            mlp.fit(Xs, ys)
            curve = []
            for xk in iterates:
                mlp._unpack(xk)
                curve.append(mae(mlp))
            hit = np.flatnonzero(np.asarray(curve) <= target)
            if not len(hit):
                return [], None, float(min(curve))
            iterations = int(hit[0]) + 1
            scipy.optimize.minimize = no_ftol
            runs = []
            for _ in range(repeats):
                mlp = _mlp(hidden, iterations)
                start = time.perf_counter()
                mlp.fit(Xs, ys)
                runs.append(time.perf_counter() - start)
    finally:
        scipy.optimize.minimize = minimize
    return runs, iterations, mae(mlp)


EQUAL_ERROR_TRAINERS = (
    ("scg_float64", "scg", torch.float64, 3000),
    ("lm_float64", "lm", torch.float64, 300),
    ("lm_float32", "lm", torch.float32, 300),
    ("br_float64", "br", torch.float64, 300),
    ("lbfgs_float64", "lbfgs", torch.float64, 3000),
)


def bench_equal_error(data, repeats: int, budget_s: float) -> dict:
    """Wall time of each of our trainers and of MLPRegressor to one validation MAE (Nh = 20)."""
    from threadpoolctl import threadpool_limits

    X, y, Xv, yv = data
    target = float(validation_mae_curve(data, "scg", 3000, torch.float64)[-1])
    out: dict = {
        "target_val_mae": target,
        "target_definition": "validation MAE of fit_network(Nh 20, scg, 3000 epochs, seed 0, "
        "float64)",
        "repeats": repeats,
        "trainers": {},
    }
    with threadpool_limits(limits=torch.get_num_threads()):
        for name, algorithm, dtype, max_epochs in EQUAL_ERROR_TRAINERS:
            curve = validation_mae_curve(data, algorithm, max_epochs, dtype)
            hit = np.flatnonzero(curve[1:] <= target)
            row: dict = {"max_epochs_tried": max_epochs, "best_val_mae": float(curve.min())}
            if len(hit):
                epochs = int(hit[0]) + 1
                load_before = _load()
                runs = []
                for _ in range(repeats):
                    start = time.perf_counter()
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", TrainingDataWarning)
                        net = fit_network(
                            X, y, hidden=20, algorithm=algorithm, epochs=epochs, dtype=dtype
                        )
                    runs.append(
                        (time.perf_counter() - start, error_metrics(yv, net.predict(Xv))["mae"])
                    )
                row.update(
                    epochs_to_target=epochs,
                    wall_time_s_median=float(np.median([w for w, _ in runs])),
                    wall_time_s_runs=[round(w, 3) for w, _ in runs],
                    val_mae=runs[0][1],
                    ms_per_epoch=1e3 * float(np.median([w for w, _ in runs])) / epochs,
                    load_avg_before_after=[load_before, _load()],
                )
            out["trainers"][name] = row
        load_before = _load()
        sk = [_sklearn_to_target(data, 20, target, budget_s) for _ in range(repeats)]
        load_after = _load()
        nf_runs, nf_iterations, nf_mae = _sklearn_without_ftol(data, 20, target, repeats)
        nf_load = [load_after, _load()]
    sk_time = float(np.median([r[0] for r in sk]))
    reached = all(r[3] <= target for r in sk)
    out["sklearn"] = {
        "reached_target": reached,
        "wall_time_s_median": sk_time,
        "wall_time_s_runs": [round(r[0], 3) for r in sk],
        "lbfgs_iterations": sk[0][1],
        "fit_calls": sk[0][2],
        "val_mae": sk[0][3],
        "load_avg_before_after": [load_before, load_after],
        "method": "warm-started lbfgs chunks of 250 (tol 0, alpha 0, random_state 0), same "
        "[-1, 1] scaling and thread count; fit time only",
    }
    nf_time = float(np.median(nf_runs)) if nf_runs else None
    out["sklearn_lbfgs_without_ftol_stop"] = {
        "reached_target": bool(nf_runs),
        "wall_time_s_median": nf_time,
        "wall_time_s_runs": [round(w, 3) for w in nf_runs],
        "lbfgs_iterations": nf_iterations,
        "val_mae": nf_mae,
        "load_avg_before_after": nf_load,
        "method": "the same MLPRegressor, one continuous fit with scipy's L-BFGS-B ftol patched "
        "to 0 (not reachable through MLPRegressor's API): sklearn's optimiser without the "
        "warm-restart penalty, a reference for the ratio's source",
    }
    ratios = {
        name: sk_time / row["wall_time_s_median"]
        for name, row in out["trainers"].items()
        if "wall_time_s_median" in row
    }
    out["time_ratio_sklearn_over_ours"] = ratios
    out["ratio_is_lower_bound"] = not reached
    if nf_time is not None:
        out["time_ratio_sklearn_without_ftol_stop_over_ours"] = {
            name: nf_time / row["wall_time_s_median"]
            for name, row in out["trainers"].items()
            if "wall_time_s_median" in row
        }
    best = max(ratios, key=ratios.get)
    out["target_10x"] = {
        "met": ratios[best] >= 10.0,
        "best_trainer": best,
        "ratio": ratios[best],
        "trainers_at_or_above_10x": sorted(k for k, v in ratios.items() if v >= 10.0),
    }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-search", action="store_true")
    parser.add_argument("--skip-sklearn", action="store_true")
    parser.add_argument(
        "--only-equal-error", action="store_true", help="run section 5 alone (about 2 minutes)"
    )
    parser.add_argument("--sklearn-budget-s", type=float, default=300.0)
    parser.add_argument("--search-dtype", choices=["float64", "float32"], default="float32")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1: robust)")
    parser.add_argument("--data", choices=["aero", "synthetic"], default="aero")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    if args.data == "aero":
        data, data_info = aero_dataset()
    else:
        data = dataset()
        data_info = {"source": "synthetic CL-like (cl_like), 15 inputs", "inputs": list(INPUTS)}
    report: dict = {
        "machine": {
            "platform": platform.platform(),
            "torch_threads": torch.get_num_threads(),
            "torch": torch.__version__,
            "note": "shared CPU, noisy timings",
        },
        "data": {**data_info, "train": len(data[1]), "validation": len(data[3])},
        "load_avg_start": _load(),
    }
    if not args.skip_sklearn:
        report["equal_error_nh20"] = bench_equal_error(data, args.repeats, args.sklearn_budget_s)
    if args.only_equal_error:
        print(json.dumps(report, indent=2, default=float))
        return
    report["single_nh20_3000_scg_epochs"] = bench_single(data, args.repeats)
    report["batch_throughput_nh20"] = bench_batches(data)
    hidden = 20
    if not args.skip_search:
        dtype = torch.float64 if args.search_dtype == "float64" else torch.float32
        report["nh_search_CL"], result = bench_search(data, dtype=dtype)
        hidden = result.optimum_hidden
    if not args.skip_sklearn:
        report["sklearn_mlp_equal_error"] = {
            name: bench_sklearn(data, hidden, args.sklearn_budget_s, dtype)
            for name, dtype in (("float32", torch.float32), ("float64", torch.float64))
        }
    print(json.dumps(report, indent=2, default=float))


if __name__ == "__main__":
    main()
