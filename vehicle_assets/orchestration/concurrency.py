"""How many steps run at once, each step's share of the cores, and the per-asset record locks
that keep concurrent runs of one asset in order."""

import fcntl
import os
from pathlib import Path
from typing import TextIO

from vehicle_assets.orchestration.home import state_home

MAX_CONCURRENT_ENV = "VEHICLE_ASSETS_MAX_CONCURRENT"


def max_concurrent_steps() -> int:
    """The multiprocess executor's parallelism: `$VEHICLE_ASSETS_MAX_CONCURRENT`, else 2; a value
    that is not a positive integer is a ValueError naming the variable."""
    raw = os.environ.get(MAX_CONCURRENT_ENV, "2")
    try:
        steps = int(raw)
    except ValueError:
        steps = 0
    if steps < 1:
        raise ValueError(
            f"{MAX_CONCURRENT_ENV} = {raw!r} must be a positive integer (steps at once)"
        )
    return steps


def share_cores() -> int:
    """Give this step's torch its share of the cores (cores / concurrent steps) and return it.

    The multiprocess executor runs `max_concurrent_steps()` steps at once; letting each torch
    use every core oversubscribes the machine several-fold.
    """
    import torch  # 4 s to import: only the steps that train or fly networks pay it

    threads = max(1, (os.cpu_count() or 1) // max(1, max_concurrent_steps()))
    torch.set_num_threads(threads)
    return threads


_RECORD_LOCKS: dict[str, TextIO] = {}


def record_lock_path(asset_name: str) -> Path:
    """The state folder's lock file of one asset's record (`$VEHICLE_ASSETS_HOME/locks/`)."""
    return state_home() / "locks" / f"{asset_name}.lock"


def acquire_record_lock(asset_name: str) -> None:
    """Hold the state folder's lock of `asset_name` (waiting while another process holds it)
    until `release_record_lock`, which the IO manager calls once the asset's value is written.

    A network step takes it before it registers its version and points `champion` at it, so
    that between two runs training one output at once the registration, the alias and the
    recorded value (`data/network_<output>.json`) happen in the same order: the value records the
    version the alias points at. Re-entrant within a process; the system releases it if the
    process dies.
    """
    if asset_name in _RECORD_LOCKS:
        return
    path = record_lock_path(asset_name)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle = open(path, "a")  # noqa: SIM115 (held past this function, closed on release)
    fcntl.flock(handle, fcntl.LOCK_EX)
    _RECORD_LOCKS[asset_name] = handle


def release_record_lock(asset_name: str) -> None:
    """Release `asset_name`'s record lock if this process holds it (else nothing)."""
    handle = _RECORD_LOCKS.pop(asset_name, None)
    if handle is not None:
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()
