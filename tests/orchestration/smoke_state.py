"""What the tests that run the code location in a subprocess share: the checkout, and the
environment that points a subprocess at a smoke-scale state folder."""

from __future__ import annotations

import os
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[2]


def smoke_environment(home: Path) -> dict[str, str]:
    """This process's environment with the state folder `home` (its Dagster home inside), the
    smoke scale and this checkout on the path."""
    return {
        **os.environ,
        "VEHICLE_ASSETS_HOME": str(home),
        "DAGSTER_HOME": str(home / "dagster"),
        "VEHICLE_ASSETS_SCALE": "smoke",
        "PYTHONPATH": str(REPOSITORY),
    }
