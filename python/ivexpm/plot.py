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
>>> fig.axes[0].get_ylabel(), fig.axes[2].get_ylabel()
('$z_s$ [m]', '$\\\\theta$ [rad]')
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ivexpm.envelope import Envelope
from ivexpm.models import UNITS
from ivexpm.sampling import Samples

# How the suspension's states and outputs are written on an axis; their units
# are the model's (ivexpm.models.UNITS).
SYMBOLS = {
    "z_s": "$z_s$",
    "z_s_dot": "$\\dot z_s$",
    "theta": "$\\theta$",
    "theta_dot": "$\\dot\\theta$",
    "body_acc": "$\\ddot z_s$",
    "susp_travel": "suspension travel",
    "tyre_deflection": "tyre deflection",
}
# A band that leaves the plot (a diverged scheme) is drawn to this many
# times the reference range, which fills the axes.
_CLIP = 1e3
# The top of the width-ratio axis; larger (and infinite) ratios sit on it.
_RATIO_CAP = 1e20
# The line style and marker of each scheme in a width-ratio plot, in order.
_STYLES = (("-", "o"), ("--", "s"), ("-.", "^"), (":", "D"), ((0, (5, 1, 1, 1)), "v"))
# A deviation panel's y-range takes in the band unless it is this many times
# the samples' spread about the nominal.
_ZOOM = 20.0


def axis_label(name: str, units: Mapping[str, str] | None = None) -> str:
    """The axis label of a state or output: its symbol and its unit in brackets,
    from ``units`` (default: the suspension's, :data:`ivexpm.models.UNITS`).

    >>> axis_label("susp_travel")
    'suspension travel [m]'
    >>> axis_label("x1"), axis_label("x1", {"x1": "V"})
    ('x1', 'x1 [V]')
    """
    return SYMBOLS.get(name, name) + _unit(name, units)


def _unit(name: str, units: Mapping[str, str] | None) -> str:
    """`` [unit]``, or nothing for a name without one."""
    unit = (UNITS if units is None else units).get(name)
    return f" [{unit}]" if unit else ""


def _figure(count: int, axes: Any, deviation: bool = False) -> tuple[Any, list[Any], list[Any]]:
    """The Figure, ``count`` panels, and with ``deviation`` one more panel each
    (under its own, sharing its time axis); unused Axes are hidden."""
    panels = 2 * count if deviation else count
    if axes is not None:
        flat = list(np.atleast_1d(axes).ravel())
        if len(flat) < panels:
            raise ValueError(f"axes must hold at least {panels} Axes, got {len(flat)}")
        for ax in flat[panels:]:
            ax.set_visible(False)
        return flat[0].figure, flat[:count], flat[count:panels]
    from matplotlib.figure import Figure

    cols = 2 if count > 1 else 1
    rows = (count + cols - 1) // cols
    if not deviation:
        fig = Figure(figsize=(5.2 * cols, 3.0 * rows), layout="constrained")
        flat = list(np.atleast_1d(fig.subplots(rows, cols)).ravel())
        for ax in flat[count:]:
            ax.set_visible(False)
        return fig, flat[:count], []
    fig = Figure(figsize=(5.2 * cols, 4.8 * rows), layout="constrained")
    grid = fig.add_gridspec(2 * rows, cols, height_ratios=[3, 2] * rows)
    mains, devs = [], []
    for k in range(rows * cols):
        r, c = divmod(k, cols)
        main = fig.add_subplot(grid[2 * r, c])
        dev = fig.add_subplot(grid[2 * r + 1, c], sharex=main)
        if k < count:
            mains.append(main)
            devs.append(dev)
        else:
            main.set_visible(False)
            dev.set_visible(False)
    return fig, mains, devs


def _reference_range(curves: Sequence[NDArray[np.float64]]) -> tuple[float, float]:
    finite = np.concatenate([c[np.isfinite(c)].ravel() for c in curves])
    if finite.size == 0:
        return -1.0, 1.0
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
    deviation: bool = False,
    units: Mapping[str, str] | None = None,
) -> Any:
    """Draws each state's envelope band, its nominal curve, sampled trajectories and their hull.

    Bands wider than the curves (a diverged scheme) fill the axes; the
    y-limits follow the nominal curve and the samples, not the band.
    ``deviation`` adds under each panel one of the same curves minus the
    nominal, where a band too thin to see at full scale shows whether it holds
    the samples. ``units`` maps a state to its unit for the labels (default:
    the suspension's, :data:`ivexpm.models.UNITS`). ``axes``, if given, holds
    the panels, then (with ``deviation``) the deviation panels. Returns the
    Figure.
    """
    names = list(states or envelope.states)
    fig, axs, devs = _figure(len(names), axes, deviation)
    for ax, name in zip(axs, names):
        i = envelope.states.index(name)
        ref: list[NDArray[np.float64]] = [envelope.nominal[:, i]]
        if samples is not None:
            ref.append(samples.trajectories[:, :, i])
        _draw(ax, envelope, samples, i, np.zeros(0), ref, color, label, max_samples)
        ax.set_ylabel(axis_label(name, units))
        ax.set_xlabel("t [s]")
    for ax, name in zip(devs, names):
        i = envelope.states.index(name)
        nominal = envelope.nominal[:, i]
        ref = []
        if samples is not None:
            ref.append(
                samples.trajectories[:, :, i] - np.interp(samples.times, envelope.times, nominal)
            )
            # The band joins the y-range unless it is far wider than the samples'
            # spread (a diverged scheme), which would flatten them.
            spread = float(np.abs(ref[0]).max())
            band = np.concatenate([envelope.lo[:, i] - nominal, envelope.hi[:, i] - nominal])
            if np.isfinite(band).all() and np.abs(band).max() <= _ZOOM * spread:
                ref.append(band)
        else:
            ref.append(np.concatenate([envelope.lo[:, i], envelope.hi[:, i]]) - np.tile(nominal, 2))
        _draw(ax, envelope, samples, i, nominal, ref, color, None, max_samples, tube=False)
        ax.set_ylabel(f"{SYMBOLS.get(name, name)} − nominal" + _unit(name, units))
        ax.set_xlabel("t [s]")
    if deviation:
        # The time label once, under the deviation panel.
        for ax in axs:
            ax.set_xlabel("")
    axs[0].legend(loc="upper right", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def _draw(
    ax: Any,
    envelope: Envelope,
    samples: Samples | None,
    i: int,
    shift: NDArray[np.float64],
    ref: Sequence[NDArray[np.float64]],
    color: str,
    label: str | None,
    max_samples: int,
    tube: bool = True,
) -> None:
    """State ``i``'s band, inner band, samples, hull and nominal, minus ``shift``
    (the nominal, for a deviation panel, else empty), in y-limits set by ``ref``."""
    t = envelope.times

    def minus(y: NDArray[np.float64], times: NDArray[np.float64] = t) -> NDArray[np.float64]:
        if shift.size == 0:
            return y
        same = times.shape == t.shape and np.array_equal(times, t)
        return y - (shift if same else np.interp(times, t, shift))

    ylo, yhi = _reference_range(ref)
    span = yhi - ylo

    def clip(
        y: NDArray[np.float64], lo: float = ylo - _CLIP * span, hi: float = yhi + _CLIP * span
    ) -> NDArray[np.float64]:
        return np.clip(y, lo, hi)

    ax.fill_between(
        t,
        clip(minus(envelope.lo[:, i])),
        clip(minus(envelope.hi[:, i])),
        color=color,
        alpha=0.3,
        linewidth=0,
        label=label or f"envelope ({envelope.method})",
    )
    if tube and envelope.segment_lo is not None and envelope.segment_hi is not None:
        # A tube: each step's bounds as a flat band over that step.
        edges = np.repeat(t, 2)[1:-1]
        ax.fill_between(
            edges,
            clip(np.repeat(envelope.segment_lo[:, i], 2), hi=yhi),
            clip(np.repeat(envelope.segment_hi[:, i], 2), lo=ylo),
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
            t,
            minus(ilo),
            minus(np.maximum(ihi, ilo)),
            where=ihi >= ilo,
            color=color,
            alpha=0.55,
            linewidth=0,
            label="certified inner bound",
        )
    if samples is not None:
        from matplotlib.collections import LineCollection

        # One collection, not a line per sample: the same picture, one artist.
        curves = [
            np.column_stack([samples.times, minus(traj, samples.times)])
            for traj in samples.trajectories[:max_samples, :, i]
        ]
        ax.add_collection(
            LineCollection(curves, colors="0.45", linewidths=0.4, alpha=0.6, label="samples")
        )
        hull_lo, hull_hi = samples.hull()
        for k, bound in enumerate((hull_lo[:, i], hull_hi[:, i])):
            ax.plot(
                samples.times,
                minus(bound, samples.times),
                color="tab:red",
                linewidth=0.7,
                linestyle="--",
                label="sampled hull" if k == 0 else None,
            )
    ax.plot(t, minus(envelope.nominal[:, i]), color="black", linewidth=0.9, label="nominal")
    ax.set_ylim(ylo, yhi)
    ax.grid(alpha=0.3)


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
    fig, axs, _ = _figure(len(names), axes)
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
    where the hull is at rounding level are left out. The ratio has no unit.
    Each scheme has its own line style and markers, drawn from the thickest
    to the thinnest, so that curves that coincide (two unbounded schemes on
    the top edge) all stay visible.
    """
    if ax is None:
        fig, (ax,), _ = _figure(1, None)
        fig.set_size_inches(6.8, 3.2)  # room for the legend on the right
    else:
        fig = ax.figure
    lo, hi = samples.hull()
    i = samples.states.index(state)
    hull = hi[:, i] - lo[:, i]
    scale = float(np.abs(samples.trajectories[:, :, i]).max())
    keep = hull > 1e-9 * scale
    n = len(envelopes)
    for k, (name, env) in enumerate(envelopes.items()):
        ratio = np.where(keep, env.width[:, i] / np.where(keep, hull, 1.0), np.nan)
        style, marker = _STYLES[k % len(_STYLES)]
        # Markers spread along the curve, each scheme's shifted from the others'.
        every = max(1, len(env.times) // 12)
        ax.semilogy(
            env.times,
            np.minimum(ratio, _RATIO_CAP),  # unbounded envelopes along the top edge
            label=name,
            linestyle=style,
            marker=marker,
            markevery=(k * every // n, every),
            markersize=5,
            linewidth=1.0 + 0.8 * (n - 1 - k),
        )
    ax.set_ylim(0.5, 300 * _RATIO_CAP)
    ax.axhline(10.0, color="0.4", linestyle="--", linewidth=0.8, label="10x the hull")
    ax.annotate(
        f"unbounded, or over {_RATIO_CAP:.0e}",
        (0.01, _RATIO_CAP),
        xycoords=("axes fraction", "data"),
        xytext=(0, 7),
        textcoords="offset points",
        fontsize="x-small",
        color="0.3",
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"width / sampled-hull width of {SYMBOLS.get(state, state)}")
    ax.grid(alpha=0.3, which="both")
    # Outside the axes, where it hides no curve.
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    if title:
        ax.set_title(title)
    return fig
