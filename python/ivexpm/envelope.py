"""The result of an interval simulation: guaranteed bounds on each state over time."""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm._validate import as_float_array, real


@dataclass(frozen=True, eq=False)
class Envelope:
    """Bounds ``lo[k, i] <= x_i(t_k) <= hi[k, i]`` valid for every parameter in the box.

    Attributes
    ----------
    times : ndarray, shape (k,)
    lo, hi : ndarray, shape (k, n)
        Guaranteed bounds; ``-inf``/``inf`` where a scheme could not bound a state.
    nominal : ndarray, shape (k, n)
        The trajectory of the nominal (midpoint) system, for reference.
    states : tuple of str
        The column names, in order: the system's states, then the outputs
        that are not states (``simulate(..., outputs=...)``).
    method : str
        The exponential scheme used.
    tube : bool
        True when the envelope also bounds every time between the grid
        points (``simulate(..., tube=True)``); False when its bounds hold at
        the listed times only.
    segment_lo, segment_hi : ndarray, shape (k - 1, n), or None
        For a tube: bounds of x_i(t) for all t in [t_k, t_k+1], row k.
    inner_lo, inner_hi : ndarray, shape (k, n), or None
        Certified inner bounds (see :mod:`ivexpm.inner`): every value in
        ``[inner_lo, inner_hi]`` is taken by x_i(t_k) for some parameter in
        the box, so the true range lies between them and ``[lo, hi]``. Empty
        where ``inner_lo > inner_hi`` (a point box, or a state the box does
        not move). None when not computed.
    outputs : tuple of str
        The outputs asked for, by name (columns of the envelope; a state asked
        for is its own column). Empty when none were.
    """

    times: NDArray[np.float64]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    nominal: NDArray[np.float64]
    states: tuple[str, ...]
    method: str
    tube: bool = False
    segment_lo: NDArray[np.float64] | None = None
    segment_hi: NDArray[np.float64] | None = None
    inner_lo: NDArray[np.float64] | None = None
    inner_hi: NDArray[np.float64] | None = None
    outputs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        # The bounds are a guarantee: read-only copies, so that neither the
        # caller's arrays nor later writes can change them.
        for name in _ARRAYS:
            value = getattr(self, name)
            if value is not None:
                frozen = np.array(value, dtype=np.float64)
                frozen.setflags(write=False)
                object.__setattr__(self, name, frozen)
        for pair in (("segment_lo", "segment_hi"), ("inner_lo", "inner_hi")):
            a, b = (getattr(self, name) for name in pair)
            if (a is None) != (b is None):
                raise ValueError(f"{pair[0]} and {pair[1]} must be given together")
        object.__setattr__(self, "outputs", tuple(self.outputs))
        unknown = [o for o in self.outputs if o not in self.states]
        if unknown:
            raise ValueError(f"outputs {unknown} are not columns: states are {self.states}")
        shape = self.lo.shape
        for name in ("hi", "nominal", "inner_lo", "inner_hi"):
            value = getattr(self, name)
            if value is not None and value.shape != shape:
                raise ValueError(f"{name} must have the shape of lo, {shape}, got {value.shape}")

    def __reduce__(self) -> tuple[type[Envelope], tuple[Any, ...]]:
        """Rebuilt through the constructor, so that a pickled or copied envelope's
        bounds are read-only too (the default would skip ``__post_init__``)."""
        return (Envelope, tuple(getattr(self, f) for f in _FIELDS))

    @property
    def width(self) -> NDArray[np.float64]:
        """``hi - lo``, shape (k, n)."""
        return self.hi - self.lo

    @property
    def bounded(self) -> bool:
        """True when every bound is finite."""
        return bool(np.isfinite(self.lo).all() and np.isfinite(self.hi).all())

    @property
    def inner_width(self) -> NDArray[np.float64]:
        """``inner_hi - inner_lo``, zero where the inner bound is empty; (k, n).

        Raises ``ValueError`` when the envelope has no inner bounds.
        """
        ilo, ihi = self._inner()
        return np.maximum(ihi - ilo, 0.0)

    def tightness(self) -> NDArray[np.float64]:
        """Outer width over inner width for each (time, state), shape (k, n).

        The true hull lies between the two bounds, so this is a certified
        upper bound of how much the envelope overestimates it: 1.0 is exact.
        It is 1.0 where both widths are zero (t = 0, a state the box does
        not move) and ``inf`` where only the inner bound is empty.

        >>> import numpy as np
        >>> env = Envelope(np.array([0.0, 1.0]), np.zeros((2, 1)), np.array([[0.0], [2.0]]),
        ...                np.zeros((2, 1)), ("x",), "tight",
        ...                inner_lo=np.zeros((2, 1)), inner_hi=np.array([[0.0], [1.6]]))
        >>> env.tightness()[:, 0].tolist()
        [1.0, 1.25]
        """
        outer = self.width
        inner = self.inner_width
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(inner > 0, outer / np.where(inner > 0, inner, 1.0), np.inf)
        return np.where(outer <= 0, 1.0, ratio)

    def tightness_summary(self, floor: float = 1e-3) -> str:
        """One line: the worst and median tightness where the inner width
        exceeds ``floor`` times the state's peak |x| (the largest value its
        inner bounds certainly reach); below, the ratio of two rounding-sized
        widths says nothing about the method.

        >>> import numpy as np
        >>> env = Envelope(np.array([0.0, 1.0]), np.zeros((2, 1)), np.array([[0.0], [2.0]]),
        ...                np.zeros((2, 1)), ("x",), "tight",
        ...                inner_lo=np.zeros((2, 1)), inner_hi=np.array([[0.0], [1.6]]))
        >>> env.tightness_summary()
        'outer / inner width: worst 1.2500, median 1.2500 (1 of 2 points above 0.001 of the peak)'
        """
        floor = real(floor, "floor")
        if not (floor >= 0 and np.isfinite(floor)):
            raise ValueError(f"floor must be a finite number >= 0, got {floor}")
        ratio = self.tightness()
        ilo, ihi = self._inner()
        # The peak of values the response certainly takes: a loose outer
        # bound must not raise the floor.
        peak = np.maximum(np.abs(ilo), np.abs(ihi)).max(axis=0)
        weighs = self.inner_width > floor * peak
        if not weighs.any():
            return f"outer / inner width: no point above {floor:g} of the peak"
        r = ratio[weighs]
        return (
            f"outer / inner width: worst {_ratio(r.max())}, median {_ratio(np.median(r))}"
            f" ({int(weighs.sum())} of {weighs.size} points above {floor:g} of the peak)"
        )

    def _inner(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if self.inner_lo is None or self.inner_hi is None:
            raise ValueError("this envelope has no inner bounds: simulate(..., inner=True)")
        return self.inner_lo, self.inner_hi

    def state(self, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The (lo, hi) columns of one state or output, by name."""
        i = self.column(name)
        return self.lo[:, i], self.hi[:, i]

    def column(self, name: str) -> int:
        """The column of a state or output, by name; ``ValueError`` if unknown."""
        if not isinstance(name, str) or name not in self.states:
            raise ValueError(
                f"unknown state or output {name!r}; expected one of {', '.join(self.states)}"
            )
        return self.states.index(name)

    def bounds_at(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bounds (lo, hi), shape (..., n), valid at any times ``t`` in the grid's
        range: the point bounds at grid times, else the bounds of the step
        that holds ``t``. Only a tube has bounds between grid points.

        >>> import numpy as np
        >>> env = Envelope(np.array([0.0, 1.0]), np.zeros((2, 1)), np.ones((2, 1)),
        ...                np.full((2, 1), 0.5), ("x",), "tight", True,
        ...                np.array([[-0.1]]), np.array([[1.1]]))
        >>> lo, hi = env.bounds_at([0.0, 0.5])
        >>> lo[:, 0].tolist(), hi[:, 0].tolist()
        ([0.0, -0.1], [1.0, 1.1])
        """
        ts = as_float_array(t, "t")
        if not ((ts >= self.times[0]) & (ts <= self.times[-1])).all():
            raise ValueError(
                f"t must lie in [{self.times[0]:g}, {self.times[-1]:g}], the envelope's range"
            )
        k = np.clip(np.searchsorted(self.times, ts, side="right") - 1, 0, len(self.times) - 1)
        on_grid = self.times[k] == ts
        if not on_grid.all() and (self.segment_lo is None or self.segment_hi is None):
            raise ValueError("bounds between grid times need a tube: simulate(..., tube=True)")
        lo = self.lo[k].copy()
        hi = self.hi[k].copy()
        if not on_grid.all():
            assert self.segment_lo is not None and self.segment_hi is not None
            step = np.minimum(k, len(self.times) - 2)
            lo[~on_grid] = self.segment_lo[step[~on_grid]]
            hi[~on_grid] = self.segment_hi[step[~on_grid]]
        return lo, hi

    def outside(self, trajectories: ArrayLike) -> NDArray[np.bool_]:
        """Where trajectories of shape (..., k, n) leave the envelope, elementwise."""
        x = as_float_array(trajectories, "trajectories")
        if x.shape[-2:] != self.lo.shape:
            raise ValueError(
                f"trajectories must have shape (..., {self.lo.shape[0]}, {self.lo.shape[1]}),"
                f" got {x.shape}"
            )
        return ~((self.lo <= x) & (x <= self.hi))

    def contains(self, trajectories: ArrayLike) -> bool:
        """True when every point of every trajectory (..., k, n) lies inside.

        >>> import numpy as np
        >>> env = Envelope(np.array([0.0, 1.0]), np.zeros((2, 1)), np.ones((2, 1)),
        ...                np.full((2, 1), 0.5), ("x",), "scaling_squaring")
        >>> env.contains([[0.2], [0.9]]), env.contains([[0.2], [1.1]])
        (True, False)
        """
        return not bool(self.outside(trajectories).any())

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Writes one row per time: t, then lo, hi and nominal for each state.

        A tube adds ``<state>_step_lo`` and ``<state>_step_hi``: the bounds
        from this row's time to the next (empty on the last row). Inner
        bounds add ``<state>_inner_lo`` and ``<state>_inner_hi``.
        """
        inner = (
            (self.inner_lo, self.inner_hi)
            if self.inner_lo is not None and self.inner_hi is not None
            else None
        )
        seg = (
            (self.segment_lo, self.segment_hi)
            if self.segment_lo is not None and self.segment_hi is not None
            else None
        )
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            header = ["t"]
            for s in self.states:
                header += [f"{s}_lo", f"{s}_hi", f"{s}_nominal"]
                if seg is not None:
                    header += [f"{s}_step_lo", f"{s}_step_hi"]
                if inner is not None:
                    header += [f"{s}_inner_lo", f"{s}_inner_hi"]
            w.writerow(header)
            for k, t in enumerate(self.times):
                row: list[Any] = [repr(float(t))]
                for i in range(len(self.states)):
                    row += [repr(float(v)) for v in (self.lo[k, i], self.hi[k, i])]
                    row.append(repr(float(self.nominal[k, i])))
                    if seg is not None:
                        last = k == len(self.times) - 1
                        row += ["", ""] if last else [repr(float(b[k, i])) for b in seg]
                    if inner is not None:
                        row += [repr(float(b[k, i])) for b in inner]
                w.writerow(row)

    def __eq__(self, other: object) -> bool:
        """Equal when every field is: the arrays entry by entry, NaN matching NaN
        (the dataclass's own comparison would ask numpy arrays for one truth value).

        >>> import copy, dataclasses
        >>> env = Envelope(np.array([0.0]), np.zeros((1, 1)), np.ones((1, 1)),
        ...                np.full((1, 1), np.nan), ("x",), "tight")
        >>> env == copy.deepcopy(env), env == dataclasses.replace(env, method="taylor")
        (True, False)
        """
        if not isinstance(other, Envelope):
            return NotImplemented
        mine = (self.states, self.method, self.tube, self.outputs)
        if mine != (other.states, other.method, other.tube, other.outputs):
            return False
        return all(_same(getattr(self, name), getattr(other, name)) for name in _ARRAYS)

    # Its arrays can change in place, so an envelope is not hashable.
    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        """A summary, in angle brackets since it does not evaluate back.

        >>> Envelope(np.array([0.0, 1.0]), np.zeros((2, 1)), np.ones((2, 1)),
        ...          np.full((2, 1), 0.5), ("x",), "tight")
        ... # doctest: +NORMALIZE_WHITESPACE
        <Envelope: 2 times in [0, 1], states=('x',), method='tight', bounded=True,
         tube=False, inner=False>
        """
        span = f" in [{self.times[0]:g}, {self.times[-1]:g}]" if len(self.times) else ""
        return (
            f"<Envelope: {len(self.times)} times{span},"
            f" states={self.states}, method={self.method!r}, bounded={self.bounded},"
            f" tube={self.tube}, inner={self.inner_lo is not None}>"
        )


_FIELDS = (
    "times",
    "lo",
    "hi",
    "nominal",
    "states",
    "method",
    "tube",
    "segment_lo",
    "segment_hi",
    "inner_lo",
    "inner_hi",
    "outputs",
)
_ARRAYS = (
    "times",
    "lo",
    "hi",
    "nominal",
    "segment_lo",
    "segment_hi",
    "inner_lo",
    "inner_hi",
)


def _ratio(x: float) -> str:
    """A ratio near 1 with four decimals (1.0004 is not 1), a large one in four digits."""
    return f"{x:.4f}" if x < 10 else f"{x:.4g}"


def _same(a: NDArray[np.float64] | None, b: NDArray[np.float64] | None) -> bool:
    if a is None or b is None:
        return a is b
    return bool(np.array_equal(a, b, equal_nan=True))
