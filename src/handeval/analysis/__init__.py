"""The paper's analyses: Analysis I (planar, coupled two-finger hand) and Analysis II (three-finger layout study).

Public names load their modules on first use (:mod:`handeval._lazy`).
"""

from typing import TYPE_CHECKING

from handeval._lazy import lazy_exports

if TYPE_CHECKING:
    from handeval.analysis.paper import paper_hand as paper_hand
    from handeval.analysis.paper import paper_study as paper_study
    from handeval.analysis.paper_run import run_paper as run_paper

_EXPORTS = {
    "paper_hand": "handeval.analysis.paper",
    "paper_study": "handeval.analysis.paper",
    "run_paper": "handeval.analysis.paper_run",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
