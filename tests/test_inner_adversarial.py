"""Adversarial cases for the certified inner bounds (ivexpm.inner), the
refinement (ivexpm.refine) and the Envelope's inner fields, found by a review:
each test here failed before the fix it now guards."""

from __future__ import annotations

import copy
import dataclasses
import pickle
import warnings

import numpy as np
import pytest

from ivexpm.envelope import Envelope
from ivexpm.matrix import IntervalMatrix
from ivexpm.simulation import simulate
from ivexpm.tight import affine_family, function_family


def _finite_inner_inside(env: Envelope) -> None:
    assert env.inner_lo is not None and env.inner_hi is not None
    for a in (env.lo, env.hi, env.inner_lo, env.inner_hi):
        assert not np.isnan(a).any()
    ok = env.inner_lo <= env.inner_hi
    assert (env.lo[ok] <= env.inner_lo[ok]).all() and (env.inner_hi[ok] <= env.hi[ok]).all()


@pytest.mark.parametrize(
    "system",
    [
        # Every entry of A in [-1e308, 1e308]: a valid interval matrix whose
        # width overflows. inner._candidates computes lows + u (highs - lows):
        # highs - lows = inf and the vertices' u = 0 give 0 * inf = NaN points,
        # and the entry family refuses them ("A.lo[0, 0, 0] is NaN").
        (IntervalMatrix([[-1e308]], [[1e308]]), np.zeros((1, 1))),
        # The same through an affine family: a = p 1e-308 - 1 lies in [-2, 0].
        affine_family([[-1.0]], [[[1e-308]]], [-1e308], [1e308]),
    ],
    ids=["pair", "affine"],
)
def test_boxes_wider_than_the_largest_float_get_inner_bounds(system: object) -> None:
    # The overflows inside are intended (infinite bounds); they used to reach
    # the user as numpy RuntimeWarnings from tight.py and taylor_model.py.
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        env = simulate(system, [0.0, 1.0], x0=[1.0])  # inner is on by default
    _finite_inner_inside(env)


def test_infinite_tol_is_refused() -> None:
    # tol = inf used to be accepted, and its NaN priorities (inf / inf) halved
    # the box up to max_pieces with no enclosure at all. max_pieces=1 is the
    # way to turn the refinement off.
    fam = function_family(lambda p: [[-1.0, p[0]], [-p[0], -1.0]], [0.5], [2.0])
    with pytest.raises(ValueError, match="tol must be a finite number"):
        simulate(fam, np.linspace(0.0, 4.0, 9), x0=[1.0, 0.0], tol=np.inf)


def test_refinement_on_an_overflowing_box_does_not_warn() -> None:
    # x' = (p - 1) x for p in [1e200, 2e200]: every point solution overflows,
    # so the inner bounds (and with them the peaks) are infinite, and
    # refine.py computes inf - inf (lines 112, 123, 152, 197). The commit that
    # made inner bounds handle overflowing boxes promised no RuntimeWarning.
    fam = affine_family([[-1.0]], [[[1.0]]], [1e200], [2e200])
    for kw in ({}, {"tol": 0.0, "max_pieces": 4}):
        with warnings.catch_warnings():
            warnings.filterwarnings("error", category=RuntimeWarning, module=r"ivexpm\.refine")
            env = simulate(fam, [0.0, 0.5, 1.0], x0=[1.0], **kw)
        _finite_inner_inside(env)


@pytest.mark.parametrize("clone", [pickle.loads, copy.deepcopy], ids=["pickle", "deepcopy"])
def test_a_copied_envelope_stays_read_only(clone: object) -> None:
    # The bounds are a guarantee: read-only, per Envelope.__post_init__. Pickle
    # and deepcopy bypass __post_init__ and hand back writable arrays, so a
    # copied envelope's inner (or outer) bounds can be overwritten in place.
    fam = affine_family([[-1.0]], [[[1.0]]], [-0.5], [0.5])
    env = simulate(fam, [0.0, 1.0], x0=[1.0])
    other = clone(pickle.dumps(env)) if clone is pickle.loads else clone(env)  # type: ignore[operator]
    assert other == env
    for name in ("lo", "hi", "inner_lo", "inner_hi"):
        assert not getattr(other, name).flags.writeable, name


@pytest.mark.parametrize("floor", [-1.0, np.nan, "a", None])
def test_tightness_summary_checks_its_floor(floor: object) -> None:
    # -1 and NaN are accepted silently (-1 counts the t = 0 points, where both
    # widths are zero, in the median); "a" gives numpy's UFuncTypeError and
    # None a bare operand error, neither naming the argument.
    env = Envelope(
        np.array([0.0, 1.0]), np.zeros((2, 1)), np.array([[0.0], [2.0]]), np.zeros((2, 1)),
        ("x",), "tight", inner_lo=np.zeros((2, 1)), inner_hi=np.array([[0.0], [1.6]]),
    )  # fmt: skip
    with pytest.raises((ValueError, TypeError), match="floor"):
        env.tightness_summary(floor)  # type: ignore[arg-type]


def test_a_family_without_points_still_simulates_by_default() -> None:
    # ParametricMatrix.points is optional: without it the default computes no
    # inner bounds (it used to raise "inner bounds need a family with points").
    fam = dataclasses.replace(affine_family([[-1.0]], [[[1.0]]], [-0.5], [0.5]), points=None)
    env = simulate(fam, [0.0, 1.0], x0=[1.0])
    assert env.inner_lo is None


def test_empty_inner_bounds_stay_inside_the_envelope() -> None:
    # Neither state depends on p, so the inner bound is empty everywhere; its
    # ends (point solutions' bounds, swapped) used to lie outside [lo, hi] by
    # rounding at some times. They are clamped into the envelope now, which
    # is as rigorous (see simulate).
    fam = affine_family([[-1.0, 0.0], [0.0, 0.0]], [[[0.0, 0.0], [0.0, 1.0]]], [-0.5], [0.5])
    env = simulate(fam, np.linspace(0.0, 10.0, 51), x0=[1.0, 0.0])
    assert env.inner_lo is not None and env.inner_hi is not None
    assert (env.lo <= env.inner_lo).all() and (env.inner_lo <= env.hi).all()
    assert (env.lo <= env.inner_hi).all() and (env.inner_hi <= env.hi).all()


def test_envelope_checks_its_inner_fields() -> None:
    t, z = np.array([0.0, 1.0]), np.zeros((2, 1))
    with pytest.raises(ValueError, match="inner_lo and inner_hi must be given together"):
        Envelope(t, z, z, z, ("x",), "tight", inner_lo=z)
    with pytest.raises(ValueError, match="inner_hi must have the shape of lo"):
        Envelope(t, z, z, z, ("x",), "tight", inner_lo=z, inner_hi=np.zeros((3, 1)))


def test_division_by_zero_names_the_entry() -> None:
    with pytest.raises(ValueError, match=r"entry \[0, 1\] of the divisor"):
        IntervalMatrix([[1.0, 2.0]]) / IntervalMatrix([[1.0, 0.0]])
