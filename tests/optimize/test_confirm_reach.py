"""The confirmation's direct test skips starts no finger can reach: checked against method 1 itself."""

from __future__ import annotations

import numpy as np


def test_a_start_beyond_every_fingers_reach_is_missed_by_the_direct_test(paper_design):
    from handeval.design.layout import finger_transforms
    from handeval.methods.direct import MISSED, direct_test
    from handeval.optimize.confirm import out_of_reach

    radius = 0.02
    finger = paper_design.finger
    reach = sum(p.length for p in finger.phalanges) + max(p.diameter for p in finger.phalanges) / 2 + radius
    base = finger_transforms(paper_design)[0].apply(np.zeros((1, 3)))[0]
    # straight above finger 0's base joint: 2 mm beyond the bound, and 2 mm inside it
    beyond, inside = base + [0.0, 0.0, reach + 2e-3], base + [0.0, 0.0, reach - 2e-3]
    assert out_of_reach(paper_design, radius, np.array([beyond, inside])).tolist() == [True, False]
    # on the palm a sphere is never skipped, however far from the fingers
    assert not out_of_reach(paper_design, radius, np.array([[0.0, 0.0, radius]]))[0]
    # the skipped start is what method 1 finds there: nothing touches it, it stays, missed
    result = direct_test(paper_design, object_radius=radius, starts=beyond[None])
    assert result.outcome.tolist() == [MISSED]


def test_a_whole_hand_value_confirms_only_at_every_point_of_the_confirmation_resolution(paper_design):
    # at the search resolution, or near the superposed region only, it stands beside the superposition (a check of
    # the verdict); the confirmed value stays the superposed one
    from handeval.optimize.confirm import Candidate

    def candidate(at, scope="all"):
        c = Candidate("c", paper_design, 0, 1.0, {0.02: 2e-4}, superposed_value=2.0, confirm_resolution="fine")
        c.whole_hand, c.whole_hand_value, c.whole_hand_resolution = {0.02: 1e-4}, 1.0, at
        c.whole_hand_scope = scope
        return c

    fine, quick, near = candidate("fine"), candidate("quick"), candidate("fine", "region")
    assert (fine.confirmed_value, fine.method, fine.confirmed_volumes) == (1.0, "whole-hand field", {0.02: 1e-4})
    assert (quick.confirmed_value, quick.method, quick.confirmed_volumes) == (2.0, "superposition", {0.02: 2e-4})
    assert (near.confirmed_value, near.method) == (2.0, "superposition")
