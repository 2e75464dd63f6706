"""The plotting helpers draw what they say (matplotlib, headless)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ivexpm import MacPherson, simulate
from ivexpm.inputs import SNAP
from ivexpm.plot import plot_envelope, plot_overlay, plot_width_ratio
from ivexpm.sampling import sample

T = np.linspace(0.0, 1.0, 21)


def _samples(ax: Any) -> list[np.ndarray]:
    """The sample curves' y values, from the axes' "samples" collection."""
    (coll,) = [c for c in ax.collections if c.get_label() == "samples"]
    return [seg[:, 1] for seg in coll.get_segments()]


def test_envelope_plot_has_band_nominal_and_samples() -> None:
    m = MacPherson.paper_uncertain()
    env = simulate(m, T, x0=SNAP)
    smp = sample(m, T, x0=SNAP, n_random=3)
    fig = plot_envelope(env, smp, states=["z_s", "theta"], max_samples=5, title="t")
    ax = [a for a in fig.axes if a.get_visible()]
    assert len(ax) == 2
    # The band, the certified inner band and the samples (one collection).
    assert [c.get_label() for c in ax[0].collections][2] == "samples"
    assert len(ax[0].collections) == 3
    assert len(_samples(ax[0])) == 5
    labels = [t.get_text() for t in ax[0].get_legend().get_texts()]
    assert "certified inner bound" in labels and "samples" in labels
    assert len(ax[0].lines) == 2 + 1  # the sampled hull, nominal
    assert ax[0].get_ylabel() == "$z_s$ [m]"


def test_diverged_envelope_is_drawn_without_error() -> None:
    m = MacPherson.paper_uncertain()
    env = simulate(m, T, x0=SNAP, method="taylor")
    assert not env.bounded
    fig = plot_envelope(env)
    lo, hi = fig.axes[0].get_ylim()
    assert np.isfinite(lo) and np.isfinite(hi)


def test_overlay_and_width_ratio() -> None:
    p = simulate(MacPherson.paper(), T, x0=SNAP)
    a = simulate(MacPherson.paper_active(), T, x0=SNAP)
    fig = plot_overlay({"passive": p, "active": a})
    assert len(fig.axes[0].collections) == 2  # point models: no inner band to draw
    m = MacPherson.paper_uncertain()
    envs = {k: simulate(m, T, x0=SNAP, method=k) for k in ("horner", "scaling_squaring")}
    fig = plot_width_ratio(envs, sample(m, T, x0=SNAP, n_random=3))
    assert len(fig.axes[0].lines) == 3  # two schemes and the 10x line


def test_tube_is_drawn_as_a_second_band() -> None:
    env = simulate(MacPherson.paper_uncertain(), T, x0=SNAP, tube=True)
    fig = plot_envelope(env, states=["z_s"])
    ax = [a for a in fig.axes if a.get_visible()]
    assert len(ax[0].collections) == 3  # the envelope, the tube and the inner band
    assert "tube (between grid points)" in [t.get_text() for t in ax[0].get_legend().get_texts()]


# -- units, the deviation panel, the width ratio's styles (issue 21, item 12) -----------------
def test_every_state_output_and_parameter_has_one_unit() -> None:
    from ivexpm.models import DEFAULTS, STATES, UNITS

    named = set(MacPherson.paper().output_rows())
    assert set(STATES) | named | set(DEFAULTS) <= set(UNITS)
    assert UNITS["body_acc"] == "m/s²" and UNITS["cp"] == "N·s/m"


def test_axis_labels_carry_units_from_the_model_for_states_and_outputs() -> None:
    from ivexpm.models import UNITS

    m = MacPherson.paper_uncertain()
    env = simulate(m, T, x0=SNAP, outputs=["body_acc", "susp_travel"])
    fig = plot_envelope(env)
    shown = [a for a in fig.axes if a.get_visible()]
    assert len(shown) == len(env.states) == 6
    for ax, name in zip(shown, env.states):
        assert ax.get_ylabel().endswith(f"[{UNITS[name]}]"), (name, ax.get_ylabel())


def _deviation_panels(fig: object) -> list[object]:
    return [a for a in fig.axes if a.get_visible() and "nominal" in a.get_ylabel()]  # type: ignore[attr-defined]


def test_deviation_panels_zoom_on_a_tight_band_and_its_samples() -> None:
    m = MacPherson.paper_uncertain()
    env = simulate(m, T, x0=SNAP, method="tight")
    smp = sample(m, T, x0=SNAP, n_random=3)
    fig = plot_envelope(env, smp, states=["z_s", "theta"], deviation=True)
    shown = [a for a in fig.axes if a.get_visible()]
    devs = _deviation_panels(fig)
    assert len(shown) == 4 and len(devs) == 2
    for ax, name in zip(devs, ("z_s", "theta")):
        i = env.states.index(name)
        dev = np.concatenate([env.lo[:, i], env.hi[:, i]]) - np.tile(env.nominal[:, i], 2)
        lo, hi = ax.get_ylim()  # type: ignore[attr-defined]
        # At full scale the band is under 1 % of the axis; here it fills most of it.
        full = shown[0 if name == "z_s" else 2].get_ylim()
        assert np.ptp(dev) < 0.01 * (full[1] - full[0])
        assert lo <= dev.min() and dev.max() <= hi
        assert np.ptp(dev) > 0.5 * (hi - lo)
        unit = {"z_s": "[m]", "theta": "[rad]"}[name]
        assert ax.get_ylabel().endswith(unit)  # type: ignore[attr-defined]
        # The samples are drawn shifted by the nominal too, inside the shifted band.
        samples = _samples(ax)
        assert len(samples) == min(40, len(smp.trajectories))
        shown_dev = np.concatenate(samples)
        assert np.ptp(shown_dev) > 0.5 * np.ptp(dev)  # visibly spread, not flat at 0
        assert dev.min() <= shown_dev.min() and shown_dev.max() <= dev.max()


def test_width_ratio_is_unitless_and_every_scheme_stays_visible() -> None:
    m = MacPherson.paper_uncertain()
    methods = ("taylor", "horner", "scaling_squaring", "tight")
    envs = {k: simulate(m, T, x0=SNAP, method=k) for k in methods}
    fig = plot_width_ratio(envs, sample(m, T, x0=SNAP, n_random=3))
    ax = fig.axes[0]
    assert "[" not in ax.get_ylabel()
    curves = [line for line in ax.lines if line.get_label() in methods]
    assert len(curves) == 4
    # Taylor and Horner are both unbounded and coincide on the top edge: they
    # differ in style, and the one drawn first is the wider, so it shows around the other.
    styles = {(c.get_linestyle(), c.get_marker()) for c in curves}
    assert len(styles) == 4
    widths = [c.get_linewidth() for c in curves]
    assert widths == sorted(widths, reverse=True) and widths[0] > widths[1]
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert not legend.overlaps(ax.get_window_extent())
