"""Bounds over whole time steps: a tube around the envelope's grid points.

An envelope bounds x(t_k) at the grid times only; a peak between two of them
could escape it. For every p in the box, each state f(t) = x_i(t; p) is
smooth on a step [t_k, t_k + h], and it differs from the chord between its
two end values by at most h^2/8 max |f''|. The chord stays between the end
values, which the envelope bounds, and f'' = (A(p)^2 x(t; p))_i. So

    x_i(t) in [min(lo_k, lo_k+1) - c_i, max(hi_k, hi_k+1) + c_i],
    c_i = h^2/8 * (|T| |B^2| |Y|)_i,

with B = T^-1 A(box) T in the modal coordinates of the centre matrix (where
B^2 of a rotation block is about -w^2 I instead of a wrapped full block), and
Y an a-priori enclosure of the modal state over the step, exp(B [0, h]) Y_k.
The correction is small where the step is short against the fastest mode:
(w h)^2 / 8 of that mode's amplitude. T x Y itself bounds x over the step
too, and both bounds are intersected.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ivexpm._fpenv import nearest_rounding
from ivexpm.exponential import expm
from ivexpm.matrix import IntervalMatrix
from ivexpm.tight import _down, _up, modal_basis

FloatArray = NDArray[np.float64]


def _magnitude(M: IntervalMatrix) -> IntervalMatrix:
    """[0, |M|] entrywise: its products' upper bounds bound products of magnitudes,
    and an unbounded entry gives [0, inf], where a point matrix could not hold inf."""
    mag = np.maximum(np.abs(M.lo), np.abs(M.hi))
    return IntervalMatrix(np.zeros_like(mag), mag)


@nearest_rounding
def segments(
    A: IntervalMatrix, times: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Bounds of x(t) for all t in [t_k, t_k+1] and all A in ``A`` (N, N), given
    bounds ``lo``, ``hi`` (k, N) of x(t_k) for every state of x' = A x.

    Returns (seg_lo, seg_hi), shape (k - 1, N): row k holds the step from
    ``times[k]`` to ``times[k + 1]``.

    >>> A = IntervalMatrix([[0.0, 1.0], [-1.0, 0.0]])        # x'' = -x
    >>> t = np.linspace(0.0, 2 * np.pi, 5)                     # quarter turns
    >>> x = np.stack([np.cos(t), -np.sin(t)], axis=1)
    >>> s_lo, s_hi = segments(A, t, x - 1e-12, x + 1e-12)
    >>> bool(s_hi[0, 0] >= 1.0 and s_lo[0, 0] <= 0.0)      # cos on [0, pi/2]
    True
    """
    times = np.asarray(times, dtype=np.float64)
    n = A.shape[-1]
    if times.size < 2:
        return np.empty((0, n)), np.empty((0, n))
    T, Ti = modal_basis(A.mid)
    B = Ti @ A @ T  # encloses T^-1 A T for every A in the box
    h = _up(np.diff(times))  # >= each exact step length
    # {B tau : tau in [0, h]}, entry by entry: [min(0, b_lo h), max(0, b_hi h)].
    hh = h[:, None, None]
    B_step = IntervalMatrix(
        np.minimum(0.0, _down(B.lo[None] * hh)), np.maximum(0.0, _up(B.hi[None] * hh))
    )
    Psi = expm(B_step, 1.0)  # (k - 1, N, N): every exp(B tau), 0 <= tau <= h
    X_k = IntervalMatrix(lo[:-1, :, None], hi[:-1, :, None])
    Y = Psi @ (Ti @ X_k)  # the modal state over each step, (k - 1, N, 1)
    direct = T @ Y
    curvature = _magnitude(T) @ (_magnitude(B @ B) @ _magnitude(Y))  # >= |x''|
    c = _up(_up(h * h)[:, None] / 8.0 * curvature.hi[:, :, 0])
    seg_lo = _down(np.minimum(lo[:-1], lo[1:]) - c)
    seg_hi = _up(np.maximum(hi[:-1], hi[1:]) + c)
    return np.maximum(seg_lo, direct.lo[:, :, 0]), np.minimum(seg_hi, direct.hi[:, :, 0])
