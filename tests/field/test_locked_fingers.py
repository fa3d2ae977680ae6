"""A finger locked inside another finger, or thrown through the object, is never a converged level (issue 11/14)."""

from pathlib import Path

import numpy as np

from handeval.field import FIELD_ENGINE, SettleSettings, build_field_model, settle_levels
from handeval.field.api import tension_levels
from handeval.field.hand import HAND_SETTINGS
from handeval.methods.crossval import TENDON_LEVELS, load_suite
from tests.tolerances import FIELD_TENDON_PULL_FACTOR

SUITE = Path(__file__).resolve().parents[2] / "examples" / "crossval_suite.toml"


def test_fingers_locked_together_or_thrown_through_the_object_are_not_converged():
    # The cross-validation suite's box hand (100 deg / 70 mm, r 20 mm, frictionless), two points simulated whole.
    # At the last level (40 N) of the first, fingers 1 and 2 lock inside each other (box contacts 11 mm deep, which
    # the object and palm depth sensors do not see) and press the object with 19.7 kN; at the second, an impact of
    # the same two fingers throws finger 1 through the object (its joints 2 rad beyond their range in one step),
    # and the object presses it into its joint limits with 3.5 kN. Both were "converged".
    _, cases = load_suite(SUITE)
    case = cases[11]
    design = case.design
    model = build_field_model(design, object_radius=case.radius, engine=FIELD_ENGINE)
    tensions = np.repeat(tension_levels(design, TENDON_LEVELS)[:, None], model.nu, axis=1)
    points = np.array([[-0.045, 0.01, 0.04], [-0.035, 0.005, 0.045]])
    result = settle_levels(model, points, tensions, SettleSettings().replace(**HAND_SETTINGS))
    force = np.linalg.norm(result.force, axis=-1)
    converged = result.status == 0
    # what the three tendons pull, times a generous factor: the levels before (settled cleanly) press with 0-12 N
    bound = FIELD_TENDON_PULL_FACTOR * design.n_fingers * design.actuator.force
    assert force[converged].max() < bound, (force.round(1), result.status)
    # every level is settled (converged or no contact) or flagged (step-capped or penetrated, zero force if penetrated)
    assert np.isin(result.status, (0, 1, 2, 4)).all()
    assert (force[result.status == 4] == 0).all()
    assert np.isfinite(result.force).all()
