"""Issue 14's targets, measured in one run: tightness, excess, inner bounds, speed.

Run:  python benches/targets.py            (4-10 minutes on the 2-core VM, by its load)
      python benches/targets.py --quick    (201 times, 100 random samples: a smoke run)
      python benches/targets.py --full     (1001 times for every run, also the
                                            max_pieces=256 rows, which default to 401)
      options: --samples N (random points per case, default 400), --polish N
      (entries polished per case, default 40), --rounds N (paired speed rounds)

It prints three things, in markdown:

1. One row per run (a system, its box, its input, the simulate settings): the
   wall time of ``simulate``, the misses (sampled states outside [lo, hi],
   then how many of them stay outside when solved again in 40 digits with
   mpmath: the stepped scipy solutions drift by up to ~1e-12, which shows
   where an envelope is that tight; only a confirmed miss is a bug),
   the worst width ratio against the sampled hull and against that hull
   joined with the envelope's certified inner bound, the worst excess, the
   certified outer/inner ratio, and how the inner bound compares with the
   outer bound and with the sampled hull.
2. The speed pairing for the paper box: ivexpm against a 1000-sample scipy
   Monte Carlo, timed back to back.
3. The target table: each target of issue 14, the figure measured, and
   "met" or "missed". Nothing is asserted.

The reference for each run is sampled: the box's vertices and uniform random
points, each solved with scipy (exp(A h) once per point, then steps on the
uniform grid). That hull lies inside the true range, and so does the
certified inner bound, so their join is still inside it: ratios and excesses
against either are upper bounds of the true overestimation. Before the
figures are taken, the hull is widened by a local optimisation (L-BFGS-B
over the box) at the entries where the envelope looks loosest against it.

Definitions, per state: the peak is the largest |x| the joined hull reaches
over the run; a (time, state) point is "compared" where the joined hull is
wider than 1e-3 of the peak (and t > 0); the excess at a point is
max(hi - hull_hi, hull_lo - lo) / peak, over every t > 0.

The thread count is the machine's default (RAYON_NUM_THREADS is left as set).
"""

from __future__ import annotations

import argparse
import itertools
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import mpmath
import numpy as np
from scipy.linalg import expm as scipy_expm
from scipy.optimize import minimize

from ivexpm import IntervalMatrix, MacPherson, expm, simulate
from ivexpm.inputs import SNAP, Sine, augment
from ivexpm.models import DEFAULTS, PAPER_UNCERTAINTY
from ivexpm.tight import function_family

HARMONIC = Sine(0.02, 10.0)
FLOOR = 1e-3  # share of the peak below which a hull width is not compared
FULL_TIMES = 1001  # the grid the timing targets are stated for
RECHECK = 400  # sampled misses solved again in 40 digits, per run

# --------------------------------------------------------------------------
# The systems


@dataclass
class Case:
    """A system to simulate and the float model the reference samples."""

    label: str
    system: Any  # what simulate() takes
    lows: np.ndarray
    highs: np.ndarray
    # Parameters (S, d) -> augmented float system matrices (S, N, N).
    matrices: Callable[[np.ndarray], np.ndarray]
    x_aug: np.ndarray  # augmented initial state
    n: int  # states reported by simulate
    x0: Any
    road: Any
    span: float  # the grid is [0, span]
    # Parameters (d,) -> the augmented matrix in mpmath, to confirm a miss.
    mp_matrix: Callable[[np.ndarray], Any] | None = None


def relative_box(radius: float) -> MacPherson:
    """The five physical parameters of the paper at +-radius around the defaults."""
    return MacPherson(
        **{n: (DEFAULTS[n] * (1 - radius), DEFAULTS[n] * (1 + radius)) for n in PAPER_UNCERTAINTY}
    )


def ten_times_paper() -> MacPherson:
    """The paper's relative radii, each times ten."""
    return MacPherson(
        **{
            n: (DEFAULTS[n] * (1 - 10 * r), DEFAULTS[n] * (1 + 10 * r))
            for n, r in PAPER_UNCERTAINTY.items()
        }
    )


def suspension(label: str, model: MacPherson, x0: Any, road: Any) -> Case:
    names = list(model.uncertain)
    lows = np.array([model.uncertain[k][0] for k in names])
    highs = np.array([model.uncertain[k][1] for k in names])
    x = np.zeros(4) if x0 is None else np.asarray(x0, dtype=np.float64)

    def matrices(P: np.ndarray) -> np.ndarray:
        A, B = model.point_matrices({k: P[:, j] for j, k in enumerate(names)})
        M, _, _ = augment(A, A, B, B, x, road)
        return np.asarray(M)

    _, _, x_aug = augment(
        np.zeros((4, 4)), np.zeros((4, 4)), np.zeros((4, 1)), np.zeros((4, 1)), x, road
    )

    def mp_matrix(p: np.ndarray) -> Any:
        return mpmath.matrix(matrices(p[None])[0].tolist())

    return Case(
        label, model, lows, highs, matrices, np.asarray(x_aug), 4, x0, road, 10.0, mp_matrix
    )


def family(
    label: str,
    f: Callable[[Sequence[Any]], Any],
    lows: Sequence[float],
    highs: Sequence[float],
    *,
    x0: Sequence[float] | None = None,
    B: Sequence[float] | None = None,
    road: Any = None,
    span: float = 10.0,
) -> Case:
    """A user family A(p) = f(p); with a road, x' = A(p) x + B u for a constant B."""
    lo = np.asarray(lows, dtype=np.float64)
    hi = np.asarray(highs, dtype=np.float64)
    fam = function_family(f, lo, hi)
    n = fam.box.shape[-1]
    x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=np.float64)
    b = np.zeros((n, 1)) if B is None else np.asarray(B, dtype=np.float64).reshape(n, 1)
    system = fam if road is None else (fam, b[:, 0])

    def evaluate(P: np.ndarray) -> np.ndarray:
        # f uses + - * / only, so it runs on arrays of parameter values too.
        cells = f([P[:, j] for j in range(P.shape[1])])
        A = np.empty((P.shape[0], n, n))
        for i in range(n):
            for j in range(n):
                A[:, i, j] = np.broadcast_to(np.asarray(cells[i][j], dtype=np.float64), P.shape[0])
        return A

    def matrices(P: np.ndarray) -> np.ndarray:
        A = evaluate(P)
        M, _, _ = augment(A, A, b[None], b[None], x, road)
        return np.asarray(M)

    _, _, x_aug = augment(np.zeros((n, n)), np.zeros((n, n)), b, b, x, road)

    def mp_matrix(p: np.ndarray) -> Any:
        # f evaluated on the parameters in 40 digits, then augmented by hand.
        cells = f([mpmath.mpf(float(v)) for v in p])
        N = len(x_aug)
        M = mpmath.zeros(N, N)
        for i in range(n):
            for j in range(n):
                M[i, j] = mpmath.mpf(cells[i][j])
        if road is not None:
            W, _ = road.dynamics()
            for i in range(n):
                M[i, n] = mpmath.mpf(float(b[i, 0]))
            for i, j in np.ndindex(W.shape):
                M[n + i, n + j] = mpmath.mpf(float(W[i, j]))
        return M

    return Case(label, system, lo, hi, matrices, np.asarray(x_aug), n, x0, road, span, mp_matrix)


def around(nominal: Sequence[float], radius: float) -> tuple[list[float], list[float]]:
    nom = np.asarray(nominal, dtype=np.float64)
    return list(nom * (1 - radius)), list(nom * (1 + radius))


def quarter_car(p: Sequence[Any]) -> Any:
    """Two-mass quarter car: body ms on spring ks and damper cs over a wheel mu
    on its tyre kt. States: body and wheel positions, then velocities."""
    ms, mu, ks, kt, cs = p
    return [
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [-ks / ms, ks / ms, -cs / ms, cs / ms],
        [ks / mu, -(ks + kt) / mu, cs / mu, -cs / mu],
    ]


def mass_chain(p: Sequence[Any]) -> Any:
    """Three masses in a row, the first tied to a wall: springs k1-k3 and
    dampers c1-c3 between neighbours, the middle mass m2 uncertain too."""
    k1, k2, k3, c1, c2, c3, m2 = p
    m1, m3 = 1.0, 1.5
    z = 0.0
    return [
        [z, z, z, 1.0, z, z],
        [z, z, z, z, 1.0, z],
        [z, z, z, z, z, 1.0],
        [-(k1 + k2) / m1, k2 / m1, z, -(c1 + c2) / m1, c2 / m1, z],
        [k2 / m2, -(k2 + k3) / m2, k3 / m2, c2 / m2, -(c2 + c3) / m2, c3 / m2],
        [z, k3 / m3, -k3 / m3, z, c3 / m3, -c3 / m3],
    ]


def oscillator(p: Sequence[Any]) -> Any:
    """Unit mass on a spring k with damping c."""
    k, c = p
    return [[0.0, 1.0], [-k, -c]]


def thermal(p: Sequence[Any]) -> Any:
    """Three thermal capacities C1-C3 in a chain of resistances (R12, R23), the
    first linked to the ambient through R1. The ambient temperature is the
    fourth state, constant: starting it at 1 makes a unit step."""
    R1, R12, R23, C1, C2, C3 = p
    z = 0.0
    return [
        [(-1.0 / R1 - 1.0 / R12) / C1, 1.0 / (R12 * C1), z, 1.0 / (R1 * C1)],
        [1.0 / (R12 * C2), (-1.0 / R12 - 1.0 / R23) / C2, 1.0 / (R23 * C2), z],
        [z, 1.0 / (R23 * C3), -1.0 / (R23 * C3), z],
        [z, z, z, z],
    ]


def rlc(p: Sequence[Any]) -> Any:
    """Series RLC circuit switched onto a 1 V source (the third state, constant):
    the capacitor voltage and the inductor current."""
    R, L, C = p
    return [[0.0, 1.0 / C, 0.0], [-1.0 / L, -R / L, 1.0 / L], [0.0, 0.0, 0.0]]


def families() -> list[Case]:
    return [
        family(
            "quarter car, 2 masses, 5 params +-10 %, body drop",
            quarter_car,
            *around([300.0, 40.0, 16_000.0, 160_000.0, 1_200.0], 0.10),
            x0=[0.05, 0.0, 0.0, 0.0],
            span=5.0,
        ),
        family(
            "mass chain, 6 states, 7 params +-2 %, end mass pulled",
            mass_chain,
            *around([10.0, 8.0, 6.0, 0.3, 0.2, 0.25, 1.2], 0.02),
            x0=[0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
        ),
        family(
            "oscillator, k +-20 %, c +-30 %, forced 0.5 sin 2t",
            oscillator,
            [3.2, 0.7],
            [4.8, 1.3],
            B=[0.0, 1.0],
            road=Sine(0.5, 2.0),
        ),
        family(
            "thermal RC network, 3 nodes, 6 params +-5 %, ambient step",
            thermal,
            *around([0.5, 1.0, 2.0, 1.0, 2.0, 1.5], 0.05),
            x0=[0.0, 0.0, 0.0, 1.0],
        ),
        family(
            "series RLC, R L C +-10 %, 1 V step",
            rlc,
            *around([0.5, 1.0, 0.25], 0.10),
            x0=[0.0, 0.0, 1.0],
        ),
    ]


# --------------------------------------------------------------------------
# The sampled reference


def box_points(case: Case, count: int, seed: int = 0) -> np.ndarray:
    """The box's vertices followed by ``count`` uniform random points, (S, d)."""
    d = case.lows.size
    unit = np.array(list(itertools.product((0.0, 1.0), repeat=d))).reshape(-1, d)
    unit = np.concatenate([unit, np.random.default_rng(seed).random((count, d))])
    return np.clip(case.lows + unit * (case.highs - case.lows), case.lows, case.highs)


def stepped(M: np.ndarray, x0: np.ndarray, times: np.ndarray) -> np.ndarray:
    """exp(M t_k) x0 on a uniform grid from 0 for each M (S, N, N): one scipy
    exponential of M h per matrix, then one product per step; (S, k, N)."""
    E = scipy_expm(M * (times[1] - times[0]))
    X = np.empty((M.shape[0], times.size, M.shape[-1]))
    X[:, 0] = x0
    for k in range(1, times.size):
        X[:, k] = np.einsum("sij,sj->si", E, X[:, k - 1])
    return X


def point_state(case: Case, p: np.ndarray, t: float, i: int) -> float:
    """x_i(t) at one parameter point, by one scipy exponential."""
    return float((scipy_expm(case.matrices(p[None])[0] * t) @ case.x_aug)[i])


def polish(
    case: Case,
    P: np.ndarray,
    X: np.ndarray,
    times: np.ndarray,
    entries: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> list[tuple[np.ndarray, int, int, float]]:
    """Widens the hull (lo, hi) in place at ``entries`` (flat indices of (k, n)):
    from the best sample each way, L-BFGS-B over the box in unit coordinates.
    Returns the points found, (p, k, i, value), to be checked as samples too."""
    span = case.highs - case.lows
    start = (P - case.lows) / np.where(span > 0, span, 1.0)

    def objective(u: np.ndarray, sign: float, t: float, i: int, scale: float) -> float:
        p = case.lows + span * np.clip(u, 0.0, 1.0)
        return sign * point_state(case, p, t, i) / scale

    found = []
    for flat in entries:
        k, i = np.unravel_index(int(flat), lo.shape)
        t = float(times[k])
        size = max(abs(float(lo[k, i])), abs(float(hi[k, i])))
        scale = max(float(hi[k, i] - lo[k, i]), 1e-9 * size, 1e-300)
        for sign in (1.0, -1.0):
            u0 = start[int(np.argmin(sign * X[:, k, i]))]
            res = minimize(
                objective,
                u0,
                args=(sign, t, int(i), scale),
                method="L-BFGS-B",
                bounds=[(0.0, 1.0)] * len(u0),
            )
            p = np.clip(case.lows + span * np.clip(res.x, 0.0, 1.0), case.lows, case.highs)
            value = point_state(case, p, t, i)
            lo[k, i] = min(lo[k, i], value)
            hi[k, i] = max(hi[k, i], value)
            found.append((p, int(k), int(i), value))
    return found


def confirm(case: Case, p: np.ndarray, t: float, i: int) -> float:
    """x_i(t) at p in 40 digits (mpmath), for a sampled miss."""
    if case.mp_matrix is None:
        return float("nan")
    with mpmath.workdps(40):
        M = case.mp_matrix(p) * mpmath.mpf(float(t))
        x = mpmath.expm(M) * mpmath.matrix([float(v) for v in case.x_aug])
        return float(x[i])


# --------------------------------------------------------------------------
# One run


@dataclass
class Run:
    label: str
    settings: str
    times: int
    seconds: float
    samples: int
    misses: int  # scipy values outside [lo, hi]
    confirmed: int  # of those, still outside when solved in 40 digits
    miss_notes: list[str] = field(default_factory=list)
    ratio_hull: float = float("nan")  # worst width / polished sampled hull width
    ratio_join: float = float("nan")  # worst width / width of hull joined with inner
    excess_hull: float = float("nan")  # worst excess over the polished hull, share of peak
    excess_join: float = float("nan")
    certified: float = float("nan")  # worst outer / inner width (inner width > 1e-3 peak)
    inner_outside: int = 0  # points where a non-empty inner bound leaves [lo, hi]
    inner_cover: float = float("nan")  # smallest inner width / sampled hull width
    inner_cover_share: float = float("nan")  # share of compared points at >= 0.99
    compared: int = 0
    nonfinite: int = 0  # NaN or infinite bounds in the envelope


def measure(
    case: Case, settings: str, kwargs: dict[str, Any], count: int, samples: int, polished: int
) -> Run:
    times = np.linspace(0.0, case.span, count)
    t0 = time.perf_counter()
    env = simulate(case.system, times, x0=case.x0, road=case.road, **kwargs)
    seconds = time.perf_counter() - t0

    P = box_points(case, samples)
    X = stepped(case.matrices(P), case.x_aug, times)[..., : case.n]
    lo, hi = env.lo, env.hi
    hull_lo, hull_hi = X.min(axis=0), X.max(axis=0)
    ilo, ihi = env.inner_lo, env.inner_hi
    assert ilo is not None and ihi is not None
    filled = ilo <= ihi  # where the inner bound is not empty
    later = (times > 0)[:, None]

    def joined(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        jlo = np.where(filled, np.minimum(a, ilo), a)
        jhi = np.where(filled, np.maximum(b, ihi), b)
        peak = np.maximum(np.abs(jlo), np.abs(jhi)).max(axis=0)
        return jlo, jhi, peak

    # Polish where the envelope looks loosest: the largest width ratios, and
    # the largest excesses (each in units the targets use).
    _, _, peak = joined(hull_lo, hull_hi)
    keep = ((hull_hi - hull_lo) > FLOOR * peak) & later
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(keep, env.width / np.where(keep, hull_hi - hull_lo, 1.0), 0.0)
    over = np.where(later, np.maximum(hi - hull_hi, hull_lo - lo) / peak, 0.0)
    worst = np.argsort(ratio.ravel())[::-1][:polished]
    worst_excess = np.argsort(over.ravel())[::-1][: max(polished // 2, 1)]
    entries = np.unique(np.concatenate([worst, worst_excess]))
    found = polish(case, P, X, times, entries, hull_lo, hull_hi) if polished > 0 else []

    # Misses: sampled values, then polished optima, outside the envelope. The
    # stepped scipy solutions carry rounding of their own (up to ~1e-12 after
    # a thousand steps), so each miss is solved again in 40 digits; a miss
    # that survives is a bug. Beyond RECHECK of them, the rest count as bugs.
    out = ~((lo <= X) & (X <= hi))  # a NaN bound counts as a miss
    suspects = [(P[s], int(k), int(i), float(X[s, k, i])) for s, k, i in np.argwhere(out)]
    suspects += [f for f in found if not lo[f[1], f[2]] <= f[3] <= hi[f[1], f[2]]]
    confirmed, notes = max(len(suspects) - RECHECK, 0), []
    for p, k, i, value in suspects[:RECHECK]:
        exact = confirm(case, p, float(times[k]), i)
        if not lo[k, i] <= exact <= hi[k, i]:
            confirmed += 1
            if len(notes) < 5:
                notes.append(
                    f"p={p.tolist()} t={times[k]!r} state {i}: scipy {value!r},"
                    f" mpmath {exact!r}, envelope [{lo[k, i]!r}, {hi[k, i]!r}]"
                )
    if suspects:
        gap = max(max(lo[k, i] - v, v - hi[k, i]) for _, k, i, v in suspects)
        notes.append(
            f"{len(suspects)} scipy values outside, by up to {gap:.3g};"
            f" {min(len(suspects), RECHECK)} rechecked in 40 digits, {confirmed} confirmed"
            + (
                f" (the {len(suspects) - RECHECK} not rechecked count as confirmed)"
                if len(suspects) > RECHECK
                else ""
            )
        )

    jlo, jhi, peak = joined(hull_lo, hull_hi)
    keep = ((jhi - jlo) > FLOOR * peak) & later
    run = Run(case.label, settings, count, seconds, P.shape[0], len(suspects), confirmed, notes)
    run.compared = int(keep.sum())
    run.nonfinite = int((~np.isfinite(lo)).sum() + (~np.isfinite(hi)).sum())
    if keep.any():
        run.ratio_hull = float((env.width[keep] / (hull_hi - hull_lo)[keep]).max())
        run.ratio_join = float((env.width[keep] / (jhi - jlo)[keep]).max())
        cover = np.maximum(ihi - ilo, 0.0)[keep] / (hull_hi - hull_lo)[keep]
        run.inner_cover = float(cover.min())
        run.inner_cover_share = float(np.mean(cover >= 0.99))
    run.excess_hull = float((np.maximum(hi - hull_hi, hull_lo - lo) / peak)[later[:, 0]].max())
    run.excess_join = float((np.maximum(hi - jhi, jlo - lo) / peak)[later[:, 0]].max())
    inner_peak = np.maximum(np.abs(ilo), np.abs(ihi)).max(axis=0)
    weighs = env.inner_width > FLOOR * inner_peak
    if weighs.any():
        run.certified = float(env.tightness()[weighs].max())
    run.inner_outside = int((filled & ((ilo < lo) | (ihi > hi))).sum())
    return run


# --------------------------------------------------------------------------
# Speed: the paper box against a scipy Monte Carlo


def monte_carlo(model: MacPherson, times: np.ndarray, count: int, seed: int) -> np.ndarray:
    """``count`` trajectories (the 2^d vertices and random points) of the passive
    snap, by scipy: exp(A h) once per sample, then one product per time step."""
    case = suspension("", model, SNAP, None)
    P = box_points(case, count - 2**case.lows.size, seed)
    return stepped(case.matrices(P), case.x_aug, times)


def speed(rounds: int) -> tuple[list[float], list[float]]:
    """(ours, Monte Carlo) wall times in seconds, paired round by round after a
    warm-up: the host's speed drifts, so each ratio uses two neighbouring timings."""
    model = MacPherson.paper_uncertain()
    times = np.linspace(0.0, 10.0, FULL_TIMES)
    simulate(model, times, x0=SNAP)
    monte_carlo(model, times, 1000, 0)
    ours, mc = [], []
    for r in range(rounds):
        t0 = time.perf_counter()
        simulate(model, times, x0=SNAP)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        monte_carlo(model, times, 1000, r)
        mc.append(time.perf_counter() - t0)
    return ours, mc


# --------------------------------------------------------------------------
# Report


def point_precision(exact_floats: bool = True) -> tuple[float, float]:
    """The relative width of the paper's nominal A at t = 10 s, where ||A t|| is
    about 2e5: of the matrix (widest entry over the largest) and of the snap's
    state (widest over the largest |x|). With ``exact_floats`` A is the float
    matrix nearest the model's; else the model's own enclosure of A, whose
    rounding-sized width the exponential carries along."""
    A = MacPherson.paper().state_space().A
    E = expm(IntervalMatrix(A.mid) if exact_floats else A, 10.0)
    x = E @ IntervalMatrix(np.asarray(SNAP, dtype=float)[:, None])
    return float(E.wid.max() / np.abs(E.mid).max()), float(x.wid.max() / np.abs(x.mid).max())


def fmt(x: float, digits: int = 4) -> str:
    if np.isnan(x):
        return "-"
    if np.isinf(x):
        return "inf"
    return f"{x:.{digits}g}"


def pct(x: float) -> str:
    return "-" if np.isnan(x) else f"{100 * x:.3g} %"


def print_run(run: Run) -> None:
    print(
        f"| {run.label} | {run.settings} | {run.times} | {run.seconds:.2f} s | {run.samples}"
        f" | {run.misses} / {run.confirmed} | {fmt(run.ratio_hull)} | {fmt(run.ratio_join)}"
        f" | {pct(run.excess_hull)} | {pct(run.excess_join)} | {fmt(run.certified)}"
        f" | {run.inner_outside} | {fmt(run.inner_cover)} | {pct(run.inner_cover_share)} |",
        flush=True,
    )
    for note in run.miss_notes:
        print(f"|   misses: {note} |", flush=True)
    if run.nonfinite:
        print(f"|   ANOMALY: {run.nonfinite} non-finite bounds |", flush=True)


def verdict(ok: bool) -> str:
    return "met" if ok else "**missed**"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="201 times, 100 samples, 10 polished")
    mode.add_argument("--full", action="store_true", help="1001 times for every run")
    parser.add_argument("--samples", type=int, default=None, help="random points per case")
    parser.add_argument("--polish", type=int, default=None, help="entries polished per case")
    parser.add_argument("--rounds", type=int, default=None, help="paired speed rounds")
    args = parser.parse_args()
    base = 201 if args.quick else FULL_TIMES
    wide = FULL_TIMES if args.full else (201 if args.quick else 401)
    samples = args.samples if args.samples is not None else (100 if args.quick else 400)
    polished = args.polish if args.polish is not None else (10 if args.quick else 40)
    rounds = args.rounds if args.rounds is not None else (3 if args.quick else 5)

    started = time.perf_counter()
    threads = os.environ.get("RAYON_NUM_THREADS", f"unset (default, {os.cpu_count()} cpus)")
    print("# Issue 14 targets\n")
    print(
        f"grid: {base} times (max_pieces=256 rows: {wide}); reference: vertices + {samples}"
        f" random points, {polished} + {max(polished // 2, 1)} entries polished;"
        f" RAYON_NUM_THREADS {threads}\n"
    )
    print(
        "| case | settings | times | simulate | samples | misses: scipy / 40 digits | width / hull"
        " | width / (hull + inner) | excess / hull | excess / (hull + inner)"
        " | outer / inner | inner outside outer | inner / hull, min | inner >= 0.99 hull |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")

    default = ("default", {})
    bigger = ("max_pieces=256", {"max_pieces": 256})
    ten, twenty = relative_box(0.10), relative_box(0.20)
    plan: list[tuple[str, Case, tuple[str, dict[str, Any]], int]] = []
    for name, x0, road in (("snap", SNAP, None), ("harmonic", None, HARMONIC)):
        case = suspension(f"MacPherson +-10 %, {name}", ten, x0, road)
        plan += [("10", case, default, base), ("10", case, bigger, wide)]
    for name, x0, road in (("snap", SNAP, None), ("harmonic", None, HARMONIC)):
        plan.append(
            ("20", suspension(f"MacPherson +-20 %, {name}", twenty, x0, road), default, base)
        )
    for name, x0, road in (("snap", SNAP, None), ("harmonic", None, HARMONIC)):
        plan.append(
            (
                "10x",
                suspension(f"10x paper box, {name}", ten_times_paper(), x0, road),
                default,
                base,
            )
        )
    paper_cases = (
        ("paper box, passive snap", MacPherson.paper_uncertain(), SNAP, None),
        ("paper box, passive harmonic", MacPherson.paper_uncertain(), None, HARMONIC),
        ("paper box, skyhook snap", MacPherson.paper_active(uncertain=True), SNAP, None),
        ("paper box, skyhook harmonic", MacPherson.paper_active(uncertain=True), None, HARMONIC),
    )
    for label, model, x0, road in paper_cases:
        plan.append(("paper", suspension(label, model, x0, road), default, base))
    for case in families():
        plan.append(("family", case, default, base))

    runs: list[tuple[str, Run]] = []
    for group, case, (settings, kwargs), count in plan:
        run = measure(case, settings, kwargs, count, samples, polished)
        print_run(run)
        runs.append((group, run))

    ours, mc = speed(rounds)
    pair = [m / o for o, m in zip(ours, mc)]
    print(f"\n## Speed: paper box, passive snap, {FULL_TIMES} times ({rounds} paired rounds)\n")
    print(f"ivexpm simulate (default): {', '.join(f'{1e3 * t:.0f}' for t in ours)} ms")
    print(f"scipy Monte Carlo, 1000 samples: {', '.join(f'{1e3 * t:.0f}' for t in mc)} ms")
    print(f"Monte Carlo / ivexpm per round: {', '.join(f'{r:.2f}' for r in pair)}\n")

    matrix_width, state_width = point_precision()
    enclosed = point_precision(exact_floats=False)
    print(
        "## Point matrix: the paper's nominal A at t = 10 s\n\n"
        f"relative width: matrix {matrix_width:.2g}, snap state {state_width:.2g};"
        f" from the model's enclosure of A: {enclosed[0]:.2g} and {enclosed[1]:.2g}\n"
    )

    print("## Targets\n")
    print("| target | case | measured | goal | result |")
    print("|---|---|---|---|---|")

    tally = {True: 0, False: 0}

    def row(target: str, case: str, measured: str, goal: str, ok: bool, note: str = "") -> None:
        tally[ok] += 1
        print(f"| {target} | {case} | {measured} | {goal} | {verdict(ok)}{note} |")

    row(
        "point matrix: relative width",
        "paper nominal A, t = 10 s",
        f"{matrix_width:.2g} (state {state_width:.2g})",
        "<= 1e-12",
        max(matrix_width, state_width) <= 1e-12,
    )

    def miss_row(target: str, case: str, run: Run) -> None:
        measured = f"{run.confirmed}" + (
            f" ({run.misses} scipy values outside, not confirmed in 40 digits)"
            if run.misses > run.confirmed
            else ""
        )
        row(target, case, measured, "0", run.confirmed == 0)

    def limit_row(target: str, run: Run, limit: float, kind: str) -> None:
        """A ratio or excess target, against the hull and against hull + inner."""
        show = fmt if kind == "ratio" else pct
        hull, join = getattr(run, f"{kind}_hull"), getattr(run, f"{kind}_join")
        note = " (met against hull + inner)" if not hull <= limit and join <= limit else ""
        row(
            target,
            f"{run.label}, {run.settings}",
            f"{show(hull)} (hull + inner {show(join)})",
            f"<= {limit}" if kind == "ratio" else f"<= {pct(limit)}",
            bool(hull <= limit),
            note,
        )

    def ratio_row(target: str, run: Run, limit: float) -> None:
        limit_row(target, run, limit, "ratio")

    def excess_row(target: str, run: Run, limit: float) -> None:
        limit_row(target, run, limit, "excess")

    def time_row(target: str, run: Run, limit: float) -> None:
        case = f"{run.label}, {run.settings}"
        if run.times != FULL_TIMES:
            print(
                f"| {target} | {case} | {run.seconds:.2f} s at {run.times} times | <= {limit:g} s"
                f" at {FULL_TIMES} | n/a (grid) |"
            )
            return
        row(target, case, f"{run.seconds:.2f} s", f"<= {limit:g} s", run.seconds <= limit)

    for group, run in runs:
        if group == "10":
            ratio_row("+-10 %: width / hull", run, 1.05)
            excess_row("+-10 %: excess", run, 0.01)
            time_row("+-10 %: time", run, 5.0)
        elif group == "20":
            excess_row("+-20 %: excess", run, 0.10)
            time_row("+-20 %: time", run, 10.0)
        elif group == "10x":
            ratio_row("10x box: width / hull", run, 1.10)
        elif group == "paper":
            ratio_row("paper box: width / polished hull", run, 1.01)
        elif group == "family":
            case = f"{run.label}, {run.settings}"
            miss_row("family: misses", case, run)
            ratio_row("family: width / hull", run, 1.10)
            time_row("family: time", run, 5.0)
    median_ours = float(np.median(ours))
    median_pair = float(np.median(pair))
    row(
        "paper passive snap: Monte Carlo / ivexpm",
        "1000 samples vs default simulate",
        f"{median_pair:.2f}x (median of {rounds} pairs)",
        ">= 10x",
        median_pair >= 10,
    )
    row(
        "paper passive snap: ivexpm time",
        f"{FULL_TIMES} times",
        f"{1e3 * median_ours:.0f} ms (median)",
        "<= 60 ms",
        median_ours <= 0.060,
    )
    for group, run in runs:
        case = f"{run.label}, {run.settings}"
        if group != "family":  # the families' rows above have it
            miss_row("0 misses", case, run)
        row(
            "inner inside outer",
            case,
            f"{run.inner_outside} points outside",
            "0",
            run.inner_outside == 0,
        )
        row(
            "inner width / hull width",
            case,
            f"min {fmt(run.inner_cover)} ({pct(run.inner_cover_share)} of {run.compared} points"
            " >= 0.99)",
            ">= 0.99",
            bool(run.inner_cover >= 0.99),
        )
    print(f"\n{tally[True]} met, {tally[False]} missed (rows marked n/a are not counted)")
    print(f"total run time: {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
