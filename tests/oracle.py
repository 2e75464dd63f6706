"""High-precision reference values for the tests (mpmath, >= 30 correct digits)."""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import gmpy2
from mpmath import mp, mpf


def _matmul(a: list[list[Any]], b: list[list[Any]]) -> list[list[Any]]:
    """The product of two matrices of gmpy2 floats: each entry is the correctly
    rounded sum of the rounded products."""
    bt = list(zip(*b))
    return [[gmpy2.fsum(map(gmpy2.mul, row, col)) for col in bt] for row in a]


def expm_mp(m: Sequence[Sequence[Any]], t: Any, digits: int = 32) -> list[list[mpf]]:
    """exp(M t) for a point matrix, correct to about ``digits`` significant digits
    relative to the largest intermediate, which the working precision covers.

    Scaling and squaring with a Taylor series at raised precision: the extra
    digits absorb the cancellation of up to ``e^||M t||`` in the squarings. The
    arithmetic is gmpy2's (MPFR, the library mpmath's own backend wraps) at the
    binary precision mpmath gives those digits, about four times faster than
    mpmath's Python-level numbers; the results are mpmath numbers.
    """
    n = len(m)
    norm = max(sum(abs(float(x)) for x in row) for row in m) * abs(t)
    extra = int(0.5 * norm) + 12
    s = 0
    while norm / 2**s > 0.5:
        s += 1
    with mp.workdps(digits + extra):
        with gmpy2.context(gmpy2.get_context(), precision=mp.prec, round=gmpy2.RoundToNearest):
            x = [[gmpy2.mul_2exp(_mpfr(v) * _mpfr(t), -s) for v in row] for row in m]
            e = [[gmpy2.mpfr(int(i == j)) for j in range(n)] for i in range(n)]
            term = [row[:] for row in e]
            tol = gmpy2.mpfr(10) ** (-(digits + extra + 5))
            for k in range(1, 200):
                term = [[v / k for v in row] for row in _matmul(term, x)]
                e = [[e[i][j] + term[i][j] for j in range(n)] for i in range(n)]
                if max(abs(v) for row in term for v in row) < tol:
                    break
            for _ in range(s):
                e = _matmul(e, e)
        # Exact: the working precision holds every mantissa.
        return [[mpf(_man_exp(v)) for v in row] for row in e]


def _mpfr(v: Any) -> Any:
    """A float, an int or an mpmath number as a gmpy2 float of the context's precision."""
    if isinstance(v, mpf):
        sign, man, exp, _ = v._mpf_  # (-1)^sign man 2^exp; man_exp drops the sign
        return gmpy2.mul_2exp(gmpy2.mpfr(-int(man) if sign else int(man)), int(exp))
    return gmpy2.mpfr(v)


def _man_exp(v: Any) -> tuple[int, int]:
    man, exp = v.as_mantissa_exp()
    return int(man), int(exp)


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
