"""Progress bars (tqdm, when installed: ``ivexpm[plot]``): over a list of work items,
over a count, and over the share of a paving's volume decided."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Sequence
from fractions import Fraction
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

T = TypeVar("T")


def progress(items: Sequence[T], label: str, enabled: bool, leave: bool = True) -> Iterable[T]:
    """``items``, wrapped in a tqdm bar when ``enabled``; unchanged without tqdm,
    since the bar is a convenience and the work is the same."""
    if not enabled:
        return items
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - depends on the environment
        return items
    return cast(Iterable[T], tqdm(items, desc=label, leave=leave))


class _Silent:
    """The bar's interface, doing nothing."""

    def update(self, n: float = 1) -> None:
        pass

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        pass


def counter(total: float, label: str, enabled: bool, bar_format: str | None = None) -> Any:
    """A bar counting up to ``total`` (``update``, ``set_postfix_str``, ``close``),
    or a silent stand-in when not ``enabled`` or without tqdm."""
    if not enabled:
        return _Silent()
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - depends on the environment
        return _Silent()
    return tqdm(total=total, desc=label, leave=False, bar_format=bar_format)


_DECIDED_FORMAT = "{desc}: {percentage:5.1f}% decided |{bar}| {elapsed}<{remaining}{postfix}"
# The decided bar counts whole millionths of the volume: integer steps add up
# to its total exactly.
_PARTS = 1_000_000


class DecidedShare:
    """A bar of how much of a box's volume is decided, from 0 to a fixed 100 %.

    A paving's number of boxes is unknown until it ends, so a bar over boxes
    has a growing total and a wrong ETA. The share of the volume decided only
    grows, and ends at exactly 100 %: each box adds its share when it is final
    (``is_final(box, verdict)``: decided, or left at the resolution) and
    nothing when it is split, since its halves add theirs. Shares are summed
    as exact fractions of floats (a bisection's halves add up exactly to the
    box), and the bar, counting millionths of the volume, ends at its total
    and never passes it. ``done`` may be called from several threads.

    >>> import numpy as np
    >>> whole = np.array([[0.0, 1.0], [0.0, 4.0]])
    >>> bar = DecidedShare(whole, lambda box, v: v != 0, "pave", enabled=False)
    >>> bar.done(np.array([[0.0, 0.5], [0.0, 4.0]]), 1)    # decided: half the area
    >>> bar.done(np.array([[0.5, 1.0], [0.0, 4.0]]), 0)    # to be split: nothing yet
    >>> bar.percent
    50.0
    """

    def __init__(
        self,
        whole: NDArray[np.float64],
        is_final: Callable[[NDArray[np.float64], int], bool],
        label: str,
        enabled: bool,
    ) -> None:
        self._span = [Fraction(float(hi)) - Fraction(float(lo)) for lo, hi in whole]
        self._is_final = is_final
        self._decided = Fraction(0)
        self._shown = 0
        self._boxes = 0
        self._lock = threading.Lock()
        self._bar = counter(_PARTS, label, enabled, _DECIDED_FORMAT)

    @property
    def percent(self) -> float:
        """The share of the volume decided so far, in percent."""
        return float(100 * self._decided)

    def done(self, box: NDArray[np.float64], verdict: int) -> None:
        """Counts one evaluated box: its share of the volume if it is final."""
        with self._lock:
            self._boxes += 1
            if self._is_final(box, verdict):
                share = Fraction(1)
                for (lo, hi), span in zip(box, self._span):
                    share *= (Fraction(float(hi)) - Fraction(float(lo))) / span
                self._decided += share
            now = min(_PARTS, int(self._decided * _PARTS))
            step, self._shown = now - self._shown, now
            self._bar.set_postfix_str(f"{self._boxes} boxes", refresh=False)
            self._bar.update(step)

    def close(self) -> None:
        self._bar.close()
