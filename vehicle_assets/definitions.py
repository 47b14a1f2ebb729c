"""The Dagster Definitions: assets, checks, jobs, schedules, resources and the executor."""

from __future__ import annotations

from dagster import Definitions, load_assets_from_modules, multiprocess_executor

from vehicle_assets.orchestration import checks, jobs
from vehicle_assets.orchestration.aircraft import (
    AircraftResource,
    config_from,
    with_config_version,
)
from vehicle_assets.orchestration.assets import (
    design,
    disciplines,
    dynamics,
    metamodels,
    reports,
    validation,
)
from vehicle_assets.orchestration.concurrency import max_concurrent_steps
from vehicle_assets.orchestration.io_managers import AssetStorage
from vehicle_assets.orchestration.resources import (
    MLflowTracking,
    ScaleResource,
    TrainingResource,
    default_training_profile_name,
)
from vehicle_assets.orchestration.scale import default_profile_name

defs = Definitions(
    assets=with_config_version(
        [
            *load_assets_from_modules([design, disciplines, dynamics, reports, validation]),
            *metamodels.ALL,
        ],
        config_from(),
    ),
    asset_checks=[
        *checks.RUN_CHECKS,
        checks.engine_deck_covers_envelope,
        *checks.network_checks(),
        *checks.VALIDATION_CHECKS,
        *checks.CALIBRATION_CHECKS,
    ],
    jobs=jobs.JOBS,
    schedules=jobs.SCHEDULES,
    resources={
        "io_manager": AssetStorage(),
        "scale": ScaleResource(profile_name=default_profile_name()),
        "training": TrainingResource(profile_name=default_training_profile_name()),
        "mlflow": MLflowTracking(),
        "aircraft": AircraftResource(),
    },
    executor=multiprocess_executor.configured({"max_concurrent": max_concurrent_steps()}),
)
