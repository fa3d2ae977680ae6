"""The confirmation's simulations as study tasks: the whole-hand field and the direct test at a chunk of points.

Their stored results are keyed by this module's source (:data:`SOURCE`), so an edit of the confirmation's logic
(:mod:`handeval.optimize.confirm`) keeps them, and an edit of a task recomputes them.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np

SOURCE = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()

# Points per whole-hand field task and per direct-test task.
WHOLE_HAND_CHUNK = 256
DIRECT_CHUNK = 32


def whole_hand_chunk(arg: tuple[str, float, np.ndarray, int]) -> Any:
    """A task: the whole-hand field at some hand points, full actuation: ``force`` (point, axis), ``status`` (point, level)."""
    import xarray as xr

    from handeval.design.toml_format import design_from_toml
    from handeval.field import SettleSettings, force_field
    from handeval.region.superpose import field_dataset
    from handeval.study.worker import task_threads

    design_toml, radius, points, levels = arg
    field = force_field(design_from_toml(design_toml), object_radius=radius, points=points, finger=None,
                        tendon_levels=levels, settle=SettleSettings(nthread=task_threads()))
    ds = field_dataset(field)
    return xr.Dataset({"points": ds["points"], "force": ds["force"].isel(level=-1), "status": ds["status"]})


def direct_chunk(arg: tuple[str, float, np.ndarray]) -> Any:
    """A task: method 1 (the direct test, frictionless, in water) at some starts: ``outcome`` (start,) and
    ``held_on_palm`` (start,), the stable goal's counterpart (at rest anywhere on the palm, a finger pressing).

    Each start is released :data:`handeval.methods.compare.SYMMETRY_BREAK` off it, as in ``handeval compare``.
    """
    import xarray as xr

    from handeval.design.toml_format import design_from_toml
    from handeval.methods.compare import SYMMETRY_BREAK
    from handeval.methods.direct import direct_test

    design_toml, radius, starts = arg
    result = direct_test(design_from_toml(design_toml), object_radius=radius, starts=starts,
                         symmetry_break=SYMMETRY_BREAK)
    return xr.Dataset({"outcome": ("start", result.outcome.astype(np.int8)),
                       "held_on_palm": ("start", result.held_on_palm.astype(np.int8))})
