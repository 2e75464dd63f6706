"""Exact residuals I - W V of float matrices, for verified inverses.

A residual computed in floats (or in interval arithmetic) is off by about
u |W| |V|, which is u cond(V) where the residual itself is that small; the
verified inverse then carries u cond(V) ||W|| of width. Summed exactly, the
residual is known to an ulp of itself. Every float is an integer times a power
of two, so each entry's sum of products is an exact integer N times 2^e;
only the final rounding to a float bracket is done on a fraction.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def _integer(x: float) -> tuple[int, int]:
    """(m, e) with x = m 2^e exactly, m an integer."""
    frac, exp = math.frexp(x)
    return int(math.ldexp(frac, 53)), exp - 53


def _exact(products: Iterable[tuple[float, float, int]], constant: int) -> Fraction:
    """constant + sum of s a b over (a, b, s), exactly."""
    parts = [(constant, 0)] if constant else []
    for a, b, s in products:
        ma, ea = _integer(a)
        mb, eb = _integer(b)
        parts.append((s * ma * mb, ea + eb))
    if not parts:
        return Fraction(0)
    low = min(e for _, e in parts)
    total = sum(m << (e - low) for m, e in parts)
    return Fraction(total) * (Fraction(2) ** low)


def _bracket(x: Fraction) -> tuple[float, float]:
    """The floats just below and above x (the same float where x is one)."""
    near = float(x)  # correctly rounded
    exact = Fraction(near)
    lo = near if exact <= x else math.nextafter(near, -math.inf)
    hi = near if exact >= x else math.nextafter(near, math.inf)
    return lo, hi


def real_residual(W: FloatArray, V: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Bounds (lo, hi) of I - W V, each entry one float step wide at most."""
    n = V.shape[0]
    lo = np.empty((n, n))
    hi = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            terms = ((float(W[i, k]), float(V[k, j]), -1) for k in range(n))
            lo[i, j], hi[i, j] = _bracket(_exact(terms, int(i == j)))
    return lo, hi


def complex_residual(W: ComplexArray, V: ComplexArray) -> ComplexArray:
    """I - W V, each part rounded to nearest from its exact value (so within u of it)."""
    n = V.shape[0]
    out = np.empty((n, n), dtype=np.complex128)
    for i in range(n):
        for j in range(n):
            w = [(float(W[i, k].real), float(W[i, k].imag)) for k in range(n)]
            v = [(float(V[k, j].real), float(V[k, j].imag)) for k in range(n)]
            re = _exact(
                [(a[0], b[0], -1) for a, b in zip(w, v)] + [(a[1], b[1], 1) for a, b in zip(w, v)],
                int(i == j),
            )
            im = _exact(
                [(a[0], b[1], -1) for a, b in zip(w, v)] + [(a[1], b[0], -1) for a, b in zip(w, v)],
                0,
            )
            out[i, j] = complex(float(re), float(im))
    return out
