"""Figures of a resonance scene (docs/results.md, "Resonance scenes"; docs/resonance.md).

- ``backbone``: frequency against tip amplitude (the harmonic backbone dashed), with B_eff/B and the
  damping ratio where stored;
- ``bias``: small-oscillation frequency against a static bias force;
- ``sweep``: response amplitude against drive frequency, up- and down-sweeps.

Each function returns None when the file lacks its data. An amplitude whose frequency was not found
(NaN) is marked at the bottom of each panel, at that amplitude.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .common import (
    HARMONIC_LABEL,
    MHZ,
    RIPPLED_COLOUR,
    SMOOTH_COLOUR,
    legend_missing,
    mark_missing,
    new_figure,
    title,
)
from .reader import Results

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D


def _backbone_model(axes: np.ndarray, results: Results, omega1: float) -> Line2D | None:
    """The model's backbone on the frequency and B_eff/B panels; returns panel 2's missing row."""
    res = results.resonance
    assert res is not None and results.resonance_attrs is not None
    a, w = res.get("amplitude"), res.get("angular_frequency")
    order = np.argsort(a)
    law = str(results.attrs.get("law", ""))
    method = results.resonance_attrs.get("method", "")
    axes[0].plot(a[order], w[order] * MHZ, "o-", color=RIPPLED_COLOUR, label=f"{law} ({method})")
    axes[1].plot(a[order], (w[order] / omega1) ** 2, "o-", color=RIPPLED_COLOUR, label=law)
    # Panel 2 is marked where ω is missing, not where (ω/ω₁)² is: an unknown ω₁ is no failed point.
    mark_missing(axes[0], a, w, colour=RIPPLED_COLOUR)
    return mark_missing(axes[1], a, w, colour=RIPPLED_COLOUR)


def _damping_panel(ax: Axes, a: np.ndarray, zeta: np.ndarray) -> None:
    order = np.argsort(a)
    ax.plot(a[order], zeta[order], "o-", color="k")
    ax.set_ylabel("damping ratio ζ")
    legend_missing(ax, [mark_missing(ax, a, zeta)])


def _backbone_harmonic(axes: np.ndarray, results: Results, omega1: float) -> Line2D | None:
    """The harmonic backbone, dashed, on the frequency and B_eff/B panels; returns panel 2's row."""
    h = results.resonance_harmonic
    if h is None or h.get("amplitude") is None:
        return None
    ho = np.argsort(h.get("amplitude"))
    ha, hw = h.get("amplitude")[ho], h.get("angular_frequency")[ho]
    axes[0].plot(ha, hw * MHZ, "s--", color=SMOOTH_COLOUR, label=HARMONIC_LABEL)
    axes[1].plot(ha, (hw / omega1) ** 2, "s--", color=SMOOTH_COLOUR, label=HARMONIC_LABEL)
    mark_missing(axes[0], ha, hw, colour=SMOOTH_COLOUR, what="harmonic")
    return mark_missing(axes[1], ha, hw, colour=SMOOTH_COLOUR, what="harmonic")


def backbone(results: Results) -> Figure | None:
    """Resonance scenes: frequency (MHz) and B_eff/B against tip amplitude."""
    res = results.resonance
    if res is None or res.get("amplitude") is None or res.get("amplitude").size == 0:
        return None
    assert results.resonance_attrs is not None
    omega1 = float(results.resonance_attrs.get("linear_angular_frequency", np.nan))
    zeta = res.get("damping_ratio")
    fig, axes = new_figure(2 if zeta is None else 3, 7.0 if zeta is None else 9.0)
    model_row = _backbone_model(axes, results, omega1)
    harmonic_row = _backbone_harmonic(axes, results, omega1)
    a0 = float(results.resonance_attrs.get("rippling_amplitude", np.nan))
    for ax in axes:
        ax.grid(alpha=0.3)
        if np.isfinite(a0):
            ax.axvline(a0, color="0.5", lw=0.8, ls=":")
    axes[0].axhline(omega1 * MHZ, color="0.5", lw=0.8)
    axes[0].set_ylabel("frequency (MHz)")
    axes[0].legend(fontsize=8)  # carries the rows of panel 1 (they are labelled lines of it)
    axes[0].set_title(title(results, "backbone"), fontsize=10)
    axes[1].set_ylabel("B_eff / B = (ω/ω₁)²")
    legend_missing(axes[1], [model_row, harmonic_row])
    if zeta is not None:  # after the dotted rippling line, which it is drawn over
        _damping_panel(axes[2], res.get("amplitude"), zeta)
    axes[-1].set_xlabel("tip amplitude (nm)" + ("; dotted: rippling amplitude" if np.isfinite(a0) else ""))
    return fig


def _single(results: Results, what: str, x_label: str, y_label: str) -> tuple[Figure, Axes]:
    """One axes, 6.4 × 4.0 in, labelled, gridded and titled."""
    fig, (ax,) = new_figure(1, 4.0)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.grid(alpha=0.3)
    ax.set_title(title(results, what), fontsize=10)
    return fig, ax


def bias(results: Results) -> Figure | None:
    res = results.resonance
    if res is None or res.get("bias") is None:
        return None
    fig, ax = _single(
        results,
        "frequency under a DC bias",
        "static bias force (nN/nm)",
        "small-oscillation frequency (MHz)",
    )
    force, omega = res.get("bias"), res.get("bias_angular_frequency")
    ax.plot(force, omega * MHZ, "o-", color="k")
    legend_missing(ax, [mark_missing(ax, force, omega)])
    return fig


def sweep(results: Results) -> Figure | None:
    sw = results.sweep
    if sw is None or sw.get("drive_frequency") is None:
        return None
    fig, ax = _single(results, "driven sweep", "drive frequency (MHz)", "tip amplitude (nm)")
    f = sw.get("drive_frequency") * MHZ
    up, down = sw.get("amplitude_up"), sw.get("amplitude_down")
    ax.plot(f, up, color=RIPPLED_COLOUR, label="up-sweep")
    ax.plot(f, down, color=SMOOTH_COLOUR, ls="--", label="down-sweep")
    mark_missing(ax, f, up, colour=RIPPLED_COLOUR, what="up-sweep", reason="missing (NaN)")
    mark_missing(ax, f, down, colour=SMOOTH_COLOUR, what="down-sweep", reason="missing (NaN)")
    ax.legend()
    return fig
