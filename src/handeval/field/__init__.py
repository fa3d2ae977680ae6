"""Method 3: force fields on a fixed sphere (settling engine, dataset, grids)."""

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
