"""The ``ivexpm`` console script."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import TextIO

import numpy as np

from ivexpm import Interval, IntervalMatrix, expm
from ivexpm._validate import count
from ivexpm.exponential import METHODS
from ivexpm.reproduce import SAMPLES_LIMIT
from ivexpm.simulation import MAX_PIECES_LIMIT

# The largest --points accepted. Every case and scheme is simulated on the grid,
# so the run grows with it: 19 s at the default 1001 points, 71 s (0.8 GB) at
# 5001. --samples has the limit of reproduce.run, SAMPLES_LIMIT.
POINTS_LIMIT = 5_001


def paper_example_hull() -> list[list[tuple[float, float]]]:
    """The exact hull of exp(A) for the paper's §4 example A = [[[-9, -7], 0], [1, 2]].

    exp(A) = [[e^a, 0], [(e^2 - e^a) / (2 - a), e^2]] for a in [-9, -7]; both
    varying entries are increasing in a, so the hull is spanned by a = -9 and
    a = -7 (values in double precision, for display).
    """

    def f(a: float) -> float:
        return (math.exp(2) - math.exp(a)) / (2 - a)

    e2 = math.exp(2)
    return [
        [(math.exp(-9), math.exp(-7)), (0.0, 0.0)],
        [(f(-9), f(-7)), (e2, e2)],
    ]


def _fmt(x: Interval) -> str:
    return f"[{x.lo: .6e}, {x.hi: .6e}]"


def paper_example(out: TextIO | None = None) -> None:
    """Prints the §4 example with all three schemes and ``"tight"`` next to the exact hull."""
    stream = sys.stdout if out is None else out
    A = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
    hull = paper_example_hull()
    print("Paper §4 example: A = [[[-9, -7], 0], [1, 2]], t = 1", file=stream)
    print("exact hull: [[e^a, 0], [(e^2 - e^a)/(2 - a), e^2]] for a in [-9, -7]\n", file=stream)
    header = f"{'method':<26} {'entry':<6} {'enclosure':<31} {'width':>11} {'/ hull':>10}"
    print(header, file=stream)
    print("-" * len(header), file=stream)
    for i, j in ((0, 0), (1, 0), (0, 1), (1, 1)):
        lo, hi = hull[i][j]
        print(
            f"{'exact hull':<26} ({i + 1},{j + 1})  [{lo: .6e}, {hi: .6e}] {hi - lo:11.4e}",
            file=stream,
        )
    labelled = []
    for method in METHODS:
        E, info = expm(A, method=method, return_info=True)
        labelled.append((f"{method} K={int(info.order)} s={int(info.squarings)}", E))
    # "tight" has no single order or squaring count; the README quotes its ratio.
    labelled.append(("tight", expm(A, method="tight")))
    for label, E in labelled:
        for i, j in ((0, 0), (1, 0), (0, 1), (1, 1)):
            x = E[i, j]
            lo, hi = hull[i][j]
            ratio = f"{x.wid / (hi - lo):10.6f}" if hi > lo else f"{'(point)':>10}"
            print(f"{label:<26} ({i + 1},{j + 1})  {_fmt(x)} {x.wid:11.4e} {ratio}", file=stream)
    print(
        "\nThe paper reports, for Horner with reduction (n = 18, s = 40):"
        " (1,1) [-0.000241, 0.000912], (2,1) [0.656588, 0.821840].",
        file=stream,
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="ivexpm", description="Guaranteed enclosures of interval matrix exponentials."
    )
    from ivexpm import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser(
        "paper-example", help="the paper's §4 2x2 example with all three schemes and tight"
    )
    rep = sub.add_parser(
        "reproduce", help="the paper's suspension experiments (Figs. 6-12): figures, CSV, table"
    )
    rep.add_argument("--out", default="figures", help="output directory (default: figures)")
    rep.add_argument(
        "--samples",
        type=int,
        default=200,
        help=f"random Monte Carlo points besides the vertices (at most {SAMPLES_LIMIT})",
    )
    rep.add_argument(
        "--points",
        type=int,
        default=1001,
        help=f"time points in [0, 10] s (2 to {POINTS_LIMIT})",
    )
    rep.add_argument(
        "--max-pieces",
        type=int,
        default=None,
        help="refinement budget of the tight envelopes, in pieces (default 64; 1 turns it off)",
    )
    rep.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    des = sub.add_parser(
        "design",
        help="the suspension as a design problem: a guaranteed map of feasible (ks, cp)",
    )
    des.add_argument("--out", default="design", help="output directory (default: design)")
    des.add_argument(
        "--eps",
        default="1/64",
        help="the smallest box as a fraction of each range, such as 1/64 or 0.02 (default 1/64)",
    )
    des.add_argument(
        "--skyhook", action="store_true", help="add c_sky in [0, 2000] as a third axis"
    )
    des.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = parser.parse_args(argv)
    out = getattr(args, "out", None)
    if out is not None and Path(out).exists() and not Path(out).is_dir():
        # Checked before the run, which may take minutes, not after it.
        parser.error(f"--out {out!r} is a file; it must be a directory (or not exist yet)")
    if args.command == "paper-example":
        paper_example()
    elif args.command == "reproduce":
        from ivexpm import reproduce

        try:
            samples = count(args.samples, "--samples", SAMPLES_LIMIT)
            points = count(args.points, "--points", POINTS_LIMIT, minimum=2)
            pieces = (
                None
                if args.max_pieces is None
                else count(args.max_pieces, "--max-pieces", MAX_PIECES_LIMIT, minimum=1)
            )
        except ValueError as exc:
            parser.error(str(exc))
        times = np.linspace(0.0, 10.0, points)
        reproduce.reproduce(
            args.out,
            times,
            n_random=samples,
            progress=not args.no_progress,
            stream=sys.stdout,
            max_pieces=pieces,
        )
    elif args.command == "design":
        from ivexpm import suspension_design

        eps = _fraction(args.eps)
        if eps is None:
            parser.error(f"--eps must be a fraction in (0, 1] such as 1/64, got {args.eps!r}")
        # The console script has its main guard, so the boxes can go to processes.
        paving = suspension_design.run(
            eps, args.skyhook, progress=not args.no_progress, processes=True
        )
        suspension_design.write(paving, args.out, stream=sys.stdout)
    return 0


def _fraction(text: str) -> float | None:
    """'1/64' or '0.02' as a float in (0, 1]; None when it is not one (a sign in
    the numerator or denominator, such as '-1/-4', is not one)."""
    try:
        value = Fraction(text.strip())
    except (ValueError, ZeroDivisionError):
        return None
    return float(value) if 0 < value <= 1 else None


if __name__ == "__main__":
    raise SystemExit(main())
