"""tracked_training.policy_search's champion for a value output: the best retrain, or the mean of
the retrains where the training policy names the output in value_mean_outputs."""

import warnings

import numpy as np
import pandas as pd

from vehicle_assets.metamodels.output_transforms import forward, inverse
from vehicle_assets.metamodels.trainers import TrainingDataWarning
from vehicle_assets.metamodels.training_policy import SearchBudget, TrainingPolicy, ValueSearch
from vehicle_assets.orchestration.scale import profile
from vehicle_assets.orchestration.tracked_training import policy_search

NAMES = ["mach", "alpha_deg"]


def _drag_like(X: np.ndarray) -> np.ndarray:
    """CDi-like: quadratic in a lift that grows with alpha and Mach, 2.5e-4 to about 0.3."""
    lift = 0.09 * (X[:, 1] + 2.0) * (1.0 + 0.4 * X[:, 0])
    return 2.5e-4 + 0.045 * lift**2


def _search(champion_mean: bool) -> tuple[dict, np.ndarray]:
    rng = np.random.default_rng(7)
    X = rng.uniform([0.2, -4.0], [0.8, 10.0], (160, 2))
    X_val = rng.uniform([0.2, -4.0], [0.8, 10.0], (40, 2))
    budget = SearchBudget(nh_start=3, nh_step=3, nh_max=6, repeats=1, retrains=2)
    policy = TrainingPolicy(
        value_search={"CDi": ValueSearch("lm", budget, epochs=60)},
        output_transforms={"CDi": "fourth_root"},
        value_mean_outputs=("CDi",) if champion_mean else (),
    )
    frame = pd.DataFrame(X, columns=NAMES)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        fit = policy_search(
            "CDi",
            frame,
            X,
            _drag_like(X),
            X_val,
            _drag_like(X_val),
            NAMES,
            profile("smoke"),
            policy,
            lambda stage, info: None,
        )
    return fit, X_val


def test_a_value_mean_champion_predicts_the_mean_of_its_retrains():
    """The mean champion is one network whose transformed output is the mean of the retrains'
    (to 1e-12), read back through the transform's inverse (CDi = v ** 4), with as many hidden
    neurons as the retrains together; it says so in its metadata. The best champion is the
    retrain of lowest validation MAE."""
    fit, X_val = _search(champion_mean=True)
    members = fit["ensemble"]
    assert len(members) == 2
    transformed = np.mean([m.network.predict(X_val) for m in members], axis=0)
    np.testing.assert_allclose(
        fit["best"].predict(X_val), inverse("fourth_root", transformed), rtol=1e-12, atol=0
    )
    assert fit["best"].network.hidden == sum(m.network.hidden for m in members)
    assert fit["best"].metadata["champion"] == "mean of 2 retrains"
    assert fit["best"].output_transform == "fourth_root"
    best, _ = _search(champion_mean=False)
    y_val = forward("fourth_root", _drag_like(X_val))
    errors = [np.mean(np.abs(m.network.predict(X_val) - y_val)) for m in best["ensemble"]]
    chosen = best["ensemble"][int(np.argmin(errors))]
    np.testing.assert_array_equal(best["best"].predict(X_val), chosen.predict(X_val))
    assert "champion" not in best["best"].metadata
