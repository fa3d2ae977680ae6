"""Hand designs as data: frozen objects, units, TOML files and finger layouts."""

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
