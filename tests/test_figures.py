"""Figures from synthetic results files that follow docs/results.md (no solver involved)."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import h5py
import numpy as np
import pytest
from matplotlib.figure import Figure

from dynelastica._errors import DynelasticaError
from dynelastica._plot import figures, plot_results, save_figures
from dynelastica._plot.common import MISSING_GID

MIN_PNG_BYTES = 5_000  # an empty axes box is ~3 kB at this size; a drawn figure is well above


def _root(f: h5py.File, problem: str, law: str, scene: str, status: str = "complete") -> None:
    f.attrs["scene"] = scene
    f.attrs["version"] = "test"
    f.attrs["units"] = "length nm, energy aJ, time ps, force nN, moment aJ, mass zg"
    f.attrs["problem"] = problem
    f.attrs["law"] = law
    f.attrs["status"] = status


def _dataset(group: h5py.Group, name: str, data, units: str) -> None:
    group.create_dataset(name, data=np.asarray(data)).attrs["units"] = units


def _path(group: h5py.Group, force, deflection, rippled, **extras) -> None:
    _dataset(group, "force", force, "nN")
    _dataset(group, "deflection", deflection, "nm")
    _dataset(group, "rippled_length", rippled, "nm")
    for name, (values, units) in extras.items():
        _dataset(group, name, values, units)


def _cantilever_file(path: pathlib.Path) -> pathlib.Path:
    """A loading–unloading cycle of a softening cantilever, with harmonic reference and shapes."""
    n, ell = 41, 112.0
    half = n // 2 + 1
    deflection = np.concatenate([np.linspace(0, 10, half), np.linspace(10, 0, half)[1:]])
    stiffness = 3 * 1.4e6 / ell**3
    force = stiffness * deflection / (1 + 0.05 * deflection)
    boundary = np.clip(ell - 2278.0 / np.maximum(force, 1e-9), 0, ell)
    with h5py.File(path, "w") as f:
        _root(
            f,
            "cantilever",
            "energetic",
            'problem = "cantilever"\nlaw = "energetic"\n[tube]\npreset = "20-walled"\n',
        )
        _path(f.create_group("path"), force, deflection, boundary, boundary_abscissa=(boundary, "nm"))
        _path(f.create_group("harmonic/path"), stiffness * deflection, deflection, np.zeros(n))
        x = np.linspace(0, ell, 101)
        shape = f.create_group("shape")
        picks = [n // 2, n - 1]
        _dataset(shape, "path_index", picks, "-")
        _dataset(shape, "x", np.stack([x, x]), "nm")
        _dataset(shape, "y", np.stack([deflection[k] * (x / ell) ** 2 for k in picks]), "nm")
        rippled = np.stack([(x < boundary[k]).astype(np.int8) for k in picks])
        _dataset(shape, "rippled", rippled, "-")
    return path


def _uniform_moment_file(path: pathlib.Path) -> pathlib.Path:
    """A frictional M–κ̄ loop (smooth branch, plateau at M_M, rippled branch, plateau at M_m)."""
    kappa = np.concatenate([np.linspace(0, 4e-3, 30), np.linspace(4e-3, 0, 30)[1:]])
    moment = np.where(
        np.arange(kappa.size) < 30, np.minimum(1.4e6 * kappa, 2811.3), np.minimum(1.4e6 * kappa, 1996.1)
    )
    fraction = np.clip((kappa - 2e-3) / 2e-3, 0, 1)
    with h5py.File(path, "w") as f:
        _root(
            f,
            "uniform-moment",
            "frictional",
            'problem = "uniform-moment"\nlaw = "frictional"\ntitle = "loop"\n[tube]\npreset = "20-walled"\n',
        )
        _path(
            f.create_group("path"),
            np.zeros(kappa.size),
            1e3 * kappa,
            100 * fraction,
            moment=(moment, "aJ"),
            curvature=(kappa, "1/nm"),
            rippled_fraction=(fraction, "-"),
        )
        _path(
            f.create_group("harmonic/path"),
            np.zeros(kappa.size),
            1e3 * kappa,
            np.zeros(kappa.size),
            moment=(1.4e6 * kappa, "aJ"),
            curvature=(kappa, "1/nm"),
        )
    return path


def _size_effect_file(path: pathlib.Path) -> pathlib.Path:
    with h5py.File(path, "w") as f:
        _root(
            f,
            "size-effect",
            "energetic",
            'problem = "size-effect"\nlaw = "energetic"\n[study]\n'
            'tubes = ["10-walled", "20-walled", "40-walled"]\n',
        )
        root = f.create_group("size_effect")
        for name, b, knee in (("10-walled", 7.0, 0.05), ("20-walled", 14.0, 0.03), ("40-walled", 28.0, 0.02)):
            half_span = 8 * b
            relative = np.linspace(0, 0.3, 50)
            ratio = np.where(relative < knee, 1.0, 1.0 / (1 + 3 * (relative - knee)))
            harmonic = 100 * b * relative
            g = root.create_group(name)
            _dataset(g, "deflection", relative * half_span, "nm")
            _dataset(g, "force", ratio * harmonic, "nN")
            _dataset(g, "harmonic_force", harmonic, "nN")
            _dataset(g, "force_ratio", ratio, "-")
            g.attrs["half_span"] = half_span
            g.attrs["nucleation_deflection"] = knee * half_span
            g.attrs["nucleation_force"] = 100 * b * knee
            g.attrs["nucleation_site"] = "centre (under the load)"
            g.attrs["diameter"] = b
    return path


def _assert_figures(paths: list[pathlib.Path], folder: pathlib.Path, stem: str, names: set[str]) -> None:
    assert {p.name for p in paths} == {f"{stem}_{name}.png" for name in names}
    for png in paths:
        assert png.parent == folder
        assert png.is_file() and png.stat().st_size > MIN_PNG_BYTES, png
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cantilever_figures(tmp_path: pathlib.Path) -> None:
    h5 = _cantilever_file(tmp_path / "cycle.h5")
    paths = save_figures(h5)
    _assert_figures(paths, tmp_path, "cycle", {"force_deflection", "rippled_length", "shape"})


def test_uniform_moment_figures_in_another_folder(tmp_path: pathlib.Path) -> None:
    h5 = _uniform_moment_file(tmp_path / "loop.h5")
    out = tmp_path / "figs"
    paths = save_figures(h5, out)
    _assert_figures(paths, out, "loop", {"force_deflection", "rippled_length"})


def test_size_effect_figure(tmp_path: pathlib.Path) -> None:
    h5 = _size_effect_file(tmp_path / "size.h5")
    _assert_figures(save_figures(str(h5)), tmp_path, "size", {"size_effect"})


def test_forest_with_contacts_and_failed_status(tmp_path: pathlib.Path) -> None:
    penetration = np.linspace(0, 350, 40)
    with h5py.File(tmp_path / "forest.h5", "w") as f:
        _root(f, "forest", "energetic", "not [valid toml", status="failed: test stop")
        _path(
            f.create_group("path"),
            0.02 * penetration**1.2,
            penetration,
            3 * penetration,
            contacts=(np.floor(penetration / 30), "-"),
        )
    paths = save_figures(tmp_path / "forest.h5")
    _assert_figures(paths, tmp_path, "forest", {"force_deflection", "rippled_length"})


@pytest.mark.parametrize("drop", ["harmonic", "shape"])
def test_optional_groups_may_be_missing(tmp_path: pathlib.Path, drop: str) -> None:
    h5 = _cantilever_file(tmp_path / "cycle.h5")
    with h5py.File(h5, "a") as f:
        del f[drop]
    names = {p.name for p in save_figures(h5)}
    assert ("cycle_shape.png" in names) == (drop != "shape")
    assert "cycle_force_deflection.png" in names


def test_plot_results_is_save_figures() -> None:
    assert plot_results is save_figures


def test_figures_returns_figure_objects(tmp_path: pathlib.Path) -> None:
    h5 = _cantilever_file(tmp_path / "cycle.h5")
    drawn = figures(h5)
    assert list(drawn) == ["force_deflection", "rippled_length", "shape"]  # the PNG suffixes, in order
    assert all(isinstance(fig, Figure) for fig in drawn.values())
    assert drawn["force_deflection"].axes[0].get_xlabel() == "deflection (nm)"
    assert not list(tmp_path.glob("*.png"))  # drawing writes nothing


def test_an_open_file_is_read_and_left_open(tmp_path: pathlib.Path) -> None:
    h5 = _size_effect_file(tmp_path / "size.h5")
    with h5py.File(h5, "r") as f:
        assert list(figures(f)) == ["size_effect"]
        paths = save_figures(f)  # beside the file, named after it, as from a path
        assert f.id.valid
    _assert_figures(paths, tmp_path, "size", {"size_effect"})


def _not_results_hdf5(folder: pathlib.Path) -> pathlib.Path:
    with h5py.File(folder / "other.h5", "w") as f:
        f["x"] = np.arange(3.0)
    return folder / "other.h5"


@pytest.mark.parametrize("source", [42, None, b"cycle.h5", ["cycle.h5"]])
def test_a_source_that_is_no_path_nor_file_is_refused(source) -> None:
    with pytest.raises(DynelasticaError, match="path .* or an open h5py.File"):
        figures(source)


def test_files_that_are_not_results_files_are_refused(tmp_path: pathlib.Path) -> None:
    text = tmp_path / "notes.h5"
    text.write_text("not HDF5")
    with pytest.raises(DynelasticaError, match="not a dynelastica results file: it is not an HDF5"):
        save_figures(text)
    with pytest.raises(DynelasticaError, match="not a dynelastica results file.*'problem'"):
        save_figures(_not_results_hdf5(tmp_path))
    with h5py.File(tmp_path / "other.h5", "r") as f, pytest.raises(DynelasticaError, match="'version'"):
        figures(f)
    closed = h5py.File(tmp_path / "other.h5", "r")
    closed.close()
    with pytest.raises(DynelasticaError, match="closed"):
        figures(closed)
    with pytest.raises(FileNotFoundError):
        figures(tmp_path / "absent.h5")
    assert not list(tmp_path.glob("*.png"))


def _missing_rows(ax) -> list:
    return [line for line in ax.lines if line.get_gid() == MISSING_GID]


def _legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    return [t.get_text() for t in legend.get_texts()] if legend is not None else []


def _resonance_file(path: pathlib.Path, failed: list[int]) -> tuple[pathlib.Path, np.ndarray]:
    """A softening backbone whose frequency is NaN at the amplitudes ``failed`` (not converged)."""
    amplitude = np.linspace(1.0, 20.0, 8)
    omega1 = 2e-4
    omega = omega1 * (1 - 0.01 * np.clip(amplitude - 5, 0, None))
    omega[failed] = np.nan
    with h5py.File(path, "w") as f:
        _root(f, "cantilever", "energetic", 'problem = "cantilever"\nlaw = "energetic"\n')
        g = f.create_group("resonance")
        g.attrs["method"] = "shooting"
        g.attrs["linear_angular_frequency"] = omega1
        g.attrs["rippling_amplitude"] = 5.0
        _dataset(g, "amplitude", amplitude, "nm")
        _dataset(g, "angular_frequency", omega, "rad/ps")
        _dataset(g, "stiffness_ratio", (omega / omega1) ** 2, "-")
    return path, amplitude


def test_points_not_converged_are_marked_not_dropped(tmp_path: pathlib.Path) -> None:
    h5, amplitude = _resonance_file(tmp_path / "bb.h5", failed=[2, 5])
    fig = figures(h5)["backbone"]
    for ax in fig.axes:  # the frequency and B_eff/B panels
        (row,) = _missing_rows(ax)
        np.testing.assert_array_equal(row.get_xdata(), amplitude[[2, 5]])  # at each missing abscissa
        assert row.get_marker() == "x" and row.get_linestyle() == "None"
        np.testing.assert_array_equal(row.get_ydata(), [0.03, 0.03])  # near the bottom, in axes fraction
        assert "2 points not converged" in _legend_texts(ax)
    paths = save_figures(h5)
    assert [p.name for p in paths] == ["bb_backbone.png"] and paths[0].stat().st_size > MIN_PNG_BYTES


def test_a_complete_backbone_has_no_missing_marks(tmp_path: pathlib.Path) -> None:
    h5, _ = _resonance_file(tmp_path / "bb.h5", failed=[])
    fig = figures(h5)["backbone"]
    assert not any(_missing_rows(ax) for ax in fig.axes)
    assert not any("not converged" in text for ax in fig.axes for text in _legend_texts(ax))


def test_missing_path_points_are_marked(tmp_path: pathlib.Path) -> None:
    """A NaN force on the load path: marked on the load–deflection and the load-per-point panels."""
    h5 = _cantilever_file(tmp_path / "cycle.h5")
    with h5py.File(h5, "a") as f:
        force = f["path/force"][()]
        force[7] = np.nan
        f["path/force"][...] = force
        deflection = f["path/deflection"][()]
    drawn = figures(h5)
    (row,) = _missing_rows(drawn["force_deflection"].axes[0])
    np.testing.assert_array_equal(row.get_xdata(), [deflection[7]])
    assert "1 point not converged" in _legend_texts(drawn["force_deflection"].axes[0])
    rippled_panel, load_panel = drawn["rippled_length"].axes
    assert not _missing_rows(rippled_panel)
    (row,) = _missing_rows(load_panel)
    np.testing.assert_array_equal(row.get_xdata(), [7])  # abscissa: the path point
    assert _legend_texts(load_panel) == ["1 point not converged"]


def test_importing_the_package_does_not_import_matplotlib() -> None:
    code = "import sys, dynelastica._plot; assert 'matplotlib' not in sys.modules, 'matplotlib imported'"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)


def test_the_figure_worker_writes_what_save_figures_writes(tmp_path: pathlib.Path) -> None:
    """``dynelastica run`` draws in a second process (dynelastica/_plot/worker.py): the same files,
    the same errors, and in-process drawing when that process is gone."""
    from dynelastica._plot.worker import FigureWorker

    source = _cantilever_file(tmp_path / "cycle.h5")
    here = save_figures(source, tmp_path / "in-process")
    with FigureWorker() as worker:
        there = worker.draw(source)
    assert [p.name for p in there] == [p.name for p in here] and len(here) == 3
    for a, b in zip(here, there, strict=True):
        assert a.read_bytes() == b.read_bytes()
    with (
        FigureWorker() as worker,
        pytest.raises(DynelasticaError, match="not a dynelastica results file.*'problem'"),
    ):
        worker.draw(_not_results_hdf5(tmp_path))
    with FigureWorker() as worker, pytest.raises(FileNotFoundError, match="absent.h5"):
        worker.draw(tmp_path / "absent.h5")
    gone = FigureWorker()
    gone.process.kill()
    gone.process.wait()
    (tmp_path / "cycle_shape.png").unlink()
    assert [p.name for p in gone.draw(source)] == [p.name for p in here]
    assert (tmp_path / "cycle_shape.png").read_bytes() == here[-1].read_bytes()
    with FigureWorker():  # never used: ended on exit
        pass
