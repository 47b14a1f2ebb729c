"""`vehicle-assets`: run the main job, open the UIs, and show where the state lives."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from vehicle_assets import aircraft
from vehicle_assets.orchestration.aircraft import CONFIG_ENV
from vehicle_assets.orchestration.home import (
    HOME_ENV,
    mlflow_artifact_dir,
    mlflow_tracking_uri,
    prepare_dagster_home,
    state_home,
)
from vehicle_assets.orchestration.scale import PROFILES, SCALE_ENV

JOBS = ("full_rebuild", "retrain_networks", "reports_only")


def _environment(scale: str) -> dict[str, str]:
    env = dict(os.environ)
    env[HOME_ENV] = str(state_home())
    env["DAGSTER_HOME"] = str(prepare_dagster_home())
    env[SCALE_ENV] = scale
    return env


def _use_config(path: str | None) -> str:
    """Check an aircraft config file before anything runs and point the run at it (its name)."""
    if not path:
        return aircraft.active().name
    config = aircraft.load(path)  # AircraftConfigError names the key, its value and the rule
    config.scaled(PROFILES["paper"]), config.scaled(PROFILES["smoke"])
    os.environ[CONFIG_ENV] = str(Path(path).resolve())
    return config.name


def rebuild(job: str, scale: str) -> int:
    """Materialise a job's assets (default: everything, at paper scale) on the embedded defaults."""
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


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="vehicle-assets", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    build = commands.add_parser("rebuild", help="materialise a job's assets")
    build.add_argument("--job", choices=JOBS, default="full_rebuild")
    build.add_argument("--scale", choices=sorted(PROFILES), default="paper")
    build.add_argument("--config", help="an aircraft config (TOML): examples/table1_150pax.toml")
    serve = commands.add_parser("ui", help="start the Dagster and MLflow UIs on 127.0.0.1")
    serve.add_argument("--scale", choices=sorted(PROFILES), default="paper")
    serve.add_argument("--dagster-port", type=int, default=3000)
    serve.add_argument("--mlflow-port", type=int, default=5000)
    commands.add_parser("home", help="print where the state lives")
    args = parser.parse_args(argv)
    if args.command == "rebuild":
        try:
            print(f"aircraft: {_use_config(args.config)}", flush=True)
        except aircraft.AircraftConfigError as error:
            parser.error(str(error))
        return rebuild(args.job, args.scale)
    if args.command == "ui":
        return ui(args.scale, args.dagster_port, args.mlflow_port)
    print(
        f"{HOME_ENV}={state_home()}\nDAGSTER_HOME={prepare_dagster_home()}\n"
        f"MLflow tracking URI={mlflow_tracking_uri()}\nartifacts={mlflow_artifact_dir()}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
