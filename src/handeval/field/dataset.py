"""The ForceField dataset (schema: docs/interfaces.md, docs/field-format.md) and its files.

Storage is netCDF-4 through ``h5netcdf`` (one self-describing HDF5 file, read
by xarray, netCDF tools and h5py alike; no directory tree as Zarr would write,
which suits copying fields around and content-addressed stores). Every variable
keeps its dtype (float64, int32, int8) and values bit for bit, so a save/load
round trip gives an identical dataset.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Final

import numpy as np
import xarray as xr

from handeval.design.errors import DesignError

AXES = ("x", "y", "z")
NETCDF_ENGINE: Final = "h5netcdf"


class ForceField:
    """A force field on a fixed sphere: an :class:`xarray.Dataset` with a few helpers.

    The dataset is :attr:`dataset`; variables and attributes are also reachable
    directly (``field.force``, ``field["status"]``, ``field.attrs``). Dims
    ``point``, ``level``, ``axis`` (and ``joint`` for ``qpos``); see
    docs/field-format.md for every variable.
    """

    def __init__(self, dataset: xr.Dataset):
        missing = [v for v in ("points", "force", "moment", "tension", "contact_count", "status") if v not in dataset]
        if missing:
            raise DesignError("field", f"a dataset without {', '.join(missing)}", "a ForceField dataset")
        self.dataset = dataset

    def __getattr__(self, name: str) -> Any:
        if name == "dataset":
            raise AttributeError(name)
        return getattr(self.dataset, name)

    def __getitem__(self, key: Any) -> Any:
        return self.dataset[key]

    def __repr__(self) -> str:
        return f"ForceField({self.dataset!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ForceField) and self.dataset.identical(other.dataset)

    __hash__ = None  # type: ignore[assignment]

    @property
    def n_points(self) -> int:
        return int(self.dataset.sizes["point"])

    @property
    def n_levels(self) -> int:
        return int(self.dataset.sizes["level"])

    @property
    def valid(self) -> np.ndarray:
        """(point, level) bool: statuses whose force is data (converged, step-capped, no-contact)."""
        return self.dataset["status"].values <= 2

    def design(self):
        """The design this field was computed for (from the ``design_toml`` attribute)."""
        from handeval.design.toml_format import design_from_toml

        return design_from_toml(self.dataset.attrs["design_toml"])

    def save(self, path: "str | os.PathLike[str]") -> Path:
        """Write the field as netCDF-4 (h5netcdf) to ``path`` and return the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.dataset.to_netcdf(path, engine=NETCDF_ENGINE, mode="w")
        return path


def load_field(path: "str | os.PathLike[str]") -> ForceField:
    """Read a field written by :meth:`ForceField.save`."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(2, "no such file", str(path))
    try:
        dataset = xr.load_dataset(path, engine=NETCDF_ENGINE)
    except (OSError, ValueError) as error:
        raise DesignError("field", str(path), f"a netCDF force-field file ({error})") from None
    return ForceField(dataset)
