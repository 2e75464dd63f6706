"""Interval arrays and matrices with numpy batching and directed rounding."""

from __future__ import annotations

from typing import Any, Union, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm import _core
from ivexpm._core import Interval
from ivexpm._enclose import outward_arrays
from ivexpm._fpenv import nearest_rounding
from ivexpm._validate import as_float_array, check_bounds, check_no_nan, entry

Operand = Union["IntervalMatrix", Interval, ArrayLike]


class IntervalMatrix:
    """An array of independent intervals ``[lo, hi]``, usually of shape ``(..., n, n)``.

    Leading dimensions are a batch, as in numpy: ``@`` multiplies matching
    matrices, ``+``, ``-`` and ``*`` work entrywise with broadcasting, and every
    result encloses the exact set of results over all point arrays inside.

    Parameters
    ----------
    lo, hi : array_like
        Lower and upper bounds of the same shape. With ``hi`` omitted the
        matrix is a point (zero-width) matrix.

        The matrix keeps its own read-only copy of the bounds where numpy
        would share the caller's memory, so the caller's arrays stay writable
        and later changes to them do not reach the matrix.

    Raises
    ------
    ValueError
        If a bound is NaN, ``lo > hi`` somewhere, or the shapes differ; the
        message names the entry.

    Examples
    --------
    >>> A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
    >>> A.shape
    (2, 2)
    >>> A[0, 0]
    Interval(-9.0, -7.0)
    >>> (A @ A)[1, 0]
    Interval(-7.0, -5.0)
    """

    __slots__ = ("_hi", "_lo")
    __array_ufunc__ = None  # let ndarray + IntervalMatrix reach our __radd__

    def __init__(self, lo: ArrayLike, hi: ArrayLike | None = None) -> None:
        # Inputs a float cannot hold (ints above 2^53, Fractions, longdouble)
        # are rounded outward, so that the matrix holds the numbers given.
        down, up = outward_arrays(lo, "lo")
        lo_a = _own(down, lo)
        if hi is None:
            hi_a = lo_a if up is down else up
        else:
            hi_a = _own(outward_arrays(hi, "hi")[1], hi)
        if lo_a.ndim == 0:
            raise ValueError(
                "IntervalMatrix needs at least one dimension; use Interval for scalars"
            )
        if lo_a.shape != hi_a.shape:
            raise ValueError(f"lo has shape {lo_a.shape} but hi has shape {hi_a.shape}")
        check_bounds(lo_a, hi_a, "A")
        self._lo = lo_a
        self._hi = hi_a
        self._lo.flags.writeable = False
        self._hi.flags.writeable = False

    @classmethod
    def _trusted(cls, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> IntervalMatrix:
        """Wraps bounds produced by the core, which are valid by construction."""
        obj = cls.__new__(cls)
        obj._lo = lo
        obj._hi = hi
        lo.setflags(write=False)
        hi.setflags(write=False)
        return obj

    @classmethod
    def _frozen(cls, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> IntervalMatrix:
        """:meth:`_trusted` for arrays the core has already made read-only."""
        obj = cls.__new__(cls)
        obj._lo = lo
        obj._hi = hi
        return obj

    @classmethod
    @nearest_rounding
    def from_midrad(cls, mid: ArrayLike, rad: ArrayLike) -> IntervalMatrix:
        """The enclosure ``[mid - rad, mid + rad]``, rounded outward.

        >>> IntervalMatrix.from_midrad([[1.0]], [[0.5]])[0, 0]
        Interval(0.5, 1.5)
        """
        m_lo, m_hi = outward_arrays(mid, "mid")
        r = outward_arrays(rad, "rad")[1]
        m_lo, m_hi, r = np.broadcast_arrays(m_lo, m_hi, r)
        m = m_lo
        check_no_nan(m, "mid")
        check_no_nan(r, "rad")
        bad = np.argwhere(r < 0)
        if bad.size:
            raise ValueError(f"rad{entry(tuple(bad[0]))} is negative")
        if np.any(np.isinf(m)):
            raise ValueError("mid must be finite")
        return IntervalMatrix(m_lo, m_hi) + IntervalMatrix(-r, r)

    # -- properties ---------------------------------------------------------
    @property
    def lo(self) -> NDArray[np.float64]:
        """Lower bounds (read-only float64 array)."""
        return self._lo

    @property
    def hi(self) -> NDArray[np.float64]:
        """Upper bounds (read-only float64 array)."""
        return self._hi

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self._lo.shape)

    @property
    def ndim(self) -> int:
        return int(self._lo.ndim)

    @property
    def mid(self) -> NDArray[np.float64]:
        """Midpoints, each a float inside its interval (IEEE 1788 ``mid``)."""
        mid, _ = _core.midrad(self._lo.ravel(), self._hi.ravel())
        return mid.reshape(self.shape)

    @property
    def rad(self) -> NDArray[np.float64]:
        """Radii about :attr:`mid`, rounded up."""
        _, rad = _core.midrad(self._lo.ravel(), self._hi.ravel())
        return rad.reshape(self.shape)

    @property
    @nearest_rounding
    def wid(self) -> NDArray[np.float64]:
        """Widths ``hi - lo``, rounded up (exact when the difference is a float)."""
        a, b = self._hi, -self._lo
        with np.errstate(invalid="ignore", over="ignore"):
            w = a + b
            # TwoSum: err is the exact rounding error of the subtraction.
            bv = w - a
            err = (a - (w - bv)) + (b - bv)
            up = np.where(err > 0, np.nextafter(w, np.inf), w)
        return np.where(np.isfinite(w), up, np.inf)

    @property
    def is_bounded(self) -> bool:
        """Whether every bound is finite."""
        return bool(np.all(np.isfinite(self._lo)) and np.all(np.isfinite(self._hi)))

    # -- set relations ------------------------------------------------------
    def contains(self, m: Operand) -> Any:
        """Whether the point array (or interval matrix) ``m`` lies inside.

        Reduces over the last two axes (the matrix), so a batch of shape
        ``(b, n, n)`` gives ``b`` answers.

        >>> A = IntervalMatrix([[0, 1]], [[1, 2]])
        >>> A.contains([[0.5, 1.5]]), A.contains([[2.0, 1.5]])
        (True, False)
        """
        if isinstance(m, IntervalMatrix):
            inside = (self._lo <= m._lo) & (m._hi <= self._hi)
        else:
            p = as_float_array(m, "M")
            inside = (self._lo <= p) & (p <= self._hi)
        axes = tuple(range(-min(2, inside.ndim), 0))
        out = np.all(inside, axis=axes)
        return bool(out) if np.ndim(out) == 0 else out

    # -- indexing -----------------------------------------------------------
    def __getitem__(self, key: Any) -> Any:
        lo = self._lo[key]
        hi = self._hi[key]
        if np.ndim(lo) == 0:
            return Interval(float(lo), float(hi))
        return IntervalMatrix._trusted(np.array(lo), np.array(hi))

    def __len__(self) -> int:
        return int(self._lo.shape[0])

    # -- arithmetic ---------------------------------------------------------
    def _elementwise(self, op: str, other: Operand, reflected: bool = False) -> IntervalMatrix:
        b = _coerce(other)
        a = self
        if reflected:
            a, b = b, a
        try:
            alo, ahi, blo, bhi = np.broadcast_arrays(a._lo, a._hi, b._lo, b._hi)
        except ValueError:
            raise ValueError(
                f"{op}: shapes {a.shape} and {b.shape} do not broadcast together"
            ) from None
        shape = alo.shape
        if op == "div" and ((blo == 0) & (bhi == 0)).any():
            at = tuple(int(i) for i in np.argwhere((blo == 0) & (bhi == 0))[0])
            raise ValueError(
                f"division by [0, 0] at entry {list(at)} of the divisor: the quotient is empty"
            )
        lo, hi = _core.elementwise(
            op,
            np.ascontiguousarray(alo).ravel(),
            np.ascontiguousarray(ahi).ravel(),
            np.ascontiguousarray(blo).ravel(),
            np.ascontiguousarray(bhi).ravel(),
        )
        return IntervalMatrix._trusted(lo.reshape(shape), hi.reshape(shape))

    def __add__(self, other: Operand) -> IntervalMatrix:
        return self._elementwise("add", other)

    def __radd__(self, other: Operand) -> IntervalMatrix:
        return self._elementwise("add", other, reflected=True)

    def __sub__(self, other: Operand) -> IntervalMatrix:
        return self._elementwise("sub", other)

    def __rsub__(self, other: Operand) -> IntervalMatrix:
        return self._elementwise("sub", other, reflected=True)

    def __mul__(self, other: Operand) -> IntervalMatrix:
        return self._elementwise("mul", other)

    def __rmul__(self, other: Operand) -> IntervalMatrix:
        return self._elementwise("mul", other, reflected=True)

    def __truediv__(self, other: Operand) -> IntervalMatrix:
        """Entrywise quotients, each enclosing ``{x / y}`` as IEEE 1788 defines it:
        unbounded where a divisor contains zero, and ``ValueError`` where a
        divisor is [0, 0].

        >>> q = IntervalMatrix([1.0, 2.0]) / 3.0
        >>> bool(q.lo[0] <= 1 / 3 <= q.hi[0]), bool(q.lo[0] < q.hi[0])
        (True, True)
        """
        return self._elementwise("div", other)

    def __rtruediv__(self, other: Operand) -> IntervalMatrix:
        return self._elementwise("div", other, reflected=True)

    def __neg__(self) -> IntervalMatrix:
        return IntervalMatrix._trusted(-self._hi, -self._lo)

    def __pos__(self) -> IntervalMatrix:
        return self

    # Typed as a matrix, the common case; the product of two 1-D arrays is
    # an Interval, as numpy's is a scalar.
    def __matmul__(self, other: Operand) -> IntervalMatrix:
        return cast(IntervalMatrix, _matmul(self, _coerce(other)))

    def __rmatmul__(self, other: Operand) -> IntervalMatrix:
        return cast(IntervalMatrix, _matmul(_coerce(other), self))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, IntervalMatrix):
            return NotImplemented
        return bool(
            self.shape == other.shape
            and np.array_equal(self._lo, other._lo)
            and np.array_equal(self._hi, other._hi)
        )

    __hash__ = None  # type: ignore[assignment]

    def __reduce__(self) -> tuple[type[IntervalMatrix], tuple[Any, ...]]:
        # Through the constructor, so that an unpickled (or deep-copied) matrix
        # has its bounds checked and read-only again: pickle itself would hand
        # back writable arrays.
        if self._hi is self._lo:
            return (type(self), (self._lo,))
        return (type(self), (self._lo, self._hi))

    def __repr__(self) -> str:
        """Code that rebuilds the matrix, given ``from ivexpm import IntervalMatrix``
        and ``from numpy import array, inf``, with every bound to the bit; above
        :data:`REPR_MAX_SIZE` entries, a summary in angle brackets instead.

        >>> IntervalMatrix([[1.0, -np.inf]], [[1.0, 0.5]])
        IntervalMatrix(array([[1.0, -inf]]), array([[1.0, 0.5]]))
        >>> IntervalMatrix(np.eye(8))
        <IntervalMatrix of shape (8, 8), bounds in [0.0, 1.0]>
        """
        if self._lo.size > REPR_MAX_SIZE:
            low = float(self._lo.min()) if self._lo.size else 0.0
            high = float(self._hi.max()) if self._hi.size else 0.0
            return f"<IntervalMatrix of shape {self.shape}, bounds in [{low!r}, {high!r}]>"
        lo = _array_code(self._lo)
        if _same_bits(self._lo, self._hi):
            return f"IntervalMatrix({lo})"  # a point matrix
        return f"IntervalMatrix({lo}, {_array_code(self._hi)})"


# Matrices of up to this many entries print in full (a 6 x 6 one does).
REPR_MAX_SIZE = 36


def _own(arr: NDArray[np.float64], source: object) -> NDArray[np.float64]:
    """``arr``, or a copy where it shares memory with the caller's ``source``.

    np.asarray hands back the caller's own float64 array, or a view of its
    memory; freezing that would make the caller's array read-only, and the
    caller could still change the bounds through another view. A list or a
    converted array shares nothing and is kept as it is.
    """
    if arr is source:
        return arr.copy()
    if isinstance(source, (list, tuple)) or not np.shares_memory(arr, source):
        return arr
    return arr.copy()


def _same_bits(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Whether two float arrays are equal bit for bit (so -0.0 differs from 0.0)."""
    return a is b or bool(np.array_equal(a.view(np.uint64), b.view(np.uint64)))


def _array_code(a: NDArray[np.float64]) -> str:
    """``array([...])`` that evaluates to ``a`` exactly: repr(float) is the
    shortest string that reads back to the same float, "inf" and "-inf" included."""
    if a.size == 0:
        return f"array([]).reshape({a.shape})"

    def nested(x: Any) -> str:
        if isinstance(x, list):
            return "[" + ", ".join(nested(v) for v in x) + "]"
        return repr(float(x))

    return f"array({nested(a.tolist())})"


def _coerce(x: Operand) -> IntervalMatrix:
    if isinstance(x, IntervalMatrix):
        return x
    if isinstance(x, Interval):
        return IntervalMatrix._trusted(np.array(x.lo), np.array(x.hi))
    down, up = outward_arrays(x, "operand")
    check_no_nan(down, "operand")
    if np.any(np.isinf(down) & (down == up)):
        raise ValueError("point operands must be finite")
    return IntervalMatrix._trusted(down, up.copy())


def _matmul(a: IntervalMatrix, b: IntervalMatrix) -> IntervalMatrix | Interval:
    if a.ndim == 0 or b.ndim == 0:
        raise ValueError("matmul: operands must have at least one dimension")
    a_vec = a.ndim == 1
    b_vec = b.ndim == 1
    alo, ahi = (a._lo[None, :], a._hi[None, :]) if a_vec else (a._lo, a._hi)
    blo, bhi = (b._lo[:, None], b._hi[:, None]) if b_vec else (b._lo, b._hi)
    n, k = alo.shape[-2:]
    k2, p = blo.shape[-2:]
    if k != k2:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not fit ({k} != {k2})")
    try:
        batch = np.broadcast_shapes(alo.shape[:-2], blo.shape[:-2])
    except ValueError:
        raise ValueError(f"matmul: batch shapes of {a.shape} and {b.shape} differ") from None
    size = int(np.prod(batch, dtype=np.int64))

    def flat(x: NDArray[np.float64], rows: int, cols: int) -> NDArray[np.float64]:
        return np.ascontiguousarray(np.broadcast_to(x, (*batch, rows, cols))).ravel()

    lo, hi = _core.matmul(
        flat(alo, n, k), flat(ahi, n, k), flat(blo, k, p), flat(bhi, k, p), size, n, k, p
    )
    shape: tuple[int, ...] = (*batch, n, p)
    lo, hi = lo.reshape(shape), hi.reshape(shape)
    # Drop the axes that numpy's matmul adds for 1-D operands.
    if a_vec and b_vec:
        lo, hi = lo[..., 0, 0], hi[..., 0, 0]
        if lo.ndim == 0:  # an inner product is a scalar, as in numpy
            return Interval(float(lo), float(hi))
    elif a_vec:
        lo, hi = lo[..., 0, :], hi[..., 0, :]
    elif b_vec:
        lo, hi = lo[..., 0], hi[..., 0]
    return IntervalMatrix._trusted(np.ascontiguousarray(lo), np.ascontiguousarray(hi))
