"""Dependency-aware enclosures of exp(A(p) t) R over a parameter box: the "tight" method.

An interval matrix forgets that its entries come from a few parameters p, and
interval products of wide matrices wrap: in the suspension's own coordinates
the envelope of plain scaling and squaring is 10^12 times the true hull after
10 s. These measures keep the dependency and stop the wrapping:

1. **Modal coordinates.** With T the real block basis of the centre matrix
   A(c) (:mod:`ivexpm.blocks`: eigenvectors, and one triangular block per
   cluster of repeated eigenvalues), exp(A t) = T exp(B t) T^-1 for
   B = T^-1 A T, which is nearly block diagonal. Interval squarings of B do
   not wrap the way squarings of a rotating, badly scaled A do. T^-1 is
   enclosed rigorously; T is any float matrix. Its inverse comes from the
   exact residual, about an ulp wide.
2. **Sensitivities and monotonicity.** d/dp_j exp(A t) is the upper right
   block of exp([[A, A_j], [0, A]] t), with A_j = dA/dp_j, enclosed over the
   whole box (in modal coordinates too). Where the derivative of an output
   has a fixed sign for parameter j, the output's minimum and maximum lie on
   faces of the box, so that parameter is fixed at the right endpoint.
3. **Point exponentials at those faces.** Each bound is a rigorous point
   exponential at the face centre, plus a mean-value term
   sum_j g_j(box) [-r_j, r_j] over the parameters whose sign is not fixed.
   Where every sign is fixed, the bound is the vertex value: the exact hull,
   up to rounding. With second order, each face bound is also a Taylor
   form about the face centre in its free parameters, with the gradient at
   that centre (a point pass) and the Hessian over the box: each free
   parameter's quadratic is bounded exactly, the cross terms by magnitude.

4. **Second order** (optional): the Hessian over the box, from 3x3-block
   exponentials, tightens the gradients and gives a second Taylor bound.
   With the Taylor models it runs only for few parameters
   (HESSIAN_PASS_MAX_D), where it costs little.
5. **Taylor models in p** (with second order; :mod:`ivexpm.taylor_model`):
   order-2 models of the response on pieces of the box, bounded on the same
   faces; pieces that limit the envelope are halved again (_taylor_bounds),
   and the point passes at faces with free parameters run only where the
   models leave a bound unsettled.
6. **Bisection** of the heaviest parameter whose sign is not fixed.

Each bound is also intersected with the plain mean-value form and with the
modal-coordinates enclosure of exp(A(box) t) R; all of them are rigorous, so
the intersection is too. docs/algorithms.md gives the argument for each, and
the README the measured tightness and cost.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm import _core, _schemes, _tape, taylor_model
from ivexpm._core import Interval
from ivexpm._fpenv import nearest_rounding
from ivexpm._validate import as_float_array, count, entry, flag, real
from ivexpm.blocks import block_basis
from ivexpm.matrix import IntervalMatrix
from ivexpm.taylor_model import quadratic_min

FloatArray = NDArray[np.float64]

# Above this condition number the eigenvector basis is not worth its
# rounding; the identity is used instead (still rigorous, only wider).
_MAX_CONDITION = 1e10


@dataclass(frozen=True)
class ParametricMatrix:
    """A(p) for p in a box of d parameters, as :func:`enclose` needs it.

    - ``whole()``: (an enclosure of A(p) over the whole box, (N, N), and
      enclosures of each dA/dp_j over the whole box), as :attr:`box` and
      :attr:`derivatives` give them. It is called on first use only: the
      halves that only serve as Taylor-model pieces never need it.
    - ``radius``: r_j >= the distance from the centre to either end of p_j.
    - ``at(keys)``: rigorous thin enclosures of A at the points whose
      coordinates are coded -1 (the lower end), 0 (the centre) or +1 (the
      upper end); ``keys`` has shape (P, d), the result (P, N, N).
    """

    whole: Callable[[], tuple[IntervalMatrix, Sequence[IntervalMatrix]]]
    radius: FloatArray
    at: Callable[[FloatArray], IntervalMatrix]
    # The two halves of the box along parameter j, for bisection (optional).
    split: Callable[[int], tuple[ParametricMatrix, ParametricMatrix]] | None = None
    # For the second-order terms (optional): dA/dp_j at the centre (thin), and
    # d2A/dp_j dp_l over the box for j <= l (missing pairs are zero).
    center_derivatives: Sequence[IntervalMatrix] | None = None
    second: dict[tuple[int, int], IntervalMatrix] | None = None
    # dA/dp_j at the points coded as in ``at`` (optional): d thin enclosures,
    # each (P, N, N). With the second derivatives, each face bound becomes a
    # second-order form around the face centre (see _face_quadratic).
    derivatives_at: Callable[[FloatArray], Sequence[IntervalMatrix]] | None = None
    # The box as (lo, centre, hi) floats, the centre being the one ``at`` uses
    # (optional): the Taylor-model bounds need the exact offsets of the faces.
    ends: tuple[FloatArray, FloatArray, FloatArray] | None = None
    # Rigorous thin enclosures of A at parameter values (P, d) inside the box,
    # (P, N, N) (optional): the point solutions of the certified inner bounds
    # (ivexpm.inner) are computed on them.
    points: Callable[[FloatArray], IntervalMatrix] | None = None
    # The same in floating point, (P, N, N), where that is much cheaper
    # (optional): the inner bounds' search only ranks points with it.
    float_points: Callable[[FloatArray], FloatArray] | None = None
    # The expression tape whose outputs are A's entries, row by row, over the
    # box ``ends`` gives (optional): the core's modal engine works on it.
    tape: _core.Tape | None = None

    # cached_property writes the instance's __dict__ directly, which a frozen
    # dataclass allows.
    @cached_property
    def _whole(self) -> tuple[IntervalMatrix, Sequence[IntervalMatrix]]:
        return self.whole()

    @property
    def box(self) -> IntervalMatrix:
        """An enclosure of A(p) over the whole box, (N, N)."""
        return self._whole[0]

    @property
    def derivatives(self) -> Sequence[IntervalMatrix]:
        """Enclosures of dA/dp_j over the whole box, each (N, N)."""
        return self._whole[1]


def modal_basis(a: FloatArray) -> tuple[IntervalMatrix, IntervalMatrix]:
    """(T, T^-1) as interval matrices: T the core's block basis of ``a``
    (:mod:`ivexpm.blocks`), thin, and a rigorous enclosure of its inverse.

    T^-1 a T is block diagonal: a scaled rotation per complex pair (which
    squares without wrapping), a 1 x 1 block per simple real eigenvalue, and
    one triangular block per cluster of repeated eigenvalues, defective ones
    included (a step's constant state feeding an output's integrator). Falls
    back to the identity where no basis verifies, or one conditioned worse
    than the identity is worth (_MAX_CONDITION).

    >>> T, Ti = modal_basis(np.array([[0.0, 1.0], [0.0, 0.0]]))   # a Jordan block
    >>> bool((Ti @ IntervalMatrix([[0.0, 1.0], [0.0, 0.0]]) @ T).lo[1, 0] <= 0.0)
    True
    """
    n = a.shape[0]
    eye = np.eye(n)
    basis = block_basis(a)
    if basis is None or not basis.condition <= _MAX_CONDITION:
        return IntervalMatrix(eye), IntervalMatrix(eye)
    return IntervalMatrix(basis.T), basis.Ti


def sensitivities(
    A: IntervalMatrix,
    directions: Sequence[IntervalMatrix],
    times: FloatArray,
    second: Sequence[IntervalMatrix] | None = None,
) -> tuple[IntervalMatrix, IntervalMatrix, IntervalMatrix | None]:
    """Enclosures of exp(A t_k), shape (k, N, N), and of its derivatives along
    each direction D_j, the upper right blocks of exp([[A, D_j], [0, A]] t_k),
    shape (k, d, N, N), computed together: the core shares exp(A t) between the
    directions, at about a third of the cost of each block exponential.

    With ``second``, the second derivatives D_jk of A for the pairs j <= k in
    the order (0, 0), (0, 1), ..., (1, 1), ..., also the second derivatives
    of exp(A t_k), shape (k, pairs, N, N): the sums of the corner blocks of
    exp([[A, D_j, D_jk], [0, A, D_k], [0, 0, A]] t) and
    exp([[A, D_k, 0], [0, A, D_j], [0, 0, A]] t), found the same way.

    Examples
    --------
    For scalar a and direction 1, d/da exp(a t) = t exp(a t):

    >>> import math
    >>> E, F, _ = sensitivities(IntervalMatrix([[-1.0]]), [IntervalMatrix([[1.0]])], [2.0])
    >>> bool(F.lo[0, 0, 0, 0] <= 2 * math.exp(-2) <= F.hi[0, 0, 0, 0])
    True
    >>> float(F.hi[0, 0, 0, 0] - F.lo[0, 0, 0, 0]) < 1e-14
    True
    """
    N = A.shape[-1]
    d = len(directions)
    times = np.ascontiguousarray(times, dtype=np.float64).reshape(-1)

    def flat(ms: Sequence[IntervalMatrix]) -> tuple[FloatArray, FloatArray]:
        if not ms:
            return np.empty(0), np.empty(0)
        return (
            np.ascontiguousarray(np.stack([m.lo for m in ms])).ravel(),
            np.ascontiguousarray(np.stack([m.hi for m in ms])).ravel(),
        )

    dlo, dhi = flat(directions)
    slo, shi = flat(second or [])
    elo, ehi, flo, fhi, hlo, hhi = _core.expm_sensitivities(
        np.ascontiguousarray(A.lo).ravel(),
        np.ascontiguousarray(A.hi).ravel(),
        dlo,
        dhi,
        slo,
        shi,
        N,
        times,
    )
    k = times.size
    pairs = len(second or [])
    return (
        IntervalMatrix._trusted(elo.reshape(k, N, N), ehi.reshape(k, N, N)),
        IntervalMatrix._trusted(flo.reshape(k, d, N, N), fhi.reshape(k, d, N, N)),
        IntervalMatrix._trusted(hlo.reshape(k, pairs, N, N), hhi.reshape(k, pairs, N, N))
        if second
        else None,
    )


def _modal(T: IntervalMatrix, Ti: IntervalMatrix, M: IntervalMatrix) -> IntervalMatrix:
    return Ti @ M @ T


# Bisection: a box is split while the parameters of unknown sign contribute
# more than this fraction of an output's width. Each level costs about one
# more pass over the times that need it, so the depth falls with the number
# of parameters d (one split halves one parameter).
SPLIT_FRACTION = 1e-3


# The tight method's largest problem, in multiply-adds: its cost is about n^3
# (d + h + TIGHT_FIXED_WORK) for d uncertain parameters of an n x n matrix, one
# n^3 per direction of the sensitivity pass, one per pair of second derivatives
# where the Hessian pass runs (h = d (d + 1) / 2, else 0), and TIGHT_FIXED_WORK
# for what every problem pays (the modal basis, its verified inverse, the
# transforms). Fitted on stable random matrices at t = 1 (n = 24-128, d = 1-96:
# within 1.3x). The limit allows a 128 x 128 matrix with one uncertain entry
# (about 10 s here) and a 48 x 48 one with 48; beyond, callers use scaling and
# squaring, whose bounds the first-order pass of many parameters rarely improves.
TIGHT_FIXED_WORK = 5
TIGHT_MAX_WORK = 8 * 2**21


def tight_work(n: int, d: int) -> int:
    """The tight method's estimated cost for d uncertain parameters of an n x n
    matrix, in multiply-adds (see :data:`TIGHT_MAX_WORK`)."""
    hessian = _runs_hessian_pass(n, d, d <= SECOND_ORDER_MAX, taylor=True)
    pairs = d * (d + 1) // 2 if hessian else 0
    return n**3 * (d + pairs + TIGHT_FIXED_WORK)


def _runs_models(n: int, second: bool, taylor: bool) -> bool:
    """Whether a pass over n states runs the Taylor models: with second order,
    and up to TAYLOR_MAX_N states, where the core bounds their roundings (a
    larger matrix keeps the sensitivities' bounds alone)."""
    return second and taylor and n <= _core.TAYLOR_MAX_N


def _runs_hessian_pass(n: int, d: int, second: bool, taylor: bool) -> bool:
    """Whether a pass runs the interval Hessian (see HESSIAN_PASS_MAX_D)."""
    return second and (not _runs_models(n, second, taylor) or d <= HESSIAN_PASS_MAX_D)


def tight_applies(n: int, d: int, stacklevel: int) -> bool:
    """Whether the tight method takes an n x n problem with d uncertain parameters
    (see :data:`TIGHT_MAX_WORK`). If not, it warns (at ``stacklevel`` above the
    caller) that the result is scaling and squaring's, which callers then use."""
    work = tight_work(n, d)
    if work <= TIGHT_MAX_WORK:
        return True
    warnings.warn(
        f'method="tight" takes at most {TIGHT_MAX_WORK} multiply-adds (estimated from the '
        f"size n and the number d of uncertain parameters); this one has n = {n}, d = {d}, "
        f'about {work}, so the result is method="scaling_squaring"\'s',
        stacklevel=stacklevel + 1,
    )
    return False


# Second order by default up to this many parameters. Its cost grows gently
# with d, and first order alone is far wider on any but tiny boxes: on a
# 6-state chain at ±2 %, 101 times, second order takes 2.0 / 2.3 / 3.1 / 4.6 s
# for d = 6 / 7 / 9 / 12 (first order 0.6-0.9 s) and reaches a worst certified
# tightness of 1.43 / 1.66 / 1.99 / 1.99 (first order 481-675).
SECOND_ORDER_MAX = 12

# With the Taylor models, the interval Hessian over the box (d (d + 1) / 2 more
# 3x3-block kernels per squaring) runs only up to this many parameters. Beyond,
# the models do its work: on the paper box (d = 5) every case keeps its ratio to
# the hull to 4 digits without it, and the passive transient saves 0.13 s of
# its 0.6. For d = 2 it costs nothing measurable and keeps the damped
# oscillator at t = 1 at 1.0000 of the hull (1.0013 without: the gradients of
# the first-order pass alone leave one more entry without a fixed sign).
HESSIAN_PASS_MAX_D = 2


def default_splits(d: int, second_order: bool = True) -> int:
    """Bisection levels used when none are given: none with second order (the
    Taylor-model pieces do that work), else 6 for d <= 2 and none for more.

    With second order, bisection now adds little for its cost: on the damped
    oscillator (two uncertain entries) 0 and 6 levels give 1.0041 and 1.0015 of
    the sampled hull at t = 5 and 1.013 at t = 20 either way, in 10 and 300 ms
    (29 and 550 ms at t = 20); on the paper's active cases (c_sky only), 0 and
    2 levels give 1.0030 and 1.0009 (transient), 1.0019 and 1.0017 (harmonic),
    in 0.12 and 0.22 s, and 0.39 and 1.3 s. First order needs the bisection for
    d <= 2; with five parameters one level moved the share of points within
    1 % by 2 to 3 points for 2.8x the time.
    """
    if second_order:
        return 0
    return 6 if d <= 2 else 0


# The largest ``splits`` accepted. Each level can double the work, since both
# halves of every box that still needs it are enclosed again. On the paper's
# box (second order) the bisection stops by itself: 14 levels take 0.4 s. On
# the 10x box in first order it does not: 6 / 8 / 10 levels take 1.0 / 4.3 /
# 20 s at three times and 15 / 58 / 240 s on the default 1001-point grid.
SPLITS_LIMIT = 8


def check_sizes(
    splits: object, taylor_levels: object, taylor_pieces: object
) -> tuple[int | None, int | None, int | None]:
    """:func:`enclose`'s size arguments checked against their limits
    (:data:`SPLITS_LIMIT`, :data:`TAYLOR_LEVELS_LIMIT`,
    :data:`TAYLOR_PIECES_LIMIT`); None, the default, stays None.

    >>> check_sizes(np.int64(1), None, 8)
    (1, None, 8)
    >>> check_sizes(None, 30, None)
    Traceback (most recent call last):
    ...
    ValueError: taylor_levels must be at most 11, got 30
    """
    limits = (
        ("splits", splits, SPLITS_LIMIT),
        ("taylor_levels", taylor_levels, TAYLOR_LEVELS_LIMIT),
        ("taylor_pieces", taylor_pieces, TAYLOR_PIECES_LIMIT),
    )
    a, b, c = (None if v is None else count(v, name, limit) for name, v, limit in limits)
    return a, b, c


@nearest_rounding
def enclose(
    family: ParametricMatrix,
    times: FloatArray,
    R: FloatArray,
    splits: int | None = None,
    second_order: bool | None = None,
    taylor: bool = True,
    taylor_levels: int | None = None,
    taylor_pieces: int | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Bounds (lo, hi) of exp(A(p) t_k) R for all p in the box, shape (k, N, q).

    Where parameters of unknown sign still weigh on a bound, the box is halved
    along the heaviest of them and each half enclosed in turn (``splits``
    levels at most); the union of the halves' bounds, intersected with the
    whole box's, is returned.

    ``second_order`` adds the Hessian terms (d(d+1)/2 more block kernels per
    squaring, in the same pass as the gradients); by default it is on for
    d <= :data:`SECOND_ORDER_MAX`. With it, ``taylor`` adds the bounds of
    order-2 Taylor models in p (:mod:`ivexpm.taylor_model`), computed on
    2^``taylor_levels`` pieces of the box (default :data:`TAYLOR_LEVELS`; see
    :func:`_taylor_pieces`), and then halved where they limit the envelope, up
    to ``taylor_pieces`` pieces (default :data:`TAYLOR_MAX_PIECES`, fewer for
    more than 16 states: see :data:`TAYLOR_PIECE_WORK` and
    :func:`_taylor_bounds`); the halves of a bisection skip them, since the
    models have their own pieces.

    ``splits``, ``taylor_levels`` and ``taylor_pieces`` are at most
    :data:`SPLITS_LIMIT`, :data:`TAYLOR_LEVELS_LIMIT` and
    :data:`TAYLOR_PIECES_LIMIT`; larger values raise ``ValueError``.
    """
    splits, taylor_levels, taylor_pieces = check_sizes(splits, taylor_levels, taylor_pieces)
    if second_order is not None:
        second_order = flag(second_order, "second_order")
    times = np.asarray(times, dtype=np.float64)
    zero = times == 0.0
    if zero.any():  # exp(A 0) R = R exactly
        lo = np.empty((times.size, *np.shape(R)))
        hi = np.empty_like(lo)
        lo[zero] = hi[zero] = R
        if not zero.all():
            lo[~zero], hi[~zero] = enclose(
                family, times[~zero], R, splits, second_order, taylor, taylor_levels, taylor_pieces
            )
        return lo, hi
    d = int(np.size(family.radius))
    if second_order is None:
        second_order = d <= SECOND_ORDER_MAX
    if splits is None:
        splits = default_splits(d, second_order)
    # By default the models' pieces follow their cost, about n^3 each.
    budget = max(1, TAYLOR_PIECE_WORK // np.shape(R)[0] ** 3)
    pieces = min(TAYLOR_MAX_PIECES, budget) if taylor_pieces is None else taylor_pieces
    levels = min(TAYLOR_LEVELS, pieces.bit_length() - 1) if taylor_levels is None else taylor_levels
    lo, hi, free_spread = _enclose_once(
        family, times, R, second_order, taylor, levels, max(pieces, 2**levels)
    )
    if splits <= 0 or family.split is None or free_spread is None:
        return lo, hi
    width = hi - lo
    heavy = free_spread.sum(axis=-1) > SPLIT_FRACTION * width  # (k, N, q, d) -> (k, N, q)
    rows = np.flatnonzero(heavy.any(axis=(1, 2)) & np.isfinite(width).all(axis=(1, 2)))
    if rows.size == 0:
        return lo, hi
    j = int(np.argmax(free_spread[rows].sum(axis=(0, 1, 2))))
    halves = family.split(j)
    parts = [enclose(h, times[rows], R, splits - 1, second_order, False) for h in halves]
    lo[rows] = np.maximum(lo[rows], np.minimum(parts[0][0], parts[1][0]))
    hi[rows] = np.minimum(hi[rows], np.maximum(parts[0][1], parts[1][1]))
    return lo, hi


def _enclose_once(
    family: ParametricMatrix,
    times: FloatArray,
    R: FloatArray,
    second_order: bool,
    taylor: bool = True,
    taylor_levels: int = 0,
    max_pieces: int = 0,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """One pass: bounds, and each free parameter's share of them, (k, N, q, d)."""
    times = np.asarray(times, dtype=np.float64)
    r = np.asarray(family.radius, dtype=np.float64)
    d = r.size
    A_c = family.at(np.zeros((1, d)))[0]
    RI = IntervalMatrix(R)
    if d == 0:
        # A point matrix: its own exponential is tighter than any transform.
        direct = _schemes.at_times(A_c, times) @ RI
        return direct.lo.copy(), direct.hi.copy(), None
    T, Ti = modal_basis(A_c.mid)
    Ti_R = Ti @ RI

    # A over the box in modal coordinates: the tighter of T^-1 A(box) T and the
    # mean-value form B(c) + sum_j B_j(box) [-r_j, r_j], entry by entry.
    B_js = [_modal(T, Ti, Aj) for Aj in family.derivatives]
    B = _intersect(_modal(T, Ti, family.box), _mean_value(_modal(T, Ti, A_c), B_js, r))

    # Sensitivities over the box: g_j = T [exp([[B, B_j], [0, B]] t)]_12 T^-1 R,
    # all directions in one pass that shares exp(B t), the plain modal enclosure.
    second = second_order and family.center_derivatives is not None
    models = _runs_models(B.shape[0], second, taylor)
    hessian_pass = _runs_hessian_pass(B.shape[0], d, second, taylor)
    pairs = [(j, k) for j in range(d) for k in range(j, d)] if hessian_pass else []
    zero = IntervalMatrix(np.zeros((B.shape[0], B.shape[0])))
    Z = [(family.second or {}).get(p) for p in pairs]
    B_jks = [_modal(T, Ti, z) if z is not None else zero for z in Z]
    E, F, S = sensitivities(B, B_js, times, B_jks if hessian_pass else None)
    plain = T @ (E @ Ti_R)  # (k, N, q)
    lo, hi = plain.lo.copy(), plain.hi.copy()
    centred = _centred(family, A_c, times, R)
    if centred is not None:
        lo, hi = np.maximum(lo, centred[0]), np.minimum(hi, centred[1])
    grads = T @ (F @ Ti_R)  # (k, d, N, q), all directions in two products
    g_lo = np.moveaxis(grads.lo, 1, -1).copy()  # (k, N, q, d)
    g_hi = np.moveaxis(grads.hi, 1, -1).copy()

    def point_response(M: IntervalMatrix, ts: FloatArray) -> IntervalMatrix:
        # In modal coordinates too: the same enclosure, several times faster.
        return T @ (_schemes.at_times(_modal(T, Ti, M), ts) @ Ti_R)

    centre = point_response(A_c, times)
    # The output's Hessian over the box where it was computed, (k, pairs, N, q);
    # unbounded elsewhere, which makes the face quadratics there vacuous.
    hess: tuple[FloatArray, FloatArray] | None = None
    if S is not None:
        rows = np.flatnonzero(((g_lo < 0) & (g_hi > 0)).any(axis=(1, 2, 3)))
        if rows.size:
            S_rows = IntervalMatrix(S.lo[rows], S.hi[rows])
            so = _second_order(family, T, Ti, Ti_R, S_rows, A_c, times[rows])
            if so is not None:
                c_lo, c_hi, h_lo, h_hi, HS = so
                shape = (times.size, len(pairs), *lo.shape[1:])
                hess = (np.full(shape, -np.inf), np.full(shape, np.inf))
                hess[0][rows], hess[1][rows] = HS.lo, HS.hi
                g_lo[rows] = np.maximum(g_lo[rows], c_lo)
                g_hi[rows] = np.minimum(g_hi[rows], c_hi)
                lo[rows] = np.maximum(lo[rows], _down(centre.lo[rows] + h_lo))
                hi[rows] = np.minimum(hi[rows], _up(centre.hi[rows] + h_hi))
    increasing = g_lo >= 0
    decreasing = g_hi <= 0
    free = ~(increasing | decreasing)

    # The mean-value form over the whole box, around the centre.
    spread = _spread(g_lo, g_hi, r, np.ones_like(free))
    lo = np.maximum(lo, _down(centre.lo - spread))
    hi = np.minimum(hi, _up(centre.hi + spread))

    # Faces: fix each monotone parameter at its minimising (maximising) end;
    # +1: the parameter sits at its upper end, -1: lower, 0: free.
    free_spread = _spread(g_lo, g_hi, r, free)
    patterns = [
        np.where(increasing, sign, np.where(decreasing, -sign, 0.0)) for sign in (-1.0, 1.0)
    ]
    # The Taylor models' quadratic on these faces (see taylor_model.py and
    # _taylor_pieces). Its minimum is found per entry, so the whole box, a
    # superset of each face, gives no tighter bound (but for the slack of the
    # faces' ends, at rounding level).
    pieces = _taylor_pieces(family, times, R, hess, taylor_levels) if models else []
    settled = (np.zeros(lo.shape, dtype=bool), np.zeros(lo.shape, dtype=bool))
    if pieces:
        tm_lo, tm_hi, done_lo, done_hi = _taylor_bounds(
            pieces, (patterns[0], patterns[1]), lo, hi, times, R, max_pieces
        )
        lo, hi = np.maximum(lo, tm_lo), np.minimum(hi, tm_hi)
        settled = (done_lo, done_hi)
    for side, pattern, done in zip(("lo", "hi"), patterns, settled):
        flat = pattern.reshape(-1, d)
        keys, inverse = np.unique(flat, axis=0, return_inverse=True)
        inverse = inverse.reshape(pattern.shape[:-1])
        mats = family.at(keys)  # (P, N, N)
        slopes_at = family.derivatives_at
        slopes = slopes_at(keys) if hess is not None and slopes_at is not None else None
        for u in range(keys.shape[0]):
            where = inverse == u
            rows = np.flatnonzero(where.any(axis=(1, 2)))
            free_u = np.flatnonzero(keys[u] == 0)
            if free_u.size:
                # A face with free parameters costs a pass with gradients: only
                # where the Taylor models have not settled the bound already.
                where = where & ~done
                rows = np.flatnonzero(where.any(axis=(1, 2)))
                if rows.size == 0:
                    continue
            sel = where[rows]
            if slopes is not None and hess is not None and free_u.size:
                # The point exponential and its gradients at the face centre, in one pass.
                M = _modal(T, Ti, mats[u])
                Ds = [_modal(T, Ti, IntervalMatrix._trusted(s.lo[u], s.hi[u])) for s in slopes]
                E_u, F_u, _ = sensitivities(M, [Ds[j] for j in free_u], times[rows])
                Y = T @ (E_u @ Ti_R)
                G = T @ (F_u @ Ti_R)  # (rows, free, N, q)
                H = (hess[0][rows], hess[1][rows])
                q_lo, q_hi = _face_quadratic(G, H, free_u, r, d)
                if side == "lo":
                    quad = _down(Y.lo + q_lo)
                    lo[rows] = np.where(sel, np.maximum(lo[rows], quad), lo[rows])
                else:
                    quad = _up(Y.hi + q_hi)
                    hi[rows] = np.where(sel, np.minimum(hi[rows], quad), hi[rows])
            else:
                Y = point_response(mats[u], times[rows])  # (rows, N, q)
            if side == "lo":
                bound = _down(Y.lo - free_spread[rows])
                cur = lo[rows]
                lo[rows] = np.where(sel, np.maximum(cur, bound), cur)
            else:
                bound = _up(Y.hi + free_spread[rows])
                cur = hi[rows]
                hi[rows] = np.where(sel, np.minimum(cur, bound), cur)
    shares = np.where(free, np.maximum(np.abs(g_lo), np.abs(g_hi)) * r, 0.0)
    return lo, hi, shares


# The Taylor models' remainder comes from the terms of degree 3 they drop, so
# halving the box along the parameter that weighs most in them about halves it
# (on the paper's passive box: 0.53x for m_s), and their quadratic's range on
# each half is closer to the function's too. Each level halves every piece along
# the next heaviest parameter (each parameter once; a single one again and
# again) and doubles the models' cost. On the paper's passive transient, 0 / 1 /
# 2 / 3 levels give a worst ratio to the sampled hull of 1.043 / 1.028 / 1.020 /
# 1.017 and 60 / 90 / 99.0 / 99.3 % of the points within 1 % (benches/tightness.py).
TAYLOR_LEVELS = 2
# The largest ``taylor_levels`` accepted: 2^11 = 2048 pieces. Time and memory
# double with each level: on the paper's passive transient 10 / 11 / 12 levels
# take 2.6 / 5.1 / 10 s at three times, and 8.0 s (0.9 GB) / 19 s (1.8 GB) /
# 67 s (3.6 GB) on the default 1001-point grid; 30 would never finish.
TAYLOR_LEVELS_LIMIT = 11


@dataclass(frozen=True)
class _Piece:
    """The Taylor models over one piece of the box: the half along each parameter
    j of ``sides`` given by its side, -1 the lower and +1 the upper (none: all).
    The piece is |d - m| <= r in the offsets d from the centre of ``base``, the
    family its data came from; ``low`` and ``high`` are its bounds over its parts
    of the two faces (+-inf where it holds none), once computed."""

    resp: taylor_model.Response
    tau: tuple[FloatArray, FloatArray]
    r: FloatArray
    sides: tuple[tuple[int, int], ...]
    base: ParametricMatrix
    m: FloatArray
    low: FloatArray | None = None
    high: FloatArray | None = None


# The first levels of pieces come from halves of the family itself, whose data
# (the centre, slopes and second derivatives over each half) are exact: on the
# paper box's passive harmonic case 1.0082 against 1.0090 by Taylor's theorem
# from the whole box, and 6.3 against 7.9 on the 10x box, for about 0.1 s more.
# Further levels come by Taylor's theorem from those halves, which costs nothing.
EXACT_PIECE_LEVELS = 2


def _taylor_pieces(
    family: ParametricMatrix,
    times: FloatArray,
    R: FloatArray,
    hess: tuple[FloatArray, FloatArray] | None,
    levels: int,
) -> list[_Piece]:
    """Taylor models over the pieces of the box: halved ``levels`` times along
    the parameters whose second derivatives weigh most (see _heaviest_second);
    [] without models. The first EXACT_PIECE_LEVELS halvings split the family,
    the others are taken within each half by _shifted_pieces."""
    d = int(np.size(family.radius))
    r = np.asarray(family.radius, dtype=np.float64)
    mag: FloatArray | None
    if hess is not None:
        mag = np.maximum(np.abs(hess[0]), np.abs(hess[1]))
    elif levels and d > 1:
        # Without the interval Hessian, the whole box's model says where the
        # second-order terms weigh: its coefficients c_jk ~ H_jk / (1 + [j = k]).
        # Every tenth time is enough for the weights (the same order, on every
        # case of benches/tightness.py), at a tenth of the cost.
        whole = _shifted_pieces(family, [], (), times[::10], R)
        mag = np.abs(whole[0].resp.c) if whole else None
    else:
        mag = None
    # One parameter is the only choice, at every level.
    order = [0] * levels if d == 1 else _heaviest_second(mag, r, d, levels)
    boxes: list[tuple[ParametricMatrix, tuple[tuple[int, int], ...]]] = [(family, ())]
    exact = 0
    for j in order[:EXACT_PIECE_LEVELS]:
        if any(f.split is None for f, _ in boxes):
            break
        halved = [
            (half, (*sides, (j, side)))
            for f, sides in boxes
            for side, half in zip((-1, 1), f.split(j))  # type: ignore[misc]
        ]
        if not all(_same_parameters(half, family) for half, _ in halved):
            break
        boxes = halved
        exact += 1
    per_box = _parallel_map(
        lambda box: _shifted_pieces(box[0], order[exact:], box[1], times, R), boxes
    )
    if not all(per_box):
        return []
    return [p for more in per_box for p in more]


def _shifted_pieces(
    family: ParametricMatrix,
    order: Sequence[int],
    sides: tuple[tuple[int, int], ...],
    times: FloatArray,
    R: FloatArray,
    start: tuple[FloatArray, FloatArray] | None = None,
) -> list[_Piece]:
    """Taylor models over the pieces of the family's box (or of its part
    |d - m| <= rho, ``start`` = (m, rho)) halved along ``order`` (``sides``
    already says where that box lies in the whole one); [] without.

    A piece is the box |d - m| <= rho in the offsets d = p - c from the centre,
    m and rho binary fractions of r, so exact. Its data come from the box's by
    Taylor's theorem: A(c + m) lies in A(c) + sum_j A_j(c) m_j +
    1/2 m^T A''(box) m, and A_j(c + m) in A_j(c) + sum_k A_jk(box) m_k, in
    interval arithmetic; the second derivatives over the box bound them over
    the piece too.
    """
    if family.ends is None or family.second is None or family.center_derivatives is None:
        return []
    d = int(np.size(family.radius))
    r = np.asarray(family.radius, dtype=np.float64)
    m0, rho0 = (np.zeros(d), r.copy()) if start is None else start
    boxes: list[tuple[FloatArray, FloatArray, tuple[tuple[int, int], ...]]] = [(m0, rho0, sides)]
    for j in order:
        halved = []
        for m, rho, where in boxes:
            for side in (-1, 1):
                mj, rj = m.copy(), rho.copy()
                rj[j] = 0.5 * rho[j]
                mj[j] = m[j] + side * rj[j]
                halved.append((mj, rj, (*where, (j, side))))
        boxes = halved
    A_c = family.at(np.zeros((1, d)))[0]
    slopes = list(family.center_derivatives)
    zero = IntervalMatrix(np.zeros(A_c.shape))
    H = {(j, k): family.second.get((j, k), zero) for j in range(d) for k in range(j, d)}
    second = {p: (v.lo, v.hi) for p, v in family.second.items()}
    lo_p, c, hi_p = (np.asarray(v, dtype=np.float64) for v in family.ends)
    # r_j minus the exact offsets of the two ends, rounded up: a piece's outer
    # face lies at the same offset from the centre as the box's.
    tau = (
        _up(np.maximum(0.0, r - _down(c - lo_p))),
        _up(np.maximum(0.0, r - _down(hi_p - c))),
    )

    def piece(box: tuple[FloatArray, FloatArray, tuple[tuple[int, int], ...]]) -> _Piece | None:
        m, rho, where = box
        at, grads = A_c, slopes
        if m.any():
            mi = [Interval(float(x)) for x in m]
            for j in range(d):
                at = at + slopes[j] * mi[j] + H[j, j] * (mi[j] * mi[j] * 0.5)
                for k in range(j + 1, d):
                    at = at + H[j, k] * (mi[j] * mi[k])
            grads = _moved_gradients(slopes, H, mi)
        resp = taylor_model.response(
            (at.lo, at.hi),
            [(g.lo, g.hi) for g in grads],
            second,
            rho,
            times,
            np.asarray(R),
        )
        return None if resp is None else _Piece(resp, tau, rho, where, family, m)

    found = _parallel_map(piece, boxes)
    if any(p is None for p in found):
        return []
    return [p for p in found if p is not None]


def _workers() -> int:
    """Threads for independent Taylor-model responses (the core releases the
    GIL for them): RAYON_NUM_THREADS where set, the core's own thread count
    (benches/tightness.py sets 1 for its one-core figures), else the CPUs."""
    try:
        n = int(os.environ.get("RAYON_NUM_THREADS", "0"))
    except ValueError:
        n = 0
    return n if n > 0 else (os.cpu_count() or 1)


def _parallel_map(f: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
    """[f(x) for x in items], on up to _workers() threads, in order."""
    workers = min(_workers(), len(items))
    if workers <= 1:
        return [f(x) for x in items]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(f, items))


def _heaviest_second(mag: FloatArray | None, r: FloatArray, d: int, levels: int) -> list[int]:
    """The parameter to halve at each of ``levels`` levels, greedily: the one of
    largest weight in the second-order terms at the pieces' current radii. ``mag``
    (k, pairs, N, q) bounds the terms' coefficients |H_jk|; the weight of the pair
    (j, k) is the sum, over the entries, of |H_jk| r_j r_k relative to the entry's
    whole second-order size. Halving p_j halves the terms of its pairs (and
    quarters its own). Empty without coefficients."""
    if mag is None:
        return []
    pairs = [(j, k) for j in range(d) for k in range(j, d)]
    rr = np.array([r[j] * r[k] for j, k in pairs])
    terms = mag * rr[None, :, None, None]
    total = terms.sum(axis=1)
    ok = np.isfinite(total) & (total > 0)
    if not ok.any():
        return []
    share = np.zeros((d, d))
    for p, (j, k) in enumerate(pairs):
        share[j, k] = share[k, j] = np.where(ok, terms[:, p] / np.where(ok, total, 1.0), 0.0).sum()
    scale = np.ones(d)  # each parameter's piece radius over r
    order = []
    for _ in range(levels):
        weight = (share * np.outer(scale, scale)).sum(axis=1)
        j = int(np.argmax(weight))
        order.append(j)
        scale[j] *= 0.5
    return order


def _piece_bound(
    piece: _Piece,
    pattern: FloatArray,
    lower: bool,
    reach: FloatArray,
    where: NDArray[np.bool_] | None = None,
) -> FloatArray:
    """The piece's bound of x over its part of the face ``pattern`` (see
    taylor_model.face_bounds), +inf (-inf for an upper bound) where it holds none
    and, if ``where`` is given, outside ``where`` (not computed there).

    ``reach`` holds values x takes on the face, as far as known: the smallest
    (for a lower bound; the largest for an upper one) is updated in place with
    the piece's own, and the piece's bound is not refined past it, since the
    weakest bound over the pieces cannot pass it.

    A piece holds the part of the face on its side of each of its halvings: all
    of it along j where the face fixes p_j at the piece's outer end, nothing
    where at the other end, and its part where p_j is free.
    """
    faces = pattern.copy()
    excluded = np.zeros(pattern.shape[:-1], dtype=bool) if where is None else ~where
    for j, side in piece.sides:
        pj = pattern[..., j]
        out_of = pj == -side  # the face lies in the other half
        excluded |= out_of
        faces[..., j] = np.where(out_of, 0.0, pj)
    faces[excluded] = np.nan  # the core skips these entries
    bound, reached = taylor_model.reached_bounds(
        piece.resp, faces, piece.r, piece.tau, lower, reach
    )
    (np.minimum if lower else np.maximum)(reach, reached, out=reach)
    return np.where(excluded, np.inf if lower else -np.inf, bound)


# Adaptive pieces: while a piece whose bound is the one that holds for some
# (time, state) entry has 2 R above this share of the envelope's width there,
# the worst such piece is halved (along its own heaviest parameter), up to
# TAYLOR_MAX_PIECES pieces in all. With a share of 2e-3, 4 / 8 / 16 / 32 pieces
# give a worst ratio to the 200-point hull of 1.020 / 1.017 / 1.015 / 1.014 on
# the paper's passive transient (the refinement stops by itself before 32), and
# on the 10x box's transient 2.8 / 1.73 / 1.46 / 1.30 (64: 1.26) and harmonic
# 6.3 / 2.6 / 1.79 / 1.46 (64: 1.29), each doubling for about 1.5x the time. A
# share of 4e-3 stops the paper box's refinement earlier (1.0156 in 0.7 s
# against 1.0151 in 1.2 s) and lets the wide box go on to 64 pieces.
TAYLOR_REFINE_SHARE = 4e-3
TAYLOR_MAX_PIECES = 64
# The models' work, in pieces times n^3 for n states: a piece's response costs
# about 5 us per n^3 here (1.35 s at n = 64, with few parameters), so 64 pieces
# up to n = 16, then fewer (8 at n = 32, one from n = 64) in place of minutes.
TAYLOR_PIECE_WORK = 2**18
# The width below which an entry's share is taken of this fraction of its
# state's peak instead: a response that has decayed to a millionth of its peak
# is not refined for digits no plot or requirement can see (after a snap,
# t = 10 s alone kept the paper box's outputs halving to 64 pieces).
TAYLOR_FLOOR = 1e-6
# The largest ``taylor_pieces`` accepted. On the paper box the refinement stops
# by itself (4096 allowed: 0.03 s at three times); on the 10x box's transient it
# goes on, each added piece being scored against all the others: 64 / 256 / 512
# / 1024 pieces take 4.5 / 17 / 33 / 100 s (0.1 / 0.3 / 0.5 / 1.0 GB) on the
# default 1001-point grid.
TAYLOR_PIECES_LIMIT = 512


def _taylor_bounds(
    pieces: list[_Piece],
    patterns: tuple[FloatArray, FloatArray],
    lo: FloatArray,
    hi: FloatArray,
    times: FloatArray,
    R: FloatArray,
    max_pieces: int,
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_]]:
    """The weakest bound over the pieces on each face (lower with ``patterns[0]``,
    upper with ``patterns[1]``), after halving the pieces that limit it (see
    TAYLOR_REFINE_SHARE); ``lo`` and ``hi`` are the other bounds, for the widths.
    Also where each is settled: at least as tight as ``lo`` (``hi``), from a piece
    with 2 R within TAYLOR_REFINE_SHARE of the width there, or of TAYLOR_FLOOR
    times the state's peak where the width is below that.
    """

    Near = tuple[NDArray[np.bool_], NDArray[np.bool_]]
    # Values x takes on each face (the smallest on the lower one, the largest on
    # the upper), from every piece computed so far.
    reach = (np.full(lo.shape, np.inf), np.full(hi.shape, -np.inf))

    def bounded(p: _Piece, parent: _Piece | None = None, near: Near | None = None) -> _Piece:
        """``p`` with its bounds; a half of ``parent`` computes them only where
        the parent's bound was near the one that holds (``near``, per side),
        and keeps the parent's elsewhere (valid on the half too)."""
        if parent is None or near is None:
            low = _piece_bound(p, patterns[0], True, reach[0])
            return replace(p, low=low, high=_piece_bound(p, patterns[1], False, reach[1]))
        assert parent.low is not None and parent.high is not None
        low = _piece_bound(p, patterns[0], True, reach[0], near[0])
        low = np.minimum(low, np.where(near[0], np.inf, parent.low))
        high = _piece_bound(p, patterns[1], False, reach[1], near[1])
        high = np.maximum(high, np.where(near[1], -np.inf, parent.high))
        return replace(p, low=low, high=high)

    pieces = [bounded(p) for p in pieces]
    scale = np.maximum(np.abs(lo), np.abs(hi))
    scale = np.where(np.isfinite(scale), scale, 0.0).max(axis=0, keepdims=True)
    floor = TAYLOR_FLOOR * scale  # the smallest width a share is taken of

    def settled(
        lows: FloatArray, highs: FloatArray, width: FloatArray
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_]]:
        tm_lo, tm_hi = lows.min(axis=0), highs.max(axis=0)
        Rs = np.array([p.resp.R for p in pieces])
        r_lo = np.take_along_axis(Rs, lows.argmin(axis=0)[None], axis=0)[0]
        r_hi = np.take_along_axis(Rs, highs.argmax(axis=0)[None], axis=0)[0]
        with np.errstate(invalid="ignore"):
            room = TAYLOR_REFINE_SHARE * np.maximum(width, floor)
            done_lo = (tm_lo >= lo) & (2.0 * r_lo <= room)
            done_hi = (tm_hi <= hi) & (2.0 * r_hi <= room)
        return tm_lo, tm_hi, done_lo, done_hi

    while True:
        lows = np.array([p.low for p in pieces])
        highs = np.array([p.high for p in pieces])
        tm_lo, tm_hi = lows.min(axis=0), highs.max(axis=0)
        width = np.minimum(hi, tm_hi) - np.maximum(lo, tm_lo)
        if len(pieces) >= max_pieces:
            return settled(lows, highs, width)
        counted = np.isfinite(width) & (width > 1e-9 * scale)
        reference = np.maximum(width, floor)
        scores = []
        for u, p in enumerate(pieces):
            binding = counted & (
                ((lows[u] <= tm_lo) & (tm_lo >= lo)) | ((highs[u] >= tm_hi) & (tm_hi <= hi))
            )
            share = np.where(binding, 2.0 * p.resp.R / np.where(binding, reference, 1.0), 0.0)
            scores.append(float(share.max()) if share.size else 0.0)
        worst = int(np.argmax(scores))
        if scores[worst] <= TAYLOR_REFINE_SHARE:
            return settled(lows, highs, width)
        p = pieces[worst]
        d = p.r.size
        order = [0] if d == 1 else _heaviest_second(np.abs(p.resp.c), p.r, d, 1)
        if not order:  # no second-order terms: halving would not shrink R
            return settled(lows, highs, width)
        j = order[0]
        if not _halvable(p, j):
            return settled(lows, highs, width)
        if p.base.split is not None and not p.m.any():
            # A piece that is a whole family is split exactly (its halves' data
            # are their own: 1.79 against 5.4 on the 10x box's harmonic case).
            parts = [(half, (*p.sides, (j, side))) for side, half in zip((-1, 1), p.base.split(j))]
            if not all(_same_parameters(half, p.base) for half, _ in parts):
                return settled(lows, highs, width)
            halves = [
                h
                for more in _parallel_map(
                    lambda part: _shifted_pieces(part[0], [], part[1], times, R), parts
                )
                for h in more
            ]
        else:
            halves = _shifted_pieces(p.base, [j], p.sides, times, R, start=(p.m, p.r))
        if len(halves) != 2:
            return settled(lows, highs, width)
        # Where the parent's bound was more than 2 R short of the one that holds,
        # the halves' bounds are unlikely to hold either: they keep the parent's.
        slack = 2.0 * p.resp.R
        near = (lows[worst] <= tm_lo + slack, highs[worst] >= tm_hi - slack)
        pieces[worst : worst + 1] = [bounded(h, p, near) for h in halves]


# A piece is not halved along p_j once its radius there is below this share
# of the parameter's value (or of the piece's centre offset): the halves'
# models would differ from the piece's by rounding only.
MIN_PIECE_SHARE = 2.0**-40


def _halvable(p: _Piece, j: int) -> bool:
    """Whether halving piece ``p`` along p_j leaves halves of a width above rounding."""
    centre = abs(float(p.m[j]))
    if p.base.ends is not None:
        centre = max(centre, abs(float(p.base.ends[1][j])))
    return bool(0.5 * p.r[j] > MIN_PIECE_SHARE * centre and 0.5 * p.r[j] > 0.0)


def _same_parameters(half: ParametricMatrix, family: ParametricMatrix) -> bool:
    """Whether a half of ``family`` keeps all of its parameters. A half can lose one
    whose interval was a few floats wide (its half is a single float), and then
    no longer fits the pieces' data, indexed by the family's parameters."""
    return int(np.size(half.radius)) == int(np.size(family.radius))


def _second_order(
    family: ParametricMatrix,
    T: IntervalMatrix,
    Ti: IntervalMatrix,
    Ti_R: IntervalMatrix,
    S: IntervalMatrix,
    A_c: IntervalMatrix,
    times: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, IntervalMatrix] | None:
    """Second-order enclosures at ``times``, from the second derivatives ``S``
    of exp(B t) over the box in modal coordinates, (k, pairs, N, N) for the
    pairs j <= l in order, as :func:`sensitivities` gives them.

    Returns bounds of the gradient over the box, g_j(c) + sum_l H_jl(box)
    [-r_l, r_l], shape (k, N, q, d), of the Taylor form's increment
    x(p) - x(c) in g(c) . delta + 1/2 delta^T H(box) delta, shape (k, N, q),
    and the Hessian of the output over the box, (k, pairs, N, q).

    The mixed derivative d2/dp_j dp_l exp(B t) is the corner block of
    exp([[B, B_j, B_jl], [0, B, B_l], [0, 0, B]] t) plus that of
    exp([[B, B_l, 0], [0, B, B_j], [0, 0, B]] t): the two orders of the
    perturbations (and B_jl once).
    """
    assert family.center_derivatives is not None
    r = np.asarray(family.radius, dtype=np.float64)
    d = r.size
    B_c = _modal(T, Ti, A_c)

    def back(M: IntervalMatrix) -> IntervalMatrix:
        return T @ (M @ Ti_R)

    _, Fc, _ = sensitivities(B_c, [_modal(T, Ti, Ajc) for Ajc in family.center_derivatives], times)
    Gc = back(Fc)  # (k, d, N, q)
    g_c = [IntervalMatrix._trusted(Gc.lo[:, j], Gc.hi[:, j]) for j in range(d)]
    pairs = [(j, k) for j in range(d) for k in range(j, d)]
    HS = back(S)  # (k, pairs, N, q)
    H: dict[tuple[int, int], IntervalMatrix] = {
        p: IntervalMatrix._trusted(HS.lo[:, u], HS.hi[:, u]) for u, p in enumerate(pairs)
    }
    if not all(h.is_bounded for h in H.values()):
        return None
    rad = [Interval(-x, x) for x in r]
    grads = _moved_gradients(g_c, H, rad)
    inc = g_c[0] * rad[0]
    for j in range(1, d):
        inc = inc + g_c[j] * rad[j]
    with np.errstate(over="ignore"):  # r_j r_k beyond the floats: an infinite radius
        for j in range(d):
            inc = inc + H[j, j] * Interval(0.0, 0.5 * float(np.nextafter(r[j] * r[j], np.inf)))
            for k in range(j + 1, d):
                rr = float(np.nextafter(r[j] * r[k], np.inf))
                inc = inc + H[j, k] * Interval(-rr, rr)
    c_lo = np.stack([g.lo for g in grads], axis=-1)
    c_hi = np.stack([g.hi for g in grads], axis=-1)
    return c_lo, c_hi, inc.lo, inc.hi, HS


def _moved_gradients(
    g: Sequence[IntervalMatrix],
    H: dict[tuple[int, int], IntervalMatrix],
    delta: Sequence[Interval],
) -> list[IntervalMatrix]:
    """g_j + sum_k H_jk delta_k for each j (H keyed by (min, max)): by the mean-value
    theorem, the gradients at the points c + delta, with g at c and H over a box
    that holds the segments."""
    out = []
    for j in range(len(g)):
        gj = g[j]
        for k, dk in enumerate(delta):
            gj = gj + H[min(j, k), max(j, k)] * dk
        out.append(gj)
    return out


def _pair_index(j: int, k: int, d: int) -> int:
    """Where the pair (min(j, k), max(j, k)) sits in the order (0, 0), (0, 1), ..., (1, 1), ..."""
    a, b = min(j, k), max(j, k)
    return a * d - a * (a - 1) // 2 + (b - a)


def _face_quadratic(
    G: IntervalMatrix,
    H: tuple[FloatArray, FloatArray],
    free: NDArray[np.intp],
    r: FloatArray,
    d: int,
) -> tuple[FloatArray, FloatArray]:
    """Bounds of x(c_f + delta) - x(c_f) over the free parameters of a face.

    By Taylor's theorem about the face centre c_f, the increment is
    g . delta + 1/2 delta^T H(xi) delta with g the gradient at c_f (``G``,
    (k, free, N, q)) and xi in the box, so H(xi) lies in the Hessian over the
    box ``H`` ((k, pairs, N, q) bounds). Each free parameter's own terms
    g_j x + 1/2 H_jj x^2 are bounded exactly over |x| <= r_j (a quadratic in
    one variable, with the extreme g_j and H_jj), the cross terms by
    |H_jl| r_j r_l. The float evaluation is widened by a margin that covers
    its roundings. Returns (lower, upper), each (k, N, q).
    """
    h_lo, h_hi = H
    u = np.finfo(float).eps
    lower = np.zeros(G.lo.shape[:1] + G.lo.shape[2:])
    upper = np.zeros_like(lower)
    size = np.zeros_like(lower)
    # On a box wide enough to overflow, sizes and margins become infinite,
    # and the bounds with them: the intended outcome, not a warning.
    with np.errstate(over="ignore"):
        for a, j in enumerate(free):
            rj = float(r[j])
            jj = _pair_index(j, j, d)
            b_lo, b_hi = 0.5 * h_lo[:, jj], 0.5 * h_hi[:, jj]
            g_lo, g_hi = G.lo[:, a], G.hi[:, a]
            lower += np.minimum(quadratic_min(g_lo, b_lo, rj), quadratic_min(g_hi, b_lo, rj))
            upper -= np.minimum(quadratic_min(-g_lo, -b_hi, rj), quadratic_min(-g_hi, -b_hi, rj))
            g_mag = np.maximum(np.abs(g_lo), np.abs(g_hi))
            size += g_mag * rj + np.maximum(np.abs(b_lo), np.abs(b_hi)) * rj * rj
            for m in free[a + 1 :]:
                jm = _pair_index(j, int(m), d)
                cross = np.maximum(np.abs(h_lo[:, jm]), np.abs(h_hi[:, jm])) * rj * float(r[m])
                lower -= cross
                upper += cross
                size += cross
        # Each term is a few roundings of numbers below `size`, and so is each sum
        # (at most 3 d^2 terms): 8 u (1 + 3 d^2) size covers them all.
        margin = 8.0 * u * (1.0 + 3.0 * d * d) * size + np.finfo(float).tiny
        return lower - margin, upper + margin


def _mean_value(
    center: IntervalMatrix, slopes: Sequence[IntervalMatrix], r: FloatArray
) -> IntervalMatrix:
    """center + sum_j slopes_j * [-r_j, r_j]."""
    out = center
    for Sj, rj in zip(slopes, r):
        out = out + Sj * Interval(-rj, rj)
    return out


def _centred(
    family: ParametricMatrix, A_c: IntervalMatrix, times: FloatArray, R: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    """The core's centred form with the slopes at the centre (``expm/centered.rs``),
    (k, N, q); None where the family gives no slopes at the centre, or no second
    derivatives and is not known to be affine."""
    slopes, second = family.center_derivatives, family.second
    if slopes is None or second is None:
        return None
    d = int(np.size(family.radius))
    n = A_c.shape[-1]
    empty = (np.zeros(0), np.zeros(0))
    stacked = stack(list(slopes)) if d else None
    slope_pair = empty if stacked is None else (stacked.lo.ravel(), stacked.hi.ravel())
    second_pair = empty
    if second:
        zero = np.zeros((n, n))
        pairs = [second.get((j, k)) for j in range(d) for k in range(j, d)]
        s_lo = np.stack([zero if m is None else m.lo for m in pairs])
        s_hi = np.stack([zero if m is None else m.hi for m in pairs])
        second_pair = (s_lo.ravel(), s_hi.ravel())
    box = family.box
    right = np.ascontiguousarray(R, dtype=np.float64)
    lo, hi = _core.expm_centered_family(
        (A_c.lo.ravel(), A_c.hi.ravel()),
        slope_pair,
        second_pair,
        (box.lo.ravel(), box.hi.ravel()),
        np.ascontiguousarray(family.radius, dtype=np.float64),
        n,
        right.ravel(),
        times,
    )
    shape = (times.size, n, right.shape[1])
    return lo.reshape(shape), hi.reshape(shape)


def _intersect(a: IntervalMatrix, b: IntervalMatrix) -> IntervalMatrix:
    return IntervalMatrix(np.maximum(a.lo, b.lo), np.minimum(a.hi, b.hi))


def _down(x: FloatArray) -> FloatArray:
    """One float below a sum rounded to nearest: a lower bound of the exact sum."""
    return np.asarray(np.nextafter(x, -np.inf), dtype=np.float64)


def _up(x: FloatArray) -> FloatArray:
    return np.asarray(np.nextafter(x, np.inf), dtype=np.float64)


def _spread(
    g_lo: FloatArray, g_hi: FloatArray, r: FloatArray, mask: NDArray[np.bool_]
) -> FloatArray:
    """An upper bound of sum_j |g_j| r_j over the masked parameters (rounded up)."""
    mag = np.maximum(np.abs(g_lo), np.abs(g_hi))
    terms = np.where(mask, mag * r, 0.0)
    total = terms.sum(axis=-1)
    d = r.size
    # Float sums of non-negative terms: relative error below d * eps.
    return _up(total * (1.0 + 2.0 * d * np.finfo(float).eps))


def stack(mats: Sequence[IntervalMatrix]) -> IntervalMatrix:
    """Interval matrices of one shape, stacked along a new first axis."""
    return IntervalMatrix(np.stack([m.lo for m in mats]), np.stack([m.hi for m in mats]))


def _constant(
    derivatives: Sequence[IntervalMatrix],
) -> Callable[[FloatArray], Sequence[IntervalMatrix]]:
    """``derivatives_at`` for a family that is affine in p: the same matrices everywhere."""

    def derivatives_at(keys: FloatArray) -> Sequence[IntervalMatrix]:
        P = len(keys)
        return [
            IntervalMatrix._trusted(
                np.broadcast_to(D.lo, (P, *D.shape)), np.broadcast_to(D.hi, (P, *D.shape))
            )
            for D in derivatives
        ]

    return derivatives_at


def entry_family(M: IntervalMatrix) -> ParametricMatrix:
    """An interval matrix as a family whose parameters are its entries of nonzero width."""
    lo, hi = M.lo, M.hi
    where = np.argwhere(lo < hi)
    mid = M.mid
    radius = _up(np.maximum(hi - mid, mid - lo)[lo < hi])
    derivatives = []
    for i, j in where:
        e = np.zeros_like(lo)
        e[i, j] = 1.0
        derivatives.append(IntervalMatrix(e))
    choices = np.stack([lo, mid, hi])  # indexed by key + 1

    def at(keys: FloatArray) -> IntervalMatrix:
        out = np.repeat(mid[None], keys.shape[0], axis=0)
        for col, (i, j) in enumerate(where):
            out[:, i, j] = choices[keys[:, col].astype(int) + 1, i, j]
        return IntervalMatrix(out)

    def split(k: int) -> tuple[ParametricMatrix, ParametricMatrix]:
        i, j = where[k]
        halves = []
        for a, b in ((lo[i, j], mid[i, j]), (mid[i, j], hi[i, j])):
            nlo, nhi = lo.copy(), hi.copy()
            nlo[i, j], nhi[i, j] = a, b
            halves.append(entry_family(IntervalMatrix(nlo, nhi)))
        return halves[0], halves[1]

    def points(values: FloatArray) -> IntervalMatrix:
        # The entries are the parameters: a point is a float matrix, exact.
        out = np.repeat(mid[None], values.shape[0], axis=0)
        for col, (i, j) in enumerate(where):
            out[:, i, j] = values[:, col]
        return IntervalMatrix(out)

    # Affine in its entries: the derivatives are constant, the second ones zero.
    sel = lo < hi
    return ParametricMatrix(
        lambda: (M, derivatives),
        radius,
        at,
        split,
        derivatives,
        {},
        _constant(derivatives),
        (lo[sel], mid[sel], hi[sel]),
        points,
    )


# The modal engine halves the box while a term's exponent spreads over more
# than a radian across a piece (the core's SPREAD), at most this many times
# along any path: up to 2^MODAL_LEVELS pieces.
MODAL_LEVELS = 4
# How many pieces each (time, state) may halve where its bound's ends lie.
MODAL_SPLITS = 16


def modal_bounds(
    family: ParametricMatrix,
    times: FloatArray,
    x0: FloatArray,
    known: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray] | None:
    """Bounds (lo, hi) of exp(A(p) t) x0 for all p in the box, (k, N), from the
    core's modal engine (:func:`ivexpm._core.modal_envelope`: each mode's term
    bounded over pieces of the box with no time stepping), or None for a
    family without a tape. Entries are infinite where no piece's modes verified
    (eigenvalues that may meet); intersect them with another enclosure.
    ``known`` (lo, hi), (k, N), is such an enclosure when there is one: the
    engine then stops refining an end that it already holds as closely.

    >>> fam = function_family(lambda p: [[0.0, 1.0], [-p[0], -0.4]], [3.8], [4.2])
    >>> lo, hi = modal_bounds(fam, np.array([0.0, 5.0]), np.array([1.0, 0.0]))
    >>> bool(lo[0, 0] <= 1.0 <= hi[0, 0] and hi[1, 0] - lo[1, 0] < 0.5)
    True
    """
    if family.tape is None or family.ends is None:
        return None
    lo, _, hi = family.ends
    x = np.ascontiguousarray(x0, dtype=np.float64)
    t = np.ascontiguousarray(times, dtype=np.float64)
    k_lo = k_hi = None
    if known is not None and not (np.isnan(known[0]).any() or np.isnan(known[1]).any()):
        k_lo, k_hi = (np.ascontiguousarray(b, dtype=np.float64) for b in known)
    return _core.modal_envelope(
        family.tape, x.size, lo, hi, x, x, t, MODAL_LEVELS, MODAL_SPLITS, k_lo, k_hi
    )


@nearest_rounding
def expm_tight(M: IntervalMatrix, times: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Bounds of exp(A t_k) for every A in the interval matrix ``M`` (n, n): (k, n, n).

    Up to :data:`SECOND_ORDER_MAX` uncertain entries, :func:`enclose` with the
    entries as parameters (its centred form included); with more, the core's
    centred form alone (``_core.expm_centered``): there :func:`enclose` runs
    first order, and on stable and Metzler matrices of 4 to 16 states (1-20 %
    boxes) it narrowed no entry of the centred form, at five to ten times its cost.
    """
    n = M.shape[-1]
    family = entry_family(M)
    if np.size(family.radius) <= SECOND_ORDER_MAX:
        return enclose(family, times, np.eye(n))
    lo, hi = _core.expm_centered(M.lo.ravel(), M.hi.ravel(), n, times)
    shape = (times.size, n, n)
    return lo.reshape(shape), hi.reshape(shape)


@nearest_rounding
def function_family(
    f: Callable[[Sequence[Any]], Any], lo: ArrayLike, hi: ArrayLike
) -> ParametricMatrix:
    """The family A(p) = f(p) for p in the box [lo, hi], from a user function.

    ``f`` takes the d parameters and returns an (n, n) nested sequence (or
    array) of entries. It runs once, on tracer objects that record its
    arithmetic as an expression tape (:mod:`ivexpm._tape`), so it may use
    ``+ - * /``, integer powers (``p[0] ** 2``), ``.sqr()``, ``.sqrt()`` and
    constants, but not the parameters' values (no comparisons or branches on
    them). The core then evaluates the tape rigorously wherever the family is
    needed: the box enclosure, the first and second derivatives over the box
    (hyper-dual numbers), and the matrices and slopes at the box's vertices,
    face centres and sampled points.

    The damped oscillator with uncertain stiffness k and damping c:

    >>> from ivexpm import expm
    >>> f = lambda p: [[0.0, 1.0], [-p[0], -p[1]]]
    >>> fam = function_family(f, [3.9, 0.9], [4.1, 1.1])
    >>> lo, hi = enclose(fam, np.array([1.0]), np.eye(2))
    >>> E = expm(np.array([[0.0, 1.0], [-4.0, -1.0]]), 1.0).mid
    >>> bool((lo[0] <= E).all() and (E <= hi[0]).all())
    True
    """
    plo, phi = _box(lo, hi)
    rec, params = _tape.recorder(plo.size)
    cells = _cells(f, params, "f(box)", "on the box")
    return tape_family(_tape.finish(rec, cells), len(cells), plo, phi)


def tape_family(tape: _core.Tape, n: int, plo: FloatArray, phi: FloatArray) -> ParametricMatrix:
    """The family of an n x n matrix whose entries, row by row, are the outputs
    of ``tape`` (:mod:`ivexpm._tape`), over the box [plo, phi]."""
    d = plo.size
    centre, radius = centre_radius(plo, phi)

    def matrices(lo: FloatArray, hi: FloatArray) -> IntervalMatrix:
        return IntervalMatrix._trusted(lo.reshape(-1, n, n), hi.reshape(-1, n, n))

    def slopes(lo: FloatArray, hi: FloatArray) -> list[IntervalMatrix]:
        # (P, n n, d) partials: one (P, n, n) matrix per parameter.
        return [matrices(lo[:, :, j], hi[:, :, j]) for j in range(d)]

    def evaluate(call: Callable[[], Any], where: str) -> Any:
        try:
            return call()
        except ValueError as exc:
            raise ValueError(
                f"f could not be evaluated {where} ({exc}): f must be defined on the whole"
                " box, and is singular there or outside its domain (a division by an interval"
                " that contains zero, or the square root of a negative number)"
            ) from exc

    # Each entry over the box, tightened by monotonicity where its partial
    # derivatives have fixed signs (the core's Tape::monotone).
    lo_box, hi_box = evaluate(lambda: tape.monotone(plo, phi), "on the box")
    box = matrices(lo_box, hi_box)[0]
    if not box.is_bounded:
        # Every bound below would be infinite, and f is not even defined at
        # the points where a denominator vanishes: refuse, and say where.
        i, j = np.argwhere(~(np.isfinite(box.lo) & np.isfinite(box.hi)))[0]
        raise ValueError(
            f"f is singular on the box: f(box)[{i}, {j}] = [{box.lo[i, j]}, {box.hi[i, j]}]"
            " is unbounded (a division by an interval that contains zero, or an"
            " overflow); f must be finite on the whole box"
        )
    # Derivatives over the box: hyper-dual numbers on the tape.
    _, (glo, ghi), (hlo, hhi) = evaluate(lambda: tape.hyperduals(plo, phi), "on the box")
    derivatives = [m[0] for m in slopes(glo[None], ghi[None])]
    second = {
        (j, k): matrices(hlo[:, p], hhi[:, p])[0]
        for p, (j, k) in enumerate((j, k) for j in range(d) for k in range(j, d))
    }
    choices = np.stack([plo, centre, phi])

    def points_of(keys: FloatArray) -> FloatArray:
        return np.ascontiguousarray(choices[keys.astype(np.intp) + 1, np.arange(d)])

    def at_values(values: FloatArray) -> IntervalMatrix:
        v = np.ascontiguousarray(values, dtype=np.float64)
        return matrices(*evaluate(lambda: tape.intervals(v, v), "at points of the box"))

    def derivatives_at(keys: FloatArray) -> Sequence[IntervalMatrix]:
        v = points_of(np.atleast_2d(keys))
        _, (lo_, hi_) = evaluate(lambda: tape.gradients(v, v), "at points of the box")
        return slopes(lo_, hi_)

    def at(keys: FloatArray) -> IntervalMatrix:
        return at_values(points_of(np.atleast_2d(keys)))

    def split(k: int) -> tuple[ParametricMatrix, ParametricMatrix]:
        left_hi, right_lo = phi.copy(), plo.copy()
        left_hi[k] = right_lo[k] = centre[k]
        return tape_family(tape, n, plo, left_hi), tape_family(tape, n, right_lo, phi)

    def floats_at(values: FloatArray) -> FloatArray:
        v = np.ascontiguousarray(values, dtype=np.float64)
        with np.errstate(all="ignore"):
            return np.asarray(tape.floats(v)).reshape(-1, n, n)

    return ParametricMatrix(
        lambda: (box, derivatives),
        radius,
        at,
        split,
        [m[0] for m in derivatives_at(np.zeros((1, d)))],
        second,
        derivatives_at,
        (plo, centre, phi),
        at_values,
        floats_at,
        tape,
    )


def _cells(
    f: Callable[[Sequence[Any]], Any],
    args: Sequence[Any],
    what: str,
    where: str,
    size: int | None = None,
) -> list[list[Any]]:
    """f(args) as a square list of lists (of ``size`` rows, if given) of numbers or
    interval expressions, with an error naming f and the cell otherwise.

    ``what`` names the call in messages ("f(box)"), ``where`` says where f was
    evaluated ("on the box", "at p = [...]").
    """
    try:
        out = f(list(args))
    except (ZeroDivisionError, ValueError) as exc:
        # The core refuses a division by [0, 0] (its result is empty): f is
        # singular at this point of the box.
        raise ValueError(
            f"f could not be evaluated {where} ({exc}): f must be defined on the whole"
            " box, and is singular there or outside its domain (a division by an interval"
            " that contains zero, or the square root of a negative number)"
        ) from exc
    try:
        rows = [list(row) for row in out]
    except TypeError:
        raise TypeError(f"{what} must return an (n, n) nested sequence") from None
    n = len(rows)
    if n == 0 or any(len(row) != n for row in rows):
        raise ValueError(f"{what} must return a square (n, n) matrix, got {n} rows")
    if size is not None and n != size:
        raise ValueError(f"{what} returned {n} rows {where}, but {size} on the box")
    for i, row in enumerate(rows):
        for j, x in enumerate(row):
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, _CELL_TYPES):
                raise TypeError(
                    f"{what}[{i}, {j}] is a {type(x).__name__} ({x!r:.40}), not a number:"
                    " f must return real numbers, or expressions in p built with + - * /"
                )
            if isinstance(x, (int, np.integer)):
                real(x, f"{what}[{i}, {j}]")  # ValueError for an int beyond the floats
    return rows


# What a cell of f's matrix may be: a constant, or an expression in p evaluated
# on intervals or on (hyper-)dual numbers.
_CELL_TYPES = (Interval, _tape.Expr, int, float, np.integer, np.floating)


def _box(lo: ArrayLike, hi: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """A family's parameter box as two flat float arrays, finite, with lo <= hi."""
    plo = as_float_array(lo, "lo").reshape(-1)
    phi = as_float_array(hi, "hi").reshape(-1)
    if plo.shape != phi.shape or plo.size == 0:
        raise ValueError(
            f"lo and hi need the same number of entries (> 0), got {plo.size} and {phi.size}"
        )
    for name, arr in (("lo", plo), ("hi", phi)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(f"the box must be finite: {name}[{bad[0]}] = {arr[bad[0]]}")
    bad = np.flatnonzero(plo > phi)
    if bad.size:
        k = bad[0]
        raise ValueError(f"the box needs lo <= hi: lo[{k}] = {plo[k]} > hi[{k}] = {phi[k]}")
    return plo, phi


def centre_radius(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The centre c of the box [lo, hi] and a radius r >= max(hi - c, c - lo).

    The centre is the core's midpoint, a float inside [lo, hi] even where
    lo + hi overflows (0.5 * (lo + hi) is inf for [1e308, 1.7e308]); it equals
    0.5 * (lo + hi) wherever that is finite. hi - c and c - lo are at most
    about half the width, so they cannot overflow, and the radius is rounded
    up past them.

    >>> c, r = centre_radius(np.array([1e308]), np.array([1.7e308]))
    >>> float(c[0]), bool(c[0] - r[0] <= 1e308 and 1.7e308 <= c[0] + r[0])
    (1.35e+308, True)
    """
    centre, _ = _core.midrad(
        np.ascontiguousarray(lo, dtype=np.float64), np.ascontiguousarray(hi, dtype=np.float64)
    )
    return centre, _up(np.maximum(hi - centre, centre - lo))


@nearest_rounding
def affine_family(
    A0: ArrayLike, terms: Sequence[ArrayLike], lo: ArrayLike, hi: ArrayLike
) -> ParametricMatrix:
    """The family A(p) = A0 + sum_k p_k A_k for p in the box [lo, hi].

    ``A0`` and each ``A_k`` are float (n, n) arrays; ``lo`` and ``hi`` give
    the box, one entry per term.

    The damped oscillator with an uncertain stiffness, k in 4 + [-0.1, 0.1]:

    >>> from ivexpm import expm
    >>> A0 = [[0.0, 1.0], [-4.0, -1.0]]
    >>> fam = affine_family(A0, [[[0, 0], [-1, 0]]], [-0.1], [0.1])
    >>> lo, hi = enclose(fam, np.array([1.0]), np.eye(2))
    >>> E0 = expm(np.array(A0), 1.0).mid     # the centre lies inside
    >>> bool((lo[0] <= E0).all() and (E0 <= hi[0]).all()), lo.shape
    (True, (1, 2, 2))
    """
    # as_float_array refuses complex, string and object arrays with a TypeError
    # (np.asarray(..., float) would drop an imaginary part with only a warning).
    a0 = as_float_array(A0, "A0")
    if isinstance(terms, (str, bytes)) or not hasattr(terms, "__iter__"):
        raise TypeError(f"terms must be a sequence of arrays, got {type(terms).__name__}")
    mats = [as_float_array(m, f"terms[{k}]") for k, m in enumerate(terms)]
    if a0.ndim != 2 or a0.shape[0] != a0.shape[1]:
        raise ValueError(f"A0 must be a square matrix, got shape {a0.shape}")
    for name, m in (("A0", a0), *((f"terms[{k}]", m) for k, m in enumerate(mats))):
        if m.shape != a0.shape:
            raise ValueError(f"{name} must have the shape of A0, {a0.shape}, got {m.shape}")
        bad = np.argwhere(~np.isfinite(m))
        if bad.size:
            raise ValueError(f"{name}{entry(tuple(bad[0]))} = {m[tuple(bad[0])]} is not finite")
    plo, phi = _box(lo, hi)
    if plo.shape != (len(mats),):
        raise ValueError(f"lo and hi need one entry per term ({len(mats)}), got {plo.size}")
    centre, radius = centre_radius(plo, phi)
    A0_I = IntervalMatrix(a0)
    terms_I = [IntervalMatrix(m) for m in mats]

    def combine(values: Sequence[Interval]) -> IntervalMatrix:
        out = A0_I
        for Ak, v in zip(terms_I, values):
            out = out + Ak * v
        return out

    box = combine([Interval(a, b) for a, b in zip(plo, phi)])
    choices = np.stack([plo, centre, phi])

    def at(keys: FloatArray) -> IntervalMatrix:
        return stack(
            [
                combine([Interval(float(choices[int(k) + 1, j])) for j, k in enumerate(key)])
                for key in keys
            ]
        )

    def split(k: int) -> tuple[ParametricMatrix, ParametricMatrix]:
        a, b, m = plo.copy(), phi.copy(), centre[k]
        left_hi, right_lo = phi.copy(), plo.copy()
        left_hi[k], right_lo[k] = m, m
        return affine_family(a0, mats, a, left_hi), affine_family(a0, mats, right_lo, b)

    def points(values: FloatArray) -> IntervalMatrix:
        # A0 + sum p_k A_k for a batch of p, each product and sum rounded outward.
        out = A0_I
        for Ak, v in zip(terms_I, values.T):
            out = out + Ak * IntervalMatrix(v[:, None, None])
        return out + IntervalMatrix(np.zeros((len(values), *a0.shape)))

    return ParametricMatrix(
        lambda: (box, terms_I),
        radius,
        at,
        split,
        terms_I,
        {},
        _constant(terms_I),
        (plo, centre, phi),
        points,
    )
