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

# The attribute that holds a stored layout summary (JSON).
SUMMARY_ATTR = "layout_summary"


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

    The dict is one JSON attribute (floats written with ``repr``, NaN
    included), so :func:`summary_from_dataset` gives back the same values, bit
    for bit; one attribute rather than a variable per entry keeps a stored
    layout a few kB that loads in milliseconds.
    """
    import json

    import numpy as np
    import xarray as xr

    plain: dict[str, Any] = {}
    for name, value in summary.items():
        if isinstance(value, np.generic):
            value = value.item()
        if not isinstance(value, (bool, int, float, str)):
            raise TypeError(f"layout summary entry {name!r}: a number, boolean or string, not {type(value).__name__}")
        plain[str(name)] = value
    return xr.Dataset(attrs={SUMMARY_ATTR: json.dumps(plain)})


def summary_from_dataset(dataset: Any) -> dict[str, Any]:
    """The summary dict :func:`summary_dataset` stored."""
    import json

    return dict(json.loads(dataset.attrs[SUMMARY_ATTR]))
