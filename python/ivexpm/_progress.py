"""A progress bar over a list of work items, when tqdm is installed (``ivexpm[plot]``)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any, TypeVar, cast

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

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass


def counter(total: int, label: str, enabled: bool) -> Any:
    """A bar counting up to ``total`` (``update``, ``set_postfix_str``, ``close``),
    or a silent stand-in when not ``enabled`` or without tqdm."""
    if not enabled:
        return _Silent()
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - depends on the environment
        return _Silent()
    return tqdm(total=total, desc=label, leave=False)
