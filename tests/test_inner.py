"""Certified inner bounds: inside the true range (closed forms at 40 digits), inside
every outer envelope, close to the sampled hull, and reported as tightness."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from ivexpm import IntervalMatrix, MacPherson, simulate
from ivexpm.inner import float_responses, inner_bounds
from ivexpm.inputs import SNAP, Sine, Step
from ivexpm.models import DEFAULTS, PAPER_UNCERTAINTY
from ivexpm.sampling import sample
from ivexpm.tight import affine_family, function_family

mpmath.mp.dps = 40
T = np.linspace(0.0, 3.0, 31)


def _exp(x: float) -> mpmath.mpf:
    return mpmath.exp(mpmath.mpf(x))


def test_scalar_decay_inner_lies_in_the_exact_range_and_reaches_its_ends() -> None:
    # x' = -a x, a in [1, 2]: the range at t is [e^-2t, e^-t] exactly.
    env = simulate((IntervalMatrix([[-2.0]], [[-1.0]]), np.zeros((1, 1))), T, x0=[1.0])
    assert env.inner_lo is not None and env.inner_hi is not None
    for k, t in enumerate(T):
        lo, hi = _exp(-2 * t), _exp(-t)
        assert lo <= env.inner_lo[k, 0] <= env.inner_hi[k, 0] <= hi
        # The vertices are candidates, so the ends are reached to rounding.
        assert env.inner_lo[k, 0] - lo <= 1e-14 and hi - env.inner_hi[k, 0] <= 1e-14


def test_two_parameter_family_against_closed_form() -> None:
    # Diagonal, so x_i(t) = exp(-rate_i t), each rate monotone in (p0, p1).
    f = lambda p: [[-p[0], 0.0], [0.0, -(p[0] + p[1])]]  # noqa: E731
    fam = function_family(f, [0.5, 0.2], [1.5, 0.4])
    env = simulate(fam, T, x0=[1.0, 2.0])
    assert env.inner_lo is not None and env.inner_hi is not None
    for k, t in enumerate(T):
        ranges = [(_exp(-1.5 * t), _exp(-0.5 * t)), (2 * _exp(-1.9 * t), 2 * _exp(-0.7 * t))]
        for i, (lo, hi) in enumerate(ranges):
            assert env.lo[k, i] <= lo and hi <= env.hi[k, i]
            assert lo <= env.inner_lo[k, i] and env.inner_hi[k, i] <= hi
            assert env.inner_lo[k, i] - lo <= 1e-13 and hi - env.inner_hi[k, i] <= 1e-13


def test_interior_extremum_is_found_by_the_search() -> None:
    # x'' + x = 0 scaled: x' = [[0, w], [-w, 0]] x, x(0) = (1, 0), so x0(t) = cos(w t).
    # At t = 2 pi / 3 and w in [1.2, 1.8], w t spans [0.8 pi, 1.2 pi]: the minimum,
    # -1, is inside the box (w = 1.5), where no vertex or centre lies exactly.
    fam = affine_family(np.zeros((2, 2)), [[[0.0, 1.0], [-1.0, 0.0]]], [1.2], [1.8])
    t = np.array([2 * math.pi / 3])
    lo, hi = inner_bounds(fam.points, np.array([1.2]), np.array([1.8]), t, np.array([1.0, 0.0]), 2)
    assert lo[0, 0] >= -1.0  # a certified upper bound of a value in the range
    assert lo[0, 0] <= -1.0 + 1e-8  # and the search reaches the interior minimum
    # The maximum, cos(0.8 pi), is at the vertices.
    edge = mpmath.cos(mpmath.mpf(1.2) * mpmath.mpf(t[0]))
    assert hi[0, 0] <= edge and edge - hi[0, 0] <= 1e-12


def wide_model(rel: float) -> MacPherson:
    return MacPherson(
        **{n: (DEFAULTS[n] * (1 - rel), DEFAULTS[n] * (1 + rel)) for n in PAPER_UNCERTAINTY}
    )


CASES = {
    "passive snap": (MacPherson.paper_uncertain, SNAP, None),
    "passive harmonic": (MacPherson.paper_uncertain, None, Sine(0.02, 10.0)),
    "skyhook snap": (lambda: MacPherson.paper_active(uncertain=True), SNAP, None),
    "step, 10 %": (lambda: wide_model(0.1), None, Step(0.05)),
}


@pytest.mark.parametrize("case", list(CASES))
def test_inner_is_inside_the_outer_envelope_and_near_the_sampled_hull(case: str) -> None:
    make, x0, road = CASES[case]
    m = make()
    t = np.linspace(0.0, 4.0, 81)
    # Eight pieces at most: the 10 % box does not reach the default tolerance
    # in 64 either, and the inner bounds, the subject here, need no more.
    env = simulate(m, t, x0=x0, road=road, max_pieces=8)
    assert env.inner_lo is not None and env.inner_hi is not None
    nonempty = env.inner_lo <= env.inner_hi
    assert (env.lo[nonempty] <= env.inner_lo[nonempty]).all()
    assert (env.inner_hi[nonempty] <= env.hi[nonempty]).all()
    # Every sampled trajectory lies in the outer envelope, and the inner
    # bound is about as wide as their hull (a loose check: it is often wider,
    # since the local search finds extremes the samples miss).
    s = sample(m, t, x0=x0, road=road, n_random=100)
    assert env.contains(s.trajectories)
    hull_lo, hull_hi = s.hull()
    peak = np.abs(s.trajectories).max(axis=(0, 1))
    weighs = hull_hi - hull_lo > 1e-3 * peak
    assert (env.inner_width[weighs] >= 0.95 * (hull_hi - hull_lo)[weighs]).all()


def test_many_parameters_use_random_vertices() -> None:
    # A 6-state ladder with 12 uncertain parameters: more than MAX_VERTEX_DIMENSION.
    n = 6

    def f(p: list) -> list:
        rows = [[0.0] * n for _ in range(n)]
        for i in range(n):
            rows[i][i] = -(p[i] + p[n + i])
            if i + 1 < n:
                rows[i][i + 1] = p[n + i]
                rows[i + 1][i] = p[i]
        return rows

    lo = np.full(2 * n, 0.9)
    hi = np.full(2 * n, 1.1)
    fam = function_family(f, lo, hi)
    t = np.linspace(0.0, 2.0, 11)
    # One piece: the subject is the inner search, not the refinement.
    env = simulate(fam, t, x0=np.eye(n)[0], max_pieces=1)
    assert env.inner_lo is not None and env.inner_hi is not None
    nonempty = env.inner_lo <= env.inner_hi
    assert nonempty[1:].all()
    assert (env.lo[nonempty] <= env.inner_lo[nonempty]).all()
    assert (env.inner_hi[nonempty] <= env.hi[nonempty]).all()


def test_a_family_that_cannot_run_batched_still_gets_inner_bounds() -> None:
    # An object array of batched intervals is not a matrix of them: f runs
    # point by point instead.
    f = lambda p: np.array([[-p[0] * p[0]]], dtype=object)  # noqa: E731
    fam = function_family(f, [1.0], [1.2])
    env = simulate(fam, [0.0, 1.0], x0=[1.0])
    assert env.inner_lo is not None and env.inner_hi is not None
    assert _exp(-1.44) <= env.inner_lo[1, 0] <= env.inner_hi[1, 0] <= _exp(-1.0)


def test_point_model_has_an_empty_inner_bound() -> None:
    env = simulate(MacPherson.paper(), [0.0, 0.5], x0=SNAP)
    assert env.inner_lo is not None and env.inner_hi is not None
    np.testing.assert_array_equal(env.inner_lo, env.hi)
    np.testing.assert_array_equal(env.inner_hi, env.lo)
    assert (env.inner_width == 0).all()
    ratio = env.tightness()
    assert (ratio[0] == 1.0).all()  # t = 0: both widths are zero
    assert np.isinf(ratio[1][env.width[1] > 0]).all()


def test_tightness_and_its_errors() -> None:
    m = MacPherson.paper_uncertain()
    env = simulate(m, [0.0, 0.5, 1.0], x0=SNAP)
    ratio = env.tightness()
    assert ratio.shape == env.lo.shape and (ratio >= 1.0).all()
    assert env.tightness_summary().startswith("outer / inner width: worst")
    off = simulate(m, [0.0, 0.5], x0=SNAP, inner=False)
    assert off.inner_lo is None and off.inner_hi is None
    with pytest.raises(ValueError, match="no inner bounds"):
        off.tightness()
    # The paper's schemes compute them on request.
    ss = simulate(m, [0.0, 0.5], x0=SNAP, method="scaling_squaring", inner=True)
    assert ss.inner_lo is not None
    assert simulate(m, [0.0, 0.5], x0=SNAP, method="scaling_squaring").inner_lo is None
    with pytest.raises(TypeError, match="inner"):
        simulate(m, [0.0, 0.5], x0=SNAP, inner="yes")  # type: ignore[arg-type]


def test_overflowing_boxes_give_valid_inner_bounds_without_warnings() -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        pair = (IntervalMatrix([[-1.0]], [[800.0]]), np.zeros((1, 1)))
        env = simulate(pair, [0.0, 0.5, 1.0, 10.0], x0=[1.0])
        fam = function_family(lambda p: [[p[0], 1.0], [0.0, -p[1]]], [-1.0, 1.0], [700.0, 2.0])
        env2 = simulate(fam, [0.0, 1.0, 10.0], x0=[1.0, 1.0])
    for e in (env, env2):
        assert e.inner_lo is not None and e.inner_hi is not None
        for a in (e.lo, e.hi, e.inner_lo, e.inner_hi):
            assert not np.isnan(a).any()
        ok = e.inner_lo <= e.inner_hi
        assert (e.lo[ok] <= e.inner_lo[ok]).all() and (e.inner_hi[ok] <= e.hi[ok]).all()
    # e^(800 t) overflows: the inner bound still holds values the box reaches.
    assert env.inner_hi[2, 0] > 1e300
    # x1 = e^(-p1 t) for p1 in [1, 2], whatever p0 does.
    assert _exp(-2.0) <= env2.inner_lo[1, 1] and env2.inner_hi[1, 1] <= _exp(-1.0)


def test_float_responses_follow_the_exponential_of_each_pair() -> None:
    # The search's float ranking: exp(A_p t_p) x0 for a stack of pairs, against
    # scipy's expm one pair at a time; NaN where A t is not finite or too large.
    import scipy.linalg

    rng = np.random.default_rng(11)
    A = rng.normal(size=(200, 5, 5)) * rng.uniform(0.1, 30.0, size=(200, 1, 1))
    A[:100] -= 40.0 * np.eye(5)  # stiff and stable half
    t = rng.uniform(0.0, 10.0, size=200)
    t[:3] = 0.0
    x0 = rng.normal(size=5)
    got = float_responses(A, t, x0)
    ref = np.array([scipy.linalg.expm(a * s) @ x0 for a, s in zip(A, t)])
    scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-300
    assert (np.abs(got - ref) <= 1e-9 * scale).all()
    bad = np.stack([np.eye(2), np.full((2, 2), np.nan), np.eye(2) * 1e300])
    out = float_responses(bad, np.array([1.0, 1.0, 1e10]), np.ones(2))
    assert np.allclose(out[0], np.e) and np.isnan(out[1:]).all()
    assert float_responses(np.empty((0, 3, 3)), np.empty(0), np.ones(3)).shape == (0, 3)
