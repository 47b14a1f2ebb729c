"""A StudySetup travels as JSON (the `baseline_study_setups` asset) and comes back exactly."""

import json

import numpy as np
import pytest

from vehicle_assets import design_space
from vehicle_assets.dynamics.analysis import APPROACH, CRUISE
from vehicle_assets.uncertainty import joint_distribution, operational_uncertainty_spec
from vehicle_assets.uncertainty.studies import StudySetup, draw_samples


@pytest.mark.parametrize("condition", [CRUISE, APPROACH], ids=lambda c: c.name)
def test_a_setup_round_trips_through_json_bit_for_bit(condition):
    """Design, condition, spec (in order), nominal values and weight factor equal after a JSON
    round trip, and the rebuilt distribution gives the same draws to the last bit."""
    spec = {
        "CL": ("normal", 1.0e-3, 0.0123456789),
        "Cm": ("normal", -2.5e-4, 0.01 / 3.0),
        **operational_uncertainty_spec(),
        "weight_factor": ("truncnormal", 0.97, 0.0291, 0.8245, 1.1155),
    }
    setup = StudySetup(
        design_space.baseline(),
        condition,
        spec,
        joint_distribution(spec),
        {"CL": 0.5123456789012345, "Cm": -1.0 / 3.0},
        0.97,
    )
    back = StudySetup.from_dict(json.loads(json.dumps(setup.as_dict())))
    assert back.design == setup.design and back.condition == setup.condition
    assert list(back.spec.items()) == list(setup.spec.items())
    assert back.nominal == setup.nominal and back.weight_factor == setup.weight_factor
    assert back.as_dict() == setup.as_dict()
    assert np.array_equal(
        draw_samples(back, 200, 3).to_numpy(), draw_samples(setup, 200, 3).to_numpy()
    )
    assert list(draw_samples(back, 5, 0).columns) == list(spec)


def _stand_in_setup(condition):
    from vehicle_assets.testing import stand_ins

    models = stand_ins.stand_in_metamodels()
    spec = {"Cm": ("normal", 0.0, 1e-3), **operational_uncertainty_spec()}
    setup = StudySetup(
        design_space.baseline(), condition, spec, joint_distribution(spec), {"Cm": 0.0}, 1.0
    )
    return models, setup


def test_the_studies_fly_the_condition_loading_and_tail_sizing_each_cg_of_its_range():
    """metric_function flies the setup's condition at its loading (nominal 25 % MAC): the
    short-period frequency falls as the CG moves aft across the tail-sizing range (10 % to 33 %
    MAC: less static margin, Etkin & Reid sec. 6.4), and TailMetrics at a CG of that range is the
    vehicle loaded there with no CG scatter, the same draws otherwise."""
    from dataclasses import replace

    import pandas as pd

    from vehicle_assets.uncertainty.studies import (
        CG_RANGE_MAC,
        TailMetrics,
        levels_with_failures,
        metric_function,
    )

    models, setup = _stand_in_setup(CRUISE)
    assert CG_RANGE_MAC == (0.10, 0.33) and setup.condition.cg_fraction_mac == 0.25
    still = pd.DataFrame({"Cm": [0.0]})
    wn = {}
    for fraction in (CG_RANGE_MAC[0], 0.25, CG_RANGE_MAC[1]):
        at = replace(setup, condition=replace(CRUISE, cg_fraction_mac=fraction))
        metrics = metric_function(models, at)(still)
        assert metrics["valid"].all(), metrics["reason"].tolist()
        wn[fraction] = float(metrics["short_period_wn_rad_s"].iloc[0])
    assert wn[0.10] > wn[0.25] > wn[0.33]
    nominal = metric_function(models, setup)(still)
    assert float(nominal["short_period_wn_rad_s"].iloc[0]) == wn[0.25]
    evaluator = TailMetrics(models, setup, samples=8, seed=1)
    aft = evaluator.levels(setup.design, CG_RANGE_MAC[1])
    at_aft = replace(setup, condition=replace(CRUISE, cg_fraction_mac=CG_RANGE_MAC[1]))
    draws = evaluator.draws.assign(cg_x_ft=0.0)
    expected = levels_with_failures(evaluator.levels_fn, metric_function(models, at_aft)(draws))
    assert aft.keys() == expected.keys()
    for mode in aft:
        np.testing.assert_array_equal(aft[mode], expected[mode])


def test_tail_metrics_rate_levels_with_the_setup_calibrated_error_on_common_draws():
    """A setup whose calibrated error says the network's dutch-roll damping is 0.09-0.14 too low
    (every validation design): the stand-in's dutch roll (zeta about 0.066, Level 2 in Category
    B: zeta >= 0.08 needed) is Level 1 in every draw with it (zeta >= 0.15, zeta wn >= 0.18 >=
    0.15) and in none without it; each draw keeps its error design for every tail size, and the
    setup survives its JSON round trip with the model."""
    import json

    import pandas as pd

    from vehicle_assets.uncertainty.calibration import fit_metric_error
    from vehicle_assets.uncertainty.studies import (
        LevelEvent,
        TailMetrics,
        levels_with_failures,
        metric_function,
    )

    models, setup = _stand_in_setup(CRUISE)
    validation = pd.DataFrame(
        {
            "design": range(6),
            "valid": True,
            "condition": "cruise",
            "dutch_roll_zeta_network": np.linspace(0.6, 0.7, 6),
            "dutch_roll_zeta_physics": np.linspace(0.69, 0.84, 6),
        }
    )
    model = fit_metric_error(validation, metrics=["dutch_roll_zeta"], feature=None)
    calibrated = StudySetup(
        setup.design,
        setup.condition,
        setup.spec,
        setup.distribution,
        setup.nominal,
        setup.weight_factor,
        model.as_dict(),
    )
    back = StudySetup.from_dict(json.loads(json.dumps(calibrated.as_dict())))
    assert back.as_dict() == calibrated.as_dict() and back.metric_error == model.as_dict()
    dutch_roll = LevelEvent("dutch_roll_level1", ("dutch_roll",), 1)
    plain = TailMetrics(models, calibrated, samples=8, seed=1, use_metric_error=False)
    assert plain.probability(dutch_roll, setup.design, None).p == 0.0
    assert plain.describe_error().startswith("Eq. 3 coefficient offsets only")
    evaluator = TailMetrics(models, calibrated, samples=8, seed=1)
    assert evaluator.describe_error() == model.describe()
    assert evaluator.probability(dutch_roll, setup.design, None).p == 1.0
    other = {**setup.design, "vtail_span_ft": 16.5}
    got = evaluator.levels(other, None)
    flown = metric_function(models, calibrated, other)(evaluator.draws)
    moved = model.apply(flown, rows=model.draw_rows(8, 1 + 2))
    expected = levels_with_failures(evaluator.levels_fn, moved)
    for mode in expected:
        np.testing.assert_array_equal(got[mode], expected[mode])
