"""``dynelastica.save``: a result, or a whole study, to one HDF5 file (docs/results.md). The layout of
a single scene's result is ``_io``'s; a study's (``/study`` and one ``/lanes/<lane>`` group per lane,
each in a single scene's layout) is here."""

from __future__ import annotations

import json
import os
import pathlib

import h5py

from ._hdf5 import dataset as _dataset
from ._hdf5 import index
from ._io import save as _save_result
from ._io import write_atomically, write_result
from ._results.study import StudyRun


def save(result, filename: str | os.PathLike) -> pathlib.Path:
    """Write ``result`` (any result of :func:`dynelastica.solve_scene`, or a study's
    :class:`StudyRun`) to ``filename`` (HDF5, docs/results.md); parent folders are created.

    The file is written to a temporary name beside it and moved into place, so a reader never sees
    half a file, and nothing is left behind if writing fails (or is interrupted).
    """
    if isinstance(result, StudyRun):
        return write_atomically(filename, lambda f: _write_study(f, result, {}))
    return _save_result(result, filename)


#: units of the study axes over scene keys (docs/scenes.md); a key not listed is dimensionless or
#: law-specific (kinetics, drive), and its dataset says so in its description
_AXIS_UNITS = {
    "geometry.length": "nm",
    "geometry.load_at": "nm",
    "geometry.apex_offset": "nm",
    "geometry.load_angle": "degree",
    "geometry.half_angle": "degree",
    "geometry.rotation": "degree",
    "geometry.density": "um-2",
    "tube.b": "nm",
    "tube.B": "aJ nm",
    "tube.Ys": "aJ/nm2",
    "tube.Cbar": "aJ/nm",
    "resonance.amplitudes": "nm",
    "resonance.periods": "1",
    "resonance.biases": "nN/nm",
    "dynamics.duration": "ps",
    "dynamics.dt": "ps",
    "dynamics.damping": "1/ps",
    "initial.tip_amplitude": "nm",
    "drive.force_amplitude": "nN/nm",
    "drive.frequency_range": "rad/ps",
    "drive.duration": "ps",
}


def lane_name(lane: int) -> str:
    """The group of lane ``lane`` under ``/lanes``."""
    return f"{lane:05d}"


def _write_study(f: h5py.File, run: StudyRun, reuse: dict[int, h5py.Group]) -> None:
    """A study: root attributes, ``/study`` (one row per lane: coordinates, status, message) and one
    ``/lanes/<lane>`` group per lane that ran, in a single scene's layout. ``reuse``: lane → the group
    of an earlier file holding it (copied as is, not written again)."""
    study = run.study
    base = study.lanes[0]
    f.attrs["scene"] = study.text
    f.attrs["kind"] = "study"
    f.attrs["problem"] = base.problem
    f.attrs["law"] = base.law
    f.attrs["mode"] = base.mode
    f.attrs["status"] = str(run.status.value)
    f.attrs["status_message"] = run.message
    f.attrs["wall_time"] = run.wall_time
    g = f.create_group("study")
    g.attrs["keys"] = list(study.keys)
    g.attrs["combine"] = study.combine
    lane = index(g, "lane", len(study), "lane index, in lane order (the last axis varies fastest)")
    for key in study.keys:
        values = run.coordinate(key)  # numbers as floats; strings, and tables as JSON text
        if values.dtype == object:
            values = [v if isinstance(v, str) else json.dumps(v, sort_keys=True) for v in values]
        units = _AXIS_UNITS.get(key)
        description = f"study axis: scene key {key}, per lane" + (
            "" if units else " (units: as the key's in docs/scenes.md; 1 if it has none)"
        )
        _dataset(g, key, values, units or "1", description, (lane,))
    statuses = ["pending" if s is None else s.value for s in run.statuses]
    _dataset(g, "status", statuses, "1", "per lane: a status, or pending (not run yet)", (lane,))
    _dataset(g, "message", list(run.messages), "1", "per lane: why it is not complete", (lane,))
    lanes = f.create_group("lanes")
    for k, (status, result) in enumerate(zip(run.statuses, run.results, strict=True)):
        if status is None:
            continue
        name = lane_name(k)
        if k in reuse:
            reuse[k].file.copy(reuse[k], lanes, name=name)
            continue
        group = lanes.create_group(name)
        if result is None:  # the lane raised before it had a result: its scene and why
            group.attrs["scene"] = study.lanes[k].text
            group.attrs["problem"] = study.lanes[k].problem
            group.attrs["status"] = status.value
            group.attrs["status_message"] = run.messages[k]
        else:
            write_result(group, result)


def save_study(run: StudyRun, filename: str | os.PathLike, *, copy_lanes=()) -> pathlib.Path:
    """Write a study's file (as :func:`save`, atomically). ``copy_lanes``: lanes whose groups are
    copied from the file already at ``filename`` (found there by their scene text), not written again
    (:func:`dynelastica.solve_study`'s checkpoints and resumes)."""
    path = pathlib.Path(filename)
    copy_lanes = set(copy_lanes)
    if not copy_lanes or not path.is_file():
        return save(run, path)
    with h5py.File(path, "r") as old:
        reuse = {}
        texts = {lane.text: k for k, lane in enumerate(run.study.lanes)}
        for group in old["lanes"].values() if "lanes" in old else ():
            k = texts.get(str(group.attrs.get("scene", "")))
            if k in copy_lanes and run.statuses[k] is not None:
                reuse[k] = group
        return write_atomically(path, lambda f: _write_study(f, run, reuse))
