"""The block basis (ivexpm.blocks): repeated and defective eigenvalues.

A Step road with an output gives the augmented matrix a Jordan block of zeros
(the step's constant state feeds the output's integrator), whose eigenvectors
are parallel: the eigenvector basis fell back to the identity, and the whole
envelope exploded (issue 21, item 4). These tests pin the reproducers and
check the basis itself against exact rational arithmetic.
"""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mpmath import matrix, mp, mpf
from scipy.linalg import expm as scipy_expm

from ivexpm import MacPherson, simulate
from ivexpm.blocks import block_basis
from ivexpm.inputs import Step
from ivexpm.matrix import IntervalMatrix
from ivexpm.tight import enclose, function_family, modal_basis
from model_oracle import geometry_mp, matrices_mp
from oracle import exact_inverse, expm_mp


def _check_basis(a: np.ndarray) -> None:
    """Ti holds the exact T^-1, and Ti a T the exact T^-1 a T, entry by entry."""
    basis = block_basis(a)
    assert basis is not None
    n = a.shape[0]
    inv = exact_inverse(basis.T)
    T = [[Fraction(float(v)) for v in row] for row in basis.T]
    A = [[Fraction(float(v)) for v in row] for row in a]
    AT = [[sum(A[i][k] * T[k][j] for k in range(n)) for j in range(n)] for i in range(n)]
    B = [[sum(inv[i][k] * AT[k][j] for k in range(n)) for j in range(n)] for i in range(n)]
    Bi = basis.Ti @ IntervalMatrix(a) @ IntervalMatrix(basis.T)
    for i, j in itertools.product(range(n), range(n)):
        assert Fraction(basis.Ti.lo[i, j]) <= inv[i][j] <= Fraction(basis.Ti.hi[i, j])
        assert Fraction(Bi.lo[i, j]) <= B[i][j] <= Fraction(Bi.hi[i, j])
    assert sum(basis.clusters) == n
    # No coupling between clusters, up to rounding.
    scale = float(np.abs(a).max()) or 1.0
    ends = np.cumsum((0, *basis.clusters))
    for c, (s, e) in enumerate(zip(ends[:-1], ends[1:])):
        outside = np.r_[0:s, e:n]
        coupling = np.abs(np.array([[float(B[i][j]) for j in range(s, e)] for i in outside]))
        assert coupling.size == 0 or coupling.max() <= 1e-9 * scale * basis.condition, c


def test_a_jordan_block_gets_a_basis_not_the_identity() -> None:
    # The old eigenvector basis fell back to the identity here.
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 2.0, 0.0],
            [0.0, 0.0, -0.5, 3.0],
            [0.0, 0.0, -3.0, -0.5],
        ]
    )
    T, Ti = modal_basis(a)
    assert not np.array_equal(T.lo, np.eye(4))
    basis = block_basis(a)
    assert basis is not None and sorted(basis.clusters) == [2, 2] and len(basis.pairs) == 1
    _check_basis(a)


def test_repeated_semisimple_and_triple_defective_eigenvalues() -> None:
    semisimple = np.array([[-2.0, 0.0, 1.0], [0.0, -2.0, 1.0], [0.0, 0.0, -1.0]])
    jordan3 = np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 1.0, 5.0]])
    jordan3 = np.vstack([jordan3, [0.0, 0.0, 0.0, -4.0]])
    for a in (semisimple, jordan3):
        _check_basis(a)
    basis = block_basis(jordan3)
    assert basis is not None and sorted(basis.clusters) == [1, 3]


@st.composite
def _clustered(draw: st.DrawFn) -> np.ndarray:
    """V J V^-1 in floats: J with clusters of equal or nearly equal eigenvalues,
    some coupled (Jordan-like), some complex pairs; V random and well conditioned."""
    n = draw(st.integers(2, 5))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    J = np.zeros((n, n))
    k = 0
    while k < n:
        kind = rng.integers(3)
        centre = float(rng.normal())
        if kind == 0 or k == n - 1:  # a real cluster of size 1 to 3, perhaps defective
            size = min(int(rng.integers(1, 4)), n - k)
            for i in range(size):
                J[k + i, k + i] = centre + draw(st.sampled_from([0.0, 1e-12, 1e-9])) * i
                if i:
                    J[k + i - 1, k + i] = draw(st.sampled_from([0.0, 1.0]))
            k += size
        else:  # a complex pair
            w = float(rng.uniform(0.5, 3.0))
            J[k : k + 2, k : k + 2] = [[centre, w], [-w, centre]]
            k += 2
    V = np.eye(n) + 0.3 * rng.normal(size=(n, n))
    return np.asarray(V @ J @ np.linalg.inv(V), dtype=np.float64)


@settings(max_examples=40, deadline=None)
@given(_clustered())
def test_block_basis_encloses_the_exact_similarity(a: np.ndarray) -> None:
    _check_basis(a)


def test_block_basis_refuses_bad_input() -> None:
    assert block_basis(np.array([[np.nan]])) is None
    assert block_basis(np.zeros((2, 3))) is None


def test_defective_family_encloses_and_is_tight() -> None:
    # x''' = y, y'' = -k y - c y': a double integrator (a Jordan block of zeros)
    # driven by an uncertain oscillator.
    def f(p: list) -> list:
        return [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, -p[0], -p[1]],
        ]

    fam = function_family(f, [3.9, 0.9], [4.1, 1.1])
    times = np.array([1.0, 5.0])
    x0 = np.array([[0.0], [0.0], [1.0], [0.0]])
    lo, hi = enclose(fam, times, x0)
    samples = []
    for k, c in itertools.product(np.linspace(3.9, 4.1, 5), np.linspace(0.9, 1.1, 5)):
        A = np.array(f([k, c]))
        samples.append([scipy_expm(A * t) @ x0[:, 0] for t in times])
    S = np.array(samples)  # (points, times, states)
    for k, c in itertools.product((3.9, 4.1), (0.9, 1.1)):
        for i, t in enumerate(times):
            exact = expm_mp(f([k, c]), float(t), digits=30)
            for s in range(4):
                assert mpf(lo[i, s, 0]) <= exact[s][2] <= mpf(hi[i, s, 0])
    hull = S.max(axis=0) - S.min(axis=0)
    ratio = (hi[..., 0] - lo[..., 0]) / hull
    # The identity basis gave 1.9 at t = 5.
    assert ratio.max() < 1.1, ratio


# The suspension with a Step road, with and without an output that is not a state.
TIMES = np.linspace(0.0, 5.0, 21)


@pytest.fixture(scope="module")
def step_envelopes() -> tuple:
    model = MacPherson.paper_uncertain()
    road = Step(0.05)
    with_output = simulate(model, TIMES, road=road, outputs=["susp_travel"], max_pieces=1)
    states_only = simulate(model, TIMES, road=road, max_pieces=1)
    return model, with_output, states_only


def test_a_step_plus_an_output_keeps_the_plant_envelope(step_envelopes: tuple) -> None:
    _, with_output, states_only = step_envelopes
    worst = 0.0
    for name in states_only.states:
        a_lo, a_hi = with_output.state(name)
        b_lo, b_hi = states_only.state(name)
        wide = b_hi - b_lo > 0
        worst = max(worst, float(((a_hi - a_lo)[wide] / (b_hi - b_lo)[wide]).max()))
    # The identity basis gave 8.7e6.
    assert worst <= 1.01, worst


def test_a_step_output_is_as_tight_as_its_state_and_encloses_the_truth(
    step_envelopes: tuple,
) -> None:
    model, with_output, states_only = step_envelopes
    g = geometry_mp(model)
    P = float(g.P)
    # susp_travel = P theta exactly: P times the states-only theta envelope is an
    # independent outer bound of it.
    th_lo, th_hi = states_only.state("theta")
    y_lo, y_hi = with_output.state("susp_travel")
    assert ((y_hi - y_lo) <= abs(P) * (th_hi - th_lo) * 1.01 + 1e-13).all()
    # Contains the exact responses at the box's vertices (40 digits).
    box = model.uncertain
    nominal = {k: float(v) for k, v in model.nominal.parameters.items()}
    for corner in list(itertools.product(*box.values()))[::3]:
        values = {**nominal, **dict(zip(box, corner))}
        with mp.workdps(40):
            A, B2 = matrices_mp(model, values)
            M = matrix(5, 5)
            for i in range(4):
                for j in range(4):
                    M[i, j] = A[i][j]
                M[i, 4] = B2[i]
            x = matrix([0, 0, 0, 0, mpf(0.05)])
            for k, t in enumerate(TIMES):
                X = mp.expm(M * mpf(float(t))) * x
                for i, name in enumerate(states_only.states):
                    lo, hi = with_output.state(name)
                    assert mpf(lo[k]) <= X[i] <= mpf(hi[k]), (name, k)
                lo, hi = with_output.state("susp_travel")
                assert mpf(lo[k]) <= g.P * X[2] <= mpf(hi[k]), k


def test_an_oscillator_with_a_step_and_a_cd_output() -> None:
    # x'' = -k x - c x' + u, u a unit step, y = x - u: the output's integrator
    # and the step's constant state make a Jordan block of zeros.
    fam = function_family(lambda p: [[0.0, 1.0], [-p[0], -p[1]]], [3.8, 0.8], [4.2, 1.2])
    t = np.linspace(0.0, 5.0, 26)
    system = (fam, [0.0, 1.0])
    with_output = simulate(system, t, road=Step(1.0), outputs=([[1.0, 0.0]], [-1.0]), max_pieces=1)
    states_only = simulate(system, t, road=Step(1.0), max_pieces=1)
    for k, c in itertools.product((3.8, 4.2), (0.8, 1.2)):
        M = [[0.0, 1.0, 0.0], [-k, -c, 1.0], [0.0, 0.0, 0.0]]
        for j, s in enumerate(t):
            X = expm_mp(M, float(s), digits=30)
            x = [X[i][2] for i in range(3)]  # from (0, 0, 1)
            for i, name in enumerate(("x0", "x1")):
                lo, hi = with_output.state(name)
                assert mpf(lo[j]) <= x[i] <= mpf(hi[j]), (name, j)
            lo, hi = with_output.state("y0")
            assert mpf(lo[j]) <= x[0] - 1 <= mpf(hi[j]), j
    for name in ("x0", "x1"):
        lo, hi = with_output.state(name)
        b_lo, b_hi = states_only.state(name)
        wide = b_hi - b_lo > 0
        # The identity basis gave 3.6.
        assert ((hi - lo)[wide] / (b_hi - b_lo)[wide]).max() <= 1.01
    # y = x0 - 1: the states-only envelope of x0 bounds its width independently.
    lo, hi = with_output.state("y0")
    x_lo, x_hi = states_only.state("x0")
    assert ((hi - lo) <= (x_hi - x_lo) * 1.01 + 1e-13).all()
