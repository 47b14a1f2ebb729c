"""Structured metamodels: terms that are networks times antisymmetric inputs."""

import json

import numpy as np
import pandas as pd
import pytest
import torch

from vehicle_assets.design_space import METAMODEL_INPUTS, sample_cases
from vehicle_assets.metamodels.datasets import SPLIT, TARGET, slope_column
from vehicle_assets.metamodels.model import ModelIntegrityError
from vehicle_assets.metamodels.outputs import ANTISYMMETRIC_INPUTS
from vehicle_assets.metamodels.structured import (
    StructuredModel,
    load_any,
    multipliers,
    structured_search,
    symmetric_inputs,
)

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
