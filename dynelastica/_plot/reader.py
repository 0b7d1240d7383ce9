"""Reading a results file (layout docs/results.md) into plain numpy arrays for the figures.

Only h5py and numpy: nothing here imports the rest of dynelastica or matplotlib. The whole file is
read at once, so that the figures never touch an open file and each sees only the data it draws.
Optional groups that are missing are left as ``None``.
"""

from __future__ import annotations

import dataclasses
import tomllib
from typing import Any

import h5py
import numpy as np

# The default unit of each dataset, used when a file lacks the ``units`` attribute.
DEFAULT_UNITS = {
    "force": "nN",
    "deflection": "nm",
    "rippled_length": "nm",
    "moment": "aJ",
    "curvature": "1/nm",
    "contacts": "-",
    "penetration": "nm",
}

# Root attributes every results file has (docs/results.md, "Root attributes"), even a failed one.
REQUIRED_ATTRS = ("problem", "version")


@dataclasses.dataclass
class Series:
    """The numeric datasets of one group (e.g. ``path``), name → array, with their units."""

    data: dict[str, np.ndarray]
    units: dict[str, str]

    def get(self, name: str) -> np.ndarray | None:
        return self.data.get(name)

    def unit(self, name: str) -> str:
        return self.units.get(name, DEFAULT_UNITS.get(name, "-"))


@dataclasses.dataclass
class Results:
    """Everything the figures need from one results file."""

    stem: str
    attrs: dict[str, Any]
    scene: dict[str, Any]
    path: Series | None = None
    harmonic: Series | None = None
    shape: dict[str, np.ndarray] | None = None
    size_effect: dict[str, tuple[Series, dict[str, Any]]] | None = None
    static: Series | None = None
    dynamic: dict[str, np.ndarray] | None = None
    resonance: Series | None = None
    resonance_attrs: dict[str, Any] | None = None
    resonance_harmonic: Series | None = None
    sweep: Series | None = None

    @property
    def problem(self) -> str:
        return str(self.attrs.get("problem", ""))


def is_results_file(f: h5py.File) -> bool:
    """Whether ``f`` has the root attributes of a dynelastica results file."""
    return all(name in f.attrs for name in REQUIRED_ATTRS)


def _text(value: Any) -> Any:
    """h5py may return bytes or numpy scalars for attributes; give str / Python numbers."""
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.generic):
        return value.item()
    return value


def _attrs(item: h5py.Group | h5py.File) -> dict[str, Any]:
    return {key: _text(value) for key, value in item.attrs.items()}


def _read_series(group: h5py.Group) -> Series:
    data, units = {}, {}
    for name, item in group.items():
        if isinstance(item, h5py.Dataset) and item.dtype.kind in "fiub":
            data[name] = np.asarray(item[()], dtype=float)
            if "units" in item.attrs:
                units[name] = str(_text(item.attrs["units"]))
    return Series(data, units)


def _group_series(f: h5py.File, name: str) -> Series | None:
    return _read_series(f[name]) if isinstance(f.get(name), h5py.Group) else None


def _read_dynamic(f: h5py.File) -> dict[str, np.ndarray] | None:
    if not (isinstance(f.get("time"), h5py.Dataset) and isinstance(f.get("energy"), h5py.Group)):
        return None
    dynamic = {"time": np.asarray(f["time"][()])}
    if isinstance(f.get("tip/displacement"), h5py.Dataset):
        dynamic["tip"] = np.asarray(f["tip/displacement"][()])
    for name, ds in f["energy"].items():
        dynamic[f"energy_{name}"] = np.asarray(ds[()])
    if isinstance(f.get("phase/rippled_length"), h5py.Dataset):
        dynamic["rippled_length"] = np.asarray(f["phase/rippled_length"][()])
    return dynamic


def _read_resonance(f: h5py.File, results: Results) -> None:
    if not isinstance(f.get("resonance"), h5py.Group):
        return
    results.resonance = _read_series(f["resonance"])
    results.resonance_attrs = _attrs(f["resonance"])
    results.resonance_harmonic = _group_series(f, "resonance/harmonic")


def _read_size_effect(f: h5py.File) -> dict[str, tuple[Series, dict[str, Any]]] | None:
    if not isinstance(f.get("size_effect"), h5py.Group):
        return None
    return {
        name: (_read_series(g), _attrs(g))
        for name, g in f["size_effect"].items()
        if isinstance(g, h5py.Group)
    }


def read(f: h5py.File, stem: str) -> Results:
    """All the figure data of the open results file ``f``; ``stem`` names its figures."""
    attrs = _attrs(f)
    try:
        scene = tomllib.loads(str(attrs.get("scene", "")))
    except tomllib.TOMLDecodeError:
        scene = {}  # the title then falls back to the root attributes
    results = Results(stem=stem, attrs=attrs, scene=scene)
    results.path = _group_series(f, "path")
    results.harmonic = _group_series(f, "harmonic/path")
    if isinstance(f.get("shape"), h5py.Group) and {"x", "y"} <= set(f["shape"]):
        results.shape = {name: np.asarray(ds[()]) for name, ds in f["shape"].items()}
    results.static = _group_series(f, "static/path")
    results.dynamic = _read_dynamic(f)
    _read_resonance(f, results)
    results.sweep = _group_series(f, "sweep")
    results.size_effect = _read_size_effect(f)
    return results
