"""The result of a SIVIA-style paving of a design box: boxes of designs that surely
meet every requirement, boxes that surely do not, and boxes left undecided."""

from __future__ import annotations

import csv
import json
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm._validate import as_float_array, check_no_nan, count, entry, real

# The codes of status_at.
FEASIBLE, INFEASIBLE, UNDETERMINED, OUTSIDE = 1, -1, 0, -2
_CLASSES = ("feasible", "infeasible", "undetermined")
_CODES = (FEASIBLE, INFEASIBLE, UNDETERMINED)
_COLORS = ("tab:green", "tab:red", "gold")
# status_at compares this many points with this many boxes at a time, which
# bounds its temporaries to a few megabytes whatever the sizes.
_CHUNK = 1024
_SLICES_LIMIT = 64


@dataclass(frozen=True, eq=False)
class Paving:
    """A paving of the design box ``box`` into non-overlapping boxes of three classes.

    Every design in a ``feasible`` box meets every requirement, no design in
    an ``infeasible`` box meets them all, and ``undetermined`` boxes were left
    at the resolution ``eps``: the first two are guarantees, the third is not.

    Attributes
    ----------
    names : tuple of str
        The design axes, in order.
    box : ndarray, shape (d, 2)
        The whole design box, ``[lo, hi]`` per axis.
    feasible, infeasible, undetermined : ndarray, shape (m, d, 2)
        The boxes of each class, ``m >= 0``.
    eps : float
        The smallest box, as a fraction of each design range, in (0, 1].
    evaluated : int
        How many box evaluations the paving took.

    >>> p = Paving(("x", "y"), [[0, 1], [0, 1]], [[[0, 0.5], [0, 1]]],
    ...            [[[0.5, 1], [0, 0.5]]], [[[0.5, 1], [0.5, 1]]], eps=0.5, evaluated=3)
    >>> p.fractions()
    {'feasible': 0.5, 'infeasible': 0.25, 'undetermined': 0.25}
    >>> p.status_at([[0.2, 0.9], [0.7, 0.2], [0.5, 0.2], [2.0, 0.0]]).tolist()
    [1, -1, 0, -2]
    """

    names: tuple[str, ...]
    box: NDArray[np.float64]
    feasible: NDArray[np.float64]
    infeasible: NDArray[np.float64]
    undetermined: NDArray[np.float64]
    eps: float
    evaluated: int

    def __post_init__(self) -> None:
        if isinstance(self.names, str) or not isinstance(self.names, Sequence):
            raise TypeError(f"names must be a sequence of strings, got {type(self.names).__name__}")
        names = tuple(self.names)
        if not names or not all(isinstance(n, str) and n for n in names):
            raise ValueError(f"names must be one or more non-empty strings, got {names}")
        if len(set(names)) != len(names):
            raise ValueError(f"names must be distinct, got {names}")
        object.__setattr__(self, "names", names)
        d = len(names)
        box = as_float_array(self.box, "box")
        if box.shape != (d, 2):
            raise ValueError(f"box must have shape ({d}, 2), one row per name, got {box.shape}")
        bad = np.argwhere(~(np.isfinite(box).all(axis=1) & (box[:, 0] < box[:, 1])))
        if bad.size:
            k = int(bad[0, 0])
            raise ValueError(f"box[{k}] = {box[k].tolist()} must be finite with lo < hi")
        _freeze(self, "box", box)
        for name in _CLASSES:
            b = as_float_array(getattr(self, name), name)
            if b.size == 0:
                b = b.reshape(0, d, 2)
            if b.ndim != 3 or b.shape[1:] != (d, 2):
                raise ValueError(f"{name} must have shape (m, {d}, 2), got {b.shape}")
            check_no_nan(b, name)
            bad = np.argwhere(~np.isfinite(b).all(axis=2) | (b[:, :, 0] > b[:, :, 1]))
            if bad.size:
                i = tuple(bad[0])
                raise ValueError(f"{name}{entry(i)} = {b[i].tolist()} must be finite with lo <= hi")
            _freeze(self, name, b)
        eps = real(self.eps, "eps")
        if not 0 < eps <= 1:
            raise ValueError(f"eps must lie in (0, 1], got {eps}")
        object.__setattr__(self, "eps", eps)
        object.__setattr__(self, "evaluated", count(self.evaluated, "evaluated", sys.maxsize))

    def __reduce__(self) -> tuple[type[Paving], tuple[Any, ...]]:
        """Rebuilt through the constructor, so that a copy's arrays are read-only too."""
        return (Paving, tuple(getattr(self, f) for f in _FIELDS))

    def __repr__(self) -> str:
        counts = ", ".join(f"{len(getattr(self, c))} {c}" for c in _CLASSES)
        return f"<Paving of {self.names}: {counts}, eps={self.eps:g}, evaluated={self.evaluated}>"

    def fractions(self) -> dict[str, float]:
        """The share of the design box's volume in each class, each axis measured
        in units of its range. The boxes do not overlap, so the shares of a
        complete paving sum to 1 up to rounding."""
        span = self.box[:, 1] - self.box[:, 0]
        shares = {}
        for c in _CLASSES:
            b = getattr(self, c)
            shares[c] = float(np.prod((b[:, :, 1] - b[:, :, 0]) / span, axis=1).sum())
        return shares

    def status_at(self, points: ArrayLike) -> NDArray[np.int8]:
        """The class of each point of shape (P, d), or of one point of shape (d,):
        ``FEASIBLE`` (1), ``INFEASIBLE`` (-1), ``UNDETERMINED`` (0), or
        ``OUTSIDE`` (-2) when no box holds it. Shape (P,), or () for one point.

        Boxes are closed. A point on the common face of boxes of one class has
        that class; one on the boundary of boxes of different classes is
        ambiguous, so it is reported ``UNDETERMINED``.
        """
        d = len(self.names)
        pts = as_float_array(points, "points")
        if pts.shape[-1:] != (d,) or pts.ndim > 2:
            raise ValueError(f"points must have shape (P, {d}) or ({d},), got {pts.shape}")
        check_no_nan(pts, "points")
        flat = pts.reshape(-1, d)
        hits = [_hits(getattr(self, c), flat) for c in _CLASSES]
        status = np.full(len(flat), OUTSIDE, dtype=np.int8)
        for code, hit in zip(_CODES, hits):
            status[hit] = code
        status[sum(h.astype(np.int8) for h in hits) > 1] = UNDETERMINED
        return status.reshape(pts.shape[:-1])

    def plot(
        self,
        ax: Any = None,
        axes: tuple[int, int] = (0, 1),
        slices: int = 4,
        *,
        title: str | None = None,
        units: Mapping[str, str] | None = None,
    ) -> Any:
        """The paving as coloured boxes; returns the matplotlib Figure.

        One axis: a strip. Two: a map of ``axes``. More: a row of ``slices``
        maps of ``axes``, each at a cell centre of the first other axis,
        showing the boxes whose closed range holds that value (further axes
        are projected, so their boxes overlap). ``ax`` is one Axes, or for
        three or more axes a sequence of ``slices`` of them. ``title`` goes
        over the figure (say what was required, and under which uncertainty);
        ``units`` maps an axis name to its unit, shown as ``name [unit]``.
        The legend sits outside the maps, to the right, so it hides no box.

        >>> p = Paving(("ks", "cp"), [[0, 1], [0, 1]], [[[0, 1], [0, 1]]], [], [],
        ...            eps=1.0, evaluated=1)
        >>> fig = p.plot(title="all of it", units={"ks": "N/m"})
        >>> fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel(), fig.get_suptitle()
        ('ks [N/m]', 'cp', 'all of it')
        """
        if title is not None and not isinstance(title, str):
            raise TypeError(f"title must be a string, got {type(title).__name__}")
        if units is not None and not isinstance(units, Mapping):
            raise TypeError(f"units must be a mapping of axis name to unit, got {units!r}")
        d = len(self.names)
        i, j = (0, None) if d == 1 else _pair(axes, d)
        cuts: list[tuple[int, float] | None] = [None]
        if d >= 3:
            s = min(k for k in range(d) if k not in (i, j))
            n = count(slices, "slices", _SLICES_LIMIT, minimum=1)
            lo, hi = self.box[s]
            cuts = [(s, float(lo + (k + 0.5) * (hi - lo) / n)) for k in range(n)]
        if ax is None:
            from matplotlib.figure import Figure

            # The legend's column on the right, and the title's lines on top.
            lines = 0 if not title else 1 + title.count("\n")
            size = (4.2 * len(cuts) + 1.8, (1.6 if d == 1 else 3.8) + 0.25 * lines)
            fig = Figure(figsize=size, layout="constrained")
            axs = list(np.atleast_1d(fig.subplots(1, len(cuts))).ravel())
        else:
            axs = list(np.atleast_1d(ax).ravel())
            if len(axs) != len(cuts):
                raise ValueError(f"ax must hold {len(cuts)} Axes, got {len(axs)}")
            fig = axs[0].figure
        unit = {n: (units or {}).get(n, "") for n in self.names}
        for a, cut in zip(axs, cuts):
            self._draw(a, i, j, cut, unit)
        from matplotlib.patches import Patch

        shares = self.fractions()
        handles = [
            Patch(facecolor=color, label=f"{c} {100 * shares[c]:.1f} %")
            for c, color in zip(_CLASSES, _COLORS)
        ]
        axs[-1].legend(
            handles=handles, fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0)
        )
        if title:
            fig.suptitle(title, fontsize="medium")
        return fig

    def _draw(
        self, ax: Any, i: int, j: int | None, cut: tuple[int, float] | None, unit: dict[str, str]
    ) -> None:
        def label(k: int) -> str:
            name = self.names[k]
            return f"{name} [{unit[name]}]" if unit[name] else name

        from matplotlib.collections import PatchCollection
        from matplotlib.patches import Rectangle

        for c, color in zip(_CLASSES, _COLORS):
            b = getattr(self, c)
            if cut is not None:
                s, v = cut
                b = b[(b[:, s, 0] <= v) & (v <= b[:, s, 1])]
            ys = np.tile([0.0, 1.0], (len(b), 1)) if j is None else b[:, j]
            rects = [
                Rectangle((float(x[0]), float(y[0])), float(x[1] - x[0]), float(y[1] - y[0]))
                for x, y in zip(b[:, i], ys)
            ]
            patches = PatchCollection(rects, facecolor=color, edgecolor="0.3", linewidth=0.3)
            ax.add_collection(patches)
        ax.set_xlim(*self.box[i])
        ax.set_xlabel(label(i))
        if j is None:
            ax.set_ylim(0.0, 1.0)
            ax.set_yticks([])
        else:
            ax.set_ylim(*self.box[j])
            ax.set_ylabel(label(j))
        if cut is not None:
            name = self.names[cut[0]]
            ax.set_title(f"{name} = {cut[1]:.4g} {unit[name]}".rstrip())

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Writes one row per box: ``status``, then ``<name>_lo, <name>_hi`` per axis."""
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["status"] + [f"{n}_{e}" for n in self.names for e in ("lo", "hi")])
            for c in _CLASSES:
                for b in getattr(self, c):
                    w.writerow([c] + [repr(float(v)) for v in b.ravel()])

    def to_json(self, path: str | os.PathLike[str] | None = None) -> str:
        """The paving as JSON text, also written to ``path`` if given. Python's
        json writes floats by ``repr``, so :meth:`from_json` reads it back exactly."""
        data = {f: getattr(self, f) for f in _FIELDS}
        data["names"] = list(self.names)
        for f in ("box", *_CLASSES):
            data[f] = data[f].tolist()
        text = json.dumps(data, allow_nan=False)
        if path is not None:
            with open(path, "w") as out:
                out.write(text)
        return text

    @classmethod
    def from_json(cls, text_or_path: str | os.PathLike[str]) -> Paving:
        """A paving from :meth:`to_json`'s text, or from a file holding it."""
        text = text_or_path
        if isinstance(text, os.PathLike) or not text.lstrip().startswith("{"):
            with open(text) as f:
                text = f.read()
        data = json.loads(text)
        missing = [f for f in _FIELDS if f not in data]
        if missing:
            raise ValueError(f"paving JSON lacks {', '.join(missing)}")
        return cls(**{f: data[f] for f in _FIELDS})


_FIELDS = ("names", "box", *_CLASSES, "eps", "evaluated")


def _freeze(obj: Paving, name: str, value: NDArray[np.float64]) -> None:
    frozen = np.array(value, dtype=np.float64)
    frozen.setflags(write=False)
    object.__setattr__(obj, name, frozen)


def _pair(axes: object, d: int) -> tuple[int, int]:
    """Two distinct axis indices below ``d``."""
    if not isinstance(axes, Sequence) or isinstance(axes, str) or len(axes) != 2:
        raise TypeError(f"axes must be a pair of axis indices, got {axes!r}")
    i, j = (count(a, "axes", d - 1) for a in axes)
    if i == j:
        raise ValueError(f"axes must be two different axes, got {axes!r}")
    return i, j


def _hits(boxes: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which points lie in at least one of the closed boxes."""
    # Axis by axis on 2-D (points, boxes) blocks: about ten times faster than
    # one (points, boxes, d) comparison reduced over its short last axis.
    lo, hi, x = (np.ascontiguousarray(a.T) for a in (boxes[:, :, 0], boxes[:, :, 1], points))
    hit = np.zeros(len(points), dtype=bool)
    for p0 in range(0, len(points), _CHUNK):
        for b0 in range(0, len(boxes), _CHUNK):
            inside = np.ones((len(x[0, p0 : p0 + _CHUNK]), len(lo[0, b0 : b0 + _CHUNK])), bool)
            for k in range(len(x)):
                xk = x[k, p0 : p0 + _CHUNK, None]
                inside &= lo[k, None, b0 : b0 + _CHUNK] <= xk
                inside &= xk <= hi[k, None, b0 : b0 + _CHUNK]
            hit[p0 : p0 + _CHUNK] |= inside.any(axis=1)
    return hit
