"""What made an asset: the project's version, the scale profile and each asset's code version.

Runs are tagged with `SCALE_TAG` and `VERSION_TAG`; every materialisation's metadata names its
scale profile (`AssetStorage` adds it); each asset's `code_version` hashes the source of the
module that defines it with the profile, so the UI calls an asset stale when either changed.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import subprocess
from collections.abc import Sequence
from functools import cache
from importlib import metadata
from pathlib import Path

from dagster import AssetsDefinition

from vehicle_assets.orchestration.scale import profile

SCALE_TAG = "vehicle_assets/scale"
VERSION_TAG = "vehicle_assets/version"
SCALE_METADATA_KEY = "scale_profile"
PACKAGE_ROOT = Path(__file__).resolve().parents[2]


@cache
def project_version() -> str:
    """The checkout's git commit (with `+dirty` when it has uncommitted changes) where the code
    runs from a git checkout, else the installed package's version."""
    try:
        sha = subprocess.run(
            ["git", "-C", str(PACKAGE_ROOT), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(PACKAGE_ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        return f"{sha}+dirty" if dirty else sha
    except (OSError, subprocess.SubprocessError):
        return metadata.version("vehicle_assets")


def run_tags(profile_name: str) -> dict[str, str]:
    """The tags every run of the project carries."""
    return {SCALE_TAG: profile_name, VERSION_TAG: project_version()}


def code_version(source: str, profile_name: str, training_profile: str = "") -> str:
    """A short hash of an asset's defining source, the scale profile's full contents and (where
    given) the named training policy's."""
    settings = json.dumps(profile(profile_name).as_dict(), sort_keys=True)
    if training_profile:
        from vehicle_assets.metamodels.training_policy import training_profile as policy

        settings += f"\n{policy(training_profile)!r}"
    return hashlib.sha256(f"{source}\n{settings}".encode()).hexdigest()[:16]


def _defining_source(assets: AssetsDefinition) -> str:
    function = assets.op.compute_fn.decorated_fn
    return inspect.getsource(inspect.getmodule(function))


def with_code_versions(
    assets: Sequence[AssetsDefinition], profile_name: str, training_profile: str = ""
) -> list[AssetsDefinition]:
    """The assets, each with the code version of its module's source, the scale profile and the
    training profile."""
    return [
        a.map_asset_specs(
            lambda spec, a=a: spec.replace_attributes(
                code_version=code_version(_defining_source(a), profile_name, training_profile)
            )
        )
        for a in assets
    ]
