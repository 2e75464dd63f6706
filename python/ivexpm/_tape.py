"""Recording a family's formulas once, as an expression tape for the core.

:func:`trace` runs the user's ``f`` a single time on :class:`Expr` objects
instead of numbers. Each arithmetic operation appends one slot to the tape
instead of computing anything, so what comes back is ``f`` as data: a
straight-line program over the parameters, which ``ivexpm._core.Tape``
evaluates on points, boxes, duals and hyper-duals with no Python in the loop.

What a tape can hold is what the core evaluates rigorously: ``+ - * /``,
negation, integer powers, :meth:`Expr.sqr`, :meth:`Expr.sqrt` and constants.
Anything that needs a parameter's value while ``f`` runs (a comparison, an
``if``, ``float(p)``, ``math.sqrt``) cannot be recorded, and is a
``TypeError`` that says so.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from ivexpm import _core
from ivexpm._core import Interval

_CODE = {name: k for k, name in enumerate(_core.TAPE_OPS)}

_ALLOWED = "+ - * /, integer powers, .sqr(), .sqrt() and constants"


class Expr:
    """A formula in the parameters, as ``f`` sees them while it is traced."""

    __slots__ = ("_slot", "_tape")

    def __init__(self, tape: _Recorder, slot: int) -> None:
        self._tape = tape
        self._slot = slot

    def _binary(self, name: str, other: Any, swap: bool = False) -> Expr:
        b = self._tape.operand(other)
        if b is None:
            return NotImplemented  # type: ignore[no-any-return]
        a, b = (b, self._slot) if swap else (self._slot, b)
        return self._tape.append(name, a, b)

    def __add__(self, other: Any) -> Expr:
        return self._binary("add", other)

    def __radd__(self, other: Any) -> Expr:
        return self._binary("add", other, swap=True)

    def __sub__(self, other: Any) -> Expr:
        return self._binary("sub", other)

    def __rsub__(self, other: Any) -> Expr:
        return self._binary("sub", other, swap=True)

    def __mul__(self, other: Any) -> Expr:
        return self._binary("mul", other)

    def __rmul__(self, other: Any) -> Expr:
        return self._binary("mul", other, swap=True)

    def __truediv__(self, other: Any) -> Expr:
        return self._binary("div", other)

    def __rtruediv__(self, other: Any) -> Expr:
        return self._binary("div", other, swap=True)

    def __neg__(self) -> Expr:
        return self._tape.append("neg", self._slot)

    def __pos__(self) -> Expr:
        return self

    def __pow__(self, n: Any) -> Expr:
        integral = isinstance(n, (int, np.integer)) and not isinstance(n, (bool, np.bool_))
        if not integral and isinstance(n, (float, np.floating)) and float(n).is_integer():
            n, integral = int(n), True
        if not integral:
            raise TypeError(
                f"f raises a parameter to the power {n!r}: only integer powers can be"
                " recorded (use .sqrt() for a square root)"
            )
        if abs(int(n)) > _core.TAPE_MAX_POWER:
            raise ValueError(
                f"f raises a parameter to the power {n}, beyond ±{_core.TAPE_MAX_POWER}"
            )
        return self._tape.append("powi", self._slot, int(n))

    def __rpow__(self, base: Any) -> Expr:
        raise TypeError(f"f raises {base!r} to a parameter's power: {_ALLOWED} only")

    def sqr(self) -> Expr:
        """The square, as one operation (tighter than ``x * x`` over a box)."""
        return self._tape.append("sqr", self._slot)

    def sqrt(self) -> Expr:
        """The square root; its argument must be nonnegative on the whole box."""
        return self._tape.append("sqrt", self._slot)

    def __array_ufunc__(self, ufunc: Any, method: str, *inputs: Any, **kwargs: Any) -> Any:
        # numpy's arithmetic on an Expr (np.sqrt(p[0]), np.float64(2) * p[0],
        # an array times p[0]) comes here instead of converting it to a float.
        op = _UFUNCS.get(ufunc.__name__)
        if method != "__call__" or kwargs or op is None:
            raise TypeError(
                f"f applies numpy's {ufunc.__name__} to a parameter: a family's f must be"
                f" built from {_ALLOWED}"
            )
        if any(isinstance(x, np.ndarray) and x.ndim > 0 for x in inputs):
            # Entry by entry, through numpy's object loops, which call back
            # into the operators here (an Expr inside a 0-d object array).
            return ufunc(*(np.asarray(x, dtype=object) for x in inputs))
        # A numpy scalar becomes an Interval first (a long double enclosed
        # outward, not rounded), which defers to this Expr's operators.
        return op(*(_scalar(x) for x in inputs))

    def _refuse(self, *_: Any) -> Any:
        raise TypeError(
            "f needs the value of a parameter (a comparison, a branch, float() or a"
            f" math function): a family's f must be built from {_ALLOWED}, so that"
            " the core can evaluate it on whole boxes"
        )

    __bool__ = __float__ = __int__ = __index__ = __complex__ = _refuse
    __lt__ = __le__ = __gt__ = __ge__ = __eq__ = __ne__ = _refuse
    __abs__ = __floor__ = __ceil__ = __round__ = __trunc__ = __mod__ = __floordiv__ = _refuse
    __hash__ = None  # type: ignore[assignment]


def _scalar(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        x = x[()]
    if isinstance(x, (np.bool_, np.complexfloating)):
        raise TypeError(
            f"f uses a {type(x).__name__} constant: only real constants can be recorded"
        )
    return Interval(x) if isinstance(x, np.generic) else x


_UFUNCS: dict[str, Callable[..., Any]] = {
    "add": operator.add,
    "subtract": operator.sub,
    "multiply": operator.mul,
    "divide": operator.truediv,
    "true_divide": operator.truediv,
    "negative": operator.neg,
    "positive": operator.pos,
    "power": operator.pow,
    "square": lambda x: x.sqr() if isinstance(x, Expr) else x * x,
    "sqrt": lambda x: x.sqrt() if isinstance(x, Expr) else math.sqrt(x),
}


class _Recorder:
    """The tape being recorded: rows ``(op, a, b)`` and the constants."""

    def __init__(self, d: int) -> None:
        self.rows: list[tuple[int, int, int]] = []
        self.const_lo: list[float] = []
        self.const_hi: list[float] = []
        self._consts: dict[tuple[float, float], int] = {}
        self.params = [self.append("param", j) for j in range(d)]

    def append(self, name: str, a: int, b: int = 0) -> Expr:
        self.rows.append((_CODE[name], a, b))
        return Expr(self, len(self.rows) - 1)

    def constant(self, x: Any) -> int:
        """The slot of the constant ``x``, enclosed outward where a float cannot
        hold it (an int above 2^53, a longdouble)."""
        v = x if isinstance(x, Interval) else Interval(x)
        key = (v.lo, v.hi)
        slot = self._consts.get(key)
        if slot is None:
            self.const_lo.append(v.lo)
            self.const_hi.append(v.hi)
            slot = self.append("const", len(self.const_lo) - 1)._slot
            self._consts[key] = slot
        return slot

    def operand(self, x: Any) -> int | None:
        """The slot of an operand: an Expr of this tape, or a real constant;
        None for anything else."""
        if isinstance(x, Expr):
            if x._tape is not self:
                raise TypeError("f mixes expressions of two different traces")
            return x._slot
        if isinstance(x, (bool, np.bool_)):
            return None
        if isinstance(x, (Interval, int, float, np.integer, np.floating)):
            return self.constant(x)
        return None

    def tape(self, outputs: list[int]) -> _core.Tape:
        code = np.array(self.rows, dtype=np.int64).reshape(-1, 3)
        return _core.Tape(
            len(self.params),
            code,
            np.array(self.const_lo, dtype=np.float64),
            np.array(self.const_hi, dtype=np.float64),
            np.array(outputs, dtype=np.int64),
        )


def recorder(d: int) -> tuple[_Recorder, list[Expr]]:
    """A new tape in ``d`` parameters, and the parameters to call ``f`` with."""
    rec = _Recorder(d)
    return rec, rec.params


def finish(rec: _Recorder, cells: list[list[Any]]) -> _core.Tape:
    """The tape whose outputs are the cells of ``f``'s square matrix, row by
    row (each an Expr of ``rec`` or a real constant)."""
    outputs = []
    for row in cells:
        for x in row:
            slot = rec.operand(x)
            if slot is None:
                raise TypeError(f"f returned a {type(x).__name__}, not a number or a formula")
            outputs.append(slot)
    return rec.tape(outputs)
