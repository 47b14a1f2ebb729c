"""Single-hidden-layer networks as MATLAB's Neural Network Toolbox builds them, single and batched.

A network maps mapminmax-scaled inputs through a tanh (tansig) hidden layer to a linear (purelin)
output, and the output back through the target's mapminmax. `BatchedNetwork` holds many networks of
different hidden sizes in one set of tensors: hidden units are padded to the largest size, the
padded weights are zero and masked, so every network trains independently of the others while a
whole Nh grid times its repeats runs as one set of batched matrix products.

Parameter layout of one network (a flat vector of P = H (k + 2) + 1 values, H the padded hidden
size, k the number of inputs): W1 (H, k) row-major, b1 (H), W2 (H), b2.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

DEFAULT_DTYPE = torch.float64
TANSIG_ACTIVE = (-2.0, 2.0)


@dataclass(frozen=True)
class MapMinMax:
    """MATLAB mapminmax: per-column affine map of [xmin, xmax] onto [ymin, ymax] (default [-1, 1]).

    A constant column gets gain 1, as MATLAB does, so it maps to ymin.
    """

    xmin: np.ndarray
    xmax: np.ndarray
    ymin: float = -1.0
    ymax: float = 1.0

    @classmethod
    def fit(cls, x: np.ndarray, ymin: float = -1.0, ymax: float = 1.0) -> MapMinMax:
        x = np.asarray(x, dtype=np.float64)
        x2 = x.reshape(len(x), -1)
        return cls(x2.min(axis=0), x2.max(axis=0), float(ymin), float(ymax))

    @property
    def gain(self) -> np.ndarray:
        span = self.xmax - self.xmin
        safe = np.where(span > 0, span, 1.0)
        return np.where(span > 0, (self.ymax - self.ymin) / safe, 1.0)

    @property
    def constant(self) -> np.ndarray:
        return ~(self.xmax > self.xmin)

    def apply(self, x: Any) -> Any:
        """Physical values to scaled ones (numpy or torch, columns last)."""
        if isinstance(x, torch.Tensor):
            xmin = torch.as_tensor(self.xmin, dtype=x.dtype, device=x.device)
            gain = torch.as_tensor(self.gain, dtype=x.dtype, device=x.device)
            return (x - xmin) * gain + self.ymin
        return (np.asarray(x, dtype=np.float64) - self.xmin) * self.gain + self.ymin

    def reverse(self, y: Any) -> Any:
        """Scaled values back to physical ones (numpy or torch, columns last)."""
        if isinstance(y, torch.Tensor):
            xmin = torch.as_tensor(self.xmin, dtype=y.dtype, device=y.device)
            gain = torch.as_tensor(self.gain, dtype=y.dtype, device=y.device)
            return (y - self.ymin) / gain + xmin
        return (np.asarray(y, dtype=np.float64) - self.ymin) / self.gain + self.xmin

    def to_dict(self) -> dict:
        return {
            "xmin": [float(v) for v in np.ravel(self.xmin)],
            "xmax": [float(v) for v in np.ravel(self.xmax)],
            "ymin": self.ymin,
            "ymax": self.ymax,
        }

    @classmethod
    def from_dict(cls, data: dict) -> MapMinMax:
        return cls(
            np.asarray(data["xmin"], dtype=np.float64),
            np.asarray(data["xmax"], dtype=np.float64),
            float(data["ymin"]),
            float(data["ymax"]),
        )


def parameter_count(hidden: int, n_inputs: int) -> int:
    """Weights and biases of a k-H-1 network: H (k + 2) + 1 (the paper's degrees of freedom)."""
    return int(hidden) * (int(n_inputs) + 2) + 1


def initnw(
    hidden: int,
    n_inputs: int,
    generator: torch.Generator,
    active_inputs: np.ndarray | None = None,
    dtype: torch.dtype = DEFAULT_DTYPE,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Nguyen-Widrow hidden-layer weights (H, k) and biases (H,) as MATLAB initnw/calcnw for tansig.

    Inputs are mapminmax-scaled to [-1, 1]. With r the number of non-constant inputs, each row of
    W has magnitude 0.7 H^(1/r) and a random direction (normr of uniform [-1, 1], MATLAB randnr),
    the biases are 0.7 H^(1/r) linspace(-1, 1, H) times the sign of the first weight column; both
    are then mapped from net inputs in [-1, 1] to tansig's active region [-2, 2] (a factor 2).
    Constant inputs get zero weights.
    """
    active = np.ones(n_inputs, dtype=bool) if active_inputs is None else np.asarray(active_inputs)
    r = int(active.sum())
    w = torch.zeros(hidden, n_inputs, dtype=dtype)
    b = torch.zeros(hidden, dtype=dtype)
    if hidden == 0 or r == 0:
        return w, b
    magnitude = 0.7 * hidden ** (1.0 / r)
    direction = torch.rand(hidden, r, generator=generator, dtype=torch.float64) * 2.0 - 1.0
    direction = direction / direction.norm(dim=1, keepdim=True)
    wr = magnitude * direction
    if hidden == 1:
        br = torch.zeros(1, dtype=torch.float64)
    else:
        br = (
            magnitude
            * torch.linspace(-1.0, 1.0, hidden, dtype=torch.float64)
            * torch.sign(wr[:, 0])
        )
    half = 0.5 * (TANSIG_ACTIVE[1] - TANSIG_ACTIVE[0])
    mid = 0.5 * (TANSIG_ACTIVE[1] + TANSIG_ACTIVE[0])
    w[:, torch.as_tensor(np.flatnonzero(active))] = (half * wr).to(dtype)
    b[:] = (half * br + mid).to(dtype)
    return w, b


def _rands(shape: tuple[int, ...], generator: torch.Generator) -> torch.Tensor:
    """MATLAB rands: uniform on [-1, 1] (initnw falls back to it for the purelin output layer)."""
    return torch.rand(*shape, generator=generator, dtype=torch.float64) * 2.0 - 1.0


def seed_generator(*keys: int) -> torch.Generator:
    """A torch generator seeded from integer keys (seed, Nh, repeat), independent of batching."""
    seed = int(np.random.SeedSequence([int(k) for k in keys]).generate_state(1, dtype=np.uint64)[0])
    generator = torch.Generator()
    generator.manual_seed(seed % (2**63))
    return generator


@dataclass
class Network:
    """One trained k-H-1 tansig/purelin network with its input and target scaling.

    `predict` takes physical inputs (n, k) as numpy and returns (n,); `predict_torch` does the same
    in torch, differentiably (jacrev/vmap-able), in the dtype of its argument.
    """

    W1: np.ndarray
    b1: np.ndarray
    W2: np.ndarray
    b2: float
    x_scaling: MapMinMax
    y_scaling: MapMinMax
    algorithm: str = ""
    epochs: int = 0
    history: np.ndarray | None = field(default=None, repr=False)
    info: dict = field(default_factory=dict, repr=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def hidden(self) -> int:
        return int(self.W1.shape[0])

    @property
    def n_inputs(self) -> int:
        return int(self.W1.shape[1])

    @property
    def n_parameters(self) -> int:
        return parameter_count(self.hidden, self.n_inputs)

    def predict(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_inputs:
            raise ValueError(f"predict expects an (n, {self.n_inputs}) array, got shape {X.shape}")
        hidden = np.tanh(self.x_scaling.apply(X) @ self.W1.T + self.b1)
        return np.ravel(self.y_scaling.reverse((hidden @ self.W2 + self.b2)[:, None]))

    def _tensors(self, dtype: torch.dtype, device: torch.device) -> tuple[torch.Tensor, ...]:
        key = (dtype, device)
        if key not in self._cache:
            xs, ys = self.x_scaling, self.y_scaling
            values = (
                self.W1.T,
                self.b1,
                self.W2,
                np.asarray(self.b2),
                xs.xmin,
                xs.gain,
                np.asarray(ys.xmin[0]),
                np.asarray(ys.gain[0]),
            )
            self._cache[key] = tuple(
                torch.as_tensor(np.array(v, dtype=np.float64), dtype=dtype, device=device)
                for v in values
            )
        return self._cache[key]

    def predict_torch(self, x: torch.Tensor) -> torch.Tensor:
        """Physical inputs (..., k) to the physical output (...), differentiable in x."""
        W1t, b1, W2, b2, xmin, xgain, ymin, ygain = self._tensors(x.dtype, x.device)
        xs = (x - xmin) * xgain + self.x_scaling.ymin
        ys = torch.tanh(xs @ W1t + b1) @ W2 + b2
        return (ys - self.y_scaling.ymin) / ygain + ymin


def mean_network(networks: Sequence[Network]) -> Network:
    """The mean of networks trained on the same data (the same input and target scaling) as one
    network: their hidden layers side by side and their output weights divided by their number, so
    that it predicts their mean exactly (to rounding) and saves, loads and differentiates as any
    network does. The mean of retrains differing only in their seeds averages their fit errors
    out."""
    if not networks:
        raise ValueError("mean_network needs at least one network")
    first = networks[0]
    for i, net in enumerate(networks[1:], start=1):
        same = net.n_inputs == first.n_inputs and all(
            np.array_equal(getattr(a, f), getattr(b, f))
            for a, b in ((net.x_scaling, first.x_scaling), (net.y_scaling, first.y_scaling))
            for f in ("xmin", "xmax", "ymin", "ymax")
        )
        if not same:
            raise ValueError(
                f"network {i} of {len(networks)} has other inputs or scaling than network 0: "
                "only networks trained on the same data can be averaged into one"
            )
    count = len(networks)
    return Network(
        W1=np.vstack([n.W1 for n in networks]),
        b1=np.concatenate([np.ravel(n.b1) for n in networks]),
        W2=np.concatenate([np.ravel(n.W2) for n in networks]) / count,
        b2=float(np.mean([n.b2 for n in networks])),
        x_scaling=first.x_scaling,
        y_scaling=first.y_scaling,
        algorithm=first.algorithm,
        epochs=first.epochs,
        info={"mean_of": count, "member_hidden": [n.hidden for n in networks]},
    )


def _batched(xs: torch.Tensor, B: int) -> torch.Tensor:
    return xs.expand(B, -1, -1) if xs.dim() == 2 else xs[:B]


class BatchedNetwork:
    """B networks of hidden sizes `hidden` (B,) on the same k inputs, padded to max(hidden).

    `theta` (B, P) holds the flat parameters; padded entries are zero and stay zero because
    their gradient and Jacobian columns vanish identically (and are masked as well).
    """

    def __init__(
        self,
        hidden: Sequence[int],
        n_inputs: int,
        x_scaling: MapMinMax,
        y_scaling: MapMinMax,
        dtype: torch.dtype = DEFAULT_DTYPE,
    ) -> None:
        self.hidden = np.asarray(hidden, dtype=np.int64)
        if self.hidden.ndim != 1 or len(self.hidden) == 0 or (self.hidden < 1).any():
            raise ValueError(
                f"hidden sizes must be a non-empty list of integers >= 1, got {hidden}"
            )
        self.n_inputs = int(n_inputs)
        self.h_max = int(self.hidden.max())
        self.x_scaling = x_scaling
        self.y_scaling = y_scaling
        self.dtype = dtype
        k, H = self.n_inputs, self.h_max
        self.n_params = parameter_count(H, k)
        unit = torch.arange(H)[None, :] < torch.as_tensor(self.hidden)[:, None]
        self.mask = torch.cat(
            [
                unit[:, :, None].expand(-1, H, k).reshape(len(self), -1),
                unit,
                unit,
                torch.ones(len(self), 1, dtype=torch.bool),
            ],
            dim=1,
        ).to(dtype)
        self.real_params = torch.as_tensor([parameter_count(h, k) for h in self.hidden])
        self.theta = torch.zeros(len(self), self.n_params, dtype=dtype)
        self._xt: dict = {}

    def __len__(self) -> int:
        return len(self.hidden)

    def unpack(self, theta: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """Views W1 (B, H, k), b1 (B, H), W2 (B, H), b2 (B,) of a flat (B, P) parameter tensor."""
        B, H, k = theta.shape[0], self.h_max, self.n_inputs
        W1 = theta[:, : H * k].reshape(B, H, k)
        b1 = theta[:, H * k : H * k + H]
        W2 = theta[:, H * k + H : H * k + 2 * H]
        b2 = theta[:, -1]
        return W1, b1, W2, b2

    def initialize(self, seeds: Sequence[int | torch.Generator]) -> torch.Tensor:
        """Nguyen-Widrow hidden layer and rands output layer per network, one generator each."""
        active = ~self.x_scaling.constant
        theta = torch.zeros(len(self), self.n_params, dtype=torch.float64)
        W1, b1, W2, b2 = self.unpack(theta)
        for i, (h, seed) in enumerate(zip(self.hidden, seeds, strict=True)):
            gen = seed if isinstance(seed, torch.Generator) else seed_generator(int(seed))
            w, b = initnw(int(h), self.n_inputs, gen, active, torch.float64)
            W1[i, :h] = w
            b1[i, :h] = b
            W2[i, :h] = _rands((int(h),), gen)
            b2[i] = _rands((1,), gen)[0]
        self.theta = theta.to(self.dtype)
        return self.theta

    def scaled_data(self, X: np.ndarray, y: np.ndarray | None = None) -> tuple[torch.Tensor, ...]:
        """Scaled inputs (n, k) and targets (n,) as tensors of this batch's dtype."""
        xs = torch.as_tensor(self.x_scaling.apply(X), dtype=self.dtype)
        if y is None:
            return (xs,)
        ys = torch.as_tensor(
            np.ravel(self.y_scaling.apply(np.asarray(y)[:, None])), dtype=self.dtype
        )
        return xs, ys

    def forward(self, theta: torch.Tensor, xs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Scaled outputs (B, n) and hidden activations (B, n, H) for scaled inputs xs.

        xs is (n, k), or (B', n, k) with B' >= B identical copies (see `expand_inputs`), which
        saves the copy a batched product makes of broadcast inputs.
        """
        W1, b1, W2, b2 = self.unpack(theta)
        xb = _batched(xs, theta.shape[0])
        A = torch.bmm(xb, W1.transpose(1, 2)).add_(b1[:, None, :]).tanh_()
        out = torch.bmm(A, W2[:, :, None])[:, :, 0] + b2[:, None]
        return out, A

    def errors(self, theta: torch.Tensor, xs: torch.Tensor, ys: torch.Tensor) -> torch.Tensor:
        """Per-sample errors (B, n), output minus target, in scaled units."""
        return self.forward(theta, xs)[0] - ys

    def mse_and_grad(
        self, theta: torch.Tensor, xs: torch.Tensor, ys: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean squared error (B,) in scaled units and its gradient (B, P), by backpropagation."""
        W1, b1, W2, b2 = self.unpack(theta)
        out, A = self.forward(theta, xs)
        e = out - ys
        n = e.shape[1]
        mse = (e * e).mean(dim=1)
        g = e * (2.0 / n)
        gW2 = torch.bmm(g[:, None, :], A)[:, 0, :]
        D = torch.addcmul(torch.ones((), dtype=A.dtype), A, A, value=-1.0).mul_(g[:, :, None])
        gW1 = torch.bmm(self._transposed(xs, theta.shape[0]), D).transpose(1, 2) * W2[:, :, None]
        gb1 = D.sum(dim=1) * W2
        grad = torch.cat([gW1.flatten(1), gb1, gW2, g.sum(dim=1, keepdim=True)], dim=1)
        return mse, grad

    def scaled_slopes(self, slopes: np.ndarray, columns: Sequence[int]) -> torch.Tensor:
        """Slopes d y / d x[columns] (n, m) in physical units as slopes in scaled units."""
        gain_x = np.ravel(self.x_scaling.gain)[list(columns)]
        gain_y = float(np.ravel(self.y_scaling.gain)[0])
        scaled = np.asarray(slopes, dtype=np.float64) * gain_y / gain_x
        return torch.as_tensor(scaled, dtype=self.dtype)

    def _hidden(self, theta: torch.Tensor, xs: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """W1 (B, H, k), W2 (B, H), the 2-D inputs (n, k), the hidden activations A (B, n, H) and
        their tanh slopes S = 1 - A^2, which every slope computation starts from."""
        W1, b1, W2, _ = self.unpack(theta)
        x2 = xs if xs.dim() == 2 else xs[0]
        A = torch.matmul(x2, W1.transpose(1, 2)).add_(b1[:, None, :]).tanh_()
        return W1, W2, x2, A, 1.0 - A * A

    def slopes(self, theta: torch.Tensor, xs: torch.Tensor, columns: Sequence[int]) -> torch.Tensor:
        """The networks' slopes d out / d xs[columns] (B, n, m) in scaled units."""
        W1, W2, _, _, S = self._hidden(theta, xs)
        return torch.matmul(S * W2[:, None, :], W1[:, :, list(columns)])

    def sobolev_mse_and_grad(
        self,
        theta: torch.Tensor,
        xs: torch.Tensor,
        ys: torch.Tensor,
        columns: Sequence[int],
        slope_targets: torch.Tensor,
        slope_weights: torch.Tensor,
        slope_rows: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The derivative-augmented (Sobolev) loss (B,) and its gradient (B, P), analytic.

        loss = mean_i (out_i - y_i)^2 + (1/n) sum_{i in rows} sum_j w_j (d out_i / d x_ij - t_ij)^2
        over the inputs j in `columns`, all in scaled units: slope_targets t (r, m) at the cases
        slope_rows (r,) of the n (None: all of them), slope_weights w (m,).
        """
        W1, W2, x2, A, S = self._hidden(theta, xs)  # A, S: (B, n, H)
        cols = list(columns)
        e = torch.matmul(A, W2[:, :, None])[:, :, 0] + theta[:, -1:] - ys
        n = e.shape[1]
        g = e * (2.0 / n)  # d loss / d out
        if slope_rows is not None:
            gW2 = (g[:, :, None] * A).sum(dim=1)
            dZ = W2[:, None, :] * S * g[:, :, None]
            gW1 = torch.matmul(dZ.transpose(1, 2), x2)
            gb1 = dZ.sum(dim=1)
            x2, A, S = x2[slope_rows], A[:, slope_rows], S[:, slope_rows]
            g = torch.zeros_like(g[:, : len(slope_rows)])
        W1c = W1[:, :, cols]  # (B, H, m)
        R = torch.matmul(S * W2[:, None, :], W1c) - slope_targets  # (B, r, m)
        loss = (e * e).mean(dim=1) + (R * R * slope_weights).sum(dim=2).sum(dim=1) / n
        Q = R * slope_weights * (2.0 / n)  # d loss / d slope
        P = torch.matmul(Q, W1c.transpose(1, 2))  # (B, r, H)
        dZ_s = W2[:, None, :] * S * (g[:, :, None] - 2.0 * A * P)
        gW1_s = torch.matmul(dZ_s.transpose(1, 2), x2)  # (B, H, k)
        gW1_s[:, :, cols] += torch.matmul(S.transpose(1, 2), Q) * W2[:, :, None]
        if slope_rows is None:
            gW2 = (g[:, :, None] * A).sum(dim=1) + (S * P).sum(dim=1)
            gW1, gb1 = gW1_s, dZ_s.sum(dim=1)
        else:
            gW2 = gW2 + (S * P).sum(dim=1)
            gW1, gb1 = gW1 + gW1_s, gb1 + dZ_s.sum(dim=1)
        e_sum = e.sum(dim=1, keepdim=True) * (2.0 / n)
        grad = torch.cat([gW1.flatten(1), gb1, gW2, e_sum], dim=1)
        return loss, grad

    def sobolev_errors(
        self,
        theta: torch.Tensor,
        xs: torch.Tensor,
        ys: torch.Tensor,
        columns: Sequence[int],
        slope_targets: torch.Tensor,
        slope_weights: torch.Tensor,
        slope_rows: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Errors (B, n + r m): the value errors, then sqrt(w_j) (slope_ij - t_ij) row by row at
        the cases slope_rows (None: all n), whose sum of squares over n is
        sobolev_mse_and_grad's loss (scaled units)."""
        e = self.errors(theta, xs, ys)
        at = xs if slope_rows is None else (xs[slope_rows] if xs.dim() == 2 else xs[:, slope_rows])
        R = (self.slopes(theta, at, columns) - slope_targets) * slope_weights.sqrt()
        return torch.cat([e, R.flatten(1)], dim=1)

    def sobolev_errors_and_jacobian(
        self,
        theta: torch.Tensor,
        xs: torch.Tensor,
        ys: torch.Tensor,
        columns: Sequence[int],
        slope_targets: torch.Tensor,
        slope_weights: torch.Tensor,
        slope_rows: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """sobolev_errors and their Jacobian (B, n + r m, P) with respect to theta, for
        Levenberg-Marquardt on values and slopes (analytic: slope_ij = sum_h W2_h S_ih W1_hj,
        S = 1 - tanh^2)."""
        e, J_value = self.errors_and_jacobian(theta, xs, ys)
        at = xs if slope_rows is None else (xs[slope_rows] if xs.dim() == 2 else xs[:, slope_rows])
        W1, W2, x2, A, S = self._hidden(theta, at)
        cols = list(columns)
        B, n = e.shape[0], x2.shape[0]
        H, k, m = self.h_max, self.n_inputs, len(cols)
        W1c = W1[:, :, cols].transpose(1, 2)  # (B, m, H)
        root_w = slope_weights.sqrt()
        R = (torch.matmul(S * W2[:, None, :], W1c.transpose(1, 2)) - slope_targets) * root_w
        Jb1 = (W2[:, None, :] * -2.0 * A * S)[:, :, None, :] * W1c[:, None, :, :]  # (B,n,m,H)
        JW1 = Jb1[..., None] * x2[None, :, None, None, :]  # (B, n, m, H, k)
        direct = W2[:, None, :] * S  # (B, n, H)
        for j, c in enumerate(cols):
            JW1[:, :, j, :, c] += direct
        JW2 = S[:, :, None, :] * W1c[:, None, :, :]
        J_slope = (
            torch.cat(
                [JW1.reshape(B, n, m, H * k), Jb1, JW2, torch.zeros(B, n, m, 1, dtype=e.dtype)],
                dim=3,
            )
            * root_w[None, None, :, None]
        )
        errors = torch.cat([e, R.flatten(1)], dim=1)
        return errors, torch.cat([J_value, J_slope.reshape(B, n * m, -1)], dim=1)

    def errors_and_jacobian(
        self,
        theta: torch.Tensor,
        xs: torch.Tensor,
        ys: torch.Tensor,
        out: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-sample errors (B, n) and their Jacobian (B, n, P) with respect to theta.

        The Jacobian is written block by block into one (B, n, P) tensor, without broadcast
        temporaries or a concatenation; `out`, when given, is that tensor (a training loop passes
        the same buffer every epoch and each call overwrites the last), which saves faulting in
        fresh pages every epoch. For n = 3000, Nh = 20, k = 15, float64, one thread, inside
        trainlm: 1.8-2.4 ms per epoch concatenated, 1.1-1.2 ms into the buffer (a loaded 2-core
        machine; 4.5 ms against under 1 ms unloaded).
        """
        W2 = self.unpack(theta)[2]
        outputs, A = self.forward(theta, xs)
        e = outputs - ys
        B, n = e.shape
        H, k = self.h_max, self.n_inputs
        shape = (B, n, self.n_params)
        if out is None:
            out = torch.empty(shape, dtype=e.dtype)
        elif out.shape != shape or out.dtype != e.dtype:
            raise ValueError(
                f"Jacobian buffer of shape {tuple(out.shape)} and {out.dtype}; this batch needs "
                f"{shape} and {e.dtype}"
            )
        dZ = out[:, :, H * k : H * k + H]
        torch.addcmul(torch.ones((), dtype=A.dtype), A, A, value=-1.0, out=dZ)
        dZ.mul_(W2[:, None, :])
        x2 = xs if xs.dim() == 2 else xs[0]
        torch.mul(dZ[:, :, :, None], x2[None, :, None, :], out=out[:, :, : H * k].view(B, n, H, k))
        out[:, :, H * k + H : H * k + 2 * H] = A
        out[:, :, -1] = 1.0
        return e, out

    def _transposed(self, xs: torch.Tensor, B: int) -> torch.Tensor:
        """(B, k, n) contiguous transpose of the inputs, cached per input tensor."""
        key = (xs.data_ptr(), tuple(xs.shape))
        cached = self._xt.get(key)
        if cached is None or cached.shape[0] < B:
            cached = _batched(xs, B).transpose(1, 2).contiguous()
            self._xt = {key: cached}
        return cached[:B]

    def expand_inputs(self, xs: torch.Tensor) -> torch.Tensor:
        """B contiguous copies (B, n, k) of scaled inputs, reused by every product of a run."""
        return xs.expand(len(self), -1, -1).contiguous()

    def network(self, i: int, theta: torch.Tensor | None = None, **meta: Any) -> Network:
        """Network i of the batch, unpadded, as numpy float64 arrays."""
        theta = self.theta if theta is None else theta
        W1, b1, W2, b2 = (t[i].detach().to(torch.float64).numpy() for t in self.unpack(theta))
        h = int(self.hidden[i])
        return Network(
            W1[:h].copy(),
            b1[:h].copy(),
            W2[:h].copy(),
            float(b2),
            self.x_scaling,
            self.y_scaling,
            **meta,
        )
