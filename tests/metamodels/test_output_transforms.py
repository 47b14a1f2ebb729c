"""Output transformations: exact inverses, named domain errors, and a Model fitted to sqrt(y) that
reads back y, saves its transform and is refused when the transform is stripped or unknown."""

import json
import re
import warnings

import numpy as np
import pandas as pd
import pytest
import torch

from vehicle_assets.metamodels.model import (
    CHECKSUM_KEY,
    METADATA_FILE,
    TRANSFORM_FIELD,
    Model,
    ModelIntegrityError,
)
from vehicle_assets.metamodels.output_transforms import (
    OUTPUT_TRANSFORMS,
    check_transform,
    forward,
    inverse,
)
from vehicle_assets.metamodels.trainers import TrainingDataWarning, fit_network

NAMES = ["mach", "alpha_deg"]


def _drag_like(X: np.ndarray) -> np.ndarray:
    """An induced-drag-like target, quadratic in a lift that crosses zero: 2.5e-4 to about 0.5,
    as the lattice's CDi runs over Table 1."""
    lift = 0.09 * (X[:, 1] + 2.0) * (1.0 + 0.4 * X[:, 0])
    return 2.5e-4 + 0.045 * lift**2


@pytest.mark.parametrize("name", OUTPUT_TRANSFORMS)
def test_the_inverse_undoes_the_transform_in_numpy_and_torch(name):
    """inverse(forward(y)) == y to 1e-15 relative, for numpy arrays and float64 tensors."""
    y = np.geomspace(2.5e-4, 0.48, 50)
    g = forward(name, y)
    np.testing.assert_allclose(inverse(name, g), y, rtol=1e-15, atol=0)
    back = inverse(name, torch.as_tensor(g, dtype=torch.float64))
    assert isinstance(back, torch.Tensor)
    np.testing.assert_allclose(back.numpy(), y, rtol=1e-15, atol=0)


@pytest.mark.parametrize(
    ("name", "bad", "domain"),
    [
        ("sqrt", -1e-3, "at least 0"),
        ("fourth_root", -1e-3, "at least 0"),
        ("log", 0.0, "greater than 0"),
    ],
)
def test_a_value_outside_the_domain_is_named(name, bad, domain):
    """The error names what was transformed, the transform, its domain and the smallest value."""
    with pytest.raises(ValueError, match=rf"CDi's targets: .*'{name}'.*{domain}.*{bad:g}"):
        forward(name, np.array([0.01, bad, 0.2]), "CDi's targets")
    allowed = r"\['identity', 'sqrt', 'fourth_root', 'log'\]"
    with pytest.raises(ValueError, match=rf"'cube' is not one of {allowed}"):
        check_transform("cube")


@pytest.fixture(scope="module")
def fitted():
    rng = np.random.default_rng(4)
    X = rng.uniform([0.2, -4.0], [0.8, 14.0], (300, 2))
    y = _drag_like(X)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrainingDataWarning)
        nets = {
            name: fit_network(X, forward(name, y), hidden=6, algorithm="lm", epochs=200, seed=2)
            for name in ("identity", "sqrt")
        }
    return {name: Model(net, NAMES, "CDi", {}, name) for name, net in nets.items()}, X


def test_a_sqrt_model_reads_back_the_square_of_its_network(fitted):
    """predict is the network's output squared, exactly; predict_torch equals it and its jacrev
    gradient equals central finite differences of predict."""
    models, X = fitted
    m = models["sqrt"]
    np.testing.assert_array_equal(m.predict(X), m.network.predict(X) ** 2)
    x = torch.as_tensor(X[:5], dtype=torch.float64)
    np.testing.assert_allclose(m.predict_torch(x).numpy(), m.predict(X[:5]), rtol=1e-13, atol=0)
    jac = torch.func.vmap(torch.func.jacrev(m.predict_torch))(x)
    for j, h in enumerate(1e-6 * np.ptp(X, axis=0)):
        up, dn = X[:5].copy(), X[:5].copy()
        up[:, j] += h
        dn[:, j] -= h
        fd = (m.predict(up) - m.predict(dn)) / (2 * h)
        np.testing.assert_allclose(jac[:, j].numpy(), fd, rtol=1e-6, atol=1e-10)


def test_the_transform_is_saved_checksummed_and_checked_on_load(fitted, tmp_path):
    """The metadata records the transform (the identity: no field, as before it existed); the
    loaded model predicts bit for bit; stripping the field fails the definition checksum, and an
    unknown transform is refused by name."""
    models, X = fitted
    folder = models["sqrt"].save(tmp_path / "sqrt")
    meta = json.loads((folder / METADATA_FILE).read_text())
    assert meta[TRANSFORM_FIELD] == "sqrt"
    plain = json.loads((models["identity"].save(tmp_path / "plain") / METADATA_FILE).read_text())
    assert TRANSFORM_FIELD not in plain
    loaded = Model.load_directory(folder)
    assert loaded.output_transform == "sqrt" and "transform='sqrt'" in repr(loaded)
    frame = pd.DataFrame(X, columns=NAMES)
    np.testing.assert_array_equal(loaded.predict(frame), models["sqrt"].predict(frame))

    def rewrite(change) -> None:
        meta = json.loads((folder / METADATA_FILE).read_text())
        change(meta)
        (folder / METADATA_FILE).write_text(json.dumps(meta))

    rewrite(lambda m: m.pop(TRANSFORM_FIELD))
    with pytest.raises(ModelIntegrityError, match="do not match their checksum"):
        Model.load_directory(folder)

    def unknown(meta: dict) -> None:
        meta[TRANSFORM_FIELD] = "cube"
        del meta[CHECKSUM_KEY]  # as a model saved before checksums: the name check stands alone

    rewrite(unknown)
    with pytest.raises(ModelIntegrityError, match=re.escape(str(folder / METADATA_FILE))) as caught:
        Model.load_directory(folder)
    assert "'cube' is not one of" in str(caught.value)
