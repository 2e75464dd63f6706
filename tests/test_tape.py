"""Families traced into expression tapes: what f may do, and what the core's
evaluations of the tape enclose (exact oracles: fractions and 40-digit mpmath)."""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import mpmath
import numpy as np
import pytest

import ivexpm
from ivexpm import _tape
from ivexpm.tight import enclose, function_family

mpmath.mp.dps = 40


def f(p: Any) -> list[list[Any]]:
    # Powers, a square, a square root, a quotient and numpy constants.
    k, m, c = p
    return [
        [0.0, 1.0],
        [-(k**2) / m + np.float64(0.5) * c.sqr(), -(k * m).sqrt() / (1 + c) ** -2],
    ]


def exact(k: Any, m: Any, c: Any) -> list[Any]:
    """The lower row of f at one point, in mpmath."""
    return [-(k**2) / m + c**2 / 2, -mpmath.sqrt(k * m) * (1 + c) ** 2]


LO, HI = [1.5, 0.8, 0.1], [2.5, 1.2, 0.3]


def grid(points: int) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(3)
    corners = [(a, b, c) for a in (LO[0], HI[0]) for b in (LO[1], HI[1]) for c in (LO[2], HI[2])]
    inner = [tuple(rng.uniform(LO, HI)) for _ in range(points)]
    return corners + inner  # type: ignore[return-value]


def test_the_box_and_its_derivatives_contain_the_exact_ones_at_points() -> None:
    fam = function_family(f, LO, HI)
    for p in grid(40):
        x = [mpmath.mpf(v) for v in p]
        for j, value in enumerate(exact(*x)):
            assert fam.box.lo[1, j] <= value <= fam.box.hi[1, j]
            for k in range(3):
                slope = mpmath.diff(
                    lambda *y, j=j: exact(*y)[j], x, tuple(int(i == k) for i in range(3))
                )
                d = fam.derivatives[k]
                assert d.lo[1, j] <= slope <= d.hi[1, j], (p, j, k)
                for m_ in range(k, 3):
                    order = tuple(int(i == k) + int(i == m_) for i in range(3))
                    second = mpmath.diff(lambda *y, j=j: exact(*y)[j], x, order)
                    s = fam.second[(k, m_)]
                    assert s.lo[1, j] <= second <= s.hi[1, j], (p, j, k, m_)


def test_points_and_their_slopes_are_thin_and_exact() -> None:
    fam = function_family(f, LO, HI)
    assert fam.points is not None and fam.float_points is not None
    assert fam.derivatives_at is not None
    pts = np.array(grid(10))
    thin = fam.points(pts)
    floats = fam.float_points(pts)
    keys = np.array([[-1, 0, 1], [1, 1, -1], [0, 0, 0]])
    at = fam.at(keys)
    slopes = fam.derivatives_at(keys)
    for q, p in enumerate(pts):
        for j, value in enumerate(exact(*[mpmath.mpf(v) for v in p])):
            assert thin.lo[q, 1, j] <= value <= thin.hi[q, 1, j]
            assert thin.wid[q, 1, j] <= 1e-14 * abs(float(value))
            assert math.isclose(floats[q, 1, j], float(value), rel_tol=1e-13)
    ends = np.stack([LO, np.add(LO, HI) / 2, HI])
    for q, key in enumerate(keys):
        x = [mpmath.mpf(ends[c + 1, i]) for i, c in enumerate(key)]
        for j, value in enumerate(exact(*x)):
            assert at.lo[q, 1, j] <= value <= at.hi[q, 1, j]
            for k in range(3):
                slope = mpmath.diff(
                    lambda *y, j=j: exact(*y)[j], x, tuple(int(i == k) for i in range(3))
                )
                assert slopes[k].lo[q, 1, j] <= slope <= slopes[k].hi[q, 1, j]
    # A constant entry is exact, with no slope.
    assert (at.lo[:, 0, 1] == 1.0).all() and (slopes[0].hi[:, 0, 1] == 0.0).all()


def test_an_envelope_from_a_traced_family_holds_40_digit_solutions() -> None:
    fam = function_family(f, LO, HI)
    times = np.array([0.5, 1.0, 2.0])
    lo, hi = enclose(fam, times, np.eye(2))
    for p in grid(6):
        row = exact(*[mpmath.mpf(v) for v in p])
        M = mpmath.matrix([[0, 1], row])
        for k, t in enumerate(times):
            E = mpmath.expm(M * t)
            for i in range(2):
                for j in range(2):
                    assert lo[k, i, j] <= E[i, j] <= hi[k, i, j], (p, t, i, j)


def test_splitting_keeps_the_tape_and_halves_the_box() -> None:
    fam = function_family(f, LO, HI)
    assert fam.split is not None
    left, right = fam.split(0)
    assert left.ends is not None and right.ends is not None
    assert left.ends[2][0] == right.ends[0][0] == 2.0
    assert (fam.box.lo <= left.box.lo).all() and (right.box.hi <= fam.box.hi).all()


def value_of_p(p: Any) -> list[list[Any]]:
    return [[1.0 if p[0] > 1 else 0.0]]


@pytest.mark.parametrize(
    "g, kind, pattern",
    [
        (value_of_p, TypeError, "needs the value of a parameter"),
        (lambda p: [[float(p[0])]], TypeError, "needs the value of a parameter"),
        (lambda p: [[math.sqrt(p[0])]], TypeError, "needs the value of a parameter"),
        (lambda p: [[abs(p[0])]], TypeError, "needs the value of a parameter"),
        (lambda p: [[p[0] ** 0.5]], TypeError, "only integer powers"),
        (lambda p: [[2.0 ** p[0]]], TypeError, "to a parameter's power"),
        (lambda p: [[p[0] ** (1 << 20)]], ValueError, "beyond"),
        (lambda p: [[np.exp(p[0])]], TypeError, "numpy's exp"),
        (lambda p: [[(p[0] - 2.0).sqrt()]], ValueError, "nonnegative on the whole box"),
        (lambda p: [[p[0] == 1.5]], TypeError, "needs the value of a parameter"),
    ],
)
def test_what_cannot_be_traced_is_a_clear_error(g: Any, kind: type, pattern: str) -> None:
    with pytest.raises(kind, match=pattern):
        function_family(g, [1.0], [2.0])


def test_numpy_scalars_arrays_and_big_constants_are_recorded() -> None:
    big = 2**60 + 1  # not a float: an outward constant

    def g(p: Any) -> Any:
        row = np.array([np.int64(3), 1.0]) - np.array([p[0], 0.0]) * np.array([1.0, 0.0])
        return np.array([[np.float64(2.0) * p[0], big], [row[0], 1 / np.square(np.sqrt(p[0]))]])

    fam = function_family(g, [1.0], [2.0])
    box = fam.box
    assert (box.lo[0, 0], box.hi[0, 0]) == (2.0, 4.0)
    assert Fraction(box.lo[0, 1]) <= big <= Fraction(box.hi[0, 1])
    assert (box.lo[1, 0], box.hi[1, 0]) == (1.0, 2.0)
    assert box.lo[1, 1] <= 0.5 and 1.0 <= box.hi[1, 1] <= 1.0 + 1e-15


def test_tapes_refuse_malformed_rows() -> None:
    code = np.array([[_tape._CODE["param"], 0, 0], [_tape._CODE["add"], 0, 5]], dtype=np.int64)
    empty = np.zeros(0)
    with pytest.raises(ValueError, match="later slot"):
        ivexpm._core.Tape(1, code, empty, empty, np.array([1], dtype=np.int64))
    with pytest.raises(ValueError, match="unknown op"):
        ivexpm._core.Tape(
            1, np.array([[99, 0, 0]], dtype=np.int64), empty, empty, np.zeros(0, dtype=np.int64)
        )
    good = ivexpm._core.Tape(1, code[:1], empty, empty, np.array([0], dtype=np.int64))
    with pytest.raises(ValueError, match="shape"):
        good.floats(np.zeros((3, 2)))


def test_samples_of_a_family_are_its_own_members_and_lie_in_its_envelope() -> None:
    # A family's samples are A(p) for p in the box, not its entries drawn
    # independently (a matrix outside the family need not lie in the envelope).
    from ivexpm.inputs import Sine
    from ivexpm.sampling import sample

    def g(p: Any) -> list[list[Any]]:
        return [[0.0, 1.0], [-p[0] / p[1], -1.0 / p[1]]]

    fam = function_family(g, [3.8, 0.9], [4.2, 1.1])
    t = np.linspace(0.0, 5.0, 101)
    s = sample((fam, [0.0, 1.0]), t, road=Sine(0.5, 2.0), n_random=30)
    assert s.trajectories.shape == (4 + 30, 101, 2)
    assert set(s.parameters) == {"p0", "p1"}
    p = np.stack([s.parameters["p0"], s.parameters["p1"]], axis=1)
    assert ((p >= [3.8, 0.9]) & (p <= [4.2, 1.1])).all()
    env = ivexpm.simulate((fam, [0.0, 1.0]), t, road=Sine(0.5, 2.0))
    assert env.contains(s.trajectories)


def test_a_long_double_on_either_side_is_enclosed_not_rounded() -> None:
    third = np.longdouble(1) / np.longdouble(3)
    for g in (lambda p: [[third * p[0]]], lambda p: [[p[0] * third]]):
        box = function_family(g, [1.0], [1.0]).box
        assert box.lo[0, 0] <= third <= box.hi[0, 0] and box.lo[0, 0] < box.hi[0, 0]


def test_point_matrices_take_the_midpoints_of_parameters_not_given() -> None:
    # A wide mass: the float matrix at the midpoint, not the midpoint of an
    # interval formula (1 / q over [100, 900] has its midpoint far from 1 / 500).
    model = ivexpm.MacPherson(ms=(100.0, 900.0))
    A, B = model.point_matrices()
    A_mid, B_mid = model.nominal.point_matrices()
    assert np.allclose(A, A_mid, rtol=1e-12, atol=0) and np.allclose(B, B_mid, rtol=1e-12, atol=0)
    A_ks, _ = model.point_matrices({"ks": np.array([20000.0, 22000.0])})
    A_exp, _ = model.nominal.point_matrices({"ks": np.array([20000.0, 22000.0])})
    assert np.allclose(A_ks, A_exp, rtol=1e-12, atol=0)
