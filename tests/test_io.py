"""Results files open in netCDF-4 tools: xarray (h5netcdf engine) sees every group with named
dimensions and coordinates, every variable carries ``units``, the root names what wrote the file
(docs/results.md, "Reading results with other tools").

The static and dynamic files come from small solves through the public API (one tiny cantilever; the
dynamic run's static reference is the same path, so its solve compiles once); the resonance and
size-effect files are written from hand-made results, to reach every branch of the writer without
a shooting or study solve.
"""

from __future__ import annotations

import datetime

import h5py
import numpy as np
import pytest
import xarray as xr
from catalogue import cantilever, dynamic_cantilever, resonance_result, stopped_early, study_result

import dynelastica as d

PROVENANCE = ("dynelastica_version", "jax_version", "diffrax_version", "numpy_version", "h5py_version")


def _groups(path) -> list[str]:
    names = ["/"]
    with h5py.File(path) as f:
        f.visititems(lambda name, item: names.append(name) if isinstance(item, h5py.Group) else None)
    return names


def _open_all(path) -> dict[str, xr.Dataset]:
    """Every group of the file as an xarray Dataset (loaded), after checking units and provenance."""
    with h5py.File(path) as f:
        for name in PROVENANCE:
            assert f.attrs[name] and f.attrs[name] != "unknown", name
        assert f.attrs["dynelastica_version"] == d.__version__ == f.attrs["version"]
        created = datetime.datetime.fromisoformat(f.attrs["created"])
        assert created.utcoffset() == datetime.timedelta(0)
    groups = {}
    for group in _groups(path):
        with xr.open_dataset(path, group=group, engine="h5netcdf") as ds:
            groups[group] = ds.load()
        for name, variable in groups[group].variables.items():
            assert "units" in variable.attrs, f"{group}/{name}"
            assert variable.attrs["units"] not in ("-", "–", ""), f"{group}/{name}"
        # no netCDF-invented (phony) dimensions, no fallback index of a mismatched axis
        assert not [dim for dim in groups[group].dims if "phony" in str(dim) or "_axis" in str(dim)]
    return groups


def _assert_layout(groups, layout) -> None:
    """``layout``: group → (its dimension names, its coordinate names)."""
    for group, (dims, coords) in layout.items():
        assert set(groups[group].dims) == set(dims), group
        assert set(groups[group].coords) == set(coords), group


@pytest.fixture(scope="module")
def static_result():
    return d.solve_scene(d.parse_scene(cantilever(points=4)))


@pytest.fixture(scope="module")
def static_file(static_result, tmp_path_factory):
    return d.save(static_result, tmp_path_factory.mktemp("io") / "static.h5")


@pytest.fixture(scope="module")
def dynamic_file(tmp_path_factory):
    # a law with a phase state, on the static cantilever's path (its static reference compiles once)
    scene = dynamic_cantilever(
        "frictional", 4, 200.0, path_points=4, dynamics={"damping": 4e-3, "saves": 11}, modal={"modes": 2}
    )
    return d.save(d.solve_scene(d.parse_scene(scene)), tmp_path_factory.mktemp("io") / "dynamic.h5")


def test_static_file_opens_with_xarray(static_file):
    groups = _open_all(static_file)
    _assert_layout(
        groups,
        {
            "path": ({"point"}, {"point"}),
            "harmonic/path": ({"point"}, {"point"}),
            "shape": ({"path_index", "node"}, {"path_index", "node"}),
        },
    )
    path = groups["path"]
    np.testing.assert_array_equal(path["point"], np.arange(5))
    assert path["force"].dims == ("point",) and path["force"].attrs["units"] == "nN"
    np.testing.assert_allclose(path["force"], [0.0, 7.5, 15.0, 22.5, 30.0])
    assert groups["shape"]["x"].dims == ("path_index", "node")
    assert groups["shape"]["rippled"].attrs["units"] == "1"
    assert groups["shape"]["path_index"].attrs["units"] == "1"


def test_dynamic_file_opens_with_xarray(dynamic_file):
    groups = _open_all(dynamic_file)
    _assert_layout(
        groups,
        {
            "/": ({"time"}, {"time"}),
            "tip": ({"time", "component"}, {"component"}),
            "energy": ({"time"}, set()),  # the time coordinate is the root's /time
            "phase": ({"time", "element", "gauss", "boundary"}, {"element", "gauss", "boundary"}),
            "modal": ({"mode"}, {"mode"}),
            "path": ({"point"}, {"point"}),
            "static/path": ({"point"}, {"point"}),
        },
    )
    n = groups["/"].sizes["time"]
    assert n >= 11 and groups["/"]["time"].attrs["units"] == "ps"
    tip = groups["tip"]["displacement"]
    assert tip.dims == ("time", "component") and list(groups["tip"]["component"].values) == ["x", "y"]
    phase = groups["phase"]
    assert phase["cell_fraction"].dims == ("time", "element", "gauss")
    assert phase["element_fraction"].dims == ("time", "element")
    assert phase["boundaries"].dims == ("time", "boundary") and phase.sizes["boundary"] == 8
    assert phase.sizes["element"] == 4 and phase["cell_fraction"].attrs["units"] == "1"
    np.testing.assert_array_equal(groups["modal"]["mode"], [1, 2])
    assert groups["path"]["time"].dims == ("point",)  # a variable, not the time dimension
    # the tree view inherits /time into the child groups
    with xr.open_datatree(dynamic_file, engine="h5netcdf") as tree:
        energy = tree["energy"].to_dataset()
        assert energy["kinetic"].dims == ("time",) and "time" in energy.coords
        np.testing.assert_array_equal(energy["time"], groups["/"]["time"])


def test_resonance_file_opens_with_xarray(tmp_path):
    result = resonance_result(bias=True)
    groups = _open_all(d.save(result, tmp_path / "resonance.h5"))
    _assert_layout(
        groups,
        {
            "resonance": ({"point", "bias"}, {"point", "bias"}),
            "resonance/harmonic": ({"point"}, {"point"}),
            "sweep": ({"drive_frequency"}, {"drive_frequency"}),
        },
    )
    res = groups["resonance"]
    np.testing.assert_array_equal(res["point"], [0, 1, 2])
    assert np.isnan(res["amplitude"][2]) and res["amplitude"].dims == ("point",)
    assert list(res["point_method"].values) == list(result.point_method)
    assert res["point_method"].attrs["units"] == res["stiffness_ratio"].attrs["units"] == "1"
    assert res["bias_deflection"].dims == ("bias",) and res["bias"].attrs["units"] == "nN/nm"
    assert groups["sweep"]["amplitude_up"].dims == ("drive_frequency",)


def test_size_effect_file_opens_with_xarray(tmp_path):
    result = study_result(("10-walled", "20-walled"))
    groups = _open_all(d.save(result, tmp_path / "size.h5"))
    for name in ("10-walled", "20-walled"):
        g = groups[f"size_effect/{name}"]
        assert set(g.dims) == set(g.coords) == {"deflection"}
        assert g["force_ratio"].dims == ("deflection",) and g["force_ratio"].attrs["units"] == "1"


def test_failed_static_run_still_opens(static_result, tmp_path):
    """A run stopped early (fewer points than the path asks) keeps one point per value written."""
    short = stopped_early(static_result, 2, "test stop")
    groups = _open_all(d.save(short, tmp_path / "short.h5"))
    assert groups["path"].sizes["point"] == 2 and groups["path"]["force"].shape == (2,)
