"""The seeds of every sampled frame of the graph, in one place so that they stay distinct: the
training samples' (random, one per kind of disciplinary run), the design sweep's and the
validation designs' (Latin hypercubes)."""

CASE_SEEDS = {
    "longitudinal_aero": 101,
    "lateral_aero": 202,
    "friction_drag": 303,
    "sizing": 404,
    "propulsion": 505,
}
"""The random samples the training sets are drawn from, per kind of disciplinary run."""

FLIGHT_REGION_SEEDS = {"longitudinal_aero": 102}
"""The flight-region cases a training profile adds to a run (design_space.FLIGHT_REGIONS): region
i's design variables are drawn with seed + 2 i and its operating variables with seed + 2 i + 1
(design_space.sample_flight_region_cases), so the two regions take 102 to 105."""


CLEAN_CRUISE_SEEDS = {"longitudinal_aero": 106}
"""The clean-cruise cases a training profile adds (design_space.CLEAN_CRUISE_REGIONS), drawn as the
flight regions' are: design variables with 106, operating variables with 107."""


def training_seeds() -> list[int]:
    """Every seed a training sample is drawn with: CASE_SEEDS, the flight regions' and the
    clean-cruise regions' (two per region)."""
    from vehicle_assets.design_space import CLEAN_CRUISE_REGIONS, FLIGHT_REGIONS

    regions = [
        seed + k
        for table, seeds in (
            (FLIGHT_REGIONS, FLIGHT_REGION_SEEDS),
            (CLEAN_CRUISE_REGIONS, CLEAN_CRUISE_SEEDS),
        )
        for kind, seed in seeds.items()
        for k in range(2 * len(table[kind]))
    ]
    return [*CASE_SEEDS.values(), *regions]


SWEEP_SEED = 606
"""The design sweep's Latin hypercube (design_sweep_handling_qualities)."""

VALIDATION_SEED = 707
"""The validation designs' Latin hypercube (dynamic_model_validation): none of the training
samples' nor the sweep's, so that no training set held them."""
