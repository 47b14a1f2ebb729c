"""Trainers against their defining properties: Moller's SCG, MATLAB trainlm/trainbr, L-BFGS."""

import numpy as np
import pytest
import torch

from vehicle_assets.metamodels.network import BatchedNetwork, MapMinMax
from vehicle_assets.metamodels.trainers import (
    TrainingDataError,
    TrainingDataWarning,
    check_training_data,
    fit_network,
    lbfgs,
    levenberg_marquardt,
    scg,
    torch_threads,
    train_batch,
)
from vehicle_assets.testing.metamodels import concatenated_jacobian

F64 = torch.float64


def _quadratics(n, conds, seed=0):
    rng = np.random.default_rng(seed)
    mats = []
    for c in conds:
        q = np.linalg.qr(rng.normal(size=(n, n)))[0]
        mats.append(q @ np.diag(np.logspace(0, np.log10(c), n)) @ q.T)
    A = torch.tensor(np.stack(mats))
    b = torch.tensor(rng.normal(size=(len(conds), n)))

    def fun(x, rows=None):
        A_, b_ = (A, b) if rows is None else (A[rows], b[rows])
        Ax = torch.bmm(A_, x[:, :, None])[:, :, 0]
        return 0.5 * (x * Ax).sum(1) - (b_ * x).sum(1), Ax - b_

    fstar = fun(torch.linalg.solve(A, b))[0].numpy()
    return fun, fstar


def test_scg_minimises_a_convex_quadratic_in_about_n_steps():
    """Moller (1993): SCG is conjugate gradients with a finite-difference Hessian-vector product
    and exact step on a quadratic, so it ends in about n steps (n = 30, condition numbers 10 and
    100; MATLAB restarts at epoch 0, so allow n + n/4)."""
    n = 30
    fun, fstar = _quadratics(n, [10.0, 100.0])
    r = scg(fun, torch.zeros(2, n, dtype=F64), 2 * n, [n, n], min_grad=0.0, goal=-np.inf)
    gap = r.history - fstar[:, None]
    reached = [int(np.argmax(g < 1e-8 * abs(f))) for g, f in zip(gap, fstar, strict=True)]
    assert all(0 < e <= n + n // 4 for e in reached), reached
    assert np.all(gap[:, n // 4] > 1e-8 * np.abs(fstar))


def test_scg_lambda_falls_on_a_quadratic():
    """trainscg: every step on a quadratic is a full success (difk = 1 >= 0.75), so lambda is
    quartered each epoch from 5e-7."""
    fun, _ = _quadratics(8, [10.0])
    r = scg(fun, torch.zeros(1, 8, dtype=F64), 5, [8], min_grad=0.0, goal=-np.inf)
    np.testing.assert_allclose(r.extra["lambda_"][0, :5], 5e-7 * 0.25 ** np.arange(5), rtol=1e-9)


def test_lm_converges_on_small_least_squares_problem():
    """trainlm (mu 1e-3, x0.1 / x10) recovers the parameters of two noise-free exponential fits
    y = a exp(b t), (a, b) = (2, -1.5) and (0.5, 0.8), solved as one batch."""
    t = torch.linspace(0, 2, 20, dtype=F64)
    true = torch.tensor([[2.0, -1.5], [0.5, 0.8]], dtype=F64)

    def model(x):
        return x[:, :1] * torch.exp(x[:, 1:] * t)

    def errors(x, rows=None):
        return model(x) - model(true if rows is None else true[rows])

    def errors_jacobian(x):
        J = torch.stack([torch.exp(x[:, 1:] * t), x[:, :1] * t * torch.exp(x[:, 1:] * t)], dim=2)
        return errors(x), J

    x0 = torch.tensor([[1.0, -1.0], [1.0, 0.0]], dtype=F64)
    r = levenberg_marquardt(errors_jacobian, errors, x0, 60, goal=1e-28)
    np.testing.assert_allclose(r.x.numpy(), true.numpy(), rtol=1e-8)
    assert r.history[:, -1].max() < 1e-20


def test_br_fixed_point_is_macKay_ridge_solution():
    """trainbr on a linear least-squares problem converges to MacKay's evidence fixed point:
    x = (beta J'J + alpha I)^-1 beta J'y, gamma = N - alpha tr((beta J'J + alpha I)^-1),
    alpha = gamma / (2 Ew), beta = (n - gamma) / (2 Ed), with 0 < gamma < N."""
    rng = np.random.default_rng(4)
    n, N = 60, 6
    J = torch.tensor(rng.normal(size=(1, n, N)))
    w = torch.tensor(rng.normal(size=(1, N)) * [3.0, 1.0, 0.3, 0.1, 0.0, 0.0])
    y = torch.bmm(J, w[:, :, None])[:, :, 0] + 0.3 * torch.tensor(rng.normal(size=(1, n)))

    def errors(x, rows=None):
        return torch.bmm(J.expand(len(x), -1, -1), x[:, :, None])[:, :, 0] - y

    r = levenberg_marquardt(
        lambda x: (errors(x), J.expand(len(x), -1, -1)),
        errors,
        torch.full((1, N), 0.1, dtype=F64),
        200,
        bayesian=True,
    )
    gamma, alpha, beta = (r.extra[k][0, -1] for k in ("gamma", "alpha", "beta"))
    JJ, Jy = (J[0].T @ J[0]).numpy(), (J[0].T @ y[0]).numpy()
    H = beta * JJ + alpha * np.eye(N)
    x = r.x[0].numpy()
    np.testing.assert_allclose(x, np.linalg.solve(H, beta * Jy), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(gamma, N - alpha * np.trace(np.linalg.inv(H)), rtol=1e-6)
    np.testing.assert_allclose(alpha, gamma / (2 * x @ x), rtol=1e-6)
    e = errors(r.x)[0].numpy()
    np.testing.assert_allclose(beta, (n - gamma) / (2 * e @ e), rtol=1e-6)
    assert 0 < gamma < N


def _g(x):
    """The paper's Fig. 6 function g(x) = (x - 2)(2x + 1) / (1 + x^2)."""
    return (x - 2) * (2 * x + 1) / (1 + x**2)


def test_br_oversized_network_generalises_better_than_unregularised():
    """Paper, Fig. 6 and 'Propulsion': with noise, an oversized network overfits; trainbr keeps
    the effective parameter count gamma below N and generalises better (MacKay 1992)."""
    rng = np.random.default_rng(0)
    x = rng.uniform(-6, 12, 40)[:, None]
    y = _g(x[:, 0]) + 0.25 * rng.normal(size=40)
    grid = np.linspace(-6, 12, 400)[:, None]
    truth = _g(grid[:, 0])
    errors = {}
    for alg in ("br", "lm"):
        with pytest.warns(TrainingDataWarning):
            net = fit_network(x, y, hidden=12, algorithm=alg, epochs=300, seed=1)
        errors[alg] = np.mean(np.abs(net.predict(grid) - truth))
        if alg == "br":
            assert 0 < net.info["gamma"] < net.n_parameters
    assert errors["br"] < 0.8 * errors["lm"], errors


def test_br_gamma_stays_below_parameter_count_every_epoch():
    """gamma = N - alpha tr(H^-1) lies in (0, N] at every epoch (H is positive definite)."""
    rng = np.random.default_rng(2)
    X = rng.uniform(-3, 3, (80, 2))
    y = np.tanh(X[:, 0]) + 0.1 * rng.normal(size=80)
    net = BatchedNetwork([4, 12], 2, MapMinMax.fit(X), MapMinMax.fit(y))
    net.initialize([0, 1])
    r = train_batch(net, X, y, algorithm="br", epochs=40, num_threads=1)
    gamma = r.extra["gamma"]
    N = net.real_params.numpy()[:, None]
    assert np.all(gamma[:, 1:] > 0) and np.all(gamma[:, 1:] < N)


def _data():
    rng = np.random.default_rng(0)
    X = rng.uniform(0, 1, (300, 4))
    y = np.sin(X @ np.array([1.0, 2.0, -1.0, 0.5])) + X[:, 0] ** 2
    return X, y


@pytest.mark.parametrize(
    ("algorithm", "epochs"), [("scg", 5), ("lm", 10), ("br", 10), ("lbfgs", 20)]
)
def test_batched_equals_alone(algorithm, epochs):
    """Each network of a batch of mixed hidden sizes ends where it ends trained alone, to rounding
    (per-network scalars; padded weights stay zero). Long runs of this chaotic, nonconvex
    optimisation amplify rounding differences, so the check is over a few epochs."""
    X, y = _data()
    sx, sy = MapMinMax.fit(X), MapMinMax.fit(y)
    batch = BatchedNetwork([9, 3, 6], 4, sx, sy)
    batch.initialize([10, 11, 12])
    train_batch(batch, X, y, algorithm=algorithm, epochs=epochs, num_threads=1)
    for i, (h, s) in enumerate([(9, 10), (3, 11), (6, 12)]):
        alone = BatchedNetwork([h], 4, sx, sy)
        alone.initialize([s])
        train_batch(alone, X, y, algorithm=algorithm, epochs=epochs, num_threads=1)
        a, b = batch.network(i), alone.network(0)
        np.testing.assert_allclose(a.predict(X), b.predict(X), rtol=1e-8, atol=1e-9)
    W1 = batch.unpack(batch.theta)[0]
    assert torch.all(W1[1, 3:] == 0) and torch.all(W1[2, 6:] == 0)


def test_early_stopping_returns_best_validation_weights():
    """MATLAB validation stop: training halts after max_fail rising epochs and returns the weights
    of the best validation performance; off by default (the paper's fixed epochs)."""
    rng = np.random.default_rng(3)
    x = rng.uniform(-6, 12, 25)[:, None]
    y = _g(x[:, 0]) + 0.3 * rng.normal(size=25)
    xv = rng.uniform(-6, 12, 50)[:, None]
    yv = _g(xv[:, 0]) + 0.3 * rng.normal(size=50)
    sx, sy = MapMinMax.fit(x), MapMinMax.fit(y)
    net = BatchedNetwork([25], 1, sx, sy)
    net.initialize([0])
    r = train_batch(net, x, y, algorithm="lm", epochs=300, X_val=xv, y_val=yv, max_fail=5)
    assert r.stop_reason[0] == "Validation stop."
    assert r.epochs_run[0] < 300
    xs, ys = net.scaled_data(xv, yv)
    final = float((net.errors(net.theta, xs, ys) ** 2).mean())
    np.testing.assert_allclose(
        final, np.nanmin(r.val_history[0, : r.epochs_run[0] + 1]), rtol=1e-10
    )
    default = BatchedNetwork([25], 1, sx, sy)
    default.initialize([0])
    assert (
        train_batch(default, x, y, algorithm="lm", epochs=30).stop_reason[0] != "Validation stop."
    )


def test_lbfgs_minimises_quadratic():
    """L-BFGS with Armijo backtracking reaches the minimum of a convex quadratic."""
    fun, fstar = _quadratics(12, [10.0, 50.0])
    r = lbfgs(fun, torch.zeros(2, 12, dtype=F64), 80, min_grad=0.0, goal=-np.inf)
    np.testing.assert_allclose(r.history[:, -1], fstar, rtol=1e-9)


def test_bad_training_data_is_named():
    """DESIGN section 10: NaN rows, constant columns and too few cases are reported by name."""
    rng = np.random.default_rng(0)
    X = rng.uniform(size=(500, 3))
    y = X.sum(axis=1)
    names = ["mach", "alpha_deg", "flap_deg"]
    Xn = X.copy()
    Xn[[7, 42], 1] = np.nan
    with pytest.raises(TrainingDataError, match=r"2 of 500 .*\[7, 42\].*alpha_deg"):
        check_training_data(Xn, y, 5, names)
    Xc = X.copy()
    Xc[:, 2] = 4.0
    with pytest.warns(TrainingDataWarning, match="flap_deg"):
        check_training_data(Xc, y, 5, names)
    with pytest.raises(TrainingDataError, match=r"500 training cases .* 501 weights"):
        check_training_data(X, y, 100, names)
    with pytest.warns(TrainingDataWarning, match=r"Nh \[20\]"):
        check_training_data(X, y, 20, names)
    with pytest.raises(TrainingDataError, match="constant"):
        check_training_data(X, np.ones(500), 5, names)


@pytest.mark.parametrize("algorithm", ["lm", "br"])
def test_training_uses_the_tested_jacobian_bit_for_bit(algorithm):
    """train_batch's trainlm/trainbr, with the network's Jacobian in its reused buffer, end on the
    same float64 weights, bit for bit, as the same optimiser fed the concatenated reference
    Jacobian in a fresh tensor every epoch."""
    X, y = _data()
    sx, sy = MapMinMax.fit(X), MapMinMax.fit(y)
    trained = BatchedNetwork([9, 3, 6], 4, sx, sy)
    trained.initialize([10, 11, 12])
    reference = BatchedNetwork([9, 3, 6], 4, sx, sy)
    reference.initialize([10, 11, 12])
    train_batch(trained, X, y, algorithm=algorithm, epochs=15, num_threads=1)
    xs, ys = reference.scaled_data(X, y)
    xs = reference.expand_inputs(xs)
    with torch_threads(1):
        result = levenberg_marquardt(
            lambda th: concatenated_jacobian(reference, th, xs, ys),
            lambda th, rows=None: reference.errors(th, xs, ys),
            reference.theta,
            15,
            mask=reference.mask,
            bayesian=algorithm == "br",
        )
    assert trained.theta.dtype == torch.float64
    assert torch.equal(trained.theta, result.x)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("backend", ["_gram", "_blas_gram", "_torch_gram"])
def test_gram_is_the_exactly_symmetric_jacobian_product(backend, dtype):
    """_gram (numpy's syrk, _blas_gram, in float64; torch's blocks, _torch_gram, in float32) and
    each backend in either dtype equal J'J to rounding, row by row of the batch. syrk's is
    symmetric bit for bit; torch's blocks mirror the off-diagonal blocks but compute each
    diagonal block by a full product, symmetric to rounding only."""
    from vehicle_assets.metamodels import trainers

    J = torch.randn(3, 500, 61, dtype=torch.float64, generator=torch.Generator().manual_seed(4))
    G = getattr(trainers, backend)(J.to(dtype))
    reference = torch.bmm(J.transpose(1, 2), J)
    assert G.dtype == dtype and G.shape == (3, 61, 61)
    tol = 1e-5 if dtype == torch.float32 else 1e-12
    if backend == "_blas_gram" or (backend == "_gram" and dtype in trainers.BLAS_DTYPES):
        assert torch.equal(G, G.transpose(1, 2))
    else:
        assert float((G - G.transpose(1, 2)).abs().max() / G.abs().max()) < tol
    assert float((G.double() - reference).abs().max() / reference.abs().max()) < tol


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_gradient_is_each_rows_jacobian_transpose_times_its_errors(dtype):
    """_gradient, trainlm's J'e, equals each row's J[b]' e[b] (computed alone, in float64) to
    the dtype's rounding, for a batch of one and of several, and leaves every row's own product
    to that row: a row's gradient does not change when the batch around it does."""
    from vehicle_assets.metamodels import trainers

    gen = torch.Generator().manual_seed(6)
    J = torch.randn(4, 700, 53, dtype=torch.float64, generator=gen)
    e = torch.randn(4, 700, dtype=torch.float64, generator=gen)
    reference = torch.stack([J[b].T @ e[b] for b in range(4)])
    got = trainers._gradient(J.to(dtype), e.to(dtype))
    tol = 1e-5 if dtype == torch.float32 else 1e-12
    assert got.dtype == dtype and got.shape == (4, 53)
    assert float((got.double() - reference).abs().max() / reference.abs().max()) < tol
    alone = trainers._gradient(J[2:3].to(dtype), e[2:3].to(dtype))
    assert torch.equal(alone[0], got[2])
    assert trainers._gradient(J[:0].to(dtype), e[:0].to(dtype)).shape == (0, 53)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("backend", ["_cholesky_solve", "_lapack_solve", "_torch_solve"])
def test_cholesky_solve_solves_and_flags_a_matrix_that_is_not_positive_definite(backend, dtype):
    """_cholesky_solve (LAPACK's potrf/potrs, _lapack_solve, in float64; torch's Cholesky,
    _torch_solve, in float32) and each backend in either dtype solve each SPD system of the
    batch to rounding and flag a row whose matrix has a negative eigenvalue, without disturbing
    the others."""
    from vehicle_assets.metamodels import trainers

    _cholesky_solve = getattr(trainers, backend)

    rng = np.random.default_rng(5)
    M = rng.normal(size=(3, 40, 40))
    A = M @ M.transpose(0, 2, 1) + 40.0 * np.eye(40)
    A[1] -= 200.0 * np.eye(40)  # indefinite
    b = rng.normal(size=(3, 40))
    x, ok = _cholesky_solve(torch.tensor(A, dtype=dtype), torch.tensor(b, dtype=dtype))
    assert ok.tolist() == [True, False, True]
    tol = 1e-4 if dtype == torch.float32 else 1e-11
    for i in (0, 2):
        assert np.allclose(x[i].double().numpy(), np.linalg.solve(A[i], b[i]), rtol=tol, atol=tol)


def test_torch_threads_limits_numpy_blas_and_restores_it():
    """Inside torch_threads(1) numpy's and scipy's BLAS run one thread, as torch does (two steps
    of a rebuild share two cores); outside, the previous counts come back."""
    import scipy.linalg  # noqa: F401  (loads scipy's BLAS too)
    from threadpoolctl import threadpool_info

    def counts():
        return {
            i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"
        }

    before = counts()
    assert before, "numpy's BLAS is visible to threadpoolctl"
    with torch_threads(1):
        assert set(counts().values()) == {1}
        assert torch.get_num_threads() == 1
    assert counts() == before


def test_torch_threads_limits_scipys_blas_in_a_process_that_had_not_loaded_it():
    """In a fresh interpreter that has not imported scipy.linalg, torch_threads(1) still runs
    scipy's BLAS (loaded by trainlm's first LAPACK solve inside the block) on one thread: a
    training step's first training, and a notebook's, run like every later one."""
    import subprocess
    import sys

    code = (
        "from threadpoolctl import threadpool_info\n"
        "from vehicle_assets.metamodels.trainers import torch_threads\n"
        "with torch_threads(1):\n"
        "    from scipy.linalg import lapack\n"
        "    blas = [i for i in threadpool_info() if i['user_api'] == 'blas']\n"
        "    print(sorted({i['num_threads'] for i in blas}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[1]"


@pytest.mark.parametrize("blas", [True, False, None])
def test_the_blas_option_routes_float32_trainlm_and_both_paths_fit(monkeypatch, blas):
    """levenberg_marquardt's `blas` sends a float32 trainlm's Gram and solve through numpy's BLAS
    and scipy's LAPACK (True) or torch's (False, and None: float32 is not in BLAS_DTYPES), every
    epoch. The same algorithm, rounded otherwise: with trainlm's small mu the step follows the
    rounding of the Gram (the weights part by 0.06 after two epochs), so each path is another
    draw of one training, and both fit the smooth target to a training MSE below 1e-4 (scaled
    units; 0.2 after two epochs) in 10."""
    from vehicle_assets.metamodels import trainers

    calls = {"_blas_gram": 0, "_torch_gram": 0, "_lapack_solve": 0, "_torch_solve": 0}

    def counted(name: str):
        backend = getattr(trainers, name)

        def call(*args):
            calls[name] += 1
            return backend(*args)

        return call

    for name in calls:
        monkeypatch.setattr(trainers, name, counted(name))
    X, y = _data()
    sx, sy = MapMinMax.fit(X), MapMinMax.fit(y)

    def trained(**options):
        net = BatchedNetwork([9, 6], 4, sx, sy, torch.float32)
        net.initialize([10, 11])
        result = train_batch(net, X, y, algorithm="lm", epochs=10, num_threads=1, **options)
        return result.history[:, -1]

    loss = trained(**({} if blas is None else {"blas": blas}))
    through_blas = blas is True
    assert calls["_blas_gram"] == (10 if through_blas else 0)
    assert calls["_torch_gram"] == (0 if through_blas else 10)
    assert (calls["_lapack_solve"] > 0) == through_blas
    assert (calls["_torch_solve"] > 0) == (not through_blas)
    assert float(loss.max()) < 1e-4
