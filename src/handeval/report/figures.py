"""Figures of Analysis II: Fig. 7 (force fields), Fig. 8 (acquisition regions), Fig. 9 (volume curves).

PNG files through matplotlib (Agg); the 3-D figures also as interactive plotly
figures (:func:`fig7_figure`, :func:`fig8_figure`), embedded in ``report.html``
(:mod:`handeval.report.html`, plotly.js from the output folder). Fingers are drawn at rest, each phalanx as a line
(cylinders) or as a box (box phalanges). Lengths are shown in mm, forces in N,
volumes in cm^3.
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


# The 12 edges, the 6 faces and those faces as two triangles each of a box given by :func:`finger_rest_parts`' corner order.
BOX_EDGES = ((0, 1), (1, 3), (3, 2), (2, 0), (4, 5), (5, 7), (7, 6), (6, 4), (0, 4), (1, 5), (2, 6), (3, 7))
BOX_QUADS = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))
BOX_FACES = tuple(t for a, b, c, d in BOX_QUADS for t in ((a, b, c), (a, c, d)))
FINGER_COLOUR = "black"
# The largest force's cone in Fig. 7's interactive view: this many hand-grid spacings long (plotly's
# absolute sizemode draws a cone |F| * sizeref data units long).
CONE_LENGTH = 0.9
# The interactive scenes' starting view point (plotly's default, 1.25 on each axis, crops the tall fingers).
CAMERA_EYE = {"x": 1.7, "y": 1.7, "z": 1.0}
BOX_FACE_RGBA = (0.35, 0.35, 0.35, 0.55)


def finger_rest_parts(design: Any, transforms: Sequence[Any]) -> list[np.ndarray]:
    """Each phalanx of each finger at its rest angle, m, in the frame the transforms map to.

    A round phalanx (cylinder, capsule) is its axis, a (2, 3) segment; a box
    phalanx is its 8 corners, (8, 3): corner ``4 * a + 2 * b + c`` is at the
    start (a = 0) or end (a = 1) of the phalanx, the palm side (b = 0, -x of
    the finger frame) or the back, and -y (c = 0) or +y.
    """
    out = []
    for transform in transforms:
        start, angle = np.zeros(3), 0.0
        for phalanx, joint in zip(design.finger.phalanges, design.finger.joints):
            angle += joint.rest
            axis = np.array([math.sin(angle), 0.0, math.cos(angle)])  # along the phalanx (finger frame)
            end = start + phalanx.length * axis
            if phalanx.shape == "box":
                normal = np.array([math.cos(angle), 0.0, -math.sin(angle)]) * phalanx.half_depth  # closing direction
                side = np.array([0.0, phalanx.half_width, 0.0])
                corners = [p + b * normal + c * side for p in (start, end) for b in (-1, 1) for c in (-1, 1)]
                out.append(transform.apply(np.array(corners)))
            else:
                out.append(transform.apply(np.array([start, end])))
            start = end
    return out


def _draw_parts_mpl(ax: Any, parts: Sequence[np.ndarray]) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    for part in parts:
        mm = part * 1e3
        if len(mm) == 2:
            ax.plot(*mm.T, color=FINGER_COLOUR, linewidth=3)
        else:
            ax.add_collection3d(Poly3DCollection(mm[np.array(BOX_QUADS)], facecolor=BOX_FACE_RGBA,
                                                 edgecolor=FINGER_COLOUR, linewidth=0.6))  # fmt: skip


def _parts_traces(parts: Sequence[np.ndarray]) -> list[Any]:
    """plotly traces of the finger parts: one line trace for the round phalanges, one mesh for the boxes."""
    import plotly.graph_objects as go

    lines: list[list[float | None]] = [[], [], []]
    edges: list[list[float | None]] = [[], [], []]
    boxes = [p * 1e3 for p in parts if len(p) == 8]
    for part in parts:
        mm = part * 1e3
        pairs = [(0, 1)] if len(mm) == 2 else BOX_EDGES
        target = lines if len(mm) == 2 else edges
        for a, b in pairs:
            for k in range(3):
                target[k] += [mm[a, k], mm[b, k], None]
    traces = []
    if lines[0]:
        traces.append(go.Scatter3d(x=lines[0], y=lines[1], z=lines[2], mode="lines", line=dict(color=FINGER_COLOUR, width=8),
                                   showlegend=False, hoverinfo="skip"))  # fmt: skip
    if boxes:
        verts = np.concatenate(boxes)
        faces = np.concatenate([np.array(BOX_FACES) + 8 * k for k in range(len(boxes))])
        traces.append(go.Mesh3d(x=verts[:, 0], y=verts[:, 1], z=verts[:, 2], i=faces[:, 0], j=faces[:, 1], k=faces[:, 2],
                                color="dimgray", opacity=0.6, flatshading=True, showlegend=False, hoverinfo="skip"))  # fmt: skip
        traces.append(go.Scatter3d(x=edges[0], y=edges[1], z=edges[2], mode="lines", line=dict(color=FINGER_COLOUR, width=3),
                                   showlegend=False, hoverinfo="skip"))  # fmt: skip
    return traces


def quiver_panel(points: np.ndarray, force: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
    """Arrows (mm, unit direction, N magnitude) of the points with a non-zero force."""
    magnitude = np.linalg.norm(force, axis=1)
    index = _subsample(np.flatnonzero(mask & (magnitude > 0)), MAX_ARROWS)
    direction = force[index] / magnitude[index, None]
    return {"xyz": points[index] * 1e3, "dir": direction, "mag": magnitude[index]}


def fig7(out_dir: Path, panels: Sequence[tuple[str, dict[str, np.ndarray], list[np.ndarray]]], spacing_mm: float) -> list[Path]:
    """Fig. 7: 3-D quivers as ``fig7_force_fields.png`` (matplotlib); interactive: :func:`fig7_figure`.

    ``panels``: (title, :func:`quiver_panel` output, :func:`finger_rest_parts` in m).
    """
    plt = _pyplot()
    fig = plt.figure(figsize=(6.0 * len(panels), 5.5))
    for k, (title, q, parts) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1, projection="3d")
        if len(q["xyz"]):
            length = 0.9 * spacing_mm
            colors = plt.cm.viridis(q["mag"] / max(q["mag"].max(), 1e-12))
            ax.quiver(*q["xyz"].T, *(q["dir"] * length).T, colors=colors, linewidth=0.6, arrow_length_ratio=0.3)
        _draw_parts_mpl(ax, parts)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
    fig.tight_layout()
    png = out_dir / "fig7_force_fields.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [png]


def fig7_figure(panels: Sequence[tuple[str, dict[str, np.ndarray], list[np.ndarray]]], spacing_mm: float) -> Any:
    """Fig. 7 as an interactive plotly figure (cones coloured by |F|, one 3-D scene per panel)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    pfig = make_subplots(rows=1, cols=len(panels), specs=[[{"type": "scene"}] * len(panels)],
                         subplot_titles=[p[0] for p in panels])
    for k, (title, q, parts) in enumerate(panels):
        if len(q["xyz"]):
            pfig.add_trace(go.Cone(x=q["xyz"][:, 0], y=q["xyz"][:, 1], z=q["xyz"][:, 2],
                                   u=q["dir"][:, 0] * q["mag"], v=q["dir"][:, 1] * q["mag"], w=q["dir"][:, 2] * q["mag"],
                                   sizemode="absolute", sizeref=CONE_LENGTH * spacing_mm / max(q["mag"].max(), 1e-12),
                                   colorscale="Viridis", colorbar=dict(title="|F| [N]", x=(k + 1) / len(panels) - 0.02),
                                   name=title), row=1, col=k + 1)
        for trace in _parts_traces(parts):
            pfig.add_trace(trace, row=1, col=k + 1)
    pfig.update_scenes(xaxis_title="x [mm]", yaxis_title="y [mm]", zaxis_title="z [mm]", aspectmode="data",
                       camera_eye=CAMERA_EYE)
    pfig.update_layout(height=600)
    return pfig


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


def _grid_shape(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return math.ceil(n / cols), cols


def fig8(out_dir: Path, panels: Sequence[tuple[str, Any, list[np.ndarray]]]) -> list[Path]:
    """Fig. 8: the acquisition regions (boundary surfaces) as ``fig8_regions.png`` (matplotlib); interactive:
    :func:`fig8_figure`. ``panels``: (title, Region, :func:`finger_rest_parts` in m)."""
    plt = _pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    rows, cols = _grid_shape(len(panels))
    fig = plt.figure(figsize=(5.0 * cols, 4.6 * rows))
    for k, (title, region, parts) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        faces = boundary_faces(region) * 1e3
        if len(faces):
            ax.add_collection3d(Poly3DCollection(faces, facecolor=(0.2, 0.5, 0.85, 0.35), edgecolor=(0.1, 0.2, 0.4, 0.3),
                                                 linewidth=0.2))
        _draw_parts_mpl(ax, parts)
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
    return [png]


def fig8_figure(panels: Sequence[tuple[str, Any, list[np.ndarray]]]) -> Any:
    """Fig. 8 as an interactive plotly figure (region boundary meshes, one 3-D scene per panel)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    rows, cols = _grid_shape(len(panels))
    pfig = make_subplots(rows=rows, cols=cols, specs=[[{"type": "scene"}] * cols] * rows,
                         subplot_titles=[p[0] for p in panels])
    for k, (title, region, parts) in enumerate(panels):
        r, c = divmod(k, cols)
        faces = boundary_faces(region) * 1e3
        if len(faces):
            verts = faces.reshape(-1, 3)
            idx = np.arange(len(verts)).reshape(-1, 3)
            pfig.add_trace(go.Mesh3d(x=verts[:, 0], y=verts[:, 1], z=verts[:, 2], i=idx[:, 0], j=idx[:, 1], k=idx[:, 2],
                                     color="royalblue", opacity=0.5, name=title), row=r + 1, col=c + 1)
        for trace in _parts_traces(parts):
            pfig.add_trace(trace, row=r + 1, col=c + 1)
    pfig.update_scenes(xaxis_title="x [mm]", yaxis_title="y [mm]", zaxis_title="z [mm]", aspectmode="data",
                       camera_eye=CAMERA_EYE)
    pfig.update_layout(height=480 * rows)
    return pfig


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
