"""Exact residuals I - W V of complex float matrices, for verified inverses.

A residual computed in floats (or in interval arithmetic) is off by about
u |W| |V|, which is u cond(V) where the residual itself is that small; the
verified inverse then carries u cond(V) ||W|| of width. Summed exactly, the
residual is known to an ulp of itself.

Two exact ways, the same results:

- **Split products** (the fast path). Veltkamp's split writes each float as
  hi + lo exactly, each half with at most 26 significant bits, so each of the
  four half-products of a b is a float exactly, barring underflow and
  overflow (the entries' magnitudes are checked first). ``math.fsum`` keeps
  exact partial sums and rounds once: to nearest in CPython on IEEE doubles,
  and in any case to one of the two floats around the exact sum: within a
  float step of it, which is what the callers' error bounds take.
- **Integers** (any finite floats). Every float is an integer times a power of
  two, so each entry's sum of products is an exact integer N times 2^e; only
  the final rounding to nearest is done on a fraction.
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


_SPLITTER = 134217729.0
# Nonzero magnitudes in [2^-400, 2^500] keep the splits and the half-products
# of every pair clear of underflow and overflow (products >= 2^-906 > 2^-1022).
_SMALLEST, _LARGEST = 2.0**-400, 2.0**500


def _splittable(*xs: FloatArray) -> bool:
    for x in xs:
        a = np.abs(x)
        if not (np.isfinite(a).all() and (a <= _LARGEST).all()):
            return False
        if ((a > 0) & (a < _SMALLEST)).any():
            return False
    return True


def _halves(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(hi, lo) with hi + lo = x exactly, each with at most 26 significant bits."""
    c = _SPLITTER * x
    hi = c - (c - x)
    return hi, x - hi


def _products(a: FloatArray, b: FloatArray) -> FloatArray:
    """P[i, j] holds 4 n floats that sum exactly to sum_k a[i, k] b[k, j]."""
    ah, al = _halves(a)
    bh, bl = _halves(b)
    parts = [x[:, :, None] * y[None, :, :] for x in (ah, al) for y in (bh, bl)]  # (n, k, n)
    return np.concatenate(parts, axis=1).transpose(0, 2, 1)  # (n, n, 4 k)


def complex_residual(W: ComplexArray, V: ComplexArray) -> ComplexArray:
    """I - W V, each part within one float step of its exact value (to nearest on
    both paths, where fsum rounds to nearest as CPython's does)."""
    n = V.shape[0]
    out = np.empty((n, n), dtype=np.complex128)
    Wr, Wi, Vr, Vi = W.real.copy(), W.imag.copy(), V.real.copy(), V.imag.copy()
    if _splittable(Wr, Wi, Vr, Vi):
        # Re = [I] - Wr Vr + Wi Vi, Im = -(Wr Vi + Wi Vr); every negation is exact.
        re_terms = np.concatenate([-_products(Wr, Vr), _products(Wi, Vi)], axis=2)
        im_terms = -np.concatenate([_products(Wr, Vi), _products(Wi, Vr)], axis=2)
        for i in range(n):
            for j in range(n):
                real = math.fsum(re_terms[i, j].tolist() + ([1.0] if i == j else []))
                out[i, j] = complex(real, math.fsum(im_terms[i, j].tolist()))
        return out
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
