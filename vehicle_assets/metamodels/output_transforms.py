"""Output transformations: a network fitted to g(y) instead of y, and read back through g's inverse.

The paper names input/output transformations as a way to better fits. A value network's loss is
the mean square of its error, so it spends its accuracy where the target is large. CDi runs from
2.5e-4 in clean cruise to 0.48 at full flap and alpha. A fit of CDi itself misses the lattice's
cruise values, which set the trim throttle and the phugoid's damping, by 7 % (median relative
error on the cruise flight-region cases), against 1.3 % over all cases. A fit of sqrt(CDi) weighs
an error at CDi by 1 / (2 sqrt(CDi)), a fit of CDi ** (1/4) by 1 / (4 CDi ** (3/4)): the stronger
the transformation, the more of the fit goes to the small cruise values and the less to the large
flapped ones (log(CDi) lost the values' R >= 0.999). Where that pays is measured on the dynamics
(training_policy.DYNAMIC_TRAINING_POLICY's docstring), not assumed. On a toy target quadratic in
a lift that crosses zero, a 10-neuron fit of the values was more accurate at the small values than
the fit of its square root, whose minimum is a sharp V.
"""

from __future__ import annotations

from typing import Any

import numpy as np

IDENTITY = "identity"
OUTPUT_TRANSFORMS: tuple[str, ...] = (IDENTITY, "sqrt", "fourth_root", "log")
"""The transformations a Model's output may have: g(y) = y, sqrt(y) (y >= 0), y ** (1/4)
(y >= 0), log(y) (y > 0)."""

_DOMAIN = {
    "sqrt": (np.greater_equal, "at least 0"),
    "fourth_root": (np.greater_equal, "at least 0"),
    "log": (np.greater, "greater than 0"),
}
_FORWARD = {
    IDENTITY: lambda y: y,
    "sqrt": np.sqrt,
    "fourth_root": lambda y: np.sqrt(np.sqrt(y)),
    "log": np.log,
}
_INVERSE = {
    IDENTITY: lambda v: v,
    "sqrt": lambda v: v * v,
    "fourth_root": lambda v: (v * v) * (v * v),
    "log": lambda v: v.exp() if hasattr(v, "exp") else np.exp(v),
}


def check_transform(name: object) -> str:
    """`name` if it is one of OUTPUT_TRANSFORMS, else a ValueError naming it and the allowed."""
    if not isinstance(name, str) or name not in OUTPUT_TRANSFORMS:
        raise ValueError(f"output_transform {name!r} is not one of {list(OUTPUT_TRANSFORMS)}")
    return name


def forward(name: str, y: np.ndarray, what: str = "target") -> np.ndarray:
    """g(y): the values a network with output transform `name` is fitted to. A value outside
    g's domain raises a ValueError naming `what`, the smallest value and the domain."""
    y = np.asarray(y, dtype=float)
    if check_transform(name) in _DOMAIN:
        inside, domain = _DOMAIN[name]
        finite = y[np.isfinite(y)]
        if finite.size and not np.all(inside(finite, 0.0)):
            raise ValueError(
                f"{what}: output_transform {name!r} needs values {domain}; the smallest is "
                f"{float(finite.min()):.6g}"
            )
    return _FORWARD[name](y)


def inverse(name: str, value: Any) -> Any:
    """g's inverse of a network's output, numpy or torch alike (differentiable in torch)."""
    return _INVERSE[check_transform(name)](value)
