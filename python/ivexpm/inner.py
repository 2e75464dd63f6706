"""Certified inner bounds: values the response certainly takes, so an envelope can
say how tight it is.

For a parameter box P and one (time, state), the set {x_i(t; p) : p in P} is an
interval, since x_i(t; .) is continuous and P is connected. Take any points
p_1, ..., p_m of P and rigorous enclosures [a_j, b_j] of x_i(t; p_j). Each
x_i(t; p_j) lies in the true range, so the range contains the hull of these
values, and with it [min_j b_j, max_j a_j] whenever that is not empty. That
is the inner bound: ``inner_lo = min_j b_j`` and ``inner_hi = max_j a_j``.
Every value between them is reached by some parameter in the box, so the
true hull lies between the inner bound and any guaranteed (outer) envelope.

Which points are used does not affect rigour, only how wide the inner bound
is. They are chosen in floating point: the box's vertices, its centre and
random points, then, at a subset of the times, a projected gradient search
from the best of them towards each state's maximum and minimum. The points
found join the candidates, and for every (time, state) the best candidate
in each direction is then solved rigorously, by the core's exponential of
the interval matrix A(p) t at that one time.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ivexpm.exponential import expm
from ivexpm.matrix import IntervalMatrix

FloatArray = NDArray[np.float64]
PointsAt = Callable[[FloatArray], IntervalMatrix]
FloatsAt = Callable[[FloatArray], FloatArray]

# The random points of the box among the candidates (besides its vertices and
# centre), drawn from a fixed seed so that results repeat.
RANDOM_POINTS = 64
# Above this many parameters, this many random vertices stand for the 2^d.
MAX_VERTEX_DIMENSION = 10
# The times at which the local search runs (evenly spread over the grid); the
# maximisers it finds serve every time, since they move continuously with t.
SEARCH_TIMES = 48
# Projected gradient steps per search, each trying the step lengths below (in
# units of the box's half-widths) along the normalised gradient.
SEARCH_ITERATIONS = 5
SEARCH_STEPS = (1.0, 0.3, 0.1, 0.03)
# The finite-difference step of the search's gradient, in half-widths.
GRADIENT_STEP = 1e-4
# float_responses' Taylor degree, and the largest norm of A t it takes (at
# most 61 squarings): beyond, exp(A t) has no float value worth ranking.
_TAYLOR_DEGREE = 12
_MAX_NORM = 2.0**60
# Above this condition number of its eigenvector basis, a point's float
# trajectory is taken from the core's exponential instead.
_MAX_CONDITION = 1e8


def inner_bounds(
    points_at: PointsAt,
    lows: FloatArray,
    highs: FloatArray,
    times: FloatArray,
    x0: FloatArray,
    n: int,
    *,
    random_points: int = RANDOM_POINTS,
    vertices: bool = True,
    search: bool = True,
    seed: int = 0,
    floats_at: FloatsAt | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Certified inner bounds (inner_lo, inner_hi), each (k, n), of the response
    x(t) = exp(A(p) t) x0 over the box [lows, highs], first n states.

    ``points_at(values)`` must return rigorous enclosures of A at parameter
    values (P, d) of the box, (P, N, N); ``floats_at``, if given, the same
    in floating point, to rank points faster. Where ``inner_lo > inner_hi`` the
    inner bound is empty (as for a box of one point, whose single solution
    has a width of rounding): only values between the two are certain.

    >>> import numpy as np
    >>> from ivexpm.tight import affine_family
    >>> fam = affine_family([[-1.0]], [[[1.0]]], [-0.5], [0.5])   # x' = (p - 1) x
    >>> lo, hi = inner_bounds(fam.points, np.array([-0.5]), np.array([0.5]),
    ...                       np.array([1.0]), np.array([1.0]), 1)
    >>> bool(np.exp(-1.5) <= lo[0, 0] < np.exp(-1.5) + 1e-9)
    True
    >>> bool(np.exp(-0.5) - 1e-9 < hi[0, 0] <= np.exp(-0.5))
    True
    """
    lows = np.asarray(lows, dtype=np.float64)
    highs = np.asarray(highs, dtype=np.float64)
    if lows.size == 0:
        raise ValueError(
            "inner bounds need at least one parameter; a point system's"
            " envelope is its own point solution"
        )
    t = np.asarray(times, dtype=np.float64)
    x0 = np.asarray(x0, dtype=np.float64)
    rng = np.random.default_rng(seed)
    floats = floats_at if floats_at is not None else (lambda v: points_at(v).mid)
    candidates, X = _explore(floats, lows, highs, t, x0, n, random_points, vertices, search, rng)
    best_lo, best_hi = _extremes(X)  # (k, n): the candidates that reach lowest, highest
    every = np.ones(best_lo.shape, dtype=bool)
    return _certify(points_at, candidates, best_lo, best_hi, every, every, t, x0, n)


def _extremes(X: FloatArray) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """For each (time, state), the candidates with the lowest and the highest
    float value, NaN (an overflowed point) counting as neither."""
    lowest = np.where(np.isnan(X), np.inf, X).argmin(axis=0)
    highest = np.where(np.isnan(X), -np.inf, X).argmax(axis=0)
    return lowest, highest


def _explore(
    floats_at: FloatsAt,
    lows: FloatArray,
    highs: FloatArray,
    t: FloatArray,
    x0: FloatArray,
    n: int,
    random_points: int,
    vertices: bool,
    search: bool,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:
    """Candidate points (J, d) and their float trajectories (J, k, n)."""
    candidates = _candidates(lows, highs, random_points, vertices, rng)
    X = float_trajectories(floats_at(candidates), t, x0)[..., :n]
    if search and t.size:
        found = _search(floats_at, candidates, X, (lows, highs), t, x0, n)
        if len(found):
            candidates = np.concatenate([candidates, found])
            X = np.concatenate([X, float_trajectories(floats_at(found), t, x0)[..., :n]])
    return candidates, X


def improve(
    points_at: PointsAt,
    lows: FloatArray,
    highs: FloatArray,
    times: FloatArray,
    x0: FloatArray,
    n: int,
    inner_lo: FloatArray,
    inner_hi: FloatArray,
    *,
    random_points: int = 8,
    seed: int = 0,
    floats_at: FloatsAt | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Inner bounds at least as wide as (inner_lo, inner_hi), from more point
    solutions: the centre of the sub-box [lows, highs], random points and a
    search inside it. The union is valid since every bound is the min (or max)
    of point solutions' bounds, whatever points they came from.
    """
    t = np.asarray(times, dtype=np.float64)
    rng = np.random.default_rng(seed)
    floats = floats_at if floats_at is not None else (lambda v: points_at(v).mid)
    candidates, X = _explore(floats, lows, highs, t, x0, n, random_points, False, True, rng)
    best_lo, best_hi = _extremes(X)
    # Only where a candidate beats the current bound in floating point (by
    # more than its rounding could explain) is it worth a rigorous solution.
    scale = 1e-12 * np.maximum(np.abs(inner_lo), np.abs(inner_hi))
    with np.errstate(invalid="ignore"):
        need_hi = np.take_along_axis(X, best_hi[None], 0)[0] > inner_hi + scale
        need_lo = np.take_along_axis(X, best_lo[None], 0)[0] < inner_lo - scale
    if not (need_hi.any() or need_lo.any()):
        return inner_lo, inner_hi
    lo, hi = _certify(points_at, candidates, best_lo, best_hi, need_lo, need_hi, t, x0, n)
    return np.minimum(inner_lo, lo), np.maximum(inner_hi, hi)


def _candidates(
    lows: FloatArray,
    highs: FloatArray,
    random_points: int,
    vertices: bool,
    rng: np.random.Generator,
) -> FloatArray:
    """The vertices (or random ones for many parameters), the centre and random points."""
    d = lows.size
    if not vertices:
        corners = np.empty((0, d))
    elif d <= MAX_VERTEX_DIMENSION:
        corners = np.array(list(itertools.product((0, 1), repeat=d)), dtype=np.float64)
        corners = corners.reshape(2**d, d)
    else:
        corners = rng.integers(0, 2, size=(2**MAX_VERTEX_DIMENSION, d)).astype(np.float64)
    inside = rng.random((random_points, d))
    unit = np.concatenate([corners, np.full((1, d), 0.5), inside])
    # centre + half (2u - 1), clipped: highs - lows may overflow where the
    # half-widths do not, and rounding must not leave the box.
    centre = 0.5 * lows + 0.5 * highs
    half = 0.5 * highs - 0.5 * lows
    points: FloatArray = np.clip(centre + half * (2.0 * unit - 1.0), lows, highs)
    return points


def float_trajectories(A: FloatArray, t: FloatArray, x0: FloatArray) -> FloatArray:
    """exp(A_j t_k) x0 in floating point, (J, k, N), for selecting points (not rigorous).

    By the eigen-decomposition of each A_j; where its basis is ill-conditioned
    (a defective or nearly defective matrix) the core's exponential is used.
    """
    J, N = A.shape[0], A.shape[-1]
    out = np.empty((J, t.size, N))
    if J == 0:
        return out
    w, V, c, good = _modes(A, x0)
    if good.any():
        # Overflow only ranks a point first or last; the rigorous solution decides.
        with np.errstate(all="ignore"):
            E = np.exp(w[good][:, None, :] * t[None, :, None]) * c[good][:, None, :]
            out[good] = np.einsum("jim,jkm->jki", V[good], E).real
    if not good.all():
        F = _fallback(A[~good], t)  # (k, J', N, N)
        out[~good] = np.einsum("kjab,b->jka", F, x0)
    return out


def _fallback(A: FloatArray, t: FloatArray) -> FloatArray:
    """exp(A_j t_k) for a stack A (J, N, N) where the eigenbases are unusable, by
    one batched call to the core: (k, J, N, N). NaN (a point that ranks
    nowhere) where A_j is not finite."""
    finite = np.isfinite(A).all(axis=(-2, -1))
    E = np.full((t.size, *A.shape), np.nan)
    if finite.any():
        with np.errstate(all="ignore"):
            E[..., finite, :, :] = expm(IntervalMatrix(A[finite]), t).mid
    return E


def _modes(
    A: FloatArray, x0: FloatArray
) -> tuple[
    NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128], NDArray[np.bool_]
]:
    """Eigenvalues w, eigenvectors V and modal coordinates c = V^-1 x0 of each
    A_j, and where the basis is well-conditioned enough to use them."""
    with np.errstate(all="ignore"):
        w, V = np.linalg.eig(np.where(np.isfinite(A), A, 0.0))
        try:
            Vi = np.linalg.inv(V)
        except np.linalg.LinAlgError:  # some basis is singular: NaN for those
            Vi = _inverses_or_nan(V)
        cond = np.abs(V).sum(axis=-2).max(axis=-1) * np.abs(Vi).sum(axis=-2).max(axis=-1)
        c = np.einsum("jmi,i->jm", Vi, x0.astype(complex))
    good = np.isfinite(cond) & (cond < _MAX_CONDITION) & np.isfinite(c).all(axis=-1)
    return w, V, c, good & np.isfinite(A).all(axis=(-2, -1))


def _inverses_or_nan(V: NDArray[Any]) -> NDArray[Any]:
    """The inverse of each matrix of the stack V, NaN for those that are
    singular, in one batched inversion (one by one, a stack of mostly
    defective bases costs a LinAlgError each)."""
    singular = np.linalg.matrix_rank(V) < V.shape[-1]
    eye = np.eye(V.shape[-1], dtype=V.dtype)
    try:
        Vi = np.linalg.inv(np.where(singular[:, None, None], eye, V))
    except np.linalg.LinAlgError:  # singular to LU, not to the rank test: NaN too
        return np.full_like(V, np.nan)
    Vi[singular] = np.nan
    return Vi


def float_responses(A: FloatArray, t: FloatArray, x0: FloatArray) -> FloatArray:
    """exp(A_p t_p) x0 in floating point for pairs of a matrix and a time: (P, N).

    By scaling and squaring on the whole stack at once: the Taylor polynomial
    of degree :data:`_TAYLOR_DEGREE` of ``A t / 2^s`` with ``||A t / 2^s|| <=
    1/2`` (a relative error near 1e-15), then ``s`` squarings, each pair with
    its own ``s``, in a few stacked products for all pairs (each pair is a
    matrix of its own, so an eigen-decomposition would serve one value). For
    ranking points only: not rigorous; NaN where ``A t`` is not finite or its
    norm exceeds :data:`_MAX_NORM`.
    """
    P, N = A.shape[0], A.shape[-1]
    if P == 0:
        return np.empty((P, N))
    with np.errstate(all="ignore"):
        M = A * t[:, None, None]
        norm = np.abs(M).sum(axis=-1).max(axis=-1)
        ok = np.isfinite(norm) & (norm <= _MAX_NORM)
        s = np.zeros(P, dtype=np.int64)
        big = ok & (norm > 0.5)
        s[big] = np.ceil(np.log2(norm[big] / 0.5)).astype(np.int64)
        M = np.where(ok[:, None, None], M * np.ldexp(1.0, -s)[:, None, None], 0.0)
        eye = np.eye(N)
        E = eye + M / _TAYLOR_DEGREE
        for k in range(_TAYLOR_DEGREE - 1, 0, -1):
            E = eye + (M @ E) / k
        for q in range(int(s.max())):
            E = np.where((q < s)[:, None, None], E @ E, E)
        out: FloatArray = E @ x0
    out[~ok] = np.nan
    return out


# It only ranks points, in floating point: overflow and invalid values are
# expected for extreme boxes and not reported.
@np.errstate(all="ignore")
def _search(
    floats_at: FloatsAt,
    candidates: FloatArray,
    X: FloatArray,
    box: tuple[FloatArray, FloatArray],
    t: FloatArray,
    x0: FloatArray,
    n: int,
) -> FloatArray:
    """Points that push each state up and down at a subset of the times: a
    projected gradient ascent from the best candidate, in the box's unit
    coordinates u (p = centre + half u, u in [-1, 1]^d)."""
    lows, highs = box
    centre = 0.5 * lows + 0.5 * highs
    half = 0.5 * highs - 0.5 * lows
    d = centre.size
    moving = half > 0
    if not moving.any():
        return np.empty((0, d))
    ks = np.unique(np.linspace(0, t.size - 1, min(SEARCH_TIMES, t.size)).round().astype(int))
    ks = ks[t[ks] > 0]
    if ks.size == 0:
        return np.empty((0, d))
    # One search per (time, state, direction): sign +1 maximises, -1 minimises.
    k_idx, i_idx, sign = (
        a.ravel() for a in np.meshgrid(ks, np.arange(n), np.array([1.0, -1.0]), indexing="ij")
    )
    lowest, highest = _extremes(X[:, k_idx, i_idx])
    start = np.where(sign > 0, highest, lowest)
    safe_half = np.where(moving, half, 1.0)
    u = np.where(moving, (candidates[start] - centre) / safe_half, 0.0)
    u = np.clip(u, -1.0, 1.0)
    S = u.shape[0]

    def value(us: FloatArray, reps: int) -> FloatArray:
        p = np.clip(centre + half * us, lows, highs)
        x = float_responses(floats_at(p), np.tile(t[k_idx], reps), x0)
        out: FloatArray = np.tile(sign, reps) * x[np.arange(len(p)), np.tile(i_idx, reps)]
        return np.where(np.isnan(out), -np.inf, out)

    f = value(u, 1)
    eye = np.eye(d)[moving]
    for _ in range(SEARCH_ITERATIONS):
        # Forward differences, stepping inwards at the box's faces.
        sign_step = np.where(u[:, moving] + GRADIENT_STEP > 1.0, -1.0, 1.0)  # (S, m)
        probes = u[:, None, :] + GRADIENT_STEP * sign_step[:, :, None] * eye[None]
        fp = value(probes.transpose(1, 0, 2).reshape(-1, d), eye.shape[0]).reshape(-1, S).T
        grad = np.zeros((S, d))
        grad[:, moving] = (fp - f[:, None]) / (GRADIENT_STEP * sign_step)
        grad = np.nan_to_num(grad, nan=0.0, posinf=0.0, neginf=0.0)  # overflowed probes
        scale = np.abs(grad).max(axis=1, keepdims=True)
        direction = np.divide(grad, scale, out=np.zeros_like(grad), where=scale > 0)
        trials = np.clip(u[None] + np.array(SEARCH_STEPS)[:, None, None] * direction[None], -1, 1)
        ft = value(trials.reshape(-1, d), len(SEARCH_STEPS)).reshape(len(SEARCH_STEPS), S)
        pick = ft.argmax(axis=0)
        # Improvements of rounding size do not move any bound.
        better = ft[pick, np.arange(S)] > f + 1e-12 * np.abs(f)
        if not better.any():
            break
        u[better] = trials[pick[better], np.flatnonzero(better)]
        f[better] = ft[pick[better], np.flatnonzero(better)]
    return np.unique(np.clip(centre + half * u, lows, highs), axis=0)


def _certify(
    points_at: PointsAt,
    candidates: FloatArray,
    best_lo: NDArray[np.intp],
    best_hi: NDArray[np.intp],
    need_lo: NDArray[np.bool_],
    need_hi: NDArray[np.bool_],
    t: FloatArray,
    x0: FloatArray,
    n: int,
) -> tuple[FloatArray, FloatArray]:
    """Rigorous solutions at each (candidate, time) pair the bounds use where
    they are needed, and the inner bounds they give (+inf and -inf elsewhere,
    which leave any bound they are combined with unchanged)."""
    K = t.size
    ks = np.broadcast_to(np.arange(K)[:, None], best_lo.shape)
    # Each (candidate j, time k) pair once, coded j K + k.
    code_lo = best_lo * K + ks
    code_hi = best_hi * K + ks
    codes = np.unique(np.concatenate([code_lo[need_lo], code_hi[need_hi]]))
    j, k = np.divmod(codes, K)
    # One call per candidate, at all of its times: the core then shares the
    # candidate's work across them (doubling chains, one modal basis), which
    # costs about a third of enclosing each A(p) t_k on its own.
    used, first = np.unique(j, return_index=True)
    A = points_at(candidates[used])
    x = IntervalMatrix(x0[:, None])
    lo_all = np.empty((codes.size, x0.size))
    hi_all = np.empty((codes.size, x0.size))
    bounds = np.append(first, codes.size)  # codes are sorted, so j is grouped
    for q in range(used.size):
        rows = slice(bounds[q], bounds[q + 1])
        X = expm(A[q], t[k[rows]]) @ x
        lo_all[rows], hi_all[rows] = X.lo[..., 0], X.hi[..., 0]
    states = np.broadcast_to(np.arange(n)[None, :], best_lo.shape)
    at_lo = np.minimum(np.searchsorted(codes, code_lo), codes.size - 1)
    at_hi = np.minimum(np.searchsorted(codes, code_hi), codes.size - 1)
    inner_lo = np.where(need_lo, hi_all[at_lo, states], np.inf)
    inner_hi = np.where(need_hi, lo_all[at_hi, states], -np.inf)
    return inner_lo, inner_hi
