"""Rigorous enclosures of sin and cos at exact arguments, by rational arithmetic.

The model's geometry needs sin and cos of its angles. ``math.sin`` rounds to
nearest with no guarantee on the last bit, so it cannot give a bound. Here the
argument (a float, hence an exact rational, or a sum of floats) is kept exact
and the Taylor series is summed in :class:`fractions.Fraction` until the
alternating tail is below 2^-80 of one; the partial sum then brackets the true
value, and the bracket is rounded outward to floats.
"""

from __future__ import annotations

import functools
from fractions import Fraction

from ivexpm._core import Interval

# The tail bound below needs a decreasing tail; the geometry's angles are far
# inside this range, and larger arguments would only cost more terms.
_MAX_ARGUMENT = Fraction(8)
_TAIL = Fraction(1, 2**80)


@functools.lru_cache(maxsize=256)
def _series(x: Fraction, first_power: int) -> Interval:
    """Encloses sum_k (-1)^k x^(2k+p) / (2k+p)! for p = first_power (1: sin, 0: cos)."""
    if abs(x) > _MAX_ARGUMENT:
        raise ValueError(f"angle {float(x)} rad is outside [-8, 8]")
    term = Fraction(1)
    for k in range(1, first_power + 1):
        term = term * x / k
    total = Fraction(0)
    k = first_power
    while True:
        total += term
        nxt = -term * x * x / ((k + 1) * (k + 2))
        k += 2
        # Once the terms shrink they keep shrinking (|x| <= 8 < k), so the
        # alternating tail lies between 0 and the next term.
        if abs(nxt) <= abs(term) and abs(nxt) <= _TAIL and k > abs(x):
            lo, hi = sorted((total, total + nxt))
            return Interval(lo, hi)  # each bound rounded outward by the core
        term = nxt


def sin(*parts: float) -> Interval:
    """Encloses sin(sum(parts)), the sum taken exactly.

    >>> s = sin(0.5)
    >>> s.lo <= 0.479425538604203 <= s.hi and s.wid < 1e-16
    True
    """
    return _series(sum((Fraction(p) for p in parts), Fraction(0)), 1)


def cos(*parts: float) -> Interval:
    """Encloses cos(sum(parts)), the sum taken exactly.

    >>> c = cos(0.5, 0.25)
    >>> c.lo <= 0.7316888688738209 <= c.hi
    True
    """
    return _series(sum((Fraction(p) for p in parts), Fraction(0)), 0)
