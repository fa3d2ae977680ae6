"""Shared inputs of the study tests: a small, real single-finger field (seconds, not minutes)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DESIGN_FILE = ROOT / "examples" / "paper_hand.toml"
RADIUS = 0.04
LEVELS = 2
CHUNK = 16
# 11 x 11 points in the finger's closing plane: 8 chunks of 16 (the last one 9 points).
GRID = "x=0:150:15mm,y=0:0:1mm,z=0:150:15mm"


def settle():
    """Short settling (a low step cap, no rerun): the field is real but cheap, many points step-capped."""
    from handeval.field import SettleSettings

    names = {f.name for f in dataclasses.fields(SettleSettings)}
    # joint_damping=None cannot be a netCDF attribute (field issue, reported); give it a value.
    extra = {"joint_damping": 0.02} if "joint_damping" in names else {}
    return SettleSettings(max_steps=40, retries=0, **extra)


def design():
    from handeval import load_design

    return load_design(DESIGN_FILE)


def points() -> np.ndarray:
    from handeval.field import grid_points

    return grid_points(GRID)


def field_kwargs() -> dict:
    return dict(object_radius=RADIUS, points=points(), tendon_levels=LEVELS, settle=settle(), chunk_points=CHUNK)
