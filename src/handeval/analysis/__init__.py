"""The paper's analyses: Analysis I (planar, coupled two-finger hand) and Analysis II (three-finger layout study)."""

from handeval.analysis.paper import paper_hand as paper_hand
from handeval.analysis.paper import paper_study as paper_study
from handeval.analysis.paper_run import run_paper as run_paper
