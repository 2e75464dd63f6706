"""API hygiene (issue 13, items 3, 10, 11, 12): bounded sizes, huge ints, strict
types, singular families, huge boxes, caller's arrays, value equality, reprs,
pickling and deep copies."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from ivexpm import IntervalMatrix, MacPherson, _core, expm
from ivexpm._validate import count, real
from ivexpm.inputs import Sine, Step

A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
HUGE = (2**70, 10**400)


def bits(x: Any) -> Any:
    return np.asarray(x, dtype=np.float64).view(np.uint64)


# --- size-like arguments: integers only, each with an upper bound ---------------------


@pytest.mark.parametrize("value", [3, np.int64(3), np.uint8(3), np.int32(3), np.array(3)])
def test_count_accepts_python_and_numpy_integers(value: Any) -> None:
    assert count(value, "order", 10) == 3 and type(count(value, "order", 10)) is int


@pytest.mark.parametrize("value", [True, np.True_, 2.0, np.float64(2.0), "2", None, 1j])
def test_count_refuses_bools_floats_and_others_with_type_error(value: Any) -> None:
    with pytest.raises(TypeError, match="order must be an integer"):
        count(value, "order", 10)


@pytest.mark.parametrize(
    "value, message",
    [
        (11, "at most 10, got 11"),
        (2**70, "at most 10, got 1180591620717411303424"),
        (10**400, "at most 10, got an integer of 401 digits"),
        (10**5000, "at most 10, got an integer of 5001 digits"),  # str() refuses it
        (-1, "non-negative, got -1"),
        (-(10**400), "non-negative, got a negative integer of 401 digits"),
    ],
    ids=["11", "2**70", "10**400", "10**5000", "-1", "-10**400"],
)
def test_count_refuses_out_of_range_with_value_error_naming_value_and_bound(
    value: int, message: str
) -> None:
    with pytest.raises(ValueError) as exc:
        count(value, "order", 10)
    assert str(exc.value) == f"order must be {message}"


def test_expm_order_and_squarings_have_the_core_limits() -> None:
    with pytest.raises(ValueError, match=f"order must be at most {_core.MAX_ORDER}, got 4097"):
        expm(A, order=_core.MAX_ORDER + 1)
    for value in HUGE:
        with pytest.raises(ValueError, match="order must be at most"):
            expm(A, order=value)
        with pytest.raises(ValueError, match="squarings must be at most"):
            expm(A, squarings=value)
    with pytest.raises(ValueError, match="order must be non-negative"):
        expm(A, order=-(10**400))
    # The limits themselves are accepted (and fast), numpy integers too.
    E = expm(A, order=_core.MAX_ORDER)
    assert E.contains([[math.exp(-8), 0.0], [(math.exp(2) - math.exp(-8)) / 10, math.exp(2)]])
    assert expm(A, order=np.int64(30), squarings=np.uint8(4)) == expm(A, order=30, squarings=4)


# --- huge Python ints: ValueError naming the argument, never OverflowError --------------


@pytest.mark.parametrize(
    "make, pattern",
    [
        (lambda: expm(A, 10**400), "t = an integer of 401 digits is too large"),
        (lambda: expm(A, -(10**400)), "t = a negative integer of 401 digits"),
        (lambda: expm(A, order=2**70), "order must be at most 4096"),
        (lambda: Step(10**400), "height = an integer"),
        (lambda: Sine(0.02, 10**400), "omega = an integer"),
        (lambda: MacPherson(ks=10**400), "ks = an integer"),
        (lambda: MacPherson(kt=(1.0, 10**400)), "kt = an integer"),
        (lambda: MacPherson(lA=10**400), "lA = an integer"),
        (lambda: real(-(10**400), "x"), "x = a negative integer"),
    ],
)
def test_huge_ints_give_value_errors(make: Any, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        make()


def test_real_is_strict_about_types() -> None:
    assert real(np.float32(0.5), "x") == 0.5 and real(3, "x") == 3.0
    for bad in (True, np.False_, "1", 1j, None):
        with pytest.raises(TypeError, match="x must be a real number"):
            real(bad, "x")
