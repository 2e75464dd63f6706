"""The plotting helpers draw what they say (matplotlib, headless)."""

from __future__ import annotations

import numpy as np

from ivexpm import MacPherson, simulate
from ivexpm.inputs import SNAP
from ivexpm.plot import plot_envelope, plot_overlay, plot_width_ratio
from ivexpm.sampling import sample

T = np.linspace(0.0, 1.0, 21)


def test_envelope_plot_has_band_nominal_and_samples() -> None:
    m = MacPherson.paper_uncertain()
    env = simulate(m, T, x0=SNAP)
    smp = sample(m, T, x0=SNAP, n_random=3)
    fig = plot_envelope(env, smp, states=["z_s", "theta"], max_samples=5, title="t")
    ax = [a for a in fig.axes if a.get_visible()]
    assert len(ax) == 2
    assert len(ax[0].collections) == 2  # the band and the certified inner band
    labels = [t.get_text() for t in ax[0].get_legend().get_texts()]
    assert "certified inner bound" in labels
    assert len(ax[0].lines) == 5 + 2 + 1  # samples, the sampled hull, nominal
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
