"""Tightness of the envelopes against the Monte Carlo hull, and speed, in one run.

Run:  python benches/tightness.py [--samples 2000] [--polish 60] [--quick]
      (needs `pip install ".[plot]"`; python-flint is used when installed)

For every case it prints, per method, the worst ratio of envelope width to
sampled-hull width over all states and all times in (0, 10] s (where the hull
is wider than 1e-9 of the state's scale), the share of (time, state) points
within the target, and the wall time. The hull is the box's vertices plus
random points, solved with scipy; it is an inner approximation of the true
range, so these ratios are upper bounds of the true overestimation.

Where an extreme lies inside the box, random points in five dimensions miss
it: 200 of them by up to 1.4 % late in the passive transient (so no rigorous
enclosure could be within 1.01x of their hull there), hence 2000 by default.
For the tight method the run also polishes the hull at the worst entries
(--polish of them): a local optimisation (scipy's L-BFGS-B) of the state over
the box, from the best sample, can only widen the hull towards the true range.
The "polished" columns give the ratios against that hull, still upper bounds
of the true overestimation. Nothing is asserted: the figures go in the README.
"""

from __future__ import annotations

import argparse
import os
import time

# One core for the timings, as the target asks; set before rayon starts.
os.environ.setdefault("RAYON_NUM_THREADS", "1")

import sys  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import expm as scipy_expm  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

import ivexpm  # noqa: E402
from ivexpm import IntervalMatrix, MacPherson, expm, simulate  # noqa: E402
from ivexpm.inputs import SNAP, Sine, augment  # noqa: E402
from ivexpm.models import DEFAULTS, PAPER_UNCERTAINTY  # noqa: E402
from ivexpm.sampling import sample  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare import arb_mat, arb_widths, octave_expm, to_arb  # noqa: E402

HARMONIC = Sine(0.02, 10.0)


def wide_box() -> MacPherson:
    return MacPherson(
        **{
            n: (DEFAULTS[n] * (1 - 10 * r), DEFAULTS[n] * (1 + 10 * r))
            for n, r in PAPER_UNCERTAINTY.items()
        }
    )


CASES = [
    ("paper box, passive transient", MacPherson.paper_uncertain, SNAP, None, 1.01),
    ("paper box, passive harmonic", MacPherson.paper_uncertain, None, HARMONIC, 1.01),
    ("paper box, active transient", lambda: MacPherson.paper_active(True), SNAP, None, 1.01),
    ("paper box, active harmonic", lambda: MacPherson.paper_active(True), None, HARMONIC, 1.01),
    ("10x box, passive transient", wide_box, SNAP, None, 1.10),
    ("10x box, passive harmonic", wide_box, None, HARMONIC, 1.10),
]


def compared(smp: ivexpm.sampling.Samples) -> np.ndarray:
    """The (time, state) points compared: hull wider than 1e-9 of the state's scale."""
    lo, hi = smp.hull()
    scale = np.abs(smp.trajectories).max(axis=(0, 1))
    keep = (hi - lo) > 1e-9 * scale
    keep[0] = False  # t = 0: the envelope is x0 itself
    return keep


def ratios(env: ivexpm.Envelope, lo: np.ndarray, hi: np.ndarray, keep: np.ndarray) -> np.ndarray:
    return env.width[keep] / (hi - lo)[keep]


def polished(
    model: MacPherson,
    x0: object,
    road: object,
    smp: ivexpm.sampling.Samples,
    env: ivexpm.Envelope,
    count: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The sampled hull, widened at the ``count`` entries of the largest ratio by
    a local optimisation of the state over the box from the best sample. Each
    optimum is a value the system takes, so the hull stays an inner one."""
    lo, hi = (v.copy() for v in smp.hull())
    keep = compared(smp)
    ratio = np.where(keep, env.width / np.where(keep, hi - lo, 1.0), 0.0)
    names = list(model.uncertain)
    low = np.array([model.uncertain[n][0] for n in names])
    high = np.array([model.uncertain[n][1] for n in names])
    start = (np.stack([smp.parameters[n] for n in names], axis=1) - low) / (high - low)
    x = np.zeros(4) if x0 is None else np.asarray(x0, dtype=np.float64)

    def state(u: np.ndarray, t: float, i: int) -> float:
        p = low + (high - low) * np.clip(u, 0.0, 1.0)
        A, B = model.point_matrices({n: p[j] for j, n in enumerate(names)})
        M, _, xa = augment(A, A, B, B, x, road)  # type: ignore[arg-type]
        return float((scipy_expm(M * t) @ xa)[i])

    for flat in np.argsort(ratio.ravel())[::-1][:count]:
        k, i = np.unravel_index(flat, ratio.shape)
        t, scale = float(smp.times[k]), float(hi[k, i] - lo[k, i])
        for sign in (1.0, -1.0):
            u0 = start[np.argmin(sign * smp.trajectories[:, k, i])]
            res = minimize(
                lambda u, sign, t, i, scale: sign * state(u, t, i) / scale,
                u0,
                args=(sign, t, i, scale),
                method="L-BFGS-B",
                bounds=[(0.0, 1.0)] * len(names),
            )
            value = state(res.x, t, i)
            lo[k, i], hi[k, i] = min(lo[k, i], value), max(hi[k, i], value)
    return lo, hi


def suspension(samples: int, quick: bool, polish: int) -> None:
    methods: list[tuple[str, dict]] = [
        ("scaling_squaring", {"method": "scaling_squaring"}),
        ("tight (default)", {"method": "tight"}),
    ]
    if not quick:
        methods.append(("tight, first order", {"method": "tight", "second_order": False}))
    print("## Suspension envelopes: worst width / sampled hull over 1001 times, all states")
    print(f"(hull: vertices + {samples} random points, scipy; polished: the {polish} worst")
    print("entries' hull widened by a local optimisation over the box)\n")
    print(
        "| case | target | method | worst | share <= target | worst, polished"
        " | share, polished | time |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, make, x0, road, target in CASES:
        model = make()
        smp = sample(model, x0=x0, road=road, n_random=samples)
        keep = compared(smp)
        for name, kwargs in methods:
            t0 = time.perf_counter()
            env = simulate(model, x0=x0, road=road, **kwargs)
            dt = time.perf_counter() - t0
            assert env.contains(smp.trajectories), (label, name)  # a miss is a bug
            r = ratios(env, *smp.hull(), keep)
            worst = "inf" if not np.isfinite(r).all() else f"{r.max():.4g}"
            share = float(np.mean(r <= target))
            fine = ["", ""]
            if name == "tight (default)" and polish > 0:
                lo, hi = polished(model, x0, road, smp, env, polish)
                # The optima are states too: the envelope holds them.
                assert env.contains(np.stack([lo, hi])), (label, name)
                rp = ratios(env, lo, hi, keep)
                fine = [f"{rp.max():.4g}", f"{np.mean(rp <= target):.1%}"]
            print(
                f"| {label} | {target} | {name} | {worst} | {share:.1%} | {fine[0]} | {fine[1]}"
                f" | {dt:.2f} s |"
            )
    print()


def speed(rounds: int = 5) -> None:
    """The Monte Carlo and ours back to back, ``rounds`` times after a warm-up run:
    the host's speed drifts, so each ratio pairs two timings taken together."""
    model = MacPherson.paper_uncertain()
    configs = (("tight (default)", {}), ("tight, first order", {"second_order": False}))
    for _, kwargs in configs:  # warm-up: imports, caches
        simulate(model, x0=SNAP, **kwargs)
    times: dict[str, list[float]] = {"mc": []}
    ratios: dict[str, list[float]] = {}
    for _ in range(rounds):
        t0 = time.perf_counter()
        sample(model, x0=SNAP, n_random=1000 - 32)
        mc = time.perf_counter() - t0
        times["mc"].append(mc)
        for label, kwargs in configs:
            t0 = time.perf_counter()
            simulate(model, x0=SNAP, **kwargs)
            ours = time.perf_counter() - t0
            times.setdefault(label, []).append(ours)
            ratios.setdefault(label, []).append(mc / ours)
    print(f"## Speed: paper-box passive transient, 1001 times, one core ({rounds} paired rounds)")
    mc_ms = sorted(1e3 * t for t in times["mc"])
    print(f"scipy Monte Carlo of 1000 samples: {mc_ms[0]:.0f}-{mc_ms[-1]:.0f} ms")
    for label, _ in configs:
        ms = sorted(1e3 * t for t in times[label])
        r = float(np.median(ratios[label]))
        print(
            f"{label}: {ms[0]:.0f}-{ms[-1]:.0f} ms, median {np.median(ms):.0f} ms"
            f" (target <= 100 ms); MC / ours, median of the pairs = {r:.2f}x (target >= 10x)"
        )
    print()


def interval_matrices() -> None:
    print("## Interval-matrix expm: worst entry width / hull width")
    print("| case | hull | scaling_squaring | tight | python-flint | Octave interval |")
    print("|---|---|---|---|---|---|")
    a = np.array([-9.0, -7.0])
    paper = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
    paper_hull = np.array(
        [[np.ptp(np.exp(a)), 0.0], [np.ptp((np.exp(2) - np.exp(a)) / (2 - a)), 0.0]]
    )
    b = np.array([-3.0, -2.0])
    gn = IntervalMatrix([[0, 1], [0, -3]], [[0, 1], [0, -2]])
    gn_hull = np.array([[0.0, np.ptp((np.exp(b) - 1) / b)], [0.0, np.ptp(np.exp(b))]])
    cases = [
        ("§4 example, t = 1", paper, 1.0, paper_hull, "exact"),
        ("Goldsztejn-Neumaier, t = 1", gn, 1.0, gn_hull, "exact"),
    ]
    osc = IntervalMatrix([[0, 1], [-4.1, -1.1]], [[0, 1], [-3.9, -0.9]])
    rng = np.random.default_rng(0)
    pts = [(x, y) for x in (-4.1, -3.9) for y in (-1.1, -0.9)]
    pts += [(rng.uniform(-4.1, -3.9), rng.uniform(-1.1, -0.9)) for _ in range(2000)]
    for t in (1.0, 5.0, 20.0):
        S = np.array([scipy_expm(np.array([[0, 1], [x, y]]) * t) for x, y in pts])
        cases.append((f"damped oscillator, t = {t:g}", osc, t, np.ptp(S, axis=0), "sampled"))
    for label, A, t, hull, kind in cases:
        keep = hull > 0
        row = [label, kind]
        for method in ("scaling_squaring", "tight"):
            E = expm(A, t, method=method)
            row.append(f"{(E.wid[keep] / hull[keep]).max():.5g}")
        if arb_mat is not None:
            F = (to_arb(A.lo, A.hi) * t).exp()
            row.append(f"{(arb_widths(F, 2)[keep] / hull[keep]).max():.4g}")
        else:
            row.append("not installed")
        # Octave gets A t with its bounds multiplied in floating point (exact for t = 1).
        oct_result = octave_expm(A.lo * t, A.hi * t)
        if oct_result is None:
            row.append("not installed")
        else:
            olo, ohi, _ = oct_result
            row.append(f"{((ohi - olo)[keep] / hull[keep]).max():.4g}")
        print("| " + " | ".join(row) + " |")
    print()


def suspension_peers() -> None:
    """PEERS.md's measurement: exp(A t) x0 for the componentwise hull A of the paper box."""
    model = MacPherson.paper_uncertain()
    A = model.state_space().A
    times = np.array([0.1, 1.0, 2.0, 5.0, 10.0])
    smp = sample(model, np.concatenate([[0.0], times]), x0=SNAP, n_random=200)
    lo, hi = smp.hull()
    hull = (hi - lo)[1:, 0]
    tight = simulate(model, np.concatenate([[0.0], times]), x0=SNAP).width[1:, 0]
    plain = (expm(A, times) @ np.array(SNAP)).wid[:, 0]
    print("## Paper box, passive, z_s width / sampled hull at t = 0.1, 1, 2, 5, 10 s")
    print("| method | " + " | ".join(f"{t:g} s" for t in times) + " |")
    print("|---|" + "---|" * len(times))
    print("| tight | " + " | ".join(f"{v:.3g}" for v in tight / hull) + " |")
    print("| scaling_squaring | " + " | ".join(f"{v:.3g}" for v in plain / hull) + " |")
    if arb_mat is not None:
        x0 = to_arb(np.array(SNAP)[:, None], np.array(SNAP)[:, None])
        ratios = []
        for k, t in enumerate(times):
            z = ((to_arb(A.lo, A.hi) * float(t)).exp() * x0)[0, 0]
            ratios.append((float(z.upper()) - float(z.lower())) / hull[k])
        print("| python-flint arb_mat.exp | " + " | ".join(f"{v:.3g}" for v in ratios) + " |")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # The target asks for >= 200 random points; more bring the sampled hull
    # closer to the true range, where interior extremes lie (200 miss them by up
    # to 1.4 % late in the passive transient, 2000 by a few tenths of a percent).
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--quick", action="store_true", help="skip the first-order runs")
    parser.add_argument(
        "--polish", type=int, default=60, help="entries whose hull is polished, per case"
    )
    args = parser.parse_args()
    interval_matrices()
    suspension_peers()
    speed()
    suspension(args.samples, args.quick, args.polish)


if __name__ == "__main__":
    main()
