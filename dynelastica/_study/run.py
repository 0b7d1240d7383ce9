"""``solve_study``: every lane of a study, planned into units, run in-process or on Dask, and
checkpointed into one results file after each unit (docs/scenes.md, "Studies")."""

from __future__ import annotations

import contextlib
import os
import pathlib
import time
from collections.abc import Callable, Iterator

import h5py
import jax

from .._errors import DynelasticaError
from .._io import check_output_path
from .._load import load
from .._resonance.ringdown import check_devices
from .._results.study import StudyRun, study_status
from .._save import save_study
from .._scene.study import Study
from .._status import Status
from .plan import Unit, plan
from .work import LaneOutcome, run_unit

LOCAL = "local"


def _in_process(units: list[Unit], study: Study, devices: int) -> Iterator[list[LaneOutcome]]:
    for unit in units:
        yield run_unit(
            unit.lanes, [study.lanes[k].text for k in unit.lanes], unit.batched, devices, unit.rows
        )


@contextlib.contextmanager
def _dask_client(scheduler: str, workers: int):
    """A Dask client: of a new LocalCluster (``scheduler = "local"``, ``workers`` single-threaded
    worker processes, closed at the end) or of the scheduler at the address ``scheduler``."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise DynelasticaError(
            "study.scheduler needs Dask: pip install 'dynelastica[cluster]' (dask.distributed)"
        ) from None
    if scheduler == LOCAL:
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = Client(scheduler, timeout="20s")
    except OSError as error:
        raise DynelasticaError(
            f"study.scheduler = {scheduler!r}: no Dask scheduler there ({error})"
        ) from None
    with client:
        yield client


def _on_dask(client, units: list[Unit], study: Study) -> Iterator[list[LaneOutcome]]:
    from dask.distributed import as_completed

    futures = [
        client.submit(
            run_unit,
            unit.lanes,
            [study.lanes[k].text for k in unit.lanes],
            unit.batched,
            None,
            unit.rows,
            pure=False,
        )
        for unit in units
    ]
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.cancel(futures)


def _resumed(path: pathlib.Path, study: Study, results, statuses, messages) -> set[int]:
    """Fill the lanes recorded in the study file at ``path`` (matched by their scene text); their
    indices. A file that is not a study's is left to be replaced."""
    with h5py.File(path, "r") as f:
        if str(f.attrs.get("kind", "")) != "study":
            return set()
    previous = load(path)
    texts = {lane.text: k for k, lane in enumerate(study.lanes)}
    found = set()
    for lane, result, status, message in zip(
        previous.study.lanes, previous.results, previous.statuses, previous.messages, strict=True
    ):
        k = texts.get(lane.text)
        if k is not None and status is not None:
            results[k], statuses[k], messages[k] = result, status, message
            found.add(k)
    return found


def _record(outcomes, results, statuses, messages, bar, callback, checkpoint) -> bool:
    """Record a unit's lane outcomes, checkpoint the file, advance the bar and call ``callback``;
    False when a lane was stopped by Ctrl-C (it is not recorded: it stays pending)."""
    go_on = True
    for o in outcomes:
        if o.status == Status.INTERRUPTED:
            go_on = False
            continue
        results[o.lane], statuses[o.lane], messages[o.lane] = o.result, o.status, o.message
    checkpoint(outcomes)
    bar.update(len(outcomes))
    for o in outcomes:
        if callback is not None and statuses[o.lane] is not None:
            callback(o.lane, o.status)
    return go_on


def _run_arguments(study, scheduler, workers, devices) -> tuple[str | None, int, int]:
    """solve_study's arguments checked, with the study's own scheduler and workers as defaults."""
    if not isinstance(study, Study):
        raise DynelasticaError(
            f"solve_study needs a Study (from parse_study or load_study); got {type(study).__name__}"
        )
    scheduler = study.scheduler if scheduler is None else scheduler
    workers = study.workers if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise DynelasticaError(f"workers must be an integer >= 1; got {workers!r}")
    devices = len(jax.devices()) if devices is None else check_devices(devices)
    return scheduler, workers, devices


# long: over 60 lines only with its docstring, which documents every argument (tests/test_architecture.py)
def solve_study(
    study: Study,
    path: str | os.PathLike | None = None,
    *,
    devices: int | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = True,
    progress: bool = True,
    callback: Callable[[int, Status], None] | None = None,
) -> StudyRun:
    """Run every lane of ``study`` (from :func:`parse_study` or :func:`load_study`).

    Ring-down lanes of one compiled structure and similar step counts run as one vmapped batch
    (``study.batch_size`` lanes at most); every other lane runs alone. Batches are split over
    ``devices`` local JAX devices (default: all of them). ``scheduler`` (default: the study's
    ``[study] scheduler``): None runs in this process; ``"local"`` starts a Dask LocalCluster of
    ``workers`` processes; any other value is the address of a running Dask scheduler.

    ``path``: the results file, written again (atomically) after every unit, so an interrupted study
    keeps every finished lane. With ``resume``, lanes already recorded in the study file at ``path``
    (found by their scene text) are not run again. A lane that fails is recorded with its status and
    message, and the others go on. Ctrl-C (or a ``callback`` that raises KeyboardInterrupt) stops
    the study: the result, and the file, are ``interrupted`` with the lanes not run ``pending``.

    ``callback(lane, status)`` is called after each lane is recorded (and checkpointed).
    """
    scheduler, workers, devices = _run_arguments(study, scheduler, workers, devices)
    n = len(study)
    results, statuses, messages = [None] * n, [None] * n, [""] * n
    written: set[int] = set()
    if path is not None:
        path = check_output_path(path)
        if resume and path.is_file() and h5py.is_hdf5(path):
            written = _resumed(path, study, results, statuses, messages)
    labels = [study.label(k) for k in range(n)]
    start = time.perf_counter()

    def current() -> StudyRun:
        status, message = study_status(statuses, messages, labels)
        wall = time.perf_counter() - start
        return StudyRun(study, tuple(results), tuple(statuses), tuple(messages), wall, status, message)

    def checkpoint(outcomes: list[LaneOutcome]) -> None:
        if path is not None:
            save_study(current(), path, copy_lanes=written)
            written.update(o.lane for o in outcomes if statuses[o.lane] is not None)

    todo = [k for k in range(n) if statuses[k] is None]
    from tqdm.auto import tqdm

    with tqdm(total=len(todo), unit="lane", desc="study", disable=not progress or not todo) as bar:
        try:
            units = plan(study, todo, slots=1 if scheduler is None else workers)
            with contextlib.ExitStack() as stack:
                if scheduler is None:
                    stream = _in_process(units, study, devices)
                else:
                    stream = _on_dask(stack.enter_context(_dask_client(scheduler, workers)), units, study)
                    stack.enter_context(contextlib.closing(stream))  # cancel before the client closes
                for outcomes in stream:
                    if not _record(outcomes, results, statuses, messages, bar, callback, checkpoint):
                        raise KeyboardInterrupt
        except KeyboardInterrupt:
            pass
    run = current()
    if path is not None:
        save_study(run, path, copy_lanes=written)
    return run
