"""The paper's suspension as a design problem: ``ivexpm design --out DIR``.

Choose the spring ks and the damper cp (and, with ``--skyhook``, the skyhook
gain c_sky) so that, for every body mass from an empty to a loaded car and
within the paper's tolerances on everything else:

- after the paper's 10 cm snap, the body settles within 2 mm by 2.5 s;
- under the snap, the strut's travel stays under 11 cm (the rattle space);
- on the paper's harmonic road (2 cm at 10 rad/s, 1.6 Hz, near the body's
  resonance), the body's acceleration stays under 2.5 m/s² (about g/4).

The three pull against each other: a soft, well-damped car settles and rides
well, a stiff one shakes on the harmonic road, and too little damping lets
the snap ring and the strut bottom out. So the map has both feasible and
infeasible regions (floating-point scans of the nominal design put the
boundary near cp ≈ 2 500 N·s/m and ks ≈ 30 kN/m).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ivexpm.design import Peak, Requirement, Scenario, Settles, pave
from ivexpm.inputs import SNAP, Sine
from ivexpm.models import PAPER_UNCERTAINTY, UNITS, MacPherson
from ivexpm.paving import Paving

TIMES = np.linspace(0.0, 4.0, 201)
SCENARIOS = (
    Scenario(x0=SNAP, times=TIMES, name="snap"),
    Scenario(road=Sine(0.02, 10.0), times=TIMES, name="harmonic"),
)
# Each scenario in words, for the map's title.
SCENARIO_WORDS = {"snap": "after the 10 cm snap", "harmonic": "on the road 0.02 sin(10 t) m"}
REQUIREMENTS = (
    Settles("z_s", within=0.002, by=2.5, scenario="snap"),
    Peak("susp_travel", 0.11, scenario="snap"),
    Peak("body_acc", 2.5, scenario="harmonic"),
)
DESIGN = {"ks": (10_000.0, 40_000.0), "cp": (500.0, 4_000.0)}
SKYHOOK = {"c_sky": (0.0, 2_000.0)}


def _paper_range(name: str) -> tuple[float, float]:
    nominal = MacPherson.paper().parameters[name]
    rel = PAPER_UNCERTAINTY[name]
    return (float(nominal) * (1 - rel), float(nominal) * (1 + rel))  # type: ignore[arg-type]


# From an empty to a loaded car, and the paper's tolerances on the rest.
UNCERTAIN = {"ms": (480.0, 580.0), "mu": _paper_range("mu"), "kt": _paper_range("kt")}
TOLERANCE = {"ks": PAPER_UNCERTAINTY["ks"], "cp": PAPER_UNCERTAINTY["cp"], "c_sky": 0.02}


def run(
    eps: float = 1.0 / 64,
    skyhook: bool = False,
    client: Any = None,
    progress: bool = True,
    processes: bool = False,
) -> Paving:
    """The paving of the example: 2-D (ks, cp), or 3-D with c_sky; ``processes``
    as in :func:`ivexpm.design.pave` (the calling script needs a main guard)."""
    design = {**DESIGN, **SKYHOOK} if skyhook else dict(DESIGN)
    tolerance = {k: v for k, v in TOLERANCE.items() if k in design}
    return pave(
        MacPherson,
        design,
        UNCERTAIN,
        tolerance,
        SCENARIOS,
        REQUIREMENTS,
        eps=eps,
        client=client,
        progress=progress,
        processes=processes,
    )


def describe(requirement: Requirement) -> str:
    """A requirement in a few words, with its unit.

    >>> describe(REQUIREMENTS[0]), describe(REQUIREMENTS[2])
    ('|z_s| ≤ 0.002 m after 2.5 s', '|body_acc| ≤ 2.5 m/s²')
    """
    unit = UNITS.get(requirement.output, "")
    if isinstance(requirement, Settles):
        return f"|{requirement.output}| ≤ {requirement.within:g} {unit} after {requirement.by:g} s"
    if isinstance(requirement, Peak):
        window = requirement.during
        during = "" if window is None else f" for t in [{window[0]:g}, {window[1]:g}] s"
        return f"|{requirement.output}| ≤ {requirement.limit:g} {unit}{during}"
    return repr(requirement)


def title(names: tuple[str, ...]) -> str:
    """The map's title: the requirements per scenario, the load range and the tolerances."""
    per = {
        SCENARIO_WORDS.get(sc.name, sc.name): ", ".join(
            describe(r) for r in REQUIREMENTS if r.scenario in (None, sc.name)
        )
        for sc in SCENARIOS
    }
    ms, unit = UNCERTAIN["ms"], UNITS["ms"]
    held = " and ".join(f"{n} ±{100 * PAPER_UNCERTAINTY[n]:g} %" for n in ("mu", "kt"))
    made = " and ".join(f"{n} ±{100 * TOLERANCE[n]:g} %" for n in names)
    return (
        f"Designs that meet, for every ms in [{ms[0]:g}, {ms[1]:g}] {unit}, {held},\n"
        f"made to {made}:\n" + "\n".join(f"{words}: {text}" for words, text in per.items())
    )


def write(paving: Paving, out: str | os.PathLike[str], stream: TextIO | None = None) -> None:
    """The map as PNG (titled with the requirements and the load range), the
    boxes as CSV and JSON, and a summary line."""
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    stem = "design_" + "_".join(paving.names)
    fig = paving.plot(title=title(paving.names), units=UNITS)
    fig.savefig(root / f"{stem}.png", dpi=120)
    paving.to_csv(root / f"{stem}.csv")
    paving.to_json(root / f"{stem}.json")
    if stream is not None:
        fr = paving.fractions()
        print(
            f"{stem}: {paving.evaluated} boxes evaluated, eps = {paving.eps:g};"
            f" feasible {fr['feasible']:.1%}, infeasible {fr['infeasible']:.1%},"
            f" undetermined {fr['undetermined']:.1%}",
            file=stream,
        )
