"""Child process of :func:`handeval.model.render.render_mujoco`.

Reads one JSON request on stdin (model file, pose, camera, size, output PNG),
renders with :class:`mujoco.Renderer` and exits 0. ``MUJOCO_GL`` and
``PYOPENGL_PLATFORM`` must be set by the parent: MuJoCo reads them when it is
imported, which is why this runs in its own process.
"""

from __future__ import annotations

import json
import sys


def main() -> int:
    request = json.loads(sys.stdin.read())
    import mujoco  # after the parent set MUJOCO_GL

    model = mujoco.MjModel.from_binary_path(request["model"])
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, request["width"])
    model.vis.global_.offheight = max(model.vis.global_.offheight, request["height"])
    data = mujoco.MjData(model)
    data.qpos[:] = request["qpos"]
    if model.nmocap:
        data.mocap_pos[:] = request["mocap_pos"]
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = request["lookat"]
    camera.distance = request["distance"]
    camera.azimuth = request["azimuth"]
    camera.elevation = request["elevation"]
    renderer = mujoco.Renderer(model, height=request["height"], width=request["width"])
    try:
        renderer.update_scene(data, camera=camera)
        image = renderer.render()
    finally:
        renderer.close()
    if image.max() == 0:
        print("the rendered image is black", file=sys.stderr)
        return 1
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image

    matplotlib.image.imsave(request["output"], image)
    return 0


if __name__ == "__main__":
    sys.exit(main())
