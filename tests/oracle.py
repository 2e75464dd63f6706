"""High-precision reference values for the tests (mpmath, >= 30 correct digits)."""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import mpmath
from mpmath import mp, mpf


def _matmul(a: list[list[mpf]], b: list[list[mpf]]) -> list[list[mpf]]:
    bt = list(zip(*b))
    return [[mpmath.fdot(row, col) for col in bt] for row in a]


def expm_mp(m: Sequence[Sequence[float]], t: float, digits: int = 32) -> list[list[mpf]]:
    """exp(M t) for a point matrix, correct to about ``digits`` significant digits
    relative to the largest intermediate, which the working precision covers.

    Scaling and squaring with a Taylor series at raised precision: the extra
    digits absorb the cancellation of up to ``e^||M t||`` in the squarings.
    """
    n = len(m)
    norm = max(sum(abs(float(x)) for x in row) for row in m) * abs(t)
    extra = int(0.5 * norm) + 12
    with mp.workdps(digits + extra):
        a = [[mpf(m[i][j]) * mpf(t) for j in range(n)] for i in range(n)]
        s = 0
        while norm / 2**s > 0.5:
            s += 1
        scale = mpf(2) ** (-s)
        x = [[v * scale for v in row] for row in a]
        eye = [[mpf(1) if i == j else mpf(0) for j in range(n)] for i in range(n)]
        e = [row[:] for row in eye]
        term = [row[:] for row in eye]
        tol = mpf(10) ** (-(digits + extra + 5))
        for k in range(1, 200):
            term = [[v / k for v in row] for row in _matmul(term, x)]
            e = [[e[i][j] + term[i][j] for j in range(n)] for i in range(n)]
            if max(abs(v) for row in term for v in row) < tol:
                break
        for _ in range(s):
            e = _matmul(e, e)
        return [[+v for v in row] for row in e]


def exact_inverse(t: Any) -> list[list[Fraction]]:
    """The exact inverse of a float matrix, by Gauss-Jordan over the rationals."""
    n = t.shape[0]
    m = [
        [Fraction(float(t[i, j])) for j in range(n)] + [Fraction(int(i == j)) for j in range(n)]
        for i in range(n)
    ]
    for c in range(n):
        p = next(r for r in range(c, n) if m[r][c] != 0)
        m[c], m[p] = m[p], m[c]
        m[c] = [v / m[c][c] for v in m[c]]
        for r in range(n):
            if r != c:
                m[r] = [a - m[r][c] * b for a, b in zip(m[r], m[c])]
    return [row[n:] for row in m]
