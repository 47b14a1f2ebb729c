"""Imported once by the multiprocess executor's forkserver (the last of
`concurrency.PRELOAD_MODULES`), before it forks a process per step: the run's Dagster instance,
opened and closed again.

A forked step process opens the run's instance before anything else. That imported 491 modules
in each process (alembic, SQLAlchemy's dialects, Dagster's storage, daemon and gRPC packages):
1.2 s of every step's start-up, measured on this 2-core machine. Opening the instance here once
leaves those modules loaded in every fork. Closing it again before any fork leaves no connection
to share: Dagster's SQLite and Postgres storages hold none between calls (NullPool).

Then it does once what MLflow does at the start of every step that logs or loads a model
(`warm_mlflow`): it imports MLflow's SQL tracking and registry stores (143 modules that the
Dagster storage did not already load: 0.6 s) and builds MLflow's map from installed packages to
their modules, which every `log_model` reads to check the pinned requirements (a scan of every
installed distribution: 0.7-0.8 s). Both measured on this 2-core machine, in a process that had
imported the other preload modules and opened the instance.

Last, it freezes the garbage collector's view of everything imported (`gc.freeze`, as the
Python documentation advises before forking without exec).

An optimisation only: where the instance cannot be opened here (no `$DAGSTER_HOME`, a storage
that does not answer), nothing is opened, and each step opens it and reports any error itself.
"""

import gc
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


def warm_mlflow() -> bool:
    """Import MLflow's SQL stores and build its package-to-module map; whether it did."""
    try:
        import mlflow.store.model_registry.sqlalchemy_store  # noqa: F401
        import mlflow.store.tracking.sqlalchemy_store  # noqa: F401
        from mlflow.utils import requirements_utils

        requirements_utils._init_packages_to_modules_map()  # filled once, read by every fork
        return bool(requirements_utils._PACKAGES_TO_MODULES)
    except Exception:  # an optimisation: a step builds what it needs itself
        return False


OPENED = open_and_close_instance()
MLFLOW_WARMED = warm_mlflow()
# Everything imported so far moves to the collector's permanent generation, so that a forked
# step's garbage collections skip it: they traversed the whole inherited heap (570,000 objects
# with torch._dynamo preloaded), and in a forked process that also copies every page they touch.
# Measured on smoke rebuilds (117 steps, this 2-core machine): from "Executing step in
# subprocess" to the step's resource initialisation took 0.67 s median with torch._dynamo
# preloaded, 0.15 s with it and this freeze, 0.10 s with neither (without it, each dynamics step
# imports torch._dynamo itself on its first jacrev, 1.2-2.2 s). Objects of this process that
# become garbage in a step are not collected in that step process, which ends with its step.
gc.freeze()
