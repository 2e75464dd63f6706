"""Interval simulation: every response the parameter box allows, in one run.

For x' = A x + B u with the input augmented into the state (``ivexpm.inputs``),
the state at each time is x(t_k) = exp(Ã t_k) x̃0 exactly. Each exp(Ã t_k) is
enclosed by ``ivexpm.expm`` and multiplied by x̃0 in interval arithmetic, so
the envelope holds for every A in the interval matrix, at every time.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any, Union, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm import _tape, refine, tight
from ivexpm._fpenv import nearest_rounding
from ivexpm._progress import progress as progress_bar
from ivexpm._validate import as_float_array, count, flag, real
from ivexpm.envelope import Envelope
from ivexpm.exponential import METHODS, Method, expm
from ivexpm.inner import float_trajectories, improve, inner_bounds
from ivexpm.inputs import Input, augment, check_road
from ivexpm.matrix import IntervalMatrix
from ivexpm.models import MacPherson
from ivexpm.outputs import resolve as resolve_outputs
from ivexpm.outputs import unscale
from ivexpm.tube import segments

System = Union[MacPherson, tight.ParametricMatrix, tuple[Any, Any]]

# `method=None` uses the dependency-aware method (ivexpm.tight); the paper's
# schemes stay selectable by name.
BEST_METHOD = "tight"
SIMULATION_METHODS = ("tight", *METHODS)
DEFAULT_TIMES = np.linspace(0.0, 10.0, 1001)
# The largest ``max_pieces`` accepted: each piece costs up to one tight
# enclosure of its own (about 0.1 s on the default grid).
MAX_PIECES_LIMIT = 65_536
# The most times a simulation (or a design.Scenario) takes. Memory grows by a
# few kB per time (the envelope, the inner bounds and the refinement's pieces
# hold (times, states) arrays), and time by about 10 ms per time on the paper's
# model: 10^5 times take hours. Larger grids raise ValueError.
MAX_TIMES = 100_000
# Times per pass of the enclosure: the tight engine holds its sensitivities,
# Taylor models and face bounds for every time of a pass (about 65 kB per time
# on the paper's snap), so longer grids are enclosed in passes of this many
# and its memory stays bounded. Above the default grid's 1001 points, so that
# grid is one pass as before.
_PASS_TIMES = 2048
# Times per call to the core when a progress bar is shown.
_CHUNK = 50


def check_times(times: ArrayLike | None) -> NDArray[np.float64]:
    """Validated times: 1-D, finite, non-negative, strictly increasing and at
    most :data:`MAX_TIMES` of them."""
    if times is None:
        return DEFAULT_TIMES.copy()
    t = as_float_array(times, "times")
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"times must be a non-empty 1-D array, got shape {t.shape}")
    if t.size > MAX_TIMES:
        raise ValueError(
            f"times has {t.size} points, more than MAX_TIMES = {MAX_TIMES}"
            " (ivexpm.simulation.MAX_TIMES); split the run into shorter grids"
        )
    if not np.isfinite(t).all():
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ValueError(f"times[{k}] is not finite: {t[k]}")
    if (t < 0).any():
        k = int(np.flatnonzero(t < 0)[0])
        raise ValueError(f"times[{k}] is negative: {t[k]}")
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ValueError(
            f"times must be strictly increasing: times[{k}] = {t[k]} follows {t[k - 1]}"
        )
    return t


def system_matrices(
    system: System,
) -> tuple[IntervalMatrix, IntervalMatrix, IntervalMatrix, IntervalMatrix, tuple[str, ...]]:
    """(A, B, nominal A, nominal B, state names) of a model, a family or an (A, B) pair."""
    if isinstance(system, MacPherson):
        ss = system.state_space()
        nom = system.nominal.state_space()
        return ss.A, ss.B2, nom.A, nom.B2, ss.states
    family, B_in = _family_and_input(system)
    if family is not None:
        n = family.box.shape[-1]
        B = IntervalMatrix(np.zeros((n, 1))) if B_in is None else _input_matrix(B_in, n)
        A_c = family.at(np.zeros((1, np.size(family.radius))))[0]
        states = tuple(f"x{i}" for i in range(n))
        return family.box, B, IntervalMatrix(A_c.mid), IntervalMatrix(B.mid), states
    if isinstance(system, tuple) and len(system) == 2:
        A = _as_matrix(system[0], "A")
        B = _as_matrix(system[1], "B")
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"A must be a square matrix, got shape {A.shape}")
        if B.ndim == 1:
            B = IntervalMatrix(B.lo[:, None], B.hi[:, None])
        if B.shape != (A.shape[0], 1):
            raise ValueError(f"B must have shape ({A.shape[0]}, 1), got {B.shape}")
        n = A.shape[0]
        states = tuple(f"x{i}" for i in range(n))
        return A, B, IntervalMatrix(A.mid), IntervalMatrix(B.mid), states
    raise TypeError(
        "system must be a MacPherson model, an (A, B) pair, or a tight.ParametricMatrix"
        f" (optionally with B), got {type(system).__name__}"
    )


def _family_and_input(system: Any) -> tuple[tight.ParametricMatrix | None, Any]:
    """(family, B or None) when ``system`` is a family A(p) or a (family, B) pair."""
    if isinstance(system, tight.ParametricMatrix):
        return system, None
    if isinstance(system, tuple) and len(system) == 2:
        if isinstance(system[0], tight.ParametricMatrix):
            return system[0], system[1]
    return None, None


def _input_matrix(B_in: Any, n: int) -> IntervalMatrix:
    B = _as_matrix(B_in, "B")
    if B.ndim == 1:
        B = IntervalMatrix(B.lo[:, None], B.hi[:, None])
    if B.shape != (n, 1):
        raise ValueError(f"B must have shape ({n}, 1), got {B.shape}")
    return B


@nearest_rounding
def simulate(
    system: System,
    times: ArrayLike | None = None,
    *,
    x0: ArrayLike | None = None,
    road: Input | None = None,
    method: str | None = None,
    second_order: bool | None = None,
    splits: int | None = None,
    taylor_levels: int | None = None,
    taylor_pieces: int | None = None,
    tube: bool = False,
    inner: bool | None = None,
    tol: float | None = None,
    budget: float | None = None,
    max_pieces: int | None = None,
    outputs: Any = None,
    progress: bool = False,
    modal: bool = True,
) -> Envelope:
    """Encloses the response of ``system`` at ``times`` for every parameter in its box.

    Parameters
    ----------
    system : MacPherson, (A, B), ParametricMatrix or (ParametricMatrix, B)
        A model, or interval matrices A (n, n) and B (n, 1) of x' = A x + B u,
        or a family A(p) such as :func:`ivexpm.tight.function_family` builds
        (with a constant B when there is a road). For a MacPherson model the
        input is the road z_r (B2).
    times : 1-D array_like, optional
        Non-negative, strictly increasing, at most :data:`MAX_TIMES` points.
        Default: 0 to 10 s, 1001 points.
    x0 : array_like, shape (n,), optional
        The initial state; zero by default. ``ivexpm.inputs.SNAP`` is the
        paper's 10 cm transient.
    road : Step or Sine, optional
        The input u(t), handled exactly by state augmentation: a
        :class:`~ivexpm.inputs.Step`, a :class:`~ivexpm.inputs.Sine`, or any
        object with the :class:`~ivexpm.inputs.Input` protocol's ``dynamics``
        method; anything else raises ``TypeError``.
    method : str, optional
        ``"tight"`` (the default): the dependency-aware enclosure of
        :mod:`ivexpm.tight`, which keeps the link between the matrix entries
        and the parameters. Or one of the paper's schemes,
        :data:`ivexpm.METHODS`, applied to the interval matrix.
    second_order : bool, optional
        For ``method="tight"``: add the Hessian terms, which tighten the
        envelope where monotonicity cannot be certified, at d(d+1)/2 more
        block kernels per squaring for d uncertain parameters. Default: on
        for d <= 12 (:data:`ivexpm.tight.SECOND_ORDER_MAX`). Only
        ``True``, ``False`` (numpy's too) and ``None`` are accepted.
    splits : int, optional
        For ``method="tight"``: levels of bisection of the parameter box where
        parameters of unknown sign still weigh on a bound. Default:
        :func:`ivexpm.tight.default_splits` (none with second order; in
        first order 6 for up to 2 parameters, else none). At most
        :data:`ivexpm.tight.SPLITS_LIMIT` (8): each level can
        double the work.
    taylor_levels : int, optional
        For ``method="tight"``: the order-2 Taylor models in the parameters
        are computed on 2^taylor_levels pieces of the box, halved along the
        parameters that weigh most in their second-order terms. Each level
        roughly halves their remainder and doubles their cost. Default:
        :data:`ivexpm.tight.TAYLOR_LEVELS` (2); 0 models the whole box at once.
        At most :data:`ivexpm.tight.TAYLOR_LEVELS_LIMIT` (11).
    taylor_pieces : int, optional
        For ``method="tight"``: then, while a piece limits the envelope at some
        (time, state) point with twice its remainder above 0.4 % of the width
        there, the worst such piece is halved, up to this many pieces in all.
        Default: :data:`ivexpm.tight.TAYLOR_MAX_PIECES` (64), fewer from 17
        states on, where each piece costs more
        (:data:`ivexpm.tight.TAYLOR_PIECE_WORK`); at most
        2^taylor_levels turns it off. At most
        :data:`ivexpm.tight.TAYLOR_PIECES_LIMIT` (512).
    tube : bool
        Also bound every time between grid points (see :mod:`ivexpm.tube`):
        the envelope's ``segment_lo``/``segment_hi`` and ``bounds_at``.
    inner : bool, optional
        Also compute certified inner bounds (:mod:`ivexpm.inner`): values
        the response certainly takes, from rigorous point solutions, so that
        :meth:`Envelope.tightness` bounds the envelope's overestimation.
        Default: on for ``method="tight"``, off for the paper's schemes.
        Needs a bounded box.
    tol : float, optional
        For ``method="tight"`` with inner bounds: bisect the parameter box
        (:mod:`ivexpm.refine`) until every bound lies within ``tol`` times
        the state's peak |x| of the inner bound, or until the budget runs
        out. Default :data:`ivexpm.refine.TOL` (0.01); the paper's box meets
        it without a bisection. ``0`` refines until the budget ends.
    budget : float, optional
        The refinement's time limit in seconds; None (the default) sets none.
        However it stops, the envelope is guaranteed.
    max_pieces : int, optional
        The most pieces the refinement may cut the box into: default
        :data:`ivexpm.refine.MAX_PIECES` (64), at most
        :data:`MAX_PIECES_LIMIT`; 1 turns the refinement off. Unlike a time
        budget it gives the same envelope on any machine.
    outputs : sequence of str, or (C, D), optional
        Outputs to enclose as columns of the envelope, after the states:
        names (a state's, or a model's named outputs, such as
        :meth:`ivexpm.models.MacPherson.output_rows`'s ``body_acc``), or
        matrices C (m, n) and D (m,) of y = C x + D u, named ``y0``, ``y1``,
        ... Each output keeps its dependency on the parameters (see
        :mod:`ivexpm.outputs`), which bounding C times the state box would lose.
        At most :data:`ivexpm.outputs.MAX_OUTPUTS` outputs.
    modal : bool
        For ``method="tight"`` and a family with an expression tape (a
        MacPherson model, :func:`ivexpm.tight.function_family`): also bound
        each mode's term over pieces of the box with the core's modal engine
        (:func:`ivexpm.tight.modal_bounds`) and keep the tighter bound per
        entry. Default on; states only, not yet outputs.
    progress : bool
        Show a progress bar (when ``tqdm`` is installed).

    Raises
    ------
    ValueError
        For bad times or initial states, an unknown method, or a size above
        its limit; the message names the argument and the limit (among them
        :data:`MAX_TIMES` times and :data:`ivexpm.outputs.MAX_OUTPUTS` outputs).
    MemoryError
        When the core cannot allocate its arrays.
    TypeError
        For arguments of the wrong type: a float or bool as a size, anything
        but a bool (or None) as a flag, a road that is not an input.

    Examples
    --------
    >>> from ivexpm.models import MacPherson
    >>> from ivexpm.inputs import SNAP
    >>> env = simulate(MacPherson.paper_uncertain(), [0.0, 0.5, 1.0], x0=SNAP)
    >>> env.lo.shape, env.states[0]
    ((3, 4), 'z_s')
    >>> bool(env.lo[2, 0] < env.nominal[2, 0] < env.hi[2, 0])
    True
    """
    if method is None:
        method = BEST_METHOD
    if not isinstance(method, str):
        raise TypeError(f"method must be a string or None, got {type(method).__name__}")
    if method not in SIMULATION_METHODS:
        known = ", ".join(SIMULATION_METHODS)
        raise ValueError(f"unknown method {method!r}; expected one of {known}")
    t = check_times(times)
    splits, taylor_levels, taylor_pieces = tight.check_sizes(splits, taylor_levels, taylor_pieces)
    if second_order is not None:
        second_order = flag(second_order, "second_order")
    tube = flag(tube, "tube")
    modal = flag(modal, "modal")
    if inner is not None:
        inner = flag(inner, "inner")
    progress = flag(progress, "progress")
    tol_value = refine.TOL if tol is None else real(tol, "tol")
    if not (tol_value >= 0 and math.isfinite(tol_value)):
        raise ValueError(
            f"tol must be a finite number >= 0 (max_pieces=1 turns the refinement off),"
            f" got {tol_value}"
        )
    seconds = None if budget is None else real(budget, "budget")
    if seconds is not None and not seconds >= 0:
        raise ValueError(f"budget must be a number of seconds >= 0, got {seconds}")
    pieces = (
        refine.MAX_PIECES
        if max_pieces is None
        else count(max_pieces, "max_pieces", MAX_PIECES_LIMIT, minimum=1)
    )
    road = check_road(road)
    A, B, A_nom, B_nom, states = system_matrices(system)
    n = A.shape[0]
    x = np.zeros(n) if x0 is None else as_float_array(x0, "x0")
    if x.shape != (n,):
        raise ValueError(f"x0 must have shape ({n},), got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError(f"x0[{int(np.flatnonzero(~np.isfinite(x))[0])}] is not finite")

    lo_aug, hi_aug, x_aug = augment(A.lo, A.hi, B.lo, B.hi, x, road)
    nlo, nhi, _ = augment(A_nom.lo, A_nom.hi, B_nom.lo, B_nom.hi, x, road)
    A_aug = IntervalMatrix(lo_aug, hi_aug)
    A_nom_aug = IntervalMatrix(nlo, nhi)
    names, omap = (
        ((), None)
        if outputs is None
        else resolve_outputs(
            outputs,
            states,
            system.output_rows() if isinstance(system, MacPherson) else {},
            x_aug.size,
            road is not None,
        )
    )
    plant = n  # the system's own states; the outputs follow them
    gmap = omap  # the outputs as G carries them: each scaled by a power of two
    scale = still = None
    if omap is not None:
        with np.errstate(all="ignore"):
            y0 = omap.start(A_aug, x_aug)
            y0_nominal = omap.start(A_nom_aug, x_aug).mid[:, 0]
            still = omap.still(A_aug)
        gmap, scale = omap.scaled(A_aug)
        A_aug, A_nom_aug = gmap.matrix(A_aug), gmap.matrix(A_nom_aug)
        x_aug = gmap.initial(x_aug)
        n = plant + omap.m
        states = (*states, *omap.names)

    def family_of(sys: System) -> tight.ParametricMatrix:
        base = parametric_family(sys, road)
        return base if gmap is None else gmap.family(base)

    def response(M: IntervalMatrix, ts: NDArray[np.float64], how: str) -> IntervalMatrix:
        return expm(M, ts, method=cast(Method, how)) @ x_aug

    N = x_aug.size
    lo = np.empty((t.size, N))  # every augmented state: a tube needs the inputs' too
    hi = np.empty((t.size, N))
    bounded = bool(np.isfinite(A_aug.lo).all() and np.isfinite(A_aug.hi).all())
    if method == "tight" and not bounded:
        method = "scaling_squaring"  # no family over an unbounded box
    family = family_of(system) if method == "tight" else None
    if family is not None and not tight.tight_applies(N, int(np.size(family.radius)), 3):
        family, method = None, "scaling_squaring"
    for sl in _chunks(t.size, progress, f"simulate ({method})"):
        if family is not None:
            ylo, yhi = tight.enclose(
                family,
                t[sl],
                x_aug[:, None],
                splits=splits,
                second_order=second_order,
                taylor_levels=taylor_levels,
                taylor_pieces=taylor_pieces,
            )
            lo[sl], hi[sl] = ylo[:, :, 0], yhi[:, :, 0]
        else:
            X = response(A_aug, t[sl], method)
            lo[sl], hi[sl] = X.lo, X.hi
    if modal and family is not None and gmap is None:
        # The modal engine's bounds hold too; where they are tighter (wide
        # boxes at late times, where polynomials in p lose the phase) they win.
        by_modes = tight.modal_bounds(family, t, x_aug, known=(lo, hi))
        if by_modes is not None:
            lo, hi = np.maximum(lo, by_modes[0]), np.minimum(hi, by_modes[1])
    if still is not None and still.any():
        # Δ' = 0 for these outputs: Δ = 0 exactly, below any enclosure's floor.
        cols = plant + np.flatnonzero(still)
        lo[:, cols] = hi[:, cols] = 0.0
    nominal = response(A_nom_aug, t, "scaling_squaring").mid[:, :n]
    inner_lo = inner_hi = None
    if inner is None:
        # On for the tight method, where the family can solve points.
        inner = family is not None and family.points is not None and family.ends is not None
    if inner:
        if not bounded:
            raise ValueError("inner bounds need a bounded box: A has infinite entries")
        of = family if family is not None else family_of(system)
        if of.points is None or of.ends is None:
            raise ValueError(
                "inner bounds need a family with points and ends (see ParametricMatrix)"
            )
        if of.ends[0].size:
            inner_lo, inner_hi = inner_bounds(
                of.points, of.ends[0], of.ends[2], t, x_aug, n, floats_at=of.float_points
            )
            inner_lo, inner_hi = _search_worst_times(of, t, x_aug, n, lo, hi, inner_lo, inner_hi)
            if family is not None and pieces > 1:
                lo[:, :n], hi[:, :n], inner_lo, inner_hi, _ = refine.refine(
                    family,
                    t,
                    x_aug,
                    lo[:, :n],
                    hi[:, :n],
                    inner_lo,
                    inner_hi,
                    _piece_bound(x_aug, n, splits, second_order),
                    tol=tol_value,
                    budget=seconds,
                    max_pieces=pieces,
                    progress=progress,
                )
        else:
            # No parameter: the envelope is the one point solution, and its
            # (empty) inner bound is that solution's bounds swapped.
            inner_lo, inner_hi = hi[:, :n], lo[:, :n]
    if inner_lo is not None and inner_hi is not None:
        # Clamped into the envelope, still rigorous: a nonempty inner bound lies
        # in the true range, inside [lo, hi] already; an empty one (its ends are
        # point solutions' bounds, swapped) may stick out by rounding, and
        # clamping it can at most make it the one point lo = hi, which is then
        # the solution's exact value.
        inner_lo = np.minimum(inner_lo, hi[:, :n])
        inner_hi = np.maximum(inner_hi, lo[:, :n])
    seg_lo = seg_hi = None
    if tube:
        seg_lo, seg_hi = (s[:, :n] for s in segments(A_aug, t, lo, hi))
    lo, hi = lo[:, :n], hi[:, :n]
    if omap is not None:
        assert scale is not None and still is not None
        # The columns hold factor·(y(t) - y(0)) so far.
        lo, hi, seg_lo, seg_hi, inner_lo, inner_hi = _unscale(
            scale, still, plant, lo, hi, seg_lo, seg_hi, inner_lo, inner_hi
        )
        lo, hi, seg_lo, seg_hi, inner_lo, inner_hi = _add_start(
            y0, plant, lo, hi, seg_lo, seg_hi, inner_lo, inner_hi
        )
        nominal = nominal.copy()
        nominal[:, plant:] = nominal[:, plant:] / scale + y0_nominal
    return Envelope(
        t, lo, hi, nominal, states, method, tube, seg_lo, seg_hi, inner_lo, inner_hi, names
    )


def nominal_responses(
    systems: Iterable[System],
    times: ArrayLike | None = None,
    *,
    x0: ArrayLike | None = None,
    road: Input | None = None,
    outputs: Any = None,
) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    """(names, Y): the nominal responses of several systems at ``times`` in
    floating point, states then outputs, Y of shape (J, k, n + m).

    Each system's nominal (point) matrices are solved by their eigen-
    decompositions, all at once, so it is far faster than ``simulate`` and
    proves nothing: it is for choosing what to enclose (as
    :func:`ivexpm.design.pave` does), never for bounding. The systems share
    their states and outputs; the arguments are ``simulate``'s.

    >>> from ivexpm.models import MacPherson
    >>> names, Y = nominal_responses([MacPherson.paper()] * 2, [0.0, 1.0],
    ...                              x0=(0.1, 0.0, 0.0, 0.0), outputs=["body_acc"])
    >>> names[-1], Y.shape
    ('body_acc', (2, 2, 5))
    """
    t = check_times(times)
    road = check_road(road)
    mats: list[NDArray[np.float64]] = []
    rows: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    names: tuple[str, ...] = ()
    x_aug = np.zeros(0)
    for system in systems:
        _, _, A, B, states = system_matrices(system)
        n = A.shape[0]
        x = np.zeros(n) if x0 is None else as_float_array(x0, "x0")
        if x.shape != (n,):
            raise ValueError(f"x0 must have shape ({n},), got {x.shape}")
        lo, hi, x_aug = augment(A.lo, A.hi, B.lo, B.hi, x, road)
        named = system.output_rows() if isinstance(system, MacPherson) else {}
        omap = None
        if outputs is not None:
            _, omap = resolve_outputs(outputs, states, named, x_aug.size, road is not None)
        names = (*states, *(() if omap is None else omap.names))
        mats.append(0.5 * lo + 0.5 * hi)
        if omap is not None:
            rows.append((omap.C.mid, omap.K.mid))
    if not mats:
        raise ValueError("systems must hold at least one system")
    A_all = np.stack(mats)
    X = float_trajectories(A_all, t, x_aug)  # (J, k, N)
    n = len(names) - (rows[0][0].shape[0] if rows else 0)
    if not rows:
        return names, X[:, :, :n]
    # y = C x̃ + K x̃', with x̃' = Ã x̃, for every system and time at once.
    C, K = (np.stack(m) for m in zip(*rows))
    dX = np.einsum("jkm,jim->jki", X, A_all)
    Y = np.einsum("jkm,jim->jki", X, C) + np.einsum("jkm,jim->jki", dX, K)
    return names, np.concatenate([X[:, :, :n], Y], axis=-1)


def _unscale(
    factor: NDArray[np.float64],
    still: NDArray[np.bool_],
    plant: int,
    *bounds: NDArray[np.float64] | None,
) -> tuple[Any, ...]:
    """The output columns (after ``plant``) of (lo, hi, seg_lo, seg_hi,
    inner_lo, inner_hi) divided by the outputs' scale factors, outward for the
    envelope and the tube, inward for the inner bounds; Δ = 0 exactly where
    the output is still (see :meth:`ivexpm.outputs.OutputMap.still`)."""
    out: list[NDArray[np.float64] | None] = []
    for k in range(0, len(bounds), 2):
        a, b = bounds[k], bounds[k + 1]
        if a is None or b is None:
            out += [a, b]
            continue
        a, b = a.copy(), b.copy()
        a[:, plant:], b[:, plant:] = unscale(a[:, plant:], b[:, plant:], factor, inward=k == 4)
        # Its range is {0}: 0 is a value it takes, and bounds it.
        a[:, plant:] = np.where(still, 0.0, a[:, plant:])
        b[:, plant:] = np.where(still, 0.0, b[:, plant:])
        out += [a, b]
    return tuple(out)


def _add_start(
    y0: IntervalMatrix,
    plant: int,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    seg_lo: NDArray[np.float64] | None,
    seg_hi: NDArray[np.float64] | None,
    inner_lo: NDArray[np.float64] | None,
    inner_hi: NDArray[np.float64] | None,
) -> tuple[Any, ...]:
    """The output columns (after ``plant``) shifted by y(0): outward for the
    envelope and the tube, inward for inner bounds.

    With y(0) in [a, b] for every p of the box, [Δlo + b, Δhi + a] is an inner
    bound of y(t) = y(0) + Δ(t), whether y(0) is one real number only
    enclosed (0.1 l'(0) is no float) or depends on p: some p1 has Δ(p1) <= Δlo,
    so y(p1) <= Δlo + b, some p2 has y(p2) >= Δhi + a, and y(t; .) takes
    every value between on the connected box (docs/algorithms.md, Outputs)."""
    a, b = y0.lo[:, 0], y0.hi[:, 0]

    def outward(x: NDArray[np.float64] | None, y: NDArray[np.float64] | None) -> tuple[Any, Any]:
        if x is None or y is None:
            return x, y
        # The core's interval sum: outward rounded, exact where the sum is.
        total = IntervalMatrix(x[:, plant:], y[:, plant:]) + IntervalMatrix(a, b)
        x, y = x.copy(), y.copy()
        x[:, plant:], y[:, plant:] = total.lo, total.hi
        return x, y

    lo, hi = outward(lo, hi)
    seg_lo, seg_hi = outward(seg_lo, seg_hi)
    if inner_lo is not None and inner_hi is not None:
        inner_lo, inner_hi = inner_lo.copy(), inner_hi.copy()
        # Shifted by the far ends of y(0): [Δlo + b, Δhi + a], rounded inward.
        ilo = _sum_rounded(inner_lo[:, plant:], b, up=True)
        ihi = _sum_rounded(inner_hi[:, plant:], a, up=False)
        empty = np.isnan(ilo) | np.isnan(ihi)
        inner_lo[:, plant:] = np.where(empty, hi[:, plant:], ilo)
        inner_hi[:, plant:] = np.where(empty, lo[:, plant:], ihi)
        # Clamped into the envelope, as simulate does for the states.
        inner_lo = np.minimum(inner_lo, hi)
        inner_hi = np.maximum(inner_hi, lo)
    return lo, hi, seg_lo, seg_hi, inner_lo, inner_hi


def _sum_rounded(
    x: NDArray[np.float64], y: NDArray[np.float64], *, up: bool
) -> NDArray[np.float64]:
    """x + y rounded up (``up``) or down, exact where the float sum is: TwoSum's
    error term (exact under round-to-nearest) says on which side it fell."""
    with np.errstate(invalid="ignore", over="ignore"):
        s = x + y
        yv = s - x
        err = (x - (s - yv)) + (y - yv)
        err = np.where(np.isfinite(s), err, 0.0)
        if up:
            return np.where(err > 0, np.nextafter(s, np.inf), s)
        return np.where(err < 0, np.nextafter(s, -np.inf), s)


# The times at which the inner bound is searched again, over the whole box,
# after the first pass: those where it falls furthest short of the envelope,
# among those where the gap exceeds this share of the inner width (an
# envelope already that tight leaves little for a search to find).
WORST_TIMES = 64
WORST_GAP = 0.01


def _search_worst_times(
    family: tight.ParametricMatrix,
    t: NDArray[np.float64],
    x_aug: NDArray[np.float64],
    n: int,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    inner_lo: NDArray[np.float64],
    inner_hi: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The inner bounds, widened by a second search at the times where the gap to
    the envelope is largest (in units of each state's peak): the first pass
    searches a fixed subset of times, and an extreme between them can escape it."""
    assert family.points is not None and family.ends is not None
    peak = np.maximum(np.abs(inner_lo), np.abs(inner_hi)).max(axis=0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        gaps = np.maximum(hi[:, :n] - inner_hi, inner_lo - lo[:, :n])
        loose = gaps > WORST_GAP * np.maximum(inner_hi - inner_lo, 0.0)
        gap = gaps / np.where(peak > 0, peak, 1)
    gap = np.where(np.isfinite(gap) & loose, gap, 0.0).max(axis=1)
    rows = np.zeros(t.size, dtype=bool)
    rows[np.argsort(-gap)[:WORST_TIMES]] = True
    rows &= gap > 0
    if not rows.any():
        return inner_lo, inner_hi
    inner_lo, inner_hi = inner_lo.copy(), inner_hi.copy()
    inner_lo[rows], inner_hi[rows] = improve(
        family.points,
        family.ends[0],
        family.ends[2],
        t[rows],
        x_aug,
        n,
        inner_lo[rows],
        inner_hi[rows],
        random_points=64,
        seed=1,
        floats_at=family.float_points,
    )
    return inner_lo, inner_hi


def _piece_bound(
    x_aug: NDArray[np.float64], n: int, splits: int | None, second_order: bool | None
) -> refine.PieceBound:
    """The tight enclosure of one piece of the box, first n states. The pieces
    take the place of the Taylor models' own, so each piece is modelled whole."""

    def bound(
        piece: tight.ParametricMatrix, ts: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        ylo, yhi = tight.enclose(
            piece,
            ts,
            x_aug[:, None],
            splits=splits,
            second_order=second_order,
            taylor_levels=0,
            taylor_pieces=1,
        )
        return ylo[:, :n, 0], yhi[:, :n, 0]

    return bound


def parametric_family(system: System, road: Input | None) -> tight.ParametricMatrix:
    """The augmented system matrix as a function of its uncertain parameters.

    For a MacPherson model the parameters are the physical ones given as
    intervals; for an (A, B) pair, every entry of nonzero width.
    """
    if isinstance(system, MacPherson):
        return _model_family(system, road)
    family, _ = _family_and_input(system)
    if family is not None:
        _, B, _, _, _ = system_matrices(system)
        return family if road is None else _augmented_family(family, B, road)
    A, B, _, _, _ = system_matrices(system)
    lo, hi, _ = augment(A.lo, A.hi, B.lo, B.hi, np.zeros(A.shape[0]), road)
    return tight.entry_family(IntervalMatrix(lo, hi))


def _augmented_family(
    family: tight.ParametricMatrix, B: IntervalMatrix, road: Input
) -> tight.ParametricMatrix:
    """A user family with the road's states appended: [[A(p), B w], [0, W]].

    B and the road's dynamics W do not depend on p, so every derivative gets
    zero blocks there.
    """
    n = family.box.shape[-1]
    zero_b = np.zeros((n, 1))

    def pad(M: IntervalMatrix, constant: bool) -> IntervalMatrix:
        b_lo, b_hi = (B.lo, B.hi) if constant else (zero_b, zero_b)
        lo, hi, _ = augment(M.lo, M.hi, b_lo, b_hi, np.zeros(n), road)
        lo, hi = np.array(lo), np.array(hi)
        if not constant:
            lo[..., n:, n:] = 0.0
            hi[..., n:, n:] = 0.0
        return IntervalMatrix(lo, hi)

    slopes_at = family.derivatives_at
    split = family.split

    def pad_floats(values: NDArray[np.float64]) -> NDArray[np.float64]:
        assert family.float_points is not None
        a = family.float_points(values)
        b = np.broadcast_to(B.mid, (a.shape[0], n, 1))
        return augment(a, a, b, b, np.zeros(n), road)[0]

    def halves(k: int) -> tuple[tight.ParametricMatrix, tight.ParametricMatrix]:
        assert split is not None
        left, right = split(k)
        return _augmented_family(left, B, road), _augmented_family(right, B, road)

    points = family.points
    return tight.ParametricMatrix(
        lambda: (pad(family.box, True), [pad(D, False) for D in family.derivatives]),
        family.radius,
        lambda keys: pad(family.at(keys), True),
        None if split is None else halves,
        None
        if family.center_derivatives is None
        else [pad(D, False) for D in family.center_derivatives],
        None if family.second is None else {k: pad(v, False) for k, v in family.second.items()},
        None if slopes_at is None else lambda keys: [pad(D, False) for D in slopes_at(keys)],
        family.ends,
        None if points is None else lambda values: pad(points(values), True),
        None if family.float_points is None else lambda values: pad_floats(values),
    )


def _model_family(model: MacPherson, road: Input | None) -> tight.ParametricMatrix:
    """The model's augmented matrix as a family of its uncertain parameters,
    from one recording of its formulas (:meth:`MacPherson.traced`)."""
    box = model.uncertain
    names = list(box)
    lows = np.array([box[n][0] for n in names], dtype=np.float64)
    highs = np.array([box[n][1] for n in names], dtype=np.float64)
    rec, A, B = model.traced(names)
    cells = _augmented_cells(A, B, road)
    return tight.tape_family(_tape.finish(rec, cells), len(cells), lows, highs)


def _augmented_cells(A: list[list[Any]], B: list[Any], road: Input | None) -> list[list[Any]]:
    """The cells of [[A, B e_0^T], [0, W]] (:func:`ivexpm.inputs.augment`), from
    A's and B's cells (formulas or constants) and the road's constant W."""
    if road is None:
        return A
    W, _ = road.dynamics()
    n, m = len(A), W.shape[0]
    rows = [[*A[i], B[i], *([0.0] * (m - 1))] for i in range(n)]
    rows += [[0.0] * n + [float(w) for w in W[r]] for r in range(m)]
    return rows


def _chunks(size: int, show: bool, label: str) -> Iterable[slice]:
    """Slices of _PASS_TIMES times, or of _CHUNK times under a progress bar."""
    step = _CHUNK if show else _PASS_TIMES
    slices = [slice(i, min(i + step, size)) for i in range(0, size, step)]
    return progress_bar(slices, label, True, leave=False) if show else slices


def _as_matrix(x: Any, name: str) -> IntervalMatrix:
    if isinstance(x, IntervalMatrix):
        return x
    return IntervalMatrix(as_float_array(x, name))
