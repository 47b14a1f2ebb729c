"""Where a trainlm epoch's time goes, and what numpy's BLAS and LAPACK save; prints JSON.

    python benchmarks/lm_epoch.py [--repeats 5] [--hidden 24] [--inputs 17] [--cases 3000]
        [--epochs 100] [--batch 1] [--dtype float32]

One trainlm training (trainers.levenberg_marquardt) of a k-Nh-1 tanh network on a smooth
synthetic target (the shape of a structured lateral term at paper scale: 17 inputs, 3,000 cases,
Nh 24, float32, one thread, as in a rebuild's training step), run with each pair of backends for
the two products that dominate it:
- the Gram J'J: `numpy` (trainers._blas_gram: numpy's a.T @ a, a BLAS syrk; trainers._gram's
  path for trainers.BLAS_DTYPES) or `torch` (trainers._torch_gram: torch.bmm over column blocks
  of the upper triangle, mirrored; its path for the other dtypes);
- the solve of (J'J + mu I) dx = J'e: `lapack` (trainers._lapack_solve: scipy's potrf/potrs) or
  `torch` (trainers._torch_solve: torch.linalg.cholesky_ex and cholesky_solve), chosen by dtype
  the same way;
- and, for the pair a rebuild's lateral terms use (numpy, lapack), the gradient J'e: `rows`
  (trainers._gradient: one matrix-vector product per network, every variant's) or `bmm`
  (torch.bmm on the transposed batch, the trainer's before: the same sums, slow for a batch of
  more than one network; try --batch 3, a retrain's).
The variants alternate within each repeat, so the host's drift falls on all of them alike. Per
variant: the median wall time and the median time inside the Gram, the solve and the gradient;
the ratios to the (torch, torch) pair; and the largest difference of the trained weights from
that pair's and from (numpy, lapack)'s (the same algorithm: in float32 the trajectories part
after a few hundred epochs, in float64 they agree to rounding; the two gradients give the same
weights, bit for bit).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch

from vehicle_assets.metamodels import trainers
from vehicle_assets.metamodels.network import BatchedNetwork, MapMinMax, seed_generator

GRAMS = {"numpy": trainers._blas_gram, "torch": trainers._torch_gram}
SOLVES = {"lapack": trainers._lapack_solve, "torch": trainers._torch_solve}


def _batched_transpose_gradient(J: torch.Tensor, e: torch.Tensor) -> torch.Tensor:
    """J'e as trainlm computed it before trainers._gradient: one bmm on the transposed batch."""
    return torch.bmm(J.transpose(1, 2), e[:, :, None])[:, :, 0]


GRADIENTS = {"rows": trainers._gradient, "bmm": _batched_transpose_gradient}


def synthetic(cases: int, inputs: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Inputs uniform in [-1, 1] and a smooth nonlinear target of all of them."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, (cases, inputs))
    w = rng.normal(size=inputs)
    y = (
        np.tanh(X @ w / np.sqrt(inputs))
        + 0.3 * np.sin(2.0 * X[:, 0]) * X[:, 1]
        + 0.1 * X[:, 2] ** 2
    )
    return X, y


def train(
    X: np.ndarray,
    y: np.ndarray,
    args: argparse.Namespace,
    gram: str,
    solve: str,
    gradient: str = "rows",
) -> dict:
    """One trainlm training with the named backends; its wall time, the time inside each."""
    dtype = getattr(torch, args.dtype)
    net = BatchedNetwork(
        [args.hidden] * args.batch, X.shape[1], MapMinMax.fit(X), MapMinMax.fit(y), dtype
    )
    net.initialize([seed_generator(1, args.hidden, r) for r in range(args.batch)])
    xs, ys = net.scaled_data(X, y)
    xs = net.expand_inputs(xs)
    jacobian = torch.empty(len(net), len(ys), net.n_params, dtype=dtype)
    spent = {"gram_s": 0.0, "solve_s": 0.0, "gradient_s": 0.0}

    def timed(function, key, arrays):
        def call(*a):  # the trainer also passes its `blas` choice, which the backend pins here
            start = time.perf_counter()
            value = function(*a[:arrays])
            spent[key] += time.perf_counter() - start
            return value

        return call

    saved = trainers._gram, trainers._cholesky_solve, trainers._gradient
    trainers._gram = timed(GRAMS[gram], "gram_s", 1)
    trainers._cholesky_solve = timed(SOLVES[solve], "solve_s", 2)
    trainers._gradient = timed(GRADIENTS[gradient], "gradient_s", 2)
    try:
        with trainers.torch_threads(1):
            start = time.perf_counter()
            result = trainers.levenberg_marquardt(
                lambda th: net.errors_and_jacobian(th, xs, ys, out=jacobian),
                lambda th, rows=None: net.errors(th, xs, ys),
                net.theta,
                args.epochs,
                mask=net.mask,
            )
            wall = time.perf_counter() - start
    finally:
        trainers._gram, trainers._cholesky_solve, trainers._gradient = saved
    return {"wall_s": wall, **spent, "theta": result.x.to(torch.float64).numpy()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--hidden", type=int, default=24)
    parser.add_argument("--inputs", type=int, default=17)
    parser.add_argument("--cases", type=int, default=3000)
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--dtype", choices=("float32", "float64"), default="float32")
    args = parser.parse_args()
    X, y = synthetic(args.cases, args.inputs)
    variants = [
        ("numpy", "lapack", "rows"),
        ("numpy", "lapack", "bmm"),
        ("torch", "lapack", "rows"),
        ("numpy", "torch", "rows"),
        ("torch", "torch", "rows"),
    ]

    def label(gram: str, solve: str, gradient: str) -> str:
        return f"{gram}+{solve}" + ("" if gradient == "rows" else f"+{gradient}")

    runs: dict[str, list[dict]] = {label(*v): [] for v in variants}
    for _ in range(args.repeats):
        for variant in variants:
            runs[label(*variant)].append(train(X, y, args, *variant))
    reference = runs["torch+torch"]
    summary = {}
    for name, records in runs.items():
        summary[name] = {
            key: round(statistics.median(r[key] for r in records), 3)
            for key in ("wall_s", "gram_s", "solve_s", "gradient_s")
        }
        summary[name]["wall_ratio_to_torch+torch"] = round(
            statistics.median(r["wall_s"] for r in reference) / summary[name]["wall_s"], 2
        )
        summary[name]["max_weight_difference"] = float(
            np.max(np.abs(records[0]["theta"] - reference[0]["theta"]))
        )
        summary[name]["max_weight_difference_to_numpy+lapack"] = float(
            np.max(np.abs(records[0]["theta"] - runs["numpy+lapack"][0]["theta"]))
        )
    print(
        json.dumps(
            {
                "benchmark": "lm_epoch",
                "options": vars(args),
                "parameters": int(
                    BatchedNetwork(
                        [args.hidden], args.inputs, MapMinMax.fit(X), MapMinMax.fit(y)
                    ).n_params
                ),
                "torch": torch.__version__,
                "numpy": np.__version__,
                "variants": summary,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
