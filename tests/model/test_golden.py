"""The MJCF of examples/paper_hand.toml equals the reviewed golden files in tests/data/golden/."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("regen_golden", ROOT / "tools" / "regen_golden.py")
regen_golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(regen_golden)  # type: ignore[union-attr]

HOW_TO_UPDATE = "if the change is intended: python tools/regen_golden.py, review `git diff tests/data/golden/`, commit"


@pytest.mark.parametrize("name", [name for name, _ in regen_golden.GOLDEN_MODELS])
def test_mjcf_matches_golden(name):
    golden = (regen_golden.GOLDEN / name).read_text()
    now = regen_golden.golden_texts()[name]
    assert now == golden, f"the MJCF of examples/paper_hand.toml changed ({name}); {HOW_TO_UPDATE}"


def test_golden_file_loads_and_matches_the_built_model(paper_design):
    """The written file loads in MuJoCo and is the built model up to MJCF's 6 significant digits."""
    from handeval.model import build_model

    loaded = mujoco.MjModel.from_xml_path(str(regen_golden.GOLDEN / "paper_hand.xml"))
    built = build_model(paper_design)
    for field in ("jnt_range", "qpos_spring", "jnt_stiffness", "geom_size", "body_pos", "body_quat", "wrap_prm", "actuator_gear"):
        np.testing.assert_allclose(getattr(loaded, field), getattr(built, field), rtol=1e-5, atol=1e-6, err_msg=field)
    assert loaded.nq == built.nq == 9 and loaded.nu == 3 and loaded.nkey == 2
