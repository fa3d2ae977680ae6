"""Layout results in the store: the key of one layout's superposition and region, and its stored form.

A layout's result (superposition plus acquisition region, summarised as the
counts and volumes of its row of the results table) is content-addressed like
the finger-field chunks. Its key (:func:`layout_key`) holds:

- the identity of the finger field it superposes: the keys of the field's
  chunks (the mirror check included) and of those among them that failed, so
  a field whose failed chunk is computed later gives new layout keys;
- the whole layout design (fingers, palm, actuator, ...);
- the object radius;
- the hand points (the hash of their coordinates) and how they are
  triangulated;
- every region setting (:func:`handeval.study.runner.region_settings`: the
  tendon level, the goal, the sink, slide and lookahead settings);
- like every key, the versions and the fingerprint of the code
  (:func:`handeval.study.hashing.cache_key`).

So an unchanged study run again computes no layout, and changing only the goal
or a region setting recomputes the regions but no field.
"""

from __future__ import annotations

from typing import Any

from handeval.study.hashing import cache_key, canonical

KIND = "layout-region"

# How the hand points are triangulated (handeval.region.Triangulation's method; "auto": a Kuhn grid
# for a full rectilinear grid, Qhull otherwise): the mesh is a function of the points and this.
TRIANGULATION_METHOD = "auto"

# Attribute listing the summary entries stored as 0/1 (netCDF holds no booleans).
BOOLEANS_ATTR = "booleans"


def points_identity(points: Any) -> Any:
    """The hash form of an array of points (computed once, put in every layout key)."""
    return canonical(points)


def layout_key(*, field: dict[str, list[str]], design: Any, radius: float, hand_points: Any,
               region: dict[str, Any]) -> str:
    """The cache key of one layout's result (see the module docstring).

    Parameters
    ----------
    field : dict
        ``{"chunks": [...], "failed": [...]}``, the keys of the field's chunks and of its failed ones.
    design : HandDesign
    radius : float
        Object radius, m.
    hand_points : object
        :func:`points_identity` of the hand points.
    region : dict
        The region settings.
    """
    return cache_key(
        KIND,
        field={"chunks": list(field["chunks"]), "failed": sorted(field["failed"])},
        design=design,
        radius=float(radius),
        hand_points=hand_points,
        triangulation=TRIANGULATION_METHOD,
        region=region,
    )


def summary_dataset(summary: dict[str, Any]) -> Any:
    """A layout's summary (a flat dict of numbers, booleans and strings) as an :class:`xarray.Dataset`.

    Each entry becomes a 0-d variable of its own type (booleans as int8,
    listed in the ``booleans`` attribute), so :func:`summary_from_dataset`
    gives back the same dict, bit for bit.
    """
    import numpy as np
    import xarray as xr

    booleans = sorted(k for k, v in summary.items() if isinstance(v, (bool, np.bool_)))
    variables = {}
    for name, value in summary.items():
        if name in booleans:
            value = np.int8(value)
        elif not isinstance(value, (int, float, str, np.integer, np.floating)):
            raise TypeError(f"layout summary entry {name!r}: a number, boolean or string, not {type(value).__name__}")
        variables[name] = ((), value)
    return xr.Dataset(variables, attrs={BOOLEANS_ATTR: ",".join(booleans)})


def summary_from_dataset(dataset: Any) -> dict[str, Any]:
    """The summary dict :func:`summary_dataset` stored (Python ints, floats, bools and strings)."""
    booleans = set(filter(None, str(dataset.attrs.get(BOOLEANS_ATTR, "")).split(",")))
    out: dict[str, Any] = {}
    for name, variable in dataset.data_vars.items():
        value = variable.values.item()
        if isinstance(value, bytes):
            value = value.decode()
        out[str(name)] = bool(value) if name in booleans else value
    return out
