"""The MacPherson quarter-car suspension of the paper (§5), with interval parameters.

The derivation, the geometry convention and the assumptions are in
``docs/model.md``. In short: the body (mass ``ms``) moves vertically by
``z_s``; the control arm, pinned to the body at O, turns by ``theta`` from its
equilibrium angle ``-theta0``; the wheel (``mu``, a particle at C, ``lC`` from
O) rests on a tyre spring ``kt``; the strut joins A on the body (``lA`` from O,
at ``alpha`` above the horizontal) to B on the arm (``lB`` from O) and holds
the coil spring ``ks``, the damper ``cp`` and the actuator force ``f_a``.
Gravity is balanced by the spring preload at equilibrium and is left out, as
in the paper.

>>> m = MacPherson.paper_uncertain()
>>> ss = m.state_space()
>>> ss.A.shape, ss.states
((4, 4), ('z_s', 'z_s_dot', 'theta', 'theta_dot'))
>>> sorted(m.uncertain)
['cp', 'ks', 'kt', 'ms', 'mu']
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm import _core, _tape
from ivexpm._core import Interval
from ivexpm._fpenv import nearest_rounding
from ivexpm._validate import as_float_array, real
from ivexpm.matrix import IntervalMatrix

FloatArray = NDArray[np.float64]

ParameterValue = Union[float, int, tuple[float, float], Interval]

PHYSICAL = ("ms", "mu", "ks", "kt", "cp", "c_sky")
GEOMETRY = ("lA", "lB", "lC", "alpha", "theta0")
STATES = ("z_s", "z_s_dot", "theta", "theta_dot")
# The SI unit of every state, named output (output_rows) and parameter, for
# labels; the one place that says what a number of this model measures.
UNITS: dict[str, str] = {
    "z_s": "m",
    "z_s_dot": "m/s",
    "theta": "rad",
    "theta_dot": "rad/s",
    "body_acc": "m/s²",
    "susp_travel": "m",
    "tyre_deflection": "m",
    "ms": "kg",
    "mu": "kg",
    "ks": "N/m",
    "kt": "N/m",
    "cp": "N·s/m",
    "c_sky": "N·s/m",
    "lA": "m",
    "lB": "m",
    "lC": "m",
    "alpha": "rad",
    "theta0": "rad",
}

# Table 1 of the paper; the geometry is not in the paper (see docs/model.md).
DEFAULTS: dict[str, float] = {
    "ms": 500.0,
    "mu": 25.0,
    "ks": 20_000.0,
    "kt": 200_000.0,
    "cp": 2_000.0,
    "c_sky": 0.0,
    "lA": 0.66,
    "lB": 0.35,
    "lC": 0.35,
    "alpha": math.radians(75.0),
    "theta0": math.radians(10.0),
}

# §6.1.2: relative half-widths of the uncertain box.
PAPER_UNCERTAINTY = {"ks": 0.002, "kt": 0.004, "ms": 0.003, "mu": 0.001, "cp": 0.005}


def _pair(lo: FloatArray, hi: FloatArray) -> tuple[IntervalMatrix, IntervalMatrix]:
    """(A-like, B2-like) interval matrices from one bound per cell (:data:`_CELLS`):
    a gradient or Hessian entry of each, zero elsewhere."""
    cells = {key: (lo[k], hi[k]) for k, key in enumerate(_CELLS)}
    return _layout(cells, _A_LAYOUT, (4, 4)), _layout(cells, _B_LAYOUT["b2"], (4, 1))


def _layout(
    cells: Mapping[str, tuple[float, float]],
    where: Mapping[tuple[int, int], str],
    shape: tuple[int, int],
    ones: Sequence[tuple[int, int]] = (),
) -> IntervalMatrix:
    """A matrix of ``shape`` with the cells' bounds at ``where``, ones at ``ones``,
    zero elsewhere; the bounds come from the core, valid by construction."""
    lo, hi = np.zeros(shape), np.zeros(shape)
    for at in ones:
        lo[at] = hi[at] = 1.0
    for at, key in where.items():
        lo[at], hi[at] = cells[key]
    return IntervalMatrix._trusted(lo, hi)


@dataclass(frozen=True)
class StateSpace:
    """The linearization x' = A x + B1 f_a + B2 z_r + B3 f_d over the parameter box.

    ``A`` is 4x4 and ``B1``, ``B2``, ``B3`` are 4x1 interval matrices; every
    matrix of a point model in the box lies inside them. ``A`` includes the
    skyhook feedback f_a = -c_sky z_s'.
    """

    A: IntervalMatrix
    B1: IntervalMatrix
    B2: IntervalMatrix
    B3: IntervalMatrix
    states: tuple[str, ...] = STATES


@dataclass(frozen=True)
class _Geometry:
    """The geometric constants, as tight intervals (or their midpoints as floats)."""

    L: Any  # lC
    c: Any  # cos(theta0)
    S: Any  # sin(theta0)^2
    P: Any  # dl/dtheta at equilibrium (negative: the strut shortens as the wheel rises)
    G: Any  # P^2


def _entries(p: Mapping[str, Any], g: _Geometry) -> dict[str, Any]:
    """The nonzero entries of A, B1, B2, B3 as formulas in + - * / only.

    They run on Intervals and on the tracers of :mod:`ivexpm._tape`, which
    record them once as a tape for the core. Each is written with its
    parameters occurring as few times as the algebra allows;
    the rest of the dependency is removed by monotonicity (the core's
    ``Tape.monotone``).
    """
    ms, mu, ks, kt, cp, csky = (p[n] for n in PHYSICAL)
    L, c, S, P, G = g.L, g.c, g.S, g.P, g.G
    L2 = L * L
    q = ms + mu * S  # D1 / lC in the paper's notation
    # ms / (mu q) and (ms + mu) / (mu q), rewritten so that every occurrence of
    # ms and of mu moves the value the same way: interval evaluation of such
    # a form is exact, where the plain quotient loses the dependency.
    r = 1.0 / (mu + mu * mu * S / ms)
    w = 1.0 / mu + (1.0 - S) / q
    return {
        "a21": -(kt * S) / q,
        "a22": (c * P * csky) / (L * q),
        "a23": c * (ks * G - kt * L2 * S) / (L * q),
        "a24": (c * G * cp) / (L * q),
        "a41": -(kt * c / L) * r,
        "a42": -(P / L2) * csky * w,
        "a43": -((c * c) * kt * r + (G / L2) * ks * w),
        "a44": -(G / L2) * cp * w,
        "b1_2": -(c * P) / (L * q),
        "b1_4": (P / L2) * w,
        "b2_2": (kt * S) / q,
        "b2_4": (kt * c / L) * r,
        "b3_2": -1.0 / q,
        "b3_4": c / (L * q),
    }


_A_LAYOUT = {(1, 0): "a21", (1, 1): "a22", (1, 2): "a23", (1, 3): "a24"}
_A_LAYOUT.update({(3, 0): "a41", (3, 1): "a42", (3, 2): "a43", (3, 3): "a44"})
_A_INDEX = {key: at for at, key in _A_LAYOUT.items()}
_B_LAYOUT = {b: {(1, 0): f"{b}_2", (3, 0): f"{b}_4"} for b in ("b1", "b2", "b3")}
# The nonzero cells of (A, B1, B2, B3), in the order of a model's tape.
_CELLS = (*_A_LAYOUT.values(), *(key for b in _B_LAYOUT.values() for key in b.values()))


class MacPherson:
    """A MacPherson quarter-car suspension whose parameters may be intervals.

    Every parameter is keyword-only and readable as an attribute of the same
    name. Physical parameters (``ms``, ``mu``, ``ks``, ``kt``, ``cp``,
    ``c_sky``, SI units) are floats, ``(lo, hi)`` tuples or
    :class:`~ivexpm.Interval`; the geometry (``lA``, ``lB``, ``lC`` in metres,
    ``alpha``, ``theta0`` in radians) is given as floats.

    >>> m = MacPherson(ks=(19_960, 20_040))
    >>> m.ks, m.ms
    (Interval(19960.0, 20040.0), 500.0)
    >>> m.uncertain
    {'ks': (19960.0, 20040.0)}
    >>> MacPherson(mass=1.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: unknown parameter 'mass'; expected one of ms, mu, ks, kt, cp, c_sky, lA, ...
    """

    ms: float | Interval
    mu: float | Interval
    ks: float | Interval
    kt: float | Interval
    cp: float | Interval
    c_sky: float | Interval
    lA: float
    lB: float
    lC: float
    alpha: float
    theta0: float
    _geometry: _Geometry

    def __init__(self, **params: ParameterValue) -> None:
        for name in params:
            if name not in DEFAULTS:
                known = ", ".join(DEFAULTS)
                raise ValueError(f"unknown parameter {name!r}; expected one of {known}")
        values = {**DEFAULTS, **params}
        for name in PHYSICAL:
            object.__setattr__(self, name, _physical(name, values[name]))
        for name in GEOMETRY:
            object.__setattr__(self, name, _geometric(name, values[name]))
        if not 0.0 < self.alpha < math.pi:
            raise ValueError(f"alpha must lie in (0, pi) rad, got {self.alpha}")
        if not -math.pi / 2 < self.theta0 < math.pi / 2:
            raise ValueError(f"theta0 must lie in (-pi/2, pi/2) rad, got {self.theta0}")
        object.__setattr__(self, "_geometry", self._enclose_geometry())

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("MacPherson is immutable; use .replace(...)")

    # -- constructors -----------------------------------------------------
    @classmethod
    def paper(cls) -> MacPherson:
        """The nominal passive model of Table 1."""
        return cls()

    @classmethod
    def paper_uncertain(cls) -> MacPherson:
        """The §6.1.2 box: ks ±0.2 %, kt ±0.4 %, ms ±0.3 %, mu ±0.1 %, cp ±0.5 %.

        The paper prints ms = [495.5, 501.5], which is not ±0.3 % of 500 kg;
        this uses [498.5, 501.5].
        """
        return cls(**_relative_box(PAPER_UNCERTAINTY))

    @classmethod
    def paper_active(cls, uncertain: bool = False) -> MacPherson:
        """The §7 skyhook model: c_sky = 800 N s/m, or [784, 816] (±2 %)."""
        return cls(c_sky=(784.0, 816.0) if uncertain else 800.0)

    def replace(self, **changes: ParameterValue) -> MacPherson:
        """A copy with some parameters changed."""
        return MacPherson(**{**self.parameters, **changes})

    # -- parameters ---------------------------------------------------------
    @property
    def parameters(self) -> dict[str, float | Interval]:
        """Every parameter, by name."""
        return {n: getattr(self, n) for n in (*PHYSICAL, *GEOMETRY)}

    @property
    def uncertain(self) -> dict[str, tuple[float, float]]:
        """The parameters given as intervals of nonzero width, as (lo, hi)."""
        out = {}
        for n in PHYSICAL:
            v = getattr(self, n)
            if isinstance(v, Interval) and v.wid > 0:
                out[n] = (v.lo, v.hi)
        return out

    @property
    def nominal(self) -> MacPherson:
        """The point model at the midpoint of every interval parameter."""
        # Interval.mid: the midpoint as a float inside the interval, even where
        # lo + hi would overflow.
        return self.replace(**{n: Interval(lo, hi).mid for n, (lo, hi) in self.uncertain.items()})

    def vertices(self) -> Iterator[dict[str, float]]:
        """The corners of the uncertain box, as parameter dicts."""
        box = self.uncertain
        for corner in itertools.product(*box.values()):
            yield dict(zip(box, corner))

    # -- linearization ------------------------------------------------------
    @nearest_rounding
    def state_space(self) -> StateSpace:
        """Encloses the linearization at equilibrium over the parameter box.

        Each entry is the range of its formula over the box, tightened by
        monotonicity where its partial derivatives have fixed signs (the
        core's ``Tape.monotone``).

        >>> ss = MacPherson.paper().state_space()
        >>> bool((ss.A.wid <= 1e-12 * abs(ss.A.mid)).all())   # point up to rounding
        True
        """
        names = list(self.uncertain)
        tape, lo, hi = self._recorded(names)
        clo, chi = tape.monotone(lo, hi)
        cells = {key: (clo[k], chi[k]) for k, key in enumerate(_CELLS)}
        A = _layout(cells, _A_LAYOUT, (4, 4), ((0, 1), (2, 3)))
        B1, B2, B3 = (_layout(cells, _B_LAYOUT[b], (4, 1)) for b in ("b1", "b2", "b3"))
        return StateSpace(A, B1, B2, B3)

    def _recorded(
        self, names: Sequence[str], midpoints: bool = False
    ) -> tuple[_core.Tape, FloatArray, FloatArray]:
        """The model's cells (:data:`_CELLS`, in order) as one tape in the
        parameters ``names``, and the box of those parameters; the others keep
        their (interval) values as constants, or with ``midpoints`` their
        midpoints (the float matrices of :meth:`point_matrices`: the midpoint of
        a formula of intervals is not the formula at the midpoints)."""
        for name in names:
            if name not in PHYSICAL:
                raise ValueError(f"unknown parameter {name!r}; expected one of {PHYSICAL}")
        rec, params = _tape.recorder(len(names))
        p: dict[str, Any] = {n: _as_interval(getattr(self, n)) for n in PHYSICAL}
        box = [p[n] for n in names]
        if midpoints:
            p = {n: Interval(v.mid) for n, v in p.items()}
        p.update(zip(names, params))
        e = _entries(p, self._geometry)
        tape = _tape.finish(rec, [[e[key] for key in _CELLS]])
        return tape, np.array([v.lo for v in box]), np.array([v.hi for v in box])

    def traced(self, names: Sequence[str]) -> tuple[Any, list[list[Any]], list[Any]]:
        """The recording of A and B2 (road) in the parameters ``names``, for
        :func:`ivexpm.tight.tape_family`: the recorder (:mod:`ivexpm._tape`),
        A's cells (4 x 4) and B2's (4), each a formula or a constant; the other
        parameters keep the model's own (interval) values."""
        rec, params = _tape.recorder(len(names))
        p: dict[str, Any] = {n: _as_interval(getattr(self, n)) for n in PHYSICAL}
        p.update(zip(names, params))
        e = _entries(p, self._geometry)
        A: list[list[Any]] = [[0.0] * 4 for _ in range(4)]
        A[0][1] = A[2][3] = 1.0
        for (i, j), key in _A_LAYOUT.items():
            A[i][j] = e[key]
        B2: list[Any] = [0.0, e["b2_2"], 0.0, e["b2_4"]]
        return rec, A, B2

    def derivatives(
        self, names: Sequence[str] | None = None
    ) -> dict[str, tuple[IntervalMatrix, IntervalMatrix]]:
        """First partial derivatives of (A, B2) over the box, by dual numbers:
        the first part of :meth:`second_derivatives`, several times cheaper.

        >>> d = MacPherson.paper_uncertain().derivatives(["ks"])
        >>> dA, dB2 = d["ks"]
        >>> bool(dA.lo[1, 2] > 0 > dA.hi[3, 2])   # column 2: the coupling entries move apart
        True
        """
        names = list(self.uncertain) if names is None else list(names)
        tape, lo, hi = self._recorded(names)
        _, (glo, ghi) = tape.gradients(lo[None], hi[None])
        return {n: _pair(glo[0, :, k], ghi[0, :, k]) for k, n in enumerate(names)}

    def second_derivatives(
        self, names: Sequence[str] | None = None
    ) -> tuple[
        dict[str, tuple[IntervalMatrix, IntervalMatrix]],
        dict[tuple[str, str], tuple[IntervalMatrix, IntervalMatrix]],
    ]:
        """First and second partial derivatives of (A, B2) over the box.

        ``names`` are the parameters to differentiate by (default: the
        uncertain ones); they may be point values, which gives the derivatives
        at that point. Returns ({p: (dA, dB2)}, {(p, q): (d2A, d2B2)}).
        """
        names = list(self.uncertain) if names is None else list(names)
        tape, lo, hi = self._recorded(names)
        _, (glo, ghi), (hlo, hhi) = tape.hyperduals(lo, hi)
        first = {n: _pair(glo[:, k], ghi[:, k]) for k, n in enumerate(names)}
        pairs = [(a, b) for j, a in enumerate(names) for b in names[j:]]
        second = {ab: _pair(hlo[:, q], hhi[:, q]) for q, ab in enumerate(pairs)}
        return first, second

    def point_matrices(
        self, values: Mapping[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Floating-point A and B2 (road) at given parameter values, for sampling.

        ``values`` maps uncertain parameter names to floats or equal-length
        1-D arrays; the rest take the model's (midpoint) values. Returns
        arrays of shape (..., 4, 4) and (..., 4, 1). Not rigorous: this is the
        Monte Carlo reference, not an enclosure.
        """
        names = list(values or {})
        arrays = [np.asarray(values[n], dtype=np.float64) for n in names] if values else []
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
        columns = [np.broadcast_to(a, shape).ravel() for a in arrays]
        size = math.prod(shape)
        stacked = np.stack(columns, axis=-1) if columns else np.zeros((size, 0))
        points = np.ascontiguousarray(stacked)
        tape, _, _ = self._recorded(names, midpoints=True)
        e = tape.floats(points)
        A = np.zeros((e.shape[0], 4, 4))
        A[:, 0, 1] = A[:, 2, 3] = 1.0
        B2 = np.zeros((e.shape[0], 4, 1))
        for k, key in enumerate(_CELLS):
            if key in _A_INDEX:
                A[(slice(None), *_A_INDEX[key])] = e[:, k]
        B2[:, 1, 0], B2[:, 3, 0] = e[:, _CELLS.index("b2_2")], e[:, _CELLS.index("b2_4")]
        return A.reshape(*shape, 4, 4), B2.reshape(*shape, 4, 1)

    def enclose_points(
        self, values: Mapping[str, ArrayLike]
    ) -> tuple[IntervalMatrix, IntervalMatrix]:
        """Rigorous A and B2 (road) at a batch of parameter values: the
        enclosing counterpart of :meth:`point_matrices`.

        ``values`` maps parameter names to equal-length 1-D arrays of P
        values; the other parameters keep the model's own (interval) values.
        Returns interval matrices of shape (P, 4, 4) and (P, 4, 1), each
        containing the exact matrices at its point.

        >>> m = MacPherson.paper()
        >>> A, B2 = m.enclose_points({"ks": [20000.0, 22000.0]})
        >>> A.shape, bool(A.contains(m.replace(ks=22000.0).point_matrices()[0])[1].all())
        ((2, 4, 4), True)
        """
        arrays = {}
        for name, v in values.items():
            if name not in PHYSICAL:
                raise ValueError(f"unknown parameter {name!r}; expected one of {PHYSICAL}")
            arr = as_float_array(v, name)
            if arr.ndim != 1:
                raise ValueError(f"{name} must be a 1-D array of values, got shape {arr.shape}")
            arrays[name] = arr
        if len({a.size for a in arrays.values()}) != 1:
            raise ValueError("values must hold equal-length arrays, at least one")
        names = list(arrays)
        points = np.ascontiguousarray(np.stack([arrays[n] for n in names], axis=-1))
        tape, _, _ = self._recorded(names)
        clo, chi = tape.intervals(points, points)
        P = points.shape[0]
        A = (np.zeros((P, 4, 4)), np.zeros((P, 4, 4)))
        B2 = (np.zeros((P, 4, 1)), np.zeros((P, 4, 1)))
        for out, bound in zip(A, (clo, chi)):
            out[:, 0, 1] = out[:, 2, 3] = 1.0
            for k, key in enumerate(_CELLS):
                if key in _A_INDEX:
                    out[(slice(None), *_A_INDEX[key])] = bound[:, k]
        for out, bound in zip(B2, (clo, chi)):
            out[:, 1, 0], out[:, 3, 0] = (
                bound[:, _CELLS.index("b2_2")],
                bound[:, _CELLS.index("b2_4")],
            )
        return IntervalMatrix._trusted(*A), IntervalMatrix._trusted(*B2)

    # -- outputs --------------------------------------------------------------
    def output_rows(
        self,
    ) -> dict[
        str, tuple[NDArray[np.float64], NDArray[np.float64], float, float, NDArray[np.float64]]
    ]:
        """The named outputs of ``simulate(..., outputs=...)``, linearized like A.

        Each is y = C x + D z_r + K x', given as (C lo, C hi, D lo, D hi, K)
        over the states (z_s, z_s_dot, theta, theta_dot); C's geometric
        factors are enclosures, so lo and hi differ by rounding.

        - ``body_acc``: z_s'', the body's vertical acceleration (m/s²).
        - ``susp_travel``: the change in strut length l(theta) - l(0) ≈
          l'(0) theta (m); negative as the wheel rises and the strut shortens.
        - ``tyre_deflection``: z_C - z_r ≈ z_s + l_C cos(theta0) theta - z_r,
          the wheel centre's height over the road (m), negative when the tyre
          is compressed.
        - ``z_s`` and ``theta`` are states, listed for completeness.

        >>> rows = MacPherson.paper().output_rows()
        >>> sorted(rows)
        ['body_acc', 'susp_travel', 'theta', 'tyre_deflection', 'z_s']
        >>> rows["body_acc"][4].tolist()   # z_s'' is the derivative of z_s_dot
        [0.0, 1.0, 0.0, 0.0]
        """
        g = self._geometry
        zero = np.zeros(4)

        def row(c: dict[int, Any], d: float = 0.0, k: int | None = None) -> Any:
            lo, hi = zero.copy(), zero.copy()
            for i, v in c.items():
                iv = _as_interval(v)
                lo[i], hi[i] = iv.lo, iv.hi
            kk = zero.copy()
            if k is not None:
                kk[k] = 1.0
            return lo, hi, d, d, kk

        tyre = g.L * g.c  # an enclosure of l_C cos(theta0)
        return {
            "z_s": row({0: 1.0}),
            "theta": row({2: 1.0}),
            "body_acc": row({}, k=1),
            "susp_travel": row({2: g.P}),
            "tyre_deflection": row({0: 1.0, 2: tyre}, d=-1.0),
        }

    # -- the nonlinear model --------------------------------------------------
    def rhs(
        self,
        x: Any,
        f_a: float = 0.0,
        z_r: float = 0.0,
        f_d: float = 0.0,
        values: Mapping[str, float] | None = None,
    ) -> NDArray[np.float64]:
        """The nonlinear state derivative x' = f(x, f_a, z_r, f_d), in floats.

        Lagrange's equations of T, V and D (docs/model.md), solved for the
        accelerations. Parameters take ``values`` or the model's midpoints.
        """
        p = {n: _as_interval(getattr(self, n)).mid for n in PHYSICAL}
        p.update(values or {})
        z, zd, th, thd = (float(v) for v in x)
        L = self.lC
        phi = th - self.theta0  # the arm's angle to the horizontal
        a = self.lA**2 + self.lB**2
        b = 2.0 * self.lA * self.lB
        beta = self.alpha + self.theta0 - th  # the angle AOB
        length = math.sqrt(a - b * math.cos(beta))
        length0 = math.sqrt(a - b * math.cos(self.alpha + self.theta0))
        dl = -b * math.sin(beta) / (2.0 * length)  # dl / dtheta
        tyre = z + L * (math.sin(phi) + math.sin(self.theta0)) - z_r  # z_C - z_r
        ms, mu = p["ms"], p["mu"]
        mass = np.array([[ms + mu, mu * L * math.cos(phi)], [mu * L * math.cos(phi), mu * L * L]])
        f_a_total = f_a - p["c_sky"] * zd
        force = np.array(
            [
                mu * L * math.sin(phi) * thd**2 - p["kt"] * tyre - f_d,
                -p["ks"] * (length - length0) * dl
                - p["kt"] * tyre * L * math.cos(phi)
                - p["cp"] * dl * dl * thd
                + f_a_total * dl,
            ]
        )
        zdd, thdd = np.linalg.solve(mass, force)
        return np.array([zd, zdd, thd, thdd])

    # -- internals ----------------------------------------------------------
    def _enclose_geometry(self) -> _Geometry:
        return _geometry(self.lA, self.lB, self.lC, self.alpha, self.theta0)

    # -- value semantics ------------------------------------------------------
    def _key(self) -> tuple[tuple[str, float, float], ...]:
        """Every parameter as (kind, lo, hi): an Interval differs from a float
        even when it is a point, as their reprs do."""
        out = []
        for n in (*PHYSICAL, *GEOMETRY):
            v = getattr(self, n)
            if isinstance(v, Interval):
                out.append(("interval", v.lo, v.hi))
            else:
                out.append(("float", v, v))
        return tuple(out)

    def __eq__(self, other: object) -> bool:
        """Models are equal when every parameter is: floats by value, intervals
        by their bounds.

        >>> MacPherson.paper_uncertain() == MacPherson.paper_uncertain()
        True
        >>> MacPherson(ks=20_000.0) == MacPherson(ks=(20_000.0, 20_000.0))
        False
        """
        if not isinstance(other, MacPherson):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        # Immutable, so hashable; equal keys (0.0 and -0.0 too) hash alike.
        return hash(self._key())

    def __repr__(self) -> str:
        """The constructor call for the parameters that differ from the defaults;
        it evaluates back to an equal model given ``from ivexpm import
        MacPherson, Interval`` (repr(float) reads back to the same float).

        >>> MacPherson(ks=(19_960, 20_040), lC=0.3)
        MacPherson(ks=Interval(19960.0, 20040.0), lC=0.3)
        """
        default = MacPherson._key_of(DEFAULTS)
        # A zero of the other sign is shown too, so the repr gives back the very floats.
        changed = [
            f"{n}={getattr(self, n)!r}"
            for n, mine, base in zip((*PHYSICAL, *GEOMETRY), self._key(), default)
            if mine != base or math.copysign(1.0, mine[1]) != math.copysign(1.0, base[1])
        ]
        return f"MacPherson({', '.join(changed)})"

    @staticmethod
    def _key_of(values: Mapping[str, float]) -> tuple[tuple[str, float, float], ...]:
        return tuple(("float", values[n], values[n]) for n in (*PHYSICAL, *GEOMETRY))


@functools.lru_cache(maxsize=64)
def _geometry(lA_: float, lB_: float, lC: float, alpha: float, theta0: float) -> _Geometry:
    """The geometric constants as tight intervals. Cached: the tight method builds
    a model per half-box and per vertex, all with the same geometry."""
    lA, lB = Interval(lA_), Interval(lB_)
    a = lA.sqr() + lB.sqr()
    b = 2.0 * lA * lB
    # The angle alpha + theta0, summed outward, then its sin and cos by the core.
    angle = Interval(alpha) + theta0
    sin_b, cos_b = angle.sin(), angle.cos()
    strut2 = a - b * cos_b
    if strut2.lo <= 0.0:
        raise ValueError("lA, lB and alpha + theta0 give a strut of zero length")
    P = -(b * sin_b) / (2.0 * strut2.sqrt())
    return _Geometry(
        L=Interval(lC),
        c=Interval(theta0).cos(),
        S=Interval(theta0).sin().sqr(),
        P=P,
        G=P.sqr(),
    )


def _relative_box(rel: Mapping[str, float]) -> dict[str, ParameterValue]:
    return {n: (DEFAULTS[n] * (1 - r), DEFAULTS[n] * (1 + r)) for n, r in rel.items()}


def _as_interval(v: float | Interval) -> Interval:
    return v if isinstance(v, Interval) else Interval(v)


def _physical(name: str, value: object) -> float | Interval:
    if isinstance(value, Interval):
        lo, hi = value.lo, value.hi
    elif isinstance(value, tuple):
        if len(value) != 2:
            raise ValueError(f"{name} must be a float or a (lo, hi) pair, got {value!r}")
        lo, hi = (_real(name, v) for v in value)
    else:
        lo = hi = _real(name, value)
    if math.isnan(lo) or math.isnan(hi):
        raise ValueError(f"{name} must not be NaN")
    if lo > hi:
        raise ValueError(f"{name}: lower bound {lo} exceeds upper bound {hi}")
    if math.isinf(lo) or math.isinf(hi):
        raise ValueError(f"{name} must be finite, got [{lo}, {hi}]")
    if name in ("ms", "mu", "ks", "kt") and lo <= 0.0:
        raise ValueError(f"{name} must be positive, got lower bound {lo}")
    if name in ("cp", "c_sky") and lo < 0.0:
        raise ValueError(f"{name} must be non-negative, got lower bound {lo}")
    if isinstance(value, (Interval, tuple)):
        return Interval(lo, hi)
    return lo


def _geometric(name: str, value: object) -> float:
    if isinstance(value, (Interval, tuple)):
        raise TypeError(f"{name} is geometry and must be a float, got {type(value).__name__}")
    v = _real(name, value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if name in ("lA", "lB", "lC") and v <= 0.0:
        raise ValueError(f"{name} must be positive, got {v}")
    return v


def _real(name: str, value: object) -> float:
    return real(value, name)
