"""Figures of Analysis II: Fig. 7 (force fields), Fig. 8 (acquisition regions), Fig. 9 (volume curves).

PNG files through matplotlib (Agg); the 3-D figures also as interactive HTML
through plotly (loaded from a CDN when the file is opened). Lengths are shown
in mm, forces in N, volumes in cm^3.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from handeval.report.findings import volume_grid
from handeval.report.table import select

# Arrows drawn at most per quiver panel (a regular subsample of the points with force).
MAX_ARROWS = 1500


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _subsample(index: np.ndarray, limit: int) -> np.ndarray:
    if len(index) <= limit:
        return index
    return index[np.linspace(0, len(index) - 1, limit).astype(int)]


def finger_rest_segments(design: Any, transforms: Sequence[Any]) -> list[np.ndarray]:
    """Each finger's straight rest pose as a (2, 3) segment, m, in the frame the transforms map to.

    The segment leans away from the palm centre by the base tilt (``design.palm.base_tilt``, rad).
    """
    out = []
    tilt = design.palm.base_tilt
    for transform in transforms:
        local = np.array([[0.0, 0.0, 0.0], [-np.sin(tilt) * design.finger.length, 0.0, np.cos(tilt) * design.finger.length]])
        out.append(transform.apply(local))
    return out


def quiver_panel(points: np.ndarray, force: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
    """Arrows (mm, unit direction, N magnitude) of the points with a non-zero force."""
    magnitude = np.linalg.norm(force, axis=1)
    index = _subsample(np.flatnonzero(mask & (magnitude > 0)), MAX_ARROWS)
    direction = force[index] / magnitude[index, None]
    return {"xyz": points[index] * 1e3, "dir": direction, "mag": magnitude[index]}


def fig7(out_dir: Path, panels: Sequence[tuple[str, dict[str, np.ndarray], list[np.ndarray]]], spacing_mm: float) -> list[Path]:
    """Fig. 7: 3-D quivers. ``panels``: (title, :func:`quiver_panel` output, finger segments in m)."""
    plt = _pyplot()
    fig = plt.figure(figsize=(6.0 * len(panels), 5.5))
    for k, (title, q, segments) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1, projection="3d")
        if len(q["xyz"]):
            length = 0.9 * spacing_mm
            colors = plt.cm.viridis(q["mag"] / max(q["mag"].max(), 1e-12))
            ax.quiver(*q["xyz"].T, *(q["dir"] * length).T, colors=colors, linewidth=0.6, arrow_length_ratio=0.3)
        for seg in segments:
            ax.plot(*(seg * 1e3).T, color="k", linewidth=3)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
    fig.tight_layout()
    png = out_dir / "fig7_force_fields.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)

    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    pfig = make_subplots(rows=1, cols=len(panels), specs=[[{"type": "scene"}] * len(panels)],
                         subplot_titles=[p[0] for p in panels])
    for k, (title, q, segments) in enumerate(panels):
        if len(q["xyz"]):
            pfig.add_trace(go.Cone(x=q["xyz"][:, 0], y=q["xyz"][:, 1], z=q["xyz"][:, 2],
                                   u=q["dir"][:, 0] * q["mag"], v=q["dir"][:, 1] * q["mag"], w=q["dir"][:, 2] * q["mag"],
                                   sizemode="absolute", sizeref=max(q["mag"].max(), 1e-12) / spacing_mm,
                                   colorscale="Viridis", colorbar=dict(title="|F| [N]", x=(k + 1) / len(panels) - 0.02),
                                   name=title), row=1, col=k + 1)
        for seg in segments:
            s = seg * 1e3
            pfig.add_trace(go.Scatter3d(x=s[:, 0], y=s[:, 1], z=s[:, 2], mode="lines",
                                        line=dict(color="black", width=8), showlegend=False), row=1, col=k + 1)
    pfig.update_scenes(xaxis_title="x [mm]", yaxis_title="y [mm]", zaxis_title="z [mm]", aspectmode="data")
    html = out_dir / "fig7_force_fields.html"
    pfig.write_html(html, include_plotlyjs="cdn")
    return [png, html]


def boundary_faces(region: Any) -> np.ndarray:
    """(k, 3, 3) triangles, m: faces of region elements not shared with another region element."""
    tri = region.triangulation
    inside = region.reaches_goal
    elements = np.flatnonzero(inside)
    faces = []
    for k in range(tri.simplices.shape[1]):
        nb = tri.neighbors[elements, k]
        outer = (nb < 0) | ~inside[np.maximum(nb, 0)]
        chosen = elements[outer]
        verts = np.delete(tri.simplices[chosen], k, axis=1)
        faces.append(tri.points[verts])
    return np.concatenate(faces) if faces else np.zeros((0, 3, 3))


def fig8(out_dir: Path, panels: Sequence[tuple[str, Any, list[np.ndarray]]]) -> list[Path]:
    """Fig. 8: the acquisition regions (boundary surfaces). ``panels``: (title, Region, finger segments in m)."""
    plt = _pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    n = len(panels)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig = plt.figure(figsize=(5.0 * cols, 4.6 * rows))
    for k, (title, region, segments) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        faces = boundary_faces(region) * 1e3
        if len(faces):
            ax.add_collection3d(Poly3DCollection(faces, facecolor=(0.2, 0.5, 0.85, 0.35), edgecolor=(0.1, 0.2, 0.4, 0.3),
                                                 linewidth=0.2))
        for seg in segments:
            ax.plot(*(seg * 1e3).T, color="k", linewidth=3)
        pts = region.triangulation.points * 1e3
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(0, hi[2])
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
    fig.tight_layout()
    png = out_dir / "fig8_regions.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)

    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    pfig = make_subplots(rows=rows, cols=cols, specs=[[{"type": "scene"}] * cols] * rows,
                         subplot_titles=[p[0] for p in panels])
    for k, (title, region, segments) in enumerate(panels):
        r, c = divmod(k, cols)
        faces = boundary_faces(region) * 1e3
        if len(faces):
            verts = faces.reshape(-1, 3)
            idx = np.arange(len(verts)).reshape(-1, 3)
            pfig.add_trace(go.Mesh3d(x=verts[:, 0], y=verts[:, 1], z=verts[:, 2], i=idx[:, 0], j=idx[:, 1], k=idx[:, 2],
                                     color="royalblue", opacity=0.5, name=title), row=r + 1, col=c + 1)
        for seg in segments:
            s = seg * 1e3
            pfig.add_trace(go.Scatter3d(x=s[:, 0], y=s[:, 1], z=s[:, 2], mode="lines",
                                        line=dict(color="black", width=8), showlegend=False), row=r + 1, col=c + 1)
    pfig.update_scenes(xaxis_title="x [mm]", yaxis_title="y [mm]", zaxis_title="z [mm]", aspectmode="data")
    html = out_dir / "fig8_regions.html"
    pfig.write_html(html, include_plotlyjs="cdn")
    return [png, html]


def fig9(out_dir: Path, rows: Sequence[dict[str, Any]], best_s_mm: dict[float, float], series: str = "cylinder") -> list[Path]:
    """Fig. 9: (a) volume vs theta per radius at its best spacing, (b) volume vs s per radius (mean over theta, min-max band)."""
    plt = _pyplot()
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(11, 4.2))
    radii = sorted({r["radius_mm"] for r in select(rows, series=series)})
    for radius in radii:
        thetas, spacings, volume = volume_grid(rows, series, radius)
        best = best_s_mm[radius]
        j = int(np.argmin(np.abs(spacings - best))) if not math.isnan(best) else 0
        ax_a.plot(thetas, volume[:, j], marker="o", label=f"r = {radius:g} mm (s = {spacings[j]:g} mm)")
        mean = np.nanmean(volume, axis=0)
        line = ax_b.plot(spacings, mean, marker="o", label=f"r = {radius:g} mm")[0]
        ax_b.fill_between(spacings, np.nanmin(volume, axis=0), np.nanmax(volume, axis=0), color=line.get_color(), alpha=0.15)
    ax_a.set_xlabel("orientation theta [deg]")
    ax_a.set_ylabel("acquisition volume [cm^3]")
    ax_a.set_title("(a) volume vs orientation, at each radius's best spacing", fontsize=9)
    ax_b.set_xlabel("spacing s [mm]")
    ax_b.set_ylabel("acquisition volume [cm^3]")
    ax_b.set_title("(b) volume vs spacing (mean over theta; band: min-max)", fontsize=9)
    for ax in (ax_a, ax_b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    png = out_dir / "fig9_volume_curves.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [png]


def parameter_curves(out_dir: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> list[Path]:
    """For a general study: volume against each varied column, one line per (series, radius), mean over the rest."""
    plt = _pyplot()
    if not columns:
        return []
    fig, axes = plt.subplots(1, len(columns), figsize=(5.5 * len(columns), 4.0), squeeze=False)
    groups = sorted({(r["series"], r["radius_mm"]) for r in rows})
    for ax, name in zip(axes[0], columns):
        for series, radius in groups:
            part = select(rows, series=series, radius_mm=radius)
            xs = sorted({r[name] for r in part if not math.isnan(r[name])})
            if not xs:
                continue
            ys = [np.mean([r["volume_cm3"] for r in part if r[name] == x]) for x in xs]
            ax.plot(xs, ys, marker="o", label=f"{series}, r = {radius:g} mm")
        ax.set_xlabel(name)
        ax.set_ylabel("acquisition volume [cm^3] (mean over the other parameters)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    png = out_dir / "volume_by_parameter.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [png]
