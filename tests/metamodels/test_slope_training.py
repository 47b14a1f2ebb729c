"""Derivative-augmented (Sobolev) training: its loss gradient, and the slopes it recovers."""

import numpy as np
import pytest
import torch

from vehicle_assets.metamodels.network import BatchedNetwork, MapMinMax
from vehicle_assets.metamodels.nh_search import nh_search
from vehicle_assets.metamodels.trainers import SlopeTargets, TrainingDataError, fit_network


def _function(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """y = sin(2 x0) x1 + 0.05 x2 + 0.3 x3^2 and its slopes with respect to x1 and x2: the x2
    slope is 1 % of the target's range, as a sideslip slope is of Cn's."""
    y = np.sin(2 * X[:, 0]) * X[:, 1] + 0.05 * X[:, 2] + 0.3 * X[:, 3] ** 2
    slopes = np.column_stack([np.sin(2 * X[:, 0]), np.full(len(X), 0.05)])
    return y, slopes


def _network_slopes(network, X: np.ndarray, columns: list[int]) -> np.ndarray:
    x = torch.as_tensor(X, dtype=torch.float64).requires_grad_(True)
    (grad,) = torch.autograd.grad(network.predict_torch(x).sum(), x)
    return grad[:, columns].numpy()


def test_sobolev_gradient_matches_autograd():
    """The analytic gradient of the derivative-augmented loss equals torch's autograd to 1e-12
    (two padded networks of different hidden sizes in one batch)."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (40, 4))
    y, _ = _function(X)
    net = BatchedNetwork([3, 5], 4, MapMinMax.fit(X), MapMinMax.fit(y), torch.float64)
    theta = net.initialize([1, 2])
    xs, ys = net.scaled_data(X, y)
    columns = [1, 2]
    targets = torch.as_tensor(rng.normal(size=(40, 2)))
    weights = torch.tensor([0.7, 1.3], dtype=torch.float64)
    loss, grad = net.sobolev_mse_and_grad(theta, xs, ys, columns, targets, weights)

    t = theta.clone().requires_grad_(True)
    W1, b1, W2, b2 = net.unpack(t)
    A = torch.tanh(torch.einsum("nk,bhk->bnh", xs, W1) + b1[:, None, :])
    e = (A @ W2[:, :, None])[..., 0] + b2[:, None] - ys
    slopes = ((1 - A * A) * W2[:, None, :]) @ W1[:, :, columns]
    reference = (e * e).mean(1) + ((slopes - targets) ** 2 * weights).sum(2).mean(1)
    (expected,) = torch.autograd.grad(reference.sum(), t)
    assert torch.allclose(loss, reference.detach(), rtol=0, atol=1e-12)
    assert float(((grad - expected) * net.mask).abs().max()) < 1e-12


def test_slope_training_recovers_an_analytic_gradient():
    """Trained on values and slopes, a 4-12-1 network's slopes on fresh points match the
    function's within 3 % RMS for the large slope and 10 % for the small one (1 % of the
    target's range); trained on the values alone, the small slope misses by more than twice
    as much. 3,000 SCG epochs (the paper's budget): at 1,500 the training is not converged and
    the large slope's error sat on the tolerance (0.0302 on numpy 2.4.6 / torch 2.13.0, where an
    earlier environment gave just under 0.03); at 3,000 it is 0.022."""
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (400, 4))
    y, slopes = _function(X)
    X_new = rng.uniform(-0.9, 0.9, (300, 4))
    _, truth = _function(X_new)
    targets = SlopeTargets(columns=(1, 2), values=slopes)
    with_slopes = fit_network(X, y, hidden=12, epochs=3000, seed=3, slopes=targets)
    values_only = fit_network(X, y, hidden=12, epochs=3000, seed=3)

    def rms_error(network) -> np.ndarray:
        error = _network_slopes(network, X_new, [1, 2]) - truth
        return np.sqrt((error**2).mean(axis=0)) / np.sqrt((truth**2).mean(axis=0))

    sobolev, plain = rms_error(with_slopes), rms_error(values_only)
    assert sobolev[0] < 0.03 and sobolev[1] < 0.10, sobolev
    assert plain[1] > 2 * sobolev[1], (plain, sobolev)


def test_nh_search_records_the_slope_error():
    """The search records each network's validation slope error; the kept networks carry it."""
    rng = np.random.default_rng(2)
    X = rng.uniform(-1, 1, (300, 4))
    y, slopes = _function(X)
    result = nh_search(
        X[:240],
        y[:240],
        X[240:],
        y[240:],
        nh_start=4,
        nh_step=4,
        nh_max=8,
        repeats=1,
        epochs=200,
        retrains=2,
        slopes=SlopeTargets(columns=(1, 2), values=slopes[:240]),
        slopes_val=slopes[240:],
    )
    errors = result.records["val_slope_error"].to_numpy()
    assert np.all(np.isfinite(errors)) and np.all(errors > 0)
    assert 0 < result.best.info["validation_slope_error"] < 1


def test_slopes_only_in_the_retrains_choose_nh_on_the_values():
    """slopes_in_search=False: the search's networks are those of a values-only search (same
    validation MAE to the last bit) and the retrains those of a search with the slopes
    throughout (same weights), the Nh grid a single value so both retrain at the same Nh."""
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (300, 4))
    y, slopes = _function(X)
    grid = dict(nh_start=6, nh_step=2, nh_max=6, repeats=2, epochs=60, retrains=2, seed=5)
    split = (X[:240], y[:240], X[240:], y[240:])
    targets = {"slopes": SlopeTargets((1, 2), slopes[:240]), "slopes_val": slopes[240:]}
    values_only = nh_search(*split, **grid)
    throughout = nh_search(*split, **grid, **targets)
    retrains_only = nh_search(*split, **grid, **targets, slopes_in_search=False)

    def search_mae(result):
        return result.records.query("phase == 'search'")["val_mae"].to_numpy()

    np.testing.assert_array_equal(search_mae(retrains_only), search_mae(values_only))
    assert not np.array_equal(search_mae(throughout), search_mae(values_only))
    for kept, reference in zip(retrains_only.ensemble, throughout.ensemble, strict=True):
        for name in ("W1", "b1", "W2", "b2"):
            np.testing.assert_array_equal(getattr(kept, name), getattr(reference, name))
    assert retrains_only.options["slopes_in_search"] is False


def test_bad_slope_targets_are_named():
    with pytest.raises(TrainingDataError, match="slope targets of shape"):
        SlopeTargets(columns=(0,), values=np.zeros((5, 2)))
    with pytest.raises(TrainingDataError, match="NaN or inf"):
        SlopeTargets(columns=(0,), values=np.array([[np.nan]]))
    with pytest.raises(ValueError, match="cannot train on slope targets"):
        X = np.random.default_rng(0).uniform(-1, 1, (60, 2))
        fit_network(
            X, X[:, 0], hidden=2, algorithm="br", epochs=2, slopes=SlopeTargets((0,), X[:, :1])
        )


def test_sobolev_jacobian_matches_autograd():
    """Levenberg-Marquardt's errors on values and slopes and their analytic Jacobian equal
    torch's to 1e-12; their sum of squares over n is the Sobolev loss."""
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (30, 4))
    y, _ = _function(X)
    net = BatchedNetwork([3, 5], 4, MapMinMax.fit(X), MapMinMax.fit(y), torch.float64)
    theta = net.initialize([1, 2])
    xs, ys = net.scaled_data(X, y)
    columns = [0, 2]
    targets = torch.as_tensor(rng.normal(size=(30, 2)))
    weights = torch.tensor([0.7, 1.3], dtype=torch.float64)
    errors, jacobian = net.sobolev_errors_and_jacobian(theta, xs, ys, columns, targets, weights)
    full = torch.autograd.functional.jacobian(
        lambda t: net.sobolev_errors(t, xs, ys, columns, targets, weights), theta
    )
    expected = torch.stack([full[b, :, b, :] for b in range(2)])
    assert float(((jacobian - expected) * net.mask[:, None, :]).abs().max()) < 1e-12
    loss, _ = net.sobolev_mse_and_grad(theta, xs, ys, columns, targets, weights)
    assert torch.allclose((errors * errors).sum(dim=1) / 30, loss, rtol=0, atol=1e-12)
