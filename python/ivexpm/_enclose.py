"""Outward float enclosures of the exact numbers in the arrays a user passes in.

A float64 array holds every float64, float32 and integer up to 2^53 exactly;
other entries need rounding, and rounding to nearest can leave the number the
user meant outside the interval: ``float(2**53 + 1)`` is ``2**53``. Such
arrays become two, the floats around each entry. A single number is the
core's (``_core.real_bounds``: Python ints, ``Fraction``, ``Decimal``, numpy
scalars, decimal strings and IEEE 1788 interval literals), which ``Interval``
and its arithmetic use too.

>>> lo, hi = outward_arrays([2**53 + 1, 0.5], "x")
>>> lo.tolist(), hi.tolist()
([9007199254740992.0, 0.5], [9007199254740994.0, 0.5])
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ivexpm import _core
from ivexpm._validate import as_float_array

# Integers of at most this magnitude are floats exactly.
_EXACT_INT = 2**53


def array_bounds(x: Any, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """float64 arrays (lo, hi) enclosing every entry of ``x`` exactly, or None
    when ``x``'s entries are all floats already (``np.asarray(x, float)`` is exact).

    Raises TypeError for complex, string-free non-numeric or ragged input.
    """
    arr = x if isinstance(x, np.ndarray) else None
    if arr is None:
        try:
            arr = np.asarray(x)
        except Exception as exc:  # ragged nested lists
            raise ValueError(f"{name} could not be read as an array: {exc}") from exc
    if isinstance(x, (list, tuple)) and arr.dtype.kind == "f":
        # numpy turns Python ints beyond int64 in a list into float64, rounded
        # to nearest: look at the list's own entries before trusting that.
        entries = np.array(x, dtype=object)
        if entries.shape == arr.shape and any(_inexact_int(v) for v in entries.flat):
            return _elementwise(entries, name)
    kind = arr.dtype.kind
    if kind == "c":
        raise TypeError(f"{name} must be real, got complex values")
    if kind in "bf" and arr.dtype.itemsize <= 8:
        return None  # bool, float16/32/64: exact in float64
    if kind in "iu":
        if arr.size == 0 or (np.max(arr) <= _EXACT_INT and np.min(arr) >= -_EXACT_INT):
            return None
        return _elementwise(arr.astype(object), name)
    if kind == "f":  # longdouble (and float128 where it exists)
        f = arr.astype(np.float64)
        with np.errstate(invalid="ignore"):
            back = f.astype(arr.dtype)
            lo = np.where(back > arr, np.nextafter(f, -np.inf), f)
            hi = np.where(back < arr, np.nextafter(f, np.inf), f)
        return lo, hi
    if kind == "O":
        return _elementwise(arr, name)
    raise TypeError(f"{name} must hold real numbers, got dtype {arr.dtype}")


def outward_arrays(x: Any, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """float64 arrays (down, up) with down <= x <= up entrywise, exactly: the
    same array twice where every entry is a float already."""
    found = array_bounds(x, name)
    if found is not None:
        return found
    f = as_float_array(x, name)
    return f, f


def _inexact_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and abs(v) > _EXACT_INT


def _elementwise(arr: NDArray[Any], name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    lo = np.empty(arr.shape)
    hi = np.empty(arr.shape)
    for index, v in np.ndenumerate(arr):
        where = name + ("[" + ", ".join(map(str, index)) + "]" if index else "")
        found = None if isinstance(v, (bytes, str)) else _core.real_bounds(v, where)
        if found is None:
            if isinstance(v, (complex, np.complexfloating)):
                raise TypeError(f"{where} must be real, got complex values")
            raise TypeError(f"{where} must be a real number, got {type(v).__name__}")
        lo[index], hi[index] = found
    return lo, hi
