"""`vehicle-assets`: run the main job, open the UIs, and show where the state lives."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Sequence

from vehicle_assets.orchestration.home import (
    HOME_ENV,
    mlflow_artifact_dir,
    mlflow_tracking_uri,
    prepare_dagster_home,
    state_home,
)
from vehicle_assets.orchestration.scale import PROFILES, SCALE_ENV

JOBS = ("full_rebuild", "retrain_networks", "reports_only")
RESUME_LATEST = "latest"


def _environment(scale: str) -> dict[str, str]:
    env = dict(os.environ)
    env[HOME_ENV] = str(state_home())
    env["DAGSTER_HOME"] = str(prepare_dagster_home())
    env[SCALE_ENV] = scale
    return env


def _recover() -> None:
    """The start-up clean-up: runs left behind by a killed rebuild are marked ended (recovery)."""
    from dagster import DagsterInstance

    from vehicle_assets.orchestration.recovery import recover

    with DagsterInstance.from_config(str(prepare_dagster_home())) as instance:
        for line in recover(instance).lines():
            print(line, flush=True)


def resume(job: str, scale: str, run_id: str) -> int:
    """Re-execute the newest failed or killed run of `job` (or run `run_id`) from failure: what
    finished is not recomputed. With nothing to resume, says so and runs nothing."""
    from dagster import DagsterInstance

    from vehicle_assets.orchestration import recovery

    os.environ.update(_environment(scale))
    with DagsterInstance.from_config(str(prepare_dagster_home())) as instance:
        run = (
            recovery.resumable_run(instance, job)
            if run_id == RESUME_LATEST
            else instance.get_run_by_id(run_id)
        )
        if run is None or run.status not in recovery.RESUMABLE:
            print(f"nothing to resume: {recovery.resume_state(instance, job, run_id)}", flush=True)
            return 0 if run_id == RESUME_LATEST else 2
        print(
            f"resuming run {run.run_id} of {run.job_name} from failure (scale {scale})", flush=True
        )
        result = recovery.resume(instance, run, tags={"vehicle_assets/scale": scale})
        print(recovery.resume_summary(instance, run.run_id, result.run_id), flush=True)
        print(f"run {result.run_id}: {'succeeded' if result.success else 'failed'}", flush=True)
        return 0 if result.success else 1


def rebuild(job: str, scale: str, resume_run: str | None = None) -> int:
    """Materialise a job's assets (default: everything, at paper scale) on the embedded defaults;
    with `resume_run`, re-execute a failed or killed run from failure instead."""
    _recover()
    if resume_run is not None:
        return resume(job, scale, resume_run)
    command = [
        sys.executable,
        "-m",
        "dagster",
        "job",
        "execute",
        "-m",
        "vehicle_assets.definitions",
        "-j",
        job,
    ]
    print(f"state folder: {state_home()} (scale {scale}, job {job})", flush=True)
    return subprocess.call(command, env=_environment(scale))


def ui(scale: str, dagster_port: int, mlflow_port: int) -> int:
    """Start the Dagster UI and the MLflow UI on 127.0.0.1 until interrupted."""
    env = _environment(scale)
    mlflow = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mlflow",
            "ui",
            "--host",
            "127.0.0.1",
            "--port",
            str(mlflow_port),
            "--backend-store-uri",
            mlflow_tracking_uri(),
            "--default-artifact-root",
            mlflow_artifact_dir().as_uri(),
        ],
        env=env,
    )
    try:
        return subprocess.call(
            [
                sys.executable,
                "-m",
                "dagster",
                "dev",
                "-h",
                "127.0.0.1",
                "-p",
                str(dagster_port),
                "-m",
                "vehicle_assets.definitions",
            ],
            env=env,
        )
    finally:
        mlflow.terminate()


def _port(text: str) -> int:
    """A TCP port argument: an integer in 1..65535."""
    try:
        port = int(text)
    except ValueError:
        port = 0
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a TCP port (an integer in 1..65535)")
    return port


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="vehicle-assets", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    build = commands.add_parser("rebuild", help="materialise a job's assets")
    build.add_argument("--job", choices=JOBS, default="full_rebuild")
    build.add_argument("--scale", choices=sorted(PROFILES), default="paper")
    build.add_argument(
        "--resume",
        nargs="?",
        const=RESUME_LATEST,
        metavar="RUN_ID",
        help="re-execute the newest failed or killed run of --job (or run RUN_ID) from failure: "
        "finished steps and chunks are not recomputed",
    )
    serve = commands.add_parser("ui", help="start the Dagster and MLflow UIs on 127.0.0.1")
    serve.add_argument("--scale", choices=sorted(PROFILES), default="paper")
    serve.add_argument("--dagster-port", type=_port, default=3000)
    serve.add_argument("--mlflow-port", type=_port, default=5000)
    commands.add_parser("home", help="print where the state lives")
    args = parser.parse_args(argv)
    if args.command == "rebuild":
        return rebuild(args.job, args.scale, args.resume)
    if args.command == "ui":
        _recover()
        return ui(args.scale, args.dagster_port, args.mlflow_port)
    print(
        f"{HOME_ENV}={state_home()}\nDAGSTER_HOME={prepare_dagster_home()}\n"
        f"MLflow tracking URI={mlflow_tracking_uri()}\nartifacts={mlflow_artifact_dir()}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
