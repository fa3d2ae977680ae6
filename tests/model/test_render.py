"""Pictures of a design: the matplotlib drawing always, and whichever backend `auto` finds here."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from handeval.design import DesignError
from handeval.model import ObjectSpec
from handeval.model.render import RenderUnavailable, posed_model, render_design, render_mujoco, default_view


def _image(path):
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[2] in (3, 4)
    return image[..., :3]


def test_matplotlib_drawing_rest_and_closed(tmp_path, paper_design):
    pictures = {}
    for pose in ("rest", "closed"):
        path = tmp_path / f"{pose}.png"
        assert render_design(paper_design, path, pose=pose, backend="matplotlib", width=480, height=360) == "matplotlib"
        pictures[pose] = _image(path)
        assert pictures[pose].shape[:2] == (360, 480)
        assert pictures[pose].std() > 0.05  # not a blank canvas
        # finger colour (rgba 0.75 0.45 0.2, shaded) appears in the drawing
        orange = (pictures[pose][..., 0] > pictures[pose][..., 2] + 0.25)
        assert orange.sum() > 200
    assert np.abs(pictures["rest"] - pictures["closed"]).mean() > 0.005  # the pose shows


def test_matplotlib_drawing_of_boxes_and_object(tmp_path):
    from handeval.design import load_design

    box = load_design(Path(__file__).resolve().parents[2] / "examples" / "paper_hand_box.toml")
    path = tmp_path / "box.png"
    render_design(box, path, finger=0, obj=ObjectSpec(0.04, (0.05, 0.0, 0.06)), backend="matplotlib", width=400, height=300)
    assert _image(path).std() > 0.05


def test_auto_uses_what_is_available(tmp_path, paper_design):
    """`auto` renders with MuJoCo where OpenGL works here, and says so; otherwise matplotlib."""
    path = tmp_path / "auto.png"
    used = render_design(paper_design, path, pose="closed", width=320, height=240)
    assert used in ("mujoco-egl", "mujoco-osmesa", "matplotlib")
    image = _image(path)
    assert image.shape[:2] == (240, 320) and image.std() > 0.02
    model, data = posed_model(paper_design, pose="closed")
    view = default_view(model, data, single_finger=False)
    if used == "matplotlib":
        with pytest.raises(RenderUnavailable):
            render_mujoco(model, data, tmp_path / "gl.png", view)
    else:  # MuJoCo drew it: the fingers' colour is in the picture
        assert (image[..., 0] > image[..., 2] + 0.2).sum() > 100


def test_disabled_gl_falls_back_to_matplotlib(tmp_path, paper_design, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "disable")
    assert render_design(paper_design, tmp_path / "a.png", backend="auto", width=200, height=160) == "matplotlib"
    with pytest.raises(RenderUnavailable):
        render_design(paper_design, tmp_path / "b.png", backend="mujoco")
    assert not (tmp_path / "b.png").exists()


def test_bad_render_arguments(tmp_path, paper_design):
    with pytest.raises(DesignError) as caught:
        render_design(paper_design, tmp_path / "x.png", pose="open")
    assert caught.value.field == "--pose"
    with pytest.raises(DesignError):
        render_design(paper_design, tmp_path / "x.png", backend="povray")
    assert not (tmp_path / "x.png").exists()
