"""Figures of a dynelastica results file (layout docs/results.md, physics docs/model.md §5).

``figures(source)`` returns the figures of one results file as ``matplotlib.figure.Figure`` objects;
``save_figures(source, out_dir)`` (alias ``plot_results``) writes them as PNG. The whole file is read
into plain numpy arrays first (``reader``), and the file is done with before any drawing. Optional
groups (``/harmonic``, ``/shape``, ``/path/contacts``, …) that are missing simply mean fewer curves
or fewer figures. A file that failed part-way (root attribute ``status``) is still drawn, and the
title says so. Points whose value is NaN (not converged, diverged) are marked with an "x" on a row at
the bottom of their axes and counted in the legend.

Figures, keyed by name (the PNG files are ``<stem>_<name>.png``):

- ``force_deflection``, ``rippled_length``, ``shape``, ``size_effect``: load paths (``static``);
- ``time_series``, ``energy``: tip motion and the energy audit of a dynamic run (``dynamic``);
- ``backbone``, ``bias``, ``sweep``: resonance scenes (``resonance``);
- ``study``: a study's file, B_eff/B against amplitude over its resonance lanes (``study``).

matplotlib is imported only when drawing, and pyplot never: the figures are created directly, so no
backend is chosen here (a notebook keeps its own) and nothing is kept alive by a figure manager.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

import h5py

from .._errors import DynelasticaError
from . import dynamic, resonance, static, study
from .reader import REQUIRED_ATTRS, Results, is_results_file, read

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["figures", "plot_results", "save_figures"]

DPI = 150

# In this order: the order of the dict that ``figures`` returns and of the paths ``save_figures`` returns.
_FIGURES: dict[str, Callable[[Results], Figure | None]] = {
    "force_deflection": static.force_deflection,
    "rippled_length": static.rippled_length,
    "shape": static.shape,
    "size_effect": static.size_effect,
    "time_series": dynamic.time_series,
    "energy": dynamic.energy,
    "backbone": resonance.backbone,
    "bias": resonance.bias,
    "sweep": resonance.sweep,
}

Source = str | os.PathLike | h5py.File


def _read_open(f: h5py.File, name: str) -> Results | study.StudyData:
    if study.is_study_file(f):
        return study.read_study(f, pathlib.Path(name).stem)
    if not is_results_file(f):
        missing = ", ".join(repr(a) for a in REQUIRED_ATTRS if a not in f.attrs)
        raise DynelasticaError(
            f"{name} is not a dynelastica results file: it lacks the root attribute(s) {missing} "
            "(docs/results.md)"
        )
    return read(f, pathlib.Path(name).stem)


@contextlib.contextmanager
def _opened(source: Source) -> Iterator[tuple[h5py.File, pathlib.Path]]:
    """The open file of ``source`` and its path; a file opened here is closed after."""
    if isinstance(source, h5py.File):
        if not source.id.valid:
            raise DynelasticaError("the h5py.File given is closed; pass an open file or a path")
        yield source, pathlib.Path(source.filename)
        return
    if not isinstance(source, str | os.PathLike):
        raise DynelasticaError(
            "a results file is given as a path (str or os.PathLike) or an open h5py.File; "
            f"got {type(source).__name__}"
        )
    path = pathlib.Path(source)
    if not path.is_file():
        raise FileNotFoundError(f"no results file at {path}")
    if not h5py.is_hdf5(path):
        raise DynelasticaError(f"{path} is not a dynelastica results file: it is not an HDF5 file")
    with h5py.File(path, "r") as f:
        yield f, path


def _load(source: Source) -> tuple[Results | study.StudyData, pathlib.Path]:
    """The figure data of ``source`` and the path of its file."""
    with _opened(source) as (f, path):
        return _read_open(f, str(path)), path


def _draw(results: Results | study.StudyData) -> Iterator[tuple[str, Figure]]:
    if isinstance(results, study.StudyData):
        fig = study.stiffness(results)
        if fig is not None:
            yield "study", fig
        return
    for name, make in _FIGURES.items():
        fig = make(results)
        if fig is not None:
            yield name, fig


def figures(source: Source) -> dict[str, Figure]:
    """The figures of one results file, keyed by name.

    Args:
        source: a results file written by ``dynelastica run`` (docs/results.md): its path, or the
            file open in h5py (left open).

    Returns:
        ``{name: matplotlib.figure.Figure}`` for each figure the file has data for, in a fixed order
        (``force_deflection``, ``rippled_length``, ``shape``, ``size_effect``, ``time_series``,
        ``energy``, ``backbone``, ``bias``, ``sweep``; a study's file: ``study``); the names are the
        PNG suffixes of ``save_figures``.

    Raises:
        DynelasticaError: ``source`` is neither a path nor an open h5py.File, or the file is not a
            dynelastica results file.
        FileNotFoundError: no file at the path.
    """
    results, _ = _load(source)
    return dict(_draw(results))


def save_figures(source: Source, out_dir: str | os.PathLike | None = None) -> list[pathlib.Path]:
    """Write the PNG figures of one results file and return their paths.

    Args:
        source: a results file written by ``dynelastica run`` (docs/results.md): its path, or the
            file open in h5py (left open).
        out_dir: where to write; default, the folder of the results file (created if missing).

    Returns:
        The paths written, ``<out_dir>/<stem>_<name>.png`` at 150 dpi, in the order of ``figures``;
        figures whose data the file lacks are skipped.

    Raises:
        DynelasticaError, FileNotFoundError: as ``figures``.
    """
    results, path = _load(source)
    out = pathlib.Path(out_dir) if out_dir is not None else path.parent
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in _draw(results):  # one figure at a time: each is freed once written
        target = out / f"{results.stem}_{name}.png"
        fig.savefig(target, dpi=DPI)
        written.append(target)
    return written


plot_results = save_figures  # the name this function had before it moved into the package
