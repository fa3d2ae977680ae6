"""Hand designs as data: frozen objects, units, TOML files and finger layouts.

Public names load their modules on first use (:mod:`handeval._lazy`): the
command line reads :mod:`handeval.design.errors` and
:mod:`handeval.design.units` without importing NumPy.
"""

from typing import TYPE_CHECKING

from handeval._lazy import lazy_exports

if TYPE_CHECKING:
    from handeval.design.errors import DesignError as DesignError
    from handeval.design.layout import RigidTransform as RigidTransform
    from handeval.design.layout import finger_transform as finger_transform
    from handeval.design.layout import finger_transforms as finger_transforms
    from handeval.design.layout import paper_layout as paper_layout
    from handeval.design.layout import with_layout as with_layout
    from handeval.design.toml_format import design_from_dict as design_from_dict
    from handeval.design.toml_format import design_from_toml as design_from_toml
    from handeval.design.toml_format import design_to_toml as design_to_toml
    from handeval.design.toml_format import load_design as load_design
    from handeval.design.types import Actuator as Actuator
    from handeval.design.types import Contact as Contact
    from handeval.design.types import CoupledTransmission as CoupledTransmission
    from handeval.design.types import FingerDesign as FingerDesign
    from handeval.design.types import FingerPlacement as FingerPlacement
    from handeval.design.types import HandDesign as HandDesign
    from handeval.design.types import Joint as Joint
    from handeval.design.types import Palm as Palm
    from handeval.design.types import Phalanx as Phalanx

_EXPORTS = {
    "DesignError": "handeval.design.errors",
    "RigidTransform": "handeval.design.layout",
    "finger_transform": "handeval.design.layout",
    "finger_transforms": "handeval.design.layout",
    "paper_layout": "handeval.design.layout",
    "with_layout": "handeval.design.layout",
    "design_from_dict": "handeval.design.toml_format",
    "design_from_toml": "handeval.design.toml_format",
    "design_to_toml": "handeval.design.toml_format",
    "load_design": "handeval.design.toml_format",
    "Actuator": "handeval.design.types",
    "Contact": "handeval.design.types",
    "CoupledTransmission": "handeval.design.types",
    "FingerDesign": "handeval.design.types",
    "FingerPlacement": "handeval.design.types",
    "HandDesign": "handeval.design.types",
    "Joint": "handeval.design.types",
    "Palm": "handeval.design.types",
    "Phalanx": "handeval.design.types",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
