"""expm against exact hulls and 30-digit mpmath exponentials of sampled matrices."""

from __future__ import annotations

import ctypes
import ctypes.util
import itertools
import os
import sys

import numpy as np
import pytest
from mpmath import mp, mpf

from ivexpm import IntervalMatrix, expm
from oracle import expm_mp

METHODS = ("taylor", "horner", "scaling_squaring")
PAPER = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])


def paper_hull() -> list[list[tuple[mpf, mpf]]]:
    mp.dps = 40
    e2 = mp.exp(2)

    def f(a: int) -> mpf:
        return (e2 - mp.exp(a)) / (2 - a)

    return [[(mp.exp(-9), mp.exp(-7)), (mpf(0), mpf(0))], [(f(-9), f(-7)), (e2, e2)]]


def encloses(E: IntervalMatrix, index: tuple[int, ...], lo: mpf, hi: mpf) -> bool:
    return mpf(float(E.lo[index])) <= lo and hi <= mpf(float(E.hi[index]))


@pytest.mark.parametrize("method", METHODS)
def test_paper_example_contains_the_exact_hull(method: str) -> None:
    E = expm(PAPER, method=method)  # type: ignore[arg-type]
    for i, j in itertools.product(range(2), range(2)):
        lo, hi = paper_hull()[i][j]
        assert encloses(E, (i, j), lo, hi), (method, i, j)


def test_paper_example_tightness_and_ranking() -> None:
    hull = paper_hull()
    widths = {m: expm(PAPER, method=m).wid for m in METHODS}  # type: ignore[arg-type]
    for i, j in ((0, 0), (1, 0)):
        exact = float(hull[i][j][1] - hull[i][j][0])
        assert widths["scaling_squaring"][i, j] <= 1.02 * exact
        assert widths["taylor"][i, j] > widths["horner"][i, j] > widths["scaling_squaring"][i, j]
    E = expm(PAPER)
    # Tighter than the paper's Horner with reduction: [-0.000241, 0.000912], [0.656588, 0.821840].
    assert E.lo[0, 0] > -0.000241 and E.hi[0, 0] < 0.000912
    assert E.lo[1, 0] > 0.656588 and E.hi[1, 0] < 0.821840


def test_goldsztejn_neumaier_example() -> None:
    mp.dps = 40
    A = IntervalMatrix([[0, 1], [0, -3]], [[0, 1], [0, -2]])
    E = expm(A)
    g = [(mp.exp(-3) - 1) / -3, (mp.exp(-2) - 1) / -2]
    hull = {(0, 0): (1, 1), (0, 1): (g[0], g[1]), (1, 0): (0, 0), (1, 1): (mp.exp(-3), mp.exp(-2))}
    for idx, (lo, hi) in hull.items():
        assert encloses(E, idx, mpf(lo), mpf(hi))
        if hi != lo:
            assert E.wid[idx] <= 1.02 * float(hi - lo)


def sample_points(A: IntervalMatrix, count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Vertices (all of them if few, else random ones) and random interior points."""
    lo, hi = A.lo, A.hi
    free = np.argwhere(hi > lo)
    points = [lo.copy(), hi.copy()]
    n_vertices = count // 2
    if len(free) <= 5:
        combos = itertools.product((0, 1), repeat=len(free))
    else:
        combos = (tuple(rng.integers(0, 2, len(free))) for _ in range(n_vertices))
    for bits in itertools.islice(combos, n_vertices):
        v = lo.copy()
        for (i, j), b in zip(free, bits):
            v[i, j] = hi[i, j] if b else lo[i, j]
        points.append(v)
    while len(points) < count:
        points.append(lo + rng.random(lo.shape) * (hi - lo))
    return points


def random_case(n: int, rng: np.random.Generator) -> tuple[IntervalMatrix, float]:
    mid = rng.normal(size=(n, n))
    rel = rng.choice([0.0, 0.01, 0.1, 0.5])
    rad = rel * np.abs(mid) * rng.random((n, n))
    A = IntervalMatrix.from_midrad(mid, rad)
    target = rng.choice([0.5, 5.0, 30.0, 100.0])  # ||A t|| up to 100
    t = float(target / np.abs(A.hi).sum(axis=1).max()) * rng.choice([1.0, -1.0])
    return A, t


def assert_encloses_samples(
    A: IntervalMatrix,
    t: float,
    enclosures: dict[str, IntervalMatrix],
    points: list[np.ndarray],
    digits: int = 32,
) -> None:
    """Every enclosure holds exp(M t), to ``digits`` digits, of every point M."""
    n = A.shape[0]
    for M in points:
        exact = expm_mp(M.tolist(), t, digits)
        for method, E in enclosures.items():
            for i, j in itertools.product(range(n), range(n)):
                v = exact[i][j]
                ok = mpf(float(E.lo[i, j])) <= v <= mpf(float(E.hi[i, j]))
                assert ok, f"{method} misses exp(M t)[{i},{j}] = {v} (n={n}, t={t})"


@pytest.mark.parametrize("n", range(1, 9))
def test_containment_of_sampled_point_matrices(n: int) -> None:
    rng = np.random.default_rng(100 + n)
    cases = 2 if n > 4 else 3
    for _ in range(cases):
        A, t = random_case(n, rng)
        enclosures = {m: expm(A, t, method=m) for m in METHODS}  # type: ignore[arg-type]
        assert_encloses_samples(A, t, enclosures, sample_points(A, 100, rng))


@pytest.mark.parametrize("n", [11, 15, 17, 24])
def test_large_matrices_enclose_40_digit_exponentials(n: int) -> None:
    # 11 and 15 run in the lane kernels of 12 and 16, padded with zeros; from
    # n = 17 on, the products are midpoint-radius ones on float matrix
    # products (rust/midrad.rs). Two boxes: thin (a large model's relative
    # radius 1e-3) and wide (0.1), with ||A t|| up to about 30.
    rng = np.random.default_rng(200 + n)
    for rel, t in ((1e-3, 1.0), (0.1, 5.0)):
        mid = rng.normal(size=(n, n)) / np.sqrt(n) - 1.5 * np.eye(n)
        A = IntervalMatrix.from_midrad(mid, rel * np.abs(mid) * rng.random((n, n)))
        enclosures = {m: expm(A, t, method=m) for m in ("horner", "scaling_squaring")}
        assert_encloses_samples(A, t, enclosures, sample_points(A, 2, rng), digits=40)


def quarter_car() -> np.ndarray:
    """A point quarter-car model (||A|| ~ 10^4), standing in for the suspension's A."""
    ms, mu, ks, kt, cp = 500.0, 25.0, 20000.0, 200000.0, 2000.0
    return np.array(
        [
            [0, 1, 0, 0],
            [-ks / ms, -cp / ms, ks / ms, cp / ms],
            [0, 0, 0, 1],
            [ks / mu, cp / mu, -(ks + kt) / mu, -cp / mu],
        ]
    )


@pytest.mark.parametrize("t", [0.1, 1.0, 10.0])
def test_point_matrix_is_enclosed_tightly(t: float) -> None:
    A = quarter_car()
    E = expm(A, t)
    exact = expm_mp(A.tolist(), t, digits=30)
    scale = max(abs(float(v)) for row in exact for v in row)
    for i, j in itertools.product(range(4), range(4)):
        v = exact[i][j]
        assert mpf(float(E.lo[i, j])) <= v <= mpf(float(E.hi[i, j]))
    # Relative width, normwise: every entry's width against the largest entry.
    assert E.wid.max() / scale <= 1e-10


def test_overflow_gives_infinity_and_no_nan() -> None:
    A = IntervalMatrix([[700.0]], [[710.0]])
    for method in METHODS:
        E, info = expm(A, 2.0, method=method, return_info=True)  # type: ignore[call-overload]
        assert E.hi[0, 0] == np.inf
        assert not np.isnan(E.lo).any() and not bool(info.bounded)
    # Scaling and squaring keeps the finite lower bound e^1400 > 1e300 (rounded down to MAX).
    assert expm(A, 2.0).lo[0, 0] > 1e300


def test_times_and_batches_stack_like_numpy() -> None:
    batch = IntervalMatrix(np.stack([PAPER.lo, np.eye(2)]), np.stack([PAPER.hi, np.eye(2)]))
    times = np.array([0.0, 0.5, 1.0])
    E, info = expm(batch, times, return_info=True)
    assert E.shape == (3, 2, 2, 2) and info.order.shape == (3, 2)
    single = expm(PAPER, 0.5)
    np.testing.assert_array_equal(E.lo[1, 0], single.lo)
    np.testing.assert_array_equal(E.lo[0, 1], np.eye(2))
    assert expm(PAPER, 1.0).shape == (2, 2)
    assert expm(PAPER, [1.0]).shape == (1, 2, 2)


def test_large_batch_runs_in_parallel_and_matches() -> None:
    rng = np.random.default_rng(7)
    mids = rng.normal(size=(300, 4, 4))
    A = IntervalMatrix.from_midrad(mids, 0.01)
    E = expm(A, 1.0)
    for k in (0, 150, 299):
        np.testing.assert_array_equal(E.lo[k], expm(A[k], 1.0).lo)


def test_nominal_macpherson_at_ten_seconds_to_full_precision() -> None:
    """The paper's nominal A at t = 10 s (||A t|| ~ 3e5): relative width <= 1e-12
    for the matrix and the transient's response, containing mpmath's exponential
    of the exact float matrix (40 digits)."""
    from ivexpm import MacPherson
    from ivexpm.inputs import SNAP

    A = np.asarray(MacPherson.paper().state_space().A.mid, dtype=float)
    t = 10.0
    E = expm(IntervalMatrix(A), t)
    lo, hi = np.asarray(E.lo), np.asarray(E.hi)
    mp.dps = 40
    exact = mp.expm(mp.matrix(A.tolist()) * t)
    for i, j in itertools.product(range(4), range(4)):
        assert mpf(float(lo[i, j])) <= exact[i, j] <= mpf(float(hi[i, j])), (i, j)
    width, mid = hi - lo, 0.5 * (lo + hi)
    assert width.max() / np.abs(mid).max() <= 1e-12
    x0 = np.asarray(SNAP, dtype=float)
    response = np.abs(width) @ np.abs(x0) / np.abs(mid @ x0)
    assert response.max() <= 1e-12, response


# -- the single-call path (one matrix at one float time, `_core.expm_one`) -----------
def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("n", [1, 2, 4, 9, 16, 20])
def test_single_call_gives_the_general_paths_bits(method: str, n: int) -> None:
    # n = 16 and 20 reach the work at which the call runs on the pool and can be
    # interrupted; the others run on the calling thread, holding the GIL.
    rng = np.random.default_rng(n)
    mid = rng.normal(size=(n, n))
    A = IntervalMatrix.from_midrad(mid, 1e-3 * np.abs(mid))
    if n == 9:
        A = IntervalMatrix(np.where(np.eye(n) > 0, -np.inf, A.lo), A.hi)  # unbounded entries
    for t in (1.0, -0.3, 0.0, 7.5):
        one = expm(A, t, method=method)  # type: ignore[arg-type]
        general = expm(A, np.array([t]), method=method)[0]  # type: ignore[arg-type]
        assert np.array_equal(_bits(one.lo), _bits(general.lo)), (n, t)
        assert np.array_equal(_bits(one.hi), _bits(general.hi)), (n, t)
        assert not one.lo.flags.writeable and not one.hi.flags.writeable


def test_single_call_hands_other_inputs_to_the_general_path() -> None:
    from ivexpm import _core

    A = IntervalMatrix(np.eye(3))
    # What the single-call path does not take, it declines, and expm reports.
    assert _core.expm_one(A.lo, A.hi, float("nan"), "horner") is None
    assert _core.expm_one(A.lo[:2], A.hi[:2], 1.0, "horner") is None  # not square
    assert _core.expm_one(A.lo.T[::-1], A.hi.T[::-1], 1.0, "horner") is None  # strided
    assert _core.expm_one([[1.0]], [[1.0]], 1.0, "horner") is None  # not an array
    assert _core.expm_one(np.ones((1, 1), np.float32), A.hi, 1.0, "horner") is None
    with pytest.raises(ValueError, match="not finite"):
        expm(A, float("inf"))
    with pytest.raises(ValueError, match="square"):
        expm(IntervalMatrix(np.ones((2, 3))), 1.0)
    with pytest.raises(ValueError, match="A\\[1\\]"):
        _core.expm_one(np.array([[0.0, 2.0], [0.0, 0.0]]), np.ones((2, 2)), 1.0, "horner")
    # A Fortran-ordered matrix takes the general path, with the same bits.
    F = IntervalMatrix._trusted(np.asfortranarray(PAPER.lo), np.asfortranarray(PAPER.hi))
    assert _core.expm_one(F.lo, F.hi, 1.0, "horner") is None
    assert expm(F, 1.0) == expm(PAPER, 1.0)


@pytest.mark.skipif(
    ctypes.util.find_library("m") is None
    or not sys.platform.startswith("linux")
    or os.uname().machine != "x86_64",
    reason="the mode constants here are x86-64 glibc's",
)
@pytest.mark.parametrize("mode", [0x400, 0x800, 0xC00])
def test_single_call_rounds_to_nearest_under_any_mode(mode: int) -> None:
    # The single-call path keeps the GIL and skips the Python wrapper: the
    # core's own guard must set round-to-nearest, and give the mode back.
    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    rng = np.random.default_rng(4)
    mid = rng.normal(size=(4, 4))
    A = IntervalMatrix.from_midrad(mid, 1e-3 * np.abs(mid))
    nearest = [expm(A, 1.0, method=m) for m in METHODS]  # type: ignore[arg-type]
    libm.fesetround(mode)
    try:
        directed = [expm(A, 1.0, method=m) for m in METHODS]  # type: ignore[arg-type]
        assert libm.fegetround() == mode
    finally:
        libm.fesetround(0)
    for a, b in zip(nearest, directed):
        assert np.array_equal(_bits(a.lo), _bits(b.lo)) and np.array_equal(_bits(a.hi), _bits(b.hi))
