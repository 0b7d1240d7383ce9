"""Which lanes of a study run together: ring-down lanes of one compiled structure and similar step
counts share a vmapped batch; every other lane runs alone (its compiled functions are reused by the
next lane of the same structure, in-process or on the same worker)."""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import numpy as np

from .._dynamics.initial import transverse_modes
from .._dynamics.simulate import stable_step
from .._scene.run_dynamic import build
from .._scene.run_resonance import ring_down_only
from .._scene.study import Study

#: a lane joins a batch only if its step count is at least this fraction of the batch's largest: a
#: vmapped fixed-step loop runs every row for the largest count, and a batch of 16 lanes where 4 had
#: twice the others' steps did 1.64x the work and ran 7 % slower than one batch per tube
#: (docs/benchmarks.md, "Resonance batches", row (b)), against 2.9x faster for equal counts (row (a))
EFFICIENCY = 0.8


@dataclasses.dataclass(frozen=True)
class Unit:
    """Lanes run in one call: a vmapped ring-down batch (``batched``, padded to ``rows`` rows so
    that the chunks of one batch share a compilation) or one lane alone."""

    lanes: tuple[int, ...]
    batched: bool
    rows: int = 0


def _signature(system, periods: float):
    """What must be equal for systems to share one compiled batch: the tree structure (static fields
    included), each array leaf's shape and dtype, the value of any leaf that is not an array (a batch
    stacks the arrays only and takes the rest from its first system), and the run length in periods
    (the save count)."""
    leaves, treedef = jax.tree_util.tree_flatten(system)
    shapes = tuple((np.shape(leaf), str(leaf.dtype)) if eqx.is_array(leaf) else repr(leaf) for leaf in leaves)
    return str(treedef), shapes, float(periods)


def plan(study: Study, todo, *, slots: int = 1) -> list[Unit]:
    """Units covering the lanes ``todo``. ``slots``: how many units can run at once (Dask workers):
    a batch is split so that at least that many units exist where the lanes allow."""
    groups: dict = {}
    solo = []
    for k in todo:
        scene = study.lanes[k]
        if scene.mode != "dynamic" or scene.dynamic.resonance is None:
            solo.append(k)
            continue
        try:
            system, _, _ = build(scene)
            if not ring_down_only(scene, system):
                solo.append(k)
                continue
            periods = scene.dynamic.resonance.periods
            omega1 = float(transverse_modes(system.beam)[0][0])
            steps = periods * 2 * math.pi / omega1 / stable_step(system)
        except Exception:  # noqa: BLE001 - the lane runs alone, where its failure is recorded
            solo.append(k)
            continue
        groups.setdefault(_signature(system, periods), []).append((steps, k))
    units = []
    for members in groups.values():
        members.sort(key=lambda m: -m[0])
        batches, batch, largest = [], [], 0.0
        for steps, k in members:
            if batch and (len(batch) >= study.batch_size or steps < EFFICIENCY * largest):
                batches.append(batch)
                batch = []
            if not batch:
                largest = steps
            batch.append(k)
        if batch:
            batches.append(batch)
        units += _chunks(study, batches, slots)
    units += [Unit((k,), False) for k in solo]
    return sorted(units, key=lambda u: u.lanes[0])


def _rows(study: Study, lanes) -> int:
    return sum(len(study.lanes[k].dynamic.resonance.amplitudes) for k in lanes)


#: rows a chunk may be cut down to: measured (energetic, 8 elements, warm), 4 chunks of 7 rows ran as
#: fast as batches of 7 and 21 rows (6.72 s against 6.58 s), while single rows lose the vmap's gain
#: (8 one-row calls took 2.9x one 8-row batch: docs/benchmarks.md, "Resonance batches", row (a))
MIN_CHUNK_ROWS = 8


def _chunks(study: Study, batches: list[list[int]], slots: int) -> list[Unit]:
    """The batches of one compiled structure as units of one row count, so that one compilation
    serves them all (the batch size is a shape: on the throughput benchmark, docs/benchmarks.md
    "Studies", batches of 7 and 21 rows under two laws compiled four times, 36 s of a 48 s first
    call). The row count is the smallest batch's, but at least ``MIN_CHUNK_ROWS`` (smaller batches
    are padded up) and at most an even share of all rows over ``slots``; larger batches are cut into
    chunks of it."""
    sizes = [_rows(study, batch) for batch in batches]
    limit = max(min(sizes), MIN_CHUNK_ROWS)
    limit = max(1, min(limit, max(sizes), math.ceil(sum(sizes) / slots)))
    chunks = []
    for batch in batches:
        count = math.ceil(_rows(study, batch) / limit)
        parts = [batch[i::count] for i in range(count)]  # the lanes are in step order: balanced
        chunks += [part for part in parts if part]
    rows = max(_rows(study, part) for part in chunks)
    return [Unit(tuple(sorted(part)), True, rows) for part in chunks]
