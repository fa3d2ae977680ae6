"""Fig. 5 of the paper, replicated: the planar coupled hand's force field and acquisition region.

The picture (:func:`fig5_png`, matplotlib; :func:`fig5_html`, plotly) shows, in
the hand's (x, z) plane:

- the Delaunay triangles of the grid (blue lines);
- each triangle's average force as an arrow at its centroid (direction only,
  all the same length, since the forces span orders of magnitude; the HTML view
  gives each value on hover);
- the triangles whose path leads to the palm (the acquisition region), in blue;
- the goal region at the palm, in green;
- triangles with a vertex the object cannot occupy (it overlaps a finger or the
  palm at rest), in grey, and the fingers at rest and the palm, for orientation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handeval.analysis.planar import PlanarAnalysis, grid_spacing
from handeval.design.layout import finger_transforms
from handeval.design.toml_format import design_from_toml

REGION_COLOUR = "#6fa8dc"  # blue: leads to the palm
GOAL_COLOUR = "#38a169"  # green: the goal at the palm
EXCLUDED_COLOUR = "#d9d9d9"
MESH_COLOUR = "#1f4e96"
ARROW_COLOUR = "#222222"
FINGER_COLOUR = "#c07030"


def finger_outlines(analysis: PlanarAnalysis) -> list[np.ndarray]:
    """Each phalanx at its rest angle as a closed (5, 2) polygon in the hand's (x, z), m."""
    design = design_from_toml(analysis.field.attrs["design_toml"])
    out = []
    for frame in finger_transforms(design):
        start, angle = np.zeros(2), 0.0
        for phalanx, joint in zip(design.finger.phalanges, design.finger.joints):
            angle += joint.rest
            axis = np.array([np.sin(angle), np.cos(angle)])  # along the phalanx, finger (x, z)
            side = np.array([axis[1], -axis[0]]) * phalanx.half_depth
            end = start + phalanx.length * axis
            corners = np.array([start - side, start + side, end + side, end - side, start - side])
            hand = frame.apply(np.column_stack([corners[:, 0], np.zeros(5), corners[:, 1]]))
            out.append(hand[:, [0, 2]])
            start = end
    return out


def _arrows(analysis: PlanarAnalysis) -> tuple[np.ndarray, np.ndarray]:
    region = analysis.region
    keep = ~region.excluded & (np.linalg.norm(region.element_force, axis=1) > 0)
    direction = region.element_force[keep]
    direction = direction / np.linalg.norm(direction, axis=1)[:, None]
    return region.centroids[keep], direction


def fig5_png(analysis: PlanarAnalysis, path: str | Path, *, dpi: int = 150) -> Path:
    """Write the Fig. 5 replica as a PNG (matplotlib, Agg) and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch

    region = analysis.region
    tri = region.triangulation
    mm = 1e3
    pts = tri.points * mm
    fig, ax = plt.subplots(figsize=(7.0, 7.0))
    polygons = pts[tri.simplices]
    classes = (
        (region.excluded, EXCLUDED_COLOUR),
        (region.reaches_goal & ~region.goal, REGION_COLOUR),
        (region.goal, GOAL_COLOUR),
    )
    for mask, colour in classes:
        if mask.any():
            ax.add_collection(PolyCollection(polygons[mask], facecolors=colour, edgecolors="none", alpha=0.85))
    ax.triplot(pts[:, 0], pts[:, 1], tri.simplices, color=MESH_COLOUR, linewidth=0.4)
    centres, direction = _arrows(analysis)
    length = 0.45 * grid_spacing(analysis.field) * mm
    ax.quiver(
        centres[:, 0] * mm,
        centres[:, 1] * mm,
        direction[:, 0] * length,
        direction[:, 1] * length,
        angles="xy",
        scale_units="xy",
        scale=1.0,
        width=0.003,
        color=ARROW_COLOUR,
    )
    for outline in finger_outlines(analysis):
        ax.fill(outline[:, 0] * mm, outline[:, 1] * mm, facecolor="none", edgecolor=FINGER_COLOUR, linewidth=1.2)
    ax.axhline(0.0, color="black", linewidth=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm), palm at z = 0")
    radius = analysis.field.attrs["object_radius"] * mm
    ax.set_title(
        f"{analysis.field.attrs['design_name']}: disc r = {radius:g} mm, "
        f"F_act = {analysis.field['actuator_force'].values[-1]:g} N\n"
        f"acquisition region {analysis.area * 1e4:.4g} cm^2 ({region.count} of {region.n_elements} triangles)"
    )
    ax.legend(
        handles=[
            Patch(color=REGION_COLOUR, label="leads to the palm"),
            Patch(color=GOAL_COLOUR, label="goal at the palm"),
            Patch(color=EXCLUDED_COLOUR, label="object overlaps the hand"),
        ],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.08),
        ncol=3,
        fontsize=8,
    )
    ax.autoscale_view()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def _polygon_trace(polygons: np.ndarray, colour: str, name: str):
    import plotly.graph_objects as go

    xs: list[float | None] = []
    zs: list[float | None] = []
    for polygon in polygons:
        xs.extend([*polygon[:, 0], polygon[0, 0], None])
        zs.extend([*polygon[:, 1], polygon[0, 1], None])
    return go.Scatter(x=xs, y=zs, fill="toself", fillcolor=colour, mode="none", name=name, hoverinfo="skip")


def fig5_html(analysis: PlanarAnalysis, path: str | Path) -> Path:
    """Write an interactive view of Fig. 5 (plotly; plotly.js from the page's folder) and return its path."""
    from handeval.report.html import write_plotly_page

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_plotly_page(path, fig5_figure(analysis))


def fig5_figure(analysis: PlanarAnalysis):
    """The interactive Fig. 5 as a plotly figure (region, triangles, force directions, |F| on hover, fingers)."""
    import plotly.graph_objects as go

    region = analysis.region
    tri = region.triangulation
    mm = 1e3
    pts = tri.points * mm
    polygons = pts[tri.simplices]
    fig = go.Figure()
    for mask, colour, name in (
        (region.excluded, EXCLUDED_COLOUR, "object overlaps the hand"),
        (region.reaches_goal & ~region.goal, REGION_COLOUR, "leads to the palm"),
        (region.goal, GOAL_COLOUR, "goal at the palm"),
    ):
        if mask.any():
            fig.add_trace(_polygon_trace(polygons[mask], colour, name))
    edges: list[float | None] = []
    edges_z: list[float | None] = []
    for simplex in tri.simplices:
        for a, b in ((0, 1), (1, 2), (2, 0)):
            edges.extend([pts[simplex[a], 0], pts[simplex[b], 0], None])
            edges_z.extend([pts[simplex[a], 1], pts[simplex[b], 1], None])
    fig.add_trace(go.Scatter(x=edges, y=edges_z, mode="lines", line=dict(color=MESH_COLOUR, width=0.6), name="Delaunay triangles", hoverinfo="skip"))
    centres, direction = _arrows(analysis)
    length = 0.45 * grid_spacing(analysis.field) * mm
    ax: list[float | None] = []
    az: list[float | None] = []
    for c, d in zip(centres * mm, direction):
        ax.extend([c[0], c[0] + length * d[0], None])
        az.extend([c[1], c[1] + length * d[1], None])
    fig.add_trace(go.Scatter(x=ax, y=az, mode="lines", line=dict(color=ARROW_COLOUR, width=1.2), name="force direction", hoverinfo="skip"))
    keep = ~region.excluded
    force = region.element_force[keep]
    fig.add_trace(
        go.Scatter(
            x=region.centroids[keep, 0] * mm,
            y=region.centroids[keep, 1] * mm,
            mode="markers",
            marker=dict(size=5, color=np.linalg.norm(force, axis=1), colorscale="Viridis", colorbar=dict(title="|F| (N)")),
            customdata=np.column_stack([force, region.reaches_goal[keep]]),
            hovertemplate="x %{x:.1f} mm, z %{y:.1f} mm<br>F = (%{customdata[0]:.3g}, %{customdata[1]:.3g}) N"
            "<br>leads to the palm: %{customdata[2]}<extra></extra>",
            name="triangle force (centroid)",
        )
    )
    for i, outline in enumerate(finger_outlines(analysis)):
        fig.add_trace(
            go.Scatter(
                x=outline[:, 0] * mm,
                y=outline[:, 1] * mm,
                mode="lines",
                line=dict(color=FINGER_COLOUR),
                name="fingers at rest",
                showlegend=i == 0,
                legendgroup="fingers",
                hoverinfo="skip",
            )
        )
    radius = analysis.field.attrs["object_radius"] * mm
    fig.update_layout(
        title=f"{analysis.field.attrs['design_name']}: disc r = {radius:g} mm, acquisition region "
        f"{analysis.area * 1e4:.4g} cm^2 ({region.count} of {region.n_elements} triangles)",
        xaxis_title="x (mm)",
        yaxis_title="z (mm), palm at z = 0",
        yaxis=dict(scaleanchor="x", scaleratio=1),
        template="plotly_white",
        legend=dict(orientation="h", yanchor="top", y=-0.12),  # below the plot, clear of the colour bar
    )
    return fig
