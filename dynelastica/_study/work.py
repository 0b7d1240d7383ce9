"""One unit of a study's work, as run in-process or on a Dask worker (which gets the lanes' scene
texts, so nothing but text and results crosses the wire)."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import jax

from .._errors import DynelasticaError
from .._resonance.ringdown import ring_down_lanes
from .._scene.parse import parse_scene
from .._scene.run_dynamic import build
from .._scene.run_resonance import run_resonance
from .._scene.schema import Scene
from .._scene.solve import solve_scene
from .._status import Status


@dataclasses.dataclass(frozen=True)
class LaneOutcome:
    """A lane's end: its status and message, and its result (None if it raised)."""

    lane: int
    status: Status
    message: str
    result: Any


def _quiet(scene: Scene) -> Scene:
    """The lane without its own progress bar (the study shows one over lanes)."""
    if scene.dynamic is None or not scene.dynamic.progress:
        return scene
    return dataclasses.replace(scene, dynamic=dataclasses.replace(scene.dynamic, progress=False))


def _alone(lane: int, scene: Scene) -> LaneOutcome:
    try:
        result = solve_scene(_quiet(scene))
    except KeyboardInterrupt:
        raise
    except Exception as error:  # noqa: BLE001 - a lane's failure is recorded, the study goes on
        kind = "invalid input" if isinstance(error, DynelasticaError) else type(error).__name__
        return LaneOutcome(lane, Status.FAILED, f"{kind}: {error}", None)
    return LaneOutcome(lane, result.status, result.message, result)


def _batch(lanes, scenes, devices: int, rows: int) -> list[LaneOutcome]:
    start = time.perf_counter()
    built = [build(scene) for scene in scenes]
    specs = [scene.dynamic.resonance for scene in scenes]
    curves = ring_down_lanes(
        [b[0] for b in built],
        [spec.amplitudes for spec in specs],
        periods=specs[0].periods,
        cycles=[spec.cycles for spec in specs],
        devices=devices,
        rows=rows,
    )
    share = (time.perf_counter() - start) / len(lanes)  # each lane's wall time: its share of the batch
    out = []
    for lane, scene, b, curve in zip(lanes, scenes, built, curves, strict=True):
        result = run_resonance(scene, ring_down=dataclasses.replace(curve, wall_time=share), built=b)
        out.append(LaneOutcome(lane, result.status, result.message, result))
    return out


def run_unit(lanes, texts, batched: bool, devices: int | None = None, rows: int = 0) -> list[LaneOutcome]:
    """Run the lanes ``lanes`` (their scene texts ``texts``): one vmapped ring-down batch of at least
    ``rows`` rows when ``batched``, over ``devices`` local devices (default: all), else one after the
    other. A batch that raises is run again lane by lane, so that only the lane at fault is recorded
    as failed."""
    devices = len(jax.devices()) if devices is None else devices
    scenes = [parse_scene(text) for text in texts]
    if batched:
        try:
            return _batch(lanes, scenes, devices, rows)
        except KeyboardInterrupt:
            raise
        except Exception:  # noqa: BLE001 - find the lane at fault by running them alone
            pass
    return [_alone(lane, scene) for lane, scene in zip(lanes, scenes, strict=True)]
