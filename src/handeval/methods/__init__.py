"""Methods 1 (direct test) and 2 (pull-out test), and their cross-validation with method 3.

Public names load their modules on first use (:mod:`handeval._lazy`).
"""

from typing import TYPE_CHECKING

from handeval._lazy import lazy_exports

if TYPE_CHECKING:
    from handeval.methods.direct import OUTCOME_NAMES as OUTCOME_NAMES
    from handeval.methods.direct import DirectTestResult as DirectTestResult
    from handeval.methods.direct import RunSettings as RunSettings
    from handeval.methods.direct import direct_test as direct_test
    from handeval.methods.medium import MEDIA as MEDIA
    from handeval.methods.medium import Medium as Medium
    from handeval.methods.motion import SettleCriteria as SettleCriteria
    from handeval.methods.pullout import PullOutResult as PullOutResult
    from handeval.methods.pullout import PullSettings as PullSettings
    from handeval.methods.pullout import hemisphere_directions as hemisphere_directions
    from handeval.methods.pullout import pullout_test as pullout_test
    from handeval.methods.compare import RESOLUTIONS as RESOLUTIONS
    from handeval.methods.compare import Comparison as Comparison
    from handeval.methods.compare import compare_methods as compare_methods
    from handeval.methods.compare_report import write_report as write_report
    from handeval.methods.superposition import fingers_interfere as fingers_interfere
    from handeval.methods.superposition import superposition_error as superposition_error

_EXPORTS = {
    "OUTCOME_NAMES": "handeval.methods.direct",
    "DirectTestResult": "handeval.methods.direct",
    "RunSettings": "handeval.methods.direct",
    "direct_test": "handeval.methods.direct",
    "MEDIA": "handeval.methods.medium",
    "Medium": "handeval.methods.medium",
    "SettleCriteria": "handeval.methods.motion",
    "PullOutResult": "handeval.methods.pullout",
    "PullSettings": "handeval.methods.pullout",
    "hemisphere_directions": "handeval.methods.pullout",
    "pullout_test": "handeval.methods.pullout",
    "RESOLUTIONS": "handeval.methods.compare",
    "Comparison": "handeval.methods.compare",
    "compare_methods": "handeval.methods.compare",
    "write_report": "handeval.methods.compare_report",
    "fingers_interfere": "handeval.methods.superposition",
    "superposition_error": "handeval.methods.superposition",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
