"""Design by intervals: requirements in, a guaranteed map of the feasible designs out.

The paper's design loop (its Fig. 2): the designer states requirements and the
ranges of the design parameters, and the ranges that cannot meet them are
pruned. :func:`pave` does it SIVIA-style. Each box of designs is simulated
over all it allows (its designs, their manufacturing tolerance and every
uncertain value) and each requirement is judged on that envelope, or, where
it is too loose, on the envelopes over the two halves of the uncertainty:

- *feasible*: every requirement is met by the whole envelope (or by both
  halves'), so by every design in the box, whatever its tolerance and the
  uncertain values;
- *infeasible*: some requirement is violated by the whole envelope (or by one
  half's), or by the envelope of the box's designs at one fixed uncertain
  value (the centre or a vertex of the uncertainty box). Then every design in
  the box fails it there;
- *undetermined* otherwise: the box is bisected along its widest side (in
  units of each design range) until it is smaller than ``eps``.

Requirements are judged at the scenario's times; the argument that each
verdict is rigorous is in docs/algorithms.md.

>>> from ivexpm.models import MacPherson
>>> snap = Scenario(x0=(0.1, 0.0, 0.0, 0.0), times=np.linspace(0.0, 3.0, 61))
>>> paving = pave(MacPherson, design={"cp": (500.0, 4000.0)}, uncertain={"ms": (490.0, 510.0)},
...               scenarios=[snap], requirements=[Settles("z_s", within=0.01, by=2.0)], eps=0.25)
>>> sorted(paving.fractions())
['feasible', 'infeasible', 'undetermined']
"""

from __future__ import annotations

import itertools
import math
import multiprocessing
import pickle
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm._progress import DecidedShare
from ivexpm._validate import as_float_array, count, flag, real
from ivexpm.inputs import Input, check_road
from ivexpm.paving import FEASIBLE, INFEASIBLE, UNDETERMINED, Paving
from ivexpm.verdict import REFINEMENTS, Evidence, Limits, judge, refine_times

FloatArray = NDArray[np.float64]

# A requirement's verdict on an envelope: met by every parameter in its box,
# violated by every parameter, or neither.
MET, VIOLATED = 1, -1
# The scenario's default times: 0 to 5 s in steps of 20 ms.
DEFAULT_TIMES = np.linspace(0.0, 5.0, 251)
# simulate's settings for a box, tried in turn while a requirement is left
# undetermined: no inner bounds (pave does not use them); first without the
# Taylor models, then with them on at most 8 pieces of the box. On the
# suspension example the first takes about 55 ms and settles the snap's
# requirements; the second, 0.3-0.5 s, is what bounds the body's
# acceleration within its limit (2.5 m/s² against 56 without the models).
SIMULATE_TIERS: tuple[dict[str, Any], ...] = (
    {"inner": False, "taylor_levels": 0, "taylor_pieces": 1},
    {"inner": False, "taylor_levels": 1, "taylor_pieces": 8},
)
# How many times the feasibility test may halve the uncertainty box for a
# requirement that its envelope over the whole box leaves open (each level
# can double that requirement's simulations).
UNCERTAIN_SPLITS = 1
# The largest ``uncertain_splits`` accepted: 2^6 pieces of the uncertainty box.
UNCERTAIN_SPLITS_LIMIT = 6
# How many parts the guide's floating-point simulations cut each step of a
# scenario into, so that what they choose sees the peaks between grid times.
GUIDE_SUBSTEPS = 8
# The most box evaluations a paving may take: about 2^20 for eps = 2^-10 in 2-D.
MAX_BOXES = 1_000_000


# -- requirements ---------------------------------------------------------------
class Requirement(Protocol):
    """A requirement on one output over a window of time: ``band`` gives the
    band lo(t) <= y(t) <= hi(t) it asks for over the scenario's times
    (:class:`ivexpm.verdict.Limits`), from which :func:`pave` judges it over
    continuous time; ``holds`` and ``margin`` judge one trajectory (for checks
    by sampling)."""

    @property
    def output(self) -> str: ...

    @property
    def scenario(self) -> str | None: ...

    def band(self, grid: FloatArray) -> Limits: ...

    def verdict(
        self,
        times: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        seg_lo: FloatArray | None = None,
        seg_hi: FloatArray | None = None,
    ) -> int: ...

    def holds(self, times: FloatArray, y: FloatArray, grid: FloatArray | None = None) -> bool: ...

    def margin(self, times: FloatArray, y: FloatArray, grid: FloatArray | None = None) -> float: ...


def _positive(name: str, value: object) -> float:
    v = real(value, name)
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{name} must be a finite number > 0, got {v}")
    return v


def _name(value: object, what: str) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{what} must be an output's name (str), got {type(value).__name__}")
    return value


def _window(value: object) -> tuple[float, float]:
    """``during`` as a (t0, t1) pair of times with t0 <= t1."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"during must be a (t0, t1) pair of times, got {value!r}")
    if len(value) != 2:
        raise ValueError(f"during must be a (t0, t1) pair of times, got {value!r}")
    t0, t1 = (real(v, "during") for v in value)
    if not t0 <= t1:
        raise ValueError(f"during must be (t0, t1) with t0 <= t1, got {value!r}")
    return t0, t1


class _Banded:
    """What every requirement here shares: a band (``limits``) over a window of
    time (``window``), judged by :mod:`ivexpm.verdict`."""

    @property
    def window(self) -> tuple[float, float]:
        return (-math.inf, math.inf)

    def limits(self, grid: FloatArray) -> tuple[FloatArray, FloatArray]:
        raise NotImplementedError

    def scale(self, lo: FloatArray, hi: FloatArray) -> float:
        """What a margin is relative to: the band's largest finite bound."""
        finite = np.abs(np.r_[lo, hi])
        return float(finite[np.isfinite(finite)].max(initial=0.0)) or 1.0

    def band(self, grid: FloatArray) -> Limits:
        """The band over ``grid`` (the scenario's times), within its window."""
        grid = np.asarray(grid, dtype=np.float64)
        lo, hi = self.limits(grid)
        t0, t1 = self.window
        return Limits(grid, lo, hi, max(t0, float(grid[0])), min(t1, float(grid[-1])))

    def verdict(
        self,
        times: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        seg_lo: FloatArray | None = None,
        seg_hi: FloatArray | None = None,
    ) -> int:
        """MET, VIOLATED or UNDETERMINED for bounds ``lo``, ``hi`` at ``times``
        (the scenario's) and, if given, over the segments between them: over
        continuous time with segments, at the times alone without."""
        times = np.asarray(times, dtype=np.float64)
        ev = Evidence.at(times, np.asarray(lo), np.asarray(hi))
        if seg_lo is not None and seg_hi is not None:
            ev = ev.with_segments(np.asarray(seg_lo), np.asarray(seg_hi))
        return judge(self.band(times), ev)[0]

    def _exact(self, times: FloatArray, grid: FloatArray | None) -> tuple[Any, ...]:
        times = np.asarray(times, dtype=np.float64)
        band = self.band(times if grid is None else np.asarray(grid, dtype=np.float64))
        return (band.window_mask(times), *band.exact_at(times), band)

    def holds(self, times: FloatArray, y: FloatArray, grid: FloatArray | None = None) -> bool:
        """Whether one trajectory ``y`` at ``times`` keeps to the band; ``grid``
        is the scenario's times where they differ (a finer check)."""
        w, b_lo, b_hi, _ = self._exact(times, grid)
        y = np.asarray(y)
        return bool((~w | ((y >= b_lo) & (y <= b_hi))).all())

    def margin(self, times: FloatArray, y: FloatArray, grid: FloatArray | None = None) -> float:
        """How far one trajectory leaves the band, relative to the band's scale
        (> 0: violated); -inf when no time lies in the window."""
        w, b_lo, b_hi, band = self._exact(times, grid)
        with np.errstate(invalid="ignore"):
            out = np.maximum(b_lo - np.asarray(y), np.asarray(y) - b_hi)[w]
        return float(out.max() / self.scale(band.lo, band.hi)) if out.size else -math.inf


@dataclass(frozen=True)
class Peak(_Banded):
    """|y(t)| <= limit for every t in ``during`` (default: the scenario's whole
    time span), between grid times too (see :func:`pave`).

    >>> Peak("susp_travel", 0.05).verdict(np.array([0.0, 1.0]), np.array([-0.01, -0.02]),
    ...                                    np.array([0.01, 0.03]))
    1
    """

    output: str
    limit: float
    during: tuple[float, float] | None = None
    scenario: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "output", _name(self.output, "output"))
        object.__setattr__(self, "limit", _positive("limit", self.limit))
        if self.during is not None:
            object.__setattr__(self, "during", _window(self.during))

    @property
    def window(self) -> tuple[float, float]:
        return (-math.inf, math.inf) if self.during is None else self.during

    def limits(self, grid: FloatArray) -> tuple[FloatArray, FloatArray]:
        return np.full(grid.shape, -self.limit), np.full(grid.shape, self.limit)

    def scale(self, lo: FloatArray, hi: FloatArray) -> float:
        return self.limit


@dataclass(frozen=True)
class Settles(_Banded):
    """|y(t)| <= within for every time t >= by of the scenario, between grid
    times too."""

    output: str
    within: float
    by: float
    scenario: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "output", _name(self.output, "output"))
        object.__setattr__(self, "within", _positive("within", self.within))
        by = real(self.by, "by")
        if not (by >= 0 and math.isfinite(by)):
            raise ValueError(f"by must be a finite time >= 0, got {by}")
        object.__setattr__(self, "by", by)

    @property
    def window(self) -> tuple[float, float]:
        return (self.by, math.inf)

    def limits(self, grid: FloatArray) -> tuple[FloatArray, FloatArray]:
        return np.full(grid.shape, -self.within), np.full(grid.shape, self.within)

    def scale(self, lo: FloatArray, hi: FloatArray) -> float:
        return self.within


@dataclass(frozen=True)
class Band(_Banded):
    """lo(t) <= y(t) <= hi(t): arrays over the scenario's times (or scalars), or
    callables of them; NaN or an infinite bound leaves a time unconstrained on
    that side. Between two grid times the band runs linearly, and a side left
    unconstrained at either end of the step is unconstrained inside it."""

    output: str
    lo: ArrayLike | Callable[[FloatArray], ArrayLike] | None = None
    hi: ArrayLike | Callable[[FloatArray], ArrayLike] | None = None
    scenario: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "output", _name(self.output, "output"))
        if self.lo is None and self.hi is None:
            raise ValueError("a Band needs lo, hi or both")

    def limits(self, grid: FloatArray) -> tuple[FloatArray, FloatArray]:
        out = []
        for side, value, fill in (("lo", self.lo, -np.inf), ("hi", self.hi, np.inf)):
            if value is None:
                out.append(np.full(grid.shape, fill))
                continue
            v = as_float_array(value(grid) if callable(value) else value, f"Band.{side}")
            if v.shape not in ((), grid.shape):
                raise ValueError(
                    f"Band.{side} must be a number or hold one value per time of the"
                    f" scenario ({grid.size}), got shape {v.shape}"
                )
            arr = np.broadcast_to(v, grid.shape).astype(np.float64)
            out.append(np.where(np.isnan(arr), fill, arr))
        return out[0], out[1]


@dataclass(frozen=True)
class Scenario:
    """One experiment every design must pass: an initial state, a road, times.

    ``times`` are checked as :func:`ivexpm.simulate`'s: at most
    :data:`ivexpm.simulation.MAX_TIMES` of them, else ``ValueError``.
    """

    x0: ArrayLike | None = None
    road: Input | None = None
    times: ArrayLike | None = None
    name: str = ""

    def __post_init__(self) -> None:
        from ivexpm.simulation import check_times

        object.__setattr__(self, "road", check_road(self.road))
        t = check_times(DEFAULT_TIMES if self.times is None else self.times)
        t.setflags(write=False)
        object.__setattr__(self, "times", t)
        if self.x0 is not None:
            x = as_float_array(self.x0, "x0").copy()
            x.setflags(write=False)
            object.__setattr__(self, "x0", x)


# -- the problem ----------------------------------------------------------------
def _float_down(x: Fraction) -> float:
    """The largest float <= x."""
    f = float(x)
    return f if Fraction(f) <= x else math.nextafter(f, -math.inf)


def _float_up(x: Fraction) -> float:
    """The smallest float >= x."""
    f = float(x)
    return f if Fraction(f) >= x else math.nextafter(f, math.inf)


def _finer(grid: FloatArray, substeps: int) -> FloatArray:
    """``grid`` with every step cut into ``substeps`` equal parts."""
    if grid.size < 2:
        return grid
    frac = np.arange(substeps) / substeps
    inner = grid[:-1, None] + np.diff(grid)[:, None] * frac[None, :]
    return np.unique(np.r_[inner.ravel(), grid[-1]])


@dataclass(frozen=True)
class _Problem:
    """Everything a box evaluation needs; picklable, so that Dask can ship it."""

    model: Callable[..., Any]
    design: dict[str, tuple[float, float]]
    uncertain: dict[str, tuple[float, float]]
    tolerance: dict[str, float]
    scenarios: tuple[Scenario, ...]
    requirements: tuple[tuple[Requirement, ...], ...]  # per scenario
    tiers: tuple[dict[str, Any], ...] = SIMULATE_TIERS
    uncertain_splits: int = UNCERTAIN_SPLITS
    grid_only: bool = False

    @property
    def names(self) -> tuple[str, ...]:
        """The design axes, in the order of the ``design`` keys."""
        return tuple(self.design)

    def fixed_points(self) -> list[dict[str, float]]:
        """The uncertain values the infeasibility test tries: the centre first,
        then the vertices."""
        if not self.uncertain:
            return [{}]
        centre = {k: 0.5 * (a + b) for k, (a, b) in self.uncertain.items()}
        corners = [
            dict(zip(self.uncertain, c)) for c in itertools.product(*self.uncertain.values())
        ]
        return [centre, *corners]

    def realised(self, box: FloatArray) -> dict[str, tuple[float, float]]:
        """The parameter ranges a design box realises: each design value d moves
        to d ± tolerance |d|, so [lo - tol |lo|, hi + tol |hi|], rounded outward
        (computed exactly, then to the next float outside)."""
        out = {}
        for k, (a, b) in zip(self.names, box):
            tol = Fraction(self.tolerance.get(k, 0.0))
            lo, hi = Fraction(float(a)), Fraction(float(b))
            out[k] = (_float_down(lo - tol * abs(lo)), _float_up(hi + tol * abs(hi)))
        return out

    def envelope(
        self,
        params: Mapping[str, Any],
        reqs: Sequence[Requirement],
        s: int,
        times: FloatArray | None = None,
        **how: Any,
    ) -> Any:
        """Scenario s simulated over ``params`` at its times (or ``times``), with
        the outputs ``reqs`` read, and its tube unless the verdicts are grid-only."""
        from ivexpm.simulation import simulate

        sc = self.scenarios[s]
        return simulate(
            self.model(**params),
            sc.times if times is None else times,
            x0=sc.x0,
            road=sc.road,
            outputs=sorted({r.output for r in reqs}),
            tube=not self.grid_only,
            **how,
        )

    def evidence(self, env: Any, r: Requirement) -> Evidence:
        """What ``env`` knows of the output ``r`` reads: its bounds at the times
        and, over continuous time, over the segments between them."""
        lo, hi = env.state(r.output)
        ev = Evidence.at(env.times, lo, hi)
        if self.grid_only:
            return ev
        j = env.column(r.output)
        return ev.with_segments(env.segment_lo[:, j], env.segment_hi[:, j])

    def judged(
        self, params: Mapping[str, Any], reqs: Sequence[Requirement], s: int, how: Mapping[str, Any]
    ) -> list[int]:
        """Each requirement's verdict over ``params`` with the settings ``how``.

        Over continuous time, segments whose tube leaves the band while the
        rest is met are cut into sub-steps (:func:`ivexpm.verdict.refine_times`)
        and simulated again, REFINEMENTS times at most, for all such
        requirements at once."""
        grid = np.asarray(self.scenarios[s].times)
        env = self.envelope(params, reqs, s, **how)
        bands = [r.band(grid) for r in reqs]
        evs = [self.evidence(env, r) for r in reqs]
        got = [judge(b, e) for b, e in zip(bands, evs)]
        for _ in range(0 if self.grid_only else REFINEMENTS):
            todo = [i for i, (v, open_) in enumerate(got) if v == UNDETERMINED and open_.any()]
            parts = [refine_times(bands[i], evs[i], got[i][1]) for i in todo]
            if not todo or any(p.size == 0 for p in parts):
                break
            times = np.unique(np.concatenate(parts))
            finer = self.envelope(params, [reqs[i] for i in todo], s, times, **how)
            for i in todo:
                evs[i] = evs[i].refined(got[i][1], self.evidence(finer, reqs[i]))
                got[i] = judge(bands[i], evs[i])
        return [v for v, _ in got]

    def guide(self, designs: Mapping[str, float], reqs: Sequence[Requirement], s: int) -> Guide:
        """What floating-point simulations of the design ``designs`` at the
        fixed uncertain values say about ``reqs`` in scenario s."""
        from ivexpm.simulation import nominal_responses

        sc = self.scenarios[s]
        points = self.fixed_points()
        grid = np.asarray(sc.times)
        # Between grid times too, where the verdicts look.
        t = grid if self.grid_only else _finer(grid, GUIDE_SUBSTEPS)
        names, Y = nominal_responses(
            [self.model(**designs, **u) for u in points],
            t,
            x0=sc.x0,
            road=sc.road,
            outputs=sorted({r.output for r in reqs}),
        )
        # A trajectory that overflowed counts as failing: it can only choose a test.
        scores = [
            float(
                np.nan_to_num(
                    np.array([r.margin(t, y[:, names.index(r.output)], grid) for r in reqs]),
                    nan=np.inf,
                    posinf=np.inf,
                ).max()
            )
            for y in Y
        ]
        k = int(np.argmax(scores))
        effects = {}
        if self.uncertain:
            with np.errstate(invalid="ignore"):
                corners = np.array(scores[1:]).reshape((2,) * len(self.uncertain))
                for j, name in enumerate(self.uncertain):
                    step = np.abs(np.diff(corners, axis=j))
                    effects[name] = float(np.nan_to_num(step, posinf=0.0).mean())
        return Guide(points[k], scores[k], effects)

    def split_axis(self, params: Mapping[str, Any], effects: Mapping[str, float]) -> str | None:
        """The uncertain parameter along which ``params`` is halved next: the
        one whose share of its range, times its effect on the margin, is the
        largest (its relative width where no effect was measured)."""
        best, name = 0.0, None
        for k, (a, b) in self.uncertain.items():
            v = params.get(k)
            if not isinstance(v, tuple) or not v[0] < v[1]:
                continue
            share = (v[1] - v[0]) / (b - a)
            weight = effects.get(k) or (b - a) / max(abs(a), abs(b))
            if share * weight > best:
                best, name = share * weight, k
        return name

    def verdicts(
        self,
        params: Mapping[str, Any],
        reqs: Sequence[Requirement],
        s: int,
        guide: Guide | None = None,
        splits: int = 0,
        start: Sequence[int] | None = None,
    ) -> tuple[list[int], list[int]]:
        """(verdicts, steps): each requirement's verdict over ``params``, and
        the step that gave it (or left it open).

        Steps 0 to T - 1 are the tiers of settings, each rigorous, so a later
        one only serves the requirements an earlier one left open. Step T + j
        judges the two halves of the uncertainty box, whose own steps reach
        T - 1 + j (``splits`` levels of halving at most): met if met on both;
        violated if violated on one, which holds every design of ``params``
        and so shows that each of them fails somewhere. The half that holds
        the guide's worst value goes first, and the other serves only the
        requirements the first met (one left open there cannot be met).
        A requirement starts at ``start`` (a box's halves start where the box
        ended, since the earlier steps did not settle it on the larger set).
        """
        tiers = len(self.tiers)
        first = [0] * len(reqs) if start is None else list(start)
        axis = self.split_axis(params, guide.effects if guide else {}) if splits > 0 else None
        if axis is None:
            first = [min(f, tiers - 1) for f in first]
        out = [UNDETERMINED] * len(reqs)
        step = list(first)
        for k, how in enumerate(self.tiers):
            idx = [i for i, v in enumerate(out) if v == UNDETERMINED and first[i] <= k]
            if not idx:
                continue
            for i, v in zip(idx, self.judged(params, [reqs[i] for i in idx], s, how)):
                out[i], step[i] = v, k
            if VIOLATED in out:
                return out, step
        idx = [i for i, v in enumerate(out) if v == UNDETERMINED]
        if axis is None or not idx:
            return out, step
        a, b = params[axis]
        mid = 0.5 * (a + b)
        parts = [(a, mid), (mid, b)]
        if guide is not None and guide.worst.get(axis, a) > mid:
            parts.reverse()
        # The halves start one step below where the whole set stopped.
        half_start = {i: max(first[i], tiers) - 1 for i in idx}
        for n, part in enumerate(parts):
            got, reached = self.verdicts(
                {**params, axis: part},
                [reqs[i] for i in idx],
                s,
                guide,
                splits - 1,
                [half_start[i] for i in idx],
            )
            for i, v, r in zip(idx, got, reached):
                step[i] = max(step[i], r + 1) if n else r + 1
                # Met on the first half only is not met on the whole yet.
                out[i] = v if v == VIOLATED or n else UNDETERMINED
            if VIOLATED in got:
                return out, step
            idx = [i for i, v in zip(idx, got) if v == MET]
            if not idx:
                break
        return out, step


@dataclass(frozen=True)
class Guide:
    """What the centre design's floating-point simulations at the fixed
    uncertain values say about a scenario's requirements: the value where it
    comes closest to failing them (``worst``), by how much (``margin``, > 0:
    it fails), and how much each uncertain parameter moves that margin across
    its range (``effects``, the mean change between vertices that differ in it
    only). It only chooses which rigorous test runs, where, and how the
    uncertainty box is split."""

    worst: dict[str, float]
    margin: float
    effects: dict[str, float]


@dataclass(frozen=True)
class Memo:
    """What a box passes on to its halves: the requirements it met, as
    (scenario, index) pairs, which hold on every box inside it (a subset of
    its parameter set), and for the others the step of
    :meth:`_Problem.verdicts` at which the box left them open, where the
    halves start."""

    met: frozenset[tuple[int, int]] = frozenset()
    steps: tuple[tuple[tuple[int, int], int], ...] = ()


def evaluate(problem: _Problem, box: FloatArray, memo: Memo = Memo()) -> tuple[int, Memo]:
    """(FEASIBLE, INFEASIBLE or UNDETERMINED, what the box passes to its halves)
    for one design box, given the memo of a box containing it (module-level,
    so that a Dask worker can run it).

    The box's centre design is first simulated in floating point at the fixed
    uncertain values. Where it fails, the box cannot be feasible, and only the
    infeasibility test runs: every design of the box at the value where the
    centre fails worst. Where it passes everywhere, that test cannot succeed,
    and only the feasibility test runs. Either way the verdict comes from the
    rigorous envelopes alone.
    """
    designs = {k: (float(a), float(b)) for k, (a, b) in zip(problem.names, box)}
    centre = {k: 0.5 * (a + b) for k, (a, b) in designs.items()}
    done = set(memo.met)
    steps = dict(memo.steps)
    todo: list[tuple[int, list[int]]] = []
    failing: list[tuple[float, int, dict[str, float]]] = []
    guides: dict[int, Guide] = {}
    for s, reqs in enumerate(problem.requirements):
        idx = [i for i in range(len(reqs)) if (s, i) not in done]
        if idx:
            todo.append((s, idx))
            guides[s] = g = problem.guide(centre, [reqs[i] for i in idx], s)
            if g.margin > 0:
                failing.append((g.margin, s, g.worst))

    def memo_of() -> Memo:
        return Memo(frozenset(done), tuple(sorted(steps.items())))

    def judge(
        params: Mapping[str, Any], s: int, idx: list[int], splits: int, whole: bool
    ) -> list[int]:
        """The verdicts over ``params``; only over the ``whole`` parameter set
        of the box do they go into the memo (met at one fixed value is not met)."""
        reqs = [problem.requirements[s][i] for i in idx]
        start = [steps.get((s, i), 0) for i in idx]
        v, reached = problem.verdicts(params, reqs, s, guides[s], splits, start)
        if whole:
            for i, x, r in zip(idx, v, reached):
                if x == MET:
                    done.add((s, i))
                steps[(s, i)] = max(steps.get((s, i), 0), r)
        return v

    if failing:
        # A met requirement cannot fail at u, so only the open ones are tried.
        for _, s, u in sorted(failing, key=lambda f: -f[0]):
            if VIOLATED in judge({**u, **designs}, s, dict(todo)[s], 0, whole=False):
                return INFEASIBLE, memo_of()
        return UNDETERMINED, memo_of()
    everything = {**problem.uncertain, **problem.realised(box)}
    decided = True
    for s, idx in todo:
        v = judge(everything, s, idx, problem.uncertain_splits, whole=True)
        if VIOLATED in v:
            return INFEASIBLE, memo_of()
        decided = decided and all(x == MET for x in v)
    return (FEASIBLE if decided else UNDETERMINED), memo_of()


# -- the paving -----------------------------------------------------------------
def _ranges(name: str, given: Mapping[str, Any] | None) -> dict[str, tuple[float, float]]:
    if given is None:
        return {}
    if not isinstance(given, Mapping):
        raise TypeError(f"{name} must be a dict of name -> (lo, hi), got {type(given).__name__}")
    out = {}
    for k, v in given.items():
        if not isinstance(k, str):
            raise TypeError(f"{name} keys must be parameter names (str), got {k!r}")
        try:
            a, b = (real(x, f"{name}[{k!r}]") for x in v)
        except (TypeError, ValueError):
            raise TypeError(
                f"{name}[{k!r}] must be a (lo, hi) pair of numbers, got {v!r}"
            ) from None
        if not (math.isfinite(a) and math.isfinite(b) and a <= b):
            raise ValueError(f"{name}[{k!r}] must be finite with lo <= hi, got ({a}, {b})")
        out[k] = (a, b)
    return out


def _problem(
    model: Callable[..., Any],
    design: Mapping[str, Any],
    uncertain: Mapping[str, Any] | None,
    tolerance: Mapping[str, Any] | None,
    scenarios: Sequence[Scenario],
    requirements: Sequence[Requirement],
    options: Mapping[str, Any] | None,
    uncertain_splits: int = UNCERTAIN_SPLITS,
    grid_only: bool = False,
) -> _Problem:
    if not callable(model):
        raise TypeError(f"model must be callable (such as MacPherson), got {type(model).__name__}")
    box = _ranges("design", design)
    if not box:
        raise ValueError("design must name at least one parameter and its (lo, hi) range")
    for k, (a, b) in box.items():
        if not a < b:
            raise ValueError(f"design[{k!r}] must have lo < hi, got ({a}, {b})")
    unc = _ranges("uncertain", uncertain)
    both = set(box) & set(unc)
    if both:
        raise ValueError(f"{sorted(both)} are both design and uncertain parameters")
    tol: dict[str, float] = {}
    for k, v in (tolerance or {}).items():
        if k not in box:
            raise ValueError(f"tolerance[{k!r}]: {k!r} is not a design parameter")
        t = real(v, f"tolerance[{k!r}]")
        if not 0 <= t < 1:
            raise ValueError(f"tolerance[{k!r}] must be a fraction in [0, 1), got {t}")
        tol[k] = t
    scs = _sequence(scenarios, "scenarios", "Scenario")
    if not scs:
        raise ValueError("scenarios must hold at least one Scenario")
    for i, sc in enumerate(scs):
        if not isinstance(sc, Scenario):
            raise TypeError(f"scenarios[{i}] must be a Scenario, got {type(sc).__name__}")
    names = [sc.name for sc in scs]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise ValueError(
                f"scenarios[{i}] has the name {name!r} of scenarios[{names.index(name)}];"
                " give each scenario its own name"
            )
    reqs = _sequence(requirements, "requirements", "Peak, Settles or Band")
    if not reqs:
        raise ValueError("requirements must hold at least one requirement")
    per: list[list[Requirement]] = [[] for _ in scs]
    for i, r in enumerate(reqs):
        if not (hasattr(r, "band") and hasattr(r, "output") and hasattr(r, "scenario")):
            raise TypeError(f"requirements[{i}] must be a Peak, Settles or Band, got {r!r}")
        if r.scenario is None:
            targets = list(range(len(scs)))
        elif r.scenario in names:
            targets = [names.index(r.scenario)]
        else:
            raise ValueError(
                f"requirements[{i}] names scenario {r.scenario!r}; the scenarios are {names}"
            )
        for j in targets:
            _check_window(r, f"requirements[{i}]", scs[j], grid_only)
            per[j].append(r)
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(
            f"options must be a dict of simulate keywords, got {type(options).__name__}"
        )
    for key in options or {}:
        if key in PAVE_SETS:
            raise ValueError(
                f"options[{key!r}]: pave sets {key!r} itself (from the scenarios and requirements)"
            )
        if key not in _SIMULATE_KEYWORDS:
            raise ValueError(f"options[{key!r}] is not a keyword of ivexpm.simulate")
    tiers = tuple({**how, **dict(options or {})} for how in SIMULATE_TIERS)
    splits = count(uncertain_splits, "uncertain_splits", UNCERTAIN_SPLITS_LIMIT, minimum=0)
    return _Problem(
        model, box, unc, tol, scs, tuple(tuple(p) for p in per), tiers, splits, grid_only
    )


# The simulate keywords pave sets itself, which ``options`` may not.
PAVE_SETS = ("times", "x0", "road", "outputs", "tube", "progress")
_SIMULATE_KEYWORDS = (
    "method",
    "second_order",
    "splits",
    "taylor_levels",
    "taylor_pieces",
    "inner",
    "tol",
    "budget",
    "max_pieces",
    "modal",
)


def _sequence(value: object, name: str, what: str) -> tuple[Any, ...]:
    """A list or tuple (or other iterable that is not one item) as a tuple."""
    if isinstance(value, (str, bytes, Mapping, Scenario, _Banded)) or not isinstance(
        value, Iterable
    ):
        raise TypeError(
            f"{name} must be a list of {what}, got {type(value).__name__}"
            f" (put a single one in a list: [{type(value).__name__}(...)])"
        )
    return tuple(value)


def _check_window(r: Requirement, where: str, sc: Scenario, grid_only: bool) -> None:
    """A requirement's window must lie within its scenario's time span (an
    infinite end means "to the end"), and its band fit the scenario's times."""
    grid = np.asarray(sc.times)
    first, last = float(grid[0]), float(grid[-1])
    t0, t1 = getattr(r, "window", (-math.inf, math.inf))
    inside = (t0 == -math.inf or t0 >= first) and (t1 == math.inf or t1 <= last)
    if not (inside and t0 <= last and t1 >= first):
        raise ValueError(
            f"{where} ({r!r}) asks for times [{t0:g}, {t1:g}], outside scenario"
            f" {sc.name!r}'s time span [{first:g}, {last:g}]"
        )
    band = r.band(grid)  # raises for a band that does not fit the times
    if grid_only and not band.window_mask(grid).any():
        raise ValueError(
            f"{where} ({r!r}): no time of scenario {sc.name!r} lies in [{t0:g}, {t1:g}],"
            " so a grid-only verdict would check nothing"
        )


def pave(
    model: Callable[..., Any],
    design: Mapping[str, Any],
    uncertain: Mapping[str, Any] | None = None,
    tolerance: Mapping[str, Any] | None = None,
    scenarios: Sequence[Scenario] = (),
    requirements: Sequence[Requirement] = (),
    eps: float = 1.0 / 64,
    *,
    client: Any = None,
    workers: int | None = None,
    options: Mapping[str, Any] | None = None,
    uncertain_splits: int = UNCERTAIN_SPLITS,
    processes: bool = False,
    progress: bool = False,
    grid_only: bool = False,
) -> Paving:
    """Paves the design box into feasible, infeasible and undetermined boxes.

    Every requirement is judged over continuous time: at the scenario's times
    and, through the envelope's tube (:mod:`ivexpm.tube`), at every time
    between them (:mod:`ivexpm.verdict`). The grid sets how fine the verdicts
    are, not what they mean.

    Parameters
    ----------
    model : callable
        Builds the system from keyword parameters, such as
        :class:`~ivexpm.models.MacPherson`; a range is given as (lo, hi).
    design : dict of name -> (lo, hi)
        The ranges the designer chooses from; the paving's axes, in this order.
    uncertain : dict of name -> (lo, hi), optional
        Values every design must tolerate (a load, the paper's tolerances on
        parameters that are not designed).
    tolerance : dict of name -> float, optional
        The manufacturing tolerance of a design parameter, relative: the
        design value d is realised anywhere in d ± tolerance |d|.
    scenarios : sequence of Scenario
    requirements : sequence of Peak, Settles, Band
        Each on the scenario it names, or on every scenario.
    eps : float
        The smallest box, as a fraction of each design range, in (0, 1].
    client : dask.distributed.Client, optional
        Evaluates the boxes of each level as Dask futures. Without one they
        run on ``workers`` local threads (default 2).
    processes : bool
        Run the local workers as spawned processes instead, which escape the
        GIL (on the suspension example about 0.7x the time of threads). Like
        any multiprocessing, the calling script needs an
        ``if __name__ == "__main__":`` guard. Threads are used all the same for
        levels under :data:`PROCESS_MIN_BOXES` boxes and for problems that do
        not pickle (a ``Band`` with a lambda, a model defined in ``__main__``).
    options : dict, optional
        Keywords for :func:`ivexpm.simulate`, over each of :data:`SIMULATE_TIERS`.
    uncertain_splits : int
        Levels of bisection of the uncertainty box for a requirement that the
        envelope over all of it leaves open (default :data:`UNCERTAIN_SPLITS`,
        at most :data:`UNCERTAIN_SPLITS_LIMIT`; 0 turns it off).
    progress : bool
        A progress bar (with ``tqdm``) of the share of the design box decided,
        from 0 to 100 %, with the boxes evaluated so far.
    grid_only : bool
        Judge the requirements at the scenarios' times only, as if nothing
        happened between them (faster, and weaker: a peak between two grid
        times goes unseen). Every window must then hold a grid time.

    Raises
    ------
    ValueError
        For a requirement whose window lies outside its scenario's time span,
        a ``Band`` that does not fit the scenario's times, scenarios that share
        a name, ``options`` that set what pave sets, or a bad ``eps``.
    TypeError
        For arguments of the wrong type (``requirements`` or ``scenarios`` not
        in a list, a non-integer ``workers``).

    Strategy (docs/algorithms.md): breadth first, one level of bisection at a time, every box of a
    level evaluated at once (in parallel). What a box passes on to its halves
    is the set of requirements it met (they hold on any subset), so the halves
    simulate only the rest, and skip a scenario once all of its requirements
    are met. A design box's envelope over the whole uncertainty is judged
    first; a requirement it leaves open is judged again on halves of the
    uncertainty box, along the uncertain parameter that moves the centre
    design's margin most (``uncertain_splits``). Where the centre design
    fails, its designs are judged at the fixed uncertain value where it fails worst.
    """
    problem = _problem(
        model,
        design,
        uncertain,
        tolerance,
        scenarios,
        requirements,
        options,
        uncertain_splits,
        flag(grid_only, "grid_only"),
    )
    e = real(eps, "eps")
    if not 0 < e <= 1:
        raise ValueError(f"eps must lie in (0, 1], got {e}")
    progress = flag(progress, "progress")
    whole = np.array(list(problem.design.values()), dtype=np.float64)
    span = whole[:, 1] - whole[:, 0]
    run = _runner(client, workers, flag(processes, "processes"))
    found: dict[int, list[FloatArray]] = {FEASIBLE: [], INFEASIBLE: [], UNDETERMINED: []}
    level: list[tuple[FloatArray, Memo]] = [(whole, Memo())]
    evaluated = 0

    def is_final(box: FloatArray, v: int) -> bool:
        return v != UNDETERMINED or _halves(box, span, e) is None

    # Over the share of the volume decided, whose total is known from the start.
    bar = DecidedShare(whole, is_final, "pave", progress)
    try:
        while level:
            if evaluated + len(level) > MAX_BOXES:
                raise ValueError(
                    f"the paving would evaluate more than {MAX_BOXES} boxes; raise eps"
                )
            verdicts = run(problem, level, bar)
            evaluated += len(level)
            nxt = []
            for (box, _), (v, memo) in zip(level, verdicts):
                halves = None if v != UNDETERMINED else _halves(box, span, e)
                if halves is None:
                    found[v].append(box)
                    continue
                nxt += [(halves[0], memo), (halves[1], memo)]
            level = nxt
    finally:
        try:
            bar.close()
        finally:
            close = getattr(run, "close", None)
            if close is not None:
                close()

    def stacked(boxes: list[FloatArray]) -> FloatArray:
        if not boxes:
            return np.zeros((0, len(problem.names), 2))
        arr = np.stack(boxes)
        order = np.lexsort(arr.reshape(arr.shape[0], -1).T[::-1])
        return arr[order]

    return Paving(
        problem.names,
        whole,
        stacked(found[FEASIBLE]),
        stacked(found[INFEASIBLE]),
        stacked(found[UNDETERMINED]),
        eps=e,
        evaluated=evaluated,
    )


def _halves(box: FloatArray, span: FloatArray, eps: float) -> tuple[FloatArray, FloatArray] | None:
    """The two halves of ``box`` along its widest side (relative to ``span``),
    or None when it is no wider than ``eps`` or no side has a float strictly
    between its ends (a box one float wide cannot be halved)."""
    widths = (box[:, 1] - box[:, 0]) / span
    if widths.max() <= eps * (1 + 1e-12):
        return None
    for j in np.argsort(-widths, kind="stable"):
        mid = 0.5 * (box[j, 0] + box[j, 1])
        if box[j, 0] < mid < box[j, 1]:
            left, right = box.copy(), box.copy()
            left[j, 1] = right[j, 0] = mid
            return left, right
    return None


Level = list[tuple[FloatArray, Memo]]
Runner = Callable[[_Problem, Level, Any], list[tuple[int, Memo]]]


def _runner(client: Any, workers: int | None, processes: bool = False) -> Runner:
    """Evaluates a level's boxes: as Dask futures on ``client``, else locally."""
    if client is not None:
        if not (hasattr(client, "map") and hasattr(client, "gather")):
            raise TypeError(
                f"client must be a dask.distributed.Client, got {type(client).__name__}"
            )

        def on_dask(problem: _Problem, level: Level, bar: Any) -> list[tuple[int, Memo]]:
            from distributed import as_completed

            boxes, memos = [b for b, _ in level], [m for _, m in level]
            futures = client.map(evaluate, [problem] * len(boxes), boxes, memos, pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            out: list[tuple[int, Memo]] = [(UNDETERMINED, Memo())] * len(boxes)
            for fut, v in as_completed(futures, with_results=True):  # type: ignore[no-untyped-call]
                out[index[fut.key]] = (int(v[0]), v[1])
                bar.done(boxes[index[fut.key]], int(v[0]))
            return out

        return on_dask
    n = 2 if workers is None else count(workers, "workers", WORKERS_LIMIT, minimum=1)
    return _Local(n, processes)


# The most local workers pave accepts (threads or processes).
WORKERS_LIMIT = 256
# The fewest boxes in a level for which the local runner starts its worker
# processes: their start-up (about a second) is paid once per pave, so small
# pavings stay on threads.
PROCESS_MIN_BOXES = 16


class _Local:
    """Evaluates a level's boxes on ``n`` local workers: threads, or, with
    ``processes`` and a problem that pickles without naming ``__main__`` (a
    spawned process could not import it), processes, started once, when a
    level first has PROCESS_MIN_BOXES boxes. Processes escape the GIL that
    threads share in the Python parts of a simulation (docs/performance.md)."""

    def __init__(self, n: int, processes: bool = False) -> None:
        self.n = n
        self.pool: ProcessPoolExecutor | None = None
        self.portable: bool | None = None if processes else False

    def __call__(self, problem: _Problem, level: Level, bar: Any) -> list[tuple[int, Memo]]:
        if self.n == 1 or len(level) == 1:
            out = []
            for item in level:
                out.append(evaluate(problem, *item))
                bar.done(item[0], out[-1][0])
            return out
        pool = self._processes(problem) if len(level) >= PROCESS_MIN_BOXES else None
        if pool is None:

            def one(item: tuple[FloatArray, Memo]) -> tuple[int, Memo]:
                v = evaluate(problem, *item)
                bar.done(item[0], v[0])
                return v

            with ThreadPoolExecutor(self.n) as threads:
                return list(threads.map(one, level))
        futures = [pool.submit(evaluate, problem, box, memo) for box, memo in level]
        box_of = {f: box for f, (box, _) in zip(futures, level)}
        for f in as_completed(futures):
            bar.done(box_of[f], f.result()[0])
        return [f.result() for f in futures]

    def _processes(self, problem: _Problem) -> ProcessPoolExecutor | None:
        if self.portable is None:
            try:
                self.portable = b"__main__" not in pickle.dumps(problem)
            except Exception:  # lambdas, local functions: threads only
                self.portable = False
        if self.portable and self.pool is None:
            spawn = multiprocessing.get_context("spawn")  # fork would copy the core's threads
            self.pool = ProcessPoolExecutor(self.n, mp_context=spawn)
        return self.pool if self.portable else None

    def close(self) -> None:
        if self.pool is not None:
            # After an error or an interrupt the queued boxes are dropped, not run.
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None
