"""The anytime refinement: guaranteed whenever it stops, never wider than the
envelope it starts from, within tol when it may run, and a no-op on boxes that
are already tight."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

from ivexpm import MacPherson, simulate, tight
from ivexpm.inputs import SNAP
from ivexpm.models import DEFAULTS, PAPER_UNCERTAINTY
from ivexpm.refine import refine
from ivexpm.sampling import sample

mpmath.mp.dps = 40


def oscillator() -> tight.ParametricMatrix:
    # x'' + c x' + k x = 0, k in [2, 8] and c in [0.1, 1]: wide for the models.
    return tight.function_family(lambda p: [[0.0, 1.0], [-p[0], -p[1]]], [2.0, 0.1], [8.0, 1.0])


def exact_states(k: float, c: float, t: float) -> list[mpmath.mpf]:
    """x(t) for x(0) = (1, 0), at 40 digits."""
    A = mpmath.matrix([[0, 1], [-mpmath.mpf(k), -mpmath.mpf(c)]])
    E = mpmath.expm(A * mpmath.mpf(t))
    return [E[0, 0], E[1, 0]]


def test_refinement_reaches_tol_and_encloses_40_digit_solutions() -> None:
    t = np.linspace(0.0, 8.0, 21)
    x0 = np.array([1.0, 0.0])
    # Without the modal engine's bounds, which leave the refinement less to do.
    coarse = simulate(oscillator(), t, x0=x0, max_pieces=1, modal=False)
    env = simulate(oscillator(), t, x0=x0, tol=0.01, max_pieces=4096, modal=False)
    assert coarse.inner_lo is not None and env.inner_lo is not None
    assert (env.lo >= coarse.lo).all() and (env.hi <= coarse.hi).all()
    peak = np.maximum(np.abs(env.inner_lo), np.abs(env.inner_hi)).max(axis=0)
    excess = np.maximum(env.hi - env.inner_hi, env.inner_lo - env.lo) / peak
    assert excess.max() <= 0.01
    assert np.maximum(coarse.hi - coarse.inner_hi, coarse.inner_lo - coarse.lo).max() > 0.05
    rng = np.random.default_rng(3)
    points = [(2.0, 0.1), (8.0, 1.0), (2.0, 1.0), (8.0, 0.1)]
    points += [(2 + 6 * a, 0.1 + 0.9 * b) for a, b in rng.random((12, 2))]
    for k_idx in (4, 10, 20):
        for k, c in points:
            x = exact_states(k, c, float(t[k_idx]))
            for i in range(2):
                assert env.lo[k_idx, i] <= x[i] <= env.hi[k_idx, i]


def test_refine_stops_on_its_piece_budget_and_time_budget() -> None:
    fam = oscillator()
    t = np.linspace(0.0, 3.0, 16)
    x0 = np.array([1.0, 0.0])
    base = simulate(fam, t, x0=x0, max_pieces=1)
    assert base.inner_lo is not None and base.inner_hi is not None

    def bound(piece: tight.ParametricMatrix, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = tight.enclose(piece, ts, x0[:, None], taylor_levels=0, taylor_pieces=1)
        return lo[..., 0], hi[..., 0]

    args = (fam, t, x0, base.lo, base.hi, base.inner_lo, base.inner_hi, bound)
    lo, hi, _, _, info = refine(*args, tol=0.0, max_pieces=6)
    assert info.stopped == "pieces" and info.pieces <= 6 and info.enclosures > 0
    assert (lo >= base.lo).all() and (hi <= base.hi).all()
    lo, hi, _, _, info = refine(*args, tol=0.0, budget=0.0, max_pieces=100)
    assert info.stopped == "time" and info.enclosures == 0
    np.testing.assert_array_equal(lo, base.lo)
    np.testing.assert_array_equal(hi, base.hi)


def wide(rel: float) -> MacPherson:
    return MacPherson(
        **{n: (DEFAULTS[n] * (1 - rel), DEFAULTS[n] * (1 + rel)) for n in PAPER_UNCERTAINTY}
    )


def test_wide_suspension_box_is_refined_and_still_encloses_the_samples() -> None:
    m = wide(0.1)
    t = np.linspace(0.0, 2.0, 21)
    coarse = simulate(m, t, x0=SNAP, max_pieces=1, modal=False)
    env = simulate(m, t, x0=SNAP, max_pieces=12, modal=False)
    assert (env.lo >= coarse.lo).all() and (env.hi <= coarse.hi).all()
    assert env.width.sum() < 0.9 * coarse.width.sum()
    s = sample(m, t, x0=SNAP, n_random=100)
    assert env.contains(s.trajectories)
    assert env.inner_lo is not None and env.inner_hi is not None
    nonempty = env.inner_lo <= env.inner_hi
    assert (env.lo[nonempty] <= env.inner_lo[nonempty]).all()
    assert (env.inner_hi[nonempty] <= env.hi[nonempty]).all()


def test_refinement_shows_a_progress_bar(capsys: pytest.CaptureFixture[str]) -> None:
    t = np.linspace(0.0, 1.0, 11)
    simulate(wide(0.1), t, x0=SNAP, max_pieces=4, progress=True)
    assert "refine (pieces)" in capsys.readouterr().err


def test_paper_box_needs_no_refinement() -> None:
    m = MacPherson.paper_uncertain()
    t = np.linspace(0.0, 10.0, 101)
    assert simulate(m, t, x0=SNAP) == simulate(m, t, x0=SNAP, max_pieces=1)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"tol": -0.1}, ValueError, "tol must be a finite number >= 0"),
        ({"tol": "small"}, TypeError, "tol must be a real number"),
        ({"budget": -1.0}, ValueError, "budget must be"),
        ({"budget": True}, TypeError, "budget must be a real number"),
        ({"max_pieces": 0}, ValueError, "max_pieces must be at least 1"),
        ({"max_pieces": 2.0}, TypeError, "max_pieces"),
        ({"max_pieces": 10**6}, ValueError, "max_pieces must be at most"),
    ],
)
def test_refinement_arguments_are_checked(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        simulate(MacPherson.paper_uncertain(), [0.0, 1.0], x0=SNAP, **kwargs)
