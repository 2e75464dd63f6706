"""IntervalMatrix: construction, batching, products against exact rationals."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from ivexpm import Interval, IntervalMatrix


def exact_product_hull(alo, ahi, blo, bhi):  # type: ignore[no-untyped-def]
    """Exact interval product by rationals: sum over k of the exact product hull."""
    n, k = alo.shape
    p = blo.shape[1]
    lo = [[Fraction(0)] * p for _ in range(n)]
    hi = [[Fraction(0)] * p for _ in range(n)]
    for i in range(n):
        for j in range(p):
            for m in range(k):
                c = [
                    Fraction(float(x)) * Fraction(float(y))
                    for x in (alo[i, m], ahi[i, m])
                    for y in (blo[m, j], bhi[m, j])
                ]
                lo[i][j] += min(c)
                hi[i][j] += max(c)
    return lo, hi


def test_product_encloses_the_exact_interval_product() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        mid_a, mid_b = rng.normal(size=(3, 4)), rng.normal(size=(4, 2))
        a = IntervalMatrix(mid_a - rng.random((3, 4)), mid_a + rng.random((3, 4)))
        b = IntervalMatrix(mid_b - 0.1 * rng.random((4, 2)), mid_b)
        c = a @ b
        lo, hi = exact_product_hull(a.lo, a.hi, b.lo, b.hi)
        for i in range(3):
            for j in range(2):
                assert Fraction(c.lo[i, j]) <= lo[i][j] and hi[i][j] <= Fraction(c.hi[i, j])
                # Tight: within a few units in the last place of the exact hull.
                assert float(lo[i][j] - Fraction(c.lo[i, j])) <= 1e-14 * (1 + abs(float(lo[i][j])))


def test_batched_product_broadcasts_like_numpy() -> None:
    rng = np.random.default_rng(2)
    a = IntervalMatrix(rng.normal(size=(5, 3, 3)))
    b = IntervalMatrix(rng.normal(size=(3, 2)))
    c = a @ b
    assert c.shape == (5, 3, 2)
    np.testing.assert_allclose(c.mid, a.mid @ b.mid, rtol=1e-14)
    v = a @ np.ones(3)
    assert v.shape == (5, 3)
    assert (np.ones(3) @ IntervalMatrix(np.eye(3))).shape == (3,)


def test_elementwise_and_scalar_operations() -> None:
    a = IntervalMatrix([[1.0, 2.0]], [[2.0, 3.0]])
    assert (a + a)[0, 0] == Interval(2, 4)
    assert (a - a)[0, 1] == Interval(-1, 1)
    assert (2 * a)[0, 1] == Interval(4, 6)
    assert (a * Interval(-1, 1))[0, 0] == Interval(-2, 2)
    assert (-a)[0, 0] == Interval(-2, -1)
    assert (1 - a)[0, 0] == Interval(-1, 0)
    assert (np.ones((1, 2)) + a)[0, 0] == Interval(2, 3)
    third = IntervalMatrix([[1.0]]) * (1 / 3)
    assert third.lo[0, 0] == third.hi[0, 0] == 1 / 3  # the float 1/3 is taken exactly


def test_properties_indexing_and_containment() -> None:
    a = IntervalMatrix.from_midrad([[1.0, 2.0], [3.0, 4.0]], 0.5)
    assert a.shape == (2, 2) and a.ndim == 2
    np.testing.assert_array_equal(a.mid, [[1, 2], [3, 4]])
    np.testing.assert_array_equal(a.rad, 0.5)
    assert a[1, 0] == Interval(2.5, 3.5)
    assert isinstance(a[0], IntervalMatrix) and a[0].shape == (2,)
    assert a.contains([[1, 2], [3, 4.5]]) and not a.contains([[1, 2], [3, 4.6]])
    batch = IntervalMatrix(np.zeros((3, 2, 2)), np.ones((3, 2, 2)))
    np.testing.assert_array_equal(batch.contains(np.full((2, 2), 0.5)), [True, True, True])
    assert batch.contains(IntervalMatrix(np.full((2, 2), 0.2), np.full((2, 2), 0.3))).all()
    with pytest.raises(ValueError):
        a.lo[0, 0] = 5.0  # read-only bounds


def test_product_overflow_gives_infinity_not_nan() -> None:
    big = IntervalMatrix([[1e308, 1e308]])
    c = big @ IntervalMatrix([[1e308], [1e308]])
    assert c.hi[0, 0] == np.inf and not np.isnan(c.lo).any()


def test_widths_are_upper_bounds_and_exact_when_representable() -> None:
    lo = np.array([0.0, 0.1, -1e308, 1.0, -np.inf])
    hi = np.array([0.0, 0.3, 1e308, 1.0 + 2**-52, 0.0])
    w = IntervalMatrix(lo, hi).wid
    assert w[0] == 0.0 and w[3] == 2**-52 and w[2] == np.inf and w[4] == np.inf
    assert Fraction(w[1]) >= Fraction(0.3) - Fraction(0.1)
    assert w[1] <= np.nextafter(0.3 - 0.1, np.inf)
