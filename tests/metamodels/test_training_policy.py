"""The training policy: the paper's trainer per output and the epoch caps of fast trainers."""

from types import SimpleNamespace

import pytest

from vehicle_assets.metamodels.outputs import OUTPUT_SOURCES
from vehicle_assets.metamodels.training_policy import (
    DYNAMIC_TRAINING_POLICY,
    DYNAMIC_VALUE_SEARCH,
    PAPER_TRAINING_POLICY,
    SearchBudget,
    TrainingPolicy,
    ValueSearch,
    training_profile,
)


def test_paper_trainers_and_cm_on_trainlm():
    """Paper ("Propulsion"): SCG for the aerodynamic and mass networks, trainbr for the engine
    deck; Cm on trainlm, whose budget is capped at 300 epochs while the others keep the run's."""
    policy = PAPER_TRAINING_POLICY
    assert [policy.algorithm(o) for o in ("CL", "empty_weight", "thrust", "sfc", "Cm")] == [
        "scg",
        "scg",
        "br",
        "br",
        "lm",
    ]
    assert policy.epochs("Cm", 3000) == 300 and policy.epochs("Cm", 40) == 40
    assert policy.epochs("thrust", 3000) == 3000 and policy.epochs("CL", 3000) == 3000


def test_seed_is_fixed_per_output():
    """Each output's search seed depends on its name only, so reruns train the same networks."""
    seeds = {o: TrainingPolicy.seed(o) for o in ("CL", "CDi", "Cm", "thrust")}
    assert seeds == {o: PAPER_TRAINING_POLICY.seed(o) for o in seeds}
    assert len(set(seeds.values())) == len(seeds)
    assert all(0 <= s < 100_000 for s in seeds.values())


def test_unknown_algorithm_is_refused():
    with pytest.raises(ValueError, match=r"unknown training algorithms \['adam'\]"):
        TrainingPolicy(algorithm_by_output={"CL": "adam"})


PAPER_SCALE = SimpleNamespace(nh_start=4, nh_step=4, nh_max=40, repeats=3, retrains=10)
SMOKE_SCALE = SimpleNamespace(nh_start=4, nh_step=4, nh_max=12, repeats=1, retrains=2)
"""The paper and smoke scale profiles' Nh searches (orchestration.scale.PROFILES)."""


def test_the_paper_profile_is_the_papers_search_for_every_output():
    """`paper` overrides no search: every output runs the scale profile's grid with the paper's
    trainer (SCG, trainbr for the engine deck, trainlm for Cm) and the run's 3,000 epochs."""
    policy = training_profile("paper")
    assert policy is PAPER_TRAINING_POLICY and policy == TrainingPolicy()
    assert dict(policy.value_search) == {} and policy.structured_outputs == ()
    for output in OUTPUT_SOURCES:
        assert policy.search(output) is None and policy.search(output, PAPER_SCALE) is None
        paper_algorithm = {"thrust": "br", "sfc": "br", "Cm": "lm"}.get(output, "scg")
        assert policy.algorithm(output) == paper_algorithm
        assert policy.epochs(output, 3000) == (300 if output == "Cm" else 3000)


def test_the_dynamic_profile_uses_its_value_search_per_output():
    """`dynamic` trains each value output with its own trainer, epochs and Nh grid at paper
    scale (CDi on trainlm over Nh 8 to 32, trained on the flight-region cases too); the
    structured outputs (the lateral ones, CL and Cm) keep their structured search; a smoke run
    keeps its smaller grid."""
    policy = training_profile("dynamic")
    assert dict(policy.value_search) == dict(DYNAMIC_VALUE_SEARCH)
    assert set(policy.value_search) == set(OUTPUT_SOURCES) - set(policy.structured_outputs)
    assert {o for o, v in policy.value_search.items() if v.algorithm == "lm"} == (
        set(policy.value_search) - {"thrust"}
    )
    assert policy.algorithm("thrust") == "br" and policy.epochs("thrust", 3000) == 3000
    assert policy.epochs("sfc", 3000) == 1000 and policy.epochs("Ixx", 3000) == 100
    for output, chosen in DYNAMIC_VALUE_SEARCH.items():
        assert policy.algorithm(output) == chosen.algorithm
        assert policy.search(output, PAPER_SCALE) == chosen.search
        assert policy.search(output, SMOKE_SCALE) is None
        expected = chosen.epochs or {"lm": 300}.get(chosen.algorithm, 3000)
        assert policy.epochs(output, 3000) == min(3000, expected)
        assert policy.epochs(output, 40) == 40
    assert {"CL", "Cm"} <= set(policy.structured_outputs)
    grid = SearchBudget(nh_start=8, nh_step=8, nh_max=32, repeats=1, retrains=5)
    assert policy.search("CDi", PAPER_SCALE) == grid and policy.epochs("CDi", 3000) == 300
    assert PAPER_TRAINING_POLICY.search("CDi", PAPER_SCALE) is None
    assert PAPER_TRAINING_POLICY.algorithm("CDi") == "scg"
    for output in policy.structured_outputs:
        assert policy.search(output, PAPER_SCALE) == policy.structured_search


def test_a_value_search_for_a_structured_output_or_an_unknown_trainer_is_refused():
    budget = SearchBudget(nh_start=8, nh_step=8, nh_max=24, repeats=1, retrains=3)
    with pytest.raises(ValueError, match=r"structured outputs \['CY'\] cannot have a value_search"):
        TrainingPolicy(structured_outputs=("CY",), value_search={"CY": ValueSearch("lm", budget)})
    with pytest.raises(ValueError, match=r"unknown training algorithms \['adam'\]"):
        TrainingPolicy(value_search={"CDi": ValueSearch("adam", budget)})
    with pytest.raises(ValueError, match="epochs must be >= 1"):
        ValueSearch("lm", budget, epochs=0)


def test_only_the_dynamic_profiles_structured_terms_and_drag_retrain_in_float32():
    """The paper's networks retrain in float64; the dynamic profile's structured terms, CDi and
    CDf in float32, its other value networks in float64; an unknown precision is refused by
    name. Only the dynamic profile reuses its searches' networks, for those outputs alone."""
    for output in OUTPUT_SOURCES:
        assert PAPER_TRAINING_POLICY.retrain_precision(output) == "float64"
        assert not PAPER_TRAINING_POLICY.reuses_search(output)
        single = DYNAMIC_TRAINING_POLICY.structured(output) or output in ("CDi", "CDf")
        expected = "float32" if single else "float64"
        assert DYNAMIC_TRAINING_POLICY.retrain_precision(output) == expected
        assert DYNAMIC_TRAINING_POLICY.reuses_search(output) == single
    assert {"CY", "Cl", "Cn", "CL", "Cm"} <= {
        o for o in OUTPUT_SOURCES if DYNAMIC_TRAINING_POLICY.retrain_precision(o) == "float32"
    }
    with pytest.raises(ValueError, match="structured_retrain_precision 'float16'"):
        TrainingPolicy(structured_retrain_precision="float16")


def test_value_retrain_precision_and_reuse_are_checked_by_name():
    """A value output's retrain precision is the one named (float64 unnamed); an unknown
    precision or output, or a structured output, is refused by name; reuse is per output."""
    policy = TrainingPolicy(
        structured_outputs=("CY",),
        value_retrain_precision={"CDi": "float32"},
        reuse_search_outputs=("CY",),
    )
    assert policy.retrain_precision("CDi") == "float32"
    assert policy.retrain_precision("CDf") == "float64"
    assert policy.reuses_search("CY") and not policy.reuses_search("CDi")
    with pytest.raises(ValueError, match=r"value_retrain_precision \{'CDi': 'float16'\}"):
        TrainingPolicy(value_retrain_precision={"CDi": "float16"})
    with pytest.raises(
        ValueError, match=r"value_retrain_precision names unknown outputs \['CDI'\]"
    ):
        TrainingPolicy(value_retrain_precision={"CDI": "float32"})
    with pytest.raises(ValueError, match=r"names structured outputs \['CY'\]"):
        TrainingPolicy(structured_outputs=("CY",), value_retrain_precision={"CY": "float32"})
    with pytest.raises(ValueError, match=r"reuse_search_outputs names unknown outputs \['cy'\]"):
        TrainingPolicy(reuse_search_outputs=("cy",))


def test_only_the_dynamic_profile_adds_flight_region_cases_and_the_longitudinal_train_on_them():
    """`dynamic` adds 30 % to the longitudinal Table 1 sample in the flight regions (1,050 at
    the paper's 3,500 cases) and only the longitudinal outputs train on them; the paper's
    profile adds none."""
    policy = DYNAMIC_TRAINING_POLICY
    assert policy.flight_region_cases("longitudinal_aero", 3500) == 1050
    assert policy.flight_region_cases("lateral_aero", 3500) == 0
    assert PAPER_TRAINING_POLICY.flight_region_cases("longitudinal_aero", 3500) == 0
    assert [o for o in OUTPUT_SOURCES if policy.trains_on_flight_region(o)] == ["CL", "CDi", "Cm"]
    assert not any(PAPER_TRAINING_POLICY.trains_on_flight_region(o) for o in OUTPUT_SOURCES)
    with pytest.raises(ValueError, match=r"flight_region_share \{'longitudinal_aero': 1.5\}"):
        TrainingPolicy(flight_region_share={"longitudinal_aero": 1.5})


def test_only_the_dynamic_profiles_cdi_trains_on_clean_cruise_cases():
    """`dynamic` adds 15 % to the longitudinal Table 1 sample in clean cruise (525 at the paper's
    3,500 cases, at least one at any size) and only CDi trains on them (CL's and Cm's training
    sets are those without them); the paper's profile adds none; a share outside [0, 1] is
    refused by name."""
    policy = DYNAMIC_TRAINING_POLICY
    assert policy.clean_cruise_cases("longitudinal_aero", 3500) == 525
    assert policy.clean_cruise_cases("longitudinal_aero", 3) == 1
    assert policy.clean_cruise_cases("lateral_aero", 3500) == 0
    assert PAPER_TRAINING_POLICY.clean_cruise_cases("longitudinal_aero", 3500) == 0
    assert [o for o in OUTPUT_SOURCES if policy.trains_on_clean_cruise(o)] == ["CDi"]
    with pytest.raises(ValueError, match=r"clean_cruise_share \{'longitudinal_aero': -0.1\}"):
        TrainingPolicy(clean_cruise_share={"longitudinal_aero": -0.1})


def test_only_the_dynamic_profiles_cm_base_term_learns_its_slopes():
    """Cm's base term trains on its alpha and Mach slopes in the dynamic profile (weight 0.003),
    in the clean cruise flight region only (design_space.FLIGHT_REGIONS' first longitudinal
    region, on the base term's inputs), CL's and every paper network on values only; a weight for
    an output without a base term, or a weight that is NaN or negative, is refused by name."""
    from vehicle_assets.design_space import FLIGHT_REGIONS

    weights = {o: DYNAMIC_TRAINING_POLICY.base_slope_weight(o) for o in OUTPUT_SOURCES}
    assert {o: w for o, w in weights.items() if w} == {"Cm": 0.003}
    cruise = FLIGHT_REGIONS["longitudinal_aero"][0]
    region = DYNAMIC_TRAINING_POLICY.base_slope_region("Cm")
    assert region == {k: cruise[k] for k in ("mach", "alpha_deg", "flap_deg")}
    assert not set(region) - set(DYNAMIC_TRAINING_POLICY.inputs("Cm"))
    assert not any(PAPER_TRAINING_POLICY.base_slope_weight(o) for o in OUTPUT_SOURCES)
    for bad in ({"CY": 0.1}, {"Cm": float("nan")}, {"Cm": -0.1}):
        with pytest.raises(ValueError, match=r"structured_base_slope_weight \{'C"):
            TrainingPolicy(structured_base_slope_weight=bad)


def test_a_base_slope_region_is_checked():
    """A base term's slope region needs a slope weight for that output and finite bounds with
    low < high; without one the slopes count at every case."""
    assert PAPER_TRAINING_POLICY.base_slope_region("Cm") is None
    region = {"mach": (0.5, 0.9)}
    policy = TrainingPolicy(
        structured_base_slope_weight={"Cm": 0.03}, structured_base_slope_region={"Cm": region}
    )
    assert policy.base_slope_region("Cm") == region and policy.base_slope_region("CL") is None
    with pytest.raises(ValueError, match="names 'CL', whose base term learns no slopes"):
        TrainingPolicy(
            structured_base_slope_weight={"Cm": 0.03}, structured_base_slope_region={"CL": region}
        )
    for bounds in ((0.9, 0.5), (0.5, float("nan")), (0.5,)):
        with pytest.raises(ValueError, match=r"of Cm: mach bounds .* low < high"):
            TrainingPolicy(
                structured_base_slope_weight={"Cm": 0.03},
                structured_base_slope_region={"Cm": {"mach": bounds}},
            )


def test_the_dynamic_profiles_mean_champions():
    """Cm's and the lateral coefficients' champions (structured) and CDi's (a value output) are
    the mean of their retrains in the dynamic profile (the others and every paper network the
    best retrain); a structured mean for an output that is not structured, or a value mean for
    one that is, is refused by name."""
    means = [o for o in OUTPUT_SOURCES if DYNAMIC_TRAINING_POLICY.champion(o) == "mean"]
    assert sorted(means) == ["CDi", "CY", "Cl", "Cm", "Cn"]
    assert all(PAPER_TRAINING_POLICY.champion(o) == "best" for o in OUTPUT_SOURCES)
    with pytest.raises(ValueError, match=r"structured_mean_outputs \['CDi'\] are not structured"):
        TrainingPolicy(structured_outputs=("Cm",), structured_mean_outputs=("CDi",))
    with pytest.raises(ValueError, match=r"value_mean_outputs \['Cm'\] are structured outputs"):
        TrainingPolicy(structured_outputs=("Cm",), value_mean_outputs=("Cm",))


def test_only_the_dynamic_profiles_cdi_is_fitted_to_its_fourth_root():
    """CDi's value networks fit CDi ** (1/4) in the dynamic profile; every other output, and every
    paper network, its values. An unknown transform, or one on a structured or slope-weighted
    output (whose terms and slopes are of the untransformed output), is refused by name."""
    transformed = {
        o: DYNAMIC_TRAINING_POLICY.output_transform(o)
        for o in OUTPUT_SOURCES
        if DYNAMIC_TRAINING_POLICY.output_transform(o) != "identity"
    }
    assert transformed == {"CDi": "fourth_root"}
    assert all(PAPER_TRAINING_POLICY.output_transform(o) == "identity" for o in OUTPUT_SOURCES)
    with pytest.raises(ValueError, match=r"output_transforms: CDi's 'cube' is not one of"):
        TrainingPolicy(output_transforms={"CDi": "cube"})
    with pytest.raises(ValueError, match=r"output_transforms \['Cm'\]: a structured"):
        TrainingPolicy(structured_outputs=("Cm",), output_transforms={"Cm": "sqrt"})
    with pytest.raises(ValueError, match=r"output_transforms \['CDi'\]: a structured or slope"):
        TrainingPolicy(slope_weight_by_output={"CDi": 0.1}, output_transforms={"CDi": "log"})


def test_only_the_dynamic_profiles_lateral_terms_train_through_numpy_s_blas():
    """The dynamic profile's CY, Cl and Cn terms get trainlm's `blas` option (their float32
    Gram and solve through numpy's BLAS and scipy's LAPACK); no other output of either profile
    does; an output whose trainer is not trainlm or trainbr is refused by name."""
    for output in OUTPUT_SOURCES:
        assert PAPER_TRAINING_POLICY.trainer_options(output) == {}
        expected = {"blas": True} if output in ("CY", "Cl", "Cn") else {}
        assert DYNAMIC_TRAINING_POLICY.trainer_options(output) == expected
    with pytest.raises(ValueError, match=r"blas_outputs \['CY'\] are not trained by trainlm"):
        TrainingPolicy(blas_outputs=("CY",))  # the paper's CY: SCG
