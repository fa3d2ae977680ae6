"""handeval: design compliant, tendon-driven, under-actuated robot hands by simulation.

The pipeline, one sub-package per layer: ``design`` (data) -> ``model``
(MuJoCo) -> ``field`` (method 3 force fields) -> ``region`` (superposition,
acquisition regions) -> ``study`` (sweeps, execution, storage) -> ``report``.

Public names load their modules on first use (:mod:`handeval._lazy`), so
``import handeval`` and the ``handeval`` command start quickly.
"""

from typing import TYPE_CHECKING

from handeval._lazy import lazy_exports
from handeval._version import __version__ as __version__

if TYPE_CHECKING:
    from handeval.design import DesignError as DesignError
    from handeval.design import HandDesign as HandDesign
    from handeval.design import finger_transform as finger_transform
    from handeval.design import finger_transforms as finger_transforms
    from handeval.design import load_design as load_design
    from handeval.design import with_layout as with_layout
    from handeval.model import EngineSettings as EngineSettings
    from handeval.model import ObjectSpec as ObjectSpec
    from handeval.model import build_model as build_model
    from handeval.model import model_xml as model_xml
    from handeval.region import PalmGoal as PalmGoal
    from handeval.region import StableGoal as StableGoal
    from handeval.region import goal_for as goal_for
    from handeval.region import Region as Region
    from handeval.region import Triangulation as Triangulation
    from handeval.region import acquisition_region as acquisition_region
    from handeval.region.superpose import superpose as superpose
    from handeval.field import ForceField as ForceField
    from handeval.field import force_field as force_field
    from handeval.field import load_field as load_field
    from handeval.methods import direct_test as direct_test
    from handeval.methods import pullout_test as pullout_test
    from handeval.methods import compare_methods as compare_methods

_EXPORTS = {
    "DesignError": "handeval.design",
    "HandDesign": "handeval.design",
    "finger_transform": "handeval.design",
    "finger_transforms": "handeval.design",
    "load_design": "handeval.design",
    "with_layout": "handeval.design",
    "EngineSettings": "handeval.model",
    "ObjectSpec": "handeval.model",
    "build_model": "handeval.model",
    "model_xml": "handeval.model",
    "PalmGoal": "handeval.region",
    "StableGoal": "handeval.region",
    "goal_for": "handeval.region",
    "Region": "handeval.region",
    "Triangulation": "handeval.region",
    "acquisition_region": "handeval.region",
    "superpose": "handeval.region.superpose",
    "ForceField": "handeval.field",
    "force_field": "handeval.field",
    "load_field": "handeval.field",
    "direct_test": "handeval.methods",
    "pullout_test": "handeval.methods",
    "compare_methods": "handeval.methods",
}
__all__ = ["__version__", *_EXPORTS]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
