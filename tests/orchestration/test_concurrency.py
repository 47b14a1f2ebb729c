"""Two runs training one output at once: both succeed, no "database is locked" reaches them, no
registry version is duplicated, and the asset's record names the version `champion` points at.

The two runs are two processes materialising `network_fuel_weight` (the cheapest smoke network)
on one new state folder (one Dagster home, which both create at once, and one MLflow SQLite
store), from the training set and response surface of the session's smoke rebuild copied into it.

A second CLI rebuild on a state folder while one runs is refused with a clear message.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import pytest
from dagster import DagsterInstance, DagsterRunStatus

from tests.orchestration.smoke_state import REPOSITORY, smoke_environment
from vehicle_assets.orchestration import concurrency

OUTPUT = "fuel_weight"
MATERIALISE = """
import sys
from dagster import AssetKey, DagsterInstance, materialize
from vehicle_assets.definitions import defs
from vehicle_assets.orchestration.home import prepare_dagster_home
prepare_dagster_home()  # as the CLI does: both processes open a new home at the same moment
with DagsterInstance.get() as instance:
    result = materialize(
        list(defs.assets), selection=[AssetKey(sys.argv[1])], resources=defs.resources,
        instance=instance, raise_on_error=False,
    )
sys.exit(0 if result.success else 1)
"""


@pytest.fixture(scope="module")
def two_at_once(smoke_rebuild, smoke_home, tmp_path_factory):
    """(state folder, the two processes' outputs) after both trainings ran at the same moment."""
    home = tmp_path_factory.mktemp("two_at_once")  # no Dagster home yet: both create it
    (home / "data").mkdir()
    for name in (f"training_set_{OUTPUT}.parquet", f"response_surface_{OUTPUT}.json"):
        shutil.copy(smoke_home / "data" / name, home / "data" / name)
    processes = [
        subprocess.Popen(
            [sys.executable, "-c", MATERIALISE, f"network_{OUTPUT}"],
            env=smoke_environment(home),
            cwd=REPOSITORY,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        for _ in range(2)
    ]
    outputs = [process.communicate(timeout=400)[0] for process in processes]
    for process, output in zip(processes, outputs, strict=True):
        assert process.returncode == 0, output[-4000:]
    return home, outputs


def test_both_runs_succeed_without_a_locked_database(two_at_once):
    home, outputs = two_at_once
    assert not any("database is locked" in output for output in outputs)
    with DagsterInstance.from_config(str(home / "dagster")) as instance:
        assert [run.status for run in instance.get_runs()] == [DagsterRunStatus.SUCCESS] * 2


def test_the_record_names_the_champion_and_no_version_is_duplicated(two_at_once):
    from mlflow import MlflowClient

    home, _ = two_at_once
    uri = f"sqlite:///{home / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri, registry_uri=uri)
    name = f"vehicle_assets.{OUTPUT}"
    versions = client.search_model_versions(f"name = '{name}'")
    assert sorted(int(v.version) for v in versions) == [1, 2]
    assert len({v.run_id for v in versions}) == 2
    champion = client.get_model_version_by_alias(name, "champion")
    record = json.loads((home / "data" / f"network_{OUTPUT}.json").read_text())
    assert record["model_version"] == str(champion.version) == "2"
    assert record["run_id"] == champion.run_id
    experiment = client.get_experiment_by_name("vehicle_assets")
    runs = client.search_runs([experiment.experiment_id], "tags.kind = 'nh_search'")
    assert sorted(run.info.status for run in runs) == ["FINISHED", "FINISHED"]
    assert client.search_runs([experiment.experiment_id], "attributes.status = 'RUNNING'") == []


HOLD_AND_REPORT = """
import sys, time
from vehicle_assets.orchestration.concurrency import acquire_record_lock, release_record_lock
print("waiting", flush=True)
acquire_record_lock(sys.argv[1])
print(time.time(), flush=True)
release_record_lock(sys.argv[1])
"""


def test_a_record_lock_held_by_one_process_makes_another_wait(tmp_path, monkeypatch):
    monkeypatch.setenv("VEHICLE_ASSETS_HOME", str(tmp_path))
    concurrency.acquire_record_lock("network_CL")
    waiting = subprocess.Popen(
        [sys.executable, "-c", HOLD_AND_REPORT, "network_CL"],
        env={**os.environ, "PYTHONPATH": str(REPOSITORY)},
        stdout=subprocess.PIPE,
        text=True,
    )
    assert waiting.stdout.readline().strip() == "waiting"
    time.sleep(1.0)  # the other process is blocked in acquire_record_lock
    released = time.time()
    concurrency.release_record_lock("network_CL")
    acquired = float(waiting.communicate(timeout=60)[0])
    assert waiting.returncode == 0 and acquired >= released
    assert concurrency.record_lock_path("network_CL").parent == tmp_path / "locks"


def test_a_second_rebuild_on_a_busy_state_folder_is_refused_by_name(tmp_path, monkeypatch):
    monkeypatch.setenv("VEHICLE_ASSETS_HOME", str(tmp_path))
    with concurrency.rebuild_lock():
        refused = subprocess.run(
            [sys.executable, "-m", "vehicle_assets.cli", "rebuild", "--scale", "smoke"],
            env=smoke_environment(tmp_path),
            cwd=REPOSITORY,
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert refused.returncode == 3, refused.stderr
    assert f"another rebuild is running on the state folder {tmp_path}" in refused.stderr
    assert f"process {os.getpid()}" in refused.stderr
    # refused before anything started: no Dagster run, no MLflow store
    assert not (tmp_path / "dagster" / "history").exists()
    assert not (tmp_path / "mlflow.db").exists()


HOLD_REBUILD_LOCK = """
import time
from vehicle_assets.orchestration.concurrency import rebuild_lock
with rebuild_lock():
    print("holding", flush=True)
    time.sleep(600)
"""


def test_a_killed_rebuild_does_not_block_the_next(tmp_path, monkeypatch):
    monkeypatch.setenv("VEHICLE_ASSETS_HOME", str(tmp_path))
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_REBUILD_LOCK],
        env=smoke_environment(tmp_path),
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    assert holder.stdout.readline().strip() == "holding"
    with (
        pytest.raises(concurrency.StateBusyError, match=f"process {holder.pid}"),
        concurrency.rebuild_lock(),
    ):
        pass
    os.killpg(holder.pid, 9)
    holder.wait(timeout=30)
    with concurrency.rebuild_lock():
        assert f"process {os.getpid()}" in concurrency.rebuild_lock_path().read_text()
