"""Verdicts over continuous time (issue 21), checked on a finer grid, in one run.

    python benches/continuous.py              # the three problems below
    python benches/continuous.py --fine 10 --designs 400

Each problem is paved twice, over continuous time (the default) and with
``grid_only=True``. Designs drawn in the feasible boxes are then simulated in
floating point at every vertex of their realised box (uncertain values x
manufacturing tolerance) and at random points, on a grid ``--fine`` times finer
than the scenario's, and every requirement is checked there. A design in a
feasible box that breaks one is a contradiction: the target is 0 for the
continuous verdicts. The grid-only pavings show what the old semantics let
through. Times are printed for both.
"""

from __future__ import annotations

import argparse
import itertools
import time
from typing import Any

import numpy as np

from ivexpm.design import Band, Peak, Scenario, Settles, pave
from ivexpm.inputs import SNAP, Sine
from ivexpm.models import MacPherson
from ivexpm.simulation import nominal_responses

README = {
    "design": {"cp": (500.0, 4000.0)},
    "uncertain": {"ms": (490.0, 510.0)},
    "tolerance": {"cp": 0.005},
    "scenarios": [Scenario(x0=SNAP, times=np.linspace(0.0, 3.0, 61))],
    "requirements": [Settles("z_s", within=0.004, by=2.0), Peak("susp_travel", 0.12)],
    "eps": 1 / 8,
}
# Issue 21's box, widened to a (ks, cp) map: travel below 9 cm after the snap.
TRAVEL = {
    "design": {"ks": (15_000.0, 25_000.0), "cp": (1_500.0, 3_500.0)},
    "uncertain": {"ms": (470.0, 530.0)},
    "tolerance": {},
    "scenarios": [Scenario(x0=SNAP, times=np.linspace(0.0, 3.0, 61))],
    "requirements": [Peak("susp_travel", 0.09)],
    "eps": 1 / 8,
}
# The harmonic road on a 40 ms grid (the wheel's mode is about 84 rad/s) with a
# band on the body's displacement that tightens over the first second.
HARMONIC = {
    "design": {"cp": (800.0, 4000.0)},
    "uncertain": {"ms": (480.0, 520.0)},
    "tolerance": {"cp": 0.01},
    "scenarios": [Scenario(road=Sine(0.02, 10.0), times=np.linspace(0.0, 2.0, 51))],
    "requirements": [
        Band(
            "z_s", lo=lambda t: -0.016 - 0.006 * (t < 1.0), hi=lambda t: 0.016 + 0.006 * (t < 1.0)
        ),
        Peak("tyre_deflection", 0.004),
    ],
    "eps": 1 / 16,
}
PROBLEMS = {"readme": README, "travel": TRAVEL, "harmonic": HARMONIC}


def _finer(grid: np.ndarray, n: int) -> np.ndarray:
    frac = np.arange(n) / n
    inner = grid[:-1, None] + np.diff(grid)[:, None] * frac[None, :]
    return np.unique(np.r_[inner.ravel(), grid[-1]])


def check(problem: dict[str, Any], paving: Any, n_designs: int, fine: int, seed: int) -> dict:
    """Contradictions among designs drawn in the feasible boxes, and the worst
    margin over them (> 0: a requirement broken)."""
    rng = np.random.default_rng(seed)
    boxes = paving.feasible
    out = {"designs": 0, "contradictions": 0, "worst_margin": -np.inf}
    if boxes.shape[0] == 0:
        return out
    vol = np.prod(boxes[:, :, 1] - boxes[:, :, 0], axis=1)
    picks = rng.choice(boxes.shape[0], size=n_designs, p=vol / vol.sum())
    names = paving.names
    for b in picks:
        d = rng.uniform(boxes[b, :, 0], boxes[b, :, 1])
        ranges = dict(problem["uncertain"])
        for k, v in zip(names, d):
            tol = problem["tolerance"].get(k, 0.0) * abs(v)
            ranges[k] = (v - tol, v + tol)
        points = [dict(zip(ranges, c)) for c in itertools.product(*ranges.values())]
        points += [{k: rng.uniform(a, b) for k, (a, b) in ranges.items()} for _ in range(8)]
        broken = False
        for sc in problem["scenarios"]:
            reqs = [r for r in problem["requirements"] if r.scenario in (None, sc.name)]
            grid = np.asarray(sc.times)
            t = _finer(grid, fine)
            labels, Y = nominal_responses(
                [MacPherson(**p) for p in points],
                t,
                x0=sc.x0,
                road=sc.road,
                outputs=sorted({r.output for r in reqs}),
            )
            for r in reqs:
                for y in Y[:, :, labels.index(r.output)]:
                    m = r.margin(t, y, grid)
                    out["worst_margin"] = max(out["worst_margin"], m)
                    broken |= not r.holds(t, y, grid)
        out["designs"] += 1
        out["contradictions"] += int(broken)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fine", type=int, default=10, help="how many times finer the check's grid is")
    ap.add_argument("--designs", type=int, default=200, help="designs checked per paving")
    ap.add_argument("--only", nargs="*", choices=sorted(PROBLEMS), help="problems to run")
    args = ap.parse_args()
    for name in args.only or PROBLEMS:
        problem = PROBLEMS[name]
        for grid_only in (False, True):
            t0 = time.perf_counter()
            paving = pave(
                MacPherson,
                problem["design"],
                problem["uncertain"],
                problem["tolerance"],
                problem["scenarios"],
                problem["requirements"],
                eps=problem["eps"],
                grid_only=grid_only,
            )
            wall = time.perf_counter() - t0
            fr = paving.fractions()
            got = check(problem, paving, args.designs, args.fine, seed=1)
            semantics = "grid-only " if grid_only else "continuous"
            print(
                f"{name:8s} {semantics}: {paving.evaluated:4d} boxes in {wall:6.1f} s;"
                f" feasible {fr['feasible']:.3f}, infeasible {fr['infeasible']:.3f},"
                f" undetermined {fr['undetermined']:.3f}; {got['designs']} designs in feasible"
                f" boxes on a {args.fine}x finer grid: {got['contradictions']} break a"
                f" requirement (worst margin {got['worst_margin']:+.4f})",
                flush=True,
            )


if __name__ == "__main__":
    main()
