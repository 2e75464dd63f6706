"""Design by intervals: requirements' verdicts, the paving checked by sampling, Dask."""

from __future__ import annotations

import itertools
import pickle

import numpy as np
import pytest
from scipy.linalg import expm

from ivexpm.design import (
    MET,
    UNDETERMINED,
    VIOLATED,
    Band,
    Guide,
    Peak,
    Scenario,
    Settles,
    _problem,
    evaluate,
    pave,
)
from ivexpm.inputs import SNAP, augment
from ivexpm.models import MacPherson
from ivexpm.paving import FEASIBLE, INFEASIBLE

T = np.array([0.0, 1.0, 2.0, 3.0])


# -- verdicts -------------------------------------------------------------------
def test_peak_verdicts() -> None:
    r = Peak("y", 1.0)
    assert r.verdict(T, np.full(4, -0.5), np.full(4, 0.9)) == MET
    assert r.verdict(T, np.array([0, 0, 1.2, 0]), np.array([0, 0, 1.5, 0])) == VIOLATED
    assert r.verdict(T, np.array([0, 0, -2.0, 0]), np.array([0, 0, -1.1, 0])) == VIOLATED
    assert r.verdict(T, np.full(4, -0.5), np.full(4, 1.1)) == UNDETERMINED
    # Only the window counts.
    late = Peak("y", 1.0, during=(2.5, 3.0))
    assert late.verdict(T, np.array([5.0, 5, 5, 0]), np.array([6.0, 6, 6, 0.5])) == MET


def test_settles_and_band_verdicts() -> None:
    r = Settles("y", within=0.1, by=2.0)
    assert r.verdict(T, np.array([-1, -1, -0.05, -0.01]), np.array([1, 1, 0.05, 0.01])) == MET
    assert r.verdict(T, np.array([0, 0, 0.2, 0]), np.array([0, 0, 0.3, 0])) == VIOLATED
    assert r.holds(T, np.array([3.0, -2.0, 0.05, 0.0]))
    assert not r.holds(T, np.array([0.0, 0.0, 0.0, 0.2]))
    band = Band("y", lo=lambda t: -1.0 - t, hi=np.array([1.0, np.nan, 1.0, 1.0]))
    assert band.verdict(T, np.full(4, -0.5), np.array([0.5, 9.0, 0.5, 0.5])) == MET
    assert band.verdict(T, np.full(4, -0.5), np.array([0.5, 9.0, 0.5, 1.5])) == UNDETERMINED
    assert band.verdict(T, np.full(4, 1.2), np.full(4, 1.3)) == VIOLATED
    assert band.margin(T, np.array([0.0, 0.0, 0.0, 2.0])) > 0


@pytest.mark.parametrize(
    "make, error, match",
    [
        (lambda: Peak("y", 0.0), ValueError, "limit must be a finite number > 0"),
        (lambda: Peak(3, 1.0), TypeError, "output must be"),  # type: ignore[arg-type]
        (lambda: Peak("y", 1.0, during=(2.0, 1.0)), ValueError, "t0 <= t1"),
        (lambda: Settles("y", 0.1, by=-1.0), ValueError, "by must be"),
        (lambda: Band("y"), ValueError, "lo, hi or both"),
    ],
)
def test_bad_requirements_are_named(make: object, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        make()  # type: ignore[operator]


# -- the paving, checked independently ------------------------------------------
SNAP_3S = Scenario(x0=SNAP, times=np.linspace(0.0, 3.0, 61), name="snap")
REQS = [Settles("z_s", within=0.004, by=2.0), Peak("susp_travel", 0.12)]
DESIGN = {"cp": (500.0, 4000.0)}
UNCERTAIN = {"ms": (490.0, 510.0)}
TOLERANCE = {"cp": 0.005}


@pytest.fixture(scope="module")
def paving() -> object:
    return pave(MacPherson, DESIGN, UNCERTAIN, TOLERANCE, [SNAP_3S], REQS, eps=1 / 16)


@pytest.fixture(scope="module")
def grid_paving() -> object:
    """The same paving with grid-time verdicts: a quicker reference for the tests
    that compare how pavings are run (Dask, processes), not what they mean."""
    return pave(
        MacPherson, DESIGN, UNCERTAIN, TOLERANCE, [SNAP_3S], REQS, eps=1 / 16, grid_only=True
    )


def _meets(cp: float, ms: float) -> bool:
    """Every requirement, for one point design, by scipy's expm, on a grid ten
    times finer than the scenario's (the verdicts hold between grid times)."""
    model = MacPherson.paper()
    A, B = model.point_matrices({"cp": np.array([cp]), "ms": np.array([ms])})
    Aa, _, x = augment(A[0], A[0], B[0], B[0], np.array(SNAP), None)
    grid = np.asarray(SNAP_3S.times)
    t = np.linspace(grid[0], grid[-1], 10 * (grid.size - 1) + 1)
    step = expm(Aa * (t[1] - t[0]))
    X = np.empty((t.size, x.size))
    X[0] = x
    for k in range(1, t.size):
        X[k] = step @ X[k - 1]
    travel = model.output_rows()["susp_travel"][0][2] * X[:, 2]
    return REQS[0].holds(t, X[:, 0], grid) and REQS[1].holds(t, travel, grid)


def test_paving_verdicts_hold_for_sampled_designs(paving: object) -> None:
    p = paving
    fr = p.fractions()  # type: ignore[attr-defined]
    assert abs(sum(fr.values()) - 1.0) < 1e-12
    assert fr["feasible"] > 0 and fr["infeasible"] > 0
    rng = np.random.default_rng(3)
    cps = rng.uniform(*DESIGN["cp"], 40)
    status = p.status_at(cps[:, None])  # type: ignore[attr-defined]
    lo_ms, hi_ms = UNCERTAIN["ms"]
    for cp, st in zip(cps, status):
        tol = TOLERANCE["cp"] * cp
        realisations = [
            (c, m) for c, m in itertools.product((cp - tol, cp, cp + tol), (lo_ms, 500.0, hi_ms))
        ]
        realisations += [(cp, m) for m in rng.uniform(lo_ms, hi_ms, 4)]
        ok = [_meets(c, m) for c, m in realisations]
        if st == FEASIBLE:
            assert all(ok), cp
        elif st == INFEASIBLE:
            assert not all(ok), cp


def test_paving_is_deterministic_and_picklable(paving: object) -> None:
    again = pickle.loads(pickle.dumps(paving))
    assert np.array_equal(again.feasible, paving.feasible)  # type: ignore[attr-defined]


def test_bad_pave_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="design must name"):
        pave(MacPherson, {}, None, None, [SNAP_3S], REQS)
    with pytest.raises(ValueError, match=r"design\['cp'\] must have lo < hi"):
        pave(MacPherson, {"cp": (1.0, 1.0)}, None, None, [SNAP_3S], REQS)
    with pytest.raises(ValueError, match="both design and uncertain"):
        pave(MacPherson, DESIGN, {"cp": (1.0, 2.0)}, None, [SNAP_3S], REQS)
    with pytest.raises(ValueError, match=r"tolerance\['ks'\]"):
        pave(MacPherson, DESIGN, None, {"ks": 0.1}, [SNAP_3S], REQS)
    with pytest.raises(ValueError, match="scenario 'rough'"):
        pave(MacPherson, DESIGN, None, None, [SNAP_3S], [Peak("z_s", 1.0, scenario="rough")])
    with pytest.raises(ValueError, match=r"eps must lie in \(0, 1\]"):
        pave(MacPherson, DESIGN, None, None, [SNAP_3S], REQS, eps=0.0)
    with pytest.raises(TypeError, match="scenarios\\[0\\]"):
        pave(MacPherson, DESIGN, None, None, [object()], REQS)  # type: ignore[list-item]


def test_dask_gives_the_same_paving(grid_paving: object) -> None:
    paving = grid_paving
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = pave(
            MacPherson,
            DESIGN,
            UNCERTAIN,
            TOLERANCE,
            [SNAP_3S],
            REQS,
            eps=1 / 16,
            client=client,
            grid_only=True,
        )
    for name in ("feasible", "infeasible", "undetermined"):
        assert np.array_equal(getattr(on_dask, name), getattr(paving, name)), name
    assert on_dask.evaluated == paving.evaluated  # type: ignore[attr-defined]


# -- splitting the uncertainty box ----------------------------------------------
# Without the Taylor models (both tiers the cheap one), one envelope over a
# load of 400-700 kg is hundreds of times wider than the response after 2 s,
# and over each half of it within 1.6 times.
# The tight method at its cheapest, without the modal engine: the tests below
# need a first envelope that leaves a verdict open.
CHEAP = {"taylor_levels": 0, "taylor_pieces": 1, "modal": False}
WIDE_LOAD = {"ms": (400.0, 700.0)}
CP_BOX = np.array([[3000.0, 3020.0]])


def _wide_problem(reqs: list[object], splits: int) -> object:
    return _problem(
        MacPherson, {"cp": (3000.0, 3020.0)}, WIDE_LOAD, None, [SNAP_3S], reqs, CHEAP, splits
    )


def _sampled_settling(cp: float, ms: float) -> float:
    """max |z_s(t)| over t >= 2 s of SNAP_3S for one point design, by scipy."""
    model = MacPherson.paper()
    A, B = model.point_matrices({"cp": np.array([cp]), "ms": np.array([ms])})
    Aa, _, x = augment(A[0], A[0], B[0], B[0], np.array(SNAP), None)
    t = np.asarray(SNAP_3S.times)
    return max(abs((expm(Aa * tk) @ x)[0]) for tk in t[t >= 2.0])


def test_halving_the_uncertainty_settles_what_one_envelope_leaves_open() -> None:
    settle = Settles("z_s", within=0.007, by=2.0)
    assert evaluate(_wide_problem([settle], 0), CP_BOX)[0] == UNDETERMINED
    status, memo = evaluate(_wide_problem([settle], 1), CP_BOX)
    assert status == FEASIBLE and memo.met == frozenset({(0, 0)})
    # The verdict is true: every sampled realisation settles within 7 mm.
    worst = max(
        _sampled_settling(cp, ms)
        for cp in (3000.0, 3010.0, 3020.0)
        for ms in np.linspace(*WIDE_LOAD["ms"], 13)
    )
    assert worst <= settle.within


def test_a_half_of_the_uncertainty_can_show_every_design_fails() -> None:
    # At 0.75 s every design of the box, with a load above 550 kg, is below
    # -1 cm (scipy: at most -1.15 cm), while light cars reach above -5 mm.
    t = np.asarray(SNAP_3S.times)
    band = Band("z_s", lo=np.where(np.isclose(t, 0.75), -0.005, np.nan))
    problem = _wide_problem([band], 1)
    everything = {**WIDE_LOAD, "cp": (3000.0, 3020.0)}
    whole, _ = problem.verdicts(everything, [band], 0)  # type: ignore[attr-defined]
    assert whole == [UNDETERMINED]
    # The half holding the worst value goes first; the light half, first, leaves
    # the band open, and then the heavy half cannot make it met, so it is skipped.
    heavy = Guide(worst={"ms": 700.0}, margin=0.0, effects={})
    split, steps = problem.verdicts(everything, [band], 0, heavy, 1)  # type: ignore[attr-defined]
    assert split == [VIOLATED] and steps == [2]
    # A requirement met on that half alone is not met on the whole.
    settle = Settles("z_s", within=0.007, by=2.0)
    both, _ = problem.verdicts(everything, [band, settle], 0, heavy, 1)  # type: ignore[attr-defined]
    assert both == [VIOLATED, UNDETERMINED]
    light = Guide(worst={"ms": 400.0}, margin=0.0, effects={})
    assert problem.verdicts(everything, [band], 0, light, 1)[0] == [UNDETERMINED]  # type: ignore[attr-defined]
    k = int(np.flatnonzero(np.isclose(t, 0.75))[0])
    for cp, ms in itertools.product((3000.0, 3020.0), (551.0, 625.0, 700.0)):
        model = MacPherson.paper()
        A, B = model.point_matrices({"cp": np.array([cp]), "ms": np.array([ms])})
        Aa, _, x = augment(A[0], A[0], B[0], B[0], np.array(SNAP), None)
        assert (expm(Aa * t[k]) @ x)[0] < -0.005


def test_halves_start_where_their_box_stopped(monkeypatch: pytest.MonkeyPatch) -> None:
    settle = Settles("z_s", within=0.0045, by=2.0)  # the hull's peak is 4.3 mm: open
    problem = _wide_problem([settle], 1)
    calls: list[object] = []
    envelope = type(problem).envelope

    def counted(self: object, *args: object, **kw: object) -> object:
        if len(args) == 3:  # at the scenario's times, not a refinement's sub-steps
            calls.append(args[0])
        return envelope(self, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(type(problem), "envelope", counted)
    status, memo = evaluate(problem, CP_BOX)
    assert status == UNDETERMINED and dict(memo.steps) == {(0, 0): 2}
    half = np.array([[3000.0, 3010.0]])
    calls.clear()
    alone = evaluate(problem, half)[0]
    fresh = len(calls)
    calls.clear()
    assert evaluate(problem, half, memo)[0] == alone
    # Alone: both tiers over the whole load, then its worst half (left open, so
    # the other half is skipped). With the memo: straight to that half.
    assert (len(calls), fresh) == (1, 3)


def test_the_split_axis_weighs_effect_by_the_share_left() -> None:
    problem = _problem(
        MacPherson,
        {"cp": (3000.0, 3020.0)},
        {"ms": (400.0, 700.0), "kt": (190_000.0, 210_000.0)},
        None,
        [SNAP_3S],
        [Settles("z_s", within=0.01, by=2.0)],
        None,
    )
    whole = {"ms": (400.0, 700.0), "kt": (190_000.0, 210_000.0)}
    assert problem.split_axis(whole, {"ms": 1.0, "kt": 0.5}) == "ms"
    quarter = {"ms": (400.0, 475.0), "kt": (190_000.0, 210_000.0)}
    assert problem.split_axis(quarter, {"ms": 1.0, "kt": 0.5}) == "kt"
    # No effect measured: the widest relative to its value.
    assert problem.split_axis(whole, {}) == "ms"
    assert problem.split_axis({"ms": 500.0, "kt": 2e5}, {}) is None


def test_processes_give_the_same_paving(
    grid_paving: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    paving = grid_paving
    import ivexpm.design as design

    monkeypatch.setattr(design, "PROCESS_MIN_BOXES", 2)  # every level but the first
    pools: list[object] = []
    real_pool = design.ProcessPoolExecutor

    def counted(*args: object, **kw: object) -> object:
        pools.append(args)
        return real_pool(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(design, "ProcessPoolExecutor", counted)
    on_processes = pave(
        MacPherson,
        DESIGN,
        UNCERTAIN,
        TOLERANCE,
        [SNAP_3S],
        REQS,
        eps=1 / 16,
        processes=True,
        grid_only=True,
    )
    for name in ("feasible", "infeasible", "undetermined"):
        assert np.array_equal(getattr(on_processes, name), getattr(paving, name)), name
    assert len(pools) == 1  # started once for the whole paving
    # A lambda does not pickle: the same problem then runs on threads.
    band = Band("susp_travel", lo=lambda s: np.full(s.shape, -0.12), hi=0.12)
    on_threads = pave(
        MacPherson,
        DESIGN,
        UNCERTAIN,
        TOLERANCE,
        [SNAP_3S],
        [REQS[0], band],
        eps=1 / 16,
        processes=True,
        grid_only=True,
    )
    assert np.array_equal(on_threads.feasible, paving.feasible)  # type: ignore[attr-defined]
    assert len(pools) == 1
    with pytest.raises(TypeError, match="processes"):
        pave(MacPherson, DESIGN, None, None, [SNAP_3S], REQS, processes="yes")  # type: ignore[arg-type]


def test_what_holds_at_one_fixed_value_is_not_passed_to_the_halves(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The centre design fails in floating point, so only the fixed-value test
    # runs; a requirement met there is met at u* alone, not over the load range.
    problem = _wide_problem(REQS, 1)
    kind = type(problem)
    fails = Guide(worst={"ms": 700.0}, margin=0.5, effects={})
    monkeypatch.setattr(kind, "guide", lambda self, designs, reqs, s: fails)
    seen: list[object] = []

    def verdicts(self: object, params: dict[str, object], reqs: object, *rest: object) -> object:
        seen.append(params["ms"])
        return [UNDETERMINED, MET], [1, 1]

    monkeypatch.setattr(kind, "verdicts", verdicts)
    status, memo = evaluate(problem, CP_BOX)
    assert seen == [700.0]  # the fixed-value test ran, at u*
    assert status == UNDETERMINED and memo.met == frozenset() and memo.steps == ()


# -- continuous time, and the corners of issue 21 --------------------------------
def _travel_fine(ks: float, cp: float, ms: float, times: np.ndarray) -> np.ndarray:
    model = MacPherson.paper()
    point = {"ks": np.array([ks]), "cp": np.array([cp]), "ms": np.array([ms])}
    A, B = model.point_matrices(point)
    Aa, _, x = augment(A[0], A[0], B[0], B[0], np.array(SNAP), None)
    rows = MacPherson(ks=ks, cp=cp, ms=ms).output_rows()["susp_travel"]
    return np.array([rows[0][2] * (expm(Aa * t) @ x)[2] for t in times])


def test_a_peak_between_grid_times_keeps_a_box_from_being_feasible() -> None:
    # On the README's grid (61 times over 3 s) the travel of this design is
    # 0.0872 at the grid times and about 0.0976 at 37 ms, between 0 and 50 ms.
    peak = Peak("susp_travel", 0.088)
    design = {"ks": (18_300.0, 18_700.0), "cp": (2_440.0, 2_540.0)}
    fine = np.linspace(0.0, 3.0, 601)
    y = _travel_fine(18_500.0, 2_490.0, 530.0, fine)
    grid = np.asarray(SNAP_3S.times)
    assert peak.holds(grid, y[::10]) and not peak.holds(fine, y, grid)
    p = pave(MacPherson, design, {"ms": (470.0, 530.0)}, None, [SNAP_3S], [peak], eps=1 / 2)
    assert p.fractions()["feasible"] == 0.0
    # Grid-only semantics, asked for by name, is what the old verdicts were.
    g = pave(
        MacPherson, design, {"ms": (470.0, 530.0)}, None, [SNAP_3S], [peak], eps=1, grid_only=True
    )
    assert g.fractions()["feasible"] == 1.0


def test_segments_judged_between_grid_times() -> None:
    r = Peak("y", 1.0)
    lo, hi = np.full(4, -0.5), np.full(4, 0.9)
    assert r.verdict(T, lo, hi) == MET  # the grid alone
    assert r.verdict(T, lo, hi, np.full(3, -0.5), np.array([0.9, 1.2, 0.9])) == UNDETERMINED
    assert r.verdict(T, lo, hi, np.full(3, -0.5), np.full(3, 0.95)) == MET
    # A window inside one step holds no grid time, and is judged by its segment.
    inside = Peak("y", 1.0, during=(1.2, 1.4))
    assert inside.verdict(T, lo, hi, np.full(3, -0.5), np.array([5.0, 0.95, 5.0])) == MET
    assert inside.verdict(T, lo, hi, np.full(3, -0.5), np.array([5.0, 1.5, 5.0])) == UNDETERMINED
    # A band between grid times runs linearly: the stricter end is what a bound must meet.
    band = Band("y", hi=np.array([1.0, 2.0, 2.0, 2.0]))
    segs_lo = np.zeros(3)
    assert band.verdict(T, lo, hi, segs_lo, np.array([1.5, 1.9, 1.9])) == UNDETERMINED
    assert band.verdict(T, lo, hi, segs_lo, np.array([0.99, 1.9, 1.9])) == MET
    assert band.holds(np.array([0.5]), np.array([1.5]), T)
    assert not band.holds(np.array([0.5]), np.array([1.6]), T)


@pytest.mark.parametrize(
    "req",
    [Peak("z_s", 1e-6, during=(5.0, 6.0)), Settles("z_s", within=0.01, by=50.0)],
    ids=["peak", "settles"],
)
def test_a_window_outside_the_scenario_is_an_error(req: object) -> None:
    short = Scenario(x0=SNAP, times=np.linspace(0.0, 1.0, 11))
    with pytest.raises(ValueError, match=r"requirements\[0\].*outside scenario"):
        pave(MacPherson, DESIGN, None, None, [short], [req], eps=1)  # type: ignore[list-item]


def test_a_window_without_grid_times_is_judged_as_it_is() -> None:
    # The 10 cm snap: z_s leaves 1 mm at once, so a window between two grid
    # times cannot be met; grid-only, with no time in it, it would be refused.
    coarse = Scenario(x0=SNAP, times=np.linspace(0.0, 1.0, 3))
    req = Peak("z_s", 1e-3, during=(0.1, 0.2))
    p = pave(MacPherson, DESIGN, None, None, [coarse], [req], eps=1 / 2)
    assert p.fractions()["feasible"] == 0.0
    with pytest.raises(ValueError, match="no time of scenario"):
        pave(MacPherson, DESIGN, None, None, [coarse], [req], eps=1, grid_only=True)


def test_realised_tolerance_is_rounded_outward() -> None:
    from fractions import Fraction

    problem = _problem(
        MacPherson, {"cp": (3100.0, 3200.0)}, None, {"cp": 0.007}, [SNAP_3S], REQS, None
    )
    ((lo, hi),) = problem.realised(np.array([[3100.0, 3200.0]])).values()
    tol = Fraction(0.007)
    assert Fraction(lo) <= Fraction(3100) * (1 - tol)
    assert Fraction(hi) >= Fraction(3200) * (1 + tol)
    assert Fraction(lo) > Fraction(3100) * (1 - tol) - Fraction(1, 2**40)


def test_a_box_one_float_wide_is_not_split_forever(monkeypatch: pytest.MonkeyPatch) -> None:
    import ivexpm.design as design
    from ivexpm.design import Memo

    # Every box undetermined: only the float resolution can stop the bisection.
    monkeypatch.setattr(design, "evaluate", lambda problem, box, memo=None: (UNDETERMINED, Memo()))
    monkeypatch.setattr(design, "MAX_BOXES", 1_000)
    a = 3000.0
    box = {"cp": (a, float(np.nextafter(np.nextafter(a, np.inf), np.inf)))}  # two floats wide
    p = pave(MacPherson, box, None, None, [SNAP_3S], REQS, eps=1e-300, workers=1)
    assert p.evaluated == 3 and p.fractions()["undetermined"] == 1.0


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"requirements": Peak("z_s", 1.0)}, TypeError, "requirements must be a list"),
        ({"scenarios": SNAP_3S}, TypeError, "scenarios must be a list"),
        ({"options": {"outputs": ["z_s"]}}, ValueError, r"options\['outputs'\]"),
        ({"options": {"nonsense": 1}}, ValueError, r"options\['nonsense'\]"),
        ({"scenarios": [SNAP_3S, SNAP_3S]}, ValueError, "scenarios\\[1\\] has the name"),
        ({"workers": 2.5}, TypeError, "workers must be an integer"),
        ({"workers": "4"}, TypeError, "workers must be an integer"),
        ({"workers": 0}, ValueError, "workers must be at least 1"),
        ({"requirements": [Band("z_s", hi=np.ones(5))]}, ValueError, r"Band.hi must .* \(61\)"),
    ],
)
def test_more_bad_pave_arguments_are_named(kwargs: dict, error: type, match: str) -> None:
    args = {"scenarios": [SNAP_3S], "requirements": REQS, **kwargs}
    with pytest.raises(error, match=match):
        pave(MacPherson, DESIGN, None, None, eps=1, **args)


@pytest.mark.parametrize(
    "during, error", [((1.0,), ValueError), (5.0, TypeError), ((1.0, 2.0, 3.0), ValueError)]
)
def test_a_bad_window_is_named(during: object, error: type) -> None:
    with pytest.raises(error, match="during must be a"):
        Peak("z_s", 1.0, during=during)  # type: ignore[arg-type]
