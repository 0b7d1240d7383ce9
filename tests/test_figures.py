"""Figures from synthetic results files that follow docs/results.md (no solver involved)."""

from __future__ import annotations

import pathlib

import h5py
import numpy as np
import pytest

from analysis.figures import plot_results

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
    paths = plot_results(h5)
    _assert_figures(paths, tmp_path, "cycle", {"force_deflection", "rippled_length", "shape"})


def test_uniform_moment_figures_in_another_folder(tmp_path: pathlib.Path) -> None:
    h5 = _uniform_moment_file(tmp_path / "loop.h5")
    out = tmp_path / "figs"
    paths = plot_results(h5, out)
    _assert_figures(paths, out, "loop", {"force_deflection", "rippled_length"})


def test_size_effect_figure(tmp_path: pathlib.Path) -> None:
    h5 = _size_effect_file(tmp_path / "size.h5")
    _assert_figures(plot_results(str(h5)), tmp_path, "size", {"size_effect"})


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
    paths = plot_results(tmp_path / "forest.h5")
    _assert_figures(paths, tmp_path, "forest", {"force_deflection", "rippled_length"})


@pytest.mark.parametrize("drop", ["harmonic", "shape"])
def test_optional_groups_may_be_missing(tmp_path: pathlib.Path, drop: str) -> None:
    h5 = _cantilever_file(tmp_path / "cycle.h5")
    with h5py.File(h5, "a") as f:
        del f[drop]
    names = {p.name for p in plot_results(h5)}
    assert ("cycle_shape.png" in names) == (drop != "shape")
    assert "cycle_force_deflection.png" in names
