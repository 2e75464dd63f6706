"""The modal engine against 50-digit mpmath: its eigenvalue and coefficient
models over pieces of a box hold the exact eigenvalues and coefficients of
sampled point matrices, and its envelope holds their exact solutions."""

from __future__ import annotations

import itertools
from typing import Any

import mpmath
import numpy as np
import pytest

import ivexpm
from ivexpm import _core
from ivexpm.models import _A_LAYOUT, PHYSICAL, _entries
from ivexpm.sampling import sample
from ivexpm.simulation import _model_family
from ivexpm.tight import ParametricMatrix, function_family

mpmath.mp.dps = 50


def models(fam: ParametricMatrix, x0: Any = None) -> Any:
    assert fam.tape is not None and fam.ends is not None
    lo, _, hi = fam.ends
    n = int(round(np.sqrt(fam.tape.outputs)))
    start = np.eye(n)[0] if x0 is None else np.asarray(x0, dtype=np.float64)
    return _core.mode_models(fam.tape, n, lo, hi, start, start)


def model_value(c: Any, g: Any, dp: list[Any]) -> tuple[tuple[Any, Any], tuple[Any, Any]]:
    """The (re, im) bounds of centre + sum_k grad_k dp_k, from (4,) and (d, 4) bounds."""
    re = interval_sum(mpmath.mpf(c[0]), mpmath.mpf(c[1]), g[:, 0], g[:, 1], dp)
    im = interval_sum(mpmath.mpf(c[2]), mpmath.mpf(c[3]), g[:, 2], g[:, 3], dp)
    return re, im


def holds(bounds: tuple[tuple[Any, Any], tuple[Any, Any]], z: Any) -> bool:
    (a, b), (c, d) = bounds
    # mpmath leaves imaginary noise (~1e-45) on real eigenvalues and their
    # coefficients, which are real.
    im = mpmath.im(z) if abs(mpmath.im(z)) > mpmath.mpf("1e-30") * (1 + abs(z)) else 0
    return bool(a <= mpmath.re(z) <= b and c <= im <= d)


def interval_sum(lo: Any, hi: Any, glo: Any, ghi: Any, dp: list[Any]) -> tuple[Any, Any]:
    for a, b, x in zip(glo, ghi, dp):
        products = (mpmath.mpf(a) * x, mpmath.mpf(b) * x)
        lo, hi = lo + min(products), hi + max(products)
    return lo, hi


def check(fam: ParametricMatrix, matrix: Any, lo: Any, hi: Any, random: int, x0: Any = None) -> int:
    """Exact eigenvalues and coefficients at the box's vertices and random points
    lie in the models: each eigenvalue in its mode's model (one mode per
    eigenvalue), and each coefficient c_ij = v_j(i) (u_j . x0) / (u_j . v_j)
    in that mode's coefficient model."""
    found = models(fam, x0)
    assert found is not None
    lam_c, lam_g, coef_c, coef_g = found
    n = lam_c.shape[0]
    start = (
        [mpmath.mpf(1 if i == 0 else 0) for i in range(n)]
        if x0 is None
        else [mpmath.mpf(float(v)) for v in x0]
    )
    assert fam.ends is not None
    centre = fam.ends[1]
    rng = np.random.default_rng(11)
    corners = [np.array(c) for c in itertools.product(*zip(lo, hi))]
    points = corners + [rng.uniform(lo, hi) for _ in range(random)]
    checked = 0
    for p in points:
        dp = [mpmath.mpf(float(a)) - mpmath.mpf(float(c)) for a, c in zip(p, centre)]
        E, EL, ER = mpmath.eig(
            mpmath.matrix(matrix([mpmath.mpf(float(v)) for v in p])), left=True, right=True
        )
        for e in range(n):
            lam = E[e]
            modes = [j for j in range(n) if holds(model_value(lam_c[j], lam_g[j], dp), lam)]
            assert len(modes) == 1, (p, lam, modes)
            (j,) = modes
            ux = mpmath.fsum(EL[e, m] * start[m] for m in range(n))
            uv = mpmath.fsum(EL[e, m] * ER[m, e] for m in range(n))
            for i in range(n):
                c = ER[i, e] * ux / uv
                assert holds(model_value(coef_c[j, i], coef_g[j, i], dp), c), (p, j, i, c)
            checked += 1
    return checked


def oscillators(p: Any) -> list[list[Any]]:
    # Two masses on springs k1, k2 with dampers c1, c2 (d = 4, n = 4).
    k1, k2, c1, c2 = p
    return [
        [0.0, 1.0, 0.0, 0.0],
        [-(k1 + k2), -(c1 + c2), k2, c2],
        [0.0, 0.0, 0.0, 1.0],
        [k2 / 2.0, c2 / 2.0, -k2 / 2.0, -c2 / 2.0],
    ]


@pytest.mark.parametrize("rel", [0.02, 0.1])
def test_eigenvalue_models_of_a_two_mass_chain_hold_the_exact_eigenvalues(rel: float) -> None:
    nominal = np.array([40.0, 15.0, 0.6, 0.3])
    lo, hi = nominal * (1 - rel), nominal * (1 + rel)
    fam = function_family(oscillators, lo, hi)
    assert check(fam, oscillators, lo, hi, random=12, x0=[0.1, 0.0, -0.05, 0.2]) == 4 * (16 + 12)


def suspension(rel: float) -> tuple[ParametricMatrix, Any, list[float], list[float]]:
    """The suspension with all five physical parameters +-rel: its family, an
    exact (mpmath) matrix of the parameters, and the box."""
    base = ivexpm.MacPherson.paper()
    names = ("ks", "kt", "ms", "mu", "cp")
    model = base.replace(
        **{n: ((1 - rel) * base.parameters[n], (1 + rel) * base.parameters[n]) for n in names}
    )
    fam = _model_family(model, None)
    geometry = model._geometry
    # The geometry's constants at their midpoints, inside the model's enclosures.
    g = type(geometry)(*(mpmath.mpf(getattr(geometry, x).mid) for x in "LcSPG"))

    def matrix(p: list[Any]) -> Any:
        values = {n: mpmath.mpf(float(model.nominal.parameters[n])) for n in PHYSICAL}
        values.update(zip(model.uncertain, p))
        e = _entries(values, g)
        A = [[mpmath.mpf(0)] * 4 for _ in range(4)]
        A[0][1] = A[2][3] = mpmath.mpf(1)
        for (i, j), key in _A_LAYOUT.items():
            A[i][j] = e[key]
        return A

    lo = [model.uncertain[n][0] for n in model.uncertain]
    hi = [model.uncertain[n][1] for n in model.uncertain]
    return fam, matrix, lo, hi


@pytest.mark.parametrize("rel", [0.01, 0.05, 0.1])
def test_eigenvalue_models_of_the_suspension_hold_the_exact_eigenvalues(rel: float) -> None:
    # At +-10 % one piece verifies: the Krawczyk step's preconditioner moves
    # with the parameters (first order), so I - R S is of second order.
    fam, matrix, lo, hi = suspension(rel)
    assert check(fam, matrix, lo, hi, random=8, x0=[0.0, 0.0, 0.1, 0.0]) == 4 * (32 + 8)


def test_the_suspension_at_twenty_percent_has_a_bounded_modal_envelope_that_holds() -> None:
    # +-20 % in all five: no single piece verifies; the rescue halves along
    # the parameter that moves the eigenvalues most until every piece does.
    fam, matrix, _, _ = suspension(0.2)
    times = np.array([0.02, 0.4, 3.0])
    checked, lo, hi = envelope_holds(fam, matrix, [0.0, 0.0, 0.1, 0.0], times, 2, 4)
    assert checked == (32 + 4) * 3 * 4
    assert np.isfinite(lo).all() and np.isfinite(hi).all()


def test_meeting_eigenvalues_give_no_model() -> None:
    # A critically damped oscillator: the pair meets on the real axis in the box.
    fam = function_family(lambda p: [[0.0, 1.0], [-p[0], -2.0]], [0.9], [1.1])
    assert models(fam) is None


def exact_solution(matrix: Any, p: Any, x0: Any, t: float) -> list[Any]:
    A = mpmath.matrix(matrix([mpmath.mpf(float(v)) for v in p]))
    x = mpmath.expm(A * mpmath.mpf(t)) * mpmath.matrix([mpmath.mpf(float(v)) for v in x0])
    return [x[i] for i in range(len(x0))]


def envelope_holds(
    fam: ParametricMatrix,
    matrix: Any,
    x0: Any,
    times: Any,
    levels: int,
    random: int,
    splits: int = 0,
) -> tuple[int, Any, Any]:
    assert fam.tape is not None and fam.ends is not None
    lo, _, hi = fam.ends
    n = len(x0)
    start = np.asarray(x0, dtype=np.float64)
    elo, ehi = _core.modal_envelope(fam.tape, n, lo, hi, start, start, times, levels, splits)
    rng = np.random.default_rng(5)
    corners = [np.array(c) for c in itertools.product(*zip(lo, hi))]
    checked = 0
    for p in corners + [rng.uniform(lo, hi) for _ in range(random)]:
        for k, t in enumerate(times):
            x = exact_solution(matrix, p, x0, float(t))
            for i in range(n):
                assert elo[k, i] <= x[i] <= ehi[k, i], (p, t, i, x[i], elo[k, i], ehi[k, i])
                checked += 1
    return checked, elo, ehi


@pytest.mark.parametrize("rel, levels", [(0.02, 0), (0.1, 2)])
def test_the_modal_envelope_of_a_two_mass_chain_holds_exact_solutions(
    rel: float, levels: int
) -> None:
    nominal = np.array([40.0, 15.0, 0.6, 0.3])
    fam = function_family(oscillators, nominal * (1 - rel), nominal * (1 + rel))
    times = np.array([0.0, 0.05, 0.7, 3.0, 12.0])
    checked, lo, hi = envelope_holds(fam, oscillators, [0.1, 0.0, -0.05, 0.2], times, levels, 6)
    assert checked == (16 + 6) * 5 * 4
    assert np.isfinite(lo).all() and np.isfinite(hi).all()


def test_refining_each_time_and_state_holds_exact_solutions_and_narrows() -> None:
    # The two-mass chain at +-10 %, from one piece: each (time, state) then
    # halves up to 12 pieces where its bound's ends lie, with models of their
    # own one level down and moved ones below.
    nominal = np.array([40.0, 15.0, 0.6, 0.3])
    fam = function_family(oscillators, nominal * 0.9, nominal * 1.1)
    times = np.array([0.3, 2.0, 6.0])
    x0 = [0.1, 0.0, -0.05, 0.2]
    _, lo0, hi0 = envelope_holds(fam, oscillators, x0, times, 0, 0)
    checked, lo, hi = envelope_holds(fam, oscillators, x0, times, 0, 6, splits=12)
    assert checked == (16 + 6) * 3 * 4
    assert np.all(lo >= lo0) and np.all(hi <= hi0)
    assert np.all(np.isfinite(hi))
    assert np.median((hi - lo) / (hi0 - lo0)) < 0.9


def test_the_modal_envelope_of_an_overdamped_network_holds_exact_solutions() -> None:
    # Three thermal nodes (real, distinct eigenvalues) with uncertain
    # conductances and capacities, d = 4.
    def network(p: Any) -> list[list[Any]]:
        g1, g2, c1, c2 = p
        return [
            [-(g1 + g2) / c1, g2 / c1, 0.0],
            [g2 / c2, -(2.0 * g2) / c2, g2 / c2],
            [0.0, g2 / 3.0, -(g2 + 0.5) / 3.0],
        ]

    nominal = np.array([0.5, 1.0, 2.0, 1.0])
    fam = function_family(network, nominal * 0.95, nominal * 1.05)
    times = np.array([0.1, 1.0, 10.0])
    checked, lo, hi = envelope_holds(fam, network, [1.0, 0.0, -0.5], times, 1, 6)
    assert checked == (16 + 6) * 3 * 3
    assert np.isfinite(lo).all()


def test_where_eigenvalues_meet_the_modal_envelope_is_unbounded() -> None:
    # Critically damped inside the box: no piece of the rescue verifies near
    # the meeting point, and the envelope says so instead of guessing.
    fam = function_family(lambda p: [[0.0, 1.0], [-p[0], -2.0]], [0.9], [1.1])
    assert fam.tape is not None
    lo, hi = _core.modal_envelope(
        fam.tape, 2, np.array([0.9]), np.array([1.1]), np.ones(2), np.ones(2), np.ones(3), 0
    )
    assert not np.isfinite(lo).all()


def test_the_modal_envelope_refuses_bad_shapes() -> None:
    fam = function_family(lambda p: [[0.0, 1.0], [-p[0], -0.5]], [3.9], [4.1])
    assert fam.tape is not None
    one = np.ones(1)
    with pytest.raises(ValueError, match="modal_envelope"):
        _core.modal_envelope(fam.tape, 3, one * 3.9, one * 4.1, np.ones(2), np.ones(2), one, 0)
    with pytest.raises(ValueError, match="levels"):
        _core.modal_envelope(fam.tape, 2, one * 3.9, one * 4.1, np.ones(2), np.ones(2), one, 99)
    args = (fam.tape, 2, one * 3.9, one * 4.1, np.ones(2), np.ones(2), one, 0, 4)
    with pytest.raises(ValueError, match="known has 3 entries"):
        _core.modal_envelope(*args, np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="go together"):
        _core.modal_envelope(*args, np.zeros((1, 2)), None)
    with pytest.raises(ValueError, match="known"):
        _core.modal_envelope(*args, np.ones((1, 2)), np.zeros((1, 2)))


def test_a_known_enclosure_stops_the_refinement_and_the_result_still_holds() -> None:
    # The two-mass chain at +-10 % from one piece, refined with and without a
    # known enclosure (the refined envelope, widened a little): with it an
    # end it holds as closely is not refined further, and every exact
    # solution still lies in the result's intersection with the known one.
    nominal = np.array([40.0, 15.0, 0.6, 0.3])
    fam = function_family(oscillators, nominal * 0.9, nominal * 1.1)
    assert fam.tape is not None and fam.ends is not None
    lo, _, hi = fam.ends
    x0 = np.array([0.1, 0.0, -0.05, 0.2])
    times = np.array([0.3, 2.0, 6.0])
    refined = _core.modal_envelope(fam.tape, 4, lo, hi, x0, x0, times, 0, 12)
    known = (refined[0] - 1e-12, refined[1] + 1e-12)
    cut = _core.modal_envelope(fam.tape, 4, lo, hi, x0, x0, times, 0, 12, *known)
    # Where the known end is already as close, that end stops early: looser
    # than the refined one somewhere (and the known bound holds there).
    assert np.any(cut[1] > refined[1]) or np.any(cut[0] < refined[0])
    both = (np.maximum(cut[0], known[0]), np.minimum(cut[1], known[1]))
    rng = np.random.default_rng(3)
    corners = [np.array(c) for c in itertools.product(*zip(lo, hi))]
    for p in corners + [rng.uniform(lo, hi) for _ in range(4)]:
        for k, t in enumerate(times):
            x = exact_solution(oscillators, p, x0, float(t))
            for i in range(4):
                assert both[0][k, i] <= x[i] <= both[1][k, i]


def test_simulate_keeps_the_modal_bounds_where_they_are_tighter() -> None:
    # The suspension at +-10 % in all five parameters, a snap: the tight
    # method's polynomials in p lose the body mode's phase by a few seconds,
    # the modal engine does not.
    base = ivexpm.MacPherson.paper()
    names = ("ks", "kt", "ms", "mu", "cp")
    model = base.replace(**{n: (0.9 * base.parameters[n], 1.1 * base.parameters[n]) for n in names})
    t = np.linspace(0.0, 6.0, 31)
    snap = [0.1, 0.0, 0.0, 0.0]
    on = ivexpm.simulate(model, t, x0=snap, max_pieces=1, inner=False)
    off = ivexpm.simulate(model, t, x0=snap, max_pieces=1, inner=False, modal=False)
    assert (on.lo >= off.lo).all() and (on.hi <= off.hi).all()
    late = t > 2.0
    assert on.width[late].sum() < 0.5 * off.width[late].sum()
    assert on.contains(sample(model, t, x0=snap, n_random=60).trajectories)


def test_the_modal_envelope_of_a_point_family_that_does_not_verify_is_unbounded() -> None:
    # -I: no parameter to split along, and a repeated eigenvalue.
    code = np.array([[0, 0, 0], [0, 1, 0]], dtype=np.int64)
    tape = _core.Tape(0, code, np.array([-1.0, 0.0]), np.array([-1.0, 0.0]), np.array([0, 1, 1, 0]))
    empty = np.zeros(0)
    lo, hi = _core.modal_envelope(tape, 2, empty, empty, np.ones(2), np.ones(2), np.ones(1), 2)
    assert not np.isfinite(lo).any() and not np.isfinite(hi).any()
    with pytest.raises(ValueError, match="n = 0"):
        _core.modal_envelope(tape, 0, empty, empty, empty, empty, np.ones(1), 0)
    with pytest.raises(ValueError, match="n = 0"):
        _core.mode_models(tape, 0, empty, empty, empty, empty)
