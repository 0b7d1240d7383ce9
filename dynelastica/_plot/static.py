"""Figures of a load path (static or quasi-static; physics docs/model.md §5).

- ``force_deflection``: load against deflection (M–κ̄ for uniform moment, force–penetration and
  contacts for the forest), the harmonic reference dashed and the static solution dotted when stored;
- ``rippled_length``: rippled arc length and load against path point;
- ``shape``: the stored deformed centrelines, coloured by phase;
- ``size_effect``: F/F_harmonic against δ/ℓ for each tube of a size-effect study.

Each function returns None when the file lacks its data.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

import numpy as np

from .common import (
    HARMONIC_LABEL,
    RIPPLED_COLOUR,
    SMOOTH_COLOUR,
    finite_any,
    label,
    legend_missing,
    mark_missing,
    new_figure,
    title,
)
from .reader import Results, Series

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

_SHAPE_STYLES = ("-", "--", ":", "-.")


#: how a problem's path is drawn: (x dataset, y dataset, x label, y label, load symbol); problems not
#: listed are force against deflection. A figure reads only the file, so it keys on the file's
#: ``problem`` attribute (the scene registry's names).
_AXES = {
    "uniform-moment": ("curvature", "moment", "mean curvature κ̄", "moment M", "M"),
    "forest": ("deflection", "force", "penetration", "indenter force", "F"),
    "three-point": ("deflection", "force", "deflection", "total central force", "F"),
}
_DEFAULT_AXES = ("deflection", "force", "deflection", "force", "F")


def load_axes(results: Results) -> tuple[str, str, str, str]:
    """(x dataset, y dataset, x label, y label) of the load–deflection figure for this problem."""
    path = results.path
    assert path is not None
    x_name, y_name, x_label, y_label, _ = _AXES.get(results.problem, _DEFAULT_AXES)
    return x_name, y_name, label(x_label, path.unit(x_name)), label(y_label, path.unit(y_name))


def _load_curves(ax: Axes, results: Results, x_name: str, y_name: str) -> None:
    """The model's load path (solid), the harmonic reference (dashed) and the static solution."""
    path = results.path
    assert path is not None
    x, y = path.get(x_name), path.get(y_name)
    ax.plot(x, y, "-", color="k", label=str(results.attrs.get("law", "")) or "model")
    mark_missing(ax, x, y, colour="k")
    harmonic = results.harmonic
    if harmonic is not None and finite_any(harmonic.get(x_name), harmonic.get(y_name)):
        hx, hy = harmonic.get(x_name), harmonic.get(y_name)
        ax.plot(hx, hy, "--", color="0.5", label=HARMONIC_LABEL)
        mark_missing(ax, hx, hy, colour="0.5", what="harmonic")
    static = results.static
    if static is not None and finite_any(static.get(x_name), static.get(y_name)):
        sx, sy = static.get(x_name), static.get(y_name)
        ax.plot(sx, sy, ":", color="tab:orange", lw=2, label="static solution (rate → 0)")
        mark_missing(ax, sx, sy, colour="tab:orange", what="static")


def force_deflection(results: Results) -> Figure | None:
    path = results.path
    if path is None:
        return None
    x_name, y_name, x_label, y_label = load_axes(results)
    x, y = path.get(x_name), path.get(y_name)
    if not finite_any(x, y):
        return None
    contacts = path.get("contacts")  # forest indentation: the touching tubes per point
    if contacts is not None and contacts.shape != x.shape:
        contacts = None  # a per-tube layout is not a per-point count; leave it out
    panels = 2 if contacts is not None else 1
    fig, axes = new_figure(panels, 4.8 if panels == 1 else 6.4)
    ax = axes[0]
    _load_curves(ax, results, x_name, y_name)
    ax.set_ylabel(y_label)
    ax.grid(alpha=0.3)
    ax.legend()
    what = "moment–curvature" if y_name == "moment" else "load–deflection"
    ax.set_title(title(results, what), fontsize=10)
    if contacts is not None:
        axes[1].step(x, contacts, where="mid", color="k")
        legend_missing(axes[1], [mark_missing(axes[1], x, contacts)])
        axes[1].set_ylabel("touching tubes")
        axes[1].grid(alpha=0.3)
    axes[-1].set_xlabel(x_label)
    return fig


def rippled_length(results: Results) -> Figure | None:
    path = results.path
    if path is None or not finite_any(path.get("rippled_length")):
        return None
    rippled = path.get("rippled_length")
    index = np.arange(rippled.shape[0])
    _, load_name, _, load_label = load_axes(results)
    load = path.get(load_name)
    has_load = load is not None and load.shape == rippled.shape
    # Two stacked panels rather than a twin axis: two y scales on one axis are easy to misread.
    fig, axes = new_figure(2 if has_load else 1, 6.0 if has_load else 4.0)
    axes[0].plot(index, rippled, "-", color=RIPPLED_COLOUR)
    legend_missing(axes[0], [mark_missing(axes[0], index, rippled, colour=RIPPLED_COLOUR)])
    axes[0].set_ylabel(label("rippled length", path.unit("rippled_length")))
    axes[0].set_title(title(results, "rippled length along the load path"), fontsize=10)
    if has_load:
        axes[1].plot(index, load, "-", color="k")
        legend_missing(axes[1], [mark_missing(axes[1], index, load)])
        axes[1].set_ylabel(load_label)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("path point")
    return fig


def _phase_segments(x: np.ndarray, y: np.ndarray, rippled: np.ndarray):
    """Segments between consecutive nodes, and whether each is rippled (either end rippled,
    so that a rippled region one node wide still shows)."""
    points = np.stack([x, y], axis=-1)
    segments = np.stack([points[:-1], points[1:]], axis=1)
    return segments, (rippled[:-1] > 0) | (rippled[1:] > 0)


def _load_note(results: Results, index: int | None) -> str:
    """' (F = … nN)' or ' (M = … aJ)' for the legend of a shape, when the path has it."""
    if index is None or results.path is None:
        return ""
    _, name, _, _, symbol = _AXES.get(results.problem, _DEFAULT_AXES)
    values = results.path.get(name)
    if values is None or not 0 <= index < values.shape[0]:
        return ""
    return f" ({symbol} = {values[index]:.4g} {results.path.unit(name)})"


def _shape_label(results: Results, k: int, indices: np.ndarray, x: np.ndarray, y: np.ndarray) -> str:
    """The legend text of shape ``k``: its path point, the load there, and any nodes missing."""
    index = int(indices[k]) if k < indices.size else None
    text = f"path point {index}" if index is not None else f"shape {k}"
    text += _load_note(results, index)
    missing = int(np.sum(~(np.isfinite(x) & np.isfinite(y))))
    if missing:  # a NaN node breaks its two segments: say so rather than leave a silent gap
        text += f"; {missing} node{'' if missing == 1 else 's'} missing"
    return text


def shape(results: Results) -> Figure | None:
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    shapes = results.shape
    if shapes is None:
        return None
    xs, ys = np.atleast_2d(shapes["x"]), np.atleast_2d(shapes["y"])
    if xs.size == 0 or xs.shape != ys.shape or xs.shape[1] < 2:
        return None
    flags = np.atleast_2d(shapes.get("rippled", np.zeros_like(xs)))
    indices = np.asarray(shapes.get("path_index", np.arange(xs.shape[0]))).reshape(-1)
    fig, (ax,) = new_figure(1, 4.2, width=7.0)
    handles = [
        Line2D([], [], color=SMOOTH_COLOUR, label="smooth"),
        Line2D([], [], color=RIPPLED_COLOUR, label="rippled"),
    ]
    for k, (x, y, rippled) in enumerate(zip(xs, ys, flags, strict=True)):
        style = _SHAPE_STYLES[k % len(_SHAPE_STYLES)]
        segments, is_rippled = _phase_segments(x, y, rippled)
        colours = np.where(is_rippled, RIPPLED_COLOUR, SMOOTH_COLOUR)
        ax.add_collection(LineCollection(segments, colors=colours, linestyles=style, linewidths=2))
        text = _shape_label(results, k, indices, x, y)
        handles.append(Line2D([], [], color="0.3", linestyle=style, label=text))
    ax.autoscale_view()
    # docs/results.md fixes /shape/x and /shape/y in nm.
    ax.set_xlabel("x (nm)")
    ax.set_ylabel("y (nm)")
    ax.grid(alpha=0.3)
    ax.legend(handles=handles, fontsize=8)
    ax.set_title(title(results, "deformed shapes (axes not to equal scale)"), fontsize=10)
    return fig


def _tube_order(groups: dict[str, tuple[Series, dict[str, Any]]]) -> list[str]:
    """Tube names in order of diameter (attribute) or of the wall count in the name."""

    def key(name: str) -> tuple[float, str]:
        diameter = groups[name][1].get("diameter")
        if diameter is not None:
            return float(diameter), name
        digits = re.match(r"\d+", name)
        return (float(digits.group()) if digits else np.inf), name

    return sorted(groups, key=key)


def _size_effect_tube(ax: Axes, name: str, series: Series, attrs: dict[str, Any]) -> bool | None:
    """One tube's F/F_harmonic curve and its nucleation marker: None if not drawn, else whether the
    nucleation point was marked."""
    deflection, ratio = series.get("deflection"), series.get("force_ratio")
    half_span = attrs.get("half_span")
    if not finite_any(deflection, ratio) or not half_span:
        return None
    relative = deflection / float(half_span)
    (line,) = ax.plot(relative, ratio, "-", label=f"{name} (ℓ = {float(half_span):.4g} nm)")
    mark_missing(ax, relative, ratio, colour=line.get_color(), what=name)
    nucleation = attrs.get("nucleation_deflection")
    if nucleation is None or not np.isfinite(nucleation):
        return False
    at = float(nucleation) / float(half_span)
    ok = np.isfinite(relative) & np.isfinite(ratio)
    if not (ok.any() and relative[ok].min() <= at <= relative[ok].max()):
        return False
    at_ratio = np.interp(at, relative[ok], ratio[ok])
    ax.plot([at], [at_ratio], "o", color=line.get_color(), mfc="none", ms=8)
    return True


def size_effect(results: Results) -> Figure | None:
    from matplotlib.lines import Line2D

    groups = results.size_effect
    if not groups:
        return None
    fig, (ax,) = new_figure(1, 4.8)
    drawn = [_size_effect_tube(ax, name, *groups[name]) for name in _tube_order(groups)]
    if not ax.lines:
        return None
    handles = ax.get_legend_handles_labels()[0]
    if any(drawn):  # one legend entry for the markers of all tubes, after the tubes
        handles.append(
            Line2D([], [], marker="o", mfc="none", ms=8, ls="none", color="0.3", label="H nucleates")
        )
    ax.axhline(1.0, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("central deflection / half-span δ/ℓ")
    ax.set_ylabel("force ratio F / F_harmonic")
    ax.grid(alpha=0.3)
    ax.legend(handles=handles)
    ax.set_title(title(results, "size effect in three-point bending"), fontsize=10)
    return fig
