"""Road inputs, handled exactly by augmenting the state with their own dynamics.

An input u(t) that solves a linear ODE w' = W w, u = w_0, joins the system
as extra states: for x' = A x + B u the augmented system is

    d/dt [x; w] = [[A, B e_0^T], [0, W]] [x; w],

so x(t) is read off exp(Ã t) [x0; w0] with no quadrature error and no matrix
inverse. A constant (a step) is one state with W = 0; a sinusoid a sin(ωt) is
the pair (a sin ωt, a cos ωt) rotating at ω.

>>> Step(0.05).dynamics()
(array([[0.]]), array([0.05]))
>>> W, w0 = Sine(0.02, 10.0).dynamics()
>>> W.tolist(), w0.tolist()
([[0.0, 10.0], [-10.0, 0.0]], [0.0, 0.02])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Union, cast

import numpy as np
from numpy.typing import NDArray

from ivexpm._validate import real

# The paper's transient (§6.1.1): the body displaced by 10 cm, at rest.
SNAP: tuple[float, float, float, float] = (0.1, 0.0, 0.0, 0.0)


class Input(Protocol):
    """A scalar input u(t) = w_0(t) with w' = W w, w(0) = w0."""

    def dynamics(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Returns (W, w0)."""
        ...


def _finite(name: str, value: object) -> float:
    v = real(value, name)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


@dataclass(frozen=True)
class Step:
    """A road step: z_r(t) = height for t >= 0 (metres)."""

    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _finite("height", self.height))

    def dynamics(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.zeros((1, 1)), np.array([self.height])


@dataclass(frozen=True)
class Sine:
    """A harmonic road: z_r(t) = amplitude * sin(omega t). §6.2 uses Sine(0.02, 10.0)."""

    amplitude: float
    omega: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _finite("amplitude", self.amplitude))
        object.__setattr__(self, "omega", _finite("omega", self.omega))

    def dynamics(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        w = self.omega
        return np.array([[0.0, w], [-w, 0.0]]), np.array([0.0, self.amplitude])


Road = Union[Step, Sine, None]


def check_road(road: object) -> Input | None:
    """``road`` if it is None or an :class:`Input`, else ``TypeError``.

    Anything with a callable ``dynamics`` method is an input, as the protocol
    says; checking it up front turns a misspelt road (a string, a number)
    into a clear error instead of an AttributeError deep in a simulation.

    >>> check_road(Step(0.1))
    Step(height=0.1)
    >>> check_road("sine")
    Traceback (most recent call last):
    ...
    TypeError: road must be None, an ivexpm.inputs.Step or Sine, or ... got str
    """
    if road is None:
        return None
    # A class (Sine rather than Sine(0.02, 10.0)) has the method too, unbound.
    if not isinstance(road, type) and callable(getattr(road, "dynamics", None)):
        return cast(Input, road)
    raise TypeError(
        "road must be None, an ivexpm.inputs.Step or Sine, or an object with a dynamics()"
        f" method (the Input protocol), got {type(road).__name__}"
    )


def augment(
    a_lo: NDArray[np.float64],
    a_hi: NDArray[np.float64],
    b_lo: NDArray[np.float64],
    b_hi: NDArray[np.float64],
    x0: NDArray[np.float64],
    road: Input | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Bounds of Ã (batched over leading axes) and x̃0 for a system driven by ``road``.

    ``a_*`` have shape (..., n, n), ``b_*`` shape (..., n, 1). Without a road
    the system is returned unchanged.
    """
    if road is None:
        return a_lo, a_hi, x0
    W, w0 = road.dynamics()
    n = a_lo.shape[-1]
    m = W.shape[0]
    batch = np.broadcast_shapes(a_lo.shape[:-2], b_lo.shape[:-2])
    lo = np.zeros((*batch, n + m, n + m))
    hi = np.zeros((*batch, n + m, n + m))
    for out, a, b in ((lo, a_lo, b_lo), (hi, a_hi, b_hi)):
        out[..., :n, :n] = a
        out[..., :n, n] = b[..., 0]  # u = w_0 enters through B
        out[..., n:, n:] = W
    return lo, hi, np.concatenate([x0, w0])
