"""Pictures of a design: MuJoCo offscreen rendering, or a matplotlib drawing.

Two backends draw the same compiled model in the same pose:

- ``"mujoco"``: :class:`mujoco.Renderer` offscreen. MuJoCo picks its OpenGL
  backend from ``MUJOCO_GL`` when ``mujoco`` is first imported, and every
  handeval module imports ``mujoco`` early, so the rendering runs in a child
  process (``python -m handeval.model._gl_render``) with ``MUJOCO_GL`` and
  ``PYOPENGL_PLATFORM`` set. If the user set ``MUJOCO_GL`` (``egl`` or
  ``osmesa``) only that backend is tried; otherwise ``egl`` and then
  ``osmesa``. It needs PyPI's ``PyOpenGL`` and Debian's ``libegl1`` +
  ``libegl-mesa0`` (EGL) or ``libosmesa6`` (OSMesa).
- ``"matplotlib"``: a 3-D drawing of every geom (cylinders, capsules, boxes,
  spheres) from the model's geom poses; always available.

``backend="auto"`` (the default) tries MuJoCo and falls back to matplotlib.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.model.build import ObjectSpec, build_model
from handeval.model.render_options import BACKENDS as BACKENDS, GL_BACKENDS as GL_BACKENDS, POSES as POSES

Pose = Literal["rest", "closed"]

# Seconds a child renderer may take (import mujoco, create a GL context, render).
GL_RENDER_TIMEOUT_S = 120.0
# Opacity of the palm in the matplotlib drawing.
PALM_ALPHA = 0.35


class RenderUnavailable(RuntimeError):
    """No OpenGL backend could render offscreen (only raised for ``backend="mujoco"``)."""


@dataclass(frozen=True)
class View:
    """A free camera looking at ``lookat`` (m) from ``distance`` (m).

    ``azimuth`` and ``elevation`` are in degrees, as MuJoCo's ``mjvCamera``
    takes them: azimuth 90 looks along +y (x to the right), elevation < 0
    looks down.
    """

    lookat: tuple[float, float, float]
    distance: float
    azimuth: float
    elevation: float


def posed_model(
    design: HandDesign,
    *,
    pose: Pose = "rest",
    finger: int | None = None,
    obj: ObjectSpec | None = None,
    allow_finger_contact: bool = False,
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The checked model of ``design`` with its data at keyframe ``pose`` (forward kinematics done)."""
    if pose not in POSES:
        raise DesignError("--pose", pose, f"one of {', '.join(POSES)}")
    model = build_model(design, finger=finger, obj=obj, allow_finger_contact=allow_finger_contact)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(pose).id)
    mujoco.mj_forward(model, data)
    return model, data


def _finger_geom_ids(model: mujoco.MjModel) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom(g).name != "palm"]


def scene_bounds(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """(3,) lower and upper corners, m, of every geom except the palm (by bounding radius)."""
    ids = _finger_geom_ids(model)
    centres = data.geom_xpos[ids]
    radii = model.geom_rbound[ids][:, None]
    return (centres - radii).min(axis=0), (centres + radii).max(axis=0)


def default_view(model: mujoco.MjModel, data: mujoco.MjData, *, single_finger: bool) -> View:
    """A camera that frames the fingers (and object): side-on for one finger, oblique for a hand."""
    low, high = scene_bounds(model, data)
    low[2] = min(low[2], 0.0)
    centre = 0.5 * (low + high)
    extent = float(np.max(high - low))
    if single_finger:
        return View(tuple(centre), 1.9 * extent, azimuth=90.0, elevation=-12.0)
    return View(tuple(centre), 2.0 * extent, azimuth=135.0, elevation=-30.0)


def _gl_candidates() -> list[str]:
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen in GL_BACKENDS:
        return [chosen]
    if chosen in ("disable", "disabled", "off", "false", "0"):
        return []
    return list(GL_BACKENDS)


def render_mujoco(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    path: Path,
    view: View,
    *,
    width: int = 960,
    height: int = 720,
) -> str:
    """Render offscreen with MuJoCo in a child process; returns the GL backend used.

    Raises
    ------
    RenderUnavailable
        If no OpenGL backend works here; the message lists each one's failure.
    """
    failures = []
    with tempfile.TemporaryDirectory(prefix="handeval-render-") as tmp:
        model_file = Path(tmp) / "model.mjb"
        mujoco.mj_saveModel(model, str(model_file), None)
        request = {
            "model": str(model_file),
            "qpos": data.qpos.tolist(),
            "mocap_pos": data.mocap_pos.tolist(),
            "width": width,
            "height": height,
            "lookat": list(view.lookat),
            "distance": view.distance,
            "azimuth": view.azimuth,
            "elevation": view.elevation,
            "output": str(Path(tmp) / "image.png"),
        }
        for gl in _gl_candidates():
            env = dict(os.environ, MUJOCO_GL=gl, PYOPENGL_PLATFORM=gl)
            try:
                done = subprocess.run(
                    [sys.executable, "-m", "handeval.model._gl_render"],
                    input=json.dumps(request),
                    capture_output=True,
                    text=True,
                    env=env,
                    timeout=GL_RENDER_TIMEOUT_S,
                )
            except subprocess.TimeoutExpired:
                failures.append(f"{gl}: timed out")
                continue
            if done.returncode == 0:
                Path(path).write_bytes(Path(request["output"]).read_bytes())
                return gl
            last = (done.stderr.strip().splitlines() or ["failed"])[-1]
            failures.append(f"{gl}: {last}")
    raise RenderUnavailable("no offscreen OpenGL backend works here (" + "; ".join(failures or ["MUJOCO_GL disables it"]) + ")")


# --- matplotlib drawing -------------------------------------------------------


def _circle(n: int) -> tuple[np.ndarray, np.ndarray]:
    angle = np.linspace(0.0, 2.0 * np.pi, n)
    return np.cos(angle), np.sin(angle)


def _cylinder_surface(radius: float, half: float, n: int = 24) -> np.ndarray:
    c, s = _circle(n)
    z = np.array([-half, half])
    x = np.outer(np.ones(2), radius * c)
    y = np.outer(np.ones(2), radius * s)
    return np.stack([x, y, np.outer(z, np.ones(n))], axis=-1)


def _sphere_surface(radius: float, centre_z: float = 0.0, n: int = 16) -> np.ndarray:
    u = np.linspace(0.0, 2.0 * np.pi, n)
    v = np.linspace(0.0, np.pi, n)
    x = radius * np.outer(np.sin(v), np.cos(u))
    y = radius * np.outer(np.sin(v), np.sin(u))
    z = radius * np.outer(np.cos(v), np.ones(n)) + centre_z
    return np.stack([x, y, z], axis=-1)


def _box_faces(half: np.ndarray) -> list[np.ndarray]:
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float) * half
    faces = []
    for axis in range(3):
        for sign in (-1, 1):
            idx = [i for i in range(8) if np.sign(corners[i, axis]) == sign]
            quad = corners[idx]
            # order the four corners around the face
            others = [a for a in range(3) if a != axis]
            angle = np.arctan2(quad[:, others[1]], quad[:, others[0]])
            faces.append(quad[np.argsort(angle)])
    return faces


def _transform(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    return points @ rotation.T + translation


def _draw_geoms(ax, model: mujoco.MjModel, data: mujoco.MjData, clip: tuple[np.ndarray, np.ndarray]) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    for g in range(model.ngeom):
        kind = model.geom_type[g]
        size = model.geom_size[g]
        rgba = tuple(model.geom_rgba[g])
        rotation = data.geom_xmat[g].reshape(3, 3)
        centre = data.geom_xpos[g]
        is_palm = model.geom(g).name == "palm"
        reach = 0.6 * float(np.max(clip[1] - clip[0]))
        if is_palm:
            # see-through, so that fingers below its surface (closed pose) stay visible
            rgba = (*rgba[:3], PALM_ALPHA)
            size = size.copy()
            if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                size[0] = min(size[0], reach)
        surfaces: list[np.ndarray] = []
        faces: list[np.ndarray] = []
        if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            surfaces.append(_cylinder_surface(size[0], size[1]))
            c, s = _circle(24)
            for z in (-size[1], size[1]):
                faces.append(np.column_stack([size[0] * c, size[0] * s, np.full_like(c, z)]))
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            surfaces.append(_cylinder_surface(size[0], size[1]))
            surfaces.append(_sphere_surface(size[0], size[1]))
            surfaces.append(_sphere_surface(size[0], -size[1]))
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            surfaces.append(_sphere_surface(size[0], n=24))
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            half = np.array(size, dtype=float)
            if is_palm:
                # the single-finger palm is a huge plate: draw only the part in view
                half[:2] = np.minimum(half[:2], reach)
                centre = centre.copy()
                centre[:2] = 0.5 * (clip[0][:2] + clip[1][:2])
            faces.extend(_box_faces(half))
        else:
            continue
        for surface in surfaces:
            world = _transform(surface, rotation, centre)
            ax.plot_surface(
                world[..., 0], world[..., 1], world[..., 2], color=rgba[:3], alpha=rgba[3], linewidth=0, shade=True
            )
        if faces:
            world_faces = [_transform(face, rotation, centre) for face in faces]
            collection = Poly3DCollection(world_faces, facecolor=rgba[:3], alpha=rgba[3], edgecolor=(0, 0, 0, 0.3))
            ax.add_collection3d(collection)


def render_matplotlib(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    path: Path,
    *,
    title: str = "",
    single_finger: bool = False,
    width: int = 960,
    height: int = 720,
) -> None:
    """Draw every geom of ``model`` at ``data``'s pose in two 3-D views and save a PNG."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    low, high = scene_bounds(model, data)
    low[2] = min(low[2], -0.01)
    centre = 0.5 * (low + high)
    half = 0.55 * float(np.max(high - low))
    dpi = 100
    figure = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    views = ((22.0, -60.0, "oblique"), (0.0, -90.0, "side, looking along +y"))
    for k, (elevation, azimuth, label) in enumerate(views):
        ax = figure.add_subplot(1, 2, k + 1, projection="3d")
        _draw_geoms(ax, model, data, (centre - half, centre + half))
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elevation, azim=azimuth)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(label, fontsize=9)
        if elevation == 0.0:
            ax.set_proj_type("ortho")
            ax.set_yticklabels([])
            ax.set_ylabel("")
    frame = "finger frame" if single_finger else "hand frame"
    figure.suptitle(f"{title} ({frame})" if title else frame)
    figure.tight_layout()
    figure.savefig(path, dpi=dpi)
    plt.close(figure)


def render_design(
    design: HandDesign,
    path: str | os.PathLike[str],
    *,
    pose: Pose = "rest",
    finger: int | None = None,
    obj: ObjectSpec | None = None,
    backend: str = "auto",
    allow_finger_contact: bool = False,
    width: int = 960,
    height: int = 720,
) -> str:
    """Write a PNG picture of ``design`` at its rest pose or closed (all joints at their upper limits).

    Parameters
    ----------
    design : HandDesign
    path : path
        The PNG to write.
    pose : {"rest", "closed"}
    finger : int or None
        Draw only this finger, in its own frame (the single-finger model).
    obj : ObjectSpec or None
        Draw this sphere too.
    backend : {"auto", "mujoco", "matplotlib"}
    allow_finger_contact : bool
        As in :func:`handeval.model.build_model`.
    width, height : int
        Image size, pixels.

    Returns
    -------
    str
        What drew it: ``"mujoco-egl"``, ``"mujoco-osmesa"`` or ``"matplotlib"``.
    """
    if backend not in BACKENDS:
        raise DesignError("--backend", backend, f"one of {', '.join(BACKENDS)}")
    model, data = posed_model(design, pose=pose, finger=finger, obj=obj, allow_finger_contact=allow_finger_contact)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)  # only once the design has passed every check
    single = finger is not None
    title = f"{design.name}" + (f", finger {finger}" if single else "") + f", {pose}"
    if backend in ("auto", "mujoco"):
        try:
            gl = render_mujoco(model, data, path, default_view(model, data, single_finger=single), width=width, height=height)
            return f"mujoco-{gl}"
        except RenderUnavailable:
            if backend == "mujoco":
                raise
    render_matplotlib(model, data, path, title=title, single_finger=single, width=width, height=height)
    return "matplotlib"
