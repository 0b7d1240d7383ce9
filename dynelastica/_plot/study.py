"""The figure of a study's file (docs/results.md, "Studies"): B_eff/B against tip amplitude, one curve
per combination of the study's other axes, for the lanes that computed frequencies (resonance lanes).
Lanes without a value (NaN) are marked at the bottom of the axes, as on every figure."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from .common import mark_missing, new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

AMPLITUDE_KEY = "resonance.amplitudes"


@dataclasses.dataclass
class StudyData:
    """What the study figure needs, read from the file at once."""

    stem: str
    title: str
    status: str
    keys: list[str]
    coordinates: list[dict[str, Any]]
    #: lane → (amplitude nm, B_eff/B) of its /resonance group
    lanes: dict[int, tuple[np.ndarray, np.ndarray]]


def is_study_file(f: h5py.File) -> bool:
    kind = f.attrs.get("kind", "")
    return (kind.decode() if isinstance(kind, bytes) else str(kind)) == "study" and "study" in f


def _value(raw):
    value = raw.decode() if isinstance(raw, bytes) else raw
    if isinstance(value, str) and value.startswith("{"):
        return json.loads(value)
    return value.item() if isinstance(value, np.generic) else value


def read_study(f: h5py.File, stem: str) -> StudyData:
    g = f["study"]
    keys = [k.decode() if isinstance(k, bytes) else str(k) for k in g.attrs["keys"]]
    columns = {key: [_value(v) for v in g[key][()]] for key in keys}
    n = g["lane"].shape[0]
    lanes = {}
    for name, lane in f.get("lanes", {}).items():
        if "resonance/stiffness_ratio" in lane:
            lanes[int(name)] = (
                np.asarray(lane["resonance/amplitude"][()], dtype=float),
                np.asarray(lane["resonance/stiffness_ratio"][()], dtype=float),
            )
    scene = f.attrs.get("scene", "")
    try:
        title = str(
            tomllib.loads(scene.decode() if isinstance(scene, bytes) else str(scene)).get("title", "")
        )
    except tomllib.TOMLDecodeError:
        title = ""
    status = f.attrs.get("status", "complete")
    return StudyData(
        stem=stem,
        title=title,
        status=status.decode() if isinstance(status, bytes) else str(status),
        keys=keys,
        coordinates=[{key: columns[key][k] for key in keys} for k in range(n)],
        lanes=lanes,
    )


def _curve_label(coords: dict[str, Any]) -> str:
    return ", ".join(
        f"{key.split('.')[-1]}={v:g}" if isinstance(v, float) else f"{key.split('.')[-1]}={v}"
        for key, v in coords.items()
    )


def stiffness(data: StudyData) -> Figure | None:
    """B_eff/B = (ω/ω₁)² against tip amplitude: one curve per combination of the axes other than
    ``resonance.amplitudes`` (a lane's amplitudes, and those of lanes differing only in amplitude,
    make one curve). None when no lane has a /resonance group."""
    if not data.lanes:
        return None
    curves: dict[str, list[int]] = {}
    for k in sorted(data.lanes):
        others = {key: v for key, v in data.coordinates[k].items() if key != AMPLITUDE_KEY}
        curves.setdefault(_curve_label(others), []).append(k)
    fig, axes = new_figure(1, 4.2, 7.0)
    ax = axes[0]

    for n, (label, members) in enumerate(curves.items()):
        a = np.concatenate([data.lanes[k][0] for k in members])
        r = np.concatenate([data.lanes[k][1] for k in members])
        order = np.argsort(a)
        colour = f"C{n % 10}"
        ax.plot(a[order], r[order], "o-", ms=4, color=colour, label=label or "all lanes")
        mark_missing(ax, a, r, colour=colour, what=label)
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.set_xlabel("tip amplitude (nm)")
    ax.set_ylabel("B_eff/B = (ω/ω₁)²")
    ax.legend(fontsize=7, ncol=2 if len(curves) > 6 else 1)
    head = f"{data.title}\n" if data.title else ""
    status = "" if data.status == "complete" else f"\n[{data.status}]"
    ax.set_title(
        f"{head}study: {len(data.coordinates)} lanes over {' × '.join(data.keys)}{status}", fontsize=9
    )
    return fig
