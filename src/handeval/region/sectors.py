"""Sector analysis of a region: how evenly it spreads about the palm axis (the grid artefact)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handeval.design.errors import DesignError
from handeval.region.acquisition import Region


@dataclass(frozen=True)
class SectorVolumes:
    """Region volume per angular sector about the palm axis.

    Attributes
    ----------
    volumes : (n_sectors,) float, m^3 (m^2 in 2-D)
    counts : (n_sectors,) int
        Region elements per sector.
    edges : (n_sectors + 1,) float, rad
        Sector boundaries, from ``start_angle``.
    """

    volumes: np.ndarray
    counts: np.ndarray
    edges: np.ndarray

    @property
    def spread(self) -> float:
        """(max - min) / mean of the sector volumes; 0 for an empty region."""
        mean = float(self.volumes.mean())
        return float((self.volumes.max() - self.volumes.min()) / mean) if mean > 0 else 0.0


def sector_volumes(
    region: Region,
    n_sectors: int = 3,
    *,
    axis: object = None,
    center: object = None,
    start_angle: float = 0.0,
    reference: object = None,
) -> SectorVolumes:
    """Split a region's elements into equal angular sectors by their centroid's angle.

    Parameters
    ----------
    region : Region
    n_sectors : int
        Number of equal sectors (3 for a three-fingered hand at 120 deg).
    axis : (3,) float, optional
        Axis of rotation; default the region's palm normal. Ignored in 2-D,
        where angles are taken in the plane.
    center : (d,) float, m, optional
        A point on the axis; default the region's palm centre.
    start_angle : float, rad
        Angle of the first sector boundary, measured from ``reference``.
    reference : (3,) float, optional
        Direction of angle 0, projected onto the plane normal to ``axis``;
        default the hand's x axis (or y when x is parallel to the axis).

    Returns
    -------
    SectorVolumes
    """
    if not isinstance(n_sectors, (int, np.integer)) or n_sectors < 1:
        raise DesignError("n_sectors", n_sectors, "a positive integer")
    d = region.ndim
    c = region.palm_center if center is None else np.asarray(center, dtype=np.float64)
    rel = region.centroids - c
    if d == 3:
        ax = region.palm_normal if axis is None else np.asarray(axis, dtype=np.float64)
        if ax.shape != (3,) or not np.isfinite(ax).all() or np.linalg.norm(ax) == 0:
            raise DesignError("axis", axis, "a non-zero, finite 3-vector")
        ax = ax / np.linalg.norm(ax)
        ref = np.asarray([1.0, 0.0, 0.0] if reference is None else reference, dtype=np.float64)
        u = ref - (ref @ ax) * ax
        if np.linalg.norm(u) < 1e-9:
            if reference is not None:
                raise DesignError("reference", reference, "a direction not parallel to the axis")
            ref = np.array([0.0, 1.0, 0.0])
            u = ref - (ref @ ax) * ax
        u /= np.linalg.norm(u)
        v = np.cross(ax, u)
        angle = np.arctan2(rel @ v, rel @ u)
    else:
        angle = np.arctan2(rel[:, 1], rel[:, 0])
    width = 2.0 * math.pi / n_sectors
    sector = np.floor(np.mod(angle - start_angle, 2.0 * math.pi) / width).astype(np.int64)
    sector = np.minimum(sector, n_sectors - 1)
    inside = region.reaches_goal
    vols = np.bincount(sector[inside], weights=region.element_volume[inside], minlength=n_sectors)
    counts = np.bincount(sector[inside], minlength=n_sectors)
    edges = start_angle + width * np.arange(n_sectors + 1)
    return SectorVolumes(volumes=vols, counts=counts, edges=edges)
