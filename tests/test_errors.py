"""Bad input raises ValueError or TypeError naming the argument or entry."""

from __future__ import annotations

import numpy as np
import pytest

import ivexpm
from ivexpm import IntervalMatrix, expm

A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])


@pytest.mark.parametrize(
    "make, kind, pattern",
    [
        (lambda: IntervalMatrix([[0.0, np.nan]]), ValueError, r"A.lo\[0, 1\] is NaN"),
        (lambda: IntervalMatrix([[0.0, 1.0]], [[0.0, np.nan]]), ValueError, r"A.hi\[0, 1\] is NaN"),
        (
            lambda: IntervalMatrix([[0.0, 2.0]], [[0.0, 1.0]]),
            ValueError,
            r"A\[0, 1\] has invalid bounds",
        ),
        (lambda: IntervalMatrix([[1.0]], [[1.0, 2.0]]), ValueError, "shape"),
        (lambda: IntervalMatrix([["a"]]), TypeError, "real numbers"),
        (lambda: IntervalMatrix([[1j]]), TypeError, "complex"),
        (lambda: IntervalMatrix(1.0), ValueError, "at least one dimension"),
        (lambda: IntervalMatrix.from_midrad([1.0], [-1.0]), ValueError, r"rad\[0\] is negative"),
        (lambda: expm(np.ones((2, 3))), ValueError, "square"),
        (lambda: expm(np.ones(3)), ValueError, "square"),
        (lambda: expm(A, np.nan), ValueError, "t = nan is not finite"),
        (lambda: expm(A, [0.0, np.inf]), ValueError, r"t\[1\] = inf is not finite"),
        (lambda: expm(A, [[1.0]]), ValueError, "1-D"),
        (lambda: expm(A, "1"), TypeError, "t must"),
        (lambda: expm(A, method="pade"), ValueError, "unknown method 'pade'"),
        (lambda: expm(A, method=3), TypeError, "method must be a string"),
        (lambda: expm(A, order=-1), ValueError, "order must be non-negative"),
        (lambda: expm(A, order=2.5), TypeError, "order must be"),
        (lambda: expm(A, squarings=True), TypeError, "squarings must be"),
        (lambda: expm(A, method="taylor", order=5), ValueError, r"use order >= 8"),
        (lambda: expm(A, order=2, squarings=1), ValueError, r"squarings >= 2"),
        (lambda: expm(A, method="horner", squarings=3), ValueError, "squarings applies only"),
        (lambda: expm(A, squarings=10**6), ValueError, "squarings must be at most"),
        (lambda: expm([[np.nan]]), ValueError, r"A.lo\[0, 0\] is NaN"),
        (lambda: A @ IntervalMatrix(np.ones((3, 3))), ValueError, "do not fit"),
        (lambda: A + IntervalMatrix(np.ones((3, 3))), ValueError, "shape"),
    ],
)
def test_bad_input(make, kind: type[Exception], pattern: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(kind, match=pattern):
        make()


def test_no_panic_exception_reaches_python() -> None:
    # Hostile but valid inputs: huge, tiny, unbounded, negative times.
    for lo, hi in (([[-np.inf]], [[np.inf]]), ([[1e308]], [[1e308]]), ([[5e-324]], [[5e-324]])):
        E = expm(IntervalMatrix(lo, hi), [-1e300, -1.0, 0.0, 1e-300, 1e300])
        assert not np.isnan(E.lo).any() and not np.isnan(E.hi).any()
    assert ivexpm.expm(np.zeros((1, 1)), 1.0)[0, 0] == ivexpm.Interval(1.0)
