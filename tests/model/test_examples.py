"""Every shipped example file loads and builds; every example design steps for 1 s with no MuJoCo warning.

Files in examples/ are hand designs (a top-level [finger] table) unless their
top-level keys name another kind in NON_DESIGN_KINDS, whose loader must then
read them. A file that is neither fails: nothing in examples/ goes untested.
"""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from handeval.design import load_design
from handeval.model import ObjectSpec, build_model, default_object_position

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
ALL_EXAMPLES = sorted(EXAMPLES.glob("*.toml"))

# top-level key -> "module:function" that loads such a file
NON_DESIGN_KINDS: dict[str, str] = {
    "series": "handeval.study.sweep:load_study",  # study files: [[series]] of designs and sweeps
    "job": "handeval.study.cluster:read_cluster_config",  # cluster configurations: [job]
    "parameters": "handeval.optimize.problem:load_problem",  # optimisation files: [parameters] of a design
    "case": "handeval.methods.crossval:load_suite",  # cross-validation suites: [[case]] of designs
}


def _kind(path: Path) -> str:
    data = tomllib.loads(path.read_text())
    kinds = [key for key in NON_DESIGN_KINDS if key in data]
    if kinds:
        return kinds[0]
    return "design" if "finger" in data else "unknown"


def test_there_are_examples():
    names = {p.name for p in ALL_EXAMPLES}
    assert {"paper_hand.toml", "paper_hand_box.toml", "single_finger.toml"} <= names


@pytest.mark.parametrize("path", ALL_EXAMPLES, ids=lambda p: p.name)
def test_example_loads_and_builds(path):
    kind = _kind(path)
    assert kind != "unknown", f"{path.name}: neither a design ([finger]) nor one of {sorted(NON_DESIGN_KINDS)}"
    if kind != "design":
        module_name, function = NON_DESIGN_KINDS[kind].split(":")
        loaded = getattr(importlib.import_module(module_name), function)(path)
        assert loaded is not None
        return
    design = load_design(path)
    hand = build_model(design)
    assert hand.nu == design.n_fingers and hand.nq == design.n_fingers * design.finger.n_joints
    for i in range(design.n_fingers):
        assert build_model(design, finger=i).nq == design.finger.n_joints
    for radius in design.object_radii or (0.03,):
        model = build_model(design, finger=0, obj=ObjectSpec(radius, default_object_position(design, radius, finger=0)))
        assert model.nmocap == 1 and model.nu == 1


@pytest.mark.parametrize("path", [p for p in ALL_EXAMPLES if _kind(p) == "design"], ids=lambda p: p.name)
def test_example_steps_one_second_without_warnings(path):
    design = load_design(path)
    radius = (design.object_radii or (0.03,))[0]
    cases = [
        build_model(design),
        build_model(design, finger=0, obj=ObjectSpec(radius, default_object_position(design, radius, finger=0))),
        build_model(design, finger=0, obj=ObjectSpec(radius, default_object_position(design, radius, finger=0), free=True)),
    ]
    for model in cases:
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
        data.ctrl[:] = design.actuator.force
        for _ in range(int(round(1.0 / model.opt.timestep))):
            mujoco.mj_step(model, data)
        warnings = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}
        assert warnings == {}, f"{path.name} ({model.nq} dof): {warnings}"
        assert np.all(np.isfinite(data.qpos))
        assert data.time == pytest.approx(1.0)
