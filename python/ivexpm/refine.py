"""Anytime refinement of an envelope over pieces of the parameter box.

The tight method's models are local: on a wide box they lose the response's
shape, and the envelope is far wider than the true hull. Bisection restores
it, since on a small piece the models are accurate again, and the union of
the pieces' envelopes bounds the whole box. Bisecting everywhere would cost
2^d times per level, so the refinement works where it matters:

- Each (time, state) bound is compared with the certified inner bound
  (:mod:`ivexpm.inner`): once a piece's bound there lies within ``tol`` of
  the state's peak beyond it, the piece cannot be what keeps the envelope
  loose there, and it is not refined for that time.
- The piece with the largest excess is halved first (a best-first branch and
  bound), along the parameter that moves the response most over the piece
  (estimated in floating point from the piece's centre and faces).
- The halves are enclosed at the times where their parent still exceeded the
  tolerance only, and each keeps its parent's bound elsewhere (a half lies in
  its parent, so the parent's bound holds for it). Early times, where the
  response is still simple, stop needing pieces early.

It stops when every bound is within ``tol`` of the inner bound, or when the
budget (seconds or pieces) runs out. Each step only intersects guaranteed
bounds or replaces a piece by halves that cover it, so the envelope is
guaranteed whenever it stops, and never wider than the one it started from.
"""

from __future__ import annotations

import functools
import heapq
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ivexpm import tight
from ivexpm._progress import counter
from ivexpm.inner import float_trajectories, improve

FloatArray = NDArray[np.float64]
# Encloses a piece's response at some times: (lo, hi), each (k, n).
PieceBound = Callable[[tight.ParametricMatrix, FloatArray], tuple[FloatArray, FloatArray]]

# The default tolerance of simulate's refinement: a bound may exceed the inner
# bound by this share of the state's peak |x| over the run.
TOL = 0.01
# The default largest number of pieces: it bounds the run's work (each piece
# costs about one tight enclosure at the times it is refined for), and makes
# the result independent of the machine's speed, where a time budget is not.
MAX_PIECES = 64
# The times per bisection at which the halves are searched for point
# solutions beyond the inner bound: the parent's worst ones.
SEARCH_TIMES = 8
# Where the inner bound is empty for a whole state (the box does not move it),
# its peak is taken from the outer bound times this, so that it still counts.
_PEAK_FLOOR = 1e-300


@dataclass
class RefineInfo:
    """What a refinement did: the pieces it ended with, the enclosures it ran,
    the largest remaining excess over the inner bound (in units of the state's
    peak) and why it stopped: ``"tol"``, ``"pieces"``, ``"time"`` or
    ``"indivisible"`` (no piece left that bisection could shrink)."""

    pieces: int = 1
    enclosures: int = 0
    excess: float = 0.0
    stopped: str = "tol"
    seconds: float = 0.0


@dataclass(order=True)
class _Leaf:
    priority: float
    order: int
    family: tight.ParametricMatrix = field(compare=False)
    lo: FloatArray = field(compare=False)
    hi: FloatArray = field(compare=False)


def refine(
    family: tight.ParametricMatrix,
    times: FloatArray,
    x0: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    inner_lo: FloatArray,
    inner_hi: FloatArray,
    piece_bound: PieceBound,
    *,
    tol: float = TOL,
    budget: float | None = None,
    max_pieces: int = MAX_PIECES,
    progress: bool = False,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, RefineInfo]:
    """A tighter envelope (lo, hi), each (k, n), of the whole box: the union of
    bounds on pieces of it, best-first, until every bound is within ``tol`` of
    the state's peak beyond the inner bound, ``budget`` seconds have passed or
    ``max_pieces`` pieces exist. Returns it with the inner bounds, widened by
    point solutions inside the pieces, and a :class:`RefineInfo`.

    ``lo``/``hi`` are the whole box's guaranteed bounds, ``piece_bound`` gives
    a piece's bounds at a subset of the times, ``x0`` the (augmented) initial
    state that the float sensitivities use.
    """
    start = time.perf_counter()
    info = RefineInfo()
    peaks = _peaks(lo, hi, inner_lo, inner_hi)
    # A state whose certain values overflow has no finite peak to measure by:
    # any bound is within tolerance there.
    slack = np.where(np.isinf(peaks), np.inf, tol * np.where(np.isinf(peaks), 0.0, peaks))
    order = itertools.count()

    def excess(a: FloatArray, b: FloatArray) -> FloatArray:
        with np.errstate(invalid="ignore", over="ignore"):
            e = np.maximum(b - np.maximum(inner_hi, inner_lo), np.minimum(inner_lo, inner_hi) - a)
        # Where the inner bound is empty, compare with its own midpoint: the
        # outer bound must still shrink towards the point solutions.
        return np.where(np.isnan(e), np.inf, e)

    def overshoot(a: FloatArray, b: FloatArray) -> FloatArray:
        """(excess - slack) / slack: positive where a bound is not yet within tol."""
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            over = (excess(a, b) - slack) / np.where(slack > 0, slack, 1.0)
        # An infinite slack (an overflowing inner bound) accepts any bound; an
        # infinite excess over a finite one (inf - inf is NaN) accepts none.
        over = np.where(np.isinf(slack), -1.0, over)
        return np.where(np.isnan(over), np.inf, over)

    def leaf(fam: tight.ParametricMatrix, a: FloatArray, b: FloatArray) -> _Leaf:
        return _Leaf(-float(overshoot(a, b).max(initial=-np.inf)), next(order), fam, a, b)

    widths = _widths(family)
    inner_lo = inner_lo.copy()
    inner_hi = inner_hi.copy()
    heap = [leaf(family, lo.copy(), hi.copy())]
    done: list[_Leaf] = []
    bar = counter(max_pieces, "refine (pieces)", progress and heap[0].priority < 0)
    bar.update(1)
    while heap:
        worst = heapq.heappop(heap)
        # Priorities were set against the inner bounds of their time; those
        # only widen, so a stored priority can only overstate: rescore lazily.
        over = overshoot(worst.lo, worst.hi)
        priority = -float(over.max(initial=-np.inf))
        if priority > worst.priority:
            heapq.heappush(heap, _Leaf(priority, next(order), worst.family, worst.lo, worst.hi))
            continue
        if worst.priority >= 0:  # the worst piece is within tolerance: all are
            heap.append(worst)
            break
        if len(heap) + len(done) + 2 > max_pieces:
            info.stopped = "pieces"
            heap.append(worst)
            break
        if budget is not None and time.perf_counter() - start > budget:
            info.stopped = "time"
            heap.append(worst)
            break
        active: NDArray[np.bool_] = np.asarray((over > 0).any(axis=1))
        # The times where this piece exceeds the most: where its halves are
        # searched for point solutions beyond the inner bound.
        focus = np.zeros_like(active)
        focus[np.argsort(-over.max(axis=1))[:SEARCH_TIMES]] = True
        focus &= active
        j = _split_axis(worst.family, times[active], x0, lo.shape[1], widths)
        if j is None or worst.family.split is None:
            done.append(worst)  # nothing left to halve here
            continue
        # Both halves at once (the core releases the GIL); neither writes
        # shared state, and their inner bounds are merged afterwards.
        job = functools.partial(
            _enclose_half,
            parent=worst,
            active=active,
            focus=focus,
            times=times,
            x0=x0,
            n=lo.shape[1],
            inner=(inner_lo[focus], inner_hi[focus]),
            seed=info.enclosures,
            piece_bound=piece_bound,
        )
        for half, a, b, ilo, ihi in tight._parallel_map(job, worst.family.split(j)):
            inner_lo[focus] = np.minimum(inner_lo[focus], ilo)
            inner_hi[focus] = np.maximum(inner_hi[focus], ihi)
            info.enclosures += int(active.any())
            heapq.heappush(heap, leaf(half, a, b))
        bar.update(1)
        # The priority is (excess - tol peak) / (tol peak).
        bar.set_postfix_str(f"excess {(1 - heap[0].priority) * tol:.3g} of the peak")
    bar.close()
    leaves = heap + done
    if done and not heap:
        info.stopped = "indivisible"
    out_lo = np.min([f.lo for f in leaves], axis=0)
    out_hi = np.max([f.hi for f in leaves], axis=0)
    info.pieces = len(leaves)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = excess(out_lo, out_hi) / peaks
    info.excess = float(np.where(np.isnan(ratio), np.inf, ratio).max(initial=0.0))
    info.seconds = time.perf_counter() - start
    return out_lo, out_hi, inner_lo, inner_hi, info


def _enclose_half(
    half: tight.ParametricMatrix,
    *,
    parent: _Leaf,
    active: NDArray[np.bool_],
    focus: NDArray[np.bool_],
    times: FloatArray,
    x0: FloatArray,
    n: int,
    inner: tuple[FloatArray, FloatArray],
    seed: int,
    piece_bound: PieceBound,
) -> tuple[tight.ParametricMatrix, FloatArray, FloatArray, FloatArray, FloatArray]:
    """A half's bounds (its parent's, intersected with its own at the active
    times) and the inner bounds at the focus times, widened by point solutions
    inside the half."""
    a, b = parent.lo.copy(), parent.hi.copy()
    ilo, ihi = inner
    if focus.any() and half.points is not None and half.ends is not None:
        # Where an extreme lies in the half, the inner bound grows towards it
        # (the box-wide search may have stopped at another local extreme).
        ilo, ihi = improve(
            half.points,
            half.ends[0],
            half.ends[2],
            times[focus],
            x0,
            n,
            ilo,
            ihi,
            seed=seed,
            floats_at=half.float_points,
        )
    if active.any():
        plo, phi = piece_bound(half, times[active])
        a[active] = np.maximum(a[active], plo)
        b[active] = np.minimum(b[active], phi)
    return half, a, b, ilo, ihi


def _peaks(
    lo: FloatArray, hi: FloatArray, inner_lo: FloatArray, inner_hi: FloatArray
) -> FloatArray:
    """Each state's peak |x| over the run, (n,): from the inner bounds, values the
    response certainly takes, or from the outer ones where those are empty."""
    inner = np.maximum(np.abs(inner_lo), np.abs(inner_hi)).max(axis=0)
    outer = np.maximum(np.abs(lo), np.abs(hi))
    outer = np.where(np.isfinite(outer), outer, 0.0).max(axis=0)
    peaks: FloatArray = np.where(inner > 0, inner, np.maximum(outer, _PEAK_FLOOR))
    return peaks


def _widths(family: tight.ParametricMatrix) -> dict[int, float]:
    if family.ends is None:
        return {}
    lows, _, highs = family.ends
    # Half-widths: a full width can overflow where they do not.
    return {j: float(0.5 * highs[j] - 0.5 * lows[j]) for j in range(lows.size)}


def _split_axis(
    family: tight.ParametricMatrix,
    times: FloatArray,
    x0: FloatArray,
    n: int,
    widths: dict[int, float],
) -> int | None:
    """The parameter to halve: the widest relative to the whole box, and among
    equally wide ones the one that moves the response most over the piece at
    these times (the change between opposite face centres plus the curvature
    through the centre, summed over (time, state) with each state scaled by
    its size). None when no parameter can be halved."""
    if family.points is None or family.ends is None:
        return None
    lows, centre, highs = family.ends
    d = centre.size
    # Halves narrower than rounding would only repeat their parent.
    half = 0.5 * highs - 0.5 * lows
    halvable = [
        j
        for j in range(d)
        if lows[j] < centre[j] < highs[j] and half[j] > tight.MIN_PIECE_SHARE * abs(centre[j])
    ]
    if not halvable or times.size == 0:
        return halvable[0] if halvable else None
    pts = np.repeat(centre[None], 2 * d + 1, axis=0)
    for j in range(d):
        pts[1 + 2 * j, j] = lows[j]
        pts[2 + 2 * j, j] = highs[j]
    floats = family.float_points(pts) if family.float_points else family.points(pts).mid
    X = np.nan_to_num(float_trajectories(floats, times, x0)[..., :n])  # (2d+1, k, n)
    scale = np.abs(X[0]).max(axis=0) + 1e-300
    c = X[0]
    score = np.full(d, -1.0)
    for j in halvable:
        a, b = X[1 + 2 * j], X[2 + 2 * j]
        with np.errstate(all="ignore"):  # a float estimate; overflow only ranks
            moved = float(np.nan_to_num((np.abs(b - a) + np.abs(a + b - 2 * c)) / scale).sum())
        whole = widths.get(j, 0.0)
        relative = half[j] / whole if whole > 0 else 1.0
        # Relative widths are powers of two apart: they rank first.
        score[j] = np.log2(max(relative, 2.0**-1074)) * 1e6 + np.log1p(moved)
    return int(np.argmax(score))
