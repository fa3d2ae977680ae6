"""The exact statics model the tilted finger: the settled field agrees with it at a base tilt (palm.base_tilt).

The same bounds as tests/field/test_accuracy.py, on fewer points, with the
paper finger's base tilted 20 deg away from the palm axis (the splayed-rest reading).
"""

import math

import numpy as np

from handeval import force_field
from handeval.analysis.paper import paper_hand
from handeval.design.types import Palm
from handeval.statics import solve_points
from tolerances import FIELD_BRANCH_FRACTION, FIELD_STATICS_MEDIAN_RTOL, FIELD_STATICS_P99_RTOL

N_POINTS = 160


def test_tilted_field_agrees_with_statics():
    design = paper_hand("cylinder")
    design = design.replace(palm=Palm(radius=design.palm.radius, base_height=0.01, base_tilt=math.radians(20.0)))
    rng = np.random.default_rng(7)
    points = np.column_stack(
        [rng.uniform(0.0, 0.12, N_POINTS), rng.uniform(-0.03, 0.03, N_POINTS), rng.uniform(0.0, 0.14, N_POINTS)]
    )
    field = force_field(design, object_radius=0.03, points=points, finger=0, tendon_levels=4).dataset
    exact = solve_points(design, points, 0.03, field["tension"].values)
    np.testing.assert_array_equal((field["status"].values == 3).all(axis=1), np.asarray(exact.infeasible))
    status = field["status"].values
    usable = ~np.asarray(exact.infeasible)[:, None] & np.asarray(exact.converged) & (status != 1) & (status != 4)
    in_contact = usable & np.asarray(exact.in_contact)
    assert in_contact.any(axis=1).sum() >= 40, "enough points in contact"
    differs = (field["contact_count"].values > 0)[usable] != np.asarray(exact.in_contact)[usable]
    assert differs.sum() <= max(1, FIELD_BRANCH_FRACTION * usable.sum())
    reference = np.asarray(exact.force)
    error = np.linalg.norm(field["force"].values - reference, axis=-1)[in_contact]
    error /= np.linalg.norm(reference, axis=-1)[in_contact]
    print(f"median {np.median(error):.2e}, p99 {np.percentile(error, 99):.2e}, n {error.size}")
    assert np.median(error) <= FIELD_STATICS_MEDIAN_RTOL
    assert np.percentile(error, 99) <= FIELD_STATICS_P99_RTOL
    # the untilted statics disagree with this field: the tilt is what they share
    untilted = solve_points(paper_hand("cylinder"), points, 0.03, field["tension"].values)
    assert not np.array_equal(np.asarray(untilted.infeasible), np.asarray(exact.infeasible)) or np.median(
        np.linalg.norm(np.asarray(untilted.force) - reference, axis=-1)[in_contact]
        / np.linalg.norm(reference, axis=-1)[in_contact]) > 10 * FIELD_STATICS_MEDIAN_RTOL
