"""Batched trainers as MATLAB's Neural Network Toolbox: trainscg, trainlm, trainbr, plus L-BFGS.

Every optimiser works on a batch x (B, P) of independent problems and keeps its own scalars per
row (SCG's sigma_k, lambda_k, delta_k; LM's mu; BR's alpha, beta, gamma; L-BFGS's memory and step),
so a batched run gives each problem the result it would get alone, to rounding. Training runs a
fixed number of epochs as the paper did; a row also stops on MATLAB's own criteria (performance
goal, minimum gradient, mu above mu_max) and, only when asked, on validation failures (early
stopping, off by default). The recorded training loss is the mean squared error in scaled target
units, one value per epoch (index 0 = the initial network).
"""

from __future__ import annotations

import numbers
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import torch

from vehicle_assets.metamodels.error_metrics import error_metrics
from vehicle_assets.metamodels.network import (
    DEFAULT_DTYPE,
    BatchedNetwork,
    MapMinMax,
    Network,
    parameter_count,
)

TRAINING_ALGORITHMS = ("scg", "lm", "br", "lbfgs")
"""The trainers by name: MATLAB's trainscg, trainlm, trainbr, and L-BFGS."""
SLOPE_ALGORITHMS = ("scg", "lbfgs", "lm")
"""The trainers that take derivative (slope) targets: those driven by a loss and its gradient."""
PerfGrad = Callable[..., tuple[torch.Tensor, torch.Tensor]]


@dataclass(frozen=True)
class SlopeTargets:
    """Derivative targets of a training set, for derivative-augmented (Sobolev) training.

    values (n, m): d y / d x[columns] of each training case in physical units (the disciplinary
    model's own slopes, e.g. the vortex lattice's by central differences); weight: the slopes'
    share of the loss. Each slope is weighted by the inverse of its mean square in scaled units,
    so that a small slope (Cn by sideslip against Cn's whole range) counts as much as a large one.
    rows: the training cases the values belong to (indices, one per row of values; None: every
    case), for slopes learnt only where they matter (e.g. where airplanes cruise) while the values
    are learnt everywhere.
    """

    columns: tuple[int, ...]
    values: np.ndarray
    weight: float = 1.0
    rows: np.ndarray | None = None

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != len(self.columns):
            raise TrainingDataError(
                f"slope targets of shape {values.shape} for {len(self.columns)} input columns"
            )
        if self.rows is not None:
            rows = np.asarray(self.rows)
            if (
                rows.ndim != 1
                or len(rows) != len(values)
                or not np.issubdtype(rows.dtype, np.integer)
            ):
                raise TrainingDataError(
                    f"slope rows of shape {rows.shape} and dtype {rows.dtype} must be integer "
                    f"indices, one per slope-target row ({len(values)})"
                )
            if len(rows) == 0 or rows.min() < 0 or len(np.unique(rows)) != len(rows):
                raise TrainingDataError(
                    f"slope rows must be distinct non-negative indices, at least one; got "
                    f"{len(rows)} rows, {len(np.unique(rows))} distinct"
                )
        if not np.all(np.isfinite(values)):
            rows = np.flatnonzero(~np.isfinite(values).all(axis=1))
            raise TrainingDataError(
                f"{len(rows)} slope-target rows have NaN or inf values (rows {rows[:10].tolist()})"
            )
        if not (np.isfinite(self.weight) and self.weight > 0):
            raise TrainingDataError(f"slope weight = {self.weight!r} must be finite and > 0")


Errors = Callable[..., torch.Tensor]
ErrorsJacobian = Callable[[torch.Tensor], tuple[torch.Tensor, torch.Tensor]]


class TrainingDataError(ValueError):
    """A training set that cannot be trained on (non-finite rows, constant target, few cases)."""


class TrainingDataWarning(UserWarning):
    """A training set that trains but badly (constant inputs, fewer cases than Hassoun's m >> d)."""


MAX_MAGNITUDE = 1e100
"""The largest |value| a training set may hold: beyond it the squared errors overflow float64."""
MAX_EPOCHS = 100_000
"""The most epochs a training may ask for (the paper's: 3,000). A training preallocates its loss
history, (networks, epochs + 1) floats: an epoch count of 1e9 was a 24 GB allocation."""
MAX_HIDDEN = 1_000
"""The most hidden neurons a network or an Nh grid may ask for (the paper's grid: up to 40)."""
MAX_NETWORKS = 1_000
"""The most trainings per Nh (repeats) or retrains of the optimum a search may ask for."""


def as_number_array(name: str, value: object) -> np.ndarray:
    """`value` as a float64 array; TrainingDataError naming `name` where it is not an array of
    real numbers (None, text, booleans, nested sequences, objects)."""
    if value is None or isinstance(value, str | bytes):
        raise TrainingDataError(f"{name} = {value!r} is not an array of numbers")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:
        raise TrainingDataError(f"{name} is not an array of numbers: {error}") from None
    if raw.dtype.kind in "OUSV":
        for index, cell in np.ndenumerate(raw):
            if isinstance(cell, bool | np.bool_) or not isinstance(cell, numbers.Real):
                raise TrainingDataError(
                    f"{name}{list(index)} = {cell!r} is not a number (an array of numbers is "
                    "needed)"
                )
    elif raw.dtype.kind not in "iuf":
        raise TrainingDataError(f"{name} has dtype {raw.dtype}; an array of numbers is needed")
    return raw.astype(np.float64)


def count_argument(name: str, value: object, low: int = 1, high: int | None = None) -> int:
    """`value` as an int; TrainingDataError naming `name` unless it is an integer in
    low..high (high None: no upper bound)."""
    integer = not isinstance(value, bool | np.bool_) and isinstance(value, numbers.Integral)
    if not integer or value < low or (high is not None and value > high):
        rule = f">= {low}" if high is None else f"in {low}..{high:,}"
        raise TrainingDataError(f"{name} = {value!r} must be an integer {rule}")
    return int(value)


@dataclass
class TrainResult:
    """Outcome of a batched optimisation: final x (B, P) and per-row records.

    history: (B, epochs + 1) training performance per epoch; epochs_run: epochs each row took;
    stop_reason: MATLAB's stop message per row; val_history: validation performance per epoch when a
    validation function was given; extra: algorithm-specific per-epoch arrays (e.g. BR's gamma).
    """

    x: torch.Tensor
    history: np.ndarray
    epochs_run: np.ndarray
    stop_reason: list[str]
    val_history: np.ndarray | None = None
    extra: dict = field(default_factory=dict)
    wall_time_s: float = 0.0


class _Recorder:
    """Per-row stopping state, loss history and optional validation-based early stopping."""

    def __init__(
        self,
        x: torch.Tensor,
        perf: torch.Tensor,
        epochs: int,
        goal: float,
        validation: Callable[[torch.Tensor], torch.Tensor] | None,
        max_fail: int | None,
    ) -> None:
        B = x.shape[0]
        self.epochs = epochs
        self.goal = goal
        self.history = torch.empty(epochs + 1, B, dtype=torch.float64)
        self.history[0] = perf
        self.active = torch.ones(B, dtype=torch.bool)
        self.epochs_run = torch.full((B,), epochs, dtype=torch.int64)
        self.reason = ["Maximum epoch reached."] * B
        self.validation = validation
        self.max_fail = max_fail
        self.val_history = None
        if validation is not None:
            v = validation(x).to(torch.float64)
            self.val_history = torch.empty(epochs + 1, B, dtype=torch.float64)
            self.val_history[0] = v
            self.best_val = v.clone()
            self.best_x = x.clone()
            self.fails = torch.zeros(B, dtype=torch.int64)
        self.stop(perf <= goal, 0, "Performance goal met.")

    def stop(self, which: torch.Tensor, epoch: int, reason: str) -> None:
        """Stop the active rows `which` at `epoch` for `reason`."""
        which = which & self.active
        for i in torch.nonzero(which).flatten().tolist():
            self.reason[i] = reason
            self.epochs_run[i] = epoch
        self.active &= ~which

    def record(
        self,
        epoch: int,
        x: torch.Tensor,
        perf: torch.Tensor,
        grad_norm: torch.Tensor,
        min_grad: float,
    ) -> None:
        """Store epoch `epoch` (1-based) and apply the stopping criteria."""
        self.history[epoch] = perf
        if self.validation is not None:
            v = self.validation(x).to(torch.float64)
            self.val_history[epoch] = v
            better = (v < self.best_val) & self.active
            worse = (v > self.best_val) & self.active
            self.best_val = torch.where(better, v, self.best_val)
            self.best_x[better] = x[better]
            self.fails = torch.where(better, 0, self.fails + worse.to(torch.int64))
            if self.max_fail is not None:
                self.stop(self.fails > self.max_fail, epoch, "Validation stop.")
        self.stop(perf <= self.goal, epoch, "Performance goal met.")
        self.stop(grad_norm < min_grad, epoch, "Minimum gradient reached.")

    def result(self, x: torch.Tensor, start: float, **extra: np.ndarray) -> TrainResult:
        if self.validation is not None and self.max_fail is not None:
            x = self.best_x
        hist = self.history.T.numpy().copy()
        runs = self.epochs_run.numpy().copy()
        for i, last in enumerate(runs):
            hist[i, last + 1 :] = hist[i, last]
        val = None if self.val_history is None else self.val_history.T.numpy().copy()
        return TrainResult(
            x, hist, runs, list(self.reason), val, extra, time.perf_counter() - start
        )


def _dot(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return (a * b).sum(dim=1)


def scg(
    fun: PerfGrad,
    x0: torch.Tensor,
    epochs: int,
    n_params: Sequence[int] | torch.Tensor,
    *,
    sigma: float = 5.0e-5,
    lambda_: float = 5.0e-7,
    min_grad: float = 1.0e-6,
    goal: float = 0.0,
    validation: Callable[[torch.Tensor], torch.Tensor] | None = None,
    max_fail: int | None = None,
) -> TrainResult:
    """Scaled conjugate gradient (Moller 1993) exactly as MATLAB trainscg, batched over rows of x0.

    fun(x) returns the performance (B,) and its gradient (B, P) of every row. n_params (B,) is
    each row's number of unknowns N; the direction restarts to steepest descent at every epoch
    divisible by N.
    """
    start = time.perf_counter()
    x = x0.clone()
    N = torch.as_tensor(n_params, dtype=torch.int64)
    perf, g = fun(x)
    d = -g
    nrm2 = _dot(d, d)
    success = torch.ones(len(x), dtype=torch.bool)
    lambdab = torch.zeros(len(x), dtype=x.dtype)
    lambdak = torch.full((len(x),), lambda_, dtype=x.dtype)
    deltak = torch.zeros(len(x), dtype=x.dtype)
    rec = _Recorder(x, perf, epochs, goal, validation, max_fail)
    rec.stop(nrm2.sqrt() < min_grad, 0, "Minimum gradient reached.")
    lam_hist = torch.empty(epochs + 1, len(x), dtype=torch.float64)
    lam_hist[0] = lambdak
    for epoch in range(epochs):
        act = rec.active
        if not act.any():
            lam_hist[epoch + 1 :] = lambdak
            break
        safe2 = torch.where(nrm2 > 0, nrm2, torch.ones_like(nrm2))
        sigmak = sigma / safe2.sqrt()
        _, g_sigma = fun(x + sigmak[:, None] * d)
        deltak = torch.where(success, _dot(d, (g_sigma - g) / sigmak[:, None]), deltak)
        deltak = deltak + (lambdak - lambdab) * safe2
        neg = deltak <= 0
        lambdab = torch.where(neg, 2.0 * (lambdak - deltak / safe2), lambdab)
        deltak = torch.where(neg, -deltak + lambdak * safe2, deltak)
        lambdak = torch.where(neg, lambdab, lambdak)
        muk = -_dot(d, g)
        alphak = muk / deltak
        x_t = x + alphak[:, None] * d
        perf_t, g_t = fun(x_t)
        difk = 2.0 * deltak * (perf - perf_t) / (muk * muk)
        ok = (difk >= 0) & act & torch.isfinite(perf_t)
        restart = (epoch % N) == 0
        betak = (_dot(g_t, g_t) - _dot(g_t, g)) / muk
        d_t = torch.where(restart[:, None], -g_t, -g_t + betak[:, None] * d)
        okc = ok[:, None]
        x = torch.where(okc, x_t, x)
        g = torch.where(okc, g_t, g)
        d = torch.where(okc, d_t, d)
        perf = torch.where(ok, perf_t, perf)
        nrm2 = torch.where(ok, _dot(d, d), nrm2)
        lambdak = torch.where(ok & (difk >= 0.75), 0.25 * lambdak, lambdak)
        lambdab = torch.where(ok, torch.zeros_like(lambdab), torch.where(act, lambdak, lambdab))
        success = torch.where(act, ok, success)
        safe2 = torch.where(nrm2 > 0, nrm2, torch.ones_like(nrm2))
        lambdak = torch.where(act & (difk < 0.25), lambdak + deltak * (1.0 - difk) / safe2, lambdak)
        lam_hist[epoch + 1] = lambdak
        rec.record(epoch + 1, x, perf, _dot(g, g).sqrt(), min_grad)
    return rec.result(x, start, lambda_=lam_hist.T.numpy().copy())


BLAS_DTYPES = (torch.float64,)
"""The dtypes whose trainlm/trainbr Gram and solve go through numpy's BLAS and scipy's LAPACK
(`_gram`, `_cholesky_solve`); the others (float32) stay on torch's. On this project's 2-core AMD
host numpy's OpenBLAS computes the Gram 2x faster than torch's MKL in either precision
(benchmarks/lm_epoch.py). float32 stays on torch because a float32 trainlm trajectory follows its
rounding, and the rebuild's validated networks are one draw of it: with every Gram through numpy,
the paper-scale rebuild's structured networks came out as another draw of the same training (Cm's
base term chose Nh 33 for 34) and its cruise phugoid frequency error p90 went from 5.2 % to 8.9 %
(goal 6 %). Over three search seeds (benchmarks/training_trials.py --output Cm --trial cruise)
torch's path gave 5.2, 9.0 and 5.2 %, numpy's 8.9, 6.1 and 6.3 %: the draws' spread spans the
goal either way, and this keeps the shipped draw. With float64 alone through numpy the rebuild's
float64-trained networks came out the same to six digits (CDi's validation MAE and R) and every
figure of its dynamic-model validation the same. A training policy may route an output's float32
products through numpy too (levenberg_marquardt's `blas`, TrainingPolicy.blas_outputs): the
dynamic profile's lateral terms, whose dynamics goals have wide margins."""


def _uses_blas(dtype: torch.dtype, blas: bool | None) -> bool:
    """Whether trainlm's Gram and solve go through numpy's BLAS and scipy's LAPACK: `blas` where
    given, else whether `dtype` is one of BLAS_DTYPES."""
    return dtype in BLAS_DTYPES if blas is None else bool(blas)


def _cholesky_solve(
    A: torch.Tensor, b: torch.Tensor, blas: bool | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Solve A x = b for a batch of symmetric positive definite A; second value flags success.
    Through LAPACK (`_uses_blas`) by `_lapack_solve` (on this project's host, P 457, one thread,
    1.7 ms a system against 2.9 ms), else by `_torch_solve`."""
    return (_lapack_solve if _uses_blas(A.dtype, blas) else _torch_solve)(A, b)


def _torch_solve(A: torch.Tensor, b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """`_cholesky_solve` by torch's batched Cholesky (a failed row's x is b)."""
    L, info = torch.linalg.cholesky_ex(A)
    ok = info == 0
    if not bool(ok.all()):
        L = torch.where(ok[:, None, None], L, torch.eye(A.shape[-1], dtype=A.dtype))
    return torch.cholesky_solve(b[:, :, None], L)[:, :, 0], ok


def _lapack_solve(A: torch.Tensor, b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """`_cholesky_solve` by LAPACK's potrf and potrs through scipy (its OpenBLAS), row by row (a
    failed row's x is 0)."""
    from scipy.linalg import lapack

    single = A.dtype == torch.float32
    potrf, potrs = (lapack.spotrf, lapack.spotrs) if single else (lapack.dpotrf, lapack.dpotrs)
    A_np, b_np = A.detach().numpy(), b.detach().numpy()
    x = np.zeros_like(b_np)
    ok = np.zeros(len(A_np), dtype=bool)
    for i in range(len(A_np)):
        # A is symmetric: its transpose is the same matrix, already in LAPACK's column order
        factor, info = potrf(A_np[i].T, lower=1, clean=0)
        if info == 0:
            x[i], info = potrs(factor, b_np[i], lower=1)
            ok[i] = info == 0
    return torch.from_numpy(x), torch.from_numpy(ok)


def _gram(J: torch.Tensor, blas: bool | None = None) -> torch.Tensor:
    """J'J (B, P, P) of a batch of Jacobians (B, n, P): through BLAS (`_uses_blas`) by
    `_blas_gram` (exactly symmetric) (on this project's host, n 3000, P 457, one thread, 22 ms
    against 45 ms for `_torch_gram`; float32: 12-13 against 23 ms), else by `_torch_gram`."""
    return (_blas_gram if _uses_blas(J.dtype, blas) else _torch_gram)(J)


def _blas_gram(J: torch.Tensor) -> torch.Tensor:
    """`_gram` by numpy's BLAS, which computes a.T @ a as one symmetric rank-k update (syrk)."""
    B, _, P = J.shape
    G = torch.empty(B, P, P, dtype=J.dtype)
    J_np, G_np = J.detach().contiguous().numpy(), G.numpy()
    for b in range(B):
        np.matmul(J_np[b].T, J_np[b], out=G_np[b])
    return G


def _gradient(J: torch.Tensor, e: torch.Tensor) -> torch.Tensor:
    """J'e (B, P) of a batch of Jacobians (B, n, P) and errors (B, n), one matrix-vector product
    per row. torch.bmm(J.transpose(1, 2), e[:, :, None]) forms the same sums (bit for bit on this
    project's host, torch 2.13) but takes a slow path for more than one row: n 3000, P 457, three
    rows, one thread, 21-31 ms in float32 and 39-60 ms in float64, against 2.5 and 3.5 ms row by
    row."""
    if J.shape[0] == 0:
        return J.new_empty((0, J.shape[2]))
    return torch.stack([torch.mv(J[b].T, e[b]) for b in range(J.shape[0])])


def _torch_gram(J: torch.Tensor, blocks: int = 4) -> torch.Tensor:
    """`_gram` by torch.bmm over the block upper triangle (column blocks i <= j), mirrored (each
    diagonal block is a full product's, so symmetric to rounding only): about 5/8 of a full
    bmm's work (measured in float64, n 3000, P 341: 10.2 -> 6.8 ms against one full bmm)."""
    P = J.shape[2]
    edges = [round(i * P / blocks) for i in range(blocks + 1)]
    G = torch.empty(J.shape[0], P, P, dtype=J.dtype)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        block = torch.bmm(J[:, :, lo:hi].transpose(1, 2), J[:, :, lo:])
        G[:, lo:hi, lo:] = block
        G[:, lo:, lo:hi] = block.transpose(1, 2)
    return G


def levenberg_marquardt(
    errors_jacobian: ErrorsJacobian,
    errors: Errors,
    x0: torch.Tensor,
    epochs: int,
    *,
    mask: torch.Tensor | None = None,
    bayesian: bool = False,
    mu: float | None = None,
    mu_dec: float = 0.1,
    mu_inc: float = 10.0,
    mu_max: float = 1.0e10,
    min_grad: float = 1.0e-10,
    goal: float = 0.0,
    validation: Callable[[torch.Tensor], torch.Tensor] | None = None,
    max_fail: int | None = None,
    blas: bool | None = None,
) -> TrainResult:
    """Levenberg-Marquardt as MATLAB trainlm, or with Bayesian regularisation as trainbr.

    errors_jacobian(x) gives per-sample errors e (B, n) and their Jacobian J (B, n, P);
    errors(x, rows=None) gives e for the rows `rows` (indices into the batch) held in x. Each row
    solves (J'J + mu I) dx = -J'e (trainlm, mu 1e-3) or (beta J'J + (mu + alpha) I) dx =
    -(beta J'e + alpha x) (trainbr, mu 5e-3; MacKay and Foresee-Hagan: gamma = N - alpha
    tr((beta J'J + alpha I)^-1), alpha = gamma / (2 Ew), beta = (n - gamma) / (2 Ed)), by a
    batched Cholesky solve; padded unknowns (mask 0) get an
    identity block and stay zero. extra holds mu (and for BR gamma, alpha, beta) per epoch.
    blas: the Gram and the solve through numpy's BLAS and scipy's LAPACK (True) or torch's
    (False); None: by the dtype (BLAS_DTYPES). The same algorithm either way, rounded otherwise.
    """
    start = time.perf_counter()
    x = x0.clone()
    B, P = x.shape
    mask = torch.ones(B, P, dtype=x.dtype) if mask is None else mask.to(x.dtype)
    n_real = mask.sum(dim=1)
    eye = torch.eye(P, dtype=x.dtype)
    mu_t = torch.full((B,), (5.0e-3 if bayesian else 1.0e-3) if mu is None else mu, dtype=x.dtype)
    e = errors(x)
    n = e.shape[1]
    sse = _dot(e, e)
    ssx = _dot(x, x)
    if bayesian:
        gam = n_real.clone()
        beta = (n - gam) / (2.0 * sse)
        beta = torch.where(beta > 0, beta, torch.ones_like(beta))
        alph = gam / (2.0 * ssx)
        perf = beta * sse + alph * ssx
    else:
        perf = sse / n
    rec = _Recorder(x, sse / n, epochs, goal, validation, max_fail)
    pad = torch.diag_embed(1.0 - mask)
    real_eye = torch.diag_embed(mask)
    logs = {"mu": [mu_t.clone()]}
    if bayesian:
        logs.update(gamma=[gam.clone()], alpha=[alph.clone()], beta=[beta.clone()])
    for epoch in range(epochs):
        if not rec.active.any():
            break
        e, J = errors_jacobian(x)
        jj = _gram(J, blas)
        je = _gradient(J, e)
        grad_norm = je.norm(dim=1)
        rec.stop(grad_norm < min_grad, epoch, "Minimum gradient reached.")
        if bayesian:
            base = beta[:, None, None] * jj + pad
            rhs = beta[:, None] * je + alph[:, None] * x
            shift = alph
        else:
            base = jj + pad
            rhs = je
            shift = torch.zeros_like(mu_t)
        pending = rec.active.clone()
        accepted = torch.zeros(B, dtype=torch.bool)
        while pending.any():
            idx = torch.nonzero(pending).flatten()
            A = base[idx]
            A.diagonal(dim1=1, dim2=2).add_((mu_t[idx] + shift[idx])[:, None] * mask[idx])
            dx, chol_ok = _cholesky_solve(A, rhs[idx], blas)
            x2 = x[idx] - dx
            e2 = errors(x2, idx)
            sse2 = _dot(e2, e2)
            perf2 = beta[idx] * sse2 + alph[idx] * _dot(x2, x2) if bayesian else sse2 / n
            ok = chol_ok & torch.isfinite(dx).all(dim=1) & (perf2 < perf[idx])
            good, bad = idx[ok], idx[~ok]
            x[good] = x2[ok]
            sse[good] = sse2[ok]
            perf[good] = perf2[ok]
            mu_t[good] = torch.clamp(mu_t[good] * mu_dec, min=1.0e-20)
            accepted[good] = True
            pending[good] = False
            mu_t[bad] = mu_t[bad] * mu_inc
            over = torch.zeros(B, dtype=torch.bool)
            over[bad] = mu_t[bad] > mu_max
            pending &= ~over
            rec.stop(over, epoch, "Maximum MU reached.")
        if bayesian and accepted.any():
            idx = torch.nonzero(accepted).flatten()
            M = beta[idx, None, None] * jj[idx] + alph[idx, None, None] * real_eye[idx] + pad[idx]
            L, info = torch.linalg.cholesky_ex(M)
            L = torch.where((info == 0)[:, None, None], L, eye)
            inv = torch.cholesky_inverse(L)
            trace = (torch.diagonal(inv, dim1=1, dim2=2) * mask[idx]).sum(dim=1)
            g_new = n_real[idx] - alph[idx] * trace
            ssx_new = _dot(x[idx], x[idx])
            gam[idx] = g_new
            alph[idx] = g_new / (2.0 * ssx_new)
            beta[idx] = (n - g_new) / (2.0 * sse[idx])
            perf[idx] = beta[idx] * sse[idx] + alph[idx] * ssx_new
        logs["mu"].append(mu_t.clone())
        if bayesian:
            logs["gamma"].append(gam.clone())
            logs["alpha"].append(alph.clone())
            logs["beta"].append(beta.clone())
        rec.record(epoch + 1, x, sse / n, torch.full((B,), np.inf, dtype=x.dtype), min_grad)
    extra = {}
    for key, values in logs.items():
        arr = torch.stack(values).T.to(torch.float64).numpy().copy()
        full = np.repeat(arr[:, -1:], epochs + 1, axis=1)
        full[:, : arr.shape[1]] = arr
        extra[key] = full
    return rec.result(x, start, **extra)


def lbfgs(
    fun: PerfGrad,
    x0: torch.Tensor,
    epochs: int,
    *,
    history_size: int = 10,
    c1: float = 1.0e-4,
    max_backtracks: int = 30,
    min_grad: float = 1.0e-6,
    goal: float = 0.0,
    validation: Callable[[torch.Tensor], torch.Tensor] | None = None,
    max_fail: int | None = None,
) -> TrainResult:
    """Full-batch L-BFGS, one iteration per epoch, batched with a memory and step per row.

    fun(x, rows=None) returns performance and gradient of the rows `rows` (batch indices) in x.

    Two-loop recursion with the newest pair's s'y / y'y as initial Hessian scale, Armijo
    backtracking from a unit step (min(1, 1/|g|_1) on the first and after a reset); a pair is kept
    only when s'y > 1e-10; a failed line search clears the row's memory, two in a row stop it.
    """
    start = time.perf_counter()
    x = x0.clone()
    B, P = x.shape
    m = int(history_size)
    S = torch.zeros(B, m, P, dtype=x.dtype)
    Y = torch.zeros(B, m, P, dtype=x.dtype)
    rho = torch.zeros(B, m, dtype=x.dtype)
    count = torch.zeros(B, dtype=torch.int64)
    failures = torch.zeros(B, dtype=torch.int64)
    perf, g = fun(x)
    rec = _Recorder(x, perf, epochs, goal, validation, max_fail)
    rec.stop(g.norm(dim=1) < min_grad, 0, "Minimum gradient reached.")
    for epoch in range(epochs):
        act = rec.active
        if not act.any():
            break
        q = g.clone()
        a = torch.zeros(B, m, dtype=x.dtype)
        for i in range(m - 1, -1, -1):
            a[:, i] = rho[:, i] * _dot(S[:, i], q)
            q -= a[:, i, None] * Y[:, i]
        sy, yy = _dot(S[:, -1], Y[:, -1]), _dot(Y[:, -1], Y[:, -1])
        scale = torch.where(count > 0, sy / torch.where(yy > 0, yy, torch.ones_like(yy)), 1.0)
        r = scale[:, None] * q
        for i in range(m):
            b = rho[:, i] * _dot(Y[:, i], r)
            r += (a[:, i] - b)[:, None] * S[:, i]
        d = -r
        gd = _dot(g, d)
        reset = ~(gd < 0)
        d = torch.where(reset[:, None], -g, d)
        gd = torch.where(reset, -_dot(g, g), gd)
        fresh = (count == 0) | reset
        t = torch.where(fresh, torch.clamp(1.0 / g.abs().sum(dim=1), max=1.0), 1.0).to(x.dtype)
        pending = act.clone()
        new_x, new_perf, new_g = x.clone(), perf.clone(), g.clone()
        moved = torch.zeros(B, dtype=torch.bool)
        for _ in range(max_backtracks):
            if not pending.any():
                break
            idx = torch.nonzero(pending).flatten()
            xt = x[idx] + t[idx, None] * d[idx]
            pt, gt = fun(xt, idx)
            ok = torch.isfinite(pt) & (pt <= perf[idx] + c1 * t[idx] * gd[idx])
            good = idx[ok]
            new_x[good], new_perf[good], new_g[good] = xt[ok], pt[ok], gt[ok]
            moved[good] = True
            pending[good] = False
            t[idx[~ok]] *= 0.5
        s = new_x - x
        y = new_g - g
        sy = _dot(s, y)
        keep = moved & (sy > 1.0e-10)
        kc = keep[:, None, None]
        S = torch.where(kc, torch.cat([S[:, 1:], s[:, None]], dim=1), S)
        Y = torch.where(kc, torch.cat([Y[:, 1:], y[:, None]], dim=1), Y)
        safe = torch.where(sy > 0, sy, torch.ones_like(sy))
        rho = torch.where(keep[:, None], torch.cat([rho[:, 1:], (1.0 / safe)[:, None]], dim=1), rho)
        count = torch.where(keep, torch.clamp(count + 1, max=m), count)
        failed = act & ~moved
        failures = torch.where(failed, failures + 1, torch.where(moved, 0, failures))
        clear = failed[:, None, None]
        S = torch.where(clear, 0.0, S)
        Y = torch.where(clear, 0.0, Y)
        rho = torch.where(failed[:, None], 0.0, rho)
        count = torch.where(failed, 0, count)
        x, perf, g = new_x, new_perf, new_g
        rec.record(epoch + 1, x, perf, g.norm(dim=1), min_grad)
        rec.stop(failures >= 2, epoch + 1, "Line search failed.")
    return rec.result(x, start)


def check_training_data(
    X: np.ndarray,
    y: np.ndarray,
    hidden: int | Sequence[int],
    input_names: Sequence[str] | None = None,
    output_name: str = "target",
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a training set; errors and warnings name the rows, columns and counts at fault.

    Errors: shape mismatch, rows with NaN or inf, a constant target, fewer cases than weights
    (m < d). Warnings: constant input columns (no information; MATLAB initnw gives them zero
    weight), and m < 10 d (Hassoun: good generalisation needs m >> d).
    """
    X = as_number_array("X", X)
    y = np.ravel(as_number_array("y", y))
    if X.ndim != 2:
        raise TrainingDataError(f"inputs must be a 2-D array (cases, inputs), got shape {X.shape}")
    if len(X) != len(y):
        raise TrainingDataError(f"{len(X)} input rows but {len(y)} {output_name} values")
    if len(X) == 0 or X.shape[1] == 0:
        raise TrainingDataError(f"inputs of shape {X.shape}: no training cases or no inputs")
    names = list(input_names) if input_names is not None else [f"x{j}" for j in range(X.shape[1])]
    if len(names) != X.shape[1]:
        raise TrainingDataError(f"{len(names)} input names for {X.shape[1]} input columns")
    bad_x = ~np.isfinite(X)
    bad = bad_x.any(axis=1) | ~np.isfinite(y)
    if bad.any():
        rows = np.flatnonzero(bad)
        cols = [names[j] for j in np.flatnonzero(bad_x.any(axis=0))]
        if (~np.isfinite(y)).any():
            cols.append(output_name)
        raise TrainingDataError(
            f"{len(rows)} of {len(X)} training rows have NaN or inf values (rows "
            f"{rows[:10].tolist()}{' ...' if len(rows) > 10 else ''}; input or target columns "
            f"{cols}); drop or repair them before training"
        )
    huge = (np.abs(X) > MAX_MAGNITUDE).any(axis=1) | (np.abs(y) > MAX_MAGNITUDE)
    if huge.any():
        rows = np.flatnonzero(huge)
        raise TrainingDataError(
            f"{len(rows)} training rows (rows {rows[:10].tolist()}) hold values beyond "
            f"+-{MAX_MAGNITUDE:g} in the inputs or {output_name}: their squared errors overflow"
        )
    if np.ptp(y) == 0:
        raise TrainingDataError(f"the {output_name} target is constant ({y[0]!r}) over all cases")
    constant = [names[j] for j in np.flatnonzero(np.ptp(X, axis=0) == 0)] if len(X) else []
    if constant:
        warnings.warn(
            f"constant input columns {constant} carry no information; they get zero initial "
            "weights and the network cannot learn their effect",
            TrainingDataWarning,
            stacklevel=2,
        )
    sizes = [
        count_argument("hidden", h, 1, MAX_HIDDEN)
        for h in ([hidden] if np.ndim(hidden) == 0 else hidden)
    ]
    m, k = X.shape
    too_few = [h for h in sizes if m < parameter_count(h, k)]
    if too_few:
        h = max(too_few)
        raise TrainingDataError(
            f"{m} training cases for a {k}-{h}-1 network of {parameter_count(h, k)} weights and "
            f"biases: m < d (Hassoun: need m >> d); use fewer hidden neurons (Nh {too_few}) or "
            "more cases"
        )
    thin = [h for h in sizes if m < 10 * parameter_count(h, k)]
    if thin:
        warnings.warn(
            f"{m} training cases are fewer than 10x the weights and biases of a {k}-Nh-1 network "
            f"for Nh {thin} (d = {[parameter_count(h, k) for h in thin]}); Hassoun: good "
            "generalisation needs m >> d",
            TrainingDataWarning,
            stacklevel=2,
        )
    return X, y


def check_validation_data(X_val: object, y_val: object, n_inputs: int) -> tuple[np.ndarray, ...]:
    """Validate a validation set for `n_inputs` training inputs; the errors name it."""
    X_val = as_number_array("X_val", X_val)
    y_val = np.ravel(as_number_array("y_val", y_val))
    if X_val.ndim != 2 or X_val.shape[1] != n_inputs or len(X_val) != len(y_val) or not len(y_val):
        raise TrainingDataError(
            f"validation set of shape {X_val.shape} with {len(y_val)} targets does not match "
            f"{n_inputs} training inputs"
        )
    bad = ~np.isfinite(X_val).all(axis=1) | ~np.isfinite(y_val)
    bad |= (np.abs(X_val) > MAX_MAGNITUDE).any(axis=1) | (np.abs(y_val) > MAX_MAGNITUDE)
    if bad.any():
        raise TrainingDataError(
            f"{int(bad.sum())} validation rows have NaN, inf or values beyond "
            f"+-{MAX_MAGNITUDE:g} (rows {np.flatnonzero(bad)[:10].tolist()})"
        )
    return X_val, y_val


def check_training_options(algorithm: object, epochs: object, seed: object) -> int:
    """The epochs as an int, once algorithm, epochs and seed are checked (errors name them)."""
    if not isinstance(algorithm, str) or algorithm not in TRAINING_ALGORITHMS:
        raise TrainingDataError(f"algorithm = {algorithm!r} must be one of {TRAINING_ALGORITHMS}")
    if not isinstance(seed, torch.Generator):
        count_argument("seed", seed, 0)
    return count_argument("epochs", epochs, 1, MAX_EPOCHS)


@contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Run the block with n torch intra-op threads and n threads in numpy's and scipy's BLAS
    (trainlm's float64 Gram and solve, `_gram`, `_cholesky_solve`) (None: leave both alone).

    One thread is the robust choice on a shared CPU: with two, a preempted thread stalls every
    small batched product (measured: bursts 10x slower under load). scipy's LAPACK is loaded
    first: threadpoolctl limits only the libraries already loaded, and scipy's BLAS, loaded by
    the first `_lapack_solve` inside the block, ran that whole training on two threads (and
    its solves rounded otherwise than every later training's in the process).
    """
    if n is None:
        yield
        return
    from scipy.linalg import lapack  # noqa: F401  (loads scipy's BLAS, so that it is limited)
    from threadpoolctl import threadpool_limits

    previous = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        with threadpool_limits(limits=int(n), user_api="blas"):
            yield
    finally:
        torch.set_num_threads(previous)


def train_batch(
    net: BatchedNetwork,
    X: np.ndarray,
    y: np.ndarray,
    *,
    algorithm: str = "scg",
    epochs: int = 3000,
    X_val: np.ndarray | None = None,
    y_val: np.ndarray | None = None,
    max_fail: int | None = None,
    num_threads: int | None = None,
    slopes: SlopeTargets | None = None,
    **options: float,
) -> TrainResult:
    """Train every network of `net` (already initialised) on the same (X, y), in one tensor run.

    With X_val, y_val the validation MSE is recorded per epoch; max_fail (None = off, the paper's
    setting) turns on MATLAB-style early stopping and returns each network's best-validation
    weights. options go to the optimiser (sigma, lambda_, mu, min_grad, history_size, ...);
    num_threads sets torch's threads for the run (see `torch_threads`). slopes: derivative
    targets (SlopeTargets) added to the loss (BatchedNetwork.sobolev_mse_and_grad); the
    gradient trainers (scg, lbfgs) take them.
    """
    with torch_threads(num_threads):
        return _train_batch(net, X, y, algorithm, epochs, X_val, y_val, max_fail, options, slopes)


def _train_batch(
    net: BatchedNetwork,
    X: np.ndarray,
    y: np.ndarray,
    algorithm: str,
    epochs: int,
    X_val: np.ndarray | None,
    y_val: np.ndarray | None,
    max_fail: int | None,
    options: dict,
    slopes: SlopeTargets | None = None,
) -> TrainResult:
    if algorithm not in TRAINING_ALGORITHMS:
        raise ValueError(f"algorithm must be one of {TRAINING_ALGORITHMS}, got {algorithm!r}")
    if slopes is not None and algorithm not in SLOPE_ALGORITHMS:
        raise ValueError(
            f"algorithm {algorithm!r} cannot train on slope targets; use one of {SLOPE_ALGORITHMS}"
        )
    xs, ys = net.scaled_data(X, y)
    xs = net.expand_inputs(xs)
    validation = None
    if X_val is not None and y_val is not None:
        xv, yv = net.scaled_data(X_val, y_val)
        xv = net.expand_inputs(xv)

        def validation(theta: torch.Tensor) -> torch.Tensor:
            e = net.errors(theta, xv, yv)
            return (e * e).mean(dim=1)

    mask = net.mask

    if slopes is not None:
        columns = list(slopes.columns)
        targets = net.scaled_slopes(slopes.values, columns)
        mean_square = (targets * targets).mean(dim=0)
        weights = slopes.weight / torch.where(mean_square > 0, mean_square, 1.0)
        slope_rows = None
        if slopes.rows is not None:
            if int(np.max(slopes.rows)) >= len(ys):
                raise TrainingDataError(
                    f"slope rows reach case {int(np.max(slopes.rows))} of {len(ys)} training cases"
                )
            slope_rows = torch.as_tensor(np.asarray(slopes.rows), dtype=torch.long)
        elif len(targets) != len(ys):
            raise TrainingDataError(
                f"{len(targets)} slope-target rows for {len(ys)} training cases and no slope rows"
            )

    def perf_grad(
        theta: torch.Tensor, rows: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        if slopes is None:
            loss, grad = net.mse_and_grad(theta, xs, ys)
        else:
            loss, grad = net.sobolev_mse_and_grad(
                theta, xs, ys, columns, targets, weights, slope_rows
            )
        return loss, grad * (mask if rows is None else mask[rows])

    common = {"validation": validation, "max_fail": max_fail}
    if algorithm == "scg":
        result = scg(perf_grad, net.theta, epochs, net.real_params, **common, **options)
    elif algorithm == "lbfgs":
        result = lbfgs(perf_grad, net.theta, epochs, **common, **options)
    elif slopes is not None:
        result = levenberg_marquardt(
            lambda th: net.sobolev_errors_and_jacobian(
                th, xs, ys, columns, targets, weights, slope_rows
            ),
            lambda th, rows=None: net.sobolev_errors(
                th, xs, ys, columns, targets, weights, slope_rows
            ),
            net.theta,
            epochs,
            mask=mask,
            bayesian=algorithm == "br",
            **common,
            **options,
        )
    else:
        jacobian = torch.empty(len(net), len(ys), net.n_params, dtype=net.dtype)
        result = levenberg_marquardt(
            lambda th: net.errors_and_jacobian(th, xs, ys, out=jacobian),
            lambda th, rows=None: net.errors(th, xs, ys),
            net.theta,
            epochs,
            mask=mask,
            bayesian=algorithm == "br",
            **common,
            **options,
        )
    net.theta = result.x
    return result


def fit_network(
    X: np.ndarray,
    y: np.ndarray,
    hidden: int = 20,
    algorithm: str = "scg",
    epochs: int = 3000,
    seed: int = 0,
    *,
    X_val: np.ndarray | None = None,
    y_val: np.ndarray | None = None,
    max_fail: int | None = None,
    dtype: torch.dtype = DEFAULT_DTYPE,
    input_names: Sequence[str] | None = None,
    output_name: str = "target",
    num_threads: int | None = 1,
    slopes: SlopeTargets | None = None,
    **options: float,
) -> Network:
    """Train one k-hidden-1 network on (X, y): mapminmax fitted on X, y; initnw; `algorithm`.

    The returned Network carries its per-epoch training loss (`history`) and, in `info`, the
    training (and, with X_val, validation) MAE and R in physical units, the stop reason and time.
    num_threads: torch threads while training (default 1, robust on a shared CPU; None: as set).
    slopes: derivative targets of the training cases (derivative-augmented training).
    """
    epochs = check_training_options(algorithm, epochs, seed)
    X, y = check_training_data(X, y, hidden, input_names, output_name)
    if X_val is not None or y_val is not None:
        X_val, y_val = check_validation_data(X_val, y_val, X.shape[1])
    net = BatchedNetwork([hidden], X.shape[1], MapMinMax.fit(X), MapMinMax.fit(y), dtype)
    net.initialize([seed])
    result = train_batch(
        net,
        X,
        y,
        algorithm=algorithm,
        epochs=epochs,
        X_val=X_val,
        y_val=y_val,
        max_fail=max_fail,
        num_threads=num_threads,
        slopes=slopes,
        **options,
    )
    return finish_network(net, 0, result, algorithm, epochs, X, y, X_val, y_val)


def finish_network(
    net: BatchedNetwork,
    i: int,
    result: TrainResult,
    algorithm: str,
    epochs: int,
    X: np.ndarray,
    y: np.ndarray,
    X_val: np.ndarray | None = None,
    y_val: np.ndarray | None = None,
) -> Network:
    """Network i of a trained batch with its history and train/validation metrics in `info`."""
    network = net.network(i, algorithm=algorithm, epochs=epochs, history=result.history[i])
    info = {
        "epochs_run": int(result.epochs_run[i]),
        "stop_reason": result.stop_reason[i],
        "train": error_metrics(y, network.predict(X)),
        "wall_time_s": result.wall_time_s,
        "batch_size": len(net),
    }
    if X_val is not None and y_val is not None:
        info["validation"] = error_metrics(
            y_val, network.predict(np.asarray(X_val, dtype=np.float64))
        )
    if "gamma" in result.extra:
        info["gamma"] = float(result.extra["gamma"][i, -1])
    network.info = info
    return network
