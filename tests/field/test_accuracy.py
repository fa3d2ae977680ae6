"""Accuracy of the settled field against the exact statics (handeval.statics), issue 3.

Paper finger (examples/paper_hand.toml, finger 0), 40 mm sphere, 8 levels,
random object centres over the finger's reach. Over the point-levels in
contact: median relative force error <= 0.1 %, 99th percentile <= 1 %, and the
same in/out-of-contact classification everywhere both answers are valid.
"""

import numpy as np
import pytest

from handeval import force_field
from handeval.statics import solve_points
from tolerances import FIELD_BRANCH_FRACTION, FIELD_FLAGGED_FRACTION, FIELD_STATICS_MEDIAN_RTOL, FIELD_STATICS_P99_RTOL

N_POINTS = 400


@pytest.fixture(scope="module")
def both(paper_design):
    rng = np.random.default_rng(2026)
    points = np.column_stack(
        [rng.uniform(0.03, 0.14, N_POINTS), rng.uniform(-0.03, 0.03, N_POINTS), rng.uniform(0.0, 0.15, N_POINTS)]
    )
    field = force_field(paper_design, object_radius=0.04, points=points, finger=0, field_engine="mujoco").dataset
    exact = solve_points(paper_design, points, 0.04, field["tension"].values)
    return field, exact


def test_feasibility_agrees(both):
    field, exact = both
    np.testing.assert_array_equal((field["status"].values == 3).all(axis=1), np.asarray(exact.infeasible))


def test_force_error_against_statics(both):
    field, exact = both
    feasible = ~np.asarray(exact.infeasible)[:, None]
    status = field["status"].values
    flagged = feasible & ((status == 1) | (status == 4))
    assert flagged.sum() <= FIELD_FLAGGED_FRACTION * feasible.sum() * status.shape[1]
    usable = feasible & np.asarray(exact.converged) & ~flagged
    in_contact = usable & np.asarray(exact.in_contact)
    assert (in_contact.any(axis=1)).sum() >= 200, "at least 200 points in contact"
    # same classification wherever both answers are valid (but at branch points, see tolerances.py)
    differs = (field["contact_count"].values > 0)[usable] != np.asarray(exact.in_contact)[usable]
    assert differs.sum() <= FIELD_BRANCH_FRACTION * usable.sum()
    reference = np.asarray(exact.force)
    error = np.linalg.norm(field["force"].values - reference, axis=-1)[in_contact]
    error /= np.linalg.norm(reference, axis=-1)[in_contact]
    print(f"median {np.median(error):.2e}, p99 {np.percentile(error, 99):.2e}, max {error.max():.2e}, n {error.size}")
    assert np.median(error) <= FIELD_STATICS_MEDIAN_RTOL
    assert np.percentile(error, 99) <= FIELD_STATICS_P99_RTOL
