"""expm(method="tight") and the parts of ivexpm.tight: containment, and loose tightness."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest
from mpmath import mp, mpf

from ivexpm import IntervalMatrix, expm
from ivexpm.taylor_model import Response
from ivexpm.tight import modal_basis, sensitivities
from oracle import expm_mp

PAPER = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
GN = IntervalMatrix([[0, 1], [0, -3]], [[0, 1], [0, -2]])
OSCILLATOR = IntervalMatrix([[0, 1], [-4.1, -1.1]], [[0, 1], [-3.9, -0.9]])


def test_paper_and_goldsztejn_neumaier_examples_reach_the_hull() -> None:
    with mp.workdps(40):
        a = [mpf(-9), mpf(-7)]
        e2 = mp.exp(2)
        hull = [
            (PAPER, 0, 0, [mp.exp(x) for x in a]),
            (PAPER, 1, 0, [(e2 - mp.exp(x)) / (2 - x) for x in a]),
            (GN, 0, 1, [(mp.exp(b) - 1) / b for b in (mpf(-3), mpf(-2))]),
            (GN, 1, 1, [mp.exp(mpf(-3)), mp.exp(mpf(-2))]),
        ]
        for A, i, j, ends in hull:
            E = expm(A, method="tight")
            lo, hi = min(ends), max(ends)
            assert mpf(E.lo[i, j]) <= lo and hi <= mpf(E.hi[i, j])
            assert E.wid[i, j] <= 1.0001 * float(hi - lo)  # target 1.0001, Octave 1.009


@pytest.mark.parametrize("t", [1.0, 5.0, 20.0])
def test_damped_oscillator_contains_30_digit_samples(t: float) -> None:
    # Octave's interval expm misses a point of this box at t = 20 (PEERS.md).
    E = expm(OSCILLATOR, t, method="tight")
    rng = np.random.default_rng(3)
    corners = list(itertools.product((-4.1, -3.9), (-1.1, -0.9)))
    inner = [(rng.uniform(-4.1, -3.9), rng.uniform(-1.1, -0.9)) for _ in range(20)]
    points = corners + inner + [(-4.055, -0.9)]
    for a, b in points:
        exact = expm_mp([[0.0, 1.0], [a, b]], t, digits=30)
        for i, j in itertools.product(range(2), range(2)):
            assert mpf(E.lo[i, j]) <= exact[i][j] <= mpf(E.hi[i, j]), (a, b, i, j)
    # Loosely tight: the plain interval scheme is 3x to 34x wider here.
    spread = np.array(
        [[float(v) for row in expm_mp([[0.0, 1.0], [a, b]], t, 20) for v in row] for a, b in points]
    ).reshape(-1, 2, 2)
    hull = spread.max(axis=0) - spread.min(axis=0)
    assert np.all(E.wid <= 2.0 * hull)


def test_random_interval_matrices_are_enclosed() -> None:
    rng = np.random.default_rng(11)
    for n in (1, 2, 3, 4):
        mid = rng.uniform(-2, 2, (n, n))
        rad = 0.05 * np.abs(mid) * rng.random((n, n))
        A = IntervalMatrix.from_midrad(mid, rad)
        for t in (-0.7, 1.5):
            E = expm(A, t, method="tight")
            for _ in range(15):
                M = A.lo + (A.hi - A.lo) * rng.integers(0, 2, (n, n))  # vertices
                exact = expm_mp(M.tolist(), t, digits=30)
                for i, j in itertools.product(range(n), range(n)):
                    assert mpf(E.lo[i, j]) <= exact[i][j] <= mpf(E.hi[i, j])


@pytest.mark.parametrize("t", [1.0, -0.4])
def test_independent_entries_contain_the_linearisations_extreme_vertices(t: float) -> None:
    # All 36 entries of a stable 6 x 6 vary on their own (the centred form with
    # derivatives at the centre). The vertices that push each entry's
    # linearisation to its ends are the hardest points, and they lie far
    # outside what random vertices reach.
    from scipy.linalg import expm_frechet

    rng = np.random.default_rng(21)
    n = 6
    mid = rng.standard_normal((n, n)) / np.sqrt(n) - 1.5 * np.eye(n)
    rad = 0.05 * np.abs(mid)
    A = IntervalMatrix.from_midrad(mid, rad)
    E = expm(A, t, method="tight")
    S = expm(A, t)
    frechet = np.empty((n, n, n, n))  # [i, j] = d exp(M t) / d m_ij at the centre
    for i, j in itertools.product(range(n), range(n)):
        unit = np.zeros((n, n))
        unit[i, j] = t
        frechet[i, j] = expm_frechet(mid * t, unit, compute_expm=False)
    vertices = [
        mid + sign * np.sign(frechet[:, :, row, col]) * rad
        for row in range(n)
        for col in range(n)
        for sign in (-1.0, 1.0)
    ]
    vertices += [A.lo + (A.hi - A.lo) * rng.integers(0, 2, (n, n)) for _ in range(8)]
    values = []
    for M in vertices:
        M = np.clip(M, A.lo, A.hi)
        exact = expm_mp(M.tolist(), t, digits=30)
        values.append([[float(v) for v in row] for row in exact])
        for i, j in itertools.product(range(n), range(n)):
            assert mpf(E.lo[i, j]) <= exact[i][j] <= mpf(E.hi[i, j]), (i, j)
    spread = np.array(values)
    hull = spread.max(axis=0) - spread.min(axis=0)
    # E is intersected with S, so E <= S always holds; the centred form must narrow it.
    assert np.median(E.wid / S.wid) < 0.99  # measured 0.913 (t = 1) and 0.978 (t = -0.4)
    assert np.all(E.wid <= 1.4 * hull)  # measured 1.21 and 1.07; scaling and squaring 1.63, 1.23


def test_matrices_above_the_taylor_models_size_keep_the_sensitivities_bounds() -> None:
    # Past the core's TAYLOR_MAX_N states the Taylor models do not apply; tight
    # once failed there with the core's size error. Upper bidiagonal, -2 on the
    # diagonal, 1/2 above, the (0, 1) entry a in [0.45, 0.55]: exp(A) has the
    # closed form e^-2 c_ij 2^-(j-i-1) / (j-i)!, with c_ij = a in row 0 and 1/2
    # elsewhere, so each entry's exact range is between its values at a's ends.
    from ivexpm._core import TAYLOR_MAX_N

    n = TAYLOR_MAX_N + 1
    mid = -2.0 * np.eye(n) + 0.5 * np.eye(n, k=1)
    rad = np.zeros((n, n))
    rad[0, 1] = 0.05
    E = expm(IntervalMatrix.from_midrad(mid, rad), 1.0, method="tight")
    plain = expm(IntervalMatrix.from_midrad(mid, rad), 1.0)
    assert (plain.lo <= E.lo).all() and (E.hi <= plain.hi).all()
    with mp.workdps(40):
        for a in (mpf("0.45"), mpf("0.55")):
            for i, j in itertools.product(range(n), range(n)):
                if j < i:
                    exact = mpf(0)
                else:
                    c = a if i == 0 else mpf("0.5")
                    k = j - i
                    exact = mp.exp(-2) * (c * 2 if k else 1) * mpf("0.5") ** k / mp.factorial(k)
                assert mpf(E.lo[i, j]) <= exact <= mpf(E.hi[i, j]), (i, j)


def test_point_and_batched_inputs() -> None:
    E = expm(np.array([[0.0, 1.0], [-1.0, 0.0]]), math.pi / 2, method="tight")
    assert E.contains(np.array([[0.0, 1.0], [-1.0, 0.0]]))
    assert E.wid.max() < 1e-14
    batch = IntervalMatrix(np.stack([PAPER.lo, GN.lo]), np.stack([PAPER.hi, GN.hi]))
    E = expm(batch, [0.5, 1.0], method="tight")
    assert E.shape == (2, 2, 2, 2)
    assert E[1, 0].contains(expm(PAPER, 1.0, method="tight").mid)


def test_tight_rejects_overrides() -> None:
    with pytest.raises(ValueError, match="do not apply"):
        expm(PAPER, method="tight", order=10)
    with pytest.raises(ValueError, match="return_info"):
        expm(PAPER, method="tight", return_info=True)  # type: ignore[call-overload]


@pytest.mark.parametrize("tiny", [False, True])
def test_exact_residuals_match_rationals(tiny: bool) -> None:
    """I - W V summed exactly: each complex part is the nearest float to its
    rational value. With a tiny entry (below 2^-400) the integer path runs
    instead of the split one."""
    from ivexpm._residual import _splittable, complex_residual

    rng = np.random.default_rng(5)
    n = 4
    V = rng.normal(size=(n, n)) * np.logspace(-3, 3, n)  # badly scaled columns
    if tiny:
        V[1, 2] = 1e-130
    assert _splittable(np.linalg.inv(V), V) is not tiny
    Vc = V + 1j * rng.normal(size=(n, n))
    Wc = np.linalg.inv(Vc)
    C = complex_residual(Wc, Vc)
    for i, j in itertools.product(range(n), range(n)):
        re = Fraction(int(i == j)) - sum(
            Fraction(Wc[i, k].real) * Fraction(Vc[k, j].real)
            - Fraction(Wc[i, k].imag) * Fraction(Vc[k, j].imag)
            for k in range(n)
        )
        im = -sum(
            Fraction(Wc[i, k].real) * Fraction(Vc[k, j].imag)
            + Fraction(Wc[i, k].imag) * Fraction(Vc[k, j].real)
            for k in range(n)
        )
        assert C[i, j].real == float(re) and C[i, j].imag == float(im)


def test_modal_basis_keeps_defective_blocks_and_falls_back_on_bad_input() -> None:
    # A Jordan block is one triangular block of the basis (tests/test_blocks.py);
    # only a matrix with no verifiable basis falls back to the identity.
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    T, Ti = modal_basis(A)
    B = Ti @ IntervalMatrix(A) @ T
    assert B.lo[1, 0] <= 0.0 <= B.hi[1, 0] and B.hi[0, 1] > 0.0
    T, Ti = modal_basis(np.array([[np.nan, 0.0], [0.0, 1.0]]))
    np.testing.assert_array_equal(T.lo, np.eye(2))
    np.testing.assert_array_equal(Ti.hi, np.eye(2))


def test_affine_family_contains_samples_and_rejects_bad_boxes() -> None:
    from ivexpm.tight import affine_family, enclose

    A0 = np.array([[0.0, 1.0], [-4.0, -1.0]])
    terms = [np.array([[0.0, 0.0], [-1.0, 0.0]]), np.array([[0.0, 0.0], [0.0, -1.0]])]
    fam = affine_family(A0, terms, [-0.1, -0.1], [0.1, 0.1])
    times = np.array([0.5, 3.0])
    lo, hi = enclose(fam, times, np.eye(2))
    rng = np.random.default_rng(5)
    for _ in range(10):
        p = rng.uniform(-0.1, 0.1, 2)
        M = A0 + p[0] * terms[0] + p[1] * terms[1]
        for k, t in enumerate(times):
            exact = expm_mp(M.tolist(), float(t), digits=30)
            for i, j in itertools.product(range(2), range(2)):
                assert mpf(lo[k, i, j]) <= exact[i][j] <= mpf(hi[k, i, j])
    with pytest.raises(ValueError, match="lo <= hi"):
        affine_family(A0, terms, [0.1, 0.0], [-0.1, 0.0])
    with pytest.raises(ValueError, match="one entry per term"):
        affine_family(A0, terms, [0.0], [0.1])
    with pytest.raises(ValueError, match="shape of A0"):
        affine_family(A0, [np.eye(3)], [0.0], [0.1])


def test_sensitivities_contain_30_digit_derivatives_of_sampled_points() -> None:
    """exp(A t), its derivatives along D_j and its second derivatives (with the
    second derivatives S of A): every sampled point matrix's exact values, from
    the 2n x 2n and 3n x 3n block exponentials at 30 digits, lie inside."""
    rng = np.random.default_rng(7)
    n = 3
    mid = rng.uniform(-1.0, 1.0, (n, n)) - 1.5 * np.eye(n)
    A = IntervalMatrix.from_midrad(mid, 0.01 * np.abs(mid))
    D = [IntervalMatrix.from_midrad(rng.uniform(-0.5, 0.5, (n, n)), 1e-3) for _ in range(2)]
    S = [IntervalMatrix.from_midrad(rng.uniform(-0.2, 0.2, (n, n)), 1e-3) for _ in range(3)]
    times = np.array([0.3, 2.0, 6.0])
    E, F, H = sensitivities(A, D, times, S)
    assert H is not None and F.shape == (3, 2, n, n) and H.shape == (3, 3, n, n)

    def pick(M: IntervalMatrix, vertex: bool) -> np.ndarray:
        u = rng.integers(0, 2, M.shape) if vertex else rng.uniform(size=M.shape)
        return M.lo + u * (M.hi - M.lo)

    def corner(blocks: list[list[np.ndarray]], t: float, i: int, j: int) -> np.ndarray:
        big = np.block(blocks)
        X = expm_mp(big.tolist(), t, digits=30)
        return np.array([[float(X[i * n + r][j * n + c]) for c in range(n)] for r in range(n)])

    z = np.zeros((n, n))
    pairs = [(0, 0), (0, 1), (1, 1)]
    for sample in range(4):
        v = sample < 2  # two vertices, two interior points
        a, d, s = pick(A, v), [pick(m, v) for m in D], [pick(m, v) for m in S]
        for k, t in enumerate(times):
            assert IntervalMatrix(E.lo[k], E.hi[k]).contains(corner([[a]], t, 0, 0))
            for j in range(2):
                exact = corner([[a, d[j]], [z, a]], t, 0, 1)
                assert IntervalMatrix(F.lo[k, j], F.hi[k, j]).contains(exact)
            for p, (j, q) in enumerate(pairs):
                first = corner([[a, d[j], s[p]], [z, a, d[q]], [z, z, a]], t, 0, 2)
                other = corner([[a, d[q], z], [z, a, d[j]], [z, z, a]], t, 0, 2)
                assert IntervalMatrix(H.lo[k, p], H.hi[k, p]).contains(first + other)


def test_sensitivities_name_bad_entries() -> None:
    from ivexpm import _core

    ok = np.zeros(4)
    with pytest.raises(ValueError, match=r"D\[1\]"):
        _core.expm_sensitivities(
            ok,
            ok,
            np.array([0.0, 1.0, 0, 0]),
            np.array([0.0, 0.0, 0, 0]),
            ok[:0],
            ok[:0],
            2,
            np.array([1.0]),
        )
    with pytest.raises(ValueError, match="t"):
        _core.expm_sensitivities(ok, ok, ok[:0], ok[:0], ok[:0], ok[:0], 2, np.array([np.inf]))


def test_quadratic_min_bounds_the_exact_minimum() -> None:
    """min of a x + b x^2 over |x| <= r, against the exact rational minimum."""
    from ivexpm.taylor_model import quadratic_min

    rng = np.random.default_rng(11)
    a = rng.normal(size=2000) * 10.0 ** rng.integers(-6, 6, 2000)
    b = rng.normal(size=2000) * 10.0 ** rng.integers(-6, 6, 2000)
    a[:50], b[50:100] = 0.0, 0.0
    for r in (1e-3, 0.5, 3.0):
        got = quadratic_min(a, b, r)
        for ak, bk, gk in zip(a, b, got):
            A, B, R = Fraction(float(ak)), Fraction(float(bk)), Fraction(r)
            candidates = [A * R + B * R * R, -A * R + B * R * R]
            if B > 0 and abs(A) < 2 * B * R:
                candidates.append(-A * A / (4 * B))
            exact = min(candidates)
            # The float result is within a few roundings of the exact minimum
            # (the caller adds that margin), and never above it by more.
            scale = abs(A) * R + abs(B) * R * R
            assert abs(Fraction(float(gk)) - exact) <= Fraction(8 * 2**-53) * scale


def test_face_quadratic_contains_sampled_increments() -> None:
    """Every g . x + 1/2 x^T H x with g, H inside their enclosures and |x_j| <= r_j
    lies inside the bounds, including at the vertices of the box."""
    from ivexpm.tight import _face_quadratic, _pair_index

    rng = np.random.default_rng(3)
    d, k = 3, 40
    free = np.array([0, 2])
    r = np.array([0.3, 0.7, 1.5])
    pairs = d * (d + 1) // 2
    g_mid = rng.normal(size=(k, free.size, 1, 1))
    g_rad = 0.1 * np.abs(rng.normal(size=g_mid.shape))
    h_mid = rng.normal(size=(k, pairs, 1, 1))
    h_rad = 0.5 * np.abs(rng.normal(size=h_mid.shape))
    G = IntervalMatrix(g_mid - g_rad, g_mid + g_rad)
    lower, upper = _face_quadratic(G, (h_mid - h_rad, h_mid + h_rad), free, r, d)
    corners = list(itertools.product((-1.0, 1.0), repeat=free.size))
    for _ in range(300):
        x = np.zeros(d)
        if rng.random() < 0.3:
            x[free] = np.array(corners[rng.integers(len(corners))]) * r[free]
        else:
            x[free] = rng.uniform(-1, 1, free.size) * r[free]
        g = g_mid + g_rad * rng.uniform(-1, 1, g_mid.shape)
        h = h_mid + h_rad * rng.uniform(-1, 1, h_mid.shape)
        for row in range(k):
            # The increment in exact rational arithmetic, from the float samples.
            X = {j: Fraction(float(x[j])) for j in free}
            value = sum(Fraction(float(g[row, a, 0, 0])) * X[j] for a, j in enumerate(free))
            for j in free:
                for m in free:
                    hjm = Fraction(float(h[row, _pair_index(j, m, d), 0, 0]))
                    value += hjm * X[j] * X[m] / 2
            assert Fraction(float(lower[row, 0, 0])) <= value <= Fraction(float(upper[row, 0, 0]))
    # Never wider than the plain interval evaluation of the same form (up to its margin).
    g_mag = np.abs(g_mid) + g_rad
    h_mag = np.abs(h_mid) + h_rad
    naive = sum(2 * g_mag[:, a] * r[j] for a, j in enumerate(free))
    naive = naive + sum(h_mag[:, _pair_index(j, m, d)] * r[j] * r[m] for j in free for m in free)
    assert (upper - lower <= naive * (1 + 1e-12)).all()


def test_function_family_contains_30_digit_samples_and_names_bad_functions() -> None:
    """A nonlinear user family, A(k, m) = [[0, 1], [-k/m, -1/m]], over a box."""
    from ivexpm.tight import enclose, function_family

    def f(p: list) -> list:
        k, m = p
        return [[0.0, 1.0], [-k / m, -1.0 / m]]

    lo_p, hi_p = [3.8, 0.9], [4.2, 1.1]
    fam = function_family(f, lo_p, hi_p)
    times = np.array([0.5, 2.0, 6.0])
    lo, hi = enclose(fam, times, np.eye(2))
    rng = np.random.default_rng(8)
    corners = list(itertools.product(*zip(lo_p, hi_p)))
    for p in corners + [tuple(rng.uniform(lo_p, hi_p)) for _ in range(12)]:
        k, m = (mpf(float(v)) for v in p)
        with mp.workdps(40):
            M = [[mpf(0), mpf(1)], [-k / m, -1 / m]]
        for s, t in enumerate(times):
            exact = expm_mp(M, float(t), digits=30)
            for i, j in itertools.product(range(2), range(2)):
                assert mpf(lo[s, i, j]) <= exact[i][j] <= mpf(hi[s, i, j])
    # Loosely tight: no wider than the plain interval-matrix enclosure.
    plain = expm(fam.box, times)
    assert ((hi - lo) <= plain.wid * (1 + 1e-9)).all()
    with pytest.raises(ValueError, match="square"):
        function_family(lambda p: [[p[0], 1.0]], [0.0], [1.0])
    with pytest.raises(TypeError, match="nested sequence"):
        function_family(lambda p: p[0], [0.0], [1.0])
    with pytest.raises(ValueError, match="lo <= hi"):
        function_family(f, [4.2, 0.9], [3.8, 1.1])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_adaptive_pieces_contain_30_digit_states_of_random_affine_families(seed: int) -> None:
    """enclose with refined Taylor-model pieces (up to 16) on a random 3x3 affine
    family A0 + p_0 A_1 + p_1 A_2 contains exp(A(p) t) e_1 at the box's vertices and
    at random points (40-digit matrices, 30-digit exponentials)."""
    from ivexpm.tight import affine_family, enclose

    rng = np.random.default_rng(seed)
    n, d = 3, 2
    A0 = rng.normal(size=(n, n)) - 1.5 * np.eye(n)
    terms = [rng.normal(size=(n, n)) * 0.3 for _ in range(d)]
    hi = rng.uniform(0.05, 0.4, size=d)
    lo = -hi
    times = np.array([0.5, 1.0, 2.0, 3.0])
    low, high = enclose(affine_family(A0, terms, lo, hi), times, np.eye(n)[:, :1], taylor_pieces=16)
    points = list(itertools.product(*zip(lo, hi))) + [tuple(rng.uniform(lo, hi)) for _ in range(4)]
    for p in points:
        with mp.workdps(40):
            P = [mpf(float(v)) for v in p]
            T = [[[mpf(float(x)) for x in row] for row in Ak] for Ak in terms]
            M = [
                [mpf(float(A0[i, j])) + sum(P[k] * T[k][i][j] for k in range(d)) for j in range(n)]
                for i in range(n)
            ]
        for s, t in enumerate(times):
            E = expm_mp(M, float(t), digits=30)
            for i in range(n):
                assert mpf(float(low[s, i, 0])) <= E[i][0] <= mpf(float(high[s, i, 0])), (p, t, i)


def test_many_parameters_contain_the_linearisations_extreme_vertices() -> None:
    """A 5x5 affine family with 20 parameters at 2 % (past SECOND_ORDER_MAX, so
    first order but for the centred form): exp(A(p) t) R holds at the vertices
    that push each entry's linearisation to its ends (40-digit matrices,
    30-digit exponentials), within 1.5x of their hull at t = 0.5."""
    from scipy.linalg import expm_frechet

    from ivexpm.tight import affine_family, enclose

    rng = np.random.default_rng(8)
    n, d = 5, 20
    A0 = rng.standard_normal((n, n)) / np.sqrt(n) - np.eye(n)
    terms = []
    for _ in range(d):
        term = np.zeros((n, n))
        where = rng.choice(n * n, 3, replace=False)
        term.flat[where] = 0.02 * A0.flat[where] + 0.002
        terms.append(term)
    R = np.array([[1.0, 0.0], [0.0, -1.0], [0.5, 0.0], [0.0, 2.0], [0.0, 0.0]])
    times = np.array([0.5, 2.0])
    low, high = enclose(affine_family(A0, terms, -np.ones(d), np.ones(d)), times, R)
    for s, t in enumerate(times):
        slopes = np.stack([expm_frechet(A0 * t, T * t, compute_expm=False) @ R for T in terms])
        points = [
            sign * np.sign(slopes[:, i, j])
            for i in range(n)
            for j in range(2)
            for sign in (-1.0, 1.0)
        ]
        points += [rng.choice([-1.0, 1.0], d) for _ in range(3)]
        values = []
        for p in points:
            with mp.workdps(40):
                M = [
                    [
                        mpf(float(A0[i, j]))
                        + sum(mpf(p[k]) * mpf(float(terms[k][i, j])) for k in range(d))
                        for j in range(n)
                    ]
                    for i in range(n)
                ]
            E = expm_mp(M, float(t), digits=30)
            Y = [
                [sum(E[i][m] * mpf(float(R[m, j])) for m in range(n)) for j in range(2)]
                for i in range(n)
            ]
            values.append([[float(v) for v in row] for row in Y])
            for i, j in itertools.product(range(n), range(2)):
                assert mpf(float(low[s, i, j])) <= Y[i][j] <= mpf(float(high[s, i, j])), (t, i, j)
        if t == 0.5:
            spread = np.array(values)
            hull = spread.max(axis=0) - spread.min(axis=0)
            wide = hull > 1e-3 * np.abs(spread).max()
            assert np.all((high[s] - low[s])[wide] <= 1.5 * hull[wide])


def test_taylor_models_contain_30_digit_values_and_bound_their_faces() -> None:
    """exp(A(p) t) X0 - Q(p - c) lies within R for sampled p (the oracle at 30 digits),
    and the face bounds hold at the faces' points."""
    from ivexpm import taylor_model
    from ivexpm.tight import function_family

    def f(p: list) -> list:
        k, m = p
        return [[0.0, 1.0], [-k / m, -1.0 / m]]

    lo_p, hi_p = np.array([3.8, 0.9]), np.array([4.2, 1.1])
    fam = function_family(f, lo_p, hi_p)
    assert fam.center_derivatives is not None and fam.second is not None and fam.ends
    A_c = fam.at(np.zeros((1, 2)))[0]
    times = np.array([0.3, 0.6, 1.2, 3.0, 3.1])
    X0 = np.array([[1.0, 0.0], [-0.5, 1.0]])
    resp = taylor_model.response(
        (A_c.lo, A_c.hi),
        [(D.lo, D.hi) for D in fam.center_derivatives],
        {k: (v.lo, v.hi) for k, v in fam.second.items()},
        np.asarray(fam.radius),
        times,
        X0,
    )
    assert resp is not None
    c = fam.ends[1]
    pairs = [(0, 0), (0, 1), (1, 1)]
    rng = np.random.default_rng(21)
    points = list(itertools.product(*zip(lo_p, hi_p))) + [
        tuple(rng.uniform(lo_p, hi_p)) for _ in range(6)
    ]
    for p in points:
        with mp.workdps(40):
            k, m = (mpf(float(v)) for v in p)
            M = [[mpf(0), mpf(1)], [-k / m, -1 / m]]
            dlt = [mpf(float(p[j])) - mpf(float(c[j])) for j in range(2)]
        for s, t in enumerate(times):
            E = expm_mp(M, float(t), digits=30)
            for i, q in itertools.product(range(2), range(2)):
                exact = sum(E[i][j] * mpf(float(X0[j, q])) for j in range(2))
                model = mpf(float(resp.q0[s, i, q]))
                model += sum(mpf(float(resp.g[s, j, i, q])) * dlt[j] for j in range(2))
                model += sum(
                    mpf(float(resp.c[s, u, i, q])) * dlt[a] * dlt[b]
                    for u, (a, b) in enumerate(pairs)
                )
                assert abs(exact - model) <= mpf(float(resp.R[s, i, q]))
    # Faces: p_0 at its lower end and p_1 free; the bound holds along that face.
    r = np.asarray(fam.radius)
    tau = (np.full(2, 1e-12), np.full(2, 1e-12))
    pattern = np.zeros((len(times), 2, 2, 2))
    pattern[..., 0] = -1.0
    low = taylor_model.face_bounds(resp, pattern, r, tau, lower=True)
    high = taylor_model.face_bounds(resp, pattern, r, tau, lower=False)
    for m_val in np.linspace(lo_p[1], hi_p[1], 5):
        with mp.workdps(40):
            M = [
                [mpf(0), mpf(1)],
                [-mpf(float(lo_p[0])) / mpf(float(m_val)), -1 / mpf(float(m_val))],
            ]
        for s, t in enumerate(times):
            E = expm_mp(M, float(t), digits=30)
            for i, q in itertools.product(range(2), range(2)):
                exact = sum(E[i][j] * mpf(float(X0[j, q])) for j in range(2))
                assert mpf(float(low[s, i, q])) <= exact <= mpf(float(high[s, i, q]))


def _random_quadratics(
    rng: np.random.Generator, d: int, count: int
) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]], Response]:
    """``count`` random quadratics sum lin d + sum quad d d in d parameters, as a
    Taylor-model response of one time, one state and ``count`` columns (q0 = 0,
    g = lin, c = quad, R = 0): (lin, quad, pairs, response)."""
    pairs = [(j, k) for j in range(d) for k in range(j, d)]
    lin = rng.normal(size=(count, d))
    quad = rng.normal(size=(count, len(pairs))) * 3.0
    model = Response(
        np.zeros((1, 1, count)),
        lin.T.reshape(1, d, 1, count),
        quad.T.reshape(1, len(pairs), 1, count),
        np.zeros((1, 1, count)),
    )
    return lin, quad, pairs, model


def _exact_quadratic(
    lin: np.ndarray, quad: np.ndarray, pairs: list[tuple[int, int]], x: np.ndarray
) -> Fraction:
    """The quadratic's value at the float point x, in exact rationals.

    Every float is m 2^e with integer m, so each term is an integer times a power
    of two: the sum is one integer over the smallest power, with one rational
    made at the end (Fractions term by term spend their time on gcds)."""
    X = [_dyadic(v) for v in x]
    terms = [(m * X[j][0], e + X[j][1]) for j, (m, e) in enumerate(map(_dyadic, lin))]
    for p, (j, k) in enumerate(pairs):
        m, e = _dyadic(quad[p])
        terms.append((m * X[j][0] * X[k][0], e + X[j][1] + X[k][1]))
    low = min(e for _, e in terms)
    return Fraction(sum(m << (e - low) for m, e in terms)) * Fraction(2) ** low


def _dyadic(v: float) -> tuple[int, int]:
    """(m, e) with v = m 2^e exactly."""
    num, den = float(v).as_integer_ratio()
    return num, 1 - den.bit_length()


def test_free_quadratic_bound_is_below_the_exact_minimum() -> None:
    """The branch-and-bound bound of sum lin d + sum quad d d over |d| <= r, through
    face_bounds on the whole box (every parameter free), is at most the quadratic's
    value at every sampled point and vertex (exact rationals)."""
    from ivexpm.taylor_model import face_bounds

    rng = np.random.default_rng(13)
    r = np.array([0.3, 1.0, 2.5])
    d, count = r.size, 50
    lin, quad, pairs, model = _random_quadratics(rng, d, count)
    free = np.zeros((1, 1, count, d))
    no_slack = (np.zeros(d), np.zeros(d))

    def bound(splits: int, refine: int) -> np.ndarray:
        return face_bounds(model, free, r, no_slack, True, splits, refine)[0, 0]

    corners = list(itertools.product((-1.0, 1.0), repeat=d))
    for splits, refine in ((0, 0), (2, 0), (4, 0), (2, 8)):
        low = bound(splits, refine)
        for e in range(count):
            points = [np.array(c) * r for c in corners] + [rng.uniform(-r, r) for _ in range(200)]
            for x in points:
                value = _exact_quadratic(lin[e], quad[e], pairs, x)
                assert Fraction(float(low[e])) <= value
    # The upper bound is the lower one of the negated quadratic.
    high = face_bounds(model, free, r, no_slack, False, 2, 8)[0, 0]
    assert (high >= 0.0).all() and (high > low).all()
    # Splitting tightens: the bound with 4 splits is at least the unsplit one (up to
    # the halves' overlap of 2^-40, which only makes them wider).
    split, whole = bound(4, 0), bound(0, 0)
    assert (split >= whole - 1e-9 * np.abs(whole)).all()
    assert (split > whole + 1e-3).mean() > 0.5  # and usually by much
    # Branch and bound closes the gap to the smallest sampled value.
    refined = bound(2, 8)
    assert (refined >= split - 1e-9 * np.abs(split)).mean() > 0.9


def test_bounds_with_a_cutoff_stay_below_the_quadratic_and_reach_lies_above_its_minimum() -> None:
    """reached_bounds: each reach is at or above the branch and bound's own bound
    (it is a value the quadratic takes, up to the roundings), and with a cutoff
    the bound is either the one found without it or has passed the cutoff; it
    stays below the quadratic's value at every sampled point (exact rationals)."""
    from ivexpm.taylor_model import reached_bounds

    rng = np.random.default_rng(17)
    r = np.array([0.5, 1.0, 2.0])
    d, count = r.size, 40
    lin, quad, pairs, model = _random_quadratics(rng, d, count)
    free = np.zeros((1, 1, count, d))
    no_slack = (np.zeros(d), np.zeros(d))
    full, reach = reached_bounds(model, free, r, no_slack, True)
    assert (reach >= full).all()
    # Cutoffs on both sides of the bound.
    cutoff = full + rng.uniform(-2.0, 2.0, size=full.shape)
    cut, _ = reached_bounds(model, free, r, no_slack, True, cutoff)
    assert ((cut == full) | (cut >= cutoff - 1e-12)).all()
    assert (cut > full).any() and (cut == full).any()  # some stopped early, some not
    corners = [np.array(c) * r for c in itertools.product((-1.0, 1.0), repeat=d)]
    for e in range(count):
        for x in corners + [rng.uniform(-r, r) for _ in range(100)]:
            value = _exact_quadratic(lin[e], quad[e], pairs, x)
            assert Fraction(float(cut[0, 0, e])) <= value
    # Upper bounds: the mirror image.
    high, top = reached_bounds(model, free, r, no_slack, False, -cutoff)
    assert (top <= high).all()
