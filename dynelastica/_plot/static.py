"""PNG figures of a dynelastica results file (layout docs/results.md, physics docs/model.md §5).

``plot_results(h5_path)`` reads the whole file into plain numpy arrays first and then plots. The
file is closed before any plotting, and each figure function sees only the data it draws. Optional
groups (``/harmonic``, ``/shape``, ``/path/contacts``, …) that are missing simply mean fewer curves
or fewer figures. A file that failed part-way (root attribute ``status``) is still plotted, and the
title says so.

Figures written, as ``<stem>_<figure>.png``:

- ``force_deflection``: load against deflection (M–κ̄ for uniform moment, force–penetration and
  contacts for the forest), with the harmonic reference dashed when it was stored;
- ``rippled_length``: rippled arc length and load against path point;
- ``shape``: the stored deformed centrelines, coloured by phase;
- ``size_effect``: F/F_harmonic against δ/ℓ for each tube of a size-effect study;
- ``time_series``, ``energy``: tip motion and the energy audit of a dynamic run;
- ``backbone``: frequency against tip amplitude of a resonance scene (the harmonic backbone dashed),
  with B_eff/B and the damping ratio where stored; ``bias``: frequency against a static bias force;
- ``sweep``: response amplitude against drive frequency, up- and down-sweeps.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import re
import tomllib
from typing import Any

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")  # before pyplot: figures are written to files, never shown

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

DPI = 150
SMOOTH_COLOUR = "tab:blue"
RIPPLED_COLOUR = "tab:red"
HARMONIC_LABEL = "harmonic (linear elastic)"
_SHAPE_STYLES = ("-", "--", ":", "-.")

# The default unit of each dataset, used when a file lacks the ``units`` attribute.
_DEFAULT_UNITS = {
    "force": "nN",
    "deflection": "nm",
    "rippled_length": "nm",
    "moment": "aJ",
    "curvature": "1/nm",
    "contacts": "-",
    "penetration": "nm",
}


@dataclasses.dataclass
class _Series:
    """The datasets of one ``path`` group, name → array, with their units."""

    data: dict[str, np.ndarray]
    units: dict[str, str]

    def get(self, name: str) -> np.ndarray | None:
        return self.data.get(name)

    def unit(self, name: str) -> str:
        return self.units.get(name, _DEFAULT_UNITS.get(name, "-"))


@dataclasses.dataclass
class _Results:
    """Everything the figures need from one results file."""

    stem: str
    attrs: dict[str, Any]
    scene: dict[str, Any]
    path: _Series | None = None
    harmonic: _Series | None = None
    shape: dict[str, np.ndarray] | None = None
    size_effect: dict[str, tuple[_Series, dict[str, Any]]] | None = None
    static: _Series | None = None
    dynamic: dict[str, np.ndarray] | None = None
    resonance: _Series | None = None
    resonance_attrs: dict[str, Any] | None = None
    resonance_harmonic: _Series | None = None
    sweep: _Series | None = None

    @property
    def problem(self) -> str:
        return str(self.attrs.get("problem", ""))


def _text(value: Any) -> Any:
    """h5py may return bytes or numpy scalars for attributes; give str / Python numbers."""
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.generic):
        return value.item()
    return value


def _read_series(group: h5py.Group) -> _Series:
    data, units = {}, {}
    for name, item in group.items():
        if isinstance(item, h5py.Dataset) and item.dtype.kind in "fiub":
            data[name] = np.asarray(item[()], dtype=float)
            if "units" in item.attrs:
                units[name] = str(_text(item.attrs["units"]))
    return _Series(data, units)


def _read(h5_path: pathlib.Path) -> _Results:
    with h5py.File(h5_path, "r") as f:
        attrs = {key: _text(value) for key, value in f.attrs.items()}
        try:
            scene = tomllib.loads(str(attrs.get("scene", "")))
        except tomllib.TOMLDecodeError:
            scene = {}  # the title then falls back to the root attributes
        results = _Results(stem=h5_path.stem, attrs=attrs, scene=scene)
        if isinstance(f.get("path"), h5py.Group):
            results.path = _read_series(f["path"])
        if isinstance(f.get("harmonic/path"), h5py.Group):
            results.harmonic = _read_series(f["harmonic/path"])
        if isinstance(f.get("shape"), h5py.Group) and {"x", "y"} <= set(f["shape"]):
            results.shape = {name: np.asarray(ds[()]) for name, ds in f["shape"].items()}
        if isinstance(f.get("static/path"), h5py.Group):
            results.static = _read_series(f["static/path"])
        if isinstance(f.get("time"), h5py.Dataset) and isinstance(f.get("energy"), h5py.Group):
            results.dynamic = {"time": np.asarray(f["time"][()])}
            if isinstance(f.get("tip/displacement"), h5py.Dataset):
                results.dynamic["tip"] = np.asarray(f["tip/displacement"][()])
            for name, ds in f["energy"].items():
                results.dynamic[f"energy_{name}"] = np.asarray(ds[()])
            if isinstance(f.get("phase/rippled_length"), h5py.Dataset):
                results.dynamic["rippled_length"] = np.asarray(f["phase/rippled_length"][()])
        if isinstance(f.get("resonance"), h5py.Group):
            results.resonance = _read_series(f["resonance"])
            results.resonance_attrs = {k: _text(v) for k, v in f["resonance"].attrs.items()}
            if isinstance(f.get("resonance/harmonic"), h5py.Group):
                results.resonance_harmonic = _read_series(f["resonance/harmonic"])
        if isinstance(f.get("sweep"), h5py.Group):
            results.sweep = _read_series(f["sweep"])
        if isinstance(f.get("size_effect"), h5py.Group):
            results.size_effect = {
                name: (_read_series(g), {k: _text(v) for k, v in g.attrs.items()})
                for name, g in f["size_effect"].items()
                if isinstance(g, h5py.Group)
            }
    return results


# --- labels --------------------------------------------------------------------------------
def _tube_label(results: _Results) -> str:
    if results.size_effect:
        return ""  # one curve per tube: the legend names them
    tube = results.scene.get("tube", {})
    if isinstance(tube, dict) and "preset" in tube:
        return str(tube["preset"])
    return str(results.attrs.get("tube", "custom tube" if tube else ""))


def _title(results: _Results, what: str) -> str:
    parts = [p for p in (results.problem, results.attrs.get("law", ""), _tube_label(results)) if p]
    title = f"{what}: " + ", ".join(str(p) for p in parts)
    name = results.scene.get("title")
    if name:
        title = f"{name}\n{title}"
    status = str(results.attrs.get("status", "complete"))
    if status != "complete":
        title += f"\n[{status[:80]}]"
    return title


def _label(quantity: str, unit: str) -> str:
    return f"{quantity} ({unit})" if unit and unit != "-" else quantity


def _tube_order(groups: dict[str, tuple[_Series, dict[str, Any]]]) -> list[str]:
    """Tube names in order of diameter (attribute) or of the wall count in the name."""

    def key(name: str) -> tuple[float, str]:
        diameter = groups[name][1].get("diameter")
        if diameter is not None:
            return float(diameter), name
        digits = re.match(r"\d+", name)
        return (float(digits.group()) if digits else np.inf), name

    return sorted(groups, key=key)


def _finite_any(*arrays: np.ndarray | None) -> bool:
    return all(a is not None and a.size > 0 for a in arrays) and bool(np.any(np.isfinite(arrays[0])))


# --- figures -------------------------------------------------------------------------------
def _load_axes(results: _Results) -> tuple[str, str, str, str]:
    """(x dataset, y dataset, x label, y label) of the load–deflection figure for this problem."""
    path = results.path
    assert path is not None
    if results.problem == "uniform-moment":
        return (
            "curvature",
            "moment",
            _label("mean curvature κ̄", path.unit("curvature")),
            _label("moment M", path.unit("moment")),
        )
    if results.problem == "forest":
        return (
            "deflection",
            "force",
            _label("penetration", path.unit("deflection")),
            _label("indenter force", path.unit("force")),
        )
    force = "total central force" if results.problem == "three-point" else "force"
    return (
        "deflection",
        "force",
        _label("deflection", path.unit("deflection")),
        _label(force, path.unit("force")),
    )


def _force_deflection(results: _Results) -> Figure | None:
    path = results.path
    if path is None:
        return None
    x_name, y_name, x_label, y_label = _load_axes(results)
    x, y = path.get(x_name), path.get(y_name)
    if not _finite_any(x, y):
        return None
    contacts = path.get("contacts") if results.problem == "forest" else None
    if contacts is not None and contacts.shape != x.shape:
        contacts = None  # a per-tube layout is not a per-point count; leave it out
    panels = 2 if contacts is not None else 1
    fig, axes = plt.subplots(
        panels,
        1,
        figsize=(6.4, 4.8 if panels == 1 else 6.4),
        sharex=True,
        layout="constrained",
        squeeze=False,
    )
    ax = axes[0, 0]
    ax.plot(x, y, "-", color="k", label=str(results.attrs.get("law", "")) or "model")
    harmonic = results.harmonic
    if harmonic is not None and _finite_any(harmonic.get(x_name), harmonic.get(y_name)):
        ax.plot(harmonic.get(x_name), harmonic.get(y_name), "--", color="0.5", label=HARMONIC_LABEL)
    static = results.static
    if static is not None and _finite_any(static.get(x_name), static.get(y_name)):
        ax.plot(
            static.get(x_name),
            static.get(y_name),
            ":",
            color="tab:orange",
            lw=2,
            label="static solution (rate → 0)",
        )
    ax.set_ylabel(y_label)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(
        _title(results, "load–deflection" if results.problem != "uniform-moment" else "moment–curvature"),
        fontsize=10,
    )
    if contacts is not None:
        axes[1, 0].step(x, contacts, where="mid", color="k")
        axes[1, 0].set_ylabel("touching tubes")
        axes[1, 0].grid(alpha=0.3)
    axes[-1, 0].set_xlabel(x_label)
    return fig


def _rippled_length(results: _Results) -> Figure | None:
    path = results.path
    if path is None or not _finite_any(path.get("rippled_length")):
        return None
    rippled = path.get("rippled_length")
    index = np.arange(rippled.shape[0])
    _, load_name, _, load_label = _load_axes(results)
    load = path.get(load_name)
    has_load = load is not None and load.shape == rippled.shape
    # Two stacked panels rather than a twin axis: two y scales on one axis are easy to misread.
    fig, axes = plt.subplots(
        2 if has_load else 1,
        1,
        figsize=(6.4, 6.0 if has_load else 4.0),
        sharex=True,
        layout="constrained",
        squeeze=False,
    )
    axes[0, 0].plot(index, rippled, "-", color=RIPPLED_COLOUR)
    axes[0, 0].set_ylabel(_label("rippled length", path.unit("rippled_length")))
    axes[0, 0].set_title(_title(results, "rippled length along the load path"), fontsize=10)
    if has_load:
        axes[1, 0].plot(index, load, "-", color="k")
        axes[1, 0].set_ylabel(load_label)
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("path point")
    return fig


def _phase_segments(x: np.ndarray, y: np.ndarray, rippled: np.ndarray):
    """Segments between consecutive nodes, and whether each is rippled (either end rippled,
    so that a rippled region one node wide still shows)."""
    points = np.stack([x, y], axis=-1)
    segments = np.stack([points[:-1], points[1:]], axis=1)
    return segments, (rippled[:-1] > 0) | (rippled[1:] > 0)


def _shape(results: _Results) -> Figure | None:
    shape = results.shape
    if shape is None:
        return None
    xs, ys = np.atleast_2d(shape["x"]), np.atleast_2d(shape["y"])
    if xs.size == 0 or xs.shape != ys.shape or xs.shape[1] < 2:
        return None
    flags = np.atleast_2d(shape.get("rippled", np.zeros_like(xs)))
    indices = np.asarray(shape.get("path_index", np.arange(xs.shape[0]))).reshape(-1)
    fig, ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")
    handles = [
        Line2D([], [], color=SMOOTH_COLOUR, label="smooth"),
        Line2D([], [], color=RIPPLED_COLOUR, label="rippled"),
    ]
    for k, (x, y, rippled) in enumerate(zip(xs, ys, flags, strict=True)):
        style = _SHAPE_STYLES[k % len(_SHAPE_STYLES)]
        segments, is_rippled = _phase_segments(x, y, rippled)
        colours = np.where(is_rippled, RIPPLED_COLOUR, SMOOTH_COLOUR)
        ax.add_collection(LineCollection(segments, colors=colours, linestyles=style, linewidths=2))
        label = f"path point {int(indices[k])}" if k < indices.size else f"shape {k}"
        label += _load_note(results, int(indices[k]) if k < indices.size else None)
        handles.append(Line2D([], [], color="0.3", linestyle=style, label=label))
    ax.autoscale_view()
    # docs/results.md fixes /shape/x and /shape/y in nm.
    ax.set_xlabel("x (nm)")
    ax.set_ylabel("y (nm)")
    ax.grid(alpha=0.3)
    ax.legend(handles=handles, fontsize=8)
    ax.set_title(_title(results, "deformed shapes (axes not to equal scale)"), fontsize=10)
    return fig


def _load_note(results: _Results, index: int | None) -> str:
    """' (F = … nN)' or ' (M = … aJ)' for the legend of a shape, when the path has it."""
    if index is None or results.path is None:
        return ""
    name, symbol = ("moment", "M") if results.problem == "uniform-moment" else ("force", "F")
    values = results.path.get(name)
    if values is None or not 0 <= index < values.shape[0]:
        return ""
    return f" ({symbol} = {values[index]:.4g} {results.path.unit(name)})"


def _size_effect(results: _Results) -> Figure | None:
    groups = results.size_effect
    if not groups:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    nucleation_marked = False
    for name in _tube_order(groups):
        series, attrs = groups[name]
        deflection, ratio = series.get("deflection"), series.get("force_ratio")
        half_span = attrs.get("half_span")
        if not _finite_any(deflection, ratio) or not half_span:
            continue
        relative = deflection / float(half_span)
        (line,) = ax.plot(relative, ratio, "-", label=f"{name} (ℓ = {float(half_span):.4g} nm)")
        nucleation = attrs.get("nucleation_deflection")
        if nucleation is not None and np.isfinite(nucleation):
            at = float(nucleation) / float(half_span)
            ok = np.isfinite(relative) & np.isfinite(ratio)
            if ok.any() and relative[ok].min() <= at <= relative[ok].max():
                ax.plot(
                    [at],
                    [np.interp(at, relative[ok], ratio[ok])],
                    "o",
                    color=line.get_color(),
                    mfc="none",
                    ms=8,
                )
                nucleation_marked = True
    if not ax.lines:
        plt.close(fig)
        return None
    handles = ax.get_legend_handles_labels()[0]
    if nucleation_marked:  # one legend entry for the markers of all tubes, after the tubes
        handles.append(
            Line2D([], [], marker="o", mfc="none", ms=8, ls="none", color="0.3", label="H nucleates")
        )
    ax.axhline(1.0, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("central deflection / half-span δ/ℓ")
    ax.set_ylabel("force ratio F / F_harmonic")
    ax.grid(alpha=0.3)
    ax.legend(handles=handles)
    ax.set_title(_title(results, "size effect in three-point bending"), fontsize=10)
    return fig


def _dynamic(results: _Results, key: str) -> dict | None:
    """The file's dynamic record if it has saves and the series ``key``, else None."""
    dyn = results.dynamic
    if dyn is None or key not in dyn or dyn["time"].size == 0:
        return None
    return dyn


def _time_axes(rows: int, height: float):
    """A figure of ``rows`` stacked axes (1-D array) sharing the time axis, gridded, the last labelled."""
    fig, axes = plt.subplots(rows, 1, figsize=(6.4, height), sharex=True, layout="constrained", squeeze=False)
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (ps)")
    return fig, axes[:, 0]


def _time_series(results: _Results) -> Figure | None:
    """Dynamic runs: tip displacement and rippled length against time."""
    dyn = _dynamic(results, "tip")
    if dyn is None:
        return None
    t = dyn["time"]
    has_rippled = "rippled_length" in dyn and np.any(dyn["rippled_length"] > 0)
    fig, axes = _time_axes(2 if has_rippled else 1, 6.0 if has_rippled else 4.0)
    axes[0].plot(t, dyn["tip"][:, 1], color="k", lw=0.8, label="transverse")
    axes[0].plot(t, dyn["tip"][:, 0], color="0.5", lw=0.8, label="axial")
    axes[0].set_ylabel("tip displacement (nm)")
    axes[0].legend()
    axes[0].set_title(_title(results, "tip motion"), fontsize=10)
    if has_rippled:
        axes[1].plot(t, dyn["rippled_length"], color=RIPPLED_COLOUR, lw=0.8)
        axes[1].set_ylabel("rippled length (nm)")
    return fig


def _energy(results: _Results) -> Figure | None:
    """Dynamic runs: the energy audit (kinetic, elastic, external work, dissipated, balance)."""
    dyn = _dynamic(results, "energy_kinetic")
    if dyn is None:
        return None
    t = dyn["time"]
    fig, axes = _time_axes(2, 6.0)
    for name, colour in (
        ("kinetic", "tab:blue"),
        ("elastic", "tab:green"),
        ("external_work", "k"),
        ("dissipated", "tab:red"),
    ):
        if f"energy_{name}" in dyn:
            axes[0].plot(t, dyn[f"energy_{name}"], color=colour, lw=0.8, label=name.replace("_", " "))
    axes[0].set_ylabel("energy (aJ)")
    axes[0].legend(fontsize=8)
    axes[0].set_title(_title(results, "energy audit"), fontsize=10)
    if "energy_balance" in dyn:
        axes[1].plot(t, dyn["energy_balance"], color="k", lw=0.8)
    axes[1].set_ylabel("KE + U + D − W − E₀ (aJ)")
    return fig


MHZ = 1e6 / (2 * np.pi)  # rad/ps → MHz


def _backbone(results: _Results) -> Figure | None:
    """Resonance scenes: frequency (MHz) and B_eff/B against tip amplitude."""
    res = results.resonance
    if res is None or res.get("amplitude") is None or res.get("amplitude").size == 0:
        return None
    a, w = res.get("amplitude"), res.get("angular_frequency")
    omega1 = float(results.resonance_attrs.get("linear_angular_frequency", np.nan))
    zeta = res.get("damping_ratio")
    fig, axes = plt.subplots(
        2 if zeta is None else 3,
        1,
        figsize=(6.4, 7.0 if zeta is None else 9.0),
        sharex=True,
        layout="constrained",
    )
    order = np.argsort(a)
    law = str(results.attrs.get("law", ""))
    axes[0].plot(
        a[order],
        w[order] * MHZ,
        "o-",
        color=RIPPLED_COLOUR,
        label=f"{law} ({results.resonance_attrs.get('method', '')})",
    )
    axes[1].plot(a[order], (w[order] / omega1) ** 2, "o-", color=RIPPLED_COLOUR, label=law)
    h = results.resonance_harmonic
    if h is not None and h.get("amplitude") is not None:
        ho = np.argsort(h.get("amplitude"))
        ha, hw = h.get("amplitude")[ho], h.get("angular_frequency")[ho]
        axes[0].plot(ha, hw * MHZ, "s--", color=SMOOTH_COLOUR, label=HARMONIC_LABEL)
        axes[1].plot(ha, (hw / omega1) ** 2, "s--", color=SMOOTH_COLOUR, label=HARMONIC_LABEL)
    a0 = float(results.resonance_attrs.get("rippling_amplitude", np.nan))
    for ax in axes:
        ax.grid(alpha=0.3)
        if np.isfinite(a0):
            ax.axvline(a0, color="0.5", lw=0.8, ls=":")
    axes[0].axhline(omega1 * MHZ, color="0.5", lw=0.8)
    axes[0].set_ylabel("frequency (MHz)")
    axes[0].legend(fontsize=8)
    axes[0].set_title(_title(results, "backbone"), fontsize=10)
    axes[1].set_ylabel("B_eff / B = (ω/ω₁)²")
    if zeta is not None:
        axes[2].plot(a[order], zeta[order], "o-", color="k")
        axes[2].set_ylabel("damping ratio ζ")
    axes[-1].set_xlabel("tip amplitude (nm)" + ("; dotted: rippling amplitude" if np.isfinite(a0) else ""))
    return fig


def _bias(results: _Results) -> Figure | None:
    res = results.resonance
    if res is None or res.get("bias") is None:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    ax.plot(res.get("bias"), res.get("bias_angular_frequency") * MHZ, "o-", color="k")
    ax.set_xlabel("static bias force (nN/nm)")
    ax.set_ylabel("small-oscillation frequency (MHz)")
    ax.grid(alpha=0.3)
    ax.set_title(_title(results, "frequency under a DC bias"), fontsize=10)
    return fig


def _sweep(results: _Results) -> Figure | None:
    sw = results.sweep
    if sw is None or sw.get("drive_frequency") is None:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    f = sw.get("drive_frequency") * MHZ
    ax.plot(f, sw.get("amplitude_up"), color=RIPPLED_COLOUR, label="up-sweep")
    ax.plot(f, sw.get("amplitude_down"), color=SMOOTH_COLOUR, ls="--", label="down-sweep")
    ax.set_xlabel("drive frequency (MHz)")
    ax.set_ylabel("tip amplitude (nm)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(_title(results, "driven sweep"), fontsize=10)
    return fig


_FIGURES = {
    "force_deflection": _force_deflection,
    "rippled_length": _rippled_length,
    "shape": _shape,
    "size_effect": _size_effect,
    "time_series": _time_series,
    "energy": _energy,
    "backbone": _backbone,
    "bias": _bias,
    "sweep": _sweep,
}


def plot_results(h5_path: str | os.PathLike, out_dir: str | os.PathLike | None = None) -> list[pathlib.Path]:
    """Write the PNG figures of one results file and return their paths.

    Args:
        h5_path: a results file written by ``dynelastica run`` (docs/results.md).
        out_dir: where to write; default, the folder of ``h5_path`` (created if missing).

    Returns:
        The paths written, ``<out_dir>/<stem>_<figure>.png``, in the order of ``_FIGURES``; figures
        whose data the file lacks are skipped.
    """
    h5_path = pathlib.Path(h5_path)
    results = _read(h5_path)
    out = pathlib.Path(out_dir) if out_dir is not None else h5_path.parent
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, make in _FIGURES.items():
        fig = make(results)
        if fig is None:
            continue
        target = out / f"{results.stem}_{name}.png"
        try:
            fig.savefig(target, dpi=DPI)
        finally:
            plt.close(fig)  # figures are many across a batch; do not let pyplot keep them alive
        written.append(target)
    return written
