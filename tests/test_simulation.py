"""Interval simulation: containment (Monte Carlo and 50-digit oracles), inputs, errors."""

from __future__ import annotations

import csv
import itertools
import math

import numpy as np
import pytest
from mpmath import mp, mpf

import ivexpm
from ivexpm import METHODS, IntervalMatrix, MacPherson, simulate
from ivexpm.inputs import SNAP, Sine, Step
from ivexpm.models import PHYSICAL
from ivexpm.reproduce import (
    ALL_METHODS,
    FIXED_CASES,
    NOISE,
    UNCERTAIN_CASES,
    WIDE_CASE,
    Case,
    divergence_time,
    run,
    settling_time,
)
from ivexpm.sampling import Samples, sample
from model_oracle import matrices_mp
from oracle import expm_mp

# --- every Monte Carlo sample lies inside every envelope ------------------------------


@pytest.fixture(scope="module")
def paper_runs() -> ivexpm.reproduce.Results:
    """All the paper's cases with all three schemes, 1001 times, vertices + 200 points.

    The wide case is refined into 8 pieces, not 64: its envelope is as guaranteed
    either way, and test_refine checks that refinement reaches its tolerance."""
    return run(n_random=200, max_pieces=8)


def test_no_sample_outside_any_envelope(paper_runs: ivexpm.reproduce.Results) -> None:
    # Seven paper cases with every method, and the wide box with the tight one.
    assert len(paper_runs.envelopes) == 7 * len(ALL_METHODS) + 1
    for (case, method), env in paper_runs.envelopes.items():
        smp = paper_runs.samples[case]
        assert smp.trajectories.shape[1:] == (1001, 4)
        assert smp.trajectories.shape[0] in (1, 2**5 + 200, 2 + 200)
        assert not np.isnan(env.lo).any() and not np.isnan(env.hi).any()
        # The samples are float solutions (one exponential, then 1000 steps), off by
        # about 1e-12 of each state's scale, and point envelopes are narrower than
        # that (the modal enclosure of a point matrix). So a sample outside is solved
        # again at 50 digits, and that exact state must lie inside.
        outside = env.outside(smp.trajectories)
        for s in np.unique(np.argwhere(outside)[:, 0]):
            ks, states = np.nonzero(outside[s])
            step = float(env.times[1] - env.times[0])
            exact = _exact_states(CASES[case], smp, int(s), env.times[np.unique(ks)], step)
            for k, i in zip(ks, states):
                x = exact[float(env.times[k])][i]
                assert env.lo[k, i] <= x <= env.hi[k, i], (case, method, int(s), k, i)


CASES = {c.name: c for c in (*UNCERTAIN_CASES, *FIXED_CASES, WIDE_CASE)}


def _exact_states(
    case: Case, smp: Samples, s: int, times: np.ndarray, step: float
) -> dict[float, list[mpf]]:
    """The states of sample ``s`` of ``case`` at ``times``, at 50 digits: the model
    at the sample's parameter values, stepped from one time to the next. A gap d
    is m steps of exp(M D), D = ``step``, and then exp(M r) for the exact rest
    r = d - m D, which on the float grid is a rounding error, summed as a series
    on the state (one exponential at 45 digits per sample, not one per time)."""
    model = case.model()
    values = {n: getattr(model, n) for n in PHYSICAL}
    values.update({n: float(v[s]) for n, v in smp.parameters.items()})
    out = {}
    with mp.workdps(50):
        M, x = _augmented_mp(model, values, list(case.x0 or [0.0] * 4), case.road)
        D = mpf(step)
        E = expm_mp(M, step, digits=45)
        before = mpf(0)
        for t in sorted(float(v) for v in times):
            gap = mpf(t) - before  # exact: two floats, at 50 digits
            m = int(mp.nint(gap / D))
            for _ in range(m):
                x = _apply(E, x)
            x = _exp_times(M, gap - m * D, x)
            before = mpf(t)
            out[t] = x[:4]
    return out


def _exp_times(M: list[list[mpf]], r: mpf, x: list[mpf]) -> list[mpf]:
    """exp(M r) x: a series on the vector where ||M r|| is small, else by expm_mp."""
    norm = max(mp.fsum(abs(v) for v in row) for row in M) * abs(r)
    if norm > 0.01:
        assert float(r) == r, f"a gap's rest {r} is neither a rounding error nor a float"
        return _apply(expm_mp(M, float(r), digits=45), x)
    total, term = list(x), list(x)
    for k in range(1, 60):
        term = [v * r / k for v in _apply(M, term)]
        total = [a + b for a, b in zip(total, term)]
        if norm**k < mpf(10) ** -55:
            break
    return total


def _apply(E: list[list[mpf]], x: list[mpf]) -> list[mpf]:
    return [mp.fsum(E[i][j] * x[j] for j in range(len(x))) for i in range(len(x))]


def _augmented_mp(
    model: MacPherson, values: dict, x0: list[float], road: Sine | Step | None
) -> tuple[list[list[mpf]], list[mpf]]:
    """The augmented matrix and initial state (see ivexpm.inputs.augment) at 50 digits."""
    A, B2 = matrices_mp(model, values)
    n = 4
    M = [row + [] for row in A]
    x = [mpf(v) for v in x0]
    if road is not None:
        W, w0 = road.dynamics()
        m = W.shape[0]
        M = [row + [mpf(0)] * m for row in M]
        for i in range(n):
            M[i][n] = B2[i]
        M += [[mpf(0)] * n + [mpf(float(v)) for v in W[r]] for r in range(m)]
        x += [mpf(float(v)) for v in w0]
    return M, x


# The first time each scheme's envelope exceeds 10x the sampled hull, on the
# default grid (0.01 s steps). Taylor and Horner without scaling need orders
# beyond ||A t|| ~ 2e4 t and are unbounded within a few steps; scaling and
# squaring stays finite over the whole 10 s but its width grows exponentially.
DIVERGENCE = {
    ("passive_transient", "taylor"): 0.02,
    ("passive_transient", "horner"): 0.02,
    ("passive_transient", "scaling_squaring"): 0.05,
    ("passive_harmonic", "taylor"): 0.02,
    ("passive_harmonic", "horner"): 0.02,
    ("passive_harmonic", "scaling_squaring"): 0.04,
    ("active_transient", "taylor"): 0.03,
    ("active_transient", "horner"): 0.03,
    ("active_transient", "scaling_squaring"): 0.05,
    ("active_harmonic", "taylor"): 0.02,
    ("active_harmonic", "horner"): 0.02,
    ("active_harmonic", "scaling_squaring"): 0.08,
    ("passive_transient", "tight"): None,
    ("passive_harmonic", "tight"): None,
    ("active_transient", "tight"): None,
    ("active_harmonic", "tight"): None,
}


def test_divergence_times_are_the_recorded_ones(paper_runs: ivexpm.reproduce.Results) -> None:
    assert paper_runs.divergence == pytest.approx(DIVERGENCE)
    for case in UNCERTAIN_CASES:
        # The paper's ranking: scaling and squaring holds longest, and stays finite.
        d = {m: paper_runs.divergence[case.name, m] for m in METHODS}
        assert d["scaling_squaring"] > max(d["taylor"], d["horner"])  # type: ignore[operator]
        assert paper_runs.envelopes[case.name, "scaling_squaring"].bounded
        assert not paper_runs.envelopes[case.name, "taylor"].bounded


def test_tight_envelopes_stay_near_the_sampled_hull(
    paper_runs: ivexpm.reproduce.Results,
) -> None:
    # Loose bounds only; benches/tightness.py prints the measured ratios.
    for case, loose in (
        ("passive_transient", 20.0),
        ("passive_harmonic", 40.0),
        ("active_transient", 1.1),
        ("active_harmonic", 5.0),
    ):
        env = paper_runs.envelopes[case, "tight"]
        lo, hi = paper_runs.samples[case].hull()
        hull = hi - lo
        scale = np.abs(paper_runs.samples[case].trajectories).max(axis=(0, 1))
        keep = hull > NOISE * scale
        assert np.all(env.width[keep] <= loose * hull[keep]), case


def test_skyhook_settles_the_body_faster(paper_runs: ivexpm.reproduce.Results) -> None:
    s = paper_runs.settling
    assert s["active_transient_fixed"] < 0.85 * s["passive_transient_fixed"]


def test_divergence_time_definition() -> None:
    m = MacPherson.paper_uncertain()
    t = np.linspace(0, 1, 11)
    smp = sample(m, t, x0=SNAP, n_random=5)
    env = simulate(m, t, x0=SNAP)
    assert divergence_time(env, smp, factor=1e30) is None
    assert divergence_time(env, smp, factor=1.0) == pytest.approx(0.1)


def test_settling_time() -> None:
    t = np.linspace(0, 4, 5)
    assert settling_time(t, np.array([1.0, 0.5, 0.01, 0.2, 0.0]), 0.1) == 4.0
    assert settling_time(t, np.array([1.0, 0.05, 0.01, 0.0, 0.0]), 0.1) == 1.0
    assert settling_time(t, np.zeros(5), 0.1) == 0.0


# --- point models against a 50-digit oracle --------------------------------------------

H = 2.0**-10  # the oracle's step, exact in binary; the test times are multiples of it
TIMES = [0.5, 2.0, 10.0]


def _oracle(model: MacPherson, x0: list[float], road: Sine | Step | None) -> list[list[mpf]]:
    """x(t) at TIMES by stepping exp(M H), with M the augmented matrix at 50 digits."""
    values = {n: getattr(model, n) for n in PHYSICAL}
    with mp.workdps(50):
        M, x = _augmented_mp(model, values, x0, road)
        E = expm_mp(M, H, digits=45)
        out = []
        k = 0
        for t in TIMES:
            while k * H < t:
                x = _apply(E, x)
                k += 1
            out.append(x[:4])
        return out


@pytest.mark.parametrize(
    ("model", "x0", "road"),
    [
        (MacPherson.paper(), list(SNAP), None),
        (MacPherson.paper(), [0.0] * 4, Sine(0.02, 10.0)),
        (MacPherson.paper(), [0.0, 0.1, 0.0, 0.0], Step(0.05)),
        (MacPherson.paper_active(), list(SNAP), None),
    ],
)
def test_point_model_envelope_contains_the_oracle(
    model: MacPherson, x0: list[float], road: Sine | Step | None
) -> None:
    env = simulate(model, TIMES, x0=x0, road=road)
    exact = _oracle(model, x0, road)
    for k in range(len(TIMES)):
        for i in range(4):
            assert mpf(env.lo[k, i]) <= exact[k][i] <= mpf(env.hi[k, i]), (k, i)
    scale = np.abs(env.nominal).max(axis=0)
    assert np.all(env.width <= 1e-9 * scale)


def _power_mp(E: list[list[mpf]], k: int) -> list[list[mpf]]:
    """E^k by repeated squaring, at the working precision."""
    n = len(E)
    out = [[mpf(1) if i == j else mpf(0) for j in range(n)] for i in range(n)]
    base = E
    while k:
        if k & 1:
            out = [
                [mp.fsum(out[i][m] * base[m][j] for m in range(n)) for j in range(n)]
                for i in range(n)
            ]
        base = [
            [mp.fsum(base[i][m] * base[m][j] for m in range(n)) for j in range(n)] for i in range(n)
        ]
        k >>= 1
    return out


@pytest.mark.parametrize(
    "m", [MacPherson.paper_uncertain(), MacPherson.paper_active(True)], ids=["passive", "active"]
)
def test_taylor_model_pieces_contain_oracle_states_of_box_points(m: MacPherson) -> None:
    """The envelope from Taylor models on 2^2 pieces of the paper box, halved further
    where they limit it (up to 16 pieces), contains the states of its vertices and
    of random points (40-digit matrices, 45-digit exponentials), late in the
    transient, and is no wider in total than the one from a single model. (The
    active box has one parameter, c_sky, halved again and again.)"""
    times = [0.0, 3.0, 6.0, 9.0]  # multiples of H
    env = simulate(m, times, x0=SNAP, taylor_levels=2, taylor_pieces=16)
    whole = simulate(m, times, x0=SNAP, taylor_levels=0, taylor_pieces=1)
    assert env.width[1:].sum() <= whole.width[1:].sum()
    names = list(m.uncertain)
    rng = np.random.default_rng(3)
    corners = list(itertools.product((0, 1), repeat=len(names)))
    chosen = rng.choice(len(corners), min(6, len(corners)), replace=False)
    points = [corners[i] for i in chosen]
    points += [tuple(rng.uniform(size=len(names))) for _ in range(4)]
    for u in points:
        values = {n: getattr(m.nominal, n) for n in PHYSICAL}
        for n, w in zip(names, u):
            a, b = m.uncertain[n]
            values[n] = min(max(a + float(w) * (b - a), a), b)
        with mp.workdps(50):
            A, _ = matrices_mp(m.nominal, values)
            E = expm_mp(A, H, digits=45)
            for k, t in enumerate(times[1:], start=1):
                P = _power_mp(E, int(t / H))
                x = [mp.fsum(P[i][j] * mpf(SNAP[j]) for j in range(4)) for i in range(4)]
                for i in range(4):
                    assert mpf(env.lo[k, i]) <= x[i] <= mpf(env.hi[k, i]), (u, t, i)


# --- inputs are handled exactly ----------------------------------------------------------


def test_step_and_sine_match_closed_forms_on_a_scalar_system() -> None:
    # x' = -2 x + 3 u, x(0) = 0.5
    A, B = IntervalMatrix([[-2.0]]), IntervalMatrix([[3.0]])
    t = np.array([0.0, 0.25, 1.0, 3.0])
    with mp.workdps(40):

        def step(s: float) -> mpf:
            s = mpf(s)
            return mpf(0.5) * mp.exp(-2 * s) + mpf(3) * mpf(0.7) * (1 - mp.exp(-2 * s)) / 2

        def sine(s: float) -> mpf:
            # x = x0 e^{-2s} + 3 a int_0^s e^{-2(s-r)} sin(w r) dr
            s, a, w = mpf(s), mpf(0.4), mpf(5)
            integral = (2 * mp.sin(w * s) - w * mp.cos(w * s) + w * mp.exp(-2 * s)) / (4 + w**2)
            return mpf(0.5) * mp.exp(-2 * s) + 3 * a * integral

        for road, f in ((Step(0.7), step), (Sine(0.4, 5.0), sine)):
            env = simulate((A, B), t, x0=[0.5], road=road)
            for k, s in enumerate(t):
                assert mpf(env.lo[k, 0]) <= f(s) <= mpf(env.hi[k, 0])
                assert env.width[k, 0] <= 1e-13  # tightness, loosely


def test_interval_pair_system_contains_samples() -> None:
    A = IntervalMatrix([[-1.1, 0.9], [-2.1, -0.6]], [[-0.9, 1.1], [-1.9, -0.4]])
    B = IntervalMatrix([[0.0], [0.9]], [[0.0], [1.1]])
    t = np.linspace(0, 3, 31)
    env = simulate((A, B), t, x0=[1.0, 0.0], road=Sine(0.5, 2.0))
    smp = sample((A, B), t, x0=[1.0, 0.0], road=Sine(0.5, 2.0), n_random=100)
    assert env.contains(smp.trajectories)
    assert env.states == ("x0", "x1")


# --- the Envelope --------------------------------------------------------------------------


def test_envelope_fields_and_csv(tmp_path: object) -> None:
    m = MacPherson.paper_uncertain()
    env = simulate(m, [0.0, 0.5, 1.0], x0=SNAP)
    assert env.times.shape == (3,) and env.lo.shape == env.hi.shape == env.nominal.shape
    assert env.states == ("z_s", "z_s_dot", "theta", "theta_dot")
    assert np.all(env.lo <= env.nominal) and np.all(env.nominal <= env.hi)
    np.testing.assert_array_equal(env.lo[0], SNAP)
    lo, hi = env.state("theta")
    np.testing.assert_array_equal(lo, env.lo[:, 2])
    path = f"{tmp_path}/env.csv"
    env.to_csv(path)
    with open(path) as f:
        rows = list(csv.reader(f))
    assert rows[0][:4] == ["t", "z_s_lo", "z_s_hi", "z_s_nominal"]
    back = np.array([[float(v) for v in r] for r in rows[1:]])
    column = {name: k for k, name in enumerate(rows[0])}

    def read(suffix: str) -> np.ndarray:
        return back[:, [column[f"{s}_{suffix}"] for s in env.states]]

    np.testing.assert_array_equal(read("lo"), env.lo)  # bounds survive exactly
    np.testing.assert_array_equal(read("hi"), env.hi)
    np.testing.assert_array_equal(read("inner_lo"), env.inner_lo)
    np.testing.assert_array_equal(read("inner_hi"), env.inner_hi)
    with pytest.raises(ValueError, match="unknown state or output 'phi'"):
        env.state("phi")
    with pytest.raises(ValueError, match="trajectories must have shape"):
        env.contains(np.zeros((2, 4)))


def test_default_grid_and_progress_bar() -> None:
    env = simulate(MacPherson.paper(), x0=SNAP, progress=True)
    assert env.times.shape == (1001,) and env.times[-1] == 10.0
    assert env.method == "tight" and env.bounded


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"times": [0.0, 1.0, 0.5]}, "strictly increasing: times\\[2\\]"),
        ({"times": [0.0, 1.0, 1.0]}, "strictly increasing"),
        ({"times": [-1.0, 0.0]}, "times\\[0\\] is negative"),
        ({"times": [0.0, math.nan]}, "times\\[1\\] is not finite"),
        ({"times": [[0.0, 1.0]]}, "1-D"),
        ({"times": []}, "non-empty"),
        ({"x0": [0.1, 0.0]}, "x0 must have shape \\(4,\\)"),
        ({"x0": [0.1, 0.0, math.nan, 0.0]}, "x0\\[2\\] is not finite"),
        ({"method": "pade"}, "unknown method 'pade'"),
        ({"splits": -1}, "splits must be non-negative"),
        ({"taylor_levels": -1}, "taylor_levels must be non-negative"),
        ({"taylor_pieces": -2}, "taylor_pieces must be non-negative"),
    ],
)
def test_bad_simulation_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        simulate(MacPherson.paper(), **kwargs)


def test_bad_systems() -> None:
    with pytest.raises(TypeError, match="system must be"):
        simulate("suspension")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="B must have shape"):
        simulate((np.eye(2), np.ones((3, 1))))
    with pytest.raises(ValueError, match="A must be a square"):
        simulate((np.ones((2, 3)), np.ones((2, 1))))
    with pytest.raises(TypeError, match="method must be"):
        simulate(MacPherson.paper(), method=3)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="splits must be"):
        simulate(MacPherson.paper(), splits=1.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="taylor_levels must be"):
        simulate(MacPherson.paper(), taylor_levels=True)
    with pytest.raises(TypeError, match="taylor_pieces must be"):
        simulate(MacPherson.paper(), taylor_pieces=4.0)  # type: ignore[arg-type]


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="height must be finite"):
        Step(math.inf)
    with pytest.raises(ValueError, match="omega must be finite"):
        Sine(0.02, math.nan)
    with pytest.raises(TypeError, match="amplitude must be a real number"):
        Sine("big", 1.0)  # type: ignore[arg-type]


def test_second_order_tight_envelope_contains_samples_and_is_tighter() -> None:
    m = MacPherson.paper_uncertain()
    t = np.linspace(0.0, 10.0, 41)
    # The modal engine's bounds, the same for both, are left out.
    first = simulate(m, t, x0=SNAP, second_order=False, modal=False)
    second = simulate(m, t, x0=SNAP, modal=False)  # on by default for d <= 12
    smp = sample(m, t, x0=SNAP, n_random=100)
    assert first.contains(smp.trajectories) and second.contains(smp.trajectories)
    assert second.width[1:].sum() < 0.8 * first.width[1:].sum()


# --- tubes: bounds between grid points ------------------------------------------------------


@pytest.mark.parametrize("method", ["tight", "scaling_squaring"])
def test_tube_contains_30_digit_states_between_coarse_grid_points(method: str) -> None:
    """An oscillator sampled 4 times per period: its peaks fall between grid points,
    outside the point envelope, and inside the tube."""
    A = IntervalMatrix([[0.0, 1.0], [-4.1, -0.22]], [[0.0, 1.0], [-3.9, -0.18]])
    B = IntervalMatrix([[0.0], [0.0]])
    t = np.linspace(0.0, 6.0, 13)  # steps of 0.5 s, a quarter of the period pi
    env = simulate((A, B), t, x0=[1.0, 0.0], method=method, tube=True)
    assert env.tube and env.segment_lo is not None and env.segment_hi is not None
    assert env.segment_lo.shape == (12, 2)
    rng = np.random.default_rng(4)
    ks = [-4.1, -3.9, *rng.uniform(-4.1, -3.9, 2)]
    cs = [-0.22, -0.18, *rng.uniform(-0.22, -0.18, 2)]
    dense = np.sort(rng.uniform(0.0, 6.0, 40))
    lo, hi = env.bounds_at(dense)
    escaped = False
    for k, c in zip(ks, cs):
        M = [[0.0, 1.0], [float(k), float(c)]]
        for s, tau in enumerate(dense):
            x = expm_mp(M, float(tau), digits=30)
            for i in range(2):
                assert mpf(lo[s, i]) <= x[i][0] <= mpf(hi[s, i])
                # The chord's envelope alone would miss some of these (a peak between points):
                j = int(np.searchsorted(t, tau)) - 1
                chord_lo = min(env.lo[j, i], env.lo[j + 1, i])
                chord_hi = max(env.hi[j, i], env.hi[j + 1, i])
                escaped |= not (mpf(chord_lo) <= x[i][0] <= mpf(chord_hi))
    assert escaped  # the test exercises the correction
    # Loosely tight: beyond the chord's hull, each side adds at most 1.6 times the
    # interpolation bound (w h)^2 / 8 = 1/8 of the amplitude (1 for x, 2.05 for x').
    chord = np.maximum(env.hi[:-1], env.hi[1:]) - np.minimum(env.lo[:-1], env.lo[1:])
    ideal = 2 * 0.125 * np.array([1.0, 2.05])
    assert ((env.segment_hi - env.segment_lo) - chord <= 1.6 * ideal).all()


def test_tube_csv_and_bounds_at_errors(tmp_path: object) -> None:
    A, B = IntervalMatrix([[-2.0]], [[-1.0]]), IntervalMatrix([[0.0]])
    env = simulate((A, B), [0.0, 0.5, 1.0], x0=[1.0], tube=True)
    path = f"{tmp_path}/tube.csv"
    env.to_csv(path)
    with open(path) as f:
        rows = list(csv.reader(f))
    assert rows[0] == [
        "t",
        "x0_lo",
        "x0_hi",
        "x0_nominal",
        "x0_step_lo",
        "x0_step_hi",
        "x0_inner_lo",
        "x0_inner_hi",
    ]
    assert float(rows[1][4]) == env.segment_lo[0, 0] and rows[3][4:6] == ["", ""]
    # exp(-a t) on [0, 0.5] for a in [1, 2] lies in [e^-1, 1]
    assert env.segment_lo[0, 0] <= math.exp(-1.0) and env.segment_hi[0, 0] >= 1.0
    with pytest.raises(ValueError, match="must lie in"):
        env.bounds_at([1.5])
    points = simulate((A, B), [0.0, 0.5, 1.0], x0=[1.0])
    assert not points.tube
    points.bounds_at([0.5])  # grid times need no tube
    with pytest.raises(ValueError, match="need a tube"):
        points.bounds_at([0.25])


def test_user_family_simulates_with_and_without_a_road() -> None:
    """simulate(family) and simulate((family, B), road=...) for A(k, m) = [[0, 1], [-k/m, -1/m]]:
    30-digit states at sampled parameters lie inside, and the tight envelope is no wider
    than scaling and squaring on the hull of A."""
    from ivexpm.inputs import augment
    from ivexpm.tight import function_family

    def f(p: list) -> list:
        k, m = p
        return [[0.0, 1.0], [-k / m, -1.0 / m]]

    lo_p, hi_p = [3.8, 0.9], [4.2, 1.1]
    fam = function_family(f, lo_p, hi_p)
    t = np.array([0.0, 0.7, 2.5, 6.0])
    B = [0.0, 1.0]
    rng = np.random.default_rng(12)
    params = list(itertools.product(*zip(lo_p, hi_p))) + [tuple(rng.uniform(lo_p, hi_p))]
    for road, x0 in ((None, [1.0, -0.5]), (Step(0.8), [0.0, 0.0]), (Sine(0.5, 2.0), [0.1, 0.0])):
        system = fam if road is None else (fam, B)
        env = simulate(system, t, x0=x0, road=road)
        plain = simulate(system, t, x0=x0, road=road, method="scaling_squaring")
        assert env.states == ("x0", "x1")
        assert (env.width <= plain.width * (1 + 1e-9)).all()
        for k, m in params:
            # The augmented structure (B, the road's W) from floats, then the exact
            # A(k, m) block in 40-digit arithmetic: the oracle is the family itself.
            A0 = np.zeros((2, 2))
            b = np.array([[0.0], [1.0]])
            lo, _, xa = augment(A0, A0, b, b, np.array(x0), road)
            with mp.workdps(40):
                M = [[mpf(float(v)) for v in row] for row in np.asarray(lo)]
                M[0][1] = mpf(1)
                M[1][0] = -mpf(float(k)) / mpf(float(m))
                M[1][1] = -1 / mpf(float(m))
            for s, tau in enumerate(t):
                E = expm_mp(M, float(tau), digits=30)
                for i in range(2):
                    x = sum(E[i][j] * mpf(float(xa[j])) for j in range(len(xa)))
                    assert mpf(env.lo[s, i]) <= x <= mpf(env.hi[s, i])


def test_threaded_taylor_pieces_give_the_same_envelope(monkeypatch: pytest.MonkeyPatch) -> None:
    """The pieces' responses run on several threads where RAYON_NUM_THREADS allows;
    the envelope is the same to the last bit as on one."""
    model = MacPherson.paper_active(uncertain=True)
    times = np.linspace(0.0, 2.0, 51)
    envs = []
    for threads in ("1", "3"):
        monkeypatch.setenv("RAYON_NUM_THREADS", threads)
        envs.append(simulate(model, times, x0=SNAP))
    assert np.array_equal(envs[0].lo, envs[1].lo) and np.array_equal(envs[0].hi, envs[1].hi)


def test_an_unaligned_initial_state_is_read() -> None:
    # Dask hands arrays over in buffers at any offset; the core needs aligned slices.
    raw = b"\0" + np.array([0.1, 0.0, 0.0, 0.0]).tobytes()
    x0 = np.frombuffer(raw, dtype=np.float64, offset=1)
    assert not x0.flags["ALIGNED"]
    t = [0.0, 1.0]
    env = simulate(MacPherson.paper_uncertain(), t, x0=x0)
    assert env == simulate(MacPherson.paper_uncertain(), t, x0=[0.1, 0.0, 0.0, 0.0])


def test_times_and_outputs_have_a_cap(monkeypatch: pytest.MonkeyPatch) -> None:
    # 10^5 times took 7.4 GB and 10^4 outputs 24 GB before there was a cap.
    import ivexpm.outputs
    import ivexpm.simulation
    from ivexpm.design import Scenario

    monkeypatch.setattr(ivexpm.simulation, "MAX_TIMES", 5)
    monkeypatch.setattr(ivexpm.outputs, "MAX_OUTPUTS", 3)
    model = MacPherson.paper_uncertain()
    with pytest.raises(ValueError, match="times has 6 points, more than MAX_TIMES = 5"):
        simulate(model, np.linspace(0.0, 1.0, 6))
    with pytest.raises(ValueError, match="MAX_TIMES"):
        Scenario(times=np.linspace(0.0, 1.0, 6))
    with pytest.raises(ValueError, match="outputs has 4 outputs, more than MAX_OUTPUTS = 3"):
        simulate(model, [0.0, 1.0], outputs=(np.ones((4, 4)), np.zeros(4)))
    env = simulate(model, np.linspace(0.0, 1.0, 5), outputs=(np.ones((3, 4)), 0.0), inner=False)
    assert env.outputs == ("y0", "y1", "y2")
    assert ivexpm.simulation.check_times(np.arange(5.0)).size == 5


def test_long_grids_are_enclosed_in_passes(monkeypatch: pytest.MonkeyPatch) -> None:
    # The tight engine holds per-time arrays; passes bound its memory and each
    # pass gives a guaranteed enclosure of its own times.
    import ivexpm.simulation

    model = MacPherson(ks=(19_800, 20_200))
    t = np.linspace(0.0, 2.0, 9)
    whole = simulate(model, t, x0=SNAP, inner=False)
    monkeypatch.setattr(ivexpm.simulation, "_PASS_TIMES", 4)
    passes = simulate(model, t, x0=SNAP, inner=False)
    assert np.allclose(whole.lo, passes.lo, rtol=1e-9, atol=1e-15)
    assert np.allclose(whole.hi, passes.hi, rtol=1e-9, atol=1e-15)


def test_a_failed_allocation_in_the_core_raises_memory_error() -> None:
    # Under an address-space limit the core's arrays cannot be allocated; it
    # must raise MemoryError (exit 0 below), never abort the interpreter (134).
    import subprocess
    import sys

    script = (
        "import os, resource, numpy as np, ivexpm\n"
        "M = ivexpm.IntervalMatrix(np.eye(4) * -1.0)\n"
        "ivexpm.expm(M, np.linspace(0.0, 1.0, 100_000))  # threads and imports settled\n"
        "t = np.linspace(0.0, 1.0, 20_000_000)  # 5 GB of interval results\n"
        "size = int(open('/proc/self/statm').read().split()[0]) * os.sysconf('SC_PAGESIZE')\n"
        "limit = size + 1_000_000_000  # 1 GB beyond what the process holds\n"
        "resource.setrlimit(resource.RLIMIT_AS, (limit, limit))\n"
        "try:\n"
        "    ivexpm.expm(M, t)\n"
        "except MemoryError as e:\n"
        "    print('MemoryError:', e)\n"
        "else:\n"
        "    raise SystemExit('no MemoryError')\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, (run.returncode, run.stdout, run.stderr[-2000:])
    assert "MemoryError: cannot allocate" in run.stdout
