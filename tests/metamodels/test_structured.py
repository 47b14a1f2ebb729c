"""Structured metamodels: terms that are networks times antisymmetric inputs, and (CL, Cm) a
base network plus terms in elevator and pitch rate."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from vehicle_assets.design_space import METAMODEL_INPUTS, sample_cases
from vehicle_assets.metamodels.datasets import SPLIT, TARGET, TARGET_AT_ZERO, slope_column
from vehicle_assets.metamodels.model import ModelIntegrityError
from vehicle_assets.metamodels.outputs import ANTISYMMETRIC_INPUTS
from vehicle_assets.metamodels.structured import (
    BASE,
    StructuredModel,
    has_base,
    load_any,
    multipliers,
    slope_region_mask,
    structured_search,
    structured_training_set,
    symmetric_inputs,
    term_name,
)
from vehicle_assets.metamodels.trainers import TrainingDataWarning

DERIVATIVE_SCALE = {
    "beta_deg": 2e-3,
    "aileron_deg": -1e-4,
    "rudder_deg": -2e-3,
    "p_hat": -0.03,
    "r_hat": -0.2,
}


def _derivatives(frame: pd.DataFrame) -> dict[str, np.ndarray]:
    """Known smooth stability derivatives of the design and condition: Cn_beta grows with the
    fin's span and falls with alpha (a fin-and-wing caricature), the others scale with the fin."""
    fin = frame["vtail_span_ft"].to_numpy() / 25.0
    alpha = np.radians(frame["alpha_deg"].to_numpy())
    mach = frame["mach"].to_numpy()
    shape = fin * (1.0 + 0.3 * np.sin(2 * alpha)) / np.sqrt(1.0 - mach**2)
    return {k: scale * shape for k, scale in DERIVATIVE_SCALE.items()}


def _training_set(n: int, seed: int) -> pd.DataFrame:
    cases = sample_cases("lateral_aero", n, seed=seed)
    frame = cases[METAMODEL_INPUTS["Cn"]].astype(float).reset_index(drop=True)
    slopes = _derivatives(frame)
    frame[TARGET] = sum(slopes[k] * frame[k].to_numpy() for k in ANTISYMMETRIC_INPUTS)
    for k, values in slopes.items():
        frame[slope_column(k)] = values
    frame["case_id"] = np.arange(n)
    frame[SPLIT] = np.where(np.arange(n) < int(0.8 * n), "train", "validation")
    return frame


@pytest.fixture(scope="module")
def fitted():
    frame = _training_set(400, seed=11)
    return structured_search(
        "Cn",
        frame,
        seed=lambda name: 7,
        nh_start=4,
        nh_step=4,
        nh_max=8,
        repeats=1,
        retrains=2,
        epochs=60,
        algorithm="lm",
    )


def test_terms_are_the_antisymmetric_inputs():
    assert multipliers("Cn") == list(ANTISYMMETRIC_INPUTS)
    inputs = symmetric_inputs("Cn")
    assert not set(inputs) & set(ANTISYMMETRIC_INPUTS)
    assert {"mach", "alpha_deg", "flap_deg", "elevator_deg", "vtail_span_ft"} <= set(inputs)


def test_structured_model_is_zero_in_symmetric_flight_and_recovers_the_derivatives(fitted):
    """The model vanishes at beta = p = r = aileron = rudder = 0 (to 1e-15), and its slope with
    respect to beta there, taken by autograd as the dynamic model takes it, matches the known
    Cn_beta within 2 % RMS on fresh cases."""
    model = fitted.best
    fresh = _training_set(200, seed=12)
    symmetric = fresh[model.input_names].copy()
    for k in ANTISYMMETRIC_INPUTS:
        symmetric[k] = 0.0
    assert np.abs(model.predict(symmetric)).max() < 1e-15
    x = torch.as_tensor(symmetric.to_numpy(float)).requires_grad_(True)
    (grad,) = torch.autograd.grad(model.predict_torch(x).sum(), x)
    slope = grad[:, model.input_names.index("beta_deg")].numpy()
    truth = _derivatives(fresh)["beta_deg"]
    assert np.sqrt(np.mean((slope - truth) ** 2)) / np.sqrt(np.mean(truth**2)) < 0.02
    assert len(fitted.ensemble) == 2


def test_structured_model_round_trips_and_refuses_tampering(fitted, tmp_path):
    model = fitted.best
    folder = model.save(tmp_path / "model")
    loaded = load_any(folder)
    assert isinstance(loaded, StructuredModel)
    X = _training_set(50, seed=13)[model.input_names]
    assert np.array_equal(loaded.predict(X), model.predict(X))
    structure = folder / "structure.json"
    document = json.loads(structure.read_text())
    document["terms"]["dCn_dbeta_deg"] = "rudder_deg"
    structure.write_text(json.dumps(document))
    with pytest.raises(ModelIntegrityError, match="structure.json"):
        load_any(folder)


LONGITUDINAL = ("elevator_deg", "q_hat")


def _longitudinal_terms(frame: pd.DataFrame) -> dict[str, np.ndarray]:
    """A known base term and elevator and pitch-rate derivatives of the design and condition:
    lift grows with alpha and the tail's span, the elevator's power with the tail's span."""
    tail = frame["htail_span_ft"].to_numpy() / 40.0
    alpha = np.radians(frame["alpha_deg"].to_numpy())
    mach = frame["mach"].to_numpy()
    return {
        "1": 0.3 + 5.0 * alpha * (1.0 + 0.3 * mach) + 0.2 * tail * np.cos(alpha),
        "elevator_deg": 0.01 * tail / np.sqrt(1.0 - mach**2),
        "q_hat": 8.0 * tail * (1.0 + 0.2 * np.sin(alpha)),
    }


def _longitudinal_set(n: int, seed: int) -> pd.DataFrame:
    cases = sample_cases("longitudinal_aero", n, seed=seed)
    frame = cases[METAMODEL_INPUTS["CL"]].astype(float).reset_index(drop=True)
    terms = _longitudinal_terms(frame)
    frame[TARGET] = terms["1"] + sum(terms[k] * frame[k].to_numpy() for k in LONGITUDINAL)
    for k in LONGITUDINAL:
        frame[slope_column(k)] = terms[k]
    frame[TARGET_AT_ZERO] = terms["1"]
    frame["case_id"] = np.arange(n)
    frame[SPLIT] = np.where(np.arange(n) < int(0.8 * n), "train", "validation")
    return frame


@pytest.fixture(scope="module")
def longitudinal():
    return structured_search(
        "CL",
        _longitudinal_set(400, seed=21),
        seed=lambda name: 5,
        nh_start=4,
        nh_step=4,
        nh_max=8,
        repeats=1,
        retrains=1,
        epochs=60,
        algorithm="lm",
    )


def test_longitudinal_terms_are_a_base_and_the_elevator_and_pitch_rate():
    assert multipliers("CL") == list(LONGITUDINAL) == multipliers("Cm")
    assert has_base("CL") and has_base("Cm") and not has_base("Cn")
    assert set(symmetric_inputs("CL")) == set(METAMODEL_INPUTS["CL"]) - set(LONGITUDINAL)
    assert term_name("CL", BASE) == "CL_0"


def test_longitudinal_model_is_its_base_plus_its_terms(longitudinal):
    """predict = C0 + D_elevator * elevator + D_q * q_hat (to 1e-12); the autograd slopes by
    elevator and q_hat, as the dynamic model takes them, are the term networks (to 1e-10); the
    base term learned the value at elevator = q = 0 (within 3 % RMS of its spread on fresh
    cases, from a 320-case training set)."""
    model = longitudinal.best
    assert list(model.terms) == ["CL_0", "dCL_delevator_deg", "dCL_dq_hat"]
    fresh = _longitudinal_set(200, seed=22)
    X = fresh[model.input_names]
    terms = model.term_values(X)
    expected = terms["CL_0"] + sum(
        terms[term_name("CL", k)] * X[k].to_numpy() for k in LONGITUDINAL
    )
    np.testing.assert_allclose(model.predict(X), expected, rtol=0, atol=1e-12)
    x = torch.as_tensor(X.to_numpy(float)).requires_grad_(True)
    (grad,) = torch.autograd.grad(model.predict_torch(x).sum(), x)
    np.testing.assert_allclose(
        model.predict_torch(x).detach().numpy(), model.predict(X), rtol=0, atol=1e-10
    )
    for k in LONGITUDINAL:
        got = grad[:, model.input_names.index(k)].numpy()
        np.testing.assert_allclose(got, terms[term_name("CL", k)], rtol=0, atol=1e-10)
    truth = _longitudinal_terms(fresh)["1"]
    rms = np.sqrt(np.mean((terms["CL_0"] - truth) ** 2))
    assert rms / np.std(truth) < 0.03


def test_longitudinal_model_round_trips(longitudinal, tmp_path):
    model = longitudinal.best
    loaded = load_any(model.save(tmp_path / "model"))
    assert isinstance(loaded, StructuredModel)
    assert loaded.term_multipliers["CL_0"] == BASE
    X = _longitudinal_set(50, seed=23)[model.input_names]
    assert np.array_equal(loaded.predict(X), model.predict(X))


def test_base_target_is_the_value_at_zero_or_the_residual():
    """'at_zero' takes TARGET_AT_ZERO; 'residual' the value less the slope terms, which for an
    exactly linear coefficient is the same to 1e-12; an unknown choice is refused by name."""
    frame = _longitudinal_set(40, seed=24)
    at_zero = structured_training_set(frame, BASE, "CL", "at_zero")
    residual = structured_training_set(frame, BASE, "CL", "residual")
    assert not set(LONGITUDINAL) & set(at_zero.columns)
    np.testing.assert_allclose(at_zero[TARGET], frame[TARGET_AT_ZERO], rtol=0, atol=0)
    np.testing.assert_allclose(residual[TARGET], at_zero[TARGET], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="base_target 'mean'"):
        structured_training_set(frame, BASE, "CL", "mean")


def test_a_lateral_model_saved_before_base_terms_still_loads():
    """tests/metamodels/data/structured_lateral_v1: a Cn model saved by the lateral-only
    StructuredModel (no base term in its structure.json) loads and predicts what it predicted
    when it was saved (to 1e-15)."""
    folder = Path(__file__).parent / "data" / "structured_lateral_v1"
    saved = np.load(folder.with_name("structured_lateral_v1_predictions.npz"))
    model = load_any(folder)
    assert isinstance(model, StructuredModel) and BASE not in model.term_multipliers.values()
    np.testing.assert_allclose(model.predict(saved["X"]), saved["y"], rtol=0, atol=1e-15)


def test_base_term_takes_its_own_grid_and_its_slopes():
    """base_search widens the base term's Nh grid alone (the terms keep theirs), and
    base_slope_weight trains it on the alpha and Mach slopes too (its networks record the
    weight); a term network's does not."""
    frame = _longitudinal_set(120, seed=25)
    alpha, mach = frame["alpha_deg"].to_numpy(), frame["mach"].to_numpy()
    frame[slope_column("alpha_deg")] = np.radians(5.0) * (1.0 + 0.3 * mach) * np.ones_like(alpha)
    frame[slope_column("mach")] = 1.5 * np.radians(alpha)
    fit = structured_search(
        "CL",
        frame,
        seed=lambda name: 5,
        nh_start=2,
        nh_step=2,
        nh_max=2,
        repeats=1,
        retrains=1,
        epochs=5,
        algorithm="lm",
        base_slope_weight=0.1,
        base_search={"nh_max": 4, "nh_step": 2},
    )
    searched = {m: sorted(set(r.records["hidden"])) for m, r in fit.terms.items()}
    assert searched == {BASE: [2, 4], "elevator_deg": [2], "q_hat": [2]}
    assert fit.terms[BASE].best.info["slope_weight"] == 0.1
    assert "slope_weight" not in fit.terms["q_hat"].best.info


def test_base_slopes_in_a_region():
    """base_slope_region: the base term learns its slopes at the training cases inside the bounds
    only, and its validation slope error is taken there. A region holding every case trains the
    networks that no region does (to 1e-7: the two paths round differently); a region with no
    training case leaves the base term on its values, with a warning; one that names a column the
    set lacks is refused by name."""
    frame = _longitudinal_set(120, seed=25)
    alpha, mach = frame["alpha_deg"].to_numpy(), frame["mach"].to_numpy()
    frame[slope_column("alpha_deg")] = np.radians(5.0) * (1.0 + 0.3 * mach)
    frame[slope_column("mach")] = 1.5 * np.radians(alpha)
    grid = dict(nh_start=2, nh_step=2, nh_max=2, repeats=1, retrains=1, epochs=5, algorithm="lm")
    common = dict(seed=lambda name: 5, base_slope_weight=0.1, **grid)
    everywhere = structured_search("CL", frame, **common)
    whole = {"mach": (-1.0, 2.0)}
    explicit = structured_search("CL", frame, **common, base_slope_region=whole)
    for a, b in zip(everywhere.terms[BASE].ensemble, explicit.terms[BASE].ensemble, strict=True):
        np.testing.assert_allclose(a.W1, b.W1, rtol=0, atol=1e-7)
    assert slope_region_mask(frame, whole).all()
    cruise = {"mach": (0.5, 0.9), "flap_deg": (0.0, 20.0)}
    inside = slope_region_mask(frame, cruise)
    assert 0 < inside.sum() < len(frame)
    expected = (frame["mach"].between(0.5, 0.9) & frame["flap_deg"].between(0.0, 20.0)).to_numpy()
    np.testing.assert_array_equal(inside, expected)
    regional = structured_search("CL", frame, **common, base_slope_region=cruise)
    assert np.isfinite(regional.terms[BASE].records["val_slope_error"]).all()
    assert not np.allclose(
        regional.terms[BASE].ensemble[0].W1, everywhere.terms[BASE].ensemble[0].W1
    )
    with pytest.warns(TrainingDataWarning, match=r"no training case of CL lies in the base term's"):
        outside = structured_search("CL", frame, **common, base_slope_region={"mach": (5.0, 6.0)})
    assert "slope_weight" not in outside.terms[BASE].best.info
    with pytest.raises(ValueError, match="slope region names 'mahc', which is not a column"):
        structured_search("CL", frame, **common, base_slope_region={"mahc": (0.5, 0.9)})


def test_the_mean_champion_is_the_mean_of_the_retrains(tmp_path):
    """champion='mean': the returned model predicts the mean of the assembled retrains (to 1e-12:
    mean_network stacks the hidden layers, and the model is linear in its terms) and saves and
    loads as any structured model; 'best' keeps each term's best retrain; an unknown champion or a
    single retrain is refused by name."""
    frame = _longitudinal_set(120, seed=25)
    grid = dict(nh_start=2, nh_step=2, nh_max=2, repeats=1, epochs=5, algorithm="lm")
    mean = structured_search("CL", frame, seed=lambda name: 5, retrains=3, champion="mean", **grid)
    X = frame[mean.best.input_names]
    members = np.mean([m.predict(X) for m in mean.ensemble], axis=0)
    np.testing.assert_allclose(mean.best.predict(X), members, rtol=0, atol=1e-12)
    base = mean.best.terms[term_name("CL", BASE)].network
    assert base.hidden == 3 * 2 and base.info["mean_of"] == 3
    assert mean.best.metadata["champion"] == "mean of 3 retrains"
    loaded = load_any(mean.best.save(tmp_path / "mean"))
    np.testing.assert_allclose(loaded.predict(X), mean.best.predict(X), rtol=0, atol=1e-15)
    best = structured_search("CL", frame, seed=lambda name: 5, retrains=3, **grid)
    kept = best.best.terms[term_name("CL", BASE)].network
    np.testing.assert_array_equal(kept.W1, best.terms[BASE].best.W1)
    with pytest.raises(ValueError, match="champion must be one of"):
        structured_search("CL", frame, seed=lambda name: 5, retrains=3, champion="median", **grid)
    with pytest.raises(ValueError, match="needs at least 2 retrains per term, got 1"):
        structured_search("CL", frame, seed=lambda name: 5, retrains=1, champion="mean", **grid)
