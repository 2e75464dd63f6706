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
    Peak,
    Scenario,
    Settles,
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


def _meets(cp: float, ms: float) -> bool:
    """Every requirement, for one point design, by scipy's expm."""
    model = MacPherson.paper()
    A, B = model.point_matrices({"cp": np.array([cp]), "ms": np.array([ms])})
    Aa, _, x = augment(A[0], A[0], B[0], B[0], np.array(SNAP), None)
    X = np.array([expm(Aa * t) @ x for t in SNAP_3S.times])  # type: ignore[union-attr]
    travel = model.output_rows()["susp_travel"][0][2] * X[:, 2]
    t = np.asarray(SNAP_3S.times)
    return REQS[0].holds(t, X[:, 0]) and REQS[1].holds(t, travel)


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


def test_dask_gives_the_same_paving(paving: object) -> None:
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = pave(
            MacPherson, DESIGN, UNCERTAIN, TOLERANCE, [SNAP_3S], REQS, eps=1 / 16, client=client
        )
    for name in ("feasible", "infeasible", "undetermined"):
        assert np.array_equal(getattr(on_dask, name), getattr(paving, name)), name
    assert on_dask.evaluated == paving.evaluated  # type: ignore[attr-defined]
