"""``expm``: guaranteed enclosures of exp(A t) for interval matrices."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm import _core, _schemes, tight
from ivexpm._enclose import outward_arrays
from ivexpm._fpenv import nearest_rounding
from ivexpm._validate import as_float_array, count, real
from ivexpm.matrix import IntervalMatrix

# object.__new__, bound once: an IntervalMatrix without __init__'s checks.
_new_object = object.__new__

Method = Literal["taylor", "horner", "scaling_squaring", "tight"]
# The paper's three schemes (§4), computed by the Rust core.
METHODS: tuple[Method, ...] = ("taylor", "horner", "scaling_squaring")
# The dependency-aware enclosure of ivexpm.tight, which reaches the exact hull
# where monotonicity can be certified.
TIGHT: Method = "tight"


@dataclass(frozen=True, eq=False)
class ExpmInfo:
    """How each enclosure was computed; arrays have the result's batch shape."""

    order: NDArray[np.uint64]
    """Series order K used for each result."""
    squarings: NDArray[np.uint32]
    """Number of squarings s used (0 for ``taylor`` and ``horner``)."""
    bounded: NDArray[np.bool_]
    """False where no finite bound could be established (entries are then ±inf)."""

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ExpmInfo):
            return NotImplemented
        return bool(
            np.array_equal(self.order, other.order)
            and np.array_equal(self.squarings, other.squarings)
            and np.array_equal(self.bounded, other.bounded)
        )

    __hash__ = None  # type: ignore[assignment]


@overload
def expm(
    A: IntervalMatrix | ArrayLike,
    t: float | ArrayLike = ...,
    *,
    method: Method = ...,
    order: int | None = ...,
    squarings: int | None = ...,
    return_info: Literal[False] = ...,
) -> IntervalMatrix: ...
@overload
def expm(
    A: IntervalMatrix | ArrayLike,
    t: float | ArrayLike = ...,
    *,
    method: Method = ...,
    order: int | None = ...,
    squarings: int | None = ...,
    return_info: Literal[True],
) -> tuple[IntervalMatrix, ExpmInfo]: ...
def expm(
    A: IntervalMatrix | ArrayLike,
    t: float | ArrayLike = 1.0,
    *,
    method: Method = "scaling_squaring",
    order: int | None = None,
    squarings: int | None = None,
    return_info: bool = False,
) -> IntervalMatrix | tuple[IntervalMatrix, ExpmInfo]:
    """Encloses ``exp(M t)`` for every point matrix ``M`` in the interval matrix ``A``.

    The result is an over-approximation, always: each entry contains the
    exact entry for every ``M`` inside ``A``. Where no finite bound can be
    established an entry is ``[-inf, inf]`` (never NaN), and
    ``info.bounded`` says so.

    Parameters
    ----------
    A : IntervalMatrix or array_like, shape (..., n, n)
        The matrix, or a batch of them. A plain array is a point matrix.
    t : float or 1-D array_like, default 1.0
        The time. With an array of k times the result stacks them in front:
        shape ``(k, ..., n, n)``. Negative times are allowed.
    method : {"scaling_squaring", "horner", "taylor", "tight"}
        The paper's schemes (§4): the truncated Taylor series with interval
        powers, its Horner form (eq. 3), or Horner on ``A t / 2^s`` followed by
        ``s`` exact squarings (eq. 4, the default). ``"tight"`` treats each
        entry of nonzero width as a parameter: a centred form with the
        derivatives at the centre and a second-order remainder over the box
        (near the hull where many entries vary independently), and, for up to
        12 uncertain entries, :mod:`ivexpm.tight`'s modal coordinates,
        sensitivities, monotonicity and (up to ``ivexpm._core.TAYLOR_MAX_N``,
        64, rows) Taylor models in them, so it reaches the exact hull where
        the signs of the derivatives can be certified. It is slower, and takes
        no ``order``/``squarings``.
    order, squarings : int, optional
        Override the series order K and the number of squarings s, which are
        otherwise chosen from ``||A t||``. An override that leaves no rigorous
        remainder (``||A t / 2^s|| >= K + 2``) raises ``ValueError`` naming a
        value that works. ``order`` is at most ``ivexpm._core.MAX_ORDER``
        (4096) and ``squarings`` at most ``ivexpm._core.MAX_SQUARINGS`` (1100;
        beyond 1074 every ``A t / 2^s`` underflows to zero); larger values
        raise ``ValueError``.
    return_info : bool
        Also return an :class:`ExpmInfo` with the parameters used.

    Raises
    ------
    ValueError
        For NaN or ``lo > hi`` entries, a non-square ``A``, a non-finite ``t``,
        an unknown method or an unusable override.
    TypeError
        For arguments of the wrong type.

    Examples
    --------
    The paper's §4 example, A = [[[-9, -7], 0], [1, 2]]:

    >>> A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
    >>> E = expm(A)
    >>> E[0, 0].lo <= 1.2341e-4 and 9.1188e-4 <= E[0, 0].hi
    True
    >>> expm(A, [0.5, 1.0]).shape
    (2, 2, 2)
    """
    if (
        type(t) is float
        and type(A) is IntervalMatrix
        and order is None
        and squarings is None
        and not return_info
        and method in METHODS
    ):
        # The most common call, one n x n matrix at one float time, skips the
        # general argument handling: the core checks the rest, and gives None
        # for a call it does not take (a batch, a time that is not finite),
        # which the general path then takes or reports. The core sets
        # round-to-nearest itself, so no wrapper is needed here.
        pair = _core.expm_one(A._lo, A._hi, t, method)
        if pair is not None:
            # IntervalMatrix._frozen, inlined: one Python call fewer per result.
            result: IntervalMatrix = _new_object(IntervalMatrix)
            result._lo, result._hi = pair
            return result
    return _expm(A, t, method, order, squarings, return_info)


@nearest_rounding
def _expm(
    A: IntervalMatrix | ArrayLike,
    t: float | ArrayLike,
    method: Method,
    order: int | None,
    squarings: int | None,
    return_info: bool,
) -> IntervalMatrix | tuple[IntervalMatrix, ExpmInfo]:
    if not isinstance(method, str):
        raise TypeError(f"method must be a string, got {type(method).__name__}")
    if method not in METHODS and method != TIGHT:
        known = ", ".join((*METHODS, TIGHT))
        raise ValueError(f"unknown method {method!r}; expected one of {known}")
    k_order = None if order is None else count(order, "order", _core.MAX_ORDER)
    k_sq = None if squarings is None else count(squarings, "squarings", _core.MAX_SQUARINGS)

    M = A if isinstance(A, IntervalMatrix) else IntervalMatrix(*outward_arrays(A, "A"))
    if M.ndim < 2 or M.shape[-1] != M.shape[-2]:
        raise ValueError(f"A must be a square matrix of shape (..., n, n), got shape {M.shape}")
    n = M.shape[-1]
    if n == 0:
        raise ValueError("A must not be empty")

    if isinstance(t, (int, float)) and not isinstance(t, bool):
        # The common scalar case, without numpy's general machinery.
        t_float = real(t, "t")  # ValueError, not OverflowError, for a huge int
        if not math.isfinite(t_float):
            raise ValueError(f"t = {t_float} is not finite")
        scalar_t = True
        times = np.array([t_float])
    else:
        times = as_float_array(t, "t")
        scalar_t = times.ndim == 0
        if times.ndim > 1:
            raise ValueError(f"t must be a float or a 1-D array, got shape {times.shape}")
        times = times.reshape(-1)
        bad = np.flatnonzero(~np.isfinite(times))
        if bad.size:
            where = "t" if scalar_t else f"t[{bad[0]}]"
            raise ValueError(f"{where} = {times[bad[0]]} is not finite")

    batch = M.shape[:-2]
    lead: tuple[int, ...] = batch if scalar_t else (times.size, *batch)
    if method == TIGHT:
        if k_order is not None or k_sq is not None:
            raise ValueError('order and squarings do not apply to method="tight"')
        if return_info:
            raise ValueError('return_info is not available for method="tight"')
        return _expm_tight(M, times, lead)
    result, packed = _schemes.enclose(M, times, lead, method, k_order, k_sq)
    if not return_info:
        return result
    info = ExpmInfo(
        packed[..., 0].copy(),
        packed[..., 1].astype(np.uint32),
        packed[..., 2].astype(np.bool_),
    )
    return result, info


def _expm_tight(
    M: IntervalMatrix, times: NDArray[np.float64], lead: tuple[int, ...]
) -> IntervalMatrix:
    """The tight enclosure, each time on its own, intersected with scaling and squaring.

    The tight method refines its pieces where the bounds of the times it is
    given need it, so a batch of times would make each result depend on the
    others; here every distinct time is its own call, and a negative time is
    exp((-M) |t|). Where the estimated cost passes
    :data:`ivexpm.tight.TIGHT_MAX_WORK` the matrix gets scaling and squaring
    alone, with a warning.
    """
    n = M.shape[-1]
    shape = (*lead, n, n)
    flat_lo = M.lo.reshape(-1, n, n)
    flat_hi = M.hi.reshape(-1, n, n)
    if times.size == 0 or flat_lo.shape[0] == 0:
        empty = np.empty(shape)
        return IntervalMatrix._trusted(empty, empty.copy())
    flat = IntervalMatrix._trusted(flat_lo, flat_hi)
    lo = np.empty((times.size, *flat_lo.shape))
    hi = np.empty_like(lo)
    distinct, where = np.unique(times, return_inverse=True)
    where = where.reshape(-1)
    for u, t in enumerate(distinct):
        rows = np.flatnonzero(where == u)
        # One time per call here too: a batch of times would share doubling
        # chains (exp(A 2t) as the square of exp(A t)), which round differently.
        crude = _expm(flat, np.array([t]), "scaling_squaring", None, None, False)
        assert isinstance(crude, IntervalMatrix)
        lo[rows], hi[rows] = crude.lo[0], crude.hi[0]
    for b in range(flat_lo.shape[0]):
        Mb = IntervalMatrix._trusted(flat_lo[b], flat_hi[b])
        d = int(np.count_nonzero(flat_lo[b] < flat_hi[b]))
        if not (np.isfinite(flat_lo[b]).all() and np.isfinite(flat_hi[b]).all()):
            continue  # no family over an unbounded box: scaling and squaring's bound stands
        if not tight.tight_applies(n, d, stacklevel=5):
            continue
        for u, t in enumerate(distinct):
            if t == 0.0:
                continue  # scaling and squaring gives the identity exactly
            base = Mb if t > 0 else -Mb
            ylo, yhi = tight.expm_tight(base, np.array([abs(t)]))
            rows = np.flatnonzero(where == u)
            lo[rows, b] = np.maximum(lo[rows, b], ylo[0])
            hi[rows, b] = np.minimum(hi[rows, b], yhi[0])
    return IntervalMatrix._trusted(lo.reshape(shape), hi.reshape(shape))
