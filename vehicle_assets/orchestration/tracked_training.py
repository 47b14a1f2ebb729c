"""The MLflow side of an output's Nh search: run it, track every training, register the best.

A parent run per output (tag `output=<name>`) holds the chosen network's metrics and figures and
the registered model; a child run per trained network (each (Nh, repeat) of the search and each of
the retrains) holds its parameters, metrics and per-epoch training loss. Which trainer, epochs and
seed each output gets is the core's `TrainingPolicy`.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from mlflow.entities import Metric, Param

from vehicle_assets.metamodels.datasets import arrays
from vehicle_assets.metamodels.error_metrics import error_metrics, error_metrics_batch
from vehicle_assets.metamodels.error_model import error_figure
from vehicle_assets.metamodels.model import Model
from vehicle_assets.metamodels.nh_search import NhSearchResult, nh_search
from vehicle_assets.metamodels.training_policy import PAPER_TRAINING_POLICY, TrainingPolicy
from vehicle_assets.orchestration.concurrency import acquire_record_lock, release_record_lock
from vehicle_assets.orchestration.plots import markdown_image, new_figure, png_bytes
from vehicle_assets.orchestration.registry import MODEL_ARTIFACT_PATH, register_champion
from vehicle_assets.orchestration.resources import MLflowTracking, retry_locked
from vehicle_assets.orchestration.scale import ScaleProfile

METRICS_PER_BATCH = 1000


def _nh_curve_figure(output: str, curve: pd.DataFrame, quadratic: dict, optimum: int):
    figure = new_figure()
    axes = figure.subplots()
    axes.errorbar(
        curve.index,
        curve["val_mae_mean"],
        yerr=curve["val_mae_std"].fillna(0.0),
        marker="o",
        capsize=3,
        label="mean validation MAE over the repeats",
    )
    points = quadratic.get("points_hidden")
    if "a" in quadratic and points:
        grid = np.linspace(min(points), max(points), 50)
        fitted = np.polyval([quadratic["a"], quadratic["b"], quadratic["c"]], grid)
        axes.plot(grid, fitted, "--", label="quadratic, last three points")
    axes.axvline(optimum, color="k", lw=0.8, label=f"chosen Nh = {optimum}")
    axes.set_xlabel("hidden neurons Nh")
    axes.set_ylabel(f"validation MAE of {output}")
    axes.set_title(f"Nh search for {output}")
    axes.legend(fontsize=8)
    axes.grid(True, alpha=0.3)
    return figure


def nh_curve_markdown(summary: dict) -> str:
    """The Nh-search plot of a network summary, as Markdown with an inline PNG."""
    curve = pd.DataFrame(summary["curve"]).set_index("hidden")
    figure = _nh_curve_figure(
        summary["output"], curve, summary["quadratic"], summary["hidden_neurons"]
    )
    return markdown_image(figure, f"Nh search for {summary['output']}")


def _metric_batches(client, run_id: str, key: str, values: np.ndarray) -> None:
    stamp = int(time.time() * 1000)
    metrics = [Metric(key, float(v), stamp, step) for step, v in enumerate(values)]
    for first in range(0, len(metrics), METRICS_PER_BATCH):
        batch = metrics[first : first + METRICS_PER_BATCH]
        retry_locked(lambda batch=batch: client.log_batch(run_id, metrics=batch))


def _log_children(
    client, experiment: str, parent_id: str, output: str, result: NhSearchResult
) -> None:
    for record in result.records.itertuples(index=False):
        child = retry_locked(
            lambda record=record: client.create_run(
                experiment,
                run_name=f"{output} Nh={record.hidden} {record.phase} {record.repeat}",
                tags={"mlflow.parentRunId": parent_id, "output": output, "phase": record.phase},
            )
        )
        run_id = child.info.run_id
        stamp = int(time.time() * 1000)
        params = [
            Param("hidden_neurons", str(record.hidden)),
            Param("repeat", str(record.repeat)),
            Param("phase", record.phase),
            Param("algorithm", result.options["algorithm"]),
            Param("epochs", str(result.options["epochs"])),
            Param("n_parameters", str(record.n_parameters)),
        ]
        metrics = [
            Metric("validation_mae", record.val_mae, stamp, 0),
            Metric("validation_r", record.val_r, stamp, 0),
            Metric("train_mae", record.train_mae, stamp, 0),
            Metric("wall_time_s", record.wall_time_s, stamp, 0),
            Metric("epochs_run", float(record.epochs_run), stamp, 0),
        ]
        retry_locked(lambda: client.log_batch(run_id, metrics=metrics, params=params))
        history = result.histories.get((record.phase, record.hidden, record.repeat))
        if history is not None:
            _metric_batches(client, run_id, "train_mse_scaled", np.asarray(history))
        retry_locked(lambda: client.set_terminated(run_id, "FINISHED"))


def train_and_track(
    output: str,
    training_set: pd.DataFrame,
    response_surface: dict,
    tracking: MLflowTracking,
    scale: ScaleProfile,
    log: Callable[[str], None] = print,
    policy: TrainingPolicy = PAPER_TRAINING_POLICY,
) -> dict:
    """Run the Nh search for `output`, log it to MLflow, register the best network as champion.

    Returns what the network asset stores: the chosen Nh, the metrics of the network and of the
    response surface, the search curve, and where the runs and the model live.
    """
    algorithm = policy.algorithm(output)
    epochs = policy.epochs(output, scale.epochs)
    X, y, names = arrays(training_set, "train")
    X_val, y_val, _ = arrays(training_set, "validation")
    client = tracking.client()
    experiment = tracking.experiment_id()
    parent = retry_locked(
        lambda: client.create_run(
            experiment, run_name=f"{output} Nh search", tags={"output": output, "kind": "nh_search"}
        )
    )
    parent_id = parent.info.run_id
    try:
        result = nh_search(
            X,
            y,
            X_val,
            y_val,
            nh_start=scale.nh_start,
            nh_step=scale.nh_step,
            nh_max=scale.nh_max,
            repeats=scale.repeats,
            epochs=epochs,
            retrains=scale.retrains,
            algorithm=algorithm,
            seed=policy.seed(output),
            input_names=names,
            output_name=output,
            progress=lambda stage, info: log(f"{output} {stage}: {info}"),
            num_threads=torch.get_num_threads(),
        )
        predicted = result.best.predict(X_val)
        network = error_metrics(y_val, predicted)
        train = error_metrics(y, result.best.predict(X))
        rse_mae = response_surface["validation"]["mae"]
        ensemble_val = np.array([member.predict(X_val) for member in result.ensemble])
        summary = {
            "output": output,
            "hidden_neurons": int(result.optimum_hidden),
            "algorithm": algorithm,
            "epochs": epochs,
            "n_train": len(y),
            "n_validation": len(y_val),
            "input_names": names,
            "validation_mae": network["mae"],
            "validation_rmse": network["rmse"],
            "validation_r": network["r"],
            "train_mae": train["mae"],
            "rse_validation_mae": rse_mae,
            "rse_validation_r": response_surface["validation"]["r"],
            "rse_to_network_mae_ratio": rse_mae / network["mae"] if network["mae"] > 0 else None,
            "target_range": float(np.ptp(np.concatenate([y, y_val]))),
            "ensemble_validation_mae": error_metrics_batch(y_val, ensemble_val)["mae"].tolist(),
            "ensemble_validation_std_mean": float(ensemble_val.std(axis=0).mean()),
            "search_wall_time_s": result.wall_time_s,
            "stop_reason": result.stop_reason,
            "curve": result.curve.reset_index().to_dict(orient="list"),
            "quadratic": result.quadratic,
        }
        _log_children(client, experiment, parent_id, output, result)
        _log_parent(client, parent_id, summary, scale)
        with tempfile.TemporaryDirectory() as folder:
            root = Path(folder)
            metadata = {
                k: summary[k]
                for k in (
                    "validation_mae",
                    "validation_r",
                    "train_mae",
                    "rse_validation_mae",
                    "n_train",
                    "n_validation",
                )
            }
            Model(result.best, names, output, metadata).save(root / MODEL_ARTIFACT_PATH)
            for index, member in enumerate(result.ensemble):
                Model(member, names, output, {"ensemble_member": index}).save(
                    root / "ensemble" / f"member_{index:02d}"
                )
            figures = root / "figures"
            figures.mkdir()
            (figures / "nh_search.png").write_bytes(
                png_bytes(
                    _nh_curve_figure(output, result.curve, result.quadratic, result.optimum_hidden)
                )
            )
            (figures / "actual_vs_predicted_and_errors.png").write_bytes(
                png_bytes(error_figure(y_val, predicted, output))
            )
            result.curve.to_csv(root / "nh_search_curve.csv")
            result.records.to_csv(root / "trained_networks.csv", index=False)
            retry_locked(lambda: client.log_artifacts(parent_id, str(root)))
        summary["run_id"] = parent_id
        acquire_record_lock(f"network_{output}")  # released once the value is recorded
        summary["model_version"] = register_champion(tracking, output, parent_id)
        summary["run_link"] = tracking.run_link(parent_id)
        retry_locked(lambda: client.set_terminated(parent_id, "FINISHED"))
        return summary
    except BaseException:
        release_record_lock(f"network_{output}")
        retry_locked(lambda: client.set_terminated(parent_id, "FAILED"))
        raise


def _log_parent(client, run_id: str, summary: dict, scale: ScaleProfile) -> None:
    stamp = int(time.time() * 1000)
    params = {
        "hidden_neurons": summary["hidden_neurons"],
        "algorithm": summary["algorithm"],
        "epochs": summary["epochs"],
        "repeats": scale.repeats,
        "retrains": scale.retrains,
        "nh_start": scale.nh_start,
        "nh_step": scale.nh_step,
        "nh_max": scale.nh_max,
        "n_train": summary["n_train"],
        "n_validation": summary["n_validation"],
        "scale": scale.name,
        "inputs": ",".join(summary["input_names"])[:500],
    }
    metrics = {
        key: summary[key]
        for key in (
            "validation_mae",
            "validation_r",
            "train_mae",
            "rse_validation_mae",
            "rse_validation_r",
            "rse_to_network_mae_ratio",
            "search_wall_time_s",
            "ensemble_validation_std_mean",
        )
        if summary[key] is not None
    }
    retry_locked(
        lambda: client.log_batch(
            run_id,
            metrics=[Metric(k, float(v), stamp, 0) for k, v in metrics.items()],
            params=[Param(k, str(v)) for k, v in params.items()],
        )
    )
    curve = summary["curve"]
    search_curve = [
        Metric("nh_search_validation_mae", float(mae), stamp, int(hidden))
        for hidden, mae in zip(curve["hidden"], curve["val_mae_mean"], strict=True)
    ]
    retry_locked(lambda: client.log_batch(run_id, metrics=search_curve))
