"""The network-against-physics comparison, checked on analytic stand-ins: against themselves every
error is exactly zero; against a copy whose engines give 5 % more thrust the trim throttle, and
only it, differs, by exactly the perturbation. One physics-backed case shows the real pairing."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import torch

from vehicle_assets import design_space
from vehicle_assets.dynamics import validation
from vehicle_assets.dynamics.analysis import CRUISE, LEVEL_MODES
from vehicle_assets.testing import stand_ins

THRUST_FACTOR = 1.05


class PredictingStandIn(stand_ins.StandIn):
    """A stand-in that also predicts from a frame, as registered champions do."""

    def predict(self, frame: pd.DataFrame) -> np.ndarray:
        x = torch.as_tensor(frame[self.input_names].to_numpy(float).copy())
        return self.predict_torch(x).numpy()


def _models(**overrides) -> dict[str, PredictingStandIn]:
    functions = stand_ins.coefficient_functions(**overrides)
    functions["fuel_weight"] = (stand_ins.ALL_DESIGN, stand_ins.constant(30_000.0))
    return {k: PredictingStandIn(inputs, fn) for k, (inputs, fn) in functions.items()}


@pytest.fixture(scope="module")
def designs() -> pd.DataFrame:
    return design_space.sample(5, method="lhs", seed=7)


@pytest.fixture(scope="module")
def identical(designs) -> pd.DataFrame:
    return validation.compare_vehicles(designs, _models(), CRUISE, truth=_models())


@pytest.fixture(scope="module")
def more_thrust(designs) -> pd.DataFrame:
    truth = _models(thrust=lambda c: THRUST_FACTOR * stand_ins.thrust(c))
    return validation.compare_vehicles(designs, _models(), CRUISE, truth=truth)


def test_against_themselves_every_error_is_zero(identical):
    """Same networks on both sides: all designs trim, every error statistic is exactly 0, Levels
    agree everywhere and no threshold is missed."""
    assert identical["valid"].all()
    table = validation.error_table(identical)
    assert list(table.index) == list(validation.METRICS)
    assert (table["n"] == len(identical)).all()
    stats = [c for c in table.columns if c != "n"]
    absolute = table[[c for c in stats if c.endswith("_abs")]].to_numpy()
    assert np.all(absolute == 0.0)
    relative = table.loc[
        list(validation.RELATIVE_METRICS), [c for c in stats if c.endswith("_rel")]
    ]
    assert np.all(relative.to_numpy() == 0.0)
    assert table.loc[list(validation.TRIM_METRICS), "median_rel"].isna().all()
    agreement = validation.level_agreement(identical)
    assert set(agreement.index) == {*LEVEL_MODES, "airplane", "modes"}
    assert (agreement == 1.0).all()
    assert validation.threshold_misses(identical) == {}
    assert validation.trim_agreement(identical) == {
        "designs": 5,
        "trimmed_network": 5,
        "trimmed_physics": 5,
        "trimmed_both": 5,
        "same_verdict": 1.0,
    }


def test_a_thrust_perturbation_shows_as_its_throttle_error(more_thrust):
    """Engines 5 % stronger on the physics side: the same thrust at throttle / 1.05, so the
    throttle error is exactly 0.05 physics throttle (1e-9), while alpha, elevator and the modes
    (the thrust's speed and altitude derivatives at equal thrust are equal) agree to 1e-9."""
    frame = more_thrust
    assert frame["valid"].all()
    physics = frame["throttle_physics"].to_numpy()
    np.testing.assert_allclose(
        frame["throttle_network"].to_numpy(), THRUST_FACTOR * physics, rtol=1e-9
    )
    table = validation.error_table(frame)
    expected = (THRUST_FACTOR - 1.0) * physics
    assert table.loc["throttle", "median_abs"] == pytest.approx(np.median(expected), rel=1e-8)
    assert table.loc["throttle", "worst_abs"] == pytest.approx(expected.max(), rel=1e-8)
    assert table.loc["throttle", "p90_abs"] == pytest.approx(np.percentile(expected, 90), rel=1e-8)
    others = [m for m in validation.METRICS if m != "throttle"]
    assert (table.loc[others, "worst_abs"] < 1e-9).all()
    assert np.percentile(expected, 90) > 0.02  # part throttle near 0.5: 0.025, past 0.02
    misses = validation.threshold_misses(frame)
    assert set(misses) == {"throttle"} and misses["throttle"].startswith("throttle: 90th")


def test_threshold_misses_name_each_metric(identical):
    """Moving a frequency 10 % and a damping by 0.02 on the network side misses exactly those
    thresholds (the frequency's 90th percentile and its median); Levels that disagree on more than
    5 % of the modes miss "levels"; a spiral root of the other sign misses "spiral sign"."""
    frame = identical.copy()
    frame["phugoid_wn_rad_s_network"] *= 1.10
    frame["dutch_roll_zeta_network"] += 0.02
    frame["level_roll_network"] = frame["level_roll_physics"] + 1
    misses = validation.threshold_misses(frame)
    assert set(misses) == {
        "phugoid_wn_rad_s",
        "phugoid_wn_rad_s (median)",
        "dutch_roll_zeta",
        "levels",
    }
    assert "10 %" in misses["phugoid_wn_rad_s"] and "6 %" in misses["phugoid_wn_rad_s"]
    assert misses["phugoid_wn_rad_s (median)"].startswith("phugoid_wn_rad_s: median relative")
    assert "3 %" in misses["phugoid_wn_rad_s (median)"]
    flipped = identical.copy()
    flipped.loc[0, "spiral_eigenvalue_real_network"] *= -1.0
    assert validation.spiral_sign_agreement(flipped) == pytest.approx(0.8, rel=1e-12)
    assert set(validation.threshold_misses(flipped)) == {"spiral sign"}
    airplane = identical.copy()
    airplane.loc[0, "level_airplane_network"] = airplane.loc[0, "level_airplane_physics"] + 1
    assert "airplane levels" in validation.threshold_misses(airplane)
    assert misses["levels"].startswith("levels: 83.3 % of the modes agree")
    table = validation.error_table(frame)
    assert table.loc["phugoid_wn_rad_s", "median_rel"] == pytest.approx(0.10, rel=1e-12)
    assert table.loc["dutch_roll_zeta", "worst_abs"] == pytest.approx(0.02, rel=1e-9)
    assert validation.level_agreement(frame)["roll"] == 0.0


def test_parity_figure_has_a_panel_per_metric_on_the_diagonal(identical, more_thrust):
    """One panel per metric; for identical vehicles every point lies on network = physics."""
    figure = validation.parity_figure([identical, more_thrust.assign(condition="thrust")])
    visible = [ax for ax in figure.axes if ax.get_visible()]
    assert [ax.get_title() for ax in visible] == list(validation.METRICS)
    for ax in visible:
        points = ax.collections[0].get_offsets()
        assert len(points) == 5
        np.testing.assert_array_equal(points[:, 0], points[:, 1])


def test_physics_pairing_on_the_baseline():
    """The physics side of one design: the baseline trims at cruise with both the stand-ins and
    the physics, the two frames carry every metric, and the physics throttle is the engine
    deck's (0 < throttle < 1); the stand-ins' weight differs from the sizing's."""
    frame = validation.compare_vehicles(pd.DataFrame([design_space.baseline()]), _models(), CRUISE)
    assert frame["valid_physics"].iloc[0], frame["reason_physics"].iloc[0]
    assert frame["valid"].iloc[0]
    for metric in validation.METRICS:
        assert math.isfinite(frame[f"{metric}_physics"].iloc[0]), metric
    assert 0.0 < frame["throttle_physics"].iloc[0] < 1.0
    assert frame["weight_lb_network"].iloc[0] == pytest.approx(150_000.0 - 15_000.0, rel=1e-12)
    assert frame["weight_lb_physics"].iloc[0] != frame["weight_lb_network"].iloc[0]


def test_a_failed_lattice_case_is_kept_through_the_chain(monkeypatch):
    """A design whose lattice fails (singular, as aero.evaluate_batch flags it) is kept by
    compare_vehicles: its physics side is invalid with a reason naming the aerodynamics, NaN
    metrics, and the other design is analysed as usual. Sized with that lattice, the sizing's
    drag polar fails first, and that is the reason given."""
    from vehicle_assets.physics import aero, sizing

    designs = pd.DataFrame([design_space.baseline(), design_space.baseline()])
    designs.loc[0, "wing_span_ft"] = 120.0
    sized = sizing.size_batch(designs)
    real = aero.evaluate_batch

    def singular_first_design(frame, conditions, *args, **kwargs):
        out = real(frame, conditions, *args, **kwargs).copy()
        bad = frame["wing_span_ft"].to_numpy() == 120.0
        out.loc[bad, ["CL", "CDi", "Cm", "CY", "Cl", "Cn"]] = np.nan
        out.loc[bad, "valid"] = False
        out.loc[bad, "reason"] = "singular vortex-lattice system"
        return out

    monkeypatch.setattr(aero, "evaluate_batch", singular_first_design)
    frame = validation.compare_vehicles(designs, _models(), CRUISE, sized=sized)
    reason = frame["reason_physics"].iloc[0]
    assert reason.startswith("aerodynamics: singular vortex-lattice system"), reason
    assert not frame["valid_physics"].iloc[0] and frame["valid_physics"].iloc[1]
    assert frame[[f"{m}_physics" for m in validation.METRICS]].iloc[0].isna().all()
    assert frame["valid_network"].all()
    resized = validation.compare_vehicles(designs, _models(), CRUISE)
    why = "sizing: aerodynamics: singular vortex-lattice system"
    assert resized["reason_physics"].iloc[0] == why
    assert resized["valid_physics"].tolist() == [False, True]


def test_validate_designs_and_the_physics_analysis_of_the_baseline():
    """validate_designs: one row per design and condition, the physics sized once. The physics
    analysis the baseline asset shows beside the networks' has analyse_designs' columns; its trim
    (steady: alpha-dot plays no part) equals the comparison's physics trim to 1e-9, its modes
    differ only by the alpha-dot derivatives interpolated on the Mach grid rather than taken at
    the condition's Mach (0.5 % at cruise): short-period frequency within 0.1 %."""
    from vehicle_assets.dynamics.analysis import APPROACH, analyse_designs
    from vehicle_assets.physics import sizing

    baseline = pd.DataFrame([design_space.baseline()])
    sized = sizing.size_batch(baseline)
    frame = validation.validate_designs(baseline, _models(), sized=sized)
    assert frame["condition"].tolist() == ["cruise", "approach"]
    assert frame["design"].tolist() == [0, 0]
    assert frame["valid_physics"].all(), frame["reason_physics"].tolist()
    for condition in (CRUISE, APPROACH):
        physics = validation.physics_analysis(baseline, condition, sized=sized)
        network = analyse_designs(baseline, _models(), condition)
        assert set(network.columns) <= set(physics.columns)
        assert physics["valid"].all() and (physics["force_residual"] < 1e-8).all()
        compared = frame[frame["condition"] == condition.name].iloc[0]
        for metric in validation.TRIM_METRICS:
            assert physics[metric].iloc[0] == pytest.approx(
                compared[f"{metric}_physics"], abs=1e-9
            ), metric
        assert physics["short_period_wn_rad_s"].iloc[0] == pytest.approx(
            compared["short_period_wn_rad_s_physics"], rel=1e-3
        )


def test_renewing_the_network_side_swaps_in_other_networks(more_thrust):
    """renew_network_side keeps the physics columns and recomputes the network ones: on the
    networks the frame was made with it gives the same trim throttle (1e-12); on the physics
    side's own models (5 % more thrust) every error is 0 to 1e-9 and no threshold is missed.
    A condition it was not given is refused by name."""
    truth = _models(thrust=lambda c: THRUST_FACTOR * stand_ins.thrust(c))
    same = validation.renew_network_side(more_thrust, _models(), conditions=(CRUISE,))
    np.testing.assert_allclose(
        same["throttle_network"], more_thrust["throttle_network"], rtol=0, atol=1e-12
    )
    swapped = validation.renew_network_side(more_thrust, truth, conditions=(CRUISE,))
    physics = [c for c in more_thrust.columns if c.endswith("_physics")]
    pd.testing.assert_frame_equal(swapped[physics], more_thrust[physics])
    table = validation.error_table(swapped)
    assert (table["worst_abs"] < 1e-9).all()
    assert validation.threshold_misses(swapped) == {}
    with pytest.raises(ValueError, match=r"conditions \['cruise'\] are not among \[\]"):
        validation.renew_network_side(more_thrust, truth, conditions=())


def test_a_network_set_repeated_predicts_its_cases_stacked(designs):
    """_NetworkSet.repeat(k, n), as a physics-backed vehicle's central differences stack the
    cases: every output at k stacked copies of the n cases equals the n cases' predictions
    repeated k times, exactly."""
    vehicle = validation.network_vehicle(designs, _models(), CRUISE)
    networks, n, k = vehicle.aero.networks, len(designs), 3
    rng = np.random.default_rng(2)
    operating = {
        name: torch.as_tensor(rng.uniform(v.low, v.high, n), dtype=torch.float64)
        for name, v in design_space.OPERATING_VARIABLES.items()
    }
    stacked = {name: column.repeat(k) for name, column in operating.items()}
    repeated = networks.repeat(k, n)
    for output in ("CL", "CDi", "Cm", "Cn", "thrust", "gross_weight"):
        expected = networks.predict(output, operating, n).repeat(k)
        torch.testing.assert_close(
            repeated.predict(output, stacked, k * n), expected, rtol=0, atol=0
        )
