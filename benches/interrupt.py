"""How soon Ctrl-C stops a long core call (issue 23, item 3: within 0.5 s).

Each case runs in a child process, which sends itself SIGINT ``delay`` seconds
into the call and reports the time from the signal to the KeyboardInterrupt,
next to the same call run to its end. Run: ``python benches/interrupt.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys

CHILD = """
import json, os, signal, threading, time
import numpy as np
import ivexpm
signal.signal(signal.SIGINT, signal.default_int_handler)
rng = np.random.default_rng(0)
{setup}
def call():
    {call}
sent = []
def fire():
    sent.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
if {delay} is None:
    start = time.perf_counter(); call(); print(json.dumps({{"full": time.perf_counter() - start}}))
else:
    threading.Timer({delay}, fire).start()
    try:
        call()
        print(json.dumps({{"stop": None}}))
    except KeyboardInterrupt:
        print(json.dumps({{"stop": time.perf_counter() - sent[0]}}))
"""

CASES = [
    (
        "batch of 200 000 4x4 at 24 times",
        "A = ivexpm.IntervalMatrix.from_midrad(rng.normal(size=(200_000, 4, 4)), 1e-3)\n"
        "t = np.linspace(0.1, 2.4, 24)",
        "ivexpm.expm(A, t)",
        0.5,
    ),
    (
        "one 400x400 at t = 10",
        "A = ivexpm.IntervalMatrix.from_midrad(rng.normal(size=(400, 400)) / 20, 1e-3)",
        "ivexpm.expm(A, 10.0)",
        0.3,
    ),
    (
        "700x700 @ 700x700 (tightest product)",
        "A = ivexpm.IntervalMatrix.from_midrad(rng.normal(size=(700, 700)), 1e-3)",
        "A @ A",
        0.5,
    ),
    (
        "2e7 entry-wise products",
        "M = rng.normal(size=(4000, 5000))\nA = ivexpm.IntervalMatrix(M - 1e-3, M + 1e-3)",
        "A * A",
        0.5,
    ),
]


def child(setup: str, call: str, delay: float | None) -> dict[str, float | None]:
    script = CHILD.format(setup=setup, call=call, delay=delay)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    print(f"{'case':40s} {'uninterrupted':>14s} {'SIGINT at':>10s} {'stops after':>12s}")
    for name, setup, call, delay in CASES:
        full = child(setup, call, None)["full"]
        stops = [child(setup, call, delay)["stop"] for _ in range(3)]
        shown = ", ".join("never" if s is None else f"{s:.2f} s" for s in stops)
        print(f"{name:40s} {full:12.2f} s {delay:8.1f} s   {shown}")


if __name__ == "__main__":
    main()
