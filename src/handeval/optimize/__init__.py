"""Design optimisation: search a design space for the hand with the largest acquisition region, then confirm it.

See docs/optimize.md. The layer sits between ``handeval.study`` (whose executor
and result store run every evaluation) and ``handeval.report``.
"""

from handeval.optimize.problem import OptimizationProblem as OptimizationProblem
from handeval.optimize.problem import load_problem as load_problem
from handeval.optimize.problem import problem_from_dict as problem_from_dict
from handeval.optimize.search import SearchResult as SearchResult
from handeval.optimize.search import run_search as run_search
