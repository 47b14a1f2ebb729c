"""Scale profiles: `paper` (the paper's sample counts and training budget) and `smoke` (tests).

Plain data: a run picks its profile through the `scale` resource
(`orchestration.resources.ScaleResource`); nothing here reads the run's configuration.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass

SCALE_ENV = "VEHICLE_ASSETS_SCALE"


@dataclass(frozen=True)
class ScaleProfile:
    """Sample counts, data splits, the Nh-search budget, the network floors and the report
    budgets of one rebuild.

    The report budgets: `monte_carlo_samples` per condition of the handling-quality report;
    `map_points_per_axis`^2 grid points of each tail's Level 1 probability map with
    `map_samples_per_point` error draws each; `tail_sizing_samples` error draws per evaluation
    of the tail-sizing search on a `tail_sizing_grid`-point scale grid before its bisection.
    `validation_designs`: the fresh Latin-hypercube designs on which `dynamic_model_validation`
    measures the network-backed model against the physics-backed one.
    """

    name: str
    aero_cases: int
    friction_cases: int
    sizing_cases: int
    propulsion_cases: int
    aero_train: int
    aero_validation: int
    mass_train: int
    mass_validation: int
    propulsion_validation_fraction: float
    nh_start: int
    nh_step: int
    nh_max: int
    repeats: int
    epochs: int
    retrains: int
    sweep_designs: int
    monte_carlo_samples: int
    aero_r_floor: float
    other_r_floor: float
    report_max_untrimmed_fraction: float
    map_points_per_axis: int
    map_samples_per_point: int
    tail_sizing_samples: int
    tail_sizing_grid: int
    validation_designs: int

    def as_dict(self) -> dict:
        return asdict(self)


PROFILES: dict[str, ScaleProfile] = {
    "paper": ScaleProfile(
        name="paper",
        aero_cases=3500,
        friction_cases=3500,
        sizing_cases=1500,
        propulsion_cases=3500,
        aero_train=3000,
        aero_validation=400,
        mass_train=1200,
        mass_validation=250,
        propulsion_validation_fraction=0.15,
        nh_start=4,
        nh_step=4,
        nh_max=40,
        repeats=3,
        epochs=3000,
        retrains=10,
        sweep_designs=300,
        monte_carlo_samples=10000,
        aero_r_floor=0.999,
        other_r_floor=0.99,
        report_max_untrimmed_fraction=0.2,
        map_points_per_axis=6,
        map_samples_per_point=500,
        tail_sizing_samples=1000,
        tail_sizing_grid=6,
        validation_designs=60,
    ),
    # smoke keeps enough cases for the full quadratic response surface of every output (253 terms
    # for the 21 lateral inputs, 105 for the 13 mass inputs) while the graph runs in minutes
    "smoke": ScaleProfile(
        name="smoke",
        aero_cases=360,
        friction_cases=360,
        sizing_cases=150,
        propulsion_cases=200,
        aero_train=290,
        aero_validation=50,
        mass_train=115,
        mass_validation=30,
        propulsion_validation_fraction=0.2,
        nh_start=4,
        nh_step=4,
        nh_max=12,
        repeats=1,
        # 150, from 400 (trainlm's cap made that 300; trainbr's thrust and sfc ran 400): every
        # smoke network's validation R stayed the same to 1e-3 (Cm 0.9979 -> 0.9981) and the
        # network steps took 105 s, not 125 s (`benchmarks/full_rebuild.py --scale smoke`)
        epochs=150,
        retrains=2,
        sweep_designs=12,
        monte_carlo_samples=400,
        aero_r_floor=0.8,
        other_r_floor=0.8,
        # the smoke networks train for seconds; many error draws leave them untrimmable, which
        # the report counts by reason; the smoke graph exists to exercise the whole chain
        report_max_untrimmed_fraction=0.9,
        map_points_per_axis=3,
        map_samples_per_point=60,
        tail_sizing_samples=60,
        tail_sizing_grid=3,
        validation_designs=6,
    ),
}


def profile(name: str) -> ScaleProfile:
    """The named profile."""
    if name not in PROFILES:
        raise ValueError(f"scale profile {name!r} is not one of {sorted(PROFILES)}")
    return PROFILES[name]


def default_profile_name() -> str:
    """The profile a code location starts with: `$VEHICLE_ASSETS_SCALE`, else `paper` (a run's
    own `scale` resource configuration overrides it)."""
    return os.environ.get(SCALE_ENV, "paper")
