"""Property-based tests of the whole public Python API (hypothesis).

Every call must either raise a documented exception -- ``ValueError`` or
``TypeError``, raised by the library itself, never ``OverflowError``,
``ZeroDivisionError``, ``IndexError``, ``RuntimeError``, a pyo3 panic or an error
from inside numpy -- or return a result that encloses the exact value:

* ``Interval`` and ``IntervalMatrix`` arithmetic against exact
  :class:`fractions.Fraction` arithmetic on exact members of the operands
  (their float bounds, rational points between them, and reals beyond every
  float inside unbounded intervals);
* ``expm`` (every method) against 40-digit ``mpmath.expm`` at sampled point
  matrices with float entries (vertices and interior points), which mpmath
  takes exactly;
* ``simulate`` against the 40-digit exponential of the augmented matrix
  times the initial state, at sampled points of the box, and for a tube at
  times between the grid points.

Bounds are never NaN, and an exact value beyond the floats forces an infinite
bound. Known bugs of issue 13 are fenced off where they would stop a property,
each at a line marked ``# known: issue 13 item N``, and each has its own
regression test; they are fixed, and the fences left are budget choices (small
orders and Taylor levels). Bugs these properties found beyond issue 13 (a tube
that missed, balancing that lost a matrix, NaN from 0 * inf) have regression
tests too.

Budgets: the ``ci`` hypothesis profile (the default, ``tests/conftest.py``)
runs this file in well under a minute. For a long run by hand::

    HYPOTHESIS_PROFILE=thorough python -m pytest tests/test_properties.py

and ``--hypothesis-seed=N`` to replay a seed.
"""

from __future__ import annotations

import math
import os
import random
import re
import sys
import traceback
import warnings
from collections.abc import Callable, Sequence
from fractions import Fraction
from typing import Any

import mpmath
import numpy as np
import pytest
from hypothesis import Phase, assume, given, reject, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from mpmath import mp, mpf

import ivexpm
from ivexpm import Interval, IntervalMatrix, MacPherson, expm, simulate, tight
from ivexpm.inputs import SNAP, Sine, Step

MAX = sys.float_info.max
INF = math.inf
# A real beyond every float: a member of every interval unbounded on that side.
BEYOND = Fraction(2) ** 1100
METHODS = ("taylor", "horner", "scaling_squaring", "tight")
# Above this ||M t|| the 40-digit oracle would need too many digits (cancellation).
ORACLE_NORM = 40.0

THIS_FILE = os.path.abspath(__file__)
NUMPY_DIR = os.path.dirname(np.__file__)


def examples(share: float) -> int:
    """A share of the profile's max_examples, for the costlier properties."""
    return max(5, int(settings().max_examples * share))


# For the xfail tests of known bugs: stop at the first failure, without shrinking it.
known_bug = settings(
    phases=(Phase.explicit, Phase.reuse, Phase.generate), report_multiple_bugs=False
)


# ---------------------------------------------------------------------------
# What a call may do: return, or raise a documented error.

# Messages that come from numpy or the interpreter, not from a check of the library.
INTERNAL = re.compile(
    r"cannot reshape|could not be broadcast|zero-size array|inhomogeneous|"
    r"setting an array element|not subscriptable|is not iterable|has no attribute|"
    r"unhashable|positional argument|required positional|internal error|"
    r"unsupported operand|can't multiply|not supported between|object cannot be interpreted"
)


def innermost_file(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    return os.path.abspath(frames[-1].filename) if frames else THIS_FILE


def check_documented(exc: BaseException) -> None:
    """Fails unless ``exc`` is a ValueError or TypeError of the library's own."""
    if isinstance(exc, (KeyboardInterrupt, SystemExit)):
        raise exc
    name = type(exc).__name__
    where = innermost_file(exc)
    detail = f"{name}: {exc} (raised in {where})"
    assert isinstance(exc, (ValueError, TypeError)), f"undocumented exception {detail}"
    assert not isinstance(exc, (IndexError, ArithmeticError)), f"undocumented exception {detail}"
    assert not where.startswith(NUMPY_DIR), f"an error from inside numpy: {detail}"
    if INTERNAL.search(str(exc)) and where != THIS_FILE:
        raise AssertionError(f"an internal error, not a documented one: {detail}")


def attempt(
    fn: Callable[..., Any],
    *args: Any,
    known: Callable[[BaseException], bool] | None = None,
    **kwargs: Any,
) -> tuple[bool, Any]:
    """(True, result), or (False, exc) for a documented error; anything else fails.
    An error that ``known`` recognises as a known bug discards the example."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return True, fn(*args, **kwargs)
    except BaseException as exc:  # noqa: B036 -- a pyo3 PanicException is a BaseException
        if known is not None and not isinstance(exc, KeyboardInterrupt) and known(exc):
            reject()
        check_documented(exc)
        return False, exc


def must_raise(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> BaseException:
    ok, out = attempt(fn, *args, **kwargs)
    assert not ok, f"expected ValueError or TypeError, got {out!r}"
    return out


# ---------------------------------------------------------------------------
# Values, intervals and exact members.

SPECIAL = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    2.2250738585072014e-308,  # smallest normal
    -2.2250738585072014e-308,
    2.225073858507201e-308,  # largest subnormal
    1e-308,
    -1e-308,
    1e-300,
    2.0**-53,
    0.1,
    1 / 3,
    1.0,
    -1.0,
    2.0,
    2.0**53,
    1e300,
    1e308,
    -1e308,
    MAX,
    -MAX,
]
finite = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=False, allow_infinity=False),
    st.floats(-10, 10),
    st.integers(-64, 64).map(float),
)
extended = st.one_of(finite, st.sampled_from([INF, -INF]))
anything = st.one_of(extended, st.just(math.nan))


def ordered(pair: tuple[float, float]) -> tuple[float, float]:
    a, b = pair
    return (a, b) if a <= b else (b, a)


interval_bounds = (
    st.tuples(extended, extended).map(ordered).filter(lambda p: p[0] < INF and p[1] > -INF)
)
intervals = interval_bounds.map(lambda p: Interval(*p))


def members(lo: float, hi: float) -> list[Fraction]:
    """Exact reals in [lo, hi]: the finite bounds, points between them, and
    reals beyond every float on an unbounded side."""
    if math.isfinite(lo) and math.isfinite(hi):
        a, b = Fraction(lo), Fraction(hi)
        return [a, b, (a + b) / 2, a + (b - a) / 3]
    if math.isfinite(hi):
        b = Fraction(hi)
        return [b, b - 1, b - BEYOND, min(b, Fraction(-MAX))]
    if math.isfinite(lo):
        a = Fraction(lo)
        return [a, a + 1, a + BEYOND, max(a, Fraction(MAX))]
    return [Fraction(0), Fraction(-1), BEYOND, -BEYOND]


def encloses(lo: float, hi: float, x: Any) -> bool:
    """x in [lo, hi], compared exactly (Fraction and mpf against floats, inf included)."""
    return bool(lo <= x <= hi)


def assert_valid(lo: float, hi: float, what: str) -> None:
    assert not (math.isnan(lo) or math.isnan(hi)), f"{what}: NaN bound [{lo}, {hi}]"
    assert lo <= hi and lo < INF and hi > -INF, f"{what}: invalid bounds [{lo}, {hi}]"


def assert_interval_encloses(r: Interval, xs: Sequence[Fraction], what: str) -> None:
    assert isinstance(r, Interval), f"{what}: got {type(r).__name__}"
    assert_valid(r.lo, r.hi, what)
    for x in xs:
        assert encloses(r.lo, r.hi, x), f"{what} = {r!r} misses {x} (~{float(x)!r})"


# ---------------------------------------------------------------------------
# Interval


@given(anything, st.one_of(st.none(), anything))
def test_interval_construction(a: float, b: float | None) -> None:
    lo, hi = a, (a if b is None else b)
    bad = math.isnan(lo) or math.isnan(hi) or lo > hi or lo == INF or hi == -INF
    if bad:
        err = must_raise(Interval, a) if b is None else must_raise(Interval, a, b)
        assert isinstance(err, ValueError)
        return
    r = Interval(a) if b is None else Interval(a, b)
    assert (r.lo, r.hi) == (lo, hi)
    assert r == Interval(r.lo, r.hi) and hash(r) == hash(Interval(r.lo, r.hi))


def exact_value(x: Any) -> Fraction:
    if isinstance(x, (bool, np.bool_)):
        return Fraction(int(x))
    if isinstance(x, (np.floating, np.integer)):
        if isinstance(x, np.longdouble):
            return Fraction(*x.as_integer_ratio())
        return Fraction(x.item())
    return Fraction(x)


# Numbers that a float holds exactly, of every accepted type.
exact_numbers = st.one_of(
    finite,
    st.integers(-(2**53), 2**53),
    finite.map(np.float64),
    st.floats(width=32, allow_nan=False, allow_infinity=False).map(np.float32),
    st.integers(-(2**31), 2**31 - 1).map(np.int32),
    st.integers(-(2**53), 2**53).map(np.int64),
    st.booleans(),
)


@given(exact_numbers)
def test_interval_holds_exact_numbers(x: Any) -> None:
    ok, r = attempt(Interval, x)
    if ok:
        assert_interval_encloses(r, [exact_value(x)], f"Interval({x!r})")
        assert r.wid == 0.0


# known: issue 13 item 1 -- inputs a float cannot hold are rounded to nearest,
# so the interval need not hold the number given.
inexact_numbers = st.one_of(
    st.integers(2**53 + 1, 2**80),
    st.integers(-(2**80), -(2**53) - 1),
    st.fractions(max_denominator=10**6),
    st.decimals(allow_nan=False, allow_infinity=False, places=12),
    st.integers(2**53 + 1, 2**62).map(np.int64),
    st.fractions(max_denominator=1000).map(lambda q: np.longdouble(q.numerator) / q.denominator),
    st.sampled_from(["0.1", "1e-400", "-2.5", "1/3"]),
    st.sampled_from([10**400, -(10**400)]),
)


@known_bug
@given(inexact_numbers)
def test_interval_encloses_inexact_inputs(x: Any) -> None:
    ok, r = attempt(Interval, x)
    if ok:
        exact = Fraction(x) if isinstance(x, str) else exact_value(x)
        assert_interval_encloses(r, [exact], f"Interval({x!r})")


def int_operands() -> st.SearchStrategy[int]:
    return st.one_of(st.integers(-(2**60), 2**60), st.integers(-(2**200), 2**200))


operands = st.one_of(
    intervals.map(lambda r: ("interval", r)),
    finite.map(lambda v: ("float", v)),
    int_operands().map(lambda v: ("int", v)),
)


def operand_members(kind: str, v: Any) -> list[Fraction]:
    return members(v.lo, v.hi) if kind == "interval" else [Fraction(v)]


@given(intervals, operands, st.sampled_from(["+", "-", "*", "/"]), st.booleans())
def test_interval_arithmetic_encloses(
    x: Interval, other: tuple[str, Any], op: str, reflected: bool
) -> None:
    kind, y = other
    a, b = (y, x) if reflected else (x, y)
    am = operand_members(kind, a) if reflected else members(x.lo, x.hi)
    bm = members(x.lo, x.hi) if reflected else operand_members(kind, b)
    fn = {
        "+": lambda p, q: p + q,
        "-": lambda p, q: p - q,
        "*": lambda p, q: p * q,
        "/": lambda p, q: p / q,
    }[op]
    ok, r = attempt(fn, a, b)
    divisor_zero = op == "/" and all(q == 0 for q in bm)
    if divisor_zero:
        assert not ok, f"{a!r} / {b!r} = {r!r}: division by [0, 0] must raise"
        return
    assert ok, f"{a!r} {op} {b!r} raised {r!r}"
    exact = [fn(p, q) for p in am for q in bm if not (op == "/" and q == 0)]
    assert_interval_encloses(r, exact, f"{a!r} {op} {b!r}")


@given(intervals)
def test_interval_unary_operations_enclose(x: Interval) -> None:
    xs = members(x.lo, x.hi)
    assert_interval_encloses(-x, [-p for p in xs], f"-{x!r}")
    assert +x == x
    assert_interval_encloses(x.sqr(), [p * p for p in xs], f"{x!r}.sqr()")
    assert_interval_encloses(x.abs(), [abs(p) for p in xs], f"{x!r}.abs()")
    assert abs(x) == x.abs()
    ok, s = attempt(x.sqrt)
    if x.hi < 0:
        assert not ok, f"sqrt({x!r}) = {s!r} must raise: the result is empty"
    else:
        assert ok, f"sqrt({x!r}) raised {s!r}"
        assert_valid(s.lo, s.hi, f"sqrt({x!r})")
        for p in xs:
            if p >= 0:
                # sqrt(p) in [lo, hi] <=> lo <= 0 or lo^2 <= p, and p <= hi^2.
                assert s.lo <= 0 or Fraction(s.lo) ** 2 <= p, f"sqrt({x!r}) = {s!r}, p = {p}"
                assert s.hi == INF or p <= Fraction(s.hi) ** 2, f"sqrt({x!r}) = {s!r}, p = {p}"
    # mid, rad, wid, mag
    assert x.lo <= x.mid <= x.hi and math.isfinite(x.mid)
    if math.isfinite(x.lo) and math.isfinite(x.hi):
        m = Fraction(x.mid)
        assert abs(Fraction(x.hi) - m) <= x.rad and abs(m - Fraction(x.lo)) <= x.rad
        assert x.wid >= Fraction(x.hi) - Fraction(x.lo)
        assert x.mag == max(abs(x.lo), abs(x.hi))
    else:
        assert x.wid == INF and x.rad == INF and x.mag == INF


@given(intervals, st.one_of(intervals, finite))
def test_interval_set_operations(x: Interval, y: Interval | float) -> None:
    yi = y if isinstance(y, Interval) else Interval(y)
    xs, ys = members(x.lo, x.hi), members(yi.lo, yi.hi)
    h = x.hull(y)
    assert_interval_encloses(h, xs + ys, f"{x!r}.hull({y!r})")
    ok, meet = attempt(x.intersection, y)
    disjoint = x.hi < yi.lo or yi.hi < x.lo
    if disjoint:
        assert not ok, f"{x!r} and {y!r} are disjoint, yet intersect in {meet!r}"
    else:
        assert ok, f"{x!r}.intersection({y!r}) raised {meet!r}"
        both = [p for p in xs + ys if encloses(x.lo, x.hi, p) and encloses(yi.lo, yi.hi, p)]
        assert_interval_encloses(meet, both, f"{x!r} & {y!r}")
        assert meet.subset(x) and meet.subset(y)
    assert x.contains(y) == (x.lo <= yi.lo and yi.hi <= x.hi) == (y in x)
    assert x.subset(y) == (yi.lo <= x.lo and x.hi <= yi.hi)
    for p in (x.lo, x.hi, x.mid):
        if math.isfinite(p):
            assert x.contains(p)
    must_raise(x.contains, math.nan)


@known_bug
@given(intervals, st.sampled_from([10**400, -(10**400), 2**1030]), st.sampled_from("+-*/"))
def test_interval_huge_int_operands(x: Interval, big: int, op: str) -> None:
    fn = {"+": x.__add__, "-": x.__sub__, "*": x.__mul__, "/": x.__truediv__}[op]
    ok, r = attempt(fn, big)
    if ok:
        assert r is not NotImplemented
        exact = {"+": lambda p: p + big, "-": lambda p: p - big}
        exact |= {"*": lambda p: p * big, "/": lambda p: p / big}
        assert_interval_encloses(r, [exact[op](p) for p in members(x.lo, x.hi)], f"{x} {op} big")


# ---------------------------------------------------------------------------
# IntervalMatrix: construction

DTYPES = ["float64", "float32", "float16", "int64", "int32", "uint8", "bool", "list", "object"]


def cast(values: np.ndarray, dtype: str) -> Any:
    """The float64 ``values`` as an array of ``dtype`` (or a nested list)."""
    if dtype == "list":
        return values.tolist()
    if dtype == "object":
        out = np.empty(values.shape, dtype=object)
        for idx in np.ndindex(values.shape):
            v = values[idx]
            out[idx] = int(v) if v.is_integer() else Fraction(v)
        return out
    with np.errstate(all="ignore"):
        return values.astype(dtype)


def exact_entries(arr: Any) -> np.ndarray:
    """The exact value of every entry of an input array, as Fractions (inf and nan kept)."""
    a = np.asarray(arr, dtype=object) if not isinstance(arr, np.ndarray) else arr
    out = np.empty(np.shape(a), dtype=object)
    for idx in np.ndindex(out.shape):
        v = a[idx]
        if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
            out[idx] = float(v)
        else:
            out[idx] = exact_value(v)
    return out


shapes = hnp.array_shapes(min_dims=1, max_dims=3, min_side=0, max_side=3)


@st.composite
def bound_arrays(draw: st.DrawFn, shape: tuple[int, ...], dtype: str) -> tuple[Any, Any, bool]:
    """(lo, hi, ordered): inputs of one dtype; unordered pairs, NaN and infinities sometimes."""
    if dtype in ("int64", "int32"):
        elements = st.integers(-(2**31), 2**31 - 1).map(float)
    elif dtype in ("uint8",):
        elements = st.integers(0, 255).map(float)
    elif dtype == "bool":
        elements = st.sampled_from([0.0, 1.0])
    elif dtype == "object":
        elements = st.one_of(finite, st.integers(-(2**53), 2**53).map(float))
    else:
        elements = st.one_of(anything, finite) if draw(st.booleans()) else extended
    a = draw(hnp.arrays(np.float64, shape, elements=elements))
    b = draw(hnp.arrays(np.float64, shape, elements=elements))
    keep_order = draw(st.integers(0, 9)) > 0
    if keep_order:
        with np.errstate(invalid="ignore"):
            a, b = np.fmin(a, b), np.fmax(a, b)
    return cast(a, dtype), cast(b, dtype), keep_order


@given(st.data(), shapes, st.sampled_from(DTYPES), st.booleans())
def test_matrix_construction_holds_its_inputs(
    data: st.DataObject, shape: tuple[int, ...], dtype: str, point: bool
) -> None:
    lo_in, hi_in, _ = data.draw(bound_arrays(shape, dtype))
    ok, A = attempt(IntervalMatrix, lo_in) if point else attempt(IntervalMatrix, lo_in, hi_in)
    lo_x = exact_entries(lo_in)
    hi_x = lo_x if point else exact_entries(hi_in)
    bad = False
    for idx in np.ndindex(lo_x.shape):
        a, b = lo_x[idx], hi_x[idx]
        nan = any(isinstance(v, float) and math.isnan(v) for v in (a, b))
        bad = bad or nan or not (a <= b) or a == INF or b == -INF
    if bad:
        assert not ok, f"IntervalMatrix accepted invalid bounds: {A!r}"
        return
    if not ok:
        # Object arrays may be refused; anything else must be accepted.
        assert dtype == "object", f"IntervalMatrix({dtype}) raised {A!r}"
        return
    assert A.shape == lo_x.shape
    assert A.lo.dtype == np.float64 and A.hi.dtype == np.float64
    for idx in np.ndindex(lo_x.shape):
        assert A.lo[idx] <= lo_x[idx] and hi_x[idx] <= A.hi[idx], f"entry {idx}"


# known: issue 13 item 1 -- exact inputs that floats cannot hold are rounded to nearest.
@known_bug
@given(
    st.lists(
        st.one_of(
            st.integers(2**53 + 1, 2**70),
            st.fractions(max_denominator=10**9),
            st.integers(2**53 + 1, 2**62).map(np.int64),
        ),
        min_size=1,
        max_size=4,
    ),
    st.sampled_from(["list", "object", "int64"]),
)
def test_matrix_encloses_exact_inputs(values: list[Any], how: str) -> None:
    if how == "object":
        arg: Any = np.array(values, dtype=object)
    elif how == "int64":
        ints = [v for v in values if isinstance(v, (int, np.integer)) and abs(int(v)) < 2**63]
        assume(ints)
        values = ints
        arg = np.array(values, dtype=np.int64)
    else:
        arg = list(values)
    ok, A = attempt(IntervalMatrix, arg)
    if ok:
        for k, v in enumerate(values):
            assert A.lo[k] <= exact_value(v) <= A.hi[k], f"entry {k}: {v!r} vs {A[k]!r}"


# known: issue 13 item 10 -- IntervalMatrix(a) makes the caller's array read-only.
@known_bug
@given(hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=2), elements=finite))
def test_matrix_leaves_the_callers_array_alone(a: np.ndarray) -> None:
    before = a.copy()
    IntervalMatrix(a)
    assert a.flags.writeable
    a[...] = 0.0
    a[...] = before


# known: issue 13 item 12 -- reprs do not round trip.
@known_bug
@given(
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=3, max_side=3), elements=finite)
)
def test_matrix_repr_round_trips(a: np.ndarray) -> None:
    A = IntervalMatrix(a)
    back = eval(repr(A), {"IntervalMatrix": IntervalMatrix, "array": np.array, "inf": INF})
    assert back == A


# ---------------------------------------------------------------------------
# IntervalMatrix: arithmetic, against exact object arrays of Fractions


@st.composite
def interval_arrays(
    draw: st.DrawFn, shape: tuple[int, ...], elements: st.SearchStrategy[float] | None = None
) -> IntervalMatrix:
    el = elements if elements is not None else st.one_of(extended, st.floats(-4, 4))
    a = draw(hnp.arrays(np.float64, shape, elements=el))
    b = draw(hnp.arrays(np.float64, shape, elements=el))
    lo, hi = np.fmin(a, b), np.fmax(a, b)
    # [inf, inf] and [-inf, -inf] are not intervals: make them unbounded on one side.
    lo = np.where(lo == INF, MAX, lo)
    hi = np.where(hi == -INF, -MAX, hi)
    return IntervalMatrix(lo, hi)


def sample_members(A: IntervalMatrix, rnd: random.Random, mode: str) -> np.ndarray:
    """An object array of exact members of A, entry by entry."""
    out = np.empty(A.shape, dtype=object)
    for idx in np.ndindex(A.shape):
        ms = members(float(A.lo[idx]), float(A.hi[idx]))
        out[idx] = ms[0] if mode == "lo" else ms[1] if mode == "hi" else rnd.choice(ms)
    return out


def assert_array_encloses(lo: Any, hi: Any, exact: np.ndarray, what: str) -> None:
    lo, hi = np.asarray(lo), np.asarray(hi)
    assert lo.shape == exact.shape == hi.shape, f"{what}: shape {lo.shape} vs {exact.shape}"
    assert not (np.isnan(lo).any() or np.isnan(hi).any()), f"{what}: NaN bound"
    for idx in np.ndindex(exact.shape):
        a, b, x = float(lo[idx]), float(hi[idx]), exact[idx]
        assert_valid(a, b, f"{what}{list(idx)}")
        assert encloses(a, b, x), f"{what}{list(idx)} = [{a!r}, {b!r}] misses {float(x)!r}"


def exact_array(x: Any) -> np.ndarray:
    """An object array of Fractions (0-d for a scalar)."""
    arr = np.asarray(x, dtype=object)
    out = np.empty(arr.shape, dtype=object)
    for idx in np.ndindex(arr.shape):
        out[idx] = Fraction(arr[idx])
    return out


ELEMENTWISE = {"+": lambda p, q: p + q, "-": lambda p, q: p - q, "*": lambda p, q: p * q}


@given(
    st.data(),
    hnp.mutually_broadcastable_shapes(num_shapes=2, min_dims=1, max_dims=3, max_side=3),
    st.sampled_from(["+", "-", "*"]),
    st.sampled_from(["matrix", "matrix", "interval", "ndarray", "list", "float", "int"]),
    st.booleans(),
)
def test_matrix_elementwise_arithmetic_encloses(
    data: st.DataObject, shapes2: Any, op: str, kind: str, reflected: bool
) -> None:
    s1, s2 = shapes2.input_shapes
    A = data.draw(interval_arrays(s1))
    rnd = data.draw(st.randoms(use_true_random=False))
    other: Any
    if kind == "matrix":
        other = data.draw(interval_arrays(s2))
        samples = [sample_members(other, rnd, m) for m in ("lo", "hi", "mix", "mix")]
    elif kind == "interval":
        other = data.draw(intervals)
        samples = [exact_array(p) for p in members(other.lo, other.hi)]
    elif kind in ("float", "int"):
        # known: issue 13 item 1 -- ints beyond 2**53 are rounded to nearest: not here.
        other = data.draw(finite if kind == "float" else st.integers(-(2**53), 2**53))
        samples = [exact_array(other)]
    else:
        elements = st.one_of(finite, st.floats(-4, 4), st.integers(-9, 9).map(float))
        arr = data.draw(hnp.arrays(np.float64, s2, elements=elements))
        other = arr if kind == "ndarray" else arr.tolist()
        samples = [exact_array(arr)]
    fn = ELEMENTWISE[op]
    left, right = (other, A) if reflected else (A, other)
    ok, R = attempt(fn, left, right)
    want = np.broadcast_shapes(s1, s2) if kind in ("matrix", "ndarray", "list") else s1
    assert ok, f"{op} of shapes {s1}, {s2} ({kind}) raised {R!r}"
    assert isinstance(R, IntervalMatrix) and R.shape == want
    for mode, b in zip(("lo", "hi", "mix", "mix"), samples * 4):
        a = sample_members(A, rnd, mode)
        p, q = (b, a) if reflected else (a, b)
        exact = np.broadcast_to(np.asarray(fn(p, q), dtype=object), want)
        assert_array_encloses(R.lo, R.hi, exact, f"({mode}) {op} {kind}")


@given(st.data())
def test_matrix_point_operands_must_be_real(data: st.DataObject) -> None:
    A = data.draw(interval_arrays((2, 2)))
    bad = data.draw(st.sampled_from([math.nan, INF, -INF]))
    arr = np.zeros((2, 2))
    arr[data.draw(st.integers(0, 1)), data.draw(st.integers(0, 1))] = bad
    for other in (arr, arr.tolist(), "abc", b"x", 1j, np.array([[1j]]), None, object()):
        for fn in (A.__add__, A.__sub__, A.__mul__, A.__matmul__):
            must_raise(fn, other)
        for fn in (A.__radd__, A.__rsub__, A.__rmul__, A.__rmatmul__):
            must_raise(fn, other)


@st.composite
def matmul_shapes(draw: st.DrawFn) -> tuple[tuple[int, ...], tuple[int, ...]]:
    n, k, p = draw(st.integers(0, 3)), draw(st.integers(0, 3)), draw(st.integers(0, 3))
    batch = draw(hnp.mutually_broadcastable_shapes(num_shapes=2, max_dims=2, max_side=2))
    ba, bb = batch.input_shapes
    a_vec, b_vec = draw(st.integers(0, 4)) == 0, draw(st.integers(0, 4)) == 0
    a = (k,) if a_vec else (*ba, n, k)
    b = (k,) if b_vec else (*bb, k, p)
    if draw(st.integers(0, 6)) == 0:
        b = (*bb, draw(st.integers(0, 3)), p)  # inner sizes that may not fit
    return a, b


@given(st.data(), matmul_shapes(), st.sampled_from([None, "left", "right"]))
def test_matrix_product_encloses(data: st.DataObject, ab: Any, array_side: str | None) -> None:
    """A @ B against the exact products of sampled members; one side may be an ndarray."""
    sa, sb = ab
    point = st.floats(-4, 4)
    A = data.draw(interval_arrays(sa))
    B = data.draw(interval_arrays(sb))
    if array_side == "left":
        A = IntervalMatrix(data.draw(hnp.arrays(np.float64, sa, elements=point)))
    elif array_side == "right":
        B = IntervalMatrix(data.draw(hnp.arrays(np.float64, sb, elements=point)))
    left = np.array(A.lo) if array_side == "left" else A
    right = np.array(B.lo) if array_side == "right" else B
    ok, R = attempt(lambda: left @ right)
    try:
        want = np.matmul(np.zeros(sa), np.zeros(sb)).shape
    except ValueError:
        assert not ok, f"{sa} @ {sb} gave {R!r}"
        return
    assert ok, f"{sa} @ {sb} raised {R!r}"
    if len(sa) == len(sb) == 1:
        assert isinstance(R, Interval)  # a scalar, as numpy's inner product
        r_lo, r_hi = np.array(R.lo), np.array(R.hi)
    else:
        assert isinstance(R, IntervalMatrix) and R.shape == want
        r_lo, r_hi = R.lo, R.hi
    rnd = data.draw(st.randoms(use_true_random=False))
    for mode in ("lo", "hi", "mix", "mix"):
        a = sample_members(A, rnd, mode)
        b = sample_members(B, rnd, mode)
        exact = exact_array(np.matmul(a, b)).reshape(want)
        assert_array_encloses(r_lo, r_hi, exact, f"({mode}) {sa} @ {sb}")


# Found by this suite: the inner product of two 1-D interval arrays had shape (1,),
# where numpy's matmul gives a scalar; it is an Interval, as a scalar entry is.
def test_vector_at_vector_shape() -> None:
    v = IntervalMatrix([1.0, 2.0])
    assert v @ v == Interval(5.0)


@given(st.data(), hnp.array_shapes(min_dims=1, max_dims=3, max_side=3))
def test_matrix_mid_rad_wid_contains(data: st.DataObject, shape: tuple[int, ...]) -> None:
    A = data.draw(interval_arrays(shape))
    mid, rad, wid = A.mid, A.rad, A.wid
    for arr in (mid, rad, wid):
        assert arr.shape == A.shape and not np.isnan(arr).any()
    for idx in np.ndindex(A.shape):
        lo, hi, m = float(A.lo[idx]), float(A.hi[idx]), float(mid[idx])
        assert lo <= m <= hi and math.isfinite(m), f"mid{idx} = {m} of [{lo}, {hi}]"
        if math.isfinite(lo) and math.isfinite(hi):
            assert abs(Fraction(hi) - Fraction(m)) <= rad[idx] >= abs(Fraction(m) - Fraction(lo))
            assert wid[idx] >= Fraction(hi) - Fraction(lo)
        else:
            assert wid[idx] == INF and rad[idx] == INF
    assert A.is_bounded == bool(np.isfinite(A.lo).all() and np.isfinite(A.hi).all())
    # contains reduces over the matrix axes.
    want_shape = A.shape[:-2] if A.ndim > 2 else ()
    for p in (mid, np.where(np.isfinite(A.lo), A.lo, mid), np.where(np.isfinite(A.hi), A.hi, mid)):
        ok, inside = attempt(A.contains, p)
        assert ok and np.shape(inside) == want_shape and np.all(inside)
    assert np.all(A.contains(A))
    if A.lo.size:
        idx = data.draw(st.sampled_from(list(np.ndindex(A.shape))))
        if math.isfinite(A.hi[idx]) and A.hi[idx] < MAX:
            p = mid.copy()
            p[idx] = np.nextafter(A.hi[idx], INF)
            inside = A.contains(p)
            whole = idx[:-2] if A.ndim > 2 else ()
            assert not np.asarray(inside)[whole], f"contains a point above hi at {idx}"


@given(
    hnp.arrays(np.float64, (2, 3), elements=st.one_of(extended, st.just(math.nan))),
    hnp.arrays(np.float64, (2, 3), elements=st.one_of(extended, st.floats(0, 4), st.just(-1.0))),
)
def test_matrix_from_midrad_encloses(mid: np.ndarray, rad: np.ndarray) -> None:
    ok, A = attempt(IntervalMatrix.from_midrad, mid, rad)
    invalid = np.isnan(mid).any() or np.isnan(rad).any() or (rad < 0).any() or np.isinf(mid).any()
    if invalid:
        assert not ok, f"from_midrad accepted mid {mid}, rad {rad}"
        return
    assert ok, f"from_midrad raised {A!r}"
    for idx in np.ndindex(mid.shape):
        m, r = Fraction(mid[idx]), rad[idx]
        ends = [m] if r == 0 else [m - Fraction(r), m + Fraction(r)] if r < INF else []
        for x in ends:
            assert encloses(A.lo[idx], A.hi[idx], x), f"[{mid[idx]} +- {r}] misses {x}"
        if r == INF:
            assert A.lo[idx] == -INF and A.hi[idx] == INF


# known: issue 13 item 11 -- ints beyond the floats raise OverflowError: not here.
@given(
    st.one_of(
        anything, st.booleans(), st.text(max_size=3), st.none(), st.integers(-(2**60), 2**60)
    ),
    finite,
)
def test_inputs_check_their_parameters(value: Any, other: float) -> None:
    for make in (lambda: Step(value), lambda: Sine(value, other), lambda: Sine(other, value)):
        ok, road = attempt(make)
        real = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok:
            assert real and math.isfinite(value)
            W, w0 = road.dynamics()
            assert np.isfinite(W).all() and np.isfinite(w0).all()
        else:
            assert not (real and math.isfinite(value) and abs(value) < 2**1023)


@st.composite
def index_keys(draw: st.DrawFn, shape: tuple[int, ...]) -> tuple[Any, ...]:
    key: list[Any] = []
    dims = list(shape)
    used_ellipsis = False
    while dims:
        choice = draw(st.integers(0, 5))
        if choice == 0 and not used_ellipsis:
            key.append(Ellipsis)
            used_ellipsis = True
            dims = dims[draw(st.integers(0, len(dims))) :]
            continue
        size = dims.pop(0)
        if choice in (1, 2) and size > 0:
            key.append(draw(st.integers(-size, size - 1)))
        elif choice == 3:
            key.append(None)
            dims.insert(0, size)
        else:
            start = draw(st.one_of(st.none(), st.integers(-4, 4)))
            stop = draw(st.one_of(st.none(), st.integers(-4, 4)))
            step = draw(st.sampled_from([None, 1, 2, -1]))
            key.append(slice(start, stop, step))
        # After an Ellipsis the remaining entries index the last dimensions: use them all.
        if not used_ellipsis and draw(st.booleans()):
            break
    return tuple(key)


@given(st.data(), hnp.array_shapes(min_dims=1, max_dims=3, max_side=3))
def test_matrix_indexing_agrees_with_numpy(data: st.DataObject, shape: tuple[int, ...]) -> None:
    A = data.draw(interval_arrays(shape))
    key = data.draw(index_keys(shape))
    want_lo, want_hi = A.lo[key], A.hi[key]
    ok, got = attempt(A.__getitem__, key)
    assert ok, f"A{list(key)} raised {got!r}"
    if np.ndim(want_lo) == 0:
        assert isinstance(got, Interval) and (got.lo, got.hi) == (want_lo, want_hi)
    else:
        assert isinstance(got, IntervalMatrix)
        assert np.array_equal(got.lo, want_lo) and np.array_equal(got.hi, want_hi)
    if A.ndim and len(A):
        assert len(list(A)) == len(A)


# ---------------------------------------------------------------------------
# expm


def exp_mp(
    m: np.ndarray, t: float, limit: float = ORACLE_NORM
) -> tuple[list[list[mpf]], mpf] | None:
    """exp(M t) at 40 digits for a matrix M of floats (or of mpf, such as A(p) at
    60 digits), and an absolute slack covering its error; None where the oracle would
    cost too much (a large M t that is not diagonal)."""
    n = m.shape[0]
    entries = [[mpf(m[i, j]) for j in range(n)] for i in range(n)]
    norm = float(max(sum(abs(v) for v in row) for row in entries)) * abs(t) if n else 0.0
    if all(entries[i][j] == 0 for i in range(n) for j in range(n) if i != j):
        with mp.workdps(40):
            d = [mpmath.exp(entries[i][i] * mpf(t)) for i in range(n)]
            out = [[d[i] if i == j else mpf(0) for j in range(n)] for i in range(n)]
            return out, mpf(10) ** -36 * max(abs(v) for v in d)
    if not norm <= limit:
        return None
    extra = int(0.4343 * norm) + 8  # the digits cancellation can cost
    with mp.workdps(40 + extra):
        x = mpmath.matrix([[v * mpf(t) for v in row] for row in entries])
        e = mpmath.expm(x)
        out = [[+e[i, j] for j in range(n)] for i in range(n)]
    scale = max([mpf(1)] + [abs(v) for row in out for v in row])
    return out, mpf(10) ** -32 * scale


def assert_encloses_mp(lo: np.ndarray, hi: np.ndarray, want: Any, slack: mpf, what: str) -> None:
    for idx in np.ndindex(lo.shape):
        a, b = float(lo[idx]), float(hi[idx])
        assert_valid(a, b, f"{what}{list(idx)}")
        x = want[idx[0]][idx[1]] if len(idx) == 2 else want[idx[0]]
        assert a - slack <= x <= b + slack or encloses(a, b, x), (
            f"{what}{list(idx)} = [{a!r}, {b!r}] misses {mpmath.nstr(x, 20)}"
        )


def point_in(lo: float, hi: float, rnd: random.Random) -> float:
    """A float in [lo, hi]: an end, or a point between."""
    if not math.isfinite(lo) and not math.isfinite(hi):
        return rnd.choice([0.0, -1.0, 1.0])
    if not math.isfinite(lo):
        return rnd.choice([hi, hi - abs(hi) - 1.0])
    if not math.isfinite(hi):
        return rnd.choice([lo, lo + abs(lo) + 1.0])
    u = rnd.random()
    mid = lo + (hi - lo) * u if math.isfinite(hi - lo) else 0.5 * lo + 0.5 * hi
    return rnd.choice([lo, hi, min(hi, max(lo, mid))])


def sample_points(lo: np.ndarray, hi: np.ndarray, rnd: random.Random, count: int) -> list:
    """Float matrices in [lo, hi]: the two corner matrices, then random vertices and
    interior points."""
    pts = [np.where(np.isfinite(lo), lo, hi), np.where(np.isfinite(hi), hi, lo)]
    pts = [np.where(np.isfinite(p), p, 0.0) for p in pts]
    while len(pts) < count:
        p = np.empty(lo.shape)
        for idx in np.ndindex(lo.shape):
            p[idx] = point_in(float(lo[idx]), float(hi[idx]), rnd)
        pts.append(p)
    return pts[:count]


TIMES = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 0.25, 1e-8, -1e-8, 5e-324, 1e-300, 10.0, -37.5, 1e3]
HUGE_TIMES = [1e300, -1e300, MAX]


@st.composite
def time_args(draw: st.DrawFn) -> tuple[Any, np.ndarray, bool]:
    """(t as passed, the times as floats, scalar?)."""
    value = st.one_of(st.sampled_from(TIMES), st.sampled_from(HUGE_TIMES), st.floats(-3, 3))
    form = draw(st.sampled_from(["float", "int", "np", "0d", "list", "array", "f32", "empty"]))
    if form in ("float", "np", "0d"):
        t = draw(value)
        arg = t if form == "float" else np.float64(t) if form == "np" else np.array(t)
        return arg, np.array([t]), True
    if form == "int":
        t = draw(st.integers(-20, 20))
        return t, np.array([float(t)]), True
    if form == "empty":
        return draw(st.sampled_from([[], np.array([]), ()])), np.zeros(0), False
    ts = draw(st.lists(value, min_size=1, max_size=4))
    if form == "f32":
        with np.errstate(over="ignore"):
            arr = np.array(ts, dtype=np.float32)
        return arr, arr.astype(np.float64), False
    arg = ts if form == "list" else np.array(ts)
    return arg, np.array(ts, dtype=np.float64), False


@st.composite
def square_matrices(draw: st.DrawFn, batch: tuple[int, ...], n: int) -> IntervalMatrix:
    """Interval matrices (..., n, n) of many structures, scales and widths."""
    shape = (*batch, n, n)
    scale = draw(st.sampled_from([0.0, 1e-300, 1e-8, 0.1, 0.5, 1.0, 2.0, 4.0, 10.0, 1e3, 1e308]))
    kind = draw(st.integers(0, 7))
    if kind == 0:
        centre = draw(hnp.arrays(np.float64, shape, elements=st.sampled_from(SPECIAL)))
    elif kind == 1:
        # Entries of mixed magnitudes, as badly scaled models have.
        scales = st.sampled_from([1e-300, 1e-8, 0.3, 1.0, 1e8, 1e300, 1e308])
        centre = draw(hnp.arrays(np.float64, shape, elements=st.floats(-1, 1)))
        centre = centre * draw(hnp.arrays(np.float64, shape, elements=scales))
    else:
        centre = draw(hnp.arrays(np.float64, shape, elements=st.floats(-1, 1))) * scale
    structure = draw(st.sampled_from(["general", "general", "diagonal", "upper", "nilpotent"]))
    full = np.ones((n, n), dtype=bool)
    mask = {
        "general": full,
        "diagonal": np.eye(n, dtype=bool),
        "upper": np.triu(full),
        "nilpotent": np.triu(full, 1),
    }[structure]
    width = draw(st.sampled_from(["point", "point", "1e-16", "1e-9", "1e-3", "0.1", "abs", "inf"]))
    with np.errstate(all="ignore"):
        if width == "point":
            rad = np.zeros(shape)
        elif width == "abs":
            rad = draw(hnp.arrays(np.float64, shape, elements=st.floats(0, 0.5)))
        elif width == "inf":
            rad = np.zeros(shape)
            rad[(..., draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1)))] = INF
        else:
            rel = draw(hnp.arrays(np.float64, shape, elements=st.floats(0, 1)))
            rad = rel * float(width) * np.abs(centre)
        centre = np.where(mask, centre, 0.0)
        rad = np.where(mask, rad, 0.0)
        lo, hi = centre - rad, centre + rad
    lo = np.where(np.isnan(lo), -INF, lo)
    hi = np.where(np.isnan(hi), INF, hi)
    return IntervalMatrix(lo, hi)


def check_expm_result(
    A: IntervalMatrix,
    E: IntervalMatrix,
    times: np.ndarray,
    scalar: bool,
    rnd: random.Random,
    checks: int,
    what: str,
) -> None:
    n = A.shape[-1]
    batch = A.shape[:-2]
    want = (*batch, n, n) if scalar else (times.size, *batch, n, n)
    assert isinstance(E, IntervalMatrix) and E.shape == want, f"{what}: shape {E.shape}"
    assert not (np.isnan(E.lo).any() or np.isnan(E.hi).any()), f"{what}: NaN bounds"
    assert (E.lo <= E.hi).all() and (E.lo < INF).all() and (E.hi > -INF).all(), what
    count = math.prod(batch)
    lo = E.lo.reshape(times.size, count, n, n)
    hi = E.hi.reshape(times.size, count, n, n)
    alo, ahi = A.lo.reshape(count, n, n), A.hi.reshape(count, n, n)
    jobs = [(k, b) for k in range(times.size) for b in range(alo.shape[0])]
    rnd.shuffle(jobs)
    done = 0
    for k, b in jobs:
        for M in sample_points(alo[b], ahi[b], rnd, 3):
            if not np.isfinite(M).all():
                continue  # an unbounded entry: inf is no member of the real line
            ref = exp_mp(M, float(times[k]))
            if ref is None:
                continue
            assert_encloses_mp(
                lo[k, b], hi[k, b], ref[0], ref[1], f"{what} t={times[k]!r} M={M.tolist()}"
            )
            done += 1
        if done >= checks:
            break


@given(
    st.data(),
    st.integers(1, 4),
    st.sampled_from([(), (), (), (1,), (2,), (0,), (2, 1)]),
    st.sampled_from(METHODS),
    time_args(),
)
def test_expm_encloses(
    data: st.DataObject, n: int, batch: tuple[int, ...], method: str, targs: Any
) -> None:
    t_arg, times, scalar = targs
    if method == "tight":
        n = min(n, 3)
        batch = batch[:1] if batch and batch[0] <= 1 else ()
        # known: issue 13 item 6 -- expm(A, [], method="tight") raises a numpy error.
        assume(times.size > 0)
    A = data.draw(square_matrices(batch, n))
    order = squarings = None
    if method != "tight" and data.draw(st.integers(0, 3)) == 0:
        # known: issue 13 item 3 -- a huge order runs for minutes: keep it small here.
        order = data.draw(st.one_of(st.none(), st.integers(0, 40)))
        squarings = data.draw(st.one_of(st.none(), st.integers(0, 60), st.just(1101)))
    info = data.draw(st.booleans()) and method != "tight"
    kwargs = {"method": method, "order": order, "squarings": squarings, "return_info": info}
    ok, out = attempt(expm, A, t_arg, **kwargs)
    if not np.isfinite(times).all():  # float32 times beyond 3.4e38
        assert not ok, "a time that is not finite must be refused"
        return
    if not ok:
        # Refusals must be of options (order/squarings) only.
        assert order is not None or squarings is not None, f"expm raised {out!r}"
        return
    E, info_out = out if info else (out, None)
    rnd = data.draw(st.randoms(use_true_random=False))
    check_expm_result(A, E, times, scalar, rnd, 4, f"expm({method})")
    if info_out is not None:
        lead = E.shape[:-2]
        assert info_out.order.shape == info_out.squarings.shape == info_out.bounded.shape == lead
        finite_result = np.isfinite(E.lo).all(axis=(-1, -2)) & np.isfinite(E.hi).all(axis=(-1, -2))
        assert np.array_equal(info_out.bounded, finite_result), "info.bounded"


@given(st.data(), st.integers(1, 3), st.sampled_from(METHODS))
def test_expm_plain_arrays_and_lists(data: st.DataObject, n: int, method: str) -> None:
    """A plain array or nested list is a point matrix, of any real dtype."""
    m = data.draw(hnp.arrays(np.float64, (n, n), elements=st.floats(-3, 3)))
    dtype = data.draw(st.sampled_from(["float64", "float32", "int64", "bool", "list"]))
    arg = cast(np.round(m) if dtype in ("int64", "bool") else m, dtype)
    exact = np.asarray(IntervalMatrix(arg).lo)
    t = data.draw(st.sampled_from([0.0, 1.0, -0.5, 2.0]))
    ok, E = attempt(expm, arg, t, method=method)
    assert ok, f"expm({arg!r}) raised {E!r}"
    ref = exp_mp(exact, t)
    assert ref is not None
    assert_encloses_mp(E.lo, E.hi, ref[0], ref[1], f"expm({method})")


@given(st.data(), st.sampled_from(METHODS))
def test_expm_refuses_bad_arguments(data: st.DataObject, method: str) -> None:
    A = data.draw(square_matrices((), 2))
    bad_t = data.draw(
        st.sampled_from([math.nan, INF, -INF, [0.0, math.nan], [[1.0]], "1", None, 1j, [1j]])
    )
    must_raise(expm, A, bad_t, method=method)
    must_raise(expm, A, method=data.draw(st.sampled_from(["pade", "", "TAYLOR", 3, None])))
    shape = data.draw(st.sampled_from([(2, 3), (3,), (1, 2), (0, 0), (2, 0, 0)]))
    must_raise(expm, np.ones(shape), 1.0, method=method)
    must_raise(expm, [[math.nan]], 1.0, method=method)
    bad_count = data.draw(st.sampled_from([-1, 2.5, True, "3", [1]]))
    must_raise(expm, A, 1.0, method=method, order=bad_count)
    must_raise(expm, A, 1.0, method=method, squarings=bad_count)
    if method == "tight":
        must_raise(expm, A, 1.0, method=method, order=10)
        must_raise(expm, A, 1.0, method=method, return_info=True)
    elif method != "scaling_squaring":
        must_raise(expm, A, 1.0, method=method, squarings=3)


# known: issue 13 item 11 -- huge Python ints give OverflowError.
@known_bug
@given(st.sampled_from(METHODS[:3]), st.sampled_from(["t", "order", "squarings"]))
def test_expm_huge_int_arguments(method: str, where: str) -> None:
    A = IntervalMatrix([[-1.0, 0.5], [0.0, -2.0]])
    kwargs: dict[str, Any] = {"method": method}
    t: Any = 1.0
    if where == "t":
        t = 10**400
    else:
        kwargs[where] = 2**70
    ok, out = attempt(expm, A, t, **kwargs)
    if ok and where == "t":
        assert not np.isnan(out.lo).any()


# known: issue 13 item 6
@known_bug
@given(st.integers(1, 3), st.sampled_from([[], np.array([]), ()]))
def test_expm_tight_empty_times(n: int, t: Any) -> None:
    E = expm(IntervalMatrix(-np.eye(n), np.eye(n) * 0.1), t, method="tight")
    assert E.shape == (0, n, n)


# known: issue 13 item 4. The second case is a smaller reproducer of the same cause: an
# entry one ulp wide has a zero-width half after one halving (IndexError in split).
@pytest.mark.parametrize("case", ["issue", "one_ulp"])
def test_tight_tiny_radii_crash(case: str) -> None:
    if case == "issue":
        A = np.array(
            [[-3.0, -13.4, 8.5, 1.2], [0, -2.3, 8.4, -30.1], [0, 0, -4.7, 25.7], [0, 0, 0, -2.6]]
        )
        r = np.zeros((4, 4))
        r[3, 0] = 1e-9
        M = IntervalMatrix(A - r, A + r)
    else:
        M = IntervalMatrix([[1.0]], [[math.nextafter(1.0, 2.0)]])
    ok, out = attempt(expm, M, 1.0, method="tight")
    assert ok, out
    assert case == "issue" or out[0, 0].lo <= math.e <= out[0, 0].hi


# known: issue 13 item 9 -- a tight result depends on the other times asked.
@settings(known_bug, max_examples=examples(0.25))
@given(st.data(), st.integers(1, 3))
def test_expm_tight_times_are_independent(data: st.DataObject, n: int) -> None:
    A = data.draw(square_matrices((), n))
    t = data.draw(st.sampled_from([0.5, 1.0, 2.0]))
    others = data.draw(st.lists(st.sampled_from([-1.0, 0.25, 3.0, 0.0]), min_size=1, max_size=3))
    ok1, alone = attempt(
        expm,
        A,
        [t],
        method="tight",
    )
    ok2, batch = attempt(
        expm,
        A,
        [*others, t],
        method="tight",
    )
    assume(ok1 and ok2)
    assert np.array_equal(alone.lo[0], batch.lo[-1]) and np.array_equal(alone.hi[0], batch.hi[-1])


# ---------------------------------------------------------------------------
# simulate


def road_dynamics(road: Any) -> tuple[np.ndarray, np.ndarray]:
    if road is None:
        return np.zeros((0, 0)), np.zeros(0)
    return road.dynamics()


def augmented(a: np.ndarray, b: np.ndarray, road: Any) -> np.ndarray:
    """[[A, B e0^T], [0, W]] as ivexpm.inputs.augment builds it (A may hold mpf)."""
    W, _ = road_dynamics(road)
    n, m = a.shape[0], W.shape[0]
    out = np.zeros((n + m, n + m), dtype=object)
    out[:n, :n] = a
    if m:
        out[:n, n] = b.reshape(-1)
        out[n:, n:] = W
    return out


def response_mp(
    aug: np.ndarray, x0: np.ndarray, t: float, limit: float = ORACLE_NORM
) -> tuple[list[mpf], mpf] | None:
    ref = exp_mp(aug, t, limit)
    if ref is None:
        return None
    e, slack = ref
    with mp.workdps(60):
        x = [
            mpmath.fsum(e[i][j] * mpf(float(x0[j])) for j in range(len(x0))) for i in range(len(x0))
        ]
        scale = max([mpf(1)] + [abs(mpf(float(v))) for v in x0])
    return x, slack * scale * len(x0)


@st.composite
def grids(draw: st.DrawFn) -> np.ndarray:
    """Non-negative, strictly increasing times."""
    start = draw(st.sampled_from([0.0, 0.0, 1e-3, 0.5]))
    steps = draw(st.lists(st.sampled_from([1e-9, 0.01, 0.1, 0.25, 0.5, 1.0, 2.5]), max_size=4))
    t = np.cumsum([start, *steps])
    return np.unique(t)


def check_envelope(
    env: Any,
    times: np.ndarray,
    n: int,
    points: list[tuple[np.ndarray, np.ndarray]],
    x0: np.ndarray,
    rnd: random.Random,
    what: str,
    check_tube: bool = True,
    limit: float = ORACLE_NORM,
) -> None:
    """env against exp(Ã t) x̃0 at sampled points (a, b) of the box, and its tube."""
    assert env.lo.shape == env.hi.shape == (times.size, n), f"{what}: shape {env.lo.shape}"
    assert np.array_equal(env.times, times)
    assert not (np.isnan(env.lo).any() or np.isnan(env.hi).any()), f"{what}: NaN bounds"
    assert (env.lo <= env.hi).all(), f"{what}: lo > hi"
    for aug in points:
        a, xt = aug
        k = rnd.randrange(times.size)
        for kk in {0, k, times.size - 1}:
            ref = response_mp(a, xt, float(times[kk]), limit)
            if ref is not None:
                assert_encloses_mp(
                    env.lo[kk], env.hi[kk], ref[0][:n], ref[1], f"{what} t={times[kk]!r}"
                )
        if env.tube and times.size > 1 and check_tube:
            seg = rnd.randrange(times.size - 1)
            t = times[seg] + rnd.random() * (times[seg + 1] - times[seg])
            ref = response_mp(a, xt, float(t), limit)
            if ref is not None:
                assert_encloses_mp(
                    env.segment_lo[seg],
                    env.segment_hi[seg],
                    ref[0][:n],
                    ref[1],
                    f"{what} tube t={t!r}",
                )
                lo, hi = env.bounds_at([t])
                assert_encloses_mp(lo[0], hi[0], ref[0][:n], ref[1], f"{what} bounds_at({t!r})")


@st.composite
def tight_options(draw: st.DrawFn) -> dict[str, Any]:
    opts: dict[str, Any] = {}
    if draw(st.booleans()):
        opts["second_order"] = draw(st.sampled_from([None, True, False]))
    if draw(st.booleans()):
        opts["splits"] = draw(st.sampled_from([None, 0, 1, 2]))
    if draw(st.booleans()):
        # known: issue 13 item 3 -- large taylor_levels run for minutes: at most 3 here.
        opts["taylor_levels"] = draw(st.sampled_from([None, 0, 1, 2, 3]))
    if draw(st.booleans()):
        opts["taylor_pieces"] = draw(st.sampled_from([None, 0, 1, 4, 16]))
    # A small refinement budget: a nearly nilpotent draw that never reaches
    # the tolerance ran all 64 default pieces for 40 s. test_refine covers
    # the budget's end; what is tested here is the enclosure after any cut.
    opts["max_pieces"] = draw(st.sampled_from([1, 2, 8]))
    return opts


roads = st.one_of(
    st.none(),
    st.sampled_from([0.05, -1.0, 0.0, 3.0]).map(Step),
    st.tuples(st.sampled_from([0.02, -1.0, 0.5]), st.sampled_from([0.0, 1.0, 10.0, 0.3])).map(
        lambda p: Sine(*p)
    ),
)


@settings(max_examples=examples(0.75))
@given(
    st.data(),
    st.integers(1, 3),
    st.sampled_from([None, *METHODS]),
    grids(),
    roads,
    st.booleans(),
    tight_options(),
)
def test_simulate_pairs_enclose(
    data: st.DataObject,
    n: int,
    method: str | None,
    times: np.ndarray,
    road: Any,
    tube: bool,
    opts: dict[str, Any],
) -> None:
    A = data.draw(square_matrices((), n).filter(lambda M: M.is_bounded))
    b = data.draw(hnp.arrays(np.float64, (n, 1), elements=st.floats(-2, 2)))
    b_rad = data.draw(st.sampled_from([0.0, 0.0, 1e-3, 0.1]))
    B_form = data.draw(st.sampled_from(["matrix", "array", "flat"]))
    B: Any = IntervalMatrix(b - b_rad, b + b_rad) if B_form == "matrix" else b
    if B_form == "flat":
        B = b.reshape(-1)
    x0_el = st.one_of(st.floats(-2, 2), st.sampled_from([0.0, 5e-324, 1e300, -1e300]))
    x0 = data.draw(st.one_of(st.none(), hnp.arrays(np.float64, (n,), elements=x0_el)))
    tlist = data.draw(st.sampled_from(["array", "list"]))
    targ = times if tlist == "array" else times.tolist()
    if method != "tight" and method is not None:
        opts = {}
    blo = b - b_rad if B_form == "matrix" else b
    bhi = b + b_rad if B_form == "matrix" else b
    ok, env = attempt(
        simulate,
        (A, B),
        targ,
        x0=x0,
        road=road,
        method=method,
        tube=tube,
        **opts,
    )
    if not ok:
        raise AssertionError(f"simulate raised {env!r}")
    assert env.method == (method or "tight")
    rnd = data.draw(st.randoms(use_true_random=False))
    xs = np.zeros(n) if x0 is None else x0
    _, w0 = road_dynamics(road)
    xt = np.concatenate([xs, w0])
    points = []
    for a in sample_points(A.lo, A.hi, rnd, 3):
        bb = sample_points(blo, bhi, rnd, 3)[rnd.randrange(3)]
        points.append((augmented(a, bb, road), xt))
    check_envelope(env, times, n, points, xt, rnd, f"simulate({method})", True)


# new finding (not in issue 13): with tube=True, a system whose exponential overflows
# raises ValueError naming A[...] as [inf, inf] (tube._magnitude builds an IntervalMatrix
# of infinite points); without the tube the same call gives an envelope with hi = inf.
@pytest.mark.parametrize("method", [None, "scaling_squaring"])
def test_tube_of_an_overflowing_system(method: str | None) -> None:
    system = (IntervalMatrix([[800.0]]), np.zeros((1, 1)))
    plain = simulate(system, [0.0, 1.0], x0=[1.0], method=method)
    assert plain.hi[1, 0] == INF
    ok, env = attempt(simulate, system, [0.0, 1.0], x0=[1.0], method=method, tube=True)
    assert ok, env
    assert env.segment_hi[0, 0] == INF


# new finding (not in issue 13), the balancing bug below reached through a tube: for
# x' = u with a step u = 0.05 and x(0) = 0, x(t) = 0.05 t runs from 0 to 0.125 over
# [0, 2.5], yet the tube's step bound is [0, 0]. tube.segments exponentiates
# B [0, h] = [[[-5e-324, 5e-324], [0, 2.5]], [[-5e-324, 5e-324], [-5e-324, 5e-324]]],
# whose balancing ratio 5e-324 / 2.5 underflows to 0, and gets the identity.
def test_tube_of_an_integrator() -> None:
    env = simulate((IntervalMatrix([[0.0]]), [[1.0]]), [0.0, 2.5], road=Step(0.05), tube=True)
    assert env.segment_lo[0, 0] <= 0.0 and env.segment_hi[0, 0] >= 0.125, (
        env.segment_lo,
        env.segment_hi,
    )


# new finding (not in issue 13): the balancing ratio r / c = 1e-170 / 1e170 underflows to
# 0, the balancing exponent becomes i32::MIN (its negation overflows: a panic in a debug
# build), the matrix is balanced to zero, and the default method returns diag(e^-1, e^-2),
# missing exp(A) = [[0.514, 2.7e-171], [2.7e169, 0.241]] entirely.
def test_balancing_of_a_badly_scaled_matrix() -> None:
    a = np.array([[-1.0, 1e-170], [1e170, -2.0]])
    E = expm(a)
    with mp.workdps(60):
        # exp(A) = D exp(B) D^-1 with D = diag(1, 1e170) and B = D^-1 A D, exactly.
        d = mpf(1e170)
        b = mpmath.matrix([[mpf(-1.0), mpf(1e-170) * d], [mpf(1e170) / d, mpf(-2.0)]])
        eb = mpmath.expm(b)
        want = [[eb[0, 0], eb[0, 1] / d], [eb[1, 0] * d, eb[1, 1]]]
    assert_encloses_mp(E.lo, E.hi, want, mpf(0), "expm(badly scaled)")


# new finding (not in issue 13): balancing exponents (-1023, 0, -1024, -1024) make the
# similarity factors 2^1024 = inf, and the lane kernels' exact scaling computes 0 * inf =
# NaN: at t = 0 the "identity" has NaN bounds, and simulate with a Sine road (time 0 in
# the grid) fails inside the core's matmul with "a[6].lo is NaN".
@pytest.mark.parametrize("how", ["expm", "simulate"])
def test_unbalancing_never_multiplies_zero_by_infinity(how: str) -> None:
    if how == "expm":
        a = np.array([[0, 0, 1, 0], [1e308, 0, 0, 0], [0, 0, 0, 1], [0, 0, -0.3, 0]], dtype=float)
        E = expm(a, 0.0)
        assert not (np.isnan(E.lo).any() or np.isnan(E.hi).any()), E
        assert E.contains(np.eye(4))
    else:
        A = IntervalMatrix([[1e308, 0.0], [1e308, 1e308]])
        ok, env = attempt(simulate, (A, np.ones((2, 1))), [0.0, 1.0], road=Sine(0.02, 0.3))
        assert ok, env


@st.composite
def families(draw: st.DrawFn) -> tuple[Any, Callable[[Sequence[Any]], list[list[Any]]], Any]:
    """(family, the same A(p) for mpmath points p, the box (lo, hi))."""
    n = draw(st.integers(1, 3))
    d = draw(st.integers(1, 3))
    coef = st.floats(-3, 3).map(lambda v: round(v, 3))
    a0 = draw(hnp.arrays(np.float64, (n, n), elements=coef))
    terms = draw(
        hnp.arrays(
            np.float64, (d, n, n), elements=st.sampled_from([0.0, 0.0, 1.0, -1.0, 0.5, -2.0])
        )
    )
    centre = draw(hnp.arrays(np.float64, (d,), elements=st.floats(-2, 2)))
    rad = draw(hnp.arrays(np.float64, (d,), elements=st.sampled_from([0.0, 1e-6, 0.01, 0.1, 0.5])))
    lo, hi = centre - rad, centre + rad
    kind = draw(st.sampled_from(["affine", "function", "function"]))
    cross = draw(st.booleans()) and d >= 2
    recip = draw(st.booleans())
    ci, cj = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
    # c / (p0 + shift) stays away from zero over the box.
    shift = float(3.0 + abs(lo[0]) + abs(hi[0]))

    def f(p: Sequence[Any]) -> list[list[Any]]:
        rows = []
        for i in range(n):
            row = []
            for j in range(n):
                v: Any = float(a0[i, j])
                for k in range(d):
                    if terms[k, i, j] != 0.0:
                        v = v + float(terms[k, i, j]) * p[k]
                if kind == "function" and (i, j) == (ci, cj):
                    if cross:
                        v = v + 0.5 * (p[0] * p[1])
                    if recip:
                        v = v + 1.0 / (p[0] + shift)
                row.append(v)
            rows.append(row)
        return rows

    if kind == "affine":
        fam = tight.affine_family(a0, list(terms), lo, hi)
    else:
        fam = tight.function_family(f, lo, hi)
    return fam, f, (lo, hi)


@settings(max_examples=examples(0.75))
@given(
    st.data(),
    families(),
    st.sampled_from([None, *METHODS]),
    grids(),
    roads,
    st.booleans(),
    tight_options(),
)
def test_simulate_families_enclose(
    data: st.DataObject,
    fam_f_box: Any,
    method: str | None,
    times: np.ndarray,
    road: Any,
    tube: bool,
    opts: dict[str, Any],
) -> None:
    fam, f, (plo, phi) = fam_f_box
    n = fam.box.shape[-1]
    b = data.draw(hnp.arrays(np.float64, (n, 1), elements=st.floats(-2, 2)))
    system: Any = fam if road is None and data.draw(st.booleans()) else (fam, b)
    if not isinstance(system, tuple):
        road = None
    x0 = data.draw(hnp.arrays(np.float64, (n,), elements=st.floats(-2, 2)))
    if method != "tight" and method is not None:
        opts = {}

    ok, env = attempt(
        simulate,
        system,
        times,
        x0=x0,
        road=road,
        method=method,
        tube=tube,
        **opts,
    )
    if not ok:
        raise AssertionError(f"simulate(family) raised {env!r}")
    rnd = data.draw(st.randoms(use_true_random=False))
    _, w0 = road_dynamics(road)
    xt = np.concatenate([x0, w0])
    points = []
    for p in sample_points(plo, phi, rnd, 3):
        with mp.workdps(60):  # A(p) within 1e-60: far inside the oracle's slack
            a = np.array(f([mpf(float(v)) for v in p]), dtype=object)
        points.append((augmented(a, b, road), xt))
    check_envelope(env, times, n, points, xt, rnd, f"simulate(family, {method})", True)


@st.composite
def suspensions(draw: st.DrawFn) -> MacPherson:
    """The paper's uncertain suspension, with each uncertain parameter kept, narrowed to
    a sub-interval, or fixed at a float inside."""
    model = MacPherson.paper_uncertain()
    changes: dict[str, Any] = {}
    for name, (lo, hi) in model.uncertain.items():
        how = draw(st.sampled_from(["keep", "keep", "narrow", "point"]))
        u, v = sorted(draw(st.tuples(st.floats(0, 1), st.floats(0, 1))))
        a, b = lo + (hi - lo) * u, lo + (hi - lo) * v
        if how == "narrow" and lo <= a <= b <= hi:
            changes[name] = (a, b)
        elif how == "point" and lo <= a <= hi:
            changes[name] = a
    return model.replace(**changes) if changes else model


@settings(max_examples=examples(0.25))
@given(
    st.data(),
    suspensions(),
    st.sampled_from([None, *METHODS]),
    st.lists(st.sampled_from([1e-4, 5e-4, 1e-3, 2.5e-3, 5e-3]), min_size=1, max_size=3),
    st.sampled_from([None, Step(0.05), Sine(0.02, 10.0)]),
    st.booleans(),
)
def test_simulate_suspension_encloses(
    data: st.DataObject, model: MacPherson, method: str | None, steps: list, road: Any, tube: bool
) -> None:
    """The MacPherson model over (sub-boxes of) its box, against its 40-digit matrices
    (tests/model_oracle.py) at the box's vertices and at random points."""
    from model_oracle import matrices_mp

    times = np.unique(np.cumsum([0.0, *steps]))
    x0 = np.array(data.draw(st.sampled_from([SNAP, (0.0, 0.0, 0.0, 0.0), (0.05, -0.1, 0.01, 1.0)])))
    ok, env = attempt(simulate, model, times, x0=x0, road=road, method=method, tube=tube)
    assert ok, f"simulate(MacPherson) raised {env!r}"
    rnd = data.draw(st.randoms(use_true_random=False))
    box = model.uncertain
    fixed = {n: float(v.lo if isinstance(v, Interval) else v) for n, v in model.parameters.items()}
    vertices = list(model.vertices())
    picks = [rnd.choice(vertices) for _ in range(2)] + [
        {n: lo + (hi - lo) * rnd.random() for n, (lo, hi) in box.items()}
    ]
    _, w0 = road_dynamics(road)
    xt = np.concatenate([x0, w0])
    points = []
    for values in picks:
        A_mp, B_mp = matrices_mp(model, {**fixed, **values})
        a = np.array(A_mp, dtype=object)
        points.append((augmented(a, np.array(B_mp, dtype=object), road), xt))
    # ||A t|| reaches a few hundred: the oracle takes the extra digits that costs.
    check_envelope(env, times, 4, points, xt, rnd, f"simulate(MacPherson, {method})", True, 500.0)


@given(st.data(), st.sampled_from([None, *METHODS]))
def test_simulate_refuses_bad_arguments(data: st.DataObject, method: str | None) -> None:
    A = IntervalMatrix([[-1.0, 0.5], [-2.0, -0.3]], [[-0.9, 0.6], [-1.9, -0.2]])
    B = np.array([[0.0], [1.0]])
    bad_times = data.draw(
        st.sampled_from(
            [
                [],
                [1.0, 0.5],
                [0.0, 0.0],
                [-1.0, 0.0],
                [0.0, math.nan],
                [0.0, INF],
                [[0.0, 1.0]],
                "0",
            ]
        )
    )
    must_raise(simulate, (A, B), bad_times, method=method)
    bad_x0 = data.draw(st.sampled_from([[1.0], [1.0, math.nan], [1.0, INF], "ab", [[1.0, 2.0]]]))
    must_raise(simulate, (A, B), [0.0, 1.0], x0=bad_x0, method=method)
    must_raise(simulate, (A, np.ones((3, 1))), [0.0, 1.0], method=method)
    must_raise(simulate, (np.ones((2, 3)), B), [0.0, 1.0], method=method)
    must_raise(simulate, "system", [0.0, 1.0], method=method)
    must_raise(simulate, (A, B), [0.0, 1.0], method=data.draw(st.sampled_from(["pade", 3, b"x"])))
    for name in ("splits", "taylor_levels", "taylor_pieces"):
        must_raise(
            simulate, (A, B), [0.0, 1.0], **{name: data.draw(st.sampled_from([-1, 1.5, "2", True]))}
        )


@given(st.data())
def test_family_constructors_refuse_bad_boxes(data: st.DataObject) -> None:
    f = lambda p: [[-1.0 + p[0]]]  # noqa: E731
    lo, hi = data.draw(
        st.sampled_from(
            [([1.0], [0.0]), ([math.nan], [1.0]), ([0.0], [INF]), ([], []), ([0.0, 1.0], [1.0])]
        )
    )
    must_raise(tight.function_family, f, lo, hi)
    if lo:  # affine_family with no terms is a constant family, which is fine
        must_raise(tight.affine_family, [[-1.0]], [[[1.0]]] * len(lo), lo, hi)
    must_raise(tight.affine_family, [[-1.0, 0.0]], [[[1.0, 0.0]]], [0.0], [1.0])
    must_raise(tight.function_family, lambda p: [[1.0, 2.0]], [0.0], [1.0])
    must_raise(tight.function_family, lambda p: 3.0, [0.0], [1.0])


# known: issue 13 item 11 -- road='sine' raises AttributeError; complex and string
# arrays reach affine_family; an f returning a string is accepted.
@known_bug
@given(st.sampled_from(["road", "complex", "string", "f_string", "second_order"]))
def test_hostile_arguments_item_11(which: str) -> None:
    A = IntervalMatrix([[-1.0, 0.5], [-2.0, -0.3]], [[-0.9, 0.6], [-1.9, -0.2]])
    B = np.array([[0.0], [1.0]])
    if which == "road":
        must_raise(simulate, (A, B), [0.0, 1.0], road="sine")
    elif which == "complex":
        must_raise(tight.affine_family, [[-1.0 + 1j]], [[[1.0]]], [0.0], [1.0])
    elif which == "string":
        must_raise(tight.affine_family, [["-1"]], [[[1.0]]], [0.0], [1.0])
    elif which == "f_string":
        must_raise(tight.function_family, lambda p: [["1.5"]], [0.0], [1.0])
    else:
        must_raise(simulate, (A, B), [0.0, 1.0], second_order="no")


def test_the_profile_is_the_one_asked_for() -> None:
    want = {"ci": 40, "thorough": 2000}[os.environ.get("HYPOTHESIS_PROFILE", "ci")]
    assert settings().max_examples == want and settings().deadline is None
    assert examples(1.0) == want and ivexpm.__all__
