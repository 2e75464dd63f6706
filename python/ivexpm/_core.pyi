"""Type stubs for the compiled extension ``ivexpm._core``."""

from typing import SupportsFloat, TypeAlias, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Interval",
    "MAX_ORDER",
    "MAX_SQUARINGS",
    "TAPE_MAX_POWER",
    "TAPE_OPS",
    "TAYLOR_MAX_N",
    "Tape",
    "block_basis",
    "elementwise",
    "enter_nearest_rounding",
    "expm",
    "expm_one",
    "expm_sensitivities",
    "expm_centered",
    "expm_centered_family",
    "face_bounds",
    "matmul",
    "midrad",
    "real_bounds",
    "modal_envelope",
    "mode_models",
    "restore_rounding",
    "taylor_response",
]

MAX_ORDER: int
MAX_SQUARINGS: int
TAPE_OPS: list[str]
TAPE_MAX_POWER: int
TAYLOR_MAX_N: int

_Real = SupportsFloat
_Operand: TypeAlias = "Interval | float | int"

@final
class Interval:
    """A closed interval [lo, hi] with f64 bounds and tightest outward-rounded arithmetic.

    Floats are taken exactly as their binary value; integers that a float
    cannot hold exactly are enclosed by the two neighbouring floats.

    >>> Interval(1, 2) + 0.5
    Interval(1.5, 2.5)
    """

    def __new__(cls, lo: _Real, hi: _Real | None = None) -> Interval: ...
    @property
    def lo(self) -> float: ...
    @property
    def hi(self) -> float: ...
    @property
    def mid(self) -> float: ...
    @property
    def rad(self) -> float: ...
    @property
    def wid(self) -> float: ...
    @property
    def mag(self) -> float: ...
    def sqr(self) -> Interval: ...
    def sqrt(self) -> Interval: ...
    def sin(self) -> Interval:
        """sin of every value of the interval, rounded outward."""
    def cos(self) -> Interval:
        """cos of every value of the interval, rounded outward."""
    def abs(self) -> Interval: ...
    def hull(self, other: _Operand) -> Interval: ...
    def intersection(self, other: _Operand) -> Interval: ...
    def contains(self, x: _Operand) -> bool: ...
    def subset(self, other: _Operand) -> bool: ...
    def __contains__(self, x: _Operand, /) -> bool: ...
    def __neg__(self) -> Interval: ...
    def __pos__(self) -> Interval: ...
    def __abs__(self) -> Interval: ...
    def __add__(self, other: _Operand, /) -> Interval: ...
    def __radd__(self, other: _Operand, /) -> Interval: ...
    def __sub__(self, other: _Operand, /) -> Interval: ...
    def __rsub__(self, other: _Operand, /) -> Interval: ...
    def __mul__(self, other: _Operand, /) -> Interval: ...
    def __rmul__(self, other: _Operand, /) -> Interval: ...
    def __truediv__(self, other: _Operand, /) -> Interval: ...
    def __rtruediv__(self, other: _Operand, /) -> Interval: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __hash__(self) -> int: ...

_F64: TypeAlias = NDArray[np.float64]
_Bounds: TypeAlias = tuple[_F64, _F64]

@final
class Tape:
    """An expression tape: a family's formulas in ``params`` parameters as
    rows ``(op, a, b)`` (``op`` indexes :data:`TAPE_OPS`), evaluated by the core.
    ``ivexpm._tape`` records one by tracing a function."""

    def __new__(
        cls,
        params: int,
        code: NDArray[np.int64],
        const_lo: _F64,
        const_hi: _F64,
        outputs: NDArray[np.int64],
    ) -> Tape: ...
    @property
    def params(self) -> int: ...
    @property
    def outputs(self) -> int: ...
    def floats(self, points: _F64) -> _F64: ...
    def intervals(self, lo: _F64, hi: _F64) -> _Bounds: ...
    def gradients(self, lo: _F64, hi: _F64) -> tuple[_Bounds, _Bounds]: ...
    def monotone(self, lo: _F64, hi: _F64) -> _Bounds: ...
    def hyperduals(self, lo: _F64, hi: _F64) -> tuple[_Bounds, _Bounds, _Bounds]: ...

def elementwise(
    op: str,
    alo: NDArray[np.float64],
    ahi: NDArray[np.float64],
    blo: NDArray[np.float64],
    bhi: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def midrad(
    lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def real_bounds(x: object, what: str) -> tuple[float, float] | None: ...
def matmul(
    alo: NDArray[np.float64],
    ahi: NDArray[np.float64],
    blo: NDArray[np.float64],
    bhi: NDArray[np.float64],
    batch: int,
    n: int,
    k: int,
    p: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def expm(
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    batch: int,
    n: int,
    times: float | NDArray[np.float64],
    method: str,
    shape: list[int],
    order: int | None = None,
    squarings: int | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint64]]:
    """Lower and upper bounds shaped ``shape`` (read-only arrays), and flat
    (order, squarings, bounded) per result."""

def expm_one(
    lo: object, hi: object, t: float, method: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Read-only bounds of exp(A t) for one C-contiguous float64 n x n matrix
    at one finite time, or None for any other input (``expm`` then takes it)."""

def expm_centered(
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    n: int,
    times: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Flat row-major bounds of exp(A t_k), (k, n, n), by the centred form with
    the derivatives at the centre, for one row-major n x n matrix with finite bounds."""

def expm_centered_family(
    centre: tuple[NDArray[np.float64], NDArray[np.float64]],
    slopes: tuple[NDArray[np.float64], NDArray[np.float64]],
    second: tuple[NDArray[np.float64], NDArray[np.float64]],
    whole: tuple[NDArray[np.float64], NDArray[np.float64]],
    radii: NDArray[np.float64],
    n: int,
    right: NDArray[np.float64],
    times: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Flat row-major bounds of exp(A(p) t_k) R, (k, n, q), over a box of
    parameters by the centred form: (lo, hi) pairs of flat row-major A(c),
    dA/dp_j at c (d, n, n), d2A/dp_j dp_l over the box for j <= l (empty for an
    affine family) and A over the box; the radii, R (n, q) and the times."""

def expm_sensitivities(
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    dlo: NDArray[np.float64],
    dhi: NDArray[np.float64],
    slo: NDArray[np.float64],
    shi: NDArray[np.float64],
    n: int,
    times: NDArray[np.float64],
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
]:
    """Flat row-major bounds of exp(A t_k), shape (k, n, n), of its
    derivatives along the directions D_j, shape (k, d, n, n), and, given the
    second derivatives S of A, of its second derivatives, (k, pairs, n, n)."""

def taylor_response(
    a: NDArray[np.float64],
    a_rem: NDArray[np.float64],
    v_re: NDArray[np.float64],
    v_im: NDArray[np.float64],
    w_re: NDArray[np.float64],
    w_im: NDArray[np.float64],
    eps: NDArray[np.float64],
    r: NDArray[np.float64],
    times: NDArray[np.float64],
    x0: NDArray[np.float64],
    n: int,
    q: int,
) -> (
    tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None
): ...
def face_bounds(
    q0: NDArray[np.float64],
    g: NDArray[np.float64],
    c: NDArray[np.float64],
    rem: NDArray[np.float64],
    pattern: NDArray[np.float64],
    r: NDArray[np.float64],
    tau_lo: NDArray[np.float64],
    tau_hi: NDArray[np.float64],
    cutoff: NDArray[np.float64],
    lower: bool,
    splits: int,
    refine: int,
    gap: float,
    max_boxes: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def block_basis(
    a: NDArray[np.float64], n: int
) -> (
    tuple[
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
        list[int],
        list[int],
        float,
    ]
    | None
):
    """(T, T^-1 lo, T^-1 hi, cluster sizes, pair starts, condition), flat row-major, or None."""

def mode_models(
    tape: Tape,
    n: int,
    lo: _F64,
    hi: _F64,
    x0_lo: _F64,
    x0_hi: _F64,
) -> list[_F64] | None:
    """Models of a tape family's modes over the piece [lo, hi]: eigenvalues and
    coefficients, a centre holding all but the first-order terms and the
    first-order coefficients, each last axis (re lo, re hi, im lo, im hi); None
    where a pair does not verify or eigenvalues may meet."""

def modal_envelope(
    tape: Tape,
    n: int,
    lo: _F64,
    hi: _F64,
    x0_lo: _F64,
    x0_hi: _F64,
    times: _F64,
    levels: int,
    splits: int = 0,
    known_lo: _F64 | None = None,
    known_hi: _F64 | None = None,
) -> tuple[_F64, _F64]:
    """Bounds (k, n) of exp(A(p) t) x0 over the box [lo, hi] at each time, from the
    modal engine over at most 2**levels pieces, each (time, state) then halving up
    to ``splits`` of them where its bound's ends lie; infinite where no piece
    verified. ``known_lo``/``known_hi`` (k, n), an enclosure that holds already,
    stop the halving of an end that it already holds as closely."""

def enter_nearest_rounding() -> int | None:
    """Sets round-to-nearest on this thread; returns the caller's mode, or None if unchanged."""

def restore_rounding(mode: int) -> None:
    """Restores a mode that ``enter_nearest_rounding`` returned."""
