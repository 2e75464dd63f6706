"""Round-to-nearest for the duration of a public call, whatever the caller set.

The core sets the mode at each of its own entry points. The Python layer's
numpy arithmetic (the exact residuals, the outward steps with ``nextafter``,
the error-free sums of ``IntervalMatrix.wid``) assumes round-to-nearest too:
under another mode its error terms are no longer exact. Public functions that
compute are wrapped in :func:`nearest_rounding`, which costs one call into the
core when the mode is already round-to-nearest.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar, cast

from ivexpm import _core

F = TypeVar("F", bound=Callable[..., Any])


def nearest_rounding(f: F) -> F:
    """``f`` run under round-to-nearest, with the caller's mode restored after."""

    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        saved = _core.enter_nearest_rounding()
        if saved is None:
            return f(*args, **kwargs)
        try:
            return f(*args, **kwargs)
        finally:
            _core.restore_rounding(saved)

    return cast(F, wrapper)
