"""The Monte Carlo reference: point systems sampled from the box, solved with scipy.

This is what a designer would otherwise run. It proves nothing, but its hull
is an inner approximation of the true range, so it shows how tight an
envelope is, and every sample must lie inside a guaranteed envelope.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ivexpm import _core
from ivexpm._core import Interval
from ivexpm._fpenv import nearest_rounding
from ivexpm._validate import as_float_array, count, flag
from ivexpm.inputs import Input, augment, check_road
from ivexpm.models import MacPherson
from ivexpm.simulation import System, _family_and_input, check_times, system_matrices


@dataclass(frozen=True, eq=False)
class Samples:
    """Trajectories of point systems from the box.

    ``parameters`` maps each uncertain parameter (for a MacPherson model) to
    its sampled values, shape (S,); ``trajectories`` has shape (S, k, n).
    """

    times: NDArray[np.float64]
    trajectories: NDArray[np.float64]
    parameters: dict[str, NDArray[np.float64]]
    states: tuple[str, ...]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Samples):
            return NotImplemented
        return (
            self.states == other.states
            and self.parameters.keys() == other.parameters.keys()
            and all(np.array_equal(v, other.parameters[k]) for k, v in self.parameters.items())
            and np.array_equal(self.times, other.times)
            and np.array_equal(self.trajectories, other.trajectories, equal_nan=True)
        )

    __hash__ = None  # type: ignore[assignment]

    def hull(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The componentwise (min, max) over the samples, each of shape (k, n)."""
        return self.trajectories.min(axis=0), self.trajectories.max(axis=0)


# The largest ``n_random`` accepted. Time and memory grow with the samples S
# (the trajectories alone take 8 S k n bytes for k times and n states): the
# paper's box on the default 1001-point grid takes 0.9 / 4.1 / 28 s and
# 0.1 / 0.4 / 3.2 GB for 1 000 / 10 000 / 100 000 random points.
N_RANDOM_LIMIT = 100_000

# The most parameters of a family whose box's vertices are all sampled (2^12).
_FAMILY_VERTICES = 12


@nearest_rounding
def sample(
    system: System,
    times: ArrayLike | None = None,
    *,
    x0: ArrayLike | None = None,
    road: Input | None = None,
    n_random: int = 200,
    vertices: bool = True,
    seed: int = 0,
) -> Samples:
    """Trajectories of the box's vertices and ``n_random`` uniform random points.

    For a family A(p) (or a (family, B) pair) the parameters p are sampled in
    their box, with the box's vertices up to 2^12 of them (beyond, its centre),
    and each A(p) is the family's own float matrix. For an (A, B) pair every
    entry is sampled independently, and "vertices" are ``n_random`` random
    corners (there are too many to take them all).
    ``n_random`` is at most :data:`N_RANDOM_LIMIT` (100_000); beyond,
    ``ValueError``. Needs scipy.

    >>> from ivexpm.models import MacPherson
    >>> from ivexpm.inputs import SNAP
    >>> s = sample(MacPherson.paper_uncertain(), [0.0, 1.0], x0=SNAP, n_random=10)
    >>> s.trajectories.shape     # 2^5 vertices + 10 random points, 2 times, 4 states
    (42, 2, 4)
    """
    from scipy.linalg import expm as scipy_expm

    n_random = count(n_random, "n_random", N_RANDOM_LIMIT)
    vertices = flag(vertices, "vertices")
    road = check_road(road)
    t = check_times(times)
    rng = np.random.default_rng(seed)
    A_box, B_box, _, _, states = system_matrices(system)
    n = A_box.shape[0]
    x = np.zeros(n) if x0 is None else as_float_array(x0, "x0")
    if x.shape != (n,):
        raise ValueError(f"x0 must have shape ({n},), got {x.shape}")

    params: dict[str, NDArray[np.float64]] = {}
    family, _ = _family_and_input(system)
    if isinstance(system, MacPherson):
        box = system.uncertain
        if box:
            lows = np.array([lo for lo, _ in box.values()])
            highs = np.array([hi for _, hi in box.values()])
            inner = _uniform(lows, highs, rng.random((n_random, len(box))))
            corners = np.array(_corners(box, vertices)).reshape(-1, len(box))
            table = np.concatenate([corners, inner])
            params = {name: table[:, j] for j, name in enumerate(box)}
            A, B = system.point_matrices(params)
        else:  # a point model has one trajectory
            A, B = system.point_matrices()
            A, B = A[None], B[None]
    elif family is not None and family.float_points is not None and family.ends is not None:
        lows, centre, highs = family.ends
        d = lows.size
        inner = _uniform(lows, highs, rng.random((n_random, d)))
        many = not vertices or d > _FAMILY_VERTICES
        corners = centre[None] if many else np.array(list(itertools.product(*zip(lows, highs))))
        table = np.concatenate([corners.reshape(-1, d), inner])
        params = {f"p{j}": table[:, j] for j in range(d)}
        A = family.float_points(table)
        # B does not depend on p: its entries are drawn on their own.
        P = A.shape[0]
        b = _uniform(B_box.lo, B_box.hi, rng.random((P, *B_box.shape)))
        B = np.where(B_box.lo == B_box.hi, B_box.lo, b)
    else:
        A, B = _entry_samples(A_box.lo, A_box.hi, B_box.lo, B_box.hi, n_random, vertices, rng)

    M, _, xa = augment(A, A, B, B, x, road)
    return Samples(t, _trajectories(scipy_expm, M, xa, t)[..., :n], params, states)


def _corners(box: dict[str, tuple[float, float]], vertices: bool) -> list[tuple[float, ...]]:
    """The box's vertices, or only its centre."""
    if not vertices:
        return [tuple(Interval(lo, hi).mid for lo, hi in box.values())]
    return list(itertools.product(*box.values()))


def _entry_samples(
    a_lo: NDArray[np.float64],
    a_hi: NDArray[np.float64],
    b_lo: NDArray[np.float64],
    b_hi: NDArray[np.float64],
    count: int,
    corners: bool,
    rng: np.random.Generator,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    def draw(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
        inner = _uniform(lo, hi, rng.random((count, *lo.shape)))
        mid, _ = _core.midrad(lo.ravel(), hi.ravel())  # inside [lo, hi], no overflow
        parts = [mid.reshape(lo.shape)[None], inner]
        if corners:
            parts.append(np.where(rng.random((count, *lo.shape)) < 0.5, lo, hi))
        return np.concatenate(parts)

    return draw(a_lo, a_hi), draw(b_lo, b_hi)


def _uniform(
    lo: NDArray[np.float64], hi: NDArray[np.float64], u: NDArray[np.float64]
) -> NDArray[np.float64]:
    """lo + (hi - lo) u for u in [0, 1), kept inside [lo, hi]: where hi - lo
    overflows, the width is taken in two halves, and rounding never leaves
    the box (a sample outside it would not have to lie in the envelope)."""
    with np.errstate(over="ignore", invalid="ignore"):
        x = lo + (hi - lo) * u
        half = 0.5 * hi - 0.5 * lo  # finite: at most the largest float
        x = np.where(np.isfinite(x), x, (lo + half * u) + half * u)
    return np.clip(x, lo, hi)


def _trajectories(
    scipy_expm: object, M: NDArray[np.float64], x0: NDArray[np.float64], t: NDArray[np.float64]
) -> NDArray[np.float64]:
    """x(t_k) = exp(M t_k) x0 for each sampled M (S, m, m); shape (S, k, m)."""
    f = scipy_expm  # scipy.linalg.expm, batched over leading axes
    steps = np.diff(t)
    uniform = t.size > 1 and t[0] == 0.0 and np.allclose(steps, steps[0], rtol=1e-12, atol=0)
    if uniform:
        # One exponential per sample, then steps: x_{k+1} = exp(M h) x_k.
        E = f(M * steps[0])  # type: ignore[operator]
        out = np.empty((M.shape[0], t.size, M.shape[-1]))
        out[:, 0] = x0
        for k in range(1, t.size):
            out[:, k] = np.einsum("sij,sj->si", E, out[:, k - 1])
        return out
    E = f(M[:, None] * t[None, :, None, None])  # type: ignore[operator]
    return np.asarray(np.einsum("skij,j->ski", E, x0), dtype=np.float64)
