"""Imported once by the multiprocess executor's forkserver (the last of
`concurrency.PRELOAD_MODULES`), before it forks a process per step: the run's Dagster instance,
opened and closed again.

A forked step process opens the run's instance before anything else. That imported 491 modules
in each process (alembic, SQLAlchemy's dialects, Dagster's storage, daemon and gRPC packages):
1.2 s of every step's start-up, measured on this 2-core machine. Opening the instance here once
leaves those modules loaded in every fork. Closing it again before any fork leaves no connection
to share: Dagster's SQLite and Postgres storages hold none between calls (NullPool).

An optimisation only: where the instance cannot be opened here (no `$DAGSTER_HOME`, a storage
that does not answer), nothing is opened, and each step opens it and reports any error itself.
"""

import os


def open_and_close_instance() -> bool:
    """Open and close the instance of `$DAGSTER_HOME`, if it has one; whether it did."""
    from dagster import DagsterInstance
    from dagster._core.instance.ref import InstanceRef

    home = os.environ.get("DAGSTER_HOME")
    if not home or not os.path.isfile(os.path.join(home, "dagster.yaml")):
        return False
    try:
        with DagsterInstance.from_ref(InstanceRef.from_dir(home)):
            return True
    except Exception:  # an optimisation: the steps open the instance and report any error
        return False


OPENED = open_and_close_instance()
