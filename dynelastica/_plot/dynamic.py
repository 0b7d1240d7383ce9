"""Figures of a dynamic run (docs/results.md, "Dynamic runs").

- ``time_series``: tip displacement (and rippled length) against time;
- ``energy``: the energy audit (kinetic, elastic, external work, dissipated, balance).

Each function returns None when the file lacks its data. Saves whose value is NaN (a run that
diverged) are marked at the bottom of their axes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .common import RIPPLED_COLOUR, legend_missing, mark_missing, new_figure, title
from .reader import Results

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_NAN = "missing (NaN)"
_ENERGIES = (
    ("kinetic", "tab:blue"),
    ("elastic", "tab:green"),
    ("external_work", "k"),
    ("dissipated", "tab:red"),
)


def _dynamic(results: Results, key: str) -> dict | None:
    """The file's dynamic record if it has saves and the series ``key``, else None."""
    dyn = results.dynamic
    if dyn is None or key not in dyn or dyn["time"].size == 0:
        return None
    return dyn


def _time_axes(rows: int, height: float):
    """A figure of ``rows`` stacked axes (1-D array) sharing the time axis, gridded, the last labelled."""
    fig, axes = new_figure(rows, height)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (ps)")
    return fig, axes


def time_series(results: Results) -> Figure | None:
    """Dynamic runs: tip displacement and rippled length against time."""
    dyn = _dynamic(results, "tip")
    if dyn is None:
        return None
    t = dyn["time"]
    has_rippled = "rippled_length" in dyn and np.any(dyn["rippled_length"] > 0)
    fig, axes = _time_axes(2 if has_rippled else 1, 6.0 if has_rippled else 4.0)
    axes[0].plot(t, dyn["tip"][:, 1], color="k", lw=0.8, label="transverse")
    axes[0].plot(t, dyn["tip"][:, 0], color="0.5", lw=0.8, label="axial")
    mark_missing(axes[0], t, dyn["tip"][:, 1], colour="k", what="transverse", reason=_NAN)
    mark_missing(axes[0], t, dyn["tip"][:, 0], colour="0.5", what="axial", reason=_NAN)
    axes[0].set_ylabel("tip displacement (nm)")
    axes[0].legend()
    axes[0].set_title(title(results, "tip motion"), fontsize=10)
    if has_rippled:
        axes[1].plot(t, dyn["rippled_length"], color=RIPPLED_COLOUR, lw=0.8)
        row = mark_missing(axes[1], t, dyn["rippled_length"], colour=RIPPLED_COLOUR, reason=_NAN)
        legend_missing(axes[1], [row])
        axes[1].set_ylabel("rippled length (nm)")
    return fig


def energy(results: Results) -> Figure | None:
    """Dynamic runs: the energy audit (kinetic, elastic, external work, dissipated, balance)."""
    dyn = _dynamic(results, "energy_kinetic")
    if dyn is None:
        return None
    t = dyn["time"]
    fig, axes = _time_axes(2, 6.0)
    for name, colour in _ENERGIES:
        if f"energy_{name}" in dyn:
            values, what = dyn[f"energy_{name}"], name.replace("_", " ")
            axes[0].plot(t, values, color=colour, lw=0.8, label=what)
            mark_missing(axes[0], t, values, colour=colour, what=what, reason=_NAN)
    axes[0].set_ylabel("energy (aJ)")
    axes[0].legend(fontsize=8)
    axes[0].set_title(title(results, "energy audit"), fontsize=10)
    if "energy_balance" in dyn:
        axes[1].plot(t, dyn["energy_balance"], color="k", lw=0.8)
        legend_missing(axes[1], [mark_missing(axes[1], t, dyn["energy_balance"], reason=_NAN)])
    axes[1].set_ylabel("KE + U + D − W − E₀ (aJ)")
    return fig
