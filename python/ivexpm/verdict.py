"""Judging a band over continuous time from an envelope's points and its tube.

A requirement asks lo(t) <= y(t) <= hi(t) for every t of a window, not only
at the grid's times. An envelope bounds y at its times, and its tube
(:mod:`ivexpm.tube`) bounds y over each segment between two of them. So a
requirement is

- *met* when the bounds at every time of the window, and over every segment
  that meets the window, lie inside the band;
- *violated* when at some time of the window the bounds lie wholly outside it
  (a value every parameter produces there);
- *undetermined* otherwise.

A segment whose tube leaves the band while its end points do not is often
only loose (a step of 50 ms against a mode of 90 rad/s), so
:func:`refine_times` cuts such segments into sub-steps, where the envelope is
computed again: the grid sets the resolution of the verdict, never its
meaning.

The band is given at the grid's times (a requirement's ``limits``). Between
two of them it runs linearly, and a side left unconstrained at either end of
a step is unconstrained inside it. The tests below compare against the
stricter end of the step to show that a bound is inside (the linear band is
at least that wide) and against the looser end to show that it is outside,
so floating-point interpolation never enters a verdict.

>>> grid = np.array([0.0, 1.0, 2.0])
>>> band = Limits(grid, np.full(3, -1.0), np.full(3, 1.0), 0.0, np.inf)
>>> points = Evidence.at(grid, np.full(3, -0.5), np.full(3, 0.5))
>>> judge(band, points.with_segments(np.full(2, -0.9), np.full(2, 1.2)))[0]
0
>>> judge(band, points.with_segments(np.full(2, -0.9), np.full(2, 0.9)))[0]
1
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# Verdicts, as in ivexpm.design (MET, VIOLATED) and ivexpm.paving (UNDETERMINED).
MET, VIOLATED, UNDETERMINED = 1, -1, 0
# The fewest and the most sub-steps a segment left open is cut into, per
# refinement. Between them the count follows the tube's excess over its end
# points against the room the band leaves them: the tube's curvature term
# shrinks as the square of the step.
MIN_SUBSTEPS = 2
MAX_SUBSTEPS = 16
# Refinements of the segments a tube leaves open: 2 levels resolve a step into
# up to MAX_SUBSTEPS**2 = 256 sub-steps.
REFINEMENTS = 2
# The most sub-step times one refinement may ask for: beyond it the open
# segments stay open (the verdict is undetermined, never wrong).
MAX_REFINED_TIMES = 4096


@dataclass(frozen=True)
class Limits:
    """A band at the grid's times (``lo``, ``hi``; +-inf where a side is free)
    over the window [t0, t1] of those times."""

    grid: FloatArray
    lo: FloatArray
    hi: FloatArray
    t0: float
    t1: float

    def _ends(self, t: FloatArray) -> tuple[NDArray[np.intp], BoolArray, BoolArray]:
        """The grid step holding each time, and whether it is that step's left
        or right end exactly."""
        g = self.grid
        if g.size == 1:
            k = np.zeros(t.shape, dtype=np.intp)
            return k, np.ones(t.shape, dtype=bool), np.zeros(t.shape, dtype=bool)
        k = np.clip(np.searchsorted(g, t, side="right") - 1, 0, g.size - 2)
        return k, g[k] == t, g[k + 1] == t

    def _pick(self, t: FloatArray, strict: bool) -> tuple[FloatArray, FloatArray]:
        k, left, right = self._ends(t)
        if self.grid.size == 1:
            return self.lo[k], self.hi[k]
        a_lo, b_lo, a_hi, b_hi = self.lo[k], self.lo[k + 1], self.hi[k], self.hi[k + 1]
        inner_lo = np.maximum(a_lo, b_lo) if strict else np.minimum(a_lo, b_lo)
        inner_hi = np.minimum(a_hi, b_hi) if strict else np.maximum(a_hi, b_hi)
        lo = np.where(left, a_lo, np.where(right, b_lo, inner_lo))
        hi = np.where(left, a_hi, np.where(right, b_hi, inner_hi))
        return lo, hi

    def strict_at(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """A band inside the true one at each time (its exact value at a grid time)."""
        return self._pick(t, strict=True)

    def loose_at(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """A band containing the true one at each time."""
        return self._pick(t, strict=False)

    def strict_over(self, t_start: FloatArray) -> tuple[FloatArray, FloatArray]:
        """A band inside the true one over each segment starting at ``t_start``
        (a segment lies in one grid step)."""
        if self.grid.size == 1:
            return self.lo[:0], self.hi[:0]
        k = np.clip(np.searchsorted(self.grid, t_start, side="right") - 1, 0, self.grid.size - 2)
        return (
            np.maximum(self.lo[k], self.lo[k + 1]),
            np.minimum(self.hi[k], self.hi[k + 1]),
        )

    def exact_at(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The band itself at each time, linear between grid times (for checks by
        sampling; never for a verdict)."""
        k, left, right = self._ends(t)
        if self.grid.size == 1:
            return self.lo[k], self.hi[k]
        g = self.grid
        w = (t - g[k]) / (g[k + 1] - g[k])
        out = []
        for side, free in ((self.lo, -np.inf), (self.hi, np.inf)):
            a, b = side[k], side[k + 1]
            bounded = np.isfinite(a) & np.isfinite(b)
            with np.errstate(invalid="ignore"):
                v = np.where(bounded, (1.0 - w) * a + w * b, free)
            out.append(np.where(left, a, np.where(right, b, v)))
        return out[0], out[1]

    def window_mask(self, t: FloatArray) -> BoolArray:
        return (t >= self.t0) & (t <= self.t1)


@dataclass(frozen=True)
class Evidence:
    """Bounds of one output: at times ``t`` (``lo``, ``hi``) and over segments
    [``seg_t0``, ``seg_t1``] (``seg_lo``, ``seg_hi``, and ``end_lo``, ``end_hi``
    the hull of the bounds at their two ends)."""

    t: FloatArray
    lo: FloatArray
    hi: FloatArray
    seg_t0: FloatArray
    seg_t1: FloatArray
    seg_lo: FloatArray
    seg_hi: FloatArray
    end_lo: FloatArray
    end_hi: FloatArray

    @classmethod
    def at(cls, t: FloatArray, lo: FloatArray, hi: FloatArray) -> Evidence:
        """Bounds at points only (a grid-only verdict)."""
        empty = np.zeros(0)
        return cls(t, lo, hi, empty, empty, empty, empty, empty, empty)

    def with_segments(self, seg_lo: FloatArray, seg_hi: FloatArray) -> Evidence:
        """These points' consecutive segments, with their tube bounds."""
        lo, hi = self.lo, self.hi
        return Evidence(
            self.t,
            lo,
            hi,
            self.t[:-1],
            self.t[1:],
            seg_lo,
            seg_hi,
            np.minimum(lo[:-1], lo[1:]),
            np.maximum(hi[:-1], hi[1:]),
        )

    def refined(self, open_: BoolArray, finer: Evidence) -> Evidence:
        """The segments ``open_`` replaced by those of ``finer`` (computed at their
        sub-step times) that lie inside them; every point is kept."""
        a, b = self.seg_t0[open_], self.seg_t1[open_]
        order = np.argsort(a)
        a, b = a[order], b[order]
        s0, s1 = finer.seg_t0, finer.seg_t1
        i = np.minimum(np.searchsorted(b, s1, side="left"), max(b.size - 1, 0))
        inside = (a[i] <= s0) & (s1 <= b[i]) if b.size else np.zeros(s0.shape, dtype=bool)
        keep = ~open_

        def joined(name: str) -> FloatArray:
            mine, theirs = getattr(self, name), getattr(finer, name)
            if name in ("t", "lo", "hi"):
                return np.concatenate([mine, theirs])
            return np.concatenate([mine[keep], theirs[inside]])

        return Evidence(*(joined(f) for f in Evidence.__dataclass_fields__))


def judge(band: Limits, ev: Evidence) -> tuple[int, BoolArray]:
    """(verdict, open segments): MET, VIOLATED or UNDETERMINED, and, where the
    bounds at every time of the window keep to the band, the segments of
    ``ev`` that meet the window and whose tube leaves it (a refinement may
    settle them)."""
    in_p = band.window_mask(ev.t)
    l_lo, l_hi = band.loose_at(ev.t)
    if bool((in_p & ((ev.lo > l_hi) | (ev.hi < l_lo))).any()):
        return VIOLATED, np.zeros(ev.seg_t0.shape, dtype=bool)
    s_lo, s_hi = band.strict_at(ev.t)
    points_ok = bool((~in_p | ((ev.lo >= s_lo) & (ev.hi <= s_hi))).all())
    in_s = (ev.seg_t0 < band.t1) & (ev.seg_t1 > band.t0)
    g_lo, g_hi = band.strict_over(ev.seg_t0)
    open_ = in_s & ~((ev.seg_lo >= g_lo) & (ev.seg_hi <= g_hi))
    if not points_ok:
        # A time whose bounds straddle the band keeps it from being met, so
        # no refinement of the segments could settle it.
        return UNDETERMINED, np.zeros(open_.shape, dtype=bool)
    return (UNDETERMINED if open_.any() else MET), open_


def substeps(band: Limits, ev: Evidence, open_: BoolArray) -> NDArray[np.intp]:
    """How many parts each open segment is cut into: about the square root of
    twice its tube's excess over its end points against the room the band
    leaves them (the tube's curvature term falls as the step's square), within
    [MIN_SUBSTEPS, MAX_SUBSTEPS]."""
    g_lo, g_hi = band.strict_over(ev.seg_t0[open_])
    lo, hi = ev.end_lo[open_], ev.end_hi[open_]
    with np.errstate(divide="ignore", invalid="ignore"):
        need = np.maximum(
            (ev.seg_hi[open_] - hi) / (g_hi - hi), (lo - ev.seg_lo[open_]) / (lo - g_lo)
        )
    # A side the tube does not leave needs nothing (a negative ratio).
    need = np.maximum(np.nan_to_num(need, nan=np.inf, posinf=np.inf), 0.0)
    q = np.ceil(np.sqrt(2.0 * need))
    clipped = np.clip(np.nan_to_num(q, posinf=MAX_SUBSTEPS), MIN_SUBSTEPS, MAX_SUBSTEPS)
    out: NDArray[np.intp] = clipped.astype(np.intp)
    return out


def refine_times(band: Limits, ev: Evidence, open_: BoolArray) -> FloatArray:
    """The sub-step times that cut each open segment into equal parts
    (:func:`substeps`), ends included, sorted; empty when there are more than
    MAX_REFINED_TIMES."""
    a, b = ev.seg_t0[open_], ev.seg_t1[open_]
    q = substeps(band, ev, open_)
    if a.size == 0 or int((q + 1).sum()) > MAX_REFINED_TIMES:
        return np.zeros(0)
    parts = []
    for ai, bi, qi in zip(a, b, q):
        t = ai + (bi - ai) * (np.arange(qi + 1) / qi)
        t[0], t[-1] = ai, bi  # the ends exactly
        parts.append(t)
    return np.unique(np.concatenate(parts))
