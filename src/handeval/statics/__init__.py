"""Exact quasi-static reference solver: a frictionless finger against a fixed sphere."""

from handeval.statics.solver import FingerStatics as FingerStatics
from handeval.statics.solver import StaticsResult as StaticsResult
from handeval.statics.solver import solve_finger as solve_finger
from handeval.statics.solver import solve_points as solve_points
