"""Styles, titles and figure helpers shared by the figure modules.

matplotlib is imported inside the functions that draw, never at module import. Figures are built as
``matplotlib.figure.Figure`` objects directly (no pyplot, no backend switch), so they can be saved
with ``fig.savefig`` anywhere and shown in a notebook under the user's own backend.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .reader import Results

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

SMOOTH_COLOUR = "tab:blue"
RIPPLED_COLOUR = "tab:red"
HARMONIC_LABEL = "harmonic (linear elastic)"
MHZ = 1e6 / (2 * np.pi)  # rad/ps → MHz

# Missing points (NaN in a plotted array): an "x" per point on a row at the bottom of the axes.
MISSING_GID = "missing-points"  # the gid of the marker row, so tests and users can find it
MISSING_MARKER = "x"
MISSING_HEIGHT = 0.03  # of the axes height, above its bottom edge


def new_figure(rows: int, height: float, width: float = 6.4) -> tuple[Figure, np.ndarray]:
    """A figure of ``rows`` stacked axes sharing x (a 1-D array of axes), constrained layout."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)
    return fig, axes[:, 0]


def tube_label(results: Results) -> str:
    if results.size_effect:
        return ""  # one curve per tube: the legend names them
    tube = results.scene.get("tube", {})
    if isinstance(tube, dict) and "preset" in tube:
        return str(tube["preset"])
    return str(results.attrs.get("tube", "custom tube" if tube else ""))


def title(results: Results, what: str) -> str:
    parts = [p for p in (results.problem, results.attrs.get("law", ""), tube_label(results)) if p]
    text = f"{what}: " + ", ".join(str(p) for p in parts)
    name = results.scene.get("title")
    if name:
        text = f"{name}\n{text}"
    status = str(results.attrs.get("status", "complete"))
    if status != "complete":
        text += f"\n[{status[:80]}]"
    return text


def label(quantity: str, unit: str) -> str:
    return f"{quantity} ({unit})" if unit and unit != "-" else quantity


def finite_any(*arrays: np.ndarray | None) -> bool:
    return all(a is not None and a.size > 0 for a in arrays) and bool(np.any(np.isfinite(arrays[0])))


def _plural(count: int, noun: str) -> str:
    return f"{count} {noun}{'' if count == 1 else 's'}"


def mark_missing(
    ax: Axes,
    x: np.ndarray | None,
    y: np.ndarray | None,
    *,
    colour: str = "k",
    what: str = "",
    reason: str = "not converged",
) -> Line2D | None:
    """Show the points of the series (x, y) that a line cannot draw (NaN or ±inf in x or y).

    Each such point gets an "x" in ``colour`` on a row at the bottom of the axes, at its abscissa, and
    the row is labelled "<what>: N points <reason>" for the legend. A point whose abscissa is itself
    missing cannot be placed: the label counts it separately. Returns the marker row (gid
    ``MISSING_GID``), or None when nothing is missing.
    """
    if x is None or y is None or np.shape(x) != np.shape(y):
        return None
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    missing = ~(np.isfinite(x) & np.isfinite(y))
    if not missing.any():
        return None
    placed = missing & np.isfinite(x)
    text = _plural(int(missing.sum()), "point") + f" {reason}"
    if (missing & ~placed).any():
        text += f" ({int((missing & ~placed).sum())} without abscissa)"
    (row,) = ax.plot(
        x[placed],
        np.full(int(placed.sum()), MISSING_HEIGHT),
        ls="none",
        marker=MISSING_MARKER,
        ms=7,
        mew=1.5,
        color=colour,
        transform=ax.get_xaxis_transform(),  # x in data, y in axes fraction: y-limits unchanged
        clip_on=False,
        zorder=5,
        label=f"{what}: {text}" if what else text,
        gid=MISSING_GID,
    )
    return row


def legend_missing(ax: Axes, rows: list[Line2D | None]) -> None:
    """A legend of the missing-point rows alone, for axes that otherwise have no legend."""
    handles = [row for row in rows if row is not None]
    if handles:
        ax.legend(handles=handles, fontsize=8)
