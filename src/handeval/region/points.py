"""Sample points for regions: scattered (random or quasi-random) and rectilinear grids.

Grids given as a spec string ("x=0:150:5mm,...") are the field layer's
:func:`handeval.field.grid_points`; :func:`lattice_points` takes arrays (SI).
"""

from __future__ import annotations

import warnings

import numpy as np

from handeval.design.errors import DesignError

SCATTER_METHODS = ("sobol", "halton", "random")


def _bounds(bounds: object) -> np.ndarray:
    arr = np.asarray(bounds, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] not in (2, 3):
        raise DesignError("bounds", f"shape {arr.shape}", "(d, 2) [low, high] per axis, d = 2 or 3, m")
    if not np.isfinite(arr).all() or not (arr[:, 1] > arr[:, 0]).all():
        raise DesignError("bounds", arr.tolist(), "finite bounds with high > low on every axis")
    return arr


def scattered_points(
    bounds: object, n: int, *, seed: int, method: str = "sobol", corners: bool = False
) -> np.ndarray:
    """Scattered points in an axis-aligned box, reproducible from ``seed``.

    Parameters
    ----------
    bounds : (d, 2) float, m
        ``[low, high]`` per axis, d = 2 or 3.
    n : int
        Number of points (plus 2^d corners when ``corners``).
    seed : int
        Seed of the generator (scrambling for Sobol and Halton).
    method : {"sobol", "halton", "random"}
        Scrambled Sobol or Halton sequences (:mod:`scipy.stats.qmc`), or
        uniform random points (:func:`numpy.random.default_rng`).
    corners : bool
        Add the box's corners, so the points' hull is the whole box.

    Returns
    -------
    (n, d) float, m
    """
    box = _bounds(bounds)
    d = box.shape[0]
    if not isinstance(n, (int, np.integer)) or n < d + 1:
        raise DesignError("n", n, f"an integer of at least {d + 1}")
    if method not in SCATTER_METHODS:
        raise DesignError("method", method, f"one of {', '.join(SCATTER_METHODS)}")
    from scipy.stats import qmc

    if method == "random":
        unit = np.random.default_rng(seed).random((int(n), d))
    else:
        engine = qmc.Sobol(d, scramble=True, seed=seed) if method == "sobol" else qmc.Halton(d, scramble=True, seed=seed)
        with warnings.catch_warnings():
            # Sobol's balance warning for n not a power of 2: harmless for sampling a volume.
            warnings.simplefilter("ignore", UserWarning)
            unit = engine.random(int(n))
    pts = box[:, 0] + unit * (box[:, 1] - box[:, 0])
    if corners:
        grid = np.stack(np.meshgrid(*box, indexing="ij"), axis=-1).reshape(-1, d)
        pts = np.concatenate([pts, grid])
    return pts


def lattice_points(*axes: object) -> np.ndarray:
    """All points of the rectilinear grid spanned by 1-D coordinate arrays.

    Parameters
    ----------
    *axes : 2 or 3 1-D float arrays, m
        Strictly increasing coordinates along x, y (and z).

    Returns
    -------
    (prod(len(a)), d) float, m, in C order (the last axis varies fastest).
    """
    if len(axes) not in (2, 3):
        raise DesignError("axes", f"{len(axes)} axes", "2 or 3 coordinate arrays")
    arrs = []
    for k, a in enumerate(axes):
        arr = np.asarray(a, dtype=np.float64)
        if arr.ndim != 1 or len(arr) < 2 or not np.isfinite(arr).all() or not (np.diff(arr) > 0).all():
            raise DesignError(f"axes[{k}]", a, "at least 2 finite, strictly increasing coordinates, m")
        arrs.append(arr)
    return np.stack(np.meshgrid(*arrs, indexing="ij"), axis=-1).reshape(-1, len(arrs))
