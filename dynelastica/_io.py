"""Results files: HDF5 layout of docs/results.md."""

from __future__ import annotations

import os
import pathlib

import h5py
import numpy as np

from . import __version__
from ._beam.mesh import GAUSS_WEIGHTS
from ._beam.phase import boundaries
from ._dynamics.scene import DynamicResult
from ._resonance.scene import ResonanceResult
from ._run import StaticResult, StudyResult
from ._static.base import PathSolution

UNITS = "length nm, energy aJ, time ps, force nN, moment aJ, mass zg"
_INTERNAL = {"converged"}


def _dataset(group: h5py.Group, name: str, data, units: str, description: str = "") -> None:
    ds = group.create_dataset(name, data=np.asarray(data))
    ds.attrs["units"] = units
    if description:
        ds.attrs["description"] = description


def _write_path(group: h5py.Group, solution: PathSolution) -> None:
    _dataset(group, "force", solution.force, "nN")
    _dataset(group, "deflection", solution.deflection, "nm")
    _dataset(group, "rippled_length", solution.rippled_length, "nm", "arc length in the rippled phase")
    for name, values in solution.extras.items():
        if name not in _INTERNAL:
            _dataset(group, name, values, solution.units[name])


def _write_dynamic(f: h5py.File, result) -> None:
    traj, out = result.trajectory, result.trajectory.outputs
    _dataset(f, "time", traj.time, "ps")
    _dataset(
        f.create_group("tip"),
        "displacement",
        out["tip_displacement"],
        "nm",
        "tip displacement from the reference position, (x, y)",
    )
    energy = f.create_group("energy")
    for name in ("kinetic", "elastic", "external_work", "dissipated"):
        _dataset(energy, name, out[name], "aJ")
    balance = energy_balance(out)
    _dataset(
        energy, "balance", balance, "aJ", "kinetic + elastic + dissipated - external_work - its initial value"
    )
    scale = float(np.max(np.abs(np.asarray(out["kinetic"]) + np.asarray(out["elastic"])))) or 1.0
    energy.attrs["relative_imbalance"] = float(np.max(np.abs(balance))) / scale
    phase = f.create_group("phase")
    _dataset(phase, "rippled_length", out["rippled_length"], "nm", "over time")
    if "phase" in out:  # a law with a phase state
        _dataset(
            energy,
            "phase_dissipated",
            out["phase_dissipated"],
            "aJ",
            "dissipated by the phase boundaries (f·ṡ), included in dissipated",
        )
        cells = np.asarray(out["phase"])  # (time, elements, gauss)
        beam_h = result.element_length
        weights = np.asarray(GAUSS_WEIGHTS)
        _dataset(
            phase,
            "element_fraction",
            cells @ weights,
            "1",
            "rippled fraction of each element over time, (time, elements)",
        )
        _dataset(
            phase,
            "cell_fraction",
            cells,
            "1",
            "rippled fraction of each Gauss cell (length w_g h), (time, elements, gauss)",
        )
        _dataset(
            phase,
            "boundaries",
            np.stack([boundaries(c, beam_h) for c in cells]) if len(cells) else np.zeros((0, 8)),
            "nm",
            "phase-boundary arc lengths over time, NaN-padded, (time, 8)",
        )
    if result.modal_angular_frequency is not None:
        _dataset(
            f.create_group("modal"),
            "angular_frequency",
            result.modal_angular_frequency,
            "rad/ps",
            "transverse modes of the initial (or rest) state, ascending",
        )
    if result.path is not None:
        path = f.create_group("path")
        for name, unit in (("force", "nN"), ("deflection", "nm"), ("rippled_length", "nm"), ("time", "ps")):
            _dataset(path, name, result.path[name], unit)
        path.attrs["control"] = result.scene.path.control
    if result.static is not None:
        _write_path(f.create_group("static/path"), result.static)
    f.attrs["solver"] = result.solver
    f.attrs["dt"] = result.dt
    f.attrs["steps"] = int(traj.steps)
    f.attrs["wall_time"] = result.wall_time


def _write_resonance(f: h5py.File, result) -> None:
    g = f.create_group("resonance")
    g.attrs["method"] = result.method
    g.attrs["linear_angular_frequency"] = result.linear_angular_frequency
    g.attrs["euler_bernoulli_angular_frequency"] = result.euler_bernoulli
    g.attrs["rippling_amplitude"] = result.rippling_amplitude
    g.attrs["wall_time"] = result.wall_time
    if result.amplitude.size:
        _dataset(g, "amplitude", result.amplitude, "nm", "largest transverse tip displacement over a cycle")
        _dataset(g, "angular_frequency", result.angular_frequency, "rad/ps", "NaN where none was found")
        _dataset(
            g,
            "stiffness_ratio",
            result.stiffness_ratio,
            "-",
            "B_eff/B = (omega/omega_1)^2, omega_1 the linear frequency at rest",
        )
        g.create_dataset("point_method", data=np.array(result.point_method, dtype=h5py.string_dtype()))
        if result.damping_ratio is not None:
            _dataset(g, "damping_ratio", result.damping_ratio, "-", "from the logarithmic decrement")
    if result.harmonic is not None:
        h = g.create_group("harmonic")
        _dataset(h, "amplitude", result.harmonic.amplitude, "nm")
        _dataset(
            h, "angular_frequency", result.harmonic.angular_frequency, "rad/ps", "harmonic law, shooting"
        )
    if result.bias is not None:
        _dataset(g, "bias", result.bias, "nN/nm", "static uniform transverse force")
        _dataset(
            g,
            "bias_angular_frequency",
            result.bias_angular_frequency,
            "rad/ps",
            "small oscillations about the biased equilibrium",
        )
        _dataset(g, "bias_deflection", result.bias_deflection, "nm", "static tip deflection")
    if result.sweep is not None:
        s = f.create_group("sweep")
        _dataset(s, "drive_frequency", result.sweep.drive_frequency, "rad/ps")
        _dataset(
            s, "amplitude_up", result.sweep.amplitude_up, "nm", "largest |tip y| per drive cycle, up-sweep"
        )
        _dataset(s, "amplitude_down", result.sweep.amplitude_down, "nm", "down-sweep")


def energy_balance(outputs) -> np.ndarray:
    """KE + U + D − W minus its initial value, aJ (zero for an exact integration)."""
    total = (
        np.asarray(outputs["kinetic"])
        + np.asarray(outputs["elastic"])
        + np.asarray(outputs["dissipated"])
        - np.asarray(outputs["external_work"])
    )
    return total - total[0] if total.size else total


def save(result: StaticResult | StudyResult, filename: str | os.PathLike) -> pathlib.Path:
    """Write ``result`` to ``filename`` (HDF5, docs/results.md); parent folders are created.

    The file is written to a temporary name and moved into place, so a reader never sees half a file.
    """
    filename = pathlib.Path(filename)
    filename.parent.mkdir(parents=True, exist_ok=True)
    tmp = filename.with_name(filename.name + ".partial")
    scene = result.scene
    with h5py.File(tmp, "w") as f:
        f.attrs["scene"] = scene.text
        f.attrs["version"] = __version__
        f.attrs["units"] = UNITS
        f.attrs["problem"] = scene.problem
        f.attrs["law"] = scene.law
        f.attrs["mode"] = scene.mode
        f.attrs["status"] = result.status
        if scene.tube is not None:
            f.attrs["tube"] = scene.tube.name
        if isinstance(result, DynamicResult):
            _write_dynamic(f, result)
        elif isinstance(result, ResonanceResult):
            _write_resonance(f, result)
        elif isinstance(result, StudyResult):
            root = f.create_group("size_effect")
            for entry in result.entries:
                g = root.create_group(entry.tube.name)
                _dataset(g, "deflection", entry.deflection, "nm", "central deflection")
                _dataset(g, "force", entry.force, "nN", "total central force")
                _dataset(g, "harmonic_force", entry.harmonic_force, "nN")
                _dataset(g, "force_ratio", entry.force_ratio, "-")
                _dataset(g, "rippled_length", entry.rippled_length, "nm")
                g.attrs["half_span"] = entry.half_span
                g.attrs["nucleation_deflection"] = entry.nucleation_deflection
                g.attrs["nucleation_force"] = entry.nucleation_force
                g.attrs["nucleation_site"] = "centre (under the load)"
                g.attrs["diameter"] = float(entry.tube.diameter)
        else:
            n = int(np.asarray(result.solution.force).shape[0])
            path = f.create_group("path")
            _write_path(path, result.solution)
            control = result.path.control
            if control not in path:
                _dataset(path, control, np.asarray(result.path.values)[:n], result.path.units)
            path.attrs["control"] = control
            if result.harmonic is not None:
                _write_path(f.create_group("harmonic/path"), result.harmonic)
            if result.shapes is not None:
                g = f.create_group("shape")
                _dataset(g, "path_index", result.shapes.path_index, "-")
                _dataset(g, "x", result.shapes.x, "nm")
                _dataset(g, "y", result.shapes.y, "nm")
                _dataset(g, "rippled", np.asarray(result.shapes.rippled, dtype=np.int8), "-")
    os.replace(tmp, filename)
    return filename
