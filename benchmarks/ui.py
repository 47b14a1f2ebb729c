"""Start-up time, memory and stop time of `vehicle-assets ui` on a state folder; prints JSON.

    PYTHONPATH=. python benchmarks/ui.py [--home STATE] [--repeats 1]

Starts `vehicle-assets ui` in its own process group on free ports of 127.0.0.1 and records:
seconds until the MLflow UI answers an experiments search and until the Dagster UI's GraphQL
lists the code location; the CPU seconds the MLflow tree used until it answered (what the
start-up costs on an idle core, whatever else runs); the resident memory (RSS) of each server's
whole process tree (the
MLflow server and its workers; `dagster dev` with its webserver, daemon and code server) once
both answer; the process count; and, after SIGTERM, seconds until every process of the tree is
gone. `--home` defaults to `$VEHICLE_ASSETS_HOME` (a finished rebuild's state is the realistic
case; an empty folder measures the servers alone). Wall-clock on a shared machine: the 1-minute
load average is recorded beside each run.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import time
from pathlib import Path

from vehicle_assets.testing import servers


def measure(home: Path) -> dict:
    dagster_port, mlflow_port = servers.free_port(), servers.free_port()
    load_before = os.getloadavg()[0]
    ui = servers.start_ui(home, dagster_port, mlflow_port)
    recorded = servers.tree(ui.pid)
    try:
        mlflow_s = servers.wait_until(lambda: servers.mlflow_answers(mlflow_port), 120)
        mlflow_cpu_s = servers.tree_cpu_s(
            [p for p in servers.tree(ui.pid)[1:] if "mlflow" in " ".join(p.cmdline())]
        )
        dagster_s = servers.wait_until(
            lambda: servers.dagster_answers(dagster_port), 300, step_s=0.5
        )
        time.sleep(2.0)  # let the daemon and the code server finish starting
        recorded = servers.tree(ui.pid)
        mlflow_tree = [p for p in recorded[1:] if "mlflow" in " ".join(p.cmdline())]
        dagster_tree = [p for p in recorded[1:] if p not in mlflow_tree]
        result = {
            "mlflow_answers_s": round(mlflow_s, 2),
            "mlflow_cpu_s_until_it_answers": round(mlflow_cpu_s, 2),
            "dagster_answers_s": round(dagster_s, 2),
            "mlflow_rss_mb": round(servers.tree_rss_bytes(mlflow_tree) / 2**20, 1),
            "mlflow_processes": len(mlflow_tree),
            "dagster_rss_mb": round(servers.tree_rss_bytes(dagster_tree) / 2**20, 1),
            "dagster_processes": len(dagster_tree),
            "total_rss_mb": round(servers.tree_rss_bytes(recorded) / 2**20, 1),
        }
        ui.send_signal(signal.SIGTERM)
        stopping = time.monotonic()
        while any(p.is_running() and p.status() != "zombie" for p in recorded):
            if time.monotonic() - stopping > 60:
                break
            time.sleep(0.05)
        ui.wait(timeout=10)
        result["stop_s"] = round(time.monotonic() - stopping, 2)
        result["left_behind"] = sum(p.is_running() and p.status() != "zombie" for p in recorded)
        result["load_average_1min"] = round(load_before, 2)
        return result
    finally:
        servers.kill_tree(recorded)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--home", default=os.environ.get("VEHICLE_ASSETS_HOME", ".vehicle_assets"))
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    home = Path(args.home).resolve()
    runs = [measure(home) for _ in range(args.repeats)]
    print(json.dumps({"home": str(home), "runs": runs}, indent=1))


if __name__ == "__main__":
    main()
