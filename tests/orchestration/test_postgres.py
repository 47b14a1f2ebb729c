"""A Postgres-backed Dagster instance (dagster-postgres): a throwaway PostgreSQL server (initdb
in a temporary folder, pg_ctl on a free port of 127.0.0.1) holds the runs, events and schedules
of a `vehicle-assets rebuild` of one cheap asset."""

import os
import pwd
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from vehicle_assets.testing import servers

ROOT = Path(__file__).resolve().parents[2]
BIN = Path("/usr/local/bin")
pytestmark = pytest.mark.skipif(
    not ((BIN / "initdb").exists() and (BIN / "pg_ctl").exists()),
    reason="PostgreSQL's initdb and pg_ctl are not in /usr/local/bin (Debian's postgresql)",
)


def _as_owner(command: list[str], owner: str | None) -> list[str]:
    """PostgreSQL refuses to run as root: run as its own system user there."""
    return ["runuser", "-u", owner, "--", *command] if owner else command


@pytest.fixture(scope="module")
def postgres():
    owner = None
    if os.geteuid() == 0:
        try:
            owner = pwd.getpwnam("postgres").pw_name
        except KeyError:
            pytest.skip("running as root and there is no 'postgres' user to run PostgreSQL as")
    folder = Path(tempfile.mkdtemp(prefix="vehicle_assets_pg_"))
    data = folder / "data"
    data.mkdir()
    if owner:
        user = pwd.getpwnam(owner)
        for path in (folder, data):
            os.chown(path, user.pw_uid, user.pw_gid)
    port = servers.free_port()
    run = {"check": True, "capture_output": True, "text": True, "timeout": 120}
    subprocess.run(
        _as_owner([str(BIN / "initdb"), "-D", str(data), "-U", "dagster", "-A", "trust"], owner),
        **run,
    )
    options = f"-p {port} -k {folder} -c listen_addresses=127.0.0.1"
    start = [str(BIN / "pg_ctl"), "-D", str(data), "-o", options, "-l", str(folder / "log")]
    subprocess.run(_as_owner([*start, "-w", "-t", "60", "start"], owner), **run)
    try:
        yield {"port": port}
    finally:
        stop = [str(BIN / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop"]
        subprocess.run(_as_owner(stop, owner), capture_output=True, timeout=60)
        shutil.rmtree(folder, ignore_errors=True)


def test_a_rebuild_stores_its_run_in_postgres(postgres, tmp_path):
    from dagster import AssetKey, DagsterInstance

    home = tmp_path / "state"
    (home / "dagster").mkdir(parents=True)
    (home / "dagster" / "dagster.yaml").write_text(
        "telemetry:\n  enabled: false\nstorage:\n  postgres:\n    postgres_db:\n"
        "      username: dagster\n      password: ''\n      hostname: 127.0.0.1\n"
        f"      db_name: postgres\n      port: {postgres['port']}\n"
        # SQLAlchemy 2.1 defaults to psycopg 3; dagster-postgres brings psycopg2
        "      scheme: postgresql+psycopg2\n"
    )
    env = {**os.environ, "VEHICLE_ASSETS_HOME": str(home), "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "vehicle_assets.cli", "rebuild", "--scale", "smoke"]
    done = subprocess.run(
        [*command, "--select", "sizing_cases"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    with DagsterInstance.from_config(str(home / "dagster")) as instance:
        assert type(instance.run_storage).__name__ == "PostgresRunStorage"
        (run,) = instance.get_runs()
        assert run.is_success and run.remote_job_origin is not None
        event = instance.get_latest_materialization_event(AssetKey("sizing_cases"))
        assert event.run_id == run.run_id
        assert event.asset_materialization.metadata["scale_profile"].value == "smoke"
    # nothing of the instance's storage went to the state folder's disk
    assert not (home / "dagster" / "storage" / "runs.db").exists()
    assert not (home / "dagster" / "history").exists()
