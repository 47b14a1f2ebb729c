"""Your own aircraft from a TOML file: Table 1 is the shipped default, configs reach the design
space, bad configs are refused before anything runs, and an A320-class example builds."""

import os
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from vehicle_assets import aircraft, cli, design_space
from vehicle_assets.orchestration.aircraft import (
    AircraftResource,
    combined_code_version,
    config_code_version,
    config_from,
)
from vehicle_assets.orchestration.resources import ScaleResource
from vehicle_assets.orchestration.scale import PROFILES
from vehicle_assets.physics import geometry, sizing

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TABLE1 = EXAMPLES / "table1_150pax.toml"
A320 = EXAMPLES / "a320_class.toml"


def test_the_built_in_default_is_the_table1_example_file_exactly():
    default, shipped = aircraft.default(), aircraft.load(TABLE1)
    assert shipped.airplane == default.airplane
    assert shipped.digest == default.digest
    assert all(shipped.scaled(p) == p for p in PROFILES.values())
    plane = default.airplane
    assert plane.baseline == design_space.baseline()
    assert plane.fixed == {n: p.value for n, p in design_space.FIXED_PARAMETERS.items()}
    assert plane.design_ranges == {
        n: (v.low, v.high) for n, v in design_space.DESIGN_VARIABLES.items()
    }
    assert plane.mission == asdict(sizing.Mission())
    assert plane.engine_deck == "turbofan_28k"


def test_applied_config_reaches_the_design_space_and_is_restored():
    config = aircraft.load(A320)
    before = design_space.current_airplane()
    with aircraft.applied(config):
        assert design_space.fixed("fuselage_length_ft") == 123.2
        assert geometry.fuselage().length_ft == 123.2
        assert design_space.baseline()["wing_span_ft"] == 111.3
        assert design_space.DESIGN_VARIABLES["wing_tip_chord_ft"].low == 2.5
        assert aircraft.active() is config
        design_space.validate(design_space.baseline())  # 2.86 ft tip chord allowed here
    assert design_space.current_airplane() == before
    with pytest.raises(design_space.DesignSpaceError, match="wing_tip_chord_ft = 2.86"):
        design_space.validate(config.airplane.baseline)
    with pytest.raises(RuntimeError), aircraft.applied(config):
        raise RuntimeError("a failing step")
    assert design_space.fixed("fuselage_length_ft") == 125.0


def test_sample_sizes_of_a_config_reach_the_scale_resource(tmp_path):
    path = tmp_path / "bigger.toml"
    path.write_text("[sample_sizes.smoke]\nsizing_cases = 160\n")
    with aircraft.applied(aircraft.load(path)):
        assert ScaleResource(profile_name="smoke").profile().sizing_cases == 160
        assert ScaleResource(profile_name="paper").profile() == PROFILES["paper"]
    assert ScaleResource(profile_name="smoke").profile().sizing_cases == 150


def test_another_airplane_has_another_code_version_and_a_respelt_file_the_same(tmp_path):
    respelt = tmp_path / "respelt.toml"
    respelt.write_text('name = "mine"\n[fixed]\nengines = 2.0\n[baseline]\nwing_span_ft = 112\n')
    default = config_code_version(aircraft.default())
    assert config_code_version(aircraft.load(respelt)) == default
    assert config_code_version(aircraft.load(A320)) != default
    assert combined_code_version("abc", aircraft.default()) == f"abc+{default}"


BAD = {
    "unknown key": ("wingspan = 120\n", "config.wingspan is not a known key"),
    "unknown variable": ("[design_variables]\nwing_area_ft2 = [1, 2]\n", "wing_area_ft2"),
    "low above high": (
        "[design_variables]\nwing_span_ft = [140.0, 100.0]\n",
        r"design_variables.wing_span_ft = \[140, 100\]: low must not exceed high",
    ),
    "baseline outside": (
        "[baseline]\nwing_span_ft = 150.0\n",
        r"baseline.wing_span_ft = 150 is outside design_variables.wing_span_ft = \[100, 140\]",
    ),
    "narrowed range leaves the baseline out": (
        "[design_variables]\nwing_span_ft = [120.0, 140.0]\n",
        r"baseline.wing_span_ft = 112 is outside .*\[120, 140\]",
    ),
    "missing deck": ('engine_deck = "no_such_deck.csv"\n', "engine_deck = 'no_such_deck.csv'"),
    "negative fuselage": (
        "[fixed]\nfuselage_length_ft = -125.0\n",
        "fixed.fuselage_length_ft = -125 must be a length > 0 ft",
    ),
    "three engines": ("[fixed]\nengines = 3\n", "fixed.engines = 3 must be 2 or 4"),
    "not a number": ('[fixed]\nwing_z_ft = "low"\n', "fixed.wing_z_ft = 'low' is not a number"),
    "mission out of range": (
        "[mission]\nrange_nmi = 20000.0\n",
        r"mission.range_nmi = 20000.0 is outside the allowed range \[100, 8000\]",
    ),
    "mission passengers differ": ("[mission]\npassengers = 180\n", "fixed.passengers = 150"),
    "sample size not an integer": (
        "[sample_sizes.smoke]\nsizing_cases = 10.5\n",
        "sample_sizes.smoke.sizing_cases = 10.5 must be a positive integer",
    ),
    "unknown profile": ("[sample_sizes.huge]\naero_cases = 5\n", "sample_sizes.huge"),
    "not TOML": ("[fixed\n", "not valid TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_config_is_refused_with_the_key_its_value_and_the_rule(tmp_path, case):
    text, message = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(aircraft.AircraftConfigError, match=message) as refused:
        aircraft.load(path)
    assert str(path) in str(refused.value)


def test_a_split_larger_than_its_cases_is_refused_by_the_cli_before_anything_runs(
    tmp_path, monkeypatch, capsys
):
    path = tmp_path / "split.toml"
    path.write_text("[sample_sizes.smoke]\nsizing_cases = 100\n")  # 115 + 30 mass cases
    home = tmp_path / "state"
    monkeypatch.setenv("VEHICLE_ASSETS_HOME", str(home))
    monkeypatch.setattr(cli, "rebuild", lambda *a: pytest.fail("a refused config ran"))
    with pytest.raises(SystemExit) as stopped:
        cli.main(["rebuild", "--scale", "smoke", "--config", str(path)])
    assert stopped.value.code == 2
    assert "mass_train + mass_validation = 145 exceeds sizing_cases = 100" in (
        capsys.readouterr().err
    )
    assert not home.exists()


def test_every_asset_that_depends_on_the_airplane_requires_the_aircraft_resource():
    from vehicle_assets.definitions import defs

    graph = defs.resolve_asset_graph()
    free = [
        key.to_user_string()
        for key in graph.get_all_asset_keys()
        if "aircraft" not in graph.get(key).assets_def.required_resource_keys
    ]
    # networks and response surfaces fit the training sets they are given, whatever the airplane,
    # and the calibrated error model the validation's residuals
    fitted = ("network_", "response_surface_", "calibrated_error_model")
    assert free and all(k.startswith(fitted) for k in free)


def test_the_a320_example_reaches_sampling_sizing_and_a_network(tmp_path, monkeypatch):
    """The smallest subset that proves it: sizing cases drawn in the config's ranges, sized with
    its fuselage, and the empty-weight training set, response surface and network trained and
    registered on them (smoke scale)."""
    from dagster import AssetKey, DagsterInstance, materialize

    from vehicle_assets.orchestration.assets import design, disciplines, metamodels
    from vehicle_assets.orchestration.io_managers import AssetStorage
    from vehicle_assets.orchestration.resources import MLflowTracking, TrainingResource

    monkeypatch.setenv("VEHICLE_ASSETS_HOME", str(tmp_path))
    config = aircraft.load(A320)
    networks = [a for a in metamodels.ALL if a.key.path[-1].endswith("_empty_weight")]
    resources = {
        "io_manager": AssetStorage(),
        "scale": ScaleResource(profile_name="smoke"),
        "mlflow": MLflowTracking(),
        "aircraft": AircraftResource(path=str(A320)),
        "training": TrainingResource(),
    }
    with DagsterInstance.ephemeral() as instance:
        result = materialize(
            [design.sizing_cases, disciplines.sizing_runs, *networks],
            instance=instance,
            resources=resources,
        )
        assert result.success
        recorded = instance.get_latest_materialization_event(AssetKey("sizing_cases"))
        metadata = recorded.asset_materialization.metadata
        assert metadata["aircraft_config_digest"].value == config.digest
    cases = result.output_for_node("sizing_cases")
    tip = cases["wing_tip_chord_ft"]
    # the A320's range is [2.5, 7.5] ft; Table 1's starts at 3.0: 150 draws all above 3.0 would
    # have a probability of 0.9^150 = 1e-7
    assert tip.between(2.5, 7.5).all() and (tip < 3.0).any()
    runs = result.output_for_node("sizing_runs")
    assert runs["valid"].mean() > 0.5
    valid = runs[runs["valid"] & (runs["wing_tip_chord_ft"] >= 3.0)].head(3)
    table1 = sizing.size_batch(valid[list(design_space.DESIGN_VARIABLES)])
    # the A320's 123.2 x 13.0 ft fuselage against Table 1's 125 x 12.5 ft: another fuselage weight
    a320_fuselage = valid["fuselage_weight_lb"].to_numpy()
    assert np.all(np.abs(a320_fuselage / table1["fuselage_weight_lb"].to_numpy() - 1) > 1e-3)
    network = result.output_for_node("network_empty_weight")
    assert network


def test_rebuild_config_points_the_run_at_the_checked_file(tmp_path, monkeypatch):
    seen = {}
    monkeypatch.setenv("VEHICLE_ASSETS_CONFIG", "")  # restored (removed) after the test
    monkeypatch.setattr(
        cli, "rebuild", lambda job, scale, *rest: seen.update(job=job, scale=scale) or 0
    )
    assert cli.main(["rebuild", "--scale", "smoke", "--config", str(A320)]) == 0
    assert seen == {"job": "full_rebuild", "scale": "smoke"}
    assert os.environ["VEHICLE_ASSETS_CONFIG"] == str(A320.resolve())
    assert config_from().digest == aircraft.load(A320).digest


def test_a_bad_run_config_fails_before_any_asset_runs_and_leaves_the_state_alone(tmp_path):
    from dagster import DagsterInstance, materialize

    from vehicle_assets.orchestration.assets import design
    from vehicle_assets.orchestration.io_managers import AssetStorage

    bad = tmp_path / "bad.toml"
    bad.write_text("[fixed]\nfuselage_length_ft = -1.0\n")
    data = tmp_path / "data"
    data.mkdir()
    (data / "sizing_cases.parquet").write_bytes(b"an existing state's value")
    with DagsterInstance.ephemeral() as instance:
        result = materialize(
            [design.sizing_cases],
            instance=instance,
            resources={
                "io_manager": AssetStorage(base_dir=str(data)),
                "scale": ScaleResource(profile_name="smoke"),
                "aircraft": AircraftResource(path=str(bad)),
            },
            raise_on_error=False,
        )
    assert not result.success
    failures = [e for e in result.all_events if e.is_failure]
    assert any("fixed.fuselage_length_ft = -1" in str(e.event_specific_data) for e in failures)
    assert (data / "sizing_cases.parquet").read_bytes() == b"an existing state's value"


def test_an_airplane_that_never_cruises_clean_gets_no_clean_cruise_cases(tmp_path, monkeypatch):
    """An airplane whose flaps never retract (flap 5-30 deg) has no clean cruise: the
    longitudinal cases carry no clean-cruise case, and the asset's metadata says why with the
    variable and its range, while the Table 1 sample and the flight-region cases (the cruise
    region clipped to flap 5 to 2 deg is left out, the approach one kept) still come (smoke
    scale)."""
    from dagster import AssetKey, DagsterInstance, materialize

    from vehicle_assets.metamodels.training_policy import DYNAMIC_TRAINING_POLICY
    from vehicle_assets.orchestration.assets import design
    from vehicle_assets.orchestration.io_managers import AssetStorage
    from vehicle_assets.orchestration.resources import TrainingResource

    monkeypatch.setenv("VEHICLE_ASSETS_HOME", str(tmp_path))
    config = tmp_path / "flapped.toml"
    config.write_text(
        'name = "always flapped"\n[operating_variables]\nflap_deg = [5.0, 30.0]\n',
        encoding="utf-8",
    )
    resources = {
        "io_manager": AssetStorage(),
        "scale": ScaleResource(profile_name="smoke"),
        "aircraft": AircraftResource(path=str(config)),
        "training": TrainingResource(),
    }
    with DagsterInstance.ephemeral() as instance:
        result = materialize(
            [design.longitudinal_aero_cases], instance=instance, resources=resources
        )
        assert result.success
        event = instance.get_latest_materialization_event(AssetKey("longitudinal_aero_cases"))
        metadata = event.asset_materialization.metadata
    cases = result.output_for_node("longitudinal_aero_cases")
    n = PROFILES["smoke"].aero_cases
    regions = DYNAMIC_TRAINING_POLICY.flight_region_cases("longitudinal_aero", n)
    assert len(cases) == n + regions
    assert (cases["case_id"] < design_space.CLEAN_CRUISE_CASE_ID_START).all()
    assert cases["flap_deg"].between(5.0, 30.0).all()
    assert metadata["clean_cruise_cases"].value == 0
    assert "flap_deg region (0.0, 0.0) against allowed [5.0, 30.0]" in (
        metadata["clean_cruise_skipped"].value
    )
