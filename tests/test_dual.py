"""The core's hyper-dual intervals (through a traced family's derivatives) against
exact rational derivatives."""

from __future__ import annotations

import itertools
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

from ivexpm import Interval, MacPherson
from ivexpm.models import _A_LAYOUT, PHYSICAL, _entries
from ivexpm.tight import function_family


class Exact:
    """A rational value with its exact gradient and Hessian (the oracle)."""

    def __init__(self, value: Fraction, grad: list[Fraction], hess: list[list[Fraction]]):
        self.value, self.grad, self.hess = value, grad, hess

    @staticmethod
    def variable(x: float, index: int, d: int) -> Exact:
        grad = [Fraction(int(j == index)) for j in range(d)]
        return Exact(Fraction(x), grad, [[Fraction(0)] * d for _ in range(d)])

    def _lift(self, o: Any) -> Exact:
        if isinstance(o, Exact):
            return o
        d = len(self.grad)
        return Exact(Fraction(o), [Fraction(0)] * d, [[Fraction(0)] * d for _ in range(d)])

    def __add__(self, o: Any) -> Exact:
        o = self._lift(o)
        d = len(self.grad)
        return Exact(
            self.value + o.value,
            [self.grad[j] + o.grad[j] for j in range(d)],
            [[self.hess[j][k] + o.hess[j][k] for k in range(d)] for j in range(d)],
        )

    __radd__ = __add__

    def __neg__(self) -> Exact:
        return self * -1

    def __sub__(self, o: Any) -> Exact:
        return self + (-self._lift(o))

    def __rsub__(self, o: Any) -> Exact:
        return self._lift(o) - self

    def __mul__(self, o: Any) -> Exact:
        a, b = self, self._lift(o)
        d = len(a.grad)
        return Exact(
            a.value * b.value,
            [a.grad[j] * b.value + a.value * b.grad[j] for j in range(d)],
            [
                [
                    a.hess[j][k] * b.value
                    + a.grad[j] * b.grad[k]
                    + a.grad[k] * b.grad[j]
                    + a.value * b.hess[j][k]
                    for k in range(d)
                ]
                for j in range(d)
            ],
        )

    __rmul__ = __mul__

    def reciprocal(self) -> Exact:
        v, d = self.value, len(self.grad)
        return Exact(
            1 / v,
            [-g / v**2 for g in self.grad],
            [
                [2 * self.grad[j] * self.grad[k] / v**3 - self.hess[j][k] / v**2 for k in range(d)]
                for j in range(d)
            ],
        )

    def __truediv__(self, o: Any) -> Exact:
        return self * self._lift(o).reciprocal()

    def __rtruediv__(self, o: Any) -> Exact:
        return self._lift(o) * self.reciprocal()


def formula(x: Any, y: Any, z: Any) -> Any:
    """Every operation, with constants on both sides."""
    return (x * y - 3.0) / (x + z * z) + 2.0 / y - (1.5 - x) * (z / 4.0) + 1 - y * y * z


def holds(iv: Interval, exact: Fraction) -> bool:
    return Fraction(iv.lo) <= exact <= Fraction(iv.hi)


def family(lo: Any, hi: Any) -> Any:
    return function_family(lambda p: [[formula(*p)]], lo, hi)


def parts(fam: Any) -> tuple[Interval, list[Interval], dict[tuple[int, int], Interval]]:
    """The value, gradient and Hessian (j <= k) enclosures of the 1 x 1 family."""
    value = Interval(fam.box.lo[0, 0], fam.box.hi[0, 0])
    grad = [Interval(g.lo[0, 0], g.hi[0, 0]) for g in fam.derivatives]
    hess = {jk: Interval(h.lo[0, 0], h.hi[0, 0]) for jk, h in fam.second.items()}
    return value, grad, hess


def test_point_derivatives_contain_the_exact_ones() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = rng.uniform(0.5, 2.0, size=3)
        value, grad, hess = parts(family(p, p))
        e = formula(*(Exact.variable(float(v), j, 3) for j, v in enumerate(p)))
        assert holds(value, e.value)
        for j in range(3):
            assert holds(grad[j], e.grad[j])
            for k in range(j, 3):
                assert holds(hess[j, k], e.hess[j][k])
        # At a point, each enclosure is a few ulps wide.
        assert value.hi - value.lo <= 1e-13 * (1 + abs(value.lo))


def test_box_derivatives_contain_the_exact_ones_at_points_of_the_box() -> None:
    lo, hi = np.array([0.8, 1.0, 0.5]), np.array([1.2, 1.5, 0.9])
    value, grad, hess = parts(family(lo, hi))
    rng = np.random.default_rng(4)
    corners = [np.array(c) for c in itertools.product(*zip(lo, hi))]
    for p in corners + [rng.uniform(lo, hi) for _ in range(30)]:
        e = formula(*(Exact.variable(float(v), j, 3) for j, v in enumerate(p)))
        assert holds(value, e.value)
        for j, k in itertools.product(range(3), range(3)):
            assert holds(grad[j], e.grad[j]) and holds(hess[min(j, k), max(j, k)], e.hess[j][k])


def test_model_second_derivatives_contain_exact_ones_in_the_box() -> None:
    """(A, B2)'s second derivatives over the paper box hold the exact ones at
    its vertices and at random points, with the geometry at its midpoints
    (inside the geometry's enclosures)."""
    model = MacPherson.paper_uncertain()
    names = list(model.uncertain)
    first, second = model.second_derivatives(names)
    geometry = model._geometry
    box = [model.uncertain[n] for n in names]
    rng = np.random.default_rng(5)
    corners = [list(c) for c in itertools.product(*box)]
    points = corners[:8] + [[rng.uniform(a, b) for a, b in box] for _ in range(4)]
    d = len(names)
    checked = 0
    for point in points:
        p: dict[str, Any] = {n: Fraction(float(getattr(model.nominal, n))) for n in PHYSICAL}
        for j, (n, v) in enumerate(zip(names, point)):
            p[n] = Exact.variable(float(v), j, d)
        g = {name: Fraction(getattr(geometry, name).mid) for name in "LcSPG"}
        cells = _entries(p, type(geometry)(**g))
        for (i, col), key in _A_LAYOUT.items():
            cell = cells[key]
            if not isinstance(cell, Exact):
                continue
            for j, a in enumerate(names):
                dA = first[a][0]
                assert Fraction(dA.lo[i, col]) <= cell.grad[j] <= Fraction(dA.hi[i, col])
                for k in range(j, d):
                    H = second[a, names[k]][0]
                    assert Fraction(H.lo[i, col]) <= cell.hess[j][k] <= Fraction(H.hi[i, col])
                    checked += 1
    assert checked > 500


def test_a_zero_divisor_at_a_point_is_an_error() -> None:
    # 1 / (p - 1) at p = 1: the box [1, 1] divides by [0, 0].
    with pytest.raises(ValueError, match="could not be evaluated"):
        function_family(lambda p: [[1.0 / (p[0] - 1.0)]], [1.0], [1.0])
