"""The paper's three schemes on a batch of interval matrices, in one core call.

Below both :mod:`ivexpm.exponential`, which validates the public ``expm``'s
arguments and adds the tight method, and :mod:`ivexpm.tight`, which encloses
its point and modal matrices with these schemes: so neither imports the other
both ways.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ivexpm import _core
from ivexpm.matrix import IntervalMatrix


def enclose(
    M: IntervalMatrix,
    times: NDArray[np.float64],
    lead: tuple[int, ...],
    method: str = "scaling_squaring",
    order: int | None = None,
    squarings: int | None = None,
) -> tuple[IntervalMatrix, NDArray[np.uint64]]:
    """exp(M t) for a square batch ``M`` (..., n, n) and finite 1-D ``times``.

    The result has shape ``(*lead, n, n)``: ``lead`` is the batch shape, with
    the times in front when there is more than one. Also returns the core's
    (order, squarings, bounded) for each result, packed as integers of
    shape ``(*lead, 3)``.
    """
    n = M.shape[-1]
    lo, hi, packed = _core.expm(
        np.ascontiguousarray(M.lo).ravel(),
        np.ascontiguousarray(M.hi).ravel(),
        int(np.prod(M.shape[:-2], dtype=np.int64)),
        n,
        times,
        method,
        [*lead, n, n],
        order,
        squarings,
    )
    return IntervalMatrix._trusted(lo, hi), packed.reshape(*lead, 3)


def at_times(M: IntervalMatrix, times: NDArray[np.float64]) -> IntervalMatrix:
    """Scaling and squaring's exp(M t_k) for each of the 1-D ``times``: (k, ..., n, n)."""
    return enclose(M, times, (times.size, *M.shape[:-2]))[0]
