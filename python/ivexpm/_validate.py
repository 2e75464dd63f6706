"""Input checks whose messages name the offending argument or entry."""

from __future__ import annotations

import math
import operator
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
    # Contiguous and aligned: the core reads the buffer as a slice, and an
    # unaligned one (a buffer a message was unpickled into, as Dask does) is
    # neither, however its strides look.
    return np.require(arr, dtype=np.float64, requirements=["C", "A"])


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


def _describe(v: int) -> str:
    """``v`` in a message: in full when short, else by its size (str() of a huge
    int is slow, and refused beyond 4300 digits)."""
    if v.bit_length() <= 128:
        return str(v)
    digits = int(math.log10(abs(v)))  # may be one off either way: fixed below
    while 10**digits > abs(v):
        digits -= 1
    while 10 ** (digits + 1) <= abs(v):
        digits += 1
    return f"{'a negative' if v < 0 else 'an'} integer of {digits + 1} digits"


def count(value: object, name: str, maximum: int, minimum: int = 0) -> int:
    """A size-like argument (an order, a number of levels or samples) as an int.

    Python and numpy integers are accepted; ``bool`` and floats are not, since
    ``True`` or ``2.0`` as a count is almost surely a slip. Every count has an
    upper bound, so that no value makes a call run for hours or exhaust memory.

    >>> count(np.int64(3), "order", 10)
    3
    >>> count(2**70, "order", 4096)
    Traceback (most recent call last):
    ...
    ValueError: order must be at most 4096, got 1180591620717411303424
    >>> count(2.0, "order", 10)
    Traceback (most recent call last):
    ...
    TypeError: order must be an integer, got float
    """
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be an integer, got bool")
    try:
        v = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}") from None
    if v < minimum:
        least = "non-negative" if minimum == 0 else f"at least {minimum}"
        raise ValueError(f"{name} must be {least}, got {_describe(v)}")
    if v > maximum:
        raise ValueError(f"{name} must be at most {maximum}, got {_describe(v)}")
    return v


def flag(value: object, name: str) -> bool:
    """A yes/no argument: ``bool`` or ``numpy.bool_`` only, since any object has a
    truth value and ``"no"`` would otherwise mean yes.

    >>> flag(np.True_, "tube")
    True
    >>> flag("no", "tube")
    Traceback (most recent call last):
    ...
    TypeError: tube must be True or False, got str
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise TypeError(f"{name} must be True or False, got {type(value).__name__}")


def real(value: object, name: str) -> float:
    """A real scalar as a float: ``TypeError`` for other types (bool included),
    ``ValueError`` for an int too large for a float (where float() would raise
    OverflowError).

    >>> real(10**400, "height")
    Traceback (most recent call last):
    ...
    ValueError: height = an integer of 401 digits is too large for a float
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{name} = {_describe(int(value))} is too large for a float") from None
