"""Network pieces against MATLAB's definitions (mapminmax, initnw/calcnw, tansig) and calculus."""

import numpy as np
import pytest
import torch

from vehicle_assets.metamodels.network import (
    BatchedNetwork,
    MapMinMax,
    initnw,
    parameter_count,
    seed_generator,
)
from vehicle_assets.testing.metamodels import concatenated_jacobian


def test_mapminmax_round_trip_and_range():
    """mapminmax maps each column's [min, max] onto [-1, 1]; reverse undoes it (MATLAB doc)."""
    rng = np.random.default_rng(1)
    x = rng.normal(size=(200, 4)) * [1.0, 10.0, 1e-3, 1e4] + [0.0, 5.0, -2.0, 1e5]
    s = MapMinMax.fit(x)
    z = s.apply(x)
    np.testing.assert_allclose(z.min(axis=0), -1.0, atol=1e-12)
    np.testing.assert_allclose(z.max(axis=0), 1.0, atol=1e-12)
    np.testing.assert_allclose(s.reverse(z), x, rtol=1e-12, atol=1e-12 * np.abs(x).max())
    zt = s.apply(torch.as_tensor(x))
    np.testing.assert_allclose(zt.numpy(), z, atol=1e-13)


def test_mapminmax_constant_column_maps_to_ymin():
    """MATLAB mapminmax sets the gain of a constant row to 1, so it maps onto ymin = -1."""
    x = np.column_stack([np.linspace(0, 1, 5), np.full(5, 3.0)])
    s = MapMinMax.fit(x)
    np.testing.assert_array_equal(s.constant, [False, True])
    np.testing.assert_allclose(s.apply(x)[:, 1], -1.0)


@pytest.mark.parametrize(("hidden", "k"), [(10, 4), (25, 15), (1, 3)])
def test_initnw_magnitudes_and_bias_spread(hidden, k):
    """MATLAB calcnw: |w_i| = 0.7 H^(1/k), b = 0.7 H^(1/k) linspace(-1,1,H) sign(w_i1), both times
    0.5 (2 - (-2)) = 2 for tansig's active input range [-2, 2] (tansig('active'))."""
    w, b = initnw(hidden, k, seed_generator(3, hidden))
    magnitude = 2.0 * 0.7 * hidden ** (1.0 / k)
    np.testing.assert_allclose(w.norm(dim=1).numpy(), magnitude, rtol=1e-12)
    expected = (
        np.zeros(1)
        if hidden == 1
        else magnitude * np.linspace(-1, 1, hidden) * np.sign(w[:, 0].numpy())
    )
    np.testing.assert_allclose(b.numpy(), expected, rtol=1e-12, atol=1e-14)


def test_initnw_constant_inputs_get_zero_weight():
    """calcnw removes constant inputs: their weights are zero and r counts only the others."""
    active = np.array([True, False, True, True])
    w, _ = initnw(8, 4, seed_generator(0), active)
    assert torch.all(w[:, 1] == 0)
    np.testing.assert_allclose(w.norm(dim=1).numpy(), 2 * 0.7 * 8 ** (1 / 3), rtol=1e-12)


def test_parameter_count_matches_paper_example():
    """Paper (Fig. 7 text): 30 neurons and 14 inputs give about 480 degrees of freedom."""
    assert parameter_count(30, 14) == 30 * 14 + 30 + 30 + 1
    assert abs(parameter_count(30, 14) - 480) <= 1


def _batch():
    rng = np.random.default_rng(0)
    X = rng.uniform(-2, 3, (50, 3))
    y = np.sin(X).sum(axis=1)
    net = BatchedNetwork([2, 5, 3], 3, MapMinMax.fit(X), MapMinMax.fit(y))
    net.initialize([1, 2, 3])
    return net, X, y


def test_batched_forward_equals_each_unpadded_network():
    """Padding hidden units with zero weights does not change a network's output."""
    net, X, y = _batch()
    xs = net.scaled_data(X)[0]
    out = net.y_scaling.reverse(net.forward(net.theta, xs)[0].numpy().T).T
    for i in range(len(net)):
        single = net.network(i)
        assert single.hidden == net.hidden[i]
        np.testing.assert_allclose(single.predict(X), out[i], rtol=1e-12, atol=1e-12)


def test_gradient_and_jacobian_equal_autograd():
    """Hand-written backpropagation and Jacobian agree with torch autograd to rounding."""
    net, X, y = _batch()
    xs, ys = net.scaled_data(X, y)
    theta = net.theta.clone() + 0.1 * torch.randn(net.theta.shape, dtype=torch.float64) * net.mask
    mse, grad = net.mse_and_grad(theta, xs, ys)
    e, J = net.errors_and_jacobian(theta, xs, ys)
    for i in range(len(net)):
        auto = torch.func.grad(lambda t: (net.errors(t[None], xs, ys)[0] ** 2).mean())(theta[i])
        np.testing.assert_allclose(grad[i].numpy(), auto.numpy(), rtol=1e-10, atol=1e-12)
        jac = torch.func.jacrev(lambda t: net.errors(t[None], xs, ys)[0])(theta[i])
        np.testing.assert_allclose(J[i].numpy(), jac.numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(mse.numpy(), (e**2).mean(dim=1).numpy(), rtol=1e-14)
    assert torch.all(grad[net.mask == 0] == 0)
    assert torch.all(J.transpose(1, 2)[net.mask == 0] == 0)


def test_jacobian_buffer_equals_the_concatenated_blocks_exactly():
    """The Jacobian written into one (reused) buffer is the concatenation of its blocks bit for
    bit, for 2-D and batch-expanded inputs; a buffer of the wrong shape is refused."""
    net, X, y = _batch()
    xs, ys = net.scaled_data(X, y)
    theta = net.theta.clone() + 0.1 * torch.randn(net.theta.shape, dtype=torch.float64) * net.mask
    e_ref, J_ref = concatenated_jacobian(net, theta, xs, ys)
    buffer = torch.full((len(net), len(ys), net.n_params), np.nan, dtype=torch.float64)
    for inputs in (xs, net.expand_inputs(xs)):
        for out in (None, buffer):
            e, J = net.errors_and_jacobian(theta, inputs, ys, out=out)
            assert torch.equal(e, e_ref) and torch.equal(J, J_ref)
    assert J.data_ptr() == buffer.data_ptr()
    with pytest.raises(ValueError, match="Jacobian buffer of shape"):
        net.errors_and_jacobian(theta, xs, ys, out=buffer[:, :-1])


def test_mean_network_predicts_the_mean_and_its_gradient():
    """mean_network of three trained 3-H-1 networks (H 2, 3, 4) on the same data predicts their
    mean to 1e-12 in numpy and torch, with the mean of their input gradients (autograd, 1e-12);
    networks with another scaling are refused by name."""
    from vehicle_assets.metamodels.network import mean_network
    from vehicle_assets.metamodels.trainers import fit_network

    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (80, 3))
    y = np.sin(X[:, 0]) + X[:, 1] * X[:, 2]
    nets = [fit_network(X, y, hidden=h, epochs=20, seed=h) for h in (2, 3, 4)]
    mean = mean_network(nets)
    assert mean.hidden == 9 and mean.info == {"mean_of": 3, "member_hidden": [2, 3, 4]}
    expected = np.mean([n.predict(X) for n in nets], axis=0)
    np.testing.assert_allclose(mean.predict(X), expected, rtol=0, atol=1e-12)
    x = torch.as_tensor(X, dtype=torch.float64).requires_grad_(True)
    (grad,) = torch.autograd.grad(mean.predict_torch(x).sum(), x)
    grads = []
    for n in nets:
        xi = torch.as_tensor(X, dtype=torch.float64).requires_grad_(True)
        grads.append(torch.autograd.grad(n.predict_torch(xi).sum(), xi)[0])
    torch.testing.assert_close(grad, torch.stack(grads).mean(0), rtol=0, atol=1e-12)
    other = fit_network(X * 2.0, y, hidden=2, epochs=2, seed=0)
    with pytest.raises(ValueError, match="network 1 of 2 has other inputs or scaling"):
        mean_network([nets[0], other])
    with pytest.raises(ValueError, match="at least one network"):
        mean_network([])
