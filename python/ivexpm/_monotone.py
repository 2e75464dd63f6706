"""Tight enclosures of scalar functions of a parameter box, by monotonicity.

Evaluating a formula in interval arithmetic encloses its range, but a
parameter that occurs twice (``ms / (ms + mu s2)``) is treated as two
independent ones and the bound widens. Here the formula is first evaluated on
:class:`Dual` numbers, which carry interval enclosures of the partial
derivatives over the whole box. Where a derivative has a fixed sign the
function is monotone in that parameter, so its minimum and maximum lie on
faces of the box: the lower bound is evaluated with that parameter fixed at
the minimising endpoint, and the upper bound at the other. Only parameters of
unknown sign stay intervals. Every step is interval arithmetic with directed
rounding, so the result is rigorous.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Union

from ivexpm._core import Dual2 as Dual2  # second derivatives, in the core
from ivexpm._core import Interval

Scalar = Union[float, Interval]


class Dual:
    """An interval value with interval partial derivatives (forward mode)."""

    __slots__ = ("grad", "value")

    def __init__(self, value: Interval, grad: tuple[Interval, ...]) -> None:
        self.value = value
        self.grad = grad

    def _lift(self, other: Dual | Scalar) -> Dual:
        if isinstance(other, Dual):
            return other
        value = other if isinstance(other, Interval) else Interval(other)
        return Dual(value, tuple(Interval(0.0) for _ in self.grad))

    def __add__(self, other: Dual | Scalar) -> Dual:
        o = self._lift(other)
        return Dual(self.value + o.value, tuple(a + b for a, b in zip(self.grad, o.grad)))

    __radd__ = __add__

    def __sub__(self, other: Dual | Scalar) -> Dual:
        o = self._lift(other)
        return Dual(self.value - o.value, tuple(a - b for a, b in zip(self.grad, o.grad)))

    def __rsub__(self, other: Dual | Scalar) -> Dual:
        return self._lift(other) - self

    def __neg__(self) -> Dual:
        return Dual(-self.value, tuple(-g for g in self.grad))

    def __mul__(self, other: Dual | Scalar) -> Dual:
        o = self._lift(other)
        return Dual(
            self.value * o.value,
            tuple(a * o.value + self.value * b for a, b in zip(self.grad, o.grad)),
        )

    __rmul__ = __mul__

    def __truediv__(self, other: Dual | Scalar) -> Dual:
        o = self._lift(other)
        q = self.value / o.value
        # d(u/v) = (du - q dv) / v
        return Dual(q, tuple((a - q * b) / o.value for a, b in zip(self.grad, o.grad)))

    def __rtruediv__(self, other: Dual | Scalar) -> Dual:
        return self._lift(other) / self


Formula = Callable[[Mapping[str, object]], object]


def enclose(formula: Formula, box: Mapping[str, Interval]) -> Interval:
    """Encloses the range of ``formula`` over ``box``, using monotonicity.

    ``formula`` takes a mapping of parameter name to value and uses only
    ``+ - * /``, so it runs on floats, :class:`Interval` and :class:`Dual`.

    >>> from ivexpm import Interval
    >>> box = {"m": Interval(1, 2), "k": Interval(3, 4)}
    >>> f = lambda p: p["m"] / (p["m"] + p["k"])   # m occurs twice
    >>> naive = f(box); tight = enclose(f, box)
    >>> (round(naive.lo, 4), round(naive.hi, 4)), (round(tight.lo, 4), round(tight.hi, 4))
    ((0.1667, 0.5), (0.2, 0.4))
    """
    names = [n for n, v in box.items() if v.wid > 0]
    if not names:
        return _as_interval(formula(box))
    duals: dict[str, object] = dict(box)
    zero = Interval(0.0)
    for i, name in enumerate(names):
        grad = tuple(Interval(1.0) if j == i else zero for j in range(len(names)))
        duals[name] = Dual(box[name], grad)
    d = formula(duals)
    if not isinstance(d, Dual):  # the formula ignores every uncertain parameter
        return _as_interval(d)
    low: dict[str, object] = dict(box)
    high: dict[str, object] = dict(box)
    for name, g in zip(names, d.grad):
        v = box[name]
        if g.lo >= 0.0:
            low[name], high[name] = Interval(v.lo), Interval(v.hi)
        elif g.hi <= 0.0:
            low[name], high[name] = Interval(v.hi), Interval(v.lo)
    lo = max(_as_interval(formula(low)).lo, d.value.lo)
    hi = min(_as_interval(formula(high)).hi, d.value.hi)
    return Interval(lo, hi)


def _as_interval(x: object) -> Interval:
    if isinstance(x, Interval):
        return x
    if isinstance(x, Dual):
        return x.value
    return Interval(float(x))  # type: ignore[arg-type]
