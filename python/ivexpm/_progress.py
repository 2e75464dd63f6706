"""A progress bar over a list of work items, when tqdm is installed (``ivexpm[plot]``)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TypeVar, cast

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
