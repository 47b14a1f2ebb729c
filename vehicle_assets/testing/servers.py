"""Servers that tests and benchmarks start on 127.0.0.1: free ports, waiting for an answer,
the memory of a process tree, and `vehicle-assets ui` in its own process group."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[2]
JOB_RUNS_QUERY = """query ($location: String!, $job: String!) {
  pipelineOrError(params: {repositoryLocationName: $location, repositoryName: "__repository__",
                           pipelineName: $job}) {
    __typename ... on Pipeline { runs { runId status tags { key value } } }
    ... on PythonError { message } } }"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def http_get(url: str, timeout_s: float = 5.0) -> bytes:
    with urllib.request.urlopen(url, timeout=timeout_s) as response:
        return response.read()


def graphql(port: int, query: str, variables: dict | None = None, timeout_s: float = 10.0) -> dict:
    """POST a query to a Dagster webserver's GraphQL endpoint and return its `data`."""
    request = urllib.request.Request(
        f"http://127.0.0.1:{port}/graphql",
        data=json.dumps({"query": query, "variables": variables or {}}).encode(),
        headers={"Content-Type": "application/json"},
    )
    with urllib.request.urlopen(request, timeout=timeout_s) as response:
        return json.loads(response.read())["data"]


def wait_until(answers: Callable[[], bool], timeout_s: float, step_s: float = 0.25) -> float:
    """Seconds until `answers()` is true (connection errors count as not yet); raises
    TimeoutError past `timeout_s`."""
    start = time.monotonic()
    while time.monotonic() - start < timeout_s:
        try:
            if answers():
                return time.monotonic() - start
        except (OSError, KeyError, TypeError, ValueError):
            pass
        time.sleep(step_s)
    raise TimeoutError(f"no answer within {timeout_s} s")


def dagster_answers(port: int) -> bool:
    query = "{ workspaceOrError { ... on Workspace { locationEntries { name } } } }"
    entries = graphql(port, query)["workspaceOrError"]["locationEntries"]
    return bool(entries)


def mlflow_answers(port: int) -> bool:
    body = http_get(f"http://127.0.0.1:{port}/api/2.0/mlflow/experiments/search?max_results=1")
    return "experiments" in json.loads(body)


def tree(pid: int) -> list[psutil.Process]:
    """The process and all its descendants that are alive."""
    try:
        root = psutil.Process(pid)
        return [root, *root.children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def tree_rss_bytes(processes: list[psutil.Process]) -> int:
    total = 0
    for process in processes:
        with contextlib.suppress(psutil.NoSuchProcess):
            total += process.memory_info().rss
    return total


def tree_cpu_s(processes: list[psutil.Process]) -> float:
    """CPU seconds (user + system) the processes have used: a start-up cost that does not
    depend on what else the machine is running, unlike wall time."""
    total = 0.0
    for process in processes:
        try:
            times = process.cpu_times()
            total += times.user + times.system
        except psutil.NoSuchProcess:
            pass
    return total


def start_ui(home: Path, dagster_port: int, mlflow_port: int, scale: str = "smoke"):
    """`vehicle-assets ui` on a state folder, as the leader of its own process group."""
    env = {**os.environ, "VEHICLE_ASSETS_HOME": str(home), "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "vehicle_assets.cli", "ui", "--scale", scale]
    command += ["--dagster-port", str(dagster_port), "--mlflow-port", str(mlflow_port)]
    return subprocess.Popen(
        command,
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def kill_tree(processes: list[psutil.Process]) -> None:
    """SIGKILL whatever of a recorded process tree is still alive (a failed test's cleanup)."""
    for process in processes:
        with contextlib.suppress(psutil.NoSuchProcess):
            process.send_signal(signal.SIGKILL)
