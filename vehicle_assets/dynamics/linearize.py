"""Linearisation of the 12-state equations of motion about a trim point: x_dot = A x + B u.

method="autograd" differentiates through the torch model (and its networks) with
torch.func.jacrev; method="central" uses central differences, for models that are not torch (all
columns in one call where the models can be stacked, dynamics.stacking). Both work on batches
(linearize_batch: A (n, 12, 12), B (n, 12, 4)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch.func import jacrev

from vehicle_assets.dynamics.eom import (
    DTYPE,
    INPUT_NAMES,
    STATE_NAMES,
    StateAirData,
    state_derivative_torch,
)
from vehicle_assets.dynamics.inputs import rows_of
from vehicle_assets.dynamics.stacking import repeat_vehicle


@dataclass
class Linearization(StateAirData):
    """A (12, 12) and B (12, 4) of one trim point; state and input names give the order."""

    A: np.ndarray
    B: np.ndarray
    state: np.ndarray
    controls: np.ndarray
    state_names: tuple[str, ...] = STATE_NAMES
    input_names: tuple[str, ...] = INPUT_NAMES


@dataclass
class LinearizationBatch:
    """A (n, 12, 12), B (n, 12, 4) of n trim points."""

    A: np.ndarray
    B: np.ndarray
    state: np.ndarray
    controls: np.ndarray
    state_names: tuple[str, ...] = STATE_NAMES
    input_names: tuple[str, ...] = INPUT_NAMES

    def __len__(self) -> int:
        return self.A.shape[0]

    def __getitem__(self, i: int) -> Linearization:
        return Linearization(self.A[i], self.B[i], self.state[i], self.controls[i])

    @property
    def speed_fps(self) -> np.ndarray:
        return np.linalg.norm(self.state[:, :3], axis=1)

    @property
    def alpha_rad(self) -> np.ndarray:
        return np.arctan2(self.state[:, 2], self.state[:, 0])


def _jacobians_autograd(vehicle, x, u) -> tuple[torch.Tensor, torch.Tensor]:
    def f(xx, uu):
        return state_derivative_torch(vehicle, xx, uu).sum(0)

    ja, jb = jacrev(f, argnums=(0, 1))(x, u)
    return ja.permute(1, 0, 2), jb.permute(1, 0, 2)


def _jacobians_central(vehicle, x, u, relative_step: float) -> tuple[torch.Tensor, torch.Tensor]:
    speed = torch.linalg.norm(x[:, :3], dim=1)
    scale_x = torch.stack(
        [speed] * 3 + [torch.ones_like(speed)] * 8 + [torch.full_like(speed, 1e3)], -1
    )
    z = torch.cat([x, u], -1)
    steps = relative_step * torch.cat([torch.maximum(x.abs(), scale_x), torch.ones_like(u)], -1)
    n, m = z.shape
    stacked = repeat_vehicle(vehicle, 2 * m, n)
    if stacked is not None:
        dz = torch.zeros(2, m, n, m, dtype=z.dtype)
        columns = torch.arange(m)
        dz[0, columns, :, columns] = steps.T
        dz[1, columns, :, columns] = -steps.T
        zz = (z + dz).reshape(2 * m * n, m)
        with torch.no_grad():
            f = state_derivative_torch(stacked, zz[:, :12], zz[:, 12:]).reshape(2, m, n, -1)
        jac = ((f[0] - f[1]) / (2 * steps.T.unsqueeze(-1))).permute(1, 2, 0)
        return jac[:, :, :12], jac[:, :, 12:]
    columns = []
    with torch.no_grad():
        for j in range(z.shape[1]):
            dz = torch.zeros_like(z)
            dz[:, j] = steps[:, j]
            zp, zm = z + dz, z - dz
            fp = state_derivative_torch(vehicle, zp[:, :12], zp[:, 12:])
            fm = state_derivative_torch(vehicle, zm[:, :12], zm[:, 12:])
            columns.append((fp - fm) / (2 * steps[:, j : j + 1]))
    jac = torch.stack(columns, -1)
    return jac[:, :, :12], jac[:, :, 12:]


def _relative_step(vehicle: Any, relative_step: float | None) -> float:
    """The central-difference step: given, else the largest the models ask for
    (difference_step), else 1e-6."""
    if relative_step is not None:
        return float(relative_step)
    asked = [getattr(m, "difference_step", 1e-6) for m in (vehicle.aero, vehicle.propulsion)]
    return float(max(asked))


def linearize_batch(
    vehicle: Any, points: Any, method: str = "autograd", relative_step: float | None = None
) -> LinearizationBatch:
    """A and B at n trim points (a TrimBatch, or any .state (n, 12) and .controls (n, 4)).

    relative_step (central differences): None takes the models' own difference_step where they
    name one (the physics-backed vehicle's lattice needs larger speed steps), else 1e-6.
    """
    if method not in ("autograd", "central"):
        raise ValueError(f"method = {method!r}; allowed 'autograd' or 'central'")
    if not (hasattr(points, "state") and hasattr(points, "controls")):
        raise ValueError(
            f"point = {points!r} is not a trim point (it needs .state (12,) and .controls (4,))"
        )
    x = torch.as_tensor(rows_of("point.state", points.state, len(STATE_NAMES)), dtype=DTYPE)
    u = torch.as_tensor(rows_of("point.controls", points.controls, len(INPUT_NAMES)), dtype=DTYPE)
    if method == "autograd":
        for model in (vehicle.aero, vehicle.propulsion):
            if not getattr(model, "accepts_torch", True):
                raise ValueError(
                    f"method='autograd' needs torch models; {type(model).__name__} is not "
                    "(accepts_torch = False): use method='central'"
                )
        ja, jb = _jacobians_autograd(vehicle, x, u)
    else:
        ja, jb = _jacobians_central(vehicle, x, u, _relative_step(vehicle, relative_step))
    return LinearizationBatch(ja.detach().numpy(), jb.detach().numpy(), x.numpy(), u.numpy())


def linearize(
    vehicle: Any, point: Any, method: str = "autograd", relative_step: float | None = None
) -> Linearization:
    """A (12, 12) and B (12, 4) at one trim point (a TrimPoint, or .state and .controls)."""
    batch = linearize_batch(vehicle, point, method, relative_step)
    if len(batch) != 1:
        raise ValueError(f"point holds {len(batch)} cases; linearize is for one (linearize_batch)")
    for name, values in (("point.state", batch.state), ("point.controls", batch.controls)):
        if not np.isfinite(values).all():
            raise ValueError(f"{name} = {values[0].tolist()} is not finite")
    if not batch.speed_fps[0] > 0.0:
        raise ValueError(
            f"point.state has airspeed {float(batch.speed_fps[0])!r} (u, v, w = "
            f"{batch.state[0, :3].tolist()}): the equations of motion need speed_fps > 0"
        )
    if not (np.isfinite(batch.A).all() and np.isfinite(batch.B).all()):
        raise ValueError(
            f"the linearisation at point.state = {batch.state[0].tolist()} is not finite: the "
            "model gave no finite derivative there"
        )
    return batch[0]
