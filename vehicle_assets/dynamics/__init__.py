"""The 6-DOF dynamic model and its analysis: trim, linearisation, modes, handling qualities and
time simulation (DESIGN sections 4 and 7); no orchestration imports."""

from vehicle_assets.dynamics.handling_qualities import handling_qualities, handling_qualities_batch
from vehicle_assets.dynamics.linearize import Linearization, linearize, linearize_batch
from vehicle_assets.dynamics.modes import modes, modes_batch
from vehicle_assets.dynamics.physics_vehicle import physics_vehicle, physics_vehicle_batch
from vehicle_assets.dynamics.simulate import doublet, simulate, simulate_batch, step
from vehicle_assets.dynamics.stability_derivatives import StabilityDerivativeAero
from vehicle_assets.dynamics.trim import TrimError, TrimPoint, coordinated_turn, trim, trim_batch
from vehicle_assets.dynamics.vehicle import (
    MassProperties,
    Vehicle,
    parametric_vehicle,
    parametric_vehicle_batch,
)

__all__ = [
    "Linearization",
    "MassProperties",
    "StabilityDerivativeAero",
    "TrimError",
    "TrimPoint",
    "Vehicle",
    "coordinated_turn",
    "doublet",
    "handling_qualities",
    "handling_qualities_batch",
    "linearize",
    "linearize_batch",
    "modes",
    "modes_batch",
    "parametric_vehicle",
    "parametric_vehicle_batch",
    "physics_vehicle",
    "physics_vehicle_batch",
    "simulate",
    "simulate_batch",
    "step",
    "trim",
    "trim_batch",
]
