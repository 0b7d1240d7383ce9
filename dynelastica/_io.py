"""Results files: HDF5 layout of docs/results.md.

Every dataset carries a ``units`` attribute ("1" when dimensionless) and has dimension scales on all
its axes (``_hdf5``), so that netCDF-4 readers (h5netcdf, xarray) open each group with named
dimensions: ``time`` (the root ``/time``), ``point`` (path and resonance points), ``deflection``,
``drive_frequency``, ``bias``, ``mode`` and the index axes ``component``, ``element``, ``gauss``,
``boundary``, ``path_index``, ``node``, ``tube``.
"""

from __future__ import annotations

import os
import pathlib
import tempfile

import h5py
import numpy as np

from ._beam.mesh import GAUSS_WEIGHTS
from ._beam.phase import phase_boundaries
from ._dynamics.simulate import energy_balance, relative_imbalance
from ._errors import DynelasticaError
from ._hdf5 import dataset as _dataset
from ._hdf5 import index, provenance, scale
from ._results.dynamic import DynamicResult
from ._results.resonance import ResonanceResult
from ._results.static import StaticResult, StudyResult
from ._static.base import PathSolution
from ._version import __version__

UNITS = "length nm, energy aJ, time ps, force nN, moment aJ, mass zg"
_INTERNAL = {"converged"}
_POINT = "path point index, in path order"


def _point(group: h5py.Group, size: int, description: str = _POINT) -> h5py.Dataset:
    return index(group, "point", size, description)


def _write_path(group: h5py.Group, solution: PathSolution) -> h5py.Dataset:
    """The datasets of a ``path`` group over its ``point`` scale (returned)."""
    point = _point(group, int(np.asarray(solution.force).shape[0]))
    _dataset(group, "force", solution.force, "nN", dims=(point,))
    _dataset(group, "deflection", solution.deflection, "nm", dims=(point,))
    _dataset(
        group, "rippled_length", solution.rippled_length, "nm", "arc length in the rippled phase", (point,)
    )
    for name, values in solution.extras.items():
        if name not in _INTERNAL:
            values = np.asarray(values)
            dims = [point]
            for size in values.shape[1:]:  # per-tube extras of the forest: (point, tube)
                dims.append(index(group, "tube", size, "tube index") if name.startswith("tube_") else None)
            _dataset(group, name, values, solution.units[name], dims=dims)
    return point


def _write_time_series(f: h5py.File, result) -> h5py.Dataset:
    """``/time`` (the ``time`` scale, returned), ``/tip`` and ``/energy``."""
    out = result.trajectory.outputs
    time = scale(f, "time", result.trajectory.time, "ps", "save times")
    tip = f.create_group("tip")
    component = scale(tip, "component", ["x", "y"], "1", "x along the undeformed axis, y transverse")
    _dataset(
        tip,
        "displacement",
        out["tip_displacement"],
        "nm",
        "tip displacement from the reference position, (x, y)",
        (time, component),
    )
    energy = f.create_group("energy")
    for name in ("kinetic", "elastic", "external_work", "dissipated"):
        _dataset(energy, name, out[name], "aJ", dims=(time,))
    balance = energy_balance(out)
    _dataset(
        energy,
        "balance",
        balance,
        "aJ",
        "kinetic + elastic + dissipated - external_work - its initial value",
        (time,),
    )
    energy.attrs["relative_imbalance"] = relative_imbalance(out)
    energy.attrs["tolerance"] = result.scene.dynamic.energy_tolerance
    if "phase" in out:  # a law with a phase state
        _dataset(
            energy,
            "phase_dissipated",
            out["phase_dissipated"],
            "aJ",
            "dissipated by the phase boundaries (f·ṡ), included in dissipated",
            (time,),
        )
    elif "boundary" in out:  # a sharp boundary: its moves on and off the nodes, and f Δs_b
        _dataset(
            energy,
            "phase_dissipated",
            out["phase_dissipated"],
            "aJ",
            "dissipated by the sharp boundary (f Δs_b at a frictional threshold, φ(ṡ) Δs_b under a"
            " drag) and released by its moves on and off mesh nodes, included in dissipated",
            (time,),
        )
    return time


def _write_phase(f: h5py.File, result, time: h5py.Dataset) -> None:
    out = result.trajectory.outputs
    phase = f.create_group("phase")
    _dataset(phase, "rippled_length", out["rippled_length"], "nm", "over time", (time,))
    if "boundary" in out:  # a sharp boundary: its position itself
        positions = np.asarray(out["boundary"])[:, None]
        slot = index(phase, "boundary", 1, "the sharp boundary (one, rippled towards s = 0)")
        _dataset(
            phase, "boundaries", positions, "nm", "reference arc length s_b of the boundary", (time, slot)
        )
        return
    if "phase" not in out:
        return
    cells = np.asarray(out["phase"])  # (time, elements, gauss)
    element = index(phase, "element", cells.shape[1], "element index, in mesh order")
    gauss = index(phase, "gauss", cells.shape[2], "Gauss point (cell) index within an element")
    gauss.attrs["weights"] = np.asarray(GAUSS_WEIGHTS)
    _dataset(
        phase,
        "element_fraction",
        cells @ np.asarray(GAUSS_WEIGHTS),
        "1",
        "rippled fraction of each element over time, (time, elements)",
        (time, element),
    )
    _dataset(
        phase,
        "cell_fraction",
        cells,
        "1",
        "rippled fraction of each Gauss cell (length w_g h), (time, elements, gauss)",
        (time, element, gauss),
    )
    beam_h = result.element_length
    positions = np.stack([phase_boundaries(c, beam_h) for c in cells]) if len(cells) else np.zeros((0, 8))
    boundary = index(phase, "boundary", positions.shape[1], "slot of the NaN-padded boundary list")
    _dataset(
        phase,
        "boundaries",
        positions,
        "nm",
        "phase-boundary arc lengths over time, NaN-padded, (time, 8)",
        (time, boundary),
    )


def _write_dynamic(f: h5py.File, result) -> None:
    time = _write_time_series(f, result)
    _write_phase(f, result, time)
    if result.modal_angular_frequency is not None:
        modal = f.create_group("modal")
        frequencies = np.asarray(result.modal_angular_frequency)
        mode = index(modal, "mode", frequencies.shape[0], "mode number, 1 = lowest", start=1)
        _dataset(
            modal,
            "angular_frequency",
            frequencies,
            "rad/ps",
            "transverse modes of the initial (or rest) state, ascending",
            (mode,),
        )
    if result.path is not None:
        path = f.create_group("path")
        point = _point(path, int(np.asarray(result.path["force"]).shape[0]))
        for name, unit in (("force", "nN"), ("deflection", "nm"), ("rippled_length", "nm"), ("time", "ps")):
            _dataset(path, name, result.path[name], unit, dims=(point,))
        path.attrs["control"] = result.scene.path.control
    if result.static is not None:
        _write_path(f.create_group("static/path"), result.static)
    f.attrs["solver"] = result.solver
    f.attrs["solver_reason"] = result.solver_reason
    f.attrs["dt"] = result.dt
    f.attrs["steps"] = int(result.trajectory.steps)
    f.attrs["wall_time"] = result.wall_time


def _write_backbone(g: h5py.Group, result) -> None:
    """The per-amplitude datasets of ``/resonance`` and ``/resonance/harmonic`` over ``point``."""
    if result.amplitude.size:
        point = _point(g, result.amplitude.shape[0], "requested-amplitude index, in input order")
        _dataset(
            g,
            "amplitude",
            result.amplitude,
            "nm",
            "largest transverse tip displacement over a cycle",
            (point,),
        )
        _dataset(
            g, "angular_frequency", result.angular_frequency, "rad/ps", "NaN where none was found", (point,)
        )
        _dataset(
            g,
            "stiffness_ratio",
            result.stiffness_ratio,
            "1",
            "B_eff/B = (omega/omega_1)^2, omega_1 the linear frequency at rest",
            (point,),
        )
        _dataset(g, "point_method", list(result.point_method), "1", "how each point was computed", (point,))
        if result.damping_ratio is not None:
            _dataset(
                g, "damping_ratio", result.damping_ratio, "1", "from the logarithmic decrement", (point,)
            )
    if result.harmonic is not None:
        h = g.create_group("harmonic")
        point = _point(h, np.asarray(result.harmonic.amplitude).shape[0], "requested-amplitude index")
        _dataset(h, "amplitude", result.harmonic.amplitude, "nm", dims=(point,))
        _dataset(
            h,
            "angular_frequency",
            result.harmonic.angular_frequency,
            "rad/ps",
            "harmonic law, shooting",
            (point,),
        )


def _write_resonance(f: h5py.File, result) -> None:
    g = f.create_group("resonance")
    g.attrs["method"] = result.method
    g.attrs["linear_angular_frequency"] = result.linear_angular_frequency
    g.attrs["euler_bernoulli_angular_frequency"] = result.euler_bernoulli
    g.attrs["rippling_amplitude"] = result.rippling_amplitude
    g.attrs["wall_time"] = result.wall_time
    _write_backbone(g, result)
    if result.bias is not None:
        bias = scale(g, "bias", result.bias, "nN/nm", "static uniform transverse force")
        _dataset(
            g,
            "bias_angular_frequency",
            result.bias_angular_frequency,
            "rad/ps",
            "small oscillations about the biased equilibrium",
            (bias,),
        )
        _dataset(g, "bias_deflection", result.bias_deflection, "nm", "static tip deflection", (bias,))
    if result.sweep is not None:
        s = f.create_group("sweep")
        grid = scale(s, "drive_frequency", result.sweep.drive_frequency, "rad/ps", "common drive grid")
        _dataset(
            s,
            "amplitude_up",
            result.sweep.amplitude_up,
            "nm",
            "largest |tip y| per drive cycle, up-sweep",
            (grid,),
        )
        _dataset(s, "amplitude_down", result.sweep.amplitude_down, "nm", "down-sweep", (grid,))


def _write_size_effect(f: h5py.File, result: StudyResult) -> None:
    root = f.create_group("size_effect")
    for entry in result.entries:
        g = root.create_group(entry.tube.name)
        deflection = scale(g, "deflection", entry.deflection, "nm", "central deflection")
        _dataset(g, "force", entry.force, "nN", "total central force", (deflection,))
        _dataset(g, "harmonic_force", entry.harmonic_force, "nN", dims=(deflection,))
        _dataset(g, "force_ratio", entry.force_ratio, "1", dims=(deflection,))
        _dataset(g, "rippled_length", entry.rippled_length, "nm", dims=(deflection,))
        g.attrs["half_span"] = entry.half_span
        g.attrs["nucleation_deflection"] = entry.nucleation_deflection
        g.attrs["nucleation_force"] = entry.nucleation_force
        g.attrs["nucleation_site"] = "centre (under the load)"
        g.attrs["diameter"] = float(entry.tube.diameter)


def _write_static(f: h5py.File, result: StaticResult) -> None:
    path = f.create_group("path")
    point = _write_path(path, result.solution)
    control = result.path.control
    if control not in path:
        values = np.asarray(result.path.values)[: point.shape[0]]
        _dataset(path, control, values, result.path.units, dims=(point,))
    path.attrs["control"] = control
    if result.harmonic is not None:
        _write_path(f.create_group("harmonic/path"), result.harmonic)
    if result.shapes is not None:
        g = f.create_group("shape")
        shapes = result.shapes
        picks = scale(g, "path_index", np.asarray(shapes.path_index), "1", "which path points")
        node = index(
            g, "node", np.asarray(shapes.x).shape[-1], "centreline node index, in order along the tube"
        )
        _dataset(g, "x", shapes.x, "nm", dims=(picks, node))
        _dataset(g, "y", shapes.y, "nm", dims=(picks, node))
        rippled = np.asarray(shapes.rippled, dtype=np.int8)
        _dataset(g, "rippled", rippled, "1", "1 where the node is in the rippled phase", (picks, node))


def check_output_path(filename: str | os.PathLike) -> pathlib.Path:
    """The results file ``filename`` as a path, after checking that it can be written: its folder
    exists or can be created, a file can be made in it, and the name is not a folder. Raises a
    :class:`DynelasticaError` naming the problem (the command line checks this before solving)."""
    filename = pathlib.Path(filename)
    if filename.is_dir():
        raise DynelasticaError(f"output path {filename} is a folder; name a file, e.g. {filename / 'out.h5'}")
    try:
        filename.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=filename.parent, prefix=".dynelastica-", suffix=".probe"):
            pass
    except OSError as error:
        reason = error.strerror or str(error)
        raise DynelasticaError(f"output path {filename} cannot be written: {reason}") from None
    return filename


def save(result, filename: str | os.PathLike) -> pathlib.Path:
    """Write ``result`` (any result of :func:`dynelastica.solve_scene`) to ``filename`` (HDF5,
    docs/results.md); parent folders are created. :func:`dynelastica.save` also writes studies
    (``_save.py``).

    The file is written to a temporary name beside it and moved into place, so a reader never sees
    half a file, and nothing is left behind if writing fails (or is interrupted).
    """
    return write_atomically(filename, lambda f: write_result(f, result))


def write_atomically(filename: str | os.PathLike, fill) -> pathlib.Path:
    """A results file at ``filename``: the root attributes every file has (version, provenance,
    units), then ``fill(file)``; written to ``<filename>.partial`` and moved into place."""
    filename = check_output_path(filename)
    tmp = filename.with_name(filename.name + ".partial")
    try:
        _write(fill, tmp)
        os.replace(tmp, filename)
    finally:
        tmp.unlink(missing_ok=True)
    return filename


def _write(fill, tmp: pathlib.Path) -> None:
    with h5py.File(tmp, "w") as f:
        f.attrs["version"] = __version__
        f.attrs.update(provenance(__version__))
        f.attrs["units"] = UNITS
        fill(f)


def write_result(f: h5py.Group, result) -> None:
    """One scene's result in ``f`` (the file's root, or a study lane's group)."""
    scene = result.scene
    f.attrs["scene"] = scene.text
    f.attrs["problem"] = scene.problem
    f.attrs["law"] = scene.law
    f.attrs["mode"] = scene.mode
    f.attrs["status"] = str(result.status.value)
    f.attrs["status_message"] = result.message
    if scene.tube is not None:
        f.attrs["tube"] = scene.tube.name
    if isinstance(result, DynamicResult):
        _write_dynamic(f, result)
    elif isinstance(result, ResonanceResult):
        _write_resonance(f, result)
    elif isinstance(result, StudyResult):
        _write_size_effect(f, result)
    else:
        _write_static(f, result)
