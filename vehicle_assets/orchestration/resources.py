"""The run's resources: MLflow tracking and registry (a small ConfigurableResource over `mlflow`)
and the scale profile the run uses."""

import fcntl
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from dagster import ConfigurableResource

from vehicle_assets.orchestration.home import mlflow_artifact_dir, mlflow_tracking_uri
from vehicle_assets.orchestration.scale import ScaleProfile, profile

if TYPE_CHECKING:
    from mlflow import MlflowClient

T = TypeVar("T")
EXPERIMENT_NAME = "vehicle_assets"


def retry_locked(action: Callable[[], T], attempts: int = 8, first_wait_s: float = 0.25) -> T:
    """Run an MLflow call, retrying while SQLite reports 'database is locked' (parallel writers)."""
    wait = first_wait_s
    for attempt in range(attempts):
        try:
            return action()
        except Exception as error:
            if "locked" not in str(error).lower() or attempt == attempts - 1:
                raise
            time.sleep(wait)
            wait *= 2
    raise AssertionError("unreachable")


def report_run(mlflow: "MLflowTracking", name: str, kind: str) -> tuple["MlflowClient", str]:
    """A new MLflow run of a report asset in the experiment, tagged with its kind: (client, id)."""
    client = mlflow.client()
    run = retry_locked(
        lambda: client.create_run(mlflow.experiment_id(), run_name=name, tags={"kind": kind})
    )
    return client, run.info.run_id


@contextmanager
def _exclusive(lock_path: Path) -> Iterator[None]:
    """Hold an exclusive file lock: the first connection to a new SQLite store migrates it, and
    parallel steps migrating at once collide ('table ... already exists')."""
    with open(lock_path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


class MLflowTracking(ConfigurableResource):
    """Where networks are tracked and registered.

    Empty fields mean the embedded defaults under `$VEHICLE_ASSETS_HOME`: a SQLite tracking and
    registry store and a local artifact folder. A team points `tracking_uri` at an MLflow server.
    """

    tracking_uri: str = ""
    experiment_name: str = EXPERIMENT_NAME
    artifact_location: str = ""

    def resolved_tracking_uri(self) -> str:
        return self.tracking_uri or mlflow_tracking_uri()

    def client(self) -> "MlflowClient":
        from mlflow import MlflowClient

        uri = self.resolved_tracking_uri()
        if not uri.startswith("sqlite:///"):
            return MlflowClient(tracking_uri=uri, registry_uri=uri)
        database = Path(uri.removeprefix("sqlite:///"))
        database.parent.mkdir(parents=True, exist_ok=True)
        with _exclusive(database.with_name(database.name + ".lock")):
            client = MlflowClient(tracking_uri=uri, registry_uri=uri)
            retry_locked(lambda: client.search_experiments(max_results=1))
            retry_locked(lambda: client.search_registered_models(max_results=1))
        return client

    def experiment_id(self) -> str:
        """The experiment's id, created on first use with its artifact folder."""
        client = self.client()
        found = retry_locked(lambda: client.get_experiment_by_name(self.experiment_name))
        if found is not None:
            return found.experiment_id
        location = self.artifact_location or mlflow_artifact_dir().as_uri()
        try:
            return retry_locked(
                lambda: client.create_experiment(self.experiment_name, artifact_location=location)
            )
        except Exception as error:
            if "already exists" not in str(error).lower():
                raise
            return retry_locked(
                lambda: client.get_experiment_by_name(self.experiment_name)
            ).experiment_id

    def run_link(self, run_id: str) -> str:
        """A link to the run in the MLflow UI (for a local store: the `mlflow ui` default port)."""
        uri = self.resolved_tracking_uri()
        base = uri if uri.startswith("http") else "http://127.0.0.1:5000"
        return f"{base.rstrip('/')}/#/experiments/{self.experiment_id()}/runs/{run_id}"


class ScaleResource(ConfigurableResource):
    """Which scale profile a run uses (`paper` by default, `smoke` for tests): what every asset
    and asset check of the run reads its sample counts, budgets and floors from."""

    profile_name: str = "paper"

    def profile(self) -> ScaleProfile:
        return profile(self.profile_name)
