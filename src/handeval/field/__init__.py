"""Method 3: force fields on a fixed sphere (settling engine, dataset, grids).

Public names load their modules on first use (:mod:`handeval._lazy`).
"""

from typing import TYPE_CHECKING

from handeval._lazy import lazy_exports

if TYPE_CHECKING:
    from handeval.field.api import FIELD_ENGINE as FIELD_ENGINE
    from handeval.field.api import force_field as force_field
    from handeval.field.api import tension_levels as tension_levels
    from handeval.field.dataset import ForceField as ForceField
    from handeval.field.dataset import load_field as load_field
    from handeval.field.engine import STATUS_NAMES as STATUS_NAMES
    from handeval.field.engine import SettleResult as SettleResult
    from handeval.field.engine import SettleSettings as SettleSettings
    from handeval.field.engine import add_field_sensors as add_field_sensors
    from handeval.field.engine import settle_levels as settle_levels
    from handeval.field.grid import grid_points as grid_points
    from handeval.field.grid import load_points as load_points
    from handeval.field.model import build_field_model as build_field_model
    from handeval.field.statics_engine import FIELD_ENGINES as FIELD_ENGINES
    from handeval.field.statics_engine import settle_statics as settle_statics

_EXPORTS = {
    "FIELD_ENGINE": "handeval.field.api",
    "force_field": "handeval.field.api",
    "tension_levels": "handeval.field.api",
    "ForceField": "handeval.field.dataset",
    "load_field": "handeval.field.dataset",
    "STATUS_NAMES": "handeval.field.engine",
    "SettleResult": "handeval.field.engine",
    "SettleSettings": "handeval.field.engine",
    "add_field_sensors": "handeval.field.engine",
    "settle_levels": "handeval.field.engine",
    "grid_points": "handeval.field.grid",
    "load_points": "handeval.field.grid",
    "build_field_model": "handeval.field.model",
    "FIELD_ENGINES": "handeval.field.statics_engine",
    "settle_statics": "handeval.field.statics_engine",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
