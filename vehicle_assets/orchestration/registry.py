"""Registered networks: register a trained model as `vehicle_assets.<output>`, resolve the
`champion` alias to a version, and load a version (and the ensemble trained beside it).

Downloads go to temporary folders that are removed once the weights are read into memory. A
version that cannot be loaded (missing artifact, corrupt or tampered files) raises
`ModelIntegrityError` naming the registered model and version as well as the file.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vehicle_assets.orchestration.concurrency import share_cores
from vehicle_assets.orchestration.resources import MLflowTracking, retry_locked

if TYPE_CHECKING:
    from vehicle_assets.metamodels.model import Model

CHAMPION = "champion"
MODEL_ARTIFACT_PATH = "model"
ENSEMBLE_ARTIFACT_PATH = "ensemble"


def registered_name(output: str) -> str:
    return f"vehicle_assets.{output}"


def register_champion(tracking: MLflowTracking, output: str, run_id: str) -> str:
    """Register the model artifacts of `run_id` as a new version and point `champion` at it."""
    client = tracking.client()
    name = registered_name(output)
    if retry_locked(lambda: client.search_registered_models(f"name = '{name}'")) == []:
        try:
            retry_locked(lambda: client.create_registered_model(name))
        except Exception as error:
            if "already exists" not in str(error).lower():
                raise
    artifact_uri = retry_locked(lambda: client.get_run(run_id)).info.artifact_uri
    source = f"{artifact_uri}/{MODEL_ARTIFACT_PATH}"
    version = retry_locked(
        lambda: client.create_model_version(
            name, source=source, run_id=run_id, tags={"output": output}
        )
    )
    retry_locked(lambda: client.set_registered_model_alias(name, CHAMPION, version.version))
    return str(version.version)


def champion_version(tracking: MLflowTracking, output: str, alias: str = CHAMPION) -> str:
    """The version of `output` that `alias` points at now."""
    client = tracking.client()
    found = retry_locked(lambda: client.get_model_version_by_alias(registered_name(output), alias))
    return str(found.version)


@contextmanager
def naming_version(output: str, version: str) -> Iterator[None]:
    """Re-raise a ModelIntegrityError from the block with "<registered name> version <v>: " in
    front of its message (the original chained), so the failing registered version is named."""
    from vehicle_assets.metamodels.model import ModelIntegrityError

    try:
        yield
    except ModelIntegrityError as error:
        raise ModelIntegrityError(
            f"{registered_name(output)} version {version}: {error}"
        ) from error


def _downloaded(what: str, download: Callable[[], str]) -> Path:
    """The local path `download` returns; any failure (a missing artifact above all) becomes a
    ModelIntegrityError saying `what` could not be downloaded, MLflow's error chained."""
    from vehicle_assets.metamodels.model import ModelIntegrityError

    try:
        return Path(download())
    except Exception as error:
        raise ModelIntegrityError(f"{what} could not be downloaded from MLflow: {error}") from error


@contextmanager
def _version_artifact(
    output: str,
    version: str,
    tracking: MLflowTracking | None,
    prefix: str,
    locate: Callable[[Any], tuple[str, dict[str, str]]],
) -> Iterator[Path]:
    """The local copy of an artifact of registered version `version` of `output`, in a temporary
    folder removed when the block ends. `locate(model_version)` says what the artifact is (for
    messages) and where (download_artifacts' arguments); every failure in the block names the
    registered version."""
    from mlflow.artifacts import download_artifacts

    tracking = tracking or MLflowTracking()
    client = tracking.client()
    found = retry_locked(lambda: client.get_model_version(registered_name(output), str(version)))
    what, where = locate(found)
    with (
        naming_version(output, str(version)),
        tempfile.TemporaryDirectory(prefix=f"vehicle_assets_{output}_{prefix}") as folder,
    ):
        yield _downloaded(
            what,
            lambda: download_artifacts(
                **where, dst_path=folder, tracking_uri=tracking.resolved_tracking_uri()
            ),
        )


def load_version(output: str, version: str, tracking: MLflowTracking | None = None) -> Model:
    """Registered version `version` of `output`, from its weights and JSON (no unpickling)."""
    from vehicle_assets.metamodels.model import Model  # torch: 2.5 s, paid only when loading

    def model_artifact(found: Any) -> tuple[str, dict[str, str]]:
        return f"its model artifact {found.source}", {"artifact_uri": found.source}

    with _version_artifact(output, version, tracking, "", model_artifact) as local:
        return Model.load_directory(local)


def load_versions(
    versions: Mapping[str, str], tracking: MLflowTracking | None = None
) -> dict[str, Model]:
    """The given registered version of each output: {output: Model}."""
    return {output: load_version(output, v, tracking) for output, v in versions.items()}


def load_recorded_networks(
    model_record: Mapping[str, Any], tracking: MLflowTracking
) -> dict[str, Model]:
    """The networks at the versions `parametric_dynamic_model` recorded (its value's
    `champion_versions`), for a step that flies them: its torch gets this step's cores."""
    share_cores()
    return load_versions(model_record["champion_versions"], tracking)


def load_champion(
    output: str, alias: str = CHAMPION, tracking: MLflowTracking | None = None
) -> Model:
    """The registered model of `output` under `alias` (resolved now), as a Model."""
    tracking = tracking or MLflowTracking()
    return load_version(output, champion_version(tracking, output, alias), tracking)


def load_ensemble(output: str, version: str, tracking: MLflowTracking | None = None) -> list[Model]:
    """The retrained networks (the paper's 10 retrains) kept beside registered version `version`
    of `output`, in the run that version came from, in order."""
    from vehicle_assets.metamodels.model import Model  # torch: 2.5 s, paid only when loading

    def ensemble_artifact(found: Any) -> tuple[str, dict[str, str]]:
        what = f"its ensemble artifact {ENSEMBLE_ARTIFACT_PATH!r} of run {found.run_id}"
        return what, {"run_id": found.run_id, "artifact_path": ENSEMBLE_ARTIFACT_PATH}

    with _version_artifact(output, version, tracking, "ensemble_", ensemble_artifact) as local:
        members = sorted(m for m in local.iterdir() if m.is_dir())
        return [Model.load_directory(member) for member in members]
