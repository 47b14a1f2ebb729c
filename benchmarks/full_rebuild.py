"""The README's main command, timed: a rebuild at a scale into a state folder. Prints JSON.

    python benchmarks/full_rebuild.py [--scale paper] [--home <state folder>] [--job full_rebuild]
    python benchmarks/full_rebuild.py --home <a finished rebuild's state folder> --analyse-only

Runs `vehicle-assets rebuild --job <job> --scale <scale>` with `VEHICLE_ASSETS_HOME=<home>`
(default: a fresh folder under the system's temporary folder) and reports:
- `wall_time_s`: the command's wall time (process start to exit, imports included);
- `run`: the Dagster run's id, status and its own start-to-end time;
- `steps`: per step (an asset or an asset check) its duration from the run's event log
  (STEP_START to STEP_SUCCESS or STEP_FAILURE), its status and its asset group, slowest first;
- `stages`: per asset group the summed step time, the number of steps, and the elapsed time from
  its first step's start to its last step's end (steps of a group overlap under the multiprocess
  executor, so the summed time may exceed the elapsed one);
- `peak_rss_mb`: the largest summed resident memory of the command's process tree, sampled every
  0.5 s;
- `store_mb`: the state folder's size on disk, in all and per part (dagster, mlflow.db,
  mlartifacts, data).

With `--analyse-only` nothing runs: the newest run of `--job` in `--home` is read (a rebuild
made before, by this script or by hand), and the command's wall time and peak memory are null.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20


def _tree_rss_mb(root: int) -> float:
    """The summed resident memory of process `root` and its descendants (Linux /proc)."""
    parents, rss = {}, {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError, PermissionError, IndexError):
            continue
        parents[int(entry.name)] = int(fields[1])
        rss[int(entry.name)] = int(fields[21]) * PAGE_MB
    tree, frontier = {root}, [root]
    while frontier:
        parent = frontier.pop()
        children = [pid for pid, ppid in parents.items() if ppid == parent and pid not in tree]
        tree.update(children)
        frontier.extend(children)
    return sum(rss.get(pid, 0.0) for pid in tree)


def _rebuild(home: Path, job: str, scale: str) -> tuple[float, float, int]:
    """(wall time s, peak tree RSS MB, exit status) of the README's main command."""
    env = {**os.environ, "VEHICLE_ASSETS_HOME": str(home)}
    command = [sys.executable, "-m", "vehicle_assets.cli", "rebuild", "--job", job]
    start = time.perf_counter()
    with open(home.parent / f"{home.name}_rebuild.log", "w") as log:
        process = subprocess.Popen(
            [*command, "--scale", scale], env=env, stdout=log, stderr=subprocess.STDOUT
        )
        peak = [0.0]

        def sample() -> None:
            while process.poll() is None:
                peak[0] = max(peak[0], _tree_rss_mb(process.pid))
                time.sleep(0.5)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        status = process.wait()
        sampler.join()
    return time.perf_counter() - start, peak[0], status


def _groups() -> dict[str, str]:
    """{asset name: its group} from the code location."""
    from vehicle_assets.definitions import defs

    graph = defs.resolve_asset_graph()
    return {key.to_user_string(): graph.get(key).group_name for key in graph.get_all_asset_keys()}


def _step_group(step: str, groups: dict[str, str]) -> str:
    """A step's asset group: its asset's, or for an asset check (`<asset>_<check>`) its asset's."""
    if step in groups:
        return groups[step]
    owners = [name for name in groups if step.startswith(f"{name}_")]
    return f"{groups[max(owners, key=len)]} (checks)" if owners else "other"


def _event_log(home: Path, job: str) -> dict:
    """The newest run of `job`: its record and per-step times from STEP_START/SUCCESS/FAILURE."""
    from dagster import DagsterEventType, DagsterInstance, RunsFilter

    kinds = {DagsterEventType.STEP_START, DagsterEventType.STEP_SUCCESS}
    kinds.add(DagsterEventType.STEP_FAILURE)
    with DagsterInstance.from_config(str(home / "dagster")) as instance:
        (run,) = instance.get_runs(RunsFilter(job_name=job), limit=1)
        record = instance.get_run_record_by_id(run.run_id)
        events = instance.get_records_for_run(run.run_id, of_type=kinds).records
    started, steps = {}, {}
    for event in events:
        entry = event.event_log_entry
        kind = entry.dagster_event_type
        if kind == DagsterEventType.STEP_START:
            started[entry.step_key] = entry.timestamp
        elif entry.step_key in started:
            steps[entry.step_key] = {
                "start": started[entry.step_key],
                "end": entry.timestamp,
                "status": "success" if kind == DagsterEventType.STEP_SUCCESS else "failure",
            }
    for key in set(started) - set(steps):
        steps[key] = {"start": started[key], "end": None, "status": "unfinished"}
    return {
        "run": {
            "run_id": run.run_id,
            "status": run.status.value,
            "run_time_s": round(record.end_time - record.start_time, 2)
            if record.end_time and record.start_time
            else None,
        },
        "steps": steps,
    }


def _folder_mb(path: Path) -> float:
    if path.is_file():
        return path.stat().st_size / 2**20
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", default="paper")
    parser.add_argument("--job", default="full_rebuild")
    parser.add_argument("--home", type=Path, default=None, help="the state folder (fresh default)")
    parser.add_argument("--analyse-only", action="store_true", help="read --home's newest run")
    args = parser.parse_args()
    if args.analyse_only and args.home is None:
        parser.error("--analyse-only reads the newest run of a state folder: give --home")
    home = (args.home or Path(tempfile.mkdtemp(prefix="vehicle_assets_rebuild_"))).resolve()
    home.mkdir(parents=True, exist_ok=True)
    if args.analyse_only:
        wall_time_s, peak_rss_mb, status = None, None, None
    else:
        wall_time_s, peak_rss_mb, status = _rebuild(home, args.job, args.scale)
    log = _event_log(home, args.job)
    groups = _groups()
    steps = []
    for key, step in log["steps"].items():
        duration = step["end"] - step["start"] if step["end"] is not None else None
        steps.append(
            {
                "step": key,
                "group": _step_group(key, groups),
                "status": step["status"],
                "duration_s": round(duration, 2) if duration is not None else None,
                "start_offset_s": round(
                    step["start"] - min(s["start"] for s in log["steps"].values()), 2
                ),
            }
        )
    steps.sort(key=lambda s: -(s["duration_s"] or 0.0))
    stages: dict[str, dict] = defaultdict(lambda: {"steps": 0, "step_time_s": 0.0})
    spans: dict[str, list[float]] = defaultdict(list)
    for key, step in log["steps"].items():
        group = _step_group(key, groups)
        stages[group]["steps"] += 1
        if step["end"] is not None:
            stages[group]["step_time_s"] += step["end"] - step["start"]
            spans[group] += [step["start"], step["end"]]
    for group, stage in stages.items():
        stage["step_time_s"] = round(stage["step_time_s"], 2)
        stage["elapsed_s"] = (
            round(max(spans[group]) - min(spans[group]), 2) if spans[group] else None
        )
    parts = {name: home / name for name in ("dagster", "mlflow.db", "mlartifacts", "data")}
    print(
        json.dumps(
            {
                "benchmark": "full_rebuild",
                "command": None
                if args.analyse_only
                else f"VEHICLE_ASSETS_HOME={home} vehicle-assets rebuild --job {args.job} "
                f"--scale {args.scale}",
                "exit_status": status,
                "wall_time_s": round(wall_time_s, 2) if wall_time_s is not None else None,
                **log["run"],
                "peak_rss_mb": round(peak_rss_mb, 1) if peak_rss_mb is not None else None,
                "store_mb": {
                    "total": round(_folder_mb(home), 1),
                    **{n: round(_folder_mb(p), 1) for n, p in parts.items() if p.exists()},
                },
                "stages": dict(sorted(stages.items(), key=lambda kv: -kv[1]["step_time_s"])),
                "steps": steps,
                "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
                "max_concurrent_steps": os.environ.get("VEHICLE_ASSETS_MAX_CONCURRENT", "2"),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
