"""handeval: design compliant, tendon-driven, under-actuated robot hands by simulation.

The pipeline, one sub-package per layer: ``design`` (data) -> ``model``
(MuJoCo) -> ``field`` (method 3 force fields) -> ``region`` (superposition,
acquisition regions) -> ``study`` (sweeps, execution, storage) -> ``report``.
"""

from handeval._version import __version__ as __version__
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
