"""Input checks whose messages name the offending argument or entry."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def as_float_array(x: Any, name: str) -> NDArray[np.float64]:
    """``x`` as a float64 array, or ``TypeError``/``ValueError`` naming ``name``."""
    if isinstance(x, (str, bytes)):
        raise TypeError(f"{name} must be a real number or an array of them, got {type(x).__name__}")
    try:
        arr = np.asarray(x)
    except Exception as exc:  # ragged nested lists, exotic objects
        raise ValueError(f"{name} could not be read as an array: {exc}") from exc
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        if arr.dtype.kind == "c":
            raise TypeError(f"{name} must be real, got complex values")
        raise TypeError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    return np.asarray(arr, dtype=np.float64, order="C")


def entry(index: tuple[int, ...]) -> str:
    return "[" + ", ".join(str(int(i)) for i in index) + "]"


def check_no_nan(arr: NDArray[np.float64], name: str) -> None:
    bad = np.argwhere(np.isnan(arr))
    if bad.size:
        raise ValueError(f"{name}{entry(tuple(bad[0]))} is NaN")


def check_bounds(lo: NDArray[np.float64], hi: NDArray[np.float64], name: str) -> None:
    """Rejects NaN, lo > hi, lo = +inf and hi = -inf, naming the first bad entry."""
    check_no_nan(lo, f"{name}.lo")
    check_no_nan(hi, f"{name}.hi")
    bad = np.argwhere((lo > hi) | (lo == np.inf) | (hi == -np.inf))
    if bad.size:
        idx = tuple(bad[0])
        raise ValueError(
            f"{name}{entry(idx)} has invalid bounds [{lo[idx]}, {hi[idx]}]: "
            "need lo <= hi, lo < +inf and hi > -inf"
        )
