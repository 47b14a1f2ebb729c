"""The checks at the dynamics entry points (trim, linearize, modes): a value that is not a number,
or an array of the wrong shape, is refused by name before any model runs."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np


def number_array(name: str, value: Any) -> np.ndarray:
    """`value` (a number, an array or a tensor) as a float64 array; ValueError naming `name` where
    it is None, text, a boolean or holds something that is not a real number."""
    if hasattr(value, "detach") and hasattr(value, "numpy"):  # a torch tensor
        value = value.detach().numpy()
    if value is None or isinstance(value, str | bytes | bool | np.bool_):
        raise ValueError(f"{name} = {value!r} is not a number")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a number or an array of numbers") from None
    if raw.dtype.kind in "OUSV":
        for index, cell in np.ndenumerate(raw):
            if isinstance(cell, bool | np.bool_) or not isinstance(cell, numbers.Real):
                raise ValueError(f"{name}{list(index)} = {cell!r} is not a number")
    elif raw.dtype.kind not in "iuf":
        raise ValueError(f"{name} of dtype {raw.dtype} is not a number or an array of numbers")
    return raw.astype(np.float64)


def case_array(name: str, value: Any) -> np.ndarray:
    """A condition argument as a 1-D float array (one value, or one per case)."""
    array = np.atleast_1d(number_array(name, value))
    if array.ndim != 1 or array.size == 0:
        raise ValueError(
            f"{name} of shape {array.shape}: give one number, or a 1-D array of one per case"
        )
    return array


def rows_of(name: str, value: Any, width: int) -> np.ndarray:
    """An array of `width` columns, (width,) or (n, width), as (n, width) floats."""
    array = number_array(name, value)
    if array.ndim not in (1, 2) or array.shape[-1] != width or array.size == 0:
        raise ValueError(f"{name} of shape {array.shape}: ({width},) or (n, {width}) is needed")
    return np.atleast_2d(array)
