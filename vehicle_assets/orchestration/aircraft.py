"""Which airplane a run builds: the `aircraft` resource over `vehicle_assets.aircraft`.

The config comes from the resource's `path` (Dagster run config:
`resources: {aircraft: {config: {path: my_aircraft.toml}}}`), else `$VEHICLE_ASSETS_CONFIG`
(what `vehicle-assets rebuild --config` sets), else Table 1's airplane. Every asset whose value
depends on the airplane requires the resource: a step applies the config for its duration (a bad
file fails the step's resource set-up, before the asset body runs). `config_code_version` folds
the config's digest into code versions, so that another airplane makes the assets stale.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from dagster import (
    AssetsDefinition,
    AssetSpec,
    ConfigurableResource,
    InitResourceContext,
    MetadataValue,
    map_asset_specs,
)

from vehicle_assets import aircraft

CONFIG_ENV = "VEHICLE_ASSETS_CONFIG"


def config_from(path: str = "") -> aircraft.AircraftConfig:
    """The config at `path`, else at `$VEHICLE_ASSETS_CONFIG`, else Table 1's (the default)."""
    chosen = path or os.environ.get(CONFIG_ENV, "")
    return aircraft.load(chosen) if chosen else aircraft.default()


def config_code_version(config: aircraft.AircraftConfig) -> str:
    """The airplane's part of a code version: 'aircraft-<first 12 of its digest>'."""
    return f"aircraft-{config.digest[:12]}"


def combined_code_version(code_version: str | None, config: aircraft.AircraftConfig) -> str:
    """`code_version` (the code's, e.g. from its source and scale profile) with the airplane's
    part appended: what an asset that depends on the airplane declares."""
    part = config_code_version(config)
    return f"{code_version}+{part}" if code_version else part


def with_config_version(
    assets: Sequence[AssetsDefinition], config: aircraft.AircraftConfig
) -> list[AssetsDefinition]:
    """`assets` with `combined_code_version` as every asset's code version."""

    def versioned(spec: AssetSpec) -> AssetSpec:
        return spec.replace_attributes(
            code_version=combined_code_version(spec.code_version, config)
        )

    return list(map_asset_specs(versioned, list(assets)))


def config_metadata(config: aircraft.AircraftConfig) -> dict[str, object]:
    """Which config made an asset: its name, digest, file and TOML text (asset metadata)."""
    text = config.source or "(the built-in default: examples/table1_150pax.toml)"
    return {
        "aircraft_config": config.name,
        "aircraft_config_digest": config.digest,
        "aircraft_config_path": config.path or "(built-in default)",
        "aircraft_config_toml": MetadataValue.md(f"```toml\n{text}\n```"),
    }


class AircraftResource(ConfigurableResource):
    """The airplane of a run: a TOML file (`vehicle_assets.aircraft`), '' for
    `$VEHICLE_ASSETS_CONFIG` or, without it, Table 1's airplane."""

    path: str = ""

    def config(self) -> aircraft.AircraftConfig:
        return config_from(self.path)

    def metadata(self) -> dict[str, object]:
        """`config_metadata` of the run's config."""
        return config_metadata(self.config())

    @contextmanager
    def yield_for_execution(self, context: InitResourceContext) -> Iterator[AircraftResource]:
        with aircraft.applied(self.config()):
            yield self
