"""Order-2 Taylor models of the responses exp(A(p) t_k) X0 over a parameter box.

A Taylor model of x(t; p) over the box |p - c| <= r is

    q0 + sum_j g[j] d_j + sum_{j<=k} c[jk] d_j d_k   plus an error E(p), |E(p)| <= R,

with d = p - c. The interval matrix of the whole box forgets that its
entries move together with p; a Taylor model keeps that link through
products and squarings, and only the dropped terms of degree 3 and 4,
bounded by magnitudes over the box, and the roundings go into R.

The arithmetic runs in the core (the crate's ``taylor`` module, which gives
the rounding argument), in the complex eigenbasis V of A(c): there the centre
term of exp(B t) is diagonal, so multiplying the remainder by its magnitude
does not wrap rotations. This module prepares A(p)'s model and a verified
V^-1, and bounds the models' quadratics over the faces of the box.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ivexpm import _core
from ivexpm._residual import complex_residual
from ivexpm.blocks import block_basis

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_U = 2.0**-53
# Relative inflation of every magnitude bound computed in floats (sums and
# products of a few dozen non-negative terms lose far less than this).
_INFLATE = 1.0 + 2.0**-40
_TINY = 1e-300


def _up(x: FloatArray) -> FloatArray:
    return np.asarray(x * _INFLATE + _TINY, dtype=np.float64)


def _weigh(w: FloatArray, X: FloatArray) -> FloatArray:
    """sum_j w[j] X[j] for X of shape (len(w), ...), in floats (the callers
    inflate the result)."""
    return np.asarray((w @ X.reshape(len(w), -1)).reshape(X.shape[1:]), dtype=np.float64)


def verified_inverse_bound(V: ComplexArray) -> tuple[ComplexArray, FloatArray] | None:
    """(W, eps) with |V^-1 - W| <= eps entrywise (eps real, n x n), or None.

    With W0 ~ inv(V) and the residual C = I - W0 V computed exactly (rational
    real and imaginary parts), V^-1 = (I - C)^-1 W0 = W0 + C W0 + C^2 V^-1, and
    if ||C|| < 1/2 the last term is at most ||C||^2 ||W0|| / (1 - ||C||) (infinity
    norms). W is W0 + C W0 in floats: the rounding of C (each part within a
    float step of its exact value), of the product (within
    4 (n + 4) u |C| |W0|, complex included, with room to spare) and of the sum go
    into eps entry by entry. So eps is about an ulp of W, where the residual's
    norm alone gave u cond(V) ||W||, which the models' R carried from the start.
    """
    n = V.shape[0]
    try:
        W0: ComplexArray = np.linalg.inv(V).astype(np.complex128)
    except np.linalg.LinAlgError:
        return None
    if not (np.isfinite(W0).all() and np.isfinite(V).all()):
        return None
    C = complex_residual(W0, V)
    # The rounding of C's parts: each within a float step, at most 2 u of itself.
    C_err = _up(2.0 * _U * np.abs(C))
    norm_c = float(np.max((np.abs(C) + C_err).sum(axis=1))) * _INFLATE
    if not norm_c < 0.5:
        return None
    norm_w = float(np.max(np.abs(W0).sum(axis=1))) * _INFLATE
    W = W0 + C @ W0
    gamma = 4.0 * (n + 4) * _U
    eps = (C_err + gamma * np.abs(C)) @ np.abs(W0) + 2.0 * _U * np.abs(W)
    tail = norm_c * norm_c * norm_w / (1.0 - norm_c) * _INFLATE
    return W, _up(_up(eps) + tail)


# V, and W with |V^-1 - W| <= eps entrywise.
Basis = tuple[ComplexArray, ComplexArray, FloatArray]


def eigenbasis(a: FloatArray) -> Basis | None:
    """The complex form of the core's block basis of ``a`` (eigenvectors, and one
    triangular block per cluster of repeated, even defective, eigenvalues; see
    :mod:`ivexpm.blocks`) with a verified inverse, or None."""
    if not np.isfinite(a).all():
        return None
    basis = block_basis(a)
    if basis is None:
        return None
    V = basis.complex_columns()
    inv = verified_inverse_bound(V)
    if inv is None:
        return None
    return V, inv[0], inv[1]


class Response:
    """Taylor models of x(t_k; p) = exp(A(p) t_k) X0, real, for each time:
    ``q0`` (k, N, q), ``g`` (k, d, N, q), ``c`` (k, pairs, N, q), ``R`` (k, N, q)."""

    def __init__(self, q0: FloatArray, g: FloatArray, c: FloatArray, R: FloatArray) -> None:
        self.q0, self.g, self.c, self.R = q0, g, c, R


def response(
    A_c: tuple[FloatArray, FloatArray],
    slopes: Sequence[tuple[FloatArray, FloatArray]],
    second: dict[tuple[int, int], tuple[FloatArray, FloatArray]],
    r: FloatArray,
    times: FloatArray,
    X0: FloatArray,
) -> Response | None:
    """Taylor models of exp(A(p) t) X0 over the box |p - c| <= r.

    ``A_c`` and each of ``slopes`` are (lo, hi) bounds of A(c) and dA/dp_j(c);
    ``second[(j, k)]`` bounds d2A/dp_j dp_k over the whole box (missing pairs are
    zero). By Taylor's theorem with the Lagrange remainder, entry by entry,
    A(c + d) = A(c) + sum_j A_j(c) d_j + 1/2 d^T A''(xi) d with xi in the box.
    Returns None where the basis cannot be verified or a bound is not finite.
    """
    d = r.size
    n = A_c[0].shape[0]
    pairs = [(j, k) for j in range(d) for k in range(j, d)]

    def mid(b: tuple[FloatArray, FloatArray]) -> FloatArray:
        return np.asarray(0.5 * (b[0] + b[1]), dtype=np.float64)

    def rad(b: tuple[FloatArray, FloatArray]) -> FloatArray:
        # Half the width, plus the rounding of the float midpoint.
        return _up(0.5 * (b[1] - b[0]) + 2 * _U * np.abs(mid(b)))

    with np.errstate(over="ignore"):  # an inf centre: no basis, None below
        a0 = mid(A_c)
    basis = eigenbasis(a0)  # None for a non-finite a0 too
    if basis is None:
        return None
    V, W, eps = basis
    zero = (np.zeros((n, n)), np.zeros((n, n)))
    # A(p) as a Taylor model in the original coordinates.
    c2_bounds = []
    for j, k in pairs:
        lo, hi = second.get((j, k), zero)
        f = 0.5 if j == k else 1.0
        c2_bounds.append((f * lo, f * hi))
    # On a box too wide for floats the magnitudes overflow to inf (and inf - inf
    # to NaN, read as inf): the core returns None for a remainder that is not
    # finite, so the overflow is the intended answer, not a warning for the user.
    with np.errstate(over="ignore", invalid="ignore"):
        blocks = [a0, *(mid(s) for s in slopes), *(mid(b) for b in c2_bounds)]
        rr = np.array([r[j] * r[k] for j, k in pairs]) * _INFLATE
        R = rad(A_c) + _weigh(r, np.array([rad(s) for s in slopes]))
        R = R + _weigh(rr, np.array([rad(b) for b in c2_bounds]))
        R = np.where(np.isnan(R), np.inf, _up(R))
    times = np.ascontiguousarray(times, dtype=np.float64).reshape(-1)
    X0 = np.asarray(X0, dtype=np.float64)
    q = X0.shape[1]

    def flat(x: NDArray[np.generic]) -> FloatArray:
        return np.ascontiguousarray(x, dtype=np.float64).reshape(-1)

    out = _core.taylor_response(
        flat(np.array(blocks)),
        flat(R),
        flat(V.real),
        flat(V.imag),
        flat(W.real),
        flat(W.imag),
        flat(eps),
        flat(r),
        times,
        flat(X0),
        n,
        q,
    )
    if out is None:
        return None
    k = times.size
    q0, g, c, R_x = out
    return Response(
        q0.reshape(k, n, q),
        g.reshape(k, d, n, q),
        c.reshape(k, len(pairs), n, q),
        R_x.reshape(k, n, q),
    )


def quadratic_min(a: FloatArray, b: FloatArray, r: float | FloatArray) -> FloatArray:
    """min of a x + b x^2 over |x| <= r, in floats (the caller adds the rounding
    margin): at an end, or, for b > 0, at the vertex -a / (2 b) when it lies
    inside. ``r`` broadcasts against ``a`` and ``b``.

    On a box so wide that a term overflows, an end can be ``-inf + inf``;
    ``-inf`` stands for it, a lower bound of any minimum."""
    with np.errstate(over="ignore", invalid="ignore"):
        ends = np.minimum(-a * r, a * r) + b * r * r
    ends = np.where(np.isnan(ends), -np.inf, ends)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inside = (b > 0) & (np.abs(a) < 2.0 * b * r)
        vertex = np.where(inside, -(a * a) / (4.0 * b), np.inf)
    return np.asarray(np.minimum(ends, vertex), dtype=np.float64)


# Bisections of the free parameters' box when bounding a model's quadratic on a
# face, for every entry: 2^this sub-boxes each, bounded per parameter.
QUADRATIC_SPLITS = 1
# Then, branch and bound: at most this many more bisections, for the entries whose
# bound is still more than QUADRATIC_GAP of the quadratic's size below a value it
# takes, and only of the sub-boxes that can still hold its minimum (on the paper's
# passive transient a few sub-boxes per entry).
QUADRATIC_REFINE = 12
QUADRATIC_GAP = 1e-4
# The most sub-boxes alive at once for one entry.
_MAX_BOXES = 1 << 13


def face_bounds(
    model: Response,
    pattern: FloatArray,
    r: FloatArray,
    tau: tuple[FloatArray, FloatArray],
    lower: bool,
    splits: int = QUADRATIC_SPLITS,
    refine: int = QUADRATIC_REFINE,
) -> FloatArray:
    """A lower (or upper) bound of x over the face given by ``pattern`` (k, N, q, d):
    -1 or +1 puts p_j at its lower or upper end, 0 leaves it free.

    The end's offset from the centre is -r_j or +r_j up to ``tau`` = (for -1,
    for +1), the distance between r_j and the exact offset; the model's change
    over that distance is at most tau_j times its slope bound in d_j. On the
    face the quadratic has fixed terms and a quadratic in the free parameters
    (the cross terms of fixed parameters folded into its linear part). Its
    minimum is bounded per entry by branch and bound: on a sub-box the
    quadratic is re-centred, each parameter's own terms bounded exactly and
    the cross terms by magnitudes; the box is halved ``splits`` times, then up
    to ``refine`` more times where the bound is more than QUADRATIC_GAP of the
    quadratic's size below a value it takes, dropping the
    sub-boxes that cannot hold the minimum. R bounds the rest. This runs in
    the core (``taylor::faces``), which also gives the rounding margin.
    """
    return reached_bounds(model, pattern, r, tau, lower, None, splits, refine)[0]


def reached_bounds(
    model: Response,
    pattern: FloatArray,
    r: FloatArray,
    tau: tuple[FloatArray, FloatArray],
    lower: bool,
    cutoff: FloatArray | None = None,
    splits: int = QUADRATIC_SPLITS,
    refine: int = QUADRATIC_REFINE,
) -> tuple[FloatArray, FloatArray]:
    """:func:`face_bounds`, and the values ``reach`` the output takes on the
    faces up to the roundings (at or above its minimum for a lower bound, at or
    below its maximum for an upper one): no valid bound lies beyond them.

    Where the bound passes ``cutoff`` (k, N, q) (above it for a lower bound,
    below for an upper one), the branch and bound stops: a caller that takes
    the weakest bound over several pieces passes the others' reach, since a
    bound past it cannot be the weakest.
    """
    d = r.size

    def flat(x: NDArray[np.generic]) -> FloatArray:
        return np.ascontiguousarray(x, dtype=np.float64).reshape(-1)

    shape = model.q0.shape
    if cutoff is None:
        cutoff = np.full(shape, np.inf if lower else -np.inf)
    bound, reach = _core.face_bounds(
        flat(model.q0),
        flat(np.moveaxis(model.g, 1, -1)),  # (k, N, q, d)
        flat(np.moveaxis(model.c, 1, -1)),  # (k, N, q, pairs)
        flat(model.R),
        flat(np.broadcast_to(pattern, (*shape, d))),
        flat(r),
        flat(tau[0]),
        flat(tau[1]),
        flat(cutoff),
        lower,
        splits,
        refine,
        QUADRATIC_GAP,
        _MAX_BOXES,
    )
    return (
        np.asarray(bound.reshape(shape), dtype=np.float64),
        np.asarray(reach.reshape(shape), dtype=np.float64),
    )
