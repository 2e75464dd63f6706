"""The design loop's targets (issue 15), in one run: correctness, resolution,
speed, scaling in eps, and Dask against the local run.

    python benches/design.py                 # eps = 1/8 and 1/16, 200 design points
    python benches/design.py --eps 16 32 64 --points 2000 --dask

The local runs use 2 worker processes, as ``ivexpm design`` does.

Correctness is checked independently of the paving: random designs over the
design box, each simulated in floating point (scipy's expm, stepped) at the
vertices of its uncertainty box (uncertain values x manufacturing tolerance),
the fixed uncertain values pave may use (centre and vertices, at the exact
design value) and 64 random points. A design in a feasible box must meet every
requirement at every sample; one in an infeasible box must fail one at some
sample. A contradiction is a bug.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
from scipy.linalg import expm

from ivexpm import suspension_design as ex
from ivexpm.inputs import augment
from ivexpm.models import MacPherson
from ivexpm.paving import FEASIBLE, INFEASIBLE, Paving


def _trajectories(points: list[dict[str, float]]) -> dict[str, dict[str, np.ndarray]]:
    """Every output of every scenario at S parameter points, (S, k) each, in
    floats: scipy's expm of each point's step matrix, stepped along the grid."""
    model = MacPherson.paper()
    names = list(points[0])
    A, B = model.point_matrices({k: np.array([p[k] for p in points]) for k in names})
    rows = model.output_rows()
    out = {}
    for sc in ex.SCENARIOS:
        x0 = np.zeros(4) if sc.x0 is None else np.asarray(sc.x0)
        aug = [augment(a, a, b, b, x0, sc.road) for a, b in zip(A, B)]
        Aa = np.stack([m for m, _, _ in aug])
        x = aug[0][2]
        t = np.asarray(sc.times)
        step = expm(Aa * (t[1] - t[0]))  # the grid is uniform
        X = np.empty((len(points), t.size, x.size))
        X[:, 0] = x
        for k in range(1, t.size):
            X[:, k] = np.einsum("sij,sj->si", step, X[:, k - 1])
        dX = np.einsum("sij,skj->ski", Aa, X)
        zr = X[:, :, 4] if sc.road is not None else 0.0
        out[sc.name] = {
            "z_s": X[:, :, 0],
            "theta": X[:, :, 2],
            "body_acc": dX[:, :, 1],
            "susp_travel": rows["susp_travel"][0][2] * X[:, :, 2],
            "tyre_deflection": X[:, :, 0] + rows["tyre_deflection"][0][2] * X[:, :, 2] - zr,
        }
    return out


def _meets(points: list[dict[str, float]]) -> np.ndarray:
    """Whether each point meets every requirement in every scenario."""
    traj = _trajectories(points)
    ok = np.ones(len(points), dtype=bool)
    for r in ex.REQUIREMENTS:
        for sc in ex.SCENARIOS:
            if r.scenario in (None, sc.name):
                t = np.asarray(sc.times)
                ok &= [r.holds(t, y) for y in traj[sc.name][r.output]]
    return ok


def check(paving: Paving, n_points: int, n_random: int, seed: int = 0) -> dict[str, int]:
    rng = np.random.default_rng(seed)
    box = paving.box
    designs = rng.uniform(box[:, 0], box[:, 1], size=(n_points, box.shape[0]))
    status = paving.status_at(designs)
    unc = ex.UNCERTAIN
    counts = {"feasible": 0, "infeasible": 0, "undetermined": 0, "contradictions": 0}
    for d, st in zip(designs, status):
        if st not in (FEASIBLE, INFEASIBLE):
            counts["undetermined"] += 1
            continue
        ranges = dict(unc)
        for k, v in zip(paving.names, d):
            tol = ex.TOLERANCE.get(k, 0.0) * abs(v)
            ranges[k] = (v - tol, v + tol)
        exact = {k: float(v) for k, v in zip(paving.names, d)}
        samples = [dict(zip(ranges, c)) for c in itertools.product(*ranges.values())]
        centre = {k: 0.5 * (a + b) for k, (a, b) in unc.items()}
        fixed = [centre] + [dict(zip(unc, c)) for c in itertools.product(*unc.values())]
        samples += [{**u, **exact} for u in fixed]
        samples += [
            {k: float(rng.uniform(a, b)) for k, (a, b) in ranges.items()} for _ in range(n_random)
        ]
        ok = bool(_meets(samples).all())
        key = "feasible" if st == FEASIBLE else "infeasible"
        counts[key] += 1
        if ok != (st == FEASIBLE):
            counts["contradictions"] += 1
    return counts


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--eps", type=int, nargs="+", default=[8, 16], help="1/eps values")
    ap.add_argument("--points", type=int, default=200, help="design points checked")
    ap.add_argument("--random", type=int, default=64, help="random samples per design")
    ap.add_argument("--dask", action="store_true", help="also pave on a 2-worker LocalCluster")
    ap.add_argument("--out", help="write the last paving there (PNG, CSV, JSON)")
    args = ap.parse_args()
    last = None
    for inv in args.eps:
        t0 = time.perf_counter()
        paving = ex.run(1.0 / inv, progress=False, processes=True)
        wall = time.perf_counter() - t0
        fr = paving.fractions()
        print(
            f"eps = 1/{inv}: {paving.evaluated} boxes in {wall:.1f} s"
            f" ({1e3 * wall / paving.evaluated:.0f} ms per box);"
            f" feasible {fr['feasible']:.3f}, infeasible {fr['infeasible']:.3f},"
            f" undetermined {fr['undetermined']:.3f} (target <= 0.05 at 1/64)"
        )
        if last is not None:
            print(f"  boxes evaluated, ratio to 1/{inv // 2}: {paving.evaluated / last:.2f}")
        last = paving.evaluated
    assert paving is not None
    if args.out:
        ex.write(paving, args.out)
    counts = check(paving, args.points, args.random)
    print(f"check of the last paving at {args.points} designs: {counts} (target: 0 contradictions)")
    if args.dask:
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
            t0 = time.perf_counter()
            on_dask = ex.run(paving.eps, client=client, progress=False)
            wall_dask = time.perf_counter() - t0
        same = all(
            np.array_equal(getattr(on_dask, k), getattr(paving, k))
            for k in ("feasible", "infeasible", "undetermined")
        )
        print(
            f"dask, 2 workers: {wall_dask:.1f} s, {wall_dask / wall:.2f}x the local run"
            f" (target <= 1.5x); identical paving: {same};"
            f" overhead {1e3 * (wall_dask - wall) / paving.evaluated:+.0f} ms per box"
        )


if __name__ == "__main__":
    main()
