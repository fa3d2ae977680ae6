"""Design -> MuJoCo model (MjSpec / MJCF), and pictures of a design.

Public names load their modules on first use (:mod:`handeval._lazy`).
"""

from typing import TYPE_CHECKING

from handeval._lazy import lazy_exports

if TYPE_CHECKING:
    from handeval.model.build import ObjectSpec as ObjectSpec
    from handeval.model.build import build_model as build_model
    from handeval.model.build import build_spec as build_spec
    from handeval.model.build import check_rest_pose as check_rest_pose
    from handeval.model.build import default_object_position as default_object_position
    from handeval.model.build import fingers_touch_at_rest as fingers_touch_at_rest
    from handeval.model.build import model_xml as model_xml
    from handeval.model.settings import EngineSettings as EngineSettings

_EXPORTS = {
    "ObjectSpec": "handeval.model.build",
    "build_model": "handeval.model.build",
    "build_spec": "handeval.model.build",
    "check_rest_pose": "handeval.model.build",
    "default_object_position": "handeval.model.build",
    "fingers_touch_at_rest": "handeval.model.build",
    "model_xml": "handeval.model.build",
    "EngineSettings": "handeval.model.settings",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
