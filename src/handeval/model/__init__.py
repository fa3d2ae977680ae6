"""Design -> MuJoCo model (MjSpec / MJCF), and pictures of a design."""

from handeval.model.build import ObjectSpec as ObjectSpec
from handeval.model.build import build_model as build_model
from handeval.model.build import build_spec as build_spec
from handeval.model.build import check_rest_pose as check_rest_pose
from handeval.model.build import default_object_position as default_object_position
from handeval.model.build import fingers_touch_at_rest as fingers_touch_at_rest
from handeval.model.build import model_xml as model_xml
from handeval.model.settings import EngineSettings as EngineSettings
