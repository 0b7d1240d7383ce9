"""Studies: a scene whose ``[study]`` table gives axes over scene keys expands into lanes, one scene per
combination of axis values (docs/scenes.md, "Studies").

An axis is a scene key written inside ``[study]`` the way it is written in the scene, with a list of
values (or a range) in place of one value: ``law = [...]``, ``tube.preset = [...]`` (or
``[study.tube] preset = [...]``), ``geometry.length = {start = 150.0, stop = 250.0, num = 3}``, or a
whole table: ``tube = [{preset = "20-walled"}, {walls = 12, b = 5.0, ...}]``. The lanes are the
Cartesian product of the axes in the order written (``combine = "zip"``: the axes side by side, all of
one length). Every lane is validated as a scene before anything runs; an error names the lane.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import pathlib
import tomllib
from collections.abc import Mapping
from typing import Any

import numpy as np

from .._errors import DynelasticaError, SceneError
from .fields import _integer
from .parse import SCENE_TABLES, SIZE_EFFECT_KEYS, is_lane_study, parse_scene, read_text
from .registry import is_study
from .schema import Scene
from .toml import _value, to_toml

#: keys of ``[study]`` that set how a study runs, not lanes
RUN_KEYS = ("combine", "batch_size", "scheduler", "workers")
#: scene tables an axis may name; and the one top-level value
AXIS_TABLES = SCENE_TABLES
AXIS_VALUES = ("law",)
#: list-valued scene keys: a number as an axis value stands for a one-element list
LIST_KEYS = ("resonance.amplitudes", "resonance.biases")
_RANGE_KEYS = {"start", "stop", "num", "spacing"}
#: lanes per vmapped batch, unless [study] batch_size says otherwise
DEFAULT_BATCH_SIZE = 64


@dataclasses.dataclass(frozen=True)
class StudyAxis:
    """One axis: a dotted scene key (``"geometry.length"``, ``"law"``, ``"tube"``) and its values."""

    key: str
    values: tuple[Any, ...]


@dataclasses.dataclass(frozen=True)
class Study:
    """A validated study: its axes, and one :class:`Scene` per lane.

    Attributes:
        text: the study scene's TOML text (what the results file stores).
        title: the scene's title.
        axes: the axes in the order written.
        combine: ``"product"`` (every combination) or ``"zip"`` (the axes side by side).
        lanes: one scene per lane, in lane order (the last axis varies fastest).
        coordinates: per lane, each axis key → that lane's value.
        batch_size: the most lanes in one vmapped batch.
        scheduler: ``None`` (in-process), ``"local"`` (a Dask LocalCluster of ``workers``) or the
            address of a running Dask scheduler.
        workers: Dask LocalCluster workers (``scheduler = "local"``).
    """

    text: str
    title: str
    axes: tuple[StudyAxis, ...]
    combine: str
    lanes: tuple[Scene, ...]
    coordinates: tuple[dict[str, Any], ...]
    batch_size: int = DEFAULT_BATCH_SIZE
    scheduler: str | None = None
    workers: int = 2

    def __len__(self) -> int:
        return len(self.lanes)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(axis.key for axis in self.axes)

    def label(self, lane: int) -> str:
        """``"tube.preset='20-walled', geometry.length=150.0"``: lane ``lane``'s coordinates."""
        return ", ".join(f"{k}={_short(v)}" for k, v in self.coordinates[lane].items())


def _short(value) -> str:
    return json.dumps(value, sort_keys=True) if isinstance(value, dict) else repr(value)


def _range(spec: Mapping, where: str) -> tuple[float, ...]:
    extra = set(spec) - _RANGE_KEYS
    missing = {"start", "stop", "num"} - set(spec)
    if extra or missing:
        raise SceneError(
            f"{where}: a range is {{start, stop, num, spacing = 'linear' | 'log'}}; "
            + (f"unknown {', '.join(sorted(extra))}" if extra else f"missing {', '.join(sorted(missing))}")
        )
    start, stop, num = spec["start"], spec["stop"], spec["num"]
    for name, value in (("start", start), ("stop", stop)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise SceneError(f"{where}.{name} must be a finite number; got {value!r}")
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise SceneError(f"{where}.num must be an integer >= 1; got {num!r}")
    spacing = spec.get("spacing", "linear")
    if spacing == "linear":
        values = np.linspace(start, stop, num)
    elif spacing == "log":
        if start <= 0 or stop <= 0:
            raise SceneError(f"{where}: spacing = 'log' needs start > 0 and stop > 0")
        values = np.geomspace(start, stop, num)
    else:
        raise SceneError(f"{where}.spacing must be 'linear' or 'log'; got {spacing!r}")
    whole = all(isinstance(v, int) and not isinstance(v, bool) for v in (start, stop))
    if whole and np.all(values == np.round(values)):  # e.g. discretisation.elements = {start = 4, …}
        return tuple(int(round(v)) for v in values)
    return tuple(float(v) for v in values)


def _axes(table: Mapping, prefix: str = "") -> list[StudyAxis]:
    """The axes of a ``[study]`` table (run keys and size-effect keys already removed)."""
    axes = []
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        where = f"study.{dotted}"
        top = dotted.split(".")[0]
        if top not in AXIS_TABLES + AXIS_VALUES:
            raise SceneError(
                f"{where}: a study axis names a scene key: law, or a key of one of the tables "
                f"{', '.join(AXIS_TABLES)}"
            )
        if dotted.count(".") > 1:
            raise SceneError(f"{where}: scenes have no nested tables; an axis is <table>.<key>")
        if isinstance(value, Mapping) and not prefix and set(value) & _RANGE_KEYS:
            raise SceneError(
                f"{where}: a range is for a key of a table (e.g. study.geometry.length); "
                + (
                    "give a list of laws"
                    if top in AXIS_VALUES
                    else f"for the whole [{top}], a list of tables"
                )
            )
        if isinstance(value, Mapping) and not (set(value) & _RANGE_KEYS):
            if "." in dotted or top in AXIS_VALUES:
                raise SceneError(f"{where}: scenes have no nested tables; give a list of values or a range")
            axes.extend(_axes(value, dotted + "."))
            continue
        if isinstance(value, Mapping):
            values = _range(value, where)
        elif isinstance(value, list):
            values = tuple(value)
        else:
            raise SceneError(f"{where} must be a list of values (one per lane) or a range; got {value!r}")
        if not values:
            raise SceneError(f"{where} is an empty list: an axis needs at least one value")
        if "." not in dotted and top in AXIS_TABLES and not all(isinstance(v, Mapping) for v in values):
            raise SceneError(f"{where}: an axis over the whole [{top}] table is a list of tables")
        axes.append(StudyAxis(dotted, values))
    return axes


def _set(lane: dict, key: str, value) -> None:
    """Set the dotted ``key`` of a lane's tables (a whole table for a table key)."""
    parts = key.split(".")
    if len(parts) == 1:
        lane[key] = copy.deepcopy(dict(value)) if isinstance(value, Mapping) else value
        return
    table = lane.setdefault(parts[0], {})
    if not isinstance(table, dict):
        raise SceneError(f"[{parts[0]}] must be a table")
    if key in LIST_KEYS and not isinstance(value, list):
        value = [value]
    table[parts[1]] = value


def _combinations(axes: list[StudyAxis], combine: str) -> list[tuple]:
    if combine == "product":
        return list(itertools.product(*(axis.values for axis in axes)))
    lengths = {axis.key: len(axis.values) for axis in axes}
    if len(set(lengths.values())) > 1:
        raise SceneError(
            "study.combine = 'zip' needs axes of one length; got "
            + ", ".join(f"{k}: {n}" for k, n in lengths.items())
        )
    return list(zip(*(axis.values for axis in axes), strict=True))


def _run_options(options: dict) -> tuple[str, int, int, str | None]:
    """The [study] table's run options: combine, batch_size, workers, scheduler (validated)."""
    combine = options.get("combine", "product")
    if combine not in ("product", "zip"):
        raise SceneError(f"study.combine must be 'product' or 'zip'; got {combine!r}")
    batch_size = _integer(options, "batch_size", "study", DEFAULT_BATCH_SIZE)
    workers = _integer(options, "workers", "study", 2)
    scheduler = options.get("scheduler")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler):
        raise SceneError(
            f"study.scheduler must be 'local' (a Dask LocalCluster) or a scheduler address; got {scheduler!r}"
        )
    return combine, batch_size, workers, scheduler


def _lanes(base: dict, axes: list[StudyAxis], combine: str, title: str, source: str):
    """Every lane as a parsed scene (``base`` with its axes' values set), and its coordinates; two
    lanes that are the same scene are a :class:`SceneError`."""
    keys = [axis.key for axis in axes]
    lanes, coordinates = [], []
    for k, values in enumerate(_combinations(axes, combine)):
        lane = copy.deepcopy(base)
        coords = dict(zip(keys, values, strict=True))
        for key, value in coords.items():
            _set(lane, key, value)
        label = ", ".join(f"{key}={_short(v)}" for key, v in coords.items())
        lane["title"] = f"{title} [{label}]" if title else label
        try:
            lanes.append(parse_scene(lane, source=f"{source}, lane {k}"))
        except DynelasticaError as error:
            raise SceneError(f"{source}: study lane {k} ({label}): {error}") from None
        coordinates.append(coords)
    seen: dict[str, int] = {}
    for k, lane in enumerate(lanes):
        if lane.text in seen:
            raise SceneError(
                f"{source}: study lanes {seen[lane.text]} and {k} are the same scene "
                f"({', '.join(f'{key}={_short(v)}' for key, v in coordinates[k].items())}): an axis repeats a value"
            )
        seen[lane.text] = k
    return lanes, coordinates


def parse_study(scene: str | Mapping[str, Any], *, source: str = "<study>") -> Study:
    """Validate a study scene (TOML text or a dict of its tables): its axes, and every lane as a
    scene. Raises :class:`SceneError` naming the field (and the lane, for an error in one lane)."""
    if isinstance(scene, Mapping):  # stored as TOML text, and read back: the lanes are the file's
        text = _nested_toml(scene) if isinstance(scene.get("study"), Mapping) else to_toml(scene)
    elif isinstance(scene, str):
        text = scene
    else:
        raise SceneError(f"a study must be TOML text (str) or a dict of tables; got {type(scene).__name__}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SceneError(f"{source} is not valid TOML: {error}") from None
    table = data.get("study")
    if not isinstance(table, Mapping):
        raise SceneError(f"{source}: a study needs a [study] table of axes (docs/scenes.md, 'Studies')")
    table = dict(table)
    own = (
        {k: table.pop(k) for k in SIZE_EFFECT_KEYS if k in table}
        if is_study(str(data.get("problem")))
        else {}
    )
    combine, batch_size, workers, scheduler = _run_options({k: table.pop(k) for k in RUN_KEYS if k in table})
    axes = _axes(table)
    if not axes:
        raise SceneError(f"{source}: [study] gives no axes (e.g. geometry.length = [150.0, 200.0])")
    keys = [axis.key for axis in axes]
    for a, b in itertools.combinations(keys, 2):
        if a == b or a.startswith(b + ".") or b.startswith(a + "."):
            raise SceneError(f"study axes {a} and {b} set the same scene key")
    base = {k: v for k, v in data.items() if k != "study"}
    if own:
        base["study"] = own
    title = str(data.get("title", ""))
    lanes, coordinates = _lanes(base, axes, combine, title, source)
    return Study(
        text=text,
        title=title,
        axes=tuple(axes),
        combine=combine,
        lanes=tuple(lanes),
        coordinates=tuple(coordinates),
        batch_size=batch_size,
        scheduler=scheduler,
        workers=workers,
    )


def _nested_toml(data: Mapping) -> str:
    """TOML of a study dict: its tables, then ``[study]`` with its axes as dotted keys (the one table
    that nests). A value TOML cannot hold is a :class:`SceneError` naming its key."""
    flat = {k: v for k, v in data.items() if k != "study"}
    lines = [to_toml(flat).rstrip("\n"), "", "[study]"]

    def inline(table: Mapping, where: str) -> str:
        return "{" + ", ".join(f"{k} = {_value(v, f'{where}.{k}')}" for k, v in table.items()) + "}"

    def emit(table: Mapping, prefix: str) -> None:
        for key, value in table.items():
            where = f"study.{prefix}{key}"
            if isinstance(value, Mapping) and not (set(value) & _RANGE_KEYS):
                emit(value, f"{prefix}{key}.")
            elif isinstance(value, Mapping):
                lines.append(f"{prefix}{key} = {inline(value, where)}")
            elif isinstance(value, list | tuple) and any(isinstance(v, Mapping) for v in value):
                tables = ", ".join(
                    inline(t, where) if isinstance(t, Mapping) else _value(t, where) for t in value
                )
                lines.append(f"{prefix}{key} = [{tables}]")
            else:
                lines.append(f"{prefix}{key} = {_value(value, where)}")

    emit(data["study"], "")
    return "\n".join(lines) + "\n"


def load_study(path: str | pathlib.Path) -> Study:
    """Read and validate a study scene file."""
    return parse_study(read_text(path), source=str(path))


def load_scene_or_study(path: str | pathlib.Path) -> Scene | Study:
    """A scene file read as a :class:`Study` if its ``[study]`` table has axes, else a :class:`Scene`
    (what ``dynelastica run`` does with a file)."""
    text = read_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SceneError(f"{path} is not valid TOML: {error}") from None
    if is_lane_study(data):
        return parse_study(text, source=str(path))
    return parse_scene(text, source=str(path))


__all__ = ["Study", "StudyAxis", "parse_study", "load_study", "load_scene_or_study", "is_lane_study"]
