"""Wall times of the report studies' trims on a finished rebuild's networks, with trim's chord
steps (the default) and with Newton's method throughout (`chord_below=0`, the code before them),
interleaved in one process. Prints JSON.

    VEHICLE_ASSETS_HOME=<a finished rebuild> python benchmarks/studies.py [--draws 1000]
        [--repeats 2] [--tail-sizing]

1. `metric_function`: one call of the cruise handling-quality metric function
   (uncertainty.studies.metric_function: trim, linearisation and modes of the network-backed
   baseline) on `--draws` error draws: the best of five calls after a warm-up, the Jacobians and
   the iterations of its trim, and the largest difference between the two methods' metrics.
2. `tail_sizing` (with --tail-sizing): uncertainty.studies.tail_sizing for both tails at the
   state's scale profile, `--repeats` times each way, and whether the answers agree.

Read only: the state's stored parametric_dynamic_model and baseline_study_setups and its
registered champions. One torch thread, as a report step gets on a 2-core machine.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib
import io
import json
import platform
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import torch

from vehicle_assets.orchestration import state
from vehicle_assets.orchestration.scale import PROFILES

METHODS = ("chord", "newton")


@contextlib.contextmanager
def trim_method(method: str, jacobians: list[int] | None = None) -> Iterator[None]:
    """The studies' trims with chord steps (the default) or Newton's method throughout; each
    Jacobian taken appended to `jacobians`."""
    dynamics = importlib.import_module("vehicle_assets.dynamics")
    trim_module = importlib.import_module("vehicle_assets.dynamics.trim")
    original_trim, original_jacobian = dynamics.trim_batch, trim_module._jacobian

    def counted(*args: Any, **kwargs: Any) -> Any:
        if jacobians is not None:
            jacobians.append(1)
        return original_jacobian(*args, **kwargs)

    if method == "newton":
        dynamics.trim_batch = functools.partial(original_trim, chord_below=0.0)
    trim_module._jacobian = counted
    try:
        yield
    finally:
        dynamics.trim_batch, trim_module._jacobian = original_trim, original_jacobian


def _best(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--draws", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--tail-sizing", action="store_true")
    args = parser.parse_args()

    from vehicle_assets.orchestration.assets.reports import _study_setups
    from vehicle_assets.orchestration.registry import load_recorded_networks
    from vehicle_assets.orchestration.state import _tracking
    from vehicle_assets.uncertainty.studies import (
        TAIL_SIZING_TARGET,
        draw_samples,
        metric_function,
        tail_sizing,
    )

    home = state.open_state()
    with contextlib.redirect_stderr(io.StringIO()):  # MLflow's download progress bars
        models = load_recorded_networks(
            state.load_asset("parametric_dynamic_model", home), _tracking(home)
        )
    torch.set_num_threads(1)
    setups = _study_setups(state.load_asset("baseline_study_setups", home))
    setup = setups["cruise"]
    draws = draw_samples(setup, args.draws, 0)
    metric = metric_function(models, setup)
    metric(draws)  # warm-up: first calls of torch.func and the alpha-dot table
    result: dict[str, Any] = {"benchmark": "report studies' trims, chord against Newton"}
    frames = {}
    for method in METHODS:
        jacobians: list[int] = []
        with trim_method(method, jacobians):
            metric(draws)
            taken = len(jacobians)
            wall, frames[method] = _best(lambda: metric(draws), 5)
        result.setdefault("metric_function", {})[method] = {
            "wall_s": round(wall, 4),
            "jacobians_per_call": taken,
        }
    numbers = {m: f.drop(columns=["reason"]).to_numpy(float) for m, f in frames.items()}
    result["metric_function"]["draws"] = args.draws
    result["metric_function"]["ratio"] = round(
        result["metric_function"]["chord"]["wall_s"]
        / result["metric_function"]["newton"]["wall_s"],
        3,
    )
    result["metric_function"]["largest_difference"] = float(
        np.nanmax(np.abs(numbers["chord"] - numbers["newton"]))
    )
    if args.tail_sizing:
        scale = state.scale_name(home)  # 'custom' (a config's own sample sizes): paper's budgets
        profile = PROFILES.get(scale, PROFILES["paper"])
        runs: dict[str, list[float]] = {m: [] for m in METHODS}
        answers = {}
        for _ in range(args.repeats):
            for method in METHODS:
                with trim_method(method):
                    start = time.perf_counter()
                    answers[method] = {
                        tail: {
                            name: criterion["smallest"]
                            for name, criterion in tail_sizing(
                                models,
                                setup,
                                tail,
                                TAIL_SIZING_TARGET,
                                profile.tail_sizing_samples,
                                profile.tail_sizing_grid,
                            )[0]["criteria"].items()
                        }
                        for tail in ("htail", "vtail")
                    }
                    runs[method].append(round(time.perf_counter() - start, 2))
        result["tail_sizing"] = {
            "scale": scale,
            "budgets_of": profile.name,
            "wall_s": runs,
            "median_ratio": round(float(np.median(runs["chord"]) / np.median(runs["newton"])), 3),
            "answers_agree": answers["chord"] == answers["newton"],
        }
    result |= {
        "torch_threads": torch.get_num_threads(),
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
