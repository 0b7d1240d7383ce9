"""HDF5 building blocks of the results files (docs/results.md): datasets that carry a ``units``
attribute, netCDF-4 dimension scales (so h5netcdf / xarray see named dimensions and coordinates) and
the provenance attributes of the root.

Every axis of every dataset written here has a dimension scale attached: the one the caller names, or
else a private index scale ``<dataset>_axis<k>`` in the same group, so a file never holds an axis
that a netCDF reader would have to call a "phony" dimension.
"""

from __future__ import annotations

import datetime
import importlib.metadata
from collections.abc import Sequence

import h5py
import numpy as np

DIMENSIONLESS = "1"  # the units of pure numbers, indices and labels (udunits / CF convention)
_DIMENSIONLESS_SPELLINGS = {"", "-", "–", "—", "1"}
PROVENANCE_PACKAGES = ("dynelastica", "jax", "diffrax", "numpy", "h5py")


def unit(units: str) -> str:
    """``units`` in the file's convention: "1" for dimensionless (never "-")."""
    return DIMENSIONLESS if units.strip() in _DIMENSIONLESS_SPELLINGS else units


def _array(data) -> np.ndarray:
    """``data`` as an array HDF5 and netCDF-4 readers accept: strings variable-length UTF-8,
    booleans int8 (h5py would write an HDF5 enum, which netCDF readers refuse)."""
    data = np.asarray(data)
    if data.dtype.kind in "OUS":
        return np.array(data.tolist(), dtype=h5py.string_dtype())
    if data.dtype.kind == "b":
        return data.astype(np.int8)
    return data


def dataset(
    group: h5py.Group,
    name: str,
    data,
    units: str,
    description: str = "",
    dims: Sequence[h5py.Dataset | None] = (),
) -> h5py.Dataset:
    """Write ``group/name`` with its ``units`` (and ``description``) attribute; attach ``dims[k]``
    (a dimension scale, see :func:`scale`) to axis k. An axis without a matching scale (none given,
    or one of another length) gets a private index scale."""
    ds = group.create_dataset(name, data=_array(data))
    ds.attrs["units"] = unit(units)
    if description:
        ds.attrs["description"] = description
    for axis, size in enumerate(ds.shape):
        scale_ds = dims[axis] if axis < len(dims) else None
        if scale_ds is None or scale_ds.shape != (size,):
            scale_ds = index(group, f"{name}_axis{axis}", size, f"index of axis {axis} of {name}")
        ds.dims[axis].attach_scale(scale_ds)
    return ds


def scale(group: h5py.Group, name: str, data, units: str, description: str = "") -> h5py.Dataset:
    """A 1-D coordinate dataset ``group/name`` that is also the dimension scale (netCDF dimension)
    called ``name``."""
    ds = group.create_dataset(name, data=_array(data))
    if ds.ndim != 1:
        raise ValueError(f"a dimension scale is 1-D; {name} has shape {ds.shape}")
    ds.make_scale(name)
    ds.attrs["units"] = unit(units)
    if description:
        ds.attrs["description"] = description
    return ds


def index(group: h5py.Group, name: str, size: int, description: str, start: int = 0) -> h5py.Dataset:
    """The integer index scale ``group/name`` = start, start + 1, … (units "1"); an existing scale
    of that name and length is reused."""
    existing = group.get(name)
    if isinstance(existing, h5py.Dataset) and existing.is_scale and existing.shape == (size,):
        return existing
    return scale(group, name, np.arange(start, start + size, dtype=np.int64), DIMENSIONLESS, description)


def _package_version(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def provenance(dynelastica_version: str) -> dict[str, str]:
    """Root attributes naming what wrote the file: ``<package>_version`` and ``created`` (UTC)."""
    attrs = {f"{name}_version": _package_version(name) for name in PROVENANCE_PACKAGES}
    attrs["dynelastica_version"] = dynelastica_version  # the imported code, not an installed copy
    attrs["created"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    return attrs
