"""Plots of envelopes, nominal curves and Monte Carlo samples (matplotlib; ``ivexpm[plot]``).

The functions build :class:`matplotlib.figure.Figure` objects without pyplot,
so they work headless; pass ``axes`` from ``plt.subplots`` to draw into a
figure of your own.

>>> from ivexpm.models import MacPherson
>>> from ivexpm.inputs import SNAP
>>> from ivexpm.simulation import simulate
>>> fig = plot_envelope(simulate(MacPherson.paper_uncertain(), [0, 0.5, 1], x0=SNAP))
>>> len(fig.axes)
4
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ivexpm.envelope import Envelope
from ivexpm.sampling import Samples

LABELS = {
    "z_s": "$z_s$ [m]",
    "z_s_dot": "$\\dot z_s$ [m/s]",
    "theta": "$\\theta$ [rad]",
    "theta_dot": "$\\dot\\theta$ [rad/s]",
}
# A band that leaves the plot (a diverged scheme) is drawn to this many
# times the reference range, which fills the axes.
_CLIP = 1e3
# The top of the width-ratio axis; larger (and infinite) ratios sit on it.
_RATIO_CAP = 1e20


def _figure(count: int, axes: Any) -> tuple[Any, list[Any]]:
    if axes is not None:
        flat = list(np.atleast_1d(axes).ravel())
        return flat[0].figure, flat
    from matplotlib.figure import Figure

    cols = 2 if count > 1 else 1
    rows = (count + cols - 1) // cols
    fig = Figure(figsize=(5.2 * cols, 3.0 * rows), layout="constrained")
    return fig, list(np.atleast_1d(fig.subplots(rows, cols)).ravel())


def _reference_range(curves: Sequence[NDArray[np.float64]]) -> tuple[float, float]:
    finite = np.concatenate([c[np.isfinite(c)].ravel() for c in curves])
    lo, hi = float(finite.min()), float(finite.max())
    pad = 0.15 * (hi - lo) if hi > lo else max(abs(hi), 1e-12)
    return lo - pad, hi + pad


def plot_envelope(
    envelope: Envelope,
    samples: Samples | None = None,
    *,
    states: Sequence[str] | None = None,
    axes: Any = None,
    max_samples: int = 40,
    title: str | None = None,
    color: str = "tab:blue",
    label: str | None = None,
) -> Any:
    """Draws each state's envelope band, its nominal curve, sampled trajectories and their hull.

    Bands wider than the curves (a diverged scheme) fill the axes; the
    y-limits follow the nominal curve and the samples, not the band.
    Returns the Figure.
    """
    names = list(states or envelope.states)
    fig, axs = _figure(len(names), axes)
    for ax, name in zip(axs, names):
        i = envelope.states.index(name)
        ref: list[NDArray[np.float64]] = [envelope.nominal[:, i]]
        if samples is not None:
            ref.append(samples.trajectories[:, :, i])
        ylo, yhi = _reference_range(ref)
        span = yhi - ylo
        lo = np.clip(envelope.lo[:, i], ylo - _CLIP * span, yhi + _CLIP * span)
        hi = np.clip(envelope.hi[:, i], ylo - _CLIP * span, yhi + _CLIP * span)
        ax.fill_between(
            envelope.times,
            lo,
            hi,
            color=color,
            alpha=0.3,
            linewidth=0,
            label=label or f"envelope ({envelope.method})",
        )
        if envelope.segment_lo is not None and envelope.segment_hi is not None:
            # A tube: each step's bounds as a flat band over that step.
            edges = np.repeat(envelope.times, 2)[1:-1]
            ax.fill_between(
                edges,
                np.clip(np.repeat(envelope.segment_lo[:, i], 2), ylo - _CLIP * span, yhi),
                np.clip(np.repeat(envelope.segment_hi[:, i], 2), ylo, yhi + _CLIP * span),
                color=color,
                alpha=0.12,
                linewidth=0,
                label="tube (between grid points)",
            )
        inner = envelope.inner_lo is not None and envelope.inner_hi is not None
        if inner and (envelope.inner_hi[:, i] > envelope.inner_lo[:, i]).any():  # type: ignore[index]
            # The certified inner band: values some parameter certainly gives.
            ilo, ihi = envelope.inner_lo[:, i], envelope.inner_hi[:, i]  # type: ignore[index]
            ax.fill_between(
                envelope.times,
                ilo,
                np.maximum(ihi, ilo),
                where=ihi >= ilo,
                color=color,
                alpha=0.55,
                linewidth=0,
                label="certified inner bound",
            )
        if samples is not None:
            for k, traj in enumerate(samples.trajectories[:max_samples, :, i]):
                ax.plot(
                    samples.times,
                    traj,
                    color="0.45",
                    linewidth=0.4,
                    alpha=0.6,
                    label="samples" if k == 0 else None,
                )
            hull_lo, hull_hi = samples.hull()
            for k, bound in enumerate((hull_lo[:, i], hull_hi[:, i])):
                ax.plot(
                    samples.times,
                    bound,
                    color="tab:red",
                    linewidth=0.7,
                    linestyle="--",
                    label="sampled hull" if k == 0 else None,
                )
        ax.plot(
            envelope.times, envelope.nominal[:, i], color="black", linewidth=0.9, label="nominal"
        )
        ax.set_ylim(ylo, yhi)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(LABELS.get(name, name))
        ax.grid(alpha=0.3)
    axs[0].legend(loc="upper right", fontsize="small")
    for ax in axs[len(names) :]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    return fig


def plot_overlay(
    envelopes: Mapping[str, Envelope],
    *,
    states: Sequence[str] | None = None,
    axes: Any = None,
    title: str | None = None,
) -> Any:
    """Draws several envelopes on shared axes (for example, active against passive)."""
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]
    first = next(iter(envelopes.values()))
    names = list(states or first.states)
    fig, axs = _figure(len(names), axes)
    for (label, env), color in zip(envelopes.items(), colors):
        plot_envelope(env, states=names, axes=axs, color=color, label=label)
        for ax in axs[: len(names)]:
            ax.lines[-1].set_color(color)
            ax.lines[-1].set_label(f"{label}, nominal")
    for ax, name in zip(axs, names):
        i = first.states.index(name)
        ax.set_ylim(*_reference_range([e.nominal[:, i] for e in envelopes.values()]))
    axs[0].legend(loc="upper right", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def plot_width_ratio(
    envelopes: Mapping[str, Envelope],
    samples: Samples,
    *,
    state: str = "z_s",
    ax: Any = None,
    title: str | None = None,
) -> Any:
    """Envelope width over the sampled hull's width against time, log scale.

    The ratio is at least one for any guaranteed envelope (the hull is inside
    the true range); how fast it grows is how fast a scheme diverges. Times
    where the hull is at rounding level are left out.
    """
    if ax is None:
        fig, (ax,) = _figure(1, None)
    else:
        fig = ax.figure
    lo, hi = samples.hull()
    i = samples.states.index(state)
    hull = hi[:, i] - lo[:, i]
    scale = float(np.abs(samples.trajectories[:, :, i]).max())
    keep = hull > 1e-9 * scale
    for label, env in envelopes.items():
        ratio = np.where(keep, env.width[:, i] / np.where(keep, hull, 1.0), np.nan)
        # Unbounded envelopes are drawn along the top edge.
        ax.semilogy(env.times, np.minimum(ratio, _RATIO_CAP), label=label)
    ax.set_ylim(0.5, 2 * _RATIO_CAP)
    ax.axhline(10.0, color="0.4", linestyle="--", linewidth=0.8, label="10x the hull")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"width / sampled-hull width, {LABELS.get(state, state)}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return fig
