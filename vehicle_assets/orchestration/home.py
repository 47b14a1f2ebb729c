"""Where all state lives: `$VEHICLE_ASSETS_HOME` (default `.vehicle_assets/` in the working dir).

The folder is self-contained and relocatable: the MLflow store records artifact locations as
absolute URIs, so a state that was copied or moved has them rewritten to its new place the first
time it is opened there (`relocate_state`), before any artifact is read or written.
"""

from __future__ import annotations

import fcntl
import os
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

HOME_ENV = "VEHICLE_ASSETS_HOME"
LOCATION_FILE = "state_location"


def state_home() -> Path:
    """The folder that holds the Dagster home, the MLflow store, its artifacts and asset values."""
    return Path(os.environ.get(HOME_ENV, ".vehicle_assets")).resolve()


def dagster_home() -> Path:
    return state_home() / "dagster"


def data_dir() -> Path:
    return state_home() / "data"


def mlflow_database() -> Path:
    return state_home() / "mlflow.db"


def mlflow_tracking_uri() -> str:
    """The embedded MLflow tracking and registry store (SQLite; MLflow 3 refuses a file store)."""
    return f"sqlite:///{mlflow_database()}"


def mlflow_artifact_dir() -> Path:
    return state_home() / "mlartifacts"


DAGSTER_CONFIG = "telemetry:\n  enabled: false\nrun_queue:\n  max_concurrent_runs: 1\n"


def prepare_dagster_home(home: Path | None = None) -> Path:
    """Create the persistent Dagster home (the multiprocess executor needs one), with its SQLite
    storage, and return it. The storage is created once, under a file lock: two processes that
    open a new home at the same moment would otherwise both create its tables ("table ...
    already exists")."""
    home = (home or dagster_home()).resolve()
    home.mkdir(parents=True, exist_ok=True)
    with exclusive(home / ".prepare.lock"):
        config = home / "dagster.yaml"
        if not config.exists():
            config.write_text(DAGSTER_CONFIG)
        ready = home / ".storage_ready"
        if not ready.exists():
            from dagster import DagsterInstance

            with DagsterInstance.from_config(str(home)):
                pass  # opening the instance creates its run, event-log and schedule tables
            ready.write_text("")
    return home


@contextmanager
def exclusive(lock_path: Path) -> Iterator[None]:
    """Hold an exclusive file lock (parallel steps opening one SQLite store at once)."""
    with open(lock_path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _recorded_home(database: Path, home: Path) -> Path | None:
    """Where the state lived when it was last opened: its location file, else (a state written
    before the file existed) the folder above the experiments' `mlartifacts` location."""
    marker = home / LOCATION_FILE
    if marker.exists():
        return Path(marker.read_text().strip())
    with sqlite3.connect(database) as connection:
        try:
            rows = connection.execute("SELECT artifact_location FROM experiments").fetchall()
        except sqlite3.OperationalError:  # a store MLflow has not created its tables in yet
            return None
    for (location,) in rows:
        path = Path((location or "").removeprefix("file://"))
        if path.name == "mlartifacts":
            return path.parent
    return None


def _text_columns(connection: sqlite3.Connection) -> Iterator[tuple[str, str]]:
    tables = connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'").fetchall()
    for (table,) in tables:
        for column in connection.execute(f'PRAGMA table_info("{table}")').fetchall():
            declared = (column[2] or "").upper()
            if "CHAR" in declared or "TEXT" in declared or "CLOB" in declared:
                yield table, column[1]


def rewrite_prefix(database: Path, old: str, new: str) -> int:
    """Replace the path prefix `old` by `new` in every text value of the SQLite store that is
    `old` or lies under it (artifact locations, run artifact URIs, model version sources, ...);
    returns how many values changed."""
    changed = 0
    with sqlite3.connect(database) as connection:
        for table, column in list(_text_columns(connection)):
            cursor = connection.execute(
                f'UPDATE "{table}" SET "{column}" = ? || substr("{column}", ?) '
                f'WHERE "{column}" = ? OR substr("{column}", 1, ?) = ?',
                (new, len(old) + 1, old, len(old) + 1, old + "/"),
            )
            changed += cursor.rowcount
    return changed


def relocate_state(home: Path | None = None) -> Path | None:
    """Point a copied or moved state's MLflow store at its own folder; return the old folder
    when the store was rewritten (None when it already lives here or holds nothing yet)."""
    home = (home or state_home()).resolve()
    database = home / "mlflow.db"
    marker = home / LOCATION_FILE
    if not database.exists():
        return None
    with exclusive(database.with_name(database.name + ".lock")):
        old = _recorded_home(database, home)
        if old is not None and old != home:
            for old_prefix, new_prefix in (
                ((old / "mlartifacts").as_uri(), (home / "mlartifacts").as_uri()),
                (str(old / "mlartifacts"), str(home / "mlartifacts")),
            ):
                rewrite_prefix(database, old_prefix, new_prefix)
        if old != home or not marker.exists():
            marker.write_text(f"{home}\n")
    return old if old is not None and old != home else None
