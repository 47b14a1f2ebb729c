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


SUBSET = [0, 3, 4, 11, 17, 25, 26, 29]
"""The cases of a slope region: slopes learnt on these rows only, the values on all."""


@pytest.mark.parametrize("rows", [None, SUBSET], ids=["every case", "a slope region"])
def test_sobolev_gradient_matches_autograd(rows):
    """The analytic gradient of the derivative-augmented loss equals torch's autograd to 1e-12
    (two padded networks of different hidden sizes in one batch), with slopes at every case or
    at a subset of them (the loss then sums their slope errors and divides by all n)."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (40, 4))
    y, _ = _function(X)
    net = BatchedNetwork([3, 5], 4, MapMinMax.fit(X), MapMinMax.fit(y), torch.float64)
    theta = net.initialize([1, 2])
    xs, ys = net.scaled_data(X, y)
    columns = [1, 2]
    at = slice(None) if rows is None else rows
    targets = torch.as_tensor(rng.normal(size=(40, 2)))[at]
    weights = torch.tensor([0.7, 1.3], dtype=torch.float64)
    slope_rows = None if rows is None else torch.tensor(rows)
    loss, grad = net.sobolev_mse_and_grad(theta, xs, ys, columns, targets, weights, slope_rows)

    t = theta.clone().requires_grad_(True)
    W1, b1, W2, b2 = net.unpack(t)
    A = torch.tanh(torch.einsum("nk,bhk->bnh", xs, W1) + b1[:, None, :])
    e = (A @ W2[:, :, None])[..., 0] + b2[:, None] - ys
    slopes = (((1 - A * A) * W2[:, None, :]) @ W1[:, :, columns])[:, at]
    reference = (e * e).mean(1) + ((slopes - targets) ** 2 * weights).sum((1, 2)) / 40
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


@pytest.mark.parametrize("rows", [None, SUBSET], ids=["every case", "a slope region"])
def test_sobolev_jacobian_matches_autograd(rows):
    """Levenberg-Marquardt's errors on values and slopes and their analytic Jacobian equal
    torch's to 1e-12, with slopes at every case or at a subset; their sum of squares over n is
    the Sobolev loss."""
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (30, 4))
    y, _ = _function(X)
    net = BatchedNetwork([3, 5], 4, MapMinMax.fit(X), MapMinMax.fit(y), torch.float64)
    theta = net.initialize([1, 2])
    xs, ys = net.scaled_data(X, y)
    columns = [0, 2]
    at = slice(None) if rows is None else rows
    targets = torch.as_tensor(rng.normal(size=(30, 2)))[at]
    weights = torch.tensor([0.7, 1.3], dtype=torch.float64)
    slope_rows = None if rows is None else torch.tensor(rows)
    args = (xs, ys, columns, targets, weights, slope_rows)
    errors, jacobian = net.sobolev_errors_and_jacobian(theta, *args)
    assert errors.shape == (2, 30 + 2 * len(targets))
    full = torch.autograd.functional.jacobian(lambda t: net.sobolev_errors(t, *args), theta)
    expected = torch.stack([full[b, :, b, :] for b in range(2)])
    assert float(((jacobian - expected) * net.mask[:, None, :]).abs().max()) < 1e-12
    loss, _ = net.sobolev_mse_and_grad(theta, *args)
    assert torch.allclose((errors * errors).sum(dim=1) / 30, loss, rtol=0, atol=1e-12)


def test_slopes_in_a_region_are_learnt_there():
    """Slopes given only where x0 > 0.3 (a third of the cases; the values everywhere): on fresh
    points inside that region the small x2 slope is recovered within 3 % RMS, under half the
    values-only network's error, and the large x1 slope within 8 % (4.3 and 4.5 % on two seeds,
    against 2.4 and 1.6 % values-only). The same slope rows named explicitly for every case train
    the network that no slope rows do, in SCG and in LM, to 1e-7 (the two paths sum the same
    terms in another order, and 40 epochs grow that rounding to ~4e-9)."""
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (400, 4))
    y, slopes = _function(X)
    region = np.flatnonzero(X[:, 0] > 0.3)
    fit = dict(hidden=12, epochs=3000, seed=3)
    in_region = fit_network(
        X, y, **fit, slopes=SlopeTargets((1, 2), slopes[region], 1.0, rows=region)
    )
    values_only = fit_network(X, y, **fit)
    X_new = rng.uniform(-0.9, 0.9, (300, 4))
    X_new = X_new[X_new[:, 0] > 0.3]
    _, truth = _function(X_new)

    def rms_error(network) -> np.ndarray:
        error = _network_slopes(network, X_new, [1, 2]) - truth
        return np.sqrt((error**2).mean(axis=0)) / np.sqrt((truth**2).mean(axis=0))

    learnt, plain = rms_error(in_region), rms_error(values_only)
    assert learnt[0] < 0.08 and learnt[1] < 0.03, learnt
    assert plain[1] > 2 * learnt[1], (plain, learnt)
    for algorithm in ("scg", "lm"):
        short = dict(hidden=6, epochs=40, seed=2, algorithm=algorithm)
        implicit = fit_network(X, y, **short, slopes=SlopeTargets((1, 2), slopes, 0.3))
        explicit = fit_network(
            X, y, **short, slopes=SlopeTargets((1, 2), slopes, 0.3, rows=np.arange(400))
        )
        for name in ("W1", "b1", "W2", "b2"):
            np.testing.assert_allclose(
                getattr(explicit, name), getattr(implicit, name), rtol=0, atol=1e-7
            )


def test_bad_slope_rows_are_named():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (60, 4))
    y, slopes = _function(X)
    with pytest.raises(TrainingDataError, match="slope rows reach case 60 of 60"):
        fit_network(
            X, y, hidden=2, epochs=2, slopes=SlopeTargets((1, 2), slopes[:1], rows=np.array([60]))
        )
    with pytest.raises(TrainingDataError, match="distinct"):
        SlopeTargets((1, 2), slopes[:2], rows=np.array([3, 3]))
    with pytest.raises(TrainingDataError, match="integer indices, one per slope-target row"):
        SlopeTargets((1, 2), slopes[:2], rows=np.array([0.0, 1.0]))
    with pytest.raises(TrainingDataError, match="20 slope-target rows for 60 training cases"):
        fit_network(X, y, hidden=2, epochs=2, slopes=SlopeTargets((1, 2), slopes[:20]))
