"""ivexpm.expm side by side with python-flint (and GNU Octave interval, if installed).

Run:  python benches/compare.py        (needs `pip install ".[bench]"`)

Times are medians over repeated runs in this process; widths are the worst
entry's width divided by the exact hull's width (the paper's §4 example and
the Goldsztejn-Neumaier example) or by python-flint's width (random cases).
Nothing here is asserted: the figures go in the README.
"""

from __future__ import annotations

import math
import shutil
import statistics
import subprocess
import time
import timeit
from collections.abc import Callable

import numpy as np

import ivexpm

try:
    from flint import arb, arb_mat
except ImportError:  # pragma: no cover - the bench extra installs it
    arb = arb_mat = None


def median_time(fn: Callable[[], object], repeat: int = 7, number: int = 1) -> float:
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def min_time(fn: Callable[[], object], repeat: int = 2000, number: int = 100) -> float:
    """The fastest of ``repeat`` runs of ``number`` calls, per call: short runs,
    which other tenants interrupt least."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def random_batch(count: int, n: int = 4, seed: int = 0) -> ivexpm.IntervalMatrix:
    """Entries of order 1/2 (so ||A|| is about 1), relative radius 1e-3."""
    rng = np.random.default_rng(seed)
    mid = rng.uniform(-0.5, 0.5, size=(count, n, n))
    return ivexpm.IntervalMatrix.from_midrad(mid, 1e-3 * np.abs(mid))


def to_arb(lo: np.ndarray, hi: np.ndarray) -> object:
    rows = []
    for i in range(lo.shape[0]):
        rows.append([arb(float(lo[i, j])).union(arb(float(hi[i, j]))) for j in range(lo.shape[1])])
    return arb_mat(rows)


def arb_widths(m: object, n: int) -> np.ndarray:
    w = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            x = m[i, j]
            w[i, j] = float(x.upper()) - float(x.lower())
    return w


def octave_expm(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Octave interval's expm on one matrix: (lo, hi, seconds per call), or None."""
    if shutil.which("octave") is None:
        return None
    fmt = lambda a: "[" + ";".join(",".join(repr(float(v)) for v in row) for row in a) + "]"  # noqa: E731
    script = (
        "pkg load interval; "
        f"A = infsup({fmt(lo)}, {fmt(hi)}); E = expm(A); tic; for k = 1:3, E = expm(A); end; "
        "s = toc / 3; printf('%.17g ', inf(E)'); printf('\\n'); printf('%.17g ', sup(E)'); "
        "printf('\\n%.17g\\n', s);"
    )
    try:
        out = subprocess.run(
            ["octave", "--no-gui", "--quiet", "--eval", script],
            capture_output=True,
            text=True,
            timeout=300,
        )
    except (subprocess.TimeoutExpired, OSError):
        return None
    lines = [line for line in out.stdout.splitlines() if line.strip()]
    if out.returncode != 0 or len(lines) < 3:
        return None
    n = lo.shape[0]
    elo = np.array(lines[0].split(), dtype=float).reshape(n, n)
    ehi = np.array(lines[1].split(), dtype=float).reshape(n, n)
    return elo, ehi, float(lines[2])


def main() -> None:
    print("ivexpm.expm vs peers (4x4 unless stated, scaling_squaring)\n")

    # --- speed ---------------------------------------------------------------
    batch = random_batch(1000)
    single = batch[0]
    t_single = median_time(lambda: ivexpm.expm(single), repeat=9, number=500)
    t_batch = median_time(lambda: ivexpm.expm(batch), repeat=9, number=5) / 1000
    print(f"ivexpm single call from Python   : {t_single * 1e6:9.2f} us per matrix")
    # The single call's latency, best of many short runs (the least disturbed by
    # other tenants), and how much of it is the core call alone, with the arrays
    # made beforehand.
    lo, hi = single.lo, single.hi
    best = min_time(lambda: ivexpm.expm(single))
    core = min_time(lambda: ivexpm._core.expm_one(lo, hi, 1.0, "scaling_squaring"))
    print(f"  best of 2000 runs of 100 calls : {best * 1e6:9.2f} us per matrix")
    print(f"  of which the core call alone   : {core * 1e6:9.2f} us")
    print(f"ivexpm batch of 1000 (rayon)     : {t_batch * 1e6:9.2f} us per matrix")
    if arb_mat is not None:
        arbs = [to_arb(batch.lo[k], batch.hi[k]) for k in range(100)]

        def arb_once() -> float:
            return median_time(lambda: [m.exp() for m in arbs], repeat=1) / len(arbs)

        def ours_single_once() -> float:
            return median_time(lambda: ivexpm.expm(single), repeat=1, number=200)

        def ours_batch_once() -> float:
            return median_time(lambda: ivexpm.expm(batch), repeat=1, number=2) / 1000

        # The machine's speed drifts over seconds (other tenants), so each
        # ratio compares timings taken back to back, and the ratios' median is reported.
        rounds = [(arb_once(), ours_single_once(), ours_batch_once()) for _ in range(15)]
        t_arb = statistics.median(r[0] for r in rounds)
        print(f"python-flint arb_mat.exp         : {t_arb * 1e6:9.2f} us per matrix")
        single_ratio = statistics.median(a / s for a, s, _ in rounds)
        batch_ratio = statistics.median(a / b for a, _, b in rounds)
        print(f"speed-up vs flint, single call   : {single_ratio:9.1f}x (paired median)")
        print(f"speed-up vs flint, batched       : {batch_ratio:9.1f}x")
        ours = batch[:100]
        E = ivexpm.expm(ours)
        ratios = [float((E.wid[k] / arb_widths(arbs[k].exp(), 4)).max()) for k in range(len(arbs))]
        print(f"width ours / flint, worst entry  : median {statistics.median(ratios):.3f}")
    else:
        print("python-flint not installed: pip install python-flint")

    # --- a time grid: doubling chains ---------------------------------------------
    A = ivexpm.MacPherson.paper_uncertain().state_space().A
    grid = np.linspace(0.0, 10.0, 1001)
    nudged = grid * (1.0 + 1e-15 * (np.arange(grid.size) % 3))  # no exact doubles
    t_grid = median_time(lambda: ivexpm.expm(A, grid), repeat=5)
    t_nudged = median_time(lambda: ivexpm.expm(A, nudged), repeat=5)
    print(f"suspension A (4x4), 1001 times 0-10 s : {t_grid * 1e3:9.2f} ms")
    print(f"  the same without exact doublings    : {t_nudged * 1e3:9.2f} ms")

    # --- tightness on closed-form hulls --------------------------------------
    print("\nwidth / exact hull, worst varying entry")
    paper = ivexpm.IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])

    def f(a: float) -> float:
        return (math.exp(2) - math.exp(a)) / (2 - a)

    paper_hull = {(0, 0): math.exp(-7) - math.exp(-9), (1, 0): f(-7) - f(-9)}
    gn = ivexpm.IntervalMatrix([[0, 1], [0, -3]], [[0, 1], [0, -2]])
    gn_hull = {
        (0, 1): (math.exp(-2) - 1) / -2 - (math.exp(-3) - 1) / -3,
        (1, 1): math.exp(-2) - math.exp(-3),
    }
    for name, A, hull in (("paper §4", paper, paper_hull), ("Goldsztejn-Neumaier", gn, gn_hull)):
        cells = []
        for method in ivexpm.METHODS:
            w = ivexpm.expm(A, method=method).wid
            cells.append(f"{method} {max(w[k] / h for k, h in hull.items()):.6g}")
        if arb_mat is not None:
            w = arb_widths(to_arb(A.lo, A.hi).exp(), 2)
            cells.append(f"flint {max(w[k] / h for k, h in hull.items()):.4g}")
        oct_result = octave_expm(A.lo, A.hi)
        if oct_result is not None:
            w = oct_result[1] - oct_result[0]
            cells.append(f"octave {max(w[k] / h for k, h in hull.items()):.4g}")
        print(f"  {name:<20}: " + ", ".join(cells))

    oct_result = octave_expm(single.lo, single.hi)
    if oct_result is None:
        print("\nGNU Octave interval not installed (apt-get install octave octave-interval)")
    else:
        print(f"\nOctave interval expm (4x4)       : {oct_result[2] * 1e6:9.0f} us per call")
        print(f"speed-up vs Octave, single call  : {oct_result[2] / t_single:9.0f}x")


if __name__ == "__main__":
    main()
