"""The scalar Interval against exact rational arithmetic."""

from __future__ import annotations

import math
import pickle
from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ivexpm import Interval

floats = st.floats(allow_nan=False, allow_infinity=False, width=64)


def is_down(lo: float, x: Fraction) -> bool:
    if lo == -math.inf:
        return x < Fraction(-1.7976931348623157e308)
    up = math.nextafter(lo, math.inf)
    return Fraction(lo) <= x and (up == math.inf or x < Fraction(up))


def is_up(hi: float, x: Fraction) -> bool:
    if hi == math.inf:
        return x > Fraction(1.7976931348623157e308)
    down = math.nextafter(hi, -math.inf)
    return Fraction(hi) >= x and (down == -math.inf or x > Fraction(down))


@settings(max_examples=2000)
@given(floats, floats)
def test_point_operations_are_exactly_rounded(a: float, b: float) -> None:
    x, y = Interval(a), Interval(b)
    for op, exact in (
        (x + y, Fraction(a) + Fraction(b)),
        (x - y, Fraction(a) - Fraction(b)),
        (x * y, Fraction(a) * Fraction(b)),
    ):
        assert is_down(op.lo, exact) and is_up(op.hi, exact)
    if b != 0:
        q = x / y
        exact = Fraction(a) / Fraction(b)
        assert is_down(q.lo, exact) and is_up(q.hi, exact)


@settings(max_examples=1000)
@given(floats, floats, floats)
def test_mixed_float_operands(a: float, b: float, c: float) -> None:
    lo, hi = min(a, b), max(a, b)
    x = Interval(lo, hi)
    s = x + c
    assert is_down(s.lo, Fraction(lo) + Fraction(c)) and is_up(s.hi, Fraction(hi) + Fraction(c))
    r = c - x
    assert is_down(r.lo, Fraction(c) - Fraction(hi)) and is_up(r.hi, Fraction(c) - Fraction(lo))


def test_api_and_examples() -> None:
    x = Interval(1, 2)
    assert (x.lo, x.hi, x.mid, x.rad) == (1.0, 2.0, 1.5, 0.5)
    assert Interval(-2, 1).sqr() == Interval(0, 4)
    assert Interval(4, 9).sqrt() == Interval(2, 3)
    assert Interval(-3, 1).abs() == Interval(0, 3)
    assert abs(Interval(-3, -1)) == Interval(1, 3)
    assert 1.5 in x and 3 not in x
    assert Interval(1, 2) / Interval(0, 1) == Interval(1, math.inf)
    assert Interval(1, 2) / Interval(-1, 1) == Interval(-math.inf, math.inf)
    assert repr(Interval(0.5, 1)) == "Interval(0.5, 1.0)"
    assert pickle.loads(pickle.dumps(x)) == x
    tenth = Interval(1) / 10
    assert tenth.lo < Fraction(1, 10) < tenth.hi


def test_integers_beyond_2_53_are_enclosed() -> None:
    big = 2**60 + 1
    s = Interval(0) + big
    assert Fraction(s.lo) <= big <= Fraction(s.hi)


@pytest.mark.parametrize(
    "args, kind, words",
    [
        ((float("nan"),), ValueError, "NaN"),
        ((1.0, float("nan")), ValueError, "NaN"),
        ((2.0, 1.0), ValueError, "invalid bounds"),
        ((math.inf, math.inf), ValueError, "invalid bounds"),
        (("one",), ValueError, "lo = 'one' is not a decimal number"),
        ((1.0, b"2"), TypeError, "hi must be a real number"),
        (([1.0],), TypeError, "lo must be a real number"),
    ],
)
def test_bad_construction(args: tuple[object, ...], kind: type[Exception], words: str) -> None:
    with pytest.raises(kind, match=words):
        Interval(*args)  # type: ignore[arg-type]


def test_empty_results_raise_value_error() -> None:
    with pytest.raises(ValueError, match="empty"):
        Interval(-2, -1).sqrt()
    with pytest.raises(ValueError, match="empty"):
        Interval(1, 2) / Interval(0)
    with pytest.raises(ValueError, match="empty"):
        Interval(0, 1).intersection(Interval(2, 3))
    with pytest.raises(TypeError):
        Interval(1) + "a"  # type: ignore[operator]


@settings(max_examples=1500)
@given(
    st.one_of(
        st.integers(-(2**1100), 2**1100),
        st.fractions(max_denominator=10**30),
        st.decimals(allow_nan=False, allow_infinity=False, places=None),
        st.builds(lambda f: f"{f}", st.fractions(max_denominator=10**12)),
        st.builds(lambda m, e: f"{m}e{e}", st.integers(-(10**25), 10**25), st.integers(-330, 330)),
    )
)
def test_constructed_bounds_are_the_tightest_floats_around_the_exact_number(x: object) -> None:
    # The core's conversion (ints, Fraction, Decimal, decimal and fraction
    # strings): the floats just below and just above the exact rational.
    exact = Fraction(x)  # type: ignore[arg-type]
    iv = Interval(x)  # type: ignore[arg-type]
    assert is_down(iv.lo, exact) and is_up(iv.hi, exact)


def test_a_longdouble_beyond_the_floats_is_enclosed_without_a_warning() -> None:
    import warnings

    import numpy as np

    big = np.longdouble("1e400")
    if not np.isfinite(big):
        pytest.skip("longdouble is float64 on this platform")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        iv = Interval(big)  # type: ignore[arg-type]
        neg = Interval(-big)  # type: ignore[arg-type]
    assert (iv.lo, iv.hi) == (1.7976931348623157e308, math.inf)
    assert (neg.lo, neg.hi) == (-math.inf, -1.7976931348623157e308)


@settings(max_examples=600)
@given(
    st.floats(-60.0, 60.0),
    st.sampled_from([0.0, 1e-12, 1e-4, 2e-3, 0.3, 2.0, 7.0]),
    st.floats(0.0, 1.0),
)
def test_sin_and_cos_contain_40_digit_values(x: float, width: float, at: float) -> None:
    from mpmath import mp, mpf

    iv = Interval(x, x + width)
    s, c = iv.sin(), iv.cos()
    with mp.workdps(40):
        for y in (mpf(iv.lo), mpf(iv.hi), mpf(iv.lo) + (mpf(iv.hi) - mpf(iv.lo)) * mpf(at)):
            assert mpf(s.lo) <= mp.sin(y) <= mpf(s.hi)
            assert mpf(c.lo) <= mp.cos(y) <= mpf(c.hi)
    assert -1.0 <= s.lo <= s.hi <= 1.0 and -1.0 <= c.lo <= c.hi <= 1.0
