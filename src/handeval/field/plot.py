"""A quiver picture of a force-field slice (matplotlib, imported when used)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from handeval.design.errors import DesignError
from handeval.field.dataset import AXES, ForceField


def slice_mask(points: np.ndarray, axis: str, at: float | None) -> tuple[np.ndarray, float]:
    """Points of the slice ``axis = at`` (default: the grid value nearest the middle), with the value used, m."""
    k = AXES.index(axis)
    values = np.unique(np.round(points[:, k], 9))
    if at is None:
        at = float(values[len(values) // 2])
    nearest = float(values[np.argmin(np.abs(values - at))])
    return np.isclose(points[:, k], nearest, atol=1e-9), nearest


def plot_slice(
    field: ForceField, path: "str | os.PathLike[str]", *, axis: str = "y", at: float | None = None, level: int = -1
) -> Path:
    """Draw the force (arrows) in the plane ``axis = at`` at one level; write it to ``path``.

    Arrow colour is the force magnitude, N; grey crosses mark infeasible or
    penetrated points; small dots mark points with no contact.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ds = field.dataset
    n_levels = ds.sizes["level"]
    if not -n_levels <= level < n_levels:
        raise DesignError("level", level, f"a level in {-n_levels}..{n_levels - 1}")
    points = ds["points"].values
    mask, value = slice_mask(points, axis, at)
    u, v = [a for a in AXES if a != axis]
    iu, iv = AXES.index(u), AXES.index(v)
    force = ds["force"].values[mask, level]
    status = ds["status"].values[mask, level]
    p = points[mask] * 1e3
    magnitude = np.linalg.norm(force, axis=1)
    good = (status <= 1) & (magnitude > 0)
    fig, ax = plt.subplots(figsize=(6, 6))
    if good.any():
        arrows = ax.quiver(
            p[good, iu], p[good, iv], force[good, iu], force[good, iv], magnitude[good], cmap="viridis", pivot="tail"
        )
        fig.colorbar(arrows, ax=ax, label="|F| [N]")
    empty = status == 2
    ax.plot(p[empty, iu], p[empty, iv], ".", color="0.7", ms=2, label="no contact")
    bad = status >= 3
    ax.plot(p[bad, iu], p[bad, iv], "x", color="0.5", ms=3, label="infeasible / penetrated")
    tension = float(ds["tension"].values[level])
    ax.set_title(f"{ds.attrs.get('design_name', '')}: {axis} = {value * 1e3:g} mm, T = {tension:g} N")
    ax.set_xlabel(f"{u} [mm]")
    ax.set_ylabel(f"{v} [mm]")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize="small")
    path = Path(path)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
