"""The whole-hand field (handeval.field.hand): fingers settled alone and added, the hand simulated whole where they meet."""

import math

import mujoco
import numpy as np
import pytest

from handeval.design import FingerPlacement, Palm
from handeval.design.layout import finger_transforms, with_layout
from handeval.field import SettleSettings, force_field
from handeval.model import build_model
from handeval.region.superpose import superpose
from tests.tolerances import SUPERPOSE_FULL_HAND_RTOL


@pytest.fixture(scope="module")
def far_apart(paper_design):
    # Two opposed fingers 240 mm apart: they never touch each other, even fully closed.
    return paper_design.replace(
        fingers=(FingerPlacement(0.0, 0.12), FingerPlacement(math.pi, 0.12)), palm=Palm(radius=0.25)
    )


@pytest.mark.parametrize("field_engine", ["statics", "mujoco"])
def test_whole_hand_equals_superposition_where_no_two_fingers_touch(far_apart, field_engine):
    """At random hand points the decomposed field equals handeval.superpose of the finger field.

    The finger field is computed at every hand point mapped into every finger's
    frame, so superposition interpolates at its own nodes and adds no error of
    its own: what is compared is the engine's whole-hand sum, with either engine
    settling the fingers alone (the statics engine also takes the free finger's
    solution where the object is clear of its path: forces exactly those of solving them).
    """
    radius, levels = 0.03, 2
    rng = np.random.default_rng(11)
    hand = np.column_stack([rng.uniform(-0.17, 0.17, 48), rng.uniform(-0.03, 0.03, 48), rng.uniform(0.035, 0.12, 48)])
    full = force_field(far_apart, object_radius=radius, points=hand, tendon_levels=levels, field_engine=field_engine).dataset
    assert full.attrs["field_engine"] == field_engine
    assert not full["coupled"].values.any()  # these fingers never meet
    local = np.concatenate([t.inverse().apply(hand) for t in finger_transforms(far_apart)])
    finger = force_field(far_apart, object_radius=radius, points=local, finger=0, tendon_levels=levels, field_engine=field_engine)
    compared = 0
    for level in range(levels):
        sup = superpose(finger, far_apart, hand, level=level)
        usable = sup.valid & (full["status"].values[:, level] <= 2)
        f_full = full["force"].values[usable, level]
        assert np.isfinite(f_full).all()
        scale = float(np.abs(f_full).max())
        np.testing.assert_allclose(f_full, sup.force[usable], rtol=SUPERPOSE_FULL_HAND_RTOL, atol=SUPERPOSE_FULL_HAND_RTOL * scale)
        compared += int((np.linalg.norm(f_full, axis=1) > 0).sum())
    assert compared >= 10  # enough points where a finger presses on the object


def _touching(model, data, qpos) -> set:
    """The pairs of fingers (i, k), i < k, whose geoms overlap at ``qpos``."""
    owner = [model.geom(g).name.split("_")[0] for g in range(model.ngeom)]
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    pairs = set()
    for c in data.contact[: data.ncon]:
        a, b = owner[c.geom[0]], owner[c.geom[1]]
        if c.dist < 0 and a != b and a.startswith("f") and b.startswith("f"):
            pairs.add(tuple(sorted((int(a[1:]), int(b[1:])))))
    return pairs


def test_where_fingers_meet_the_hand_is_simulated_whole(paper_design):
    """Paper layout at s = 70 mm: free fingers jam at the palm centre, some points are simulated whole.

    Never NaN, bit-identical serial and parallel (the free groups' closings included); at every decomposed point no
    two fingers touch at any level's settled pose (MuJoCo's collision on the
    hand) unless both close freely in one jammed group (whose own free closing
    holds that contact).
    """
    design = with_layout(paper_design, math.radians(120), 0.07)
    radius, levels = 0.04, 2
    rng = np.random.default_rng(5)
    hand = np.column_stack([rng.uniform(-0.09, 0.09, (14, 2)), rng.uniform(0.045, 0.13, 14)])
    # and three points whose fingers meet (on the geoms, not only the bounding capsules): at the first
    # level near the palm, at the second level high above it
    hand = np.vstack([hand, [[0.0, 0.0, 0.06], [0.02, 0.0, 0.12], [0.012, -0.012, 0.045], [0.024, 0.012, 0.069], [-0.024, 0.0, 0.141]]])
    # and two where one finger holds the object and the other two close freely into each other (two-finger groups)
    hand = np.vstack([hand, [[-0.048, -0.012, 0.141], [-0.072, 0.0, 0.057]]])
    fields = [
        force_field(design, object_radius=radius, points=hand, tendon_levels=levels, settle=SettleSettings(nthread=t)).dataset
        for t in (1, 2)
    ]
    for name in fields[0].data_vars:
        assert np.array_equal(fields[0][name].values, fields[1][name].values), name
    ds = fields[0]
    coupled = ds["coupled"].values.astype(bool)
    assert coupled.any() and (~coupled).any()
    assert (ds["coupled_level"].values[coupled] >= 1).any()  # a point that continues from the level before they meet
    for name in ("force", "moment", "qpos", "max_depth"):
        assert np.isfinite(ds[name].values).all(), name
    assert set(np.unique(ds["status"].values)) <= {0, 1, 2, 3, 4}
    model = build_model(design, allow_finger_contact=True)
    data = mujoco.MjData(model)
    feasible = (ds["status"].values != 3).all(axis=1)
    group = ds["free_group"].values
    # two or more free groups jam: with two threads their closings ran side by side, bit-identical to one thread
    assert len(np.unique(group[group > 0])) >= 2
    checked = 0
    for k in np.flatnonzero(~coupled & feasible):
        for level in range(levels):
            for i, j in _touching(model, data, ds["qpos"].values[k, level]):
                assert group[k] >> i & 1 and group[k] >> j & 1, (hand[k], level, i, j)
            checked += 1
    assert checked >= 8


@pytest.mark.parametrize("shape", ["cylinder", "capsule", "box"])
def test_mirrored_finger_points_are_bit_identical(paper_design, shape):
    """A finger point with y < 0 simulated as its mirror image (settle_mirrored) gives what simulating it gives, bit for bit."""
    from dataclasses import replace

    from handeval.field import FIELD_ENGINE, build_field_model, settle_levels
    from handeval.field.hand import mirror_symmetric, settle_mirrored

    size = dict(width=0.012, depth=0.01) if shape == "box" else dict(diameter=0.01)
    finger = replace(paper_design.finger, phalanges=tuple(replace(p, shape=shape, **size) for p in paper_design.finger.phalanges))
    design = paper_design.replace(finger=finger)
    model = build_field_model(design, object_radius=0.03, finger=0, engine=FIELD_ENGINE)
    assert mirror_symmetric(model)
    rng = np.random.default_rng(2)
    half = np.column_stack([rng.uniform(-0.02, 0.12, 20), rng.uniform(0.0, 0.03, 20), rng.uniform(0.0, 0.13, 20)])
    points = np.vstack([half, half * [1, -1, 1]])  # each point and its mirror image
    tensions = np.array([[15.0], [40.0]])
    direct = settle_levels(model, points, tensions, SettleSettings(nthread=1))
    mirrored = settle_mirrored(model, points, tensions, SettleSettings(nthread=1), True)
    assert mirrored.simulated_steps < direct.simulated_steps  # the mirror images were not simulated again
    for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth", "timestep"):
        assert np.array_equal(getattr(direct, name), getattr(mirrored, name)), name
    assert (direct.contact_count > 0).sum() >= 10  # enough points that press on the object
    # the exact-statics engine is mirror exact too (the whole hand mirrors its finger points whatever the model)
    from handeval.field.statics_engine import settle_statics

    statics = settle_statics(design, 0.03, points, tensions[:, 0], nthread=1)
    mirrored = settle_mirrored(model, points, tensions, SettleSettings(nthread=1), True,
                               lambda p: settle_statics(design, 0.03, p, tensions[:, 0], nthread=1))
    for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth", "timestep"):
        assert np.array_equal(getattr(statics, name), getattr(mirrored, name)), name
    assert (statics.contact_count > 0).sum() >= 10


def test_a_contactless_cap_is_kept_on_the_hand_model(paper_design):
    """Three free fingers jammed at the palm centre (5 N, no object near): a limit cycle that never settles.

    By default the capped level is rerun at the smaller step; with
    ``rerun_contactless_caps=False`` it is kept (the step unchanged), and
    ``contactless_cap_calls`` ends it after that many calls without the object.
    """
    from handeval.field import FIELD_ENGINE, build_field_model, settle_levels
    from handeval.field.settle_result import STEP_CAPPED

    design = with_layout(paper_design, math.radians(120), 0.07)
    model = build_field_model(design, object_radius=0.04, engine=FIELD_ENGINE)
    far = np.array([[0.5, 0.0, 0.5]])
    tensions = np.full((1, model.nu), 5.0)
    plain = SettleSettings(nthread=1, share_free_closing=False)
    rerun = settle_levels(model, far, tensions, plain)
    assert rerun.status[0, 0] == STEP_CAPPED and rerun.timestep[0] < model.opt.timestep  # rerun, capped again
    kept = settle_levels(model, far, tensions, plain.replace(rerun_contactless_caps=False, contactless_cap_calls=20))
    assert kept.status[0, 0] == STEP_CAPPED and kept.timestep[0] == model.opt.timestep
    assert kept.steps[0, 0] == 20 * plain.steps_per_call and kept.simulated_steps == kept.steps[0, 0]
    assert np.isfinite(kept.qpos).all() and (kept.force == 0).all()


def test_a_symmetric_hand_simulates_one_point_of_each_mirror_pair_whole(paper_design):
    """The paper layout is its own mirror image (fingers 1 and 2 swapped); an asymmetric one is not.

    Points simulated whole whose mirror images are simulated whole from the same
    start take their levels mirrored (forces y-negated, moments x and z negated,
    poses permuted, statuses and steps unchanged), from rest and continued from
    the level before the fingers meet; every other value is bit-identical to
    simulating every point (``mirror_whole=False``), and serial to parallel.
    """
    from handeval.design import FingerPlacement
    from handeval.field import FIELD_ENGINE, build_field_model, tension_levels
    from handeval.field.hand import settle_hand
    from handeval.field.hand_mirror import hand_mirror_permutation, mirror_qpos_index

    design = with_layout(paper_design, math.radians(120), 0.07)
    radius = 0.04
    hand_model = build_field_model(design, object_radius=radius, engine=FIELD_ENGINE)
    finger_model = build_field_model(design, object_radius=radius, finger=0, engine=FIELD_ENGINE)
    assert hand_mirror_permutation(hand_model) == (0, 2, 1)
    skewed = design.replace(fingers=(FingerPlacement(0.0, 0.07), FingerPlacement(2.0, 0.07), FingerPlacement(-2.1, 0.07)))
    assert hand_mirror_permutation(build_field_model(skewed, object_radius=radius, engine=FIELD_ENGINE)) is None
    # bench grid points whose fingers meet: at the first level (from rest) and later (continued), and one decomposed
    half = np.array([[0.024, 0.012, 0.057], [-0.048, 0.012, 0.093], [0.012, 0.036, 0.141], [0.0, 0.012, 0.153], [0.06, 0.03, 0.1]])
    points = np.vstack([half, half * [1, -1, 1]])
    tensions = tension_levels(design, 8)
    settings = SettleSettings(nthread=1)
    runs = [
        settle_hand(design, hand_model, finger_model, points, tensions, settings.replace(nthread=t), FIELD_ENGINE, finger_engine="statics", mirror_whole=m)
        for m, t in ((True, 1), (False, 1), (True, 2))
    ]
    mirrored, direct, parallel = runs
    for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth", "timestep"):
        assert np.array_equal(getattr(mirrored.result, name), getattr(parallel.result, name)), name  # serial = parallel
    targets = np.flatnonzero(mirrored.mirrored)
    sources = targets - len(half)
    assert len(targets) >= 3 and (points[targets, 1] < 0).all()
    assert (mirrored.coupled_level[targets] >= 1).any() and (mirrored.coupled_level[targets] == 0).any()
    assert not direct.mirrored.any() and mirrored.hand_steps < direct.hand_steps
    a, b = mirrored.result, direct.result
    others = np.setdiff1d(np.arange(len(points)), targets)
    for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth", "timestep"):
        assert np.array_equal(getattr(a, name)[others], getattr(b, name)[others]), name
    index = mirror_qpos_index(hand_model, (0, 2, 1))
    levels = np.arange(len(tensions))[None, :] >= np.where(mirrored.warm_started[targets], mirrored.coupled_level[targets], 0)[:, None]
    assert np.array_equal(a.force[targets][levels], (a.force[sources] * [1, -1, 1])[levels])
    assert np.array_equal(a.moment[targets][levels], (a.moment[sources] * [-1, 1, -1])[levels])
    assert np.array_equal(a.qpos[targets][levels], a.qpos[sources][..., index][levels])
    for name in ("contact_count", "status", "steps", "max_depth"):
        assert np.array_equal(getattr(a, name)[targets][levels], getattr(a, name)[sources][levels]), name
    assert np.array_equal(a.qpos[targets][~levels], b.qpos[targets][~levels])  # the decomposed levels before they meet
    assert (np.linalg.norm(a.force[targets], axis=-1) > 0).sum() >= 4  # levels that press on the object


def test_a_level_that_repeats_its_state_skips_to_its_last_call(paper_design):
    """Points of the paper layout whose fingers meet and, at the second level, fall into a limit cycle.

    With ``cycle_calls`` (the hand's settings) the repeating level skips to the
    call that ends it: the same statuses and contacts, forces and poses within
    the cycle tolerance carried on, in far fewer steps.
    """
    from handeval.field import FIELD_ENGINE, build_field_model, settle_levels, tension_levels
    from handeval.field.hand import HAND_SETTINGS
    from handeval.field.settle_result import STEP_CAPPED
    from tests.tolerances import FIELD_CYCLE_FORCE_RTOL, FIELD_CYCLE_QPOS_ATOL_RAD

    design = with_layout(paper_design, math.radians(120), 0.07)
    model = build_field_model(design, object_radius=0.04, engine=FIELD_ENGINE)
    points = np.array([[-0.036, 0.012, 0.081], [-0.012, 0.012, 0.045]])  # bench grid points
    tensions = np.repeat(tension_levels(design, 8)[:, None], model.nu, axis=1)
    settings = SettleSettings(nthread=1).replace(**HAND_SETTINGS)
    assert settings.cycle_calls
    skipped = settle_levels(model, points, tensions, settings)
    every = settle_levels(model, points, tensions, settings.replace(cycle_calls=None))
    assert skipped.simulated_steps < 0.7 * every.simulated_steps
    assert skipped.steps.sum() == skipped.simulated_steps - (every.simulated_steps - every.steps.sum())  # simulated steps only
    assert (every.status[:, 1] == STEP_CAPPED).all() and (every.contact_count[:, 1] > 0).all()  # the cycles press on the object
    for name in ("status", "contact_count"):
        assert np.array_equal(getattr(skipped, name), getattr(every, name)), name
    scale = float(np.linalg.norm(every.force, axis=-1).max())
    np.testing.assert_allclose(skipped.force, every.force, rtol=0, atol=FIELD_CYCLE_FORCE_RTOL * scale)
    np.testing.assert_allclose(skipped.qpos, every.qpos, rtol=0, atol=FIELD_CYCLE_QPOS_ATOL_RAD)


def test_the_segment_table_computes_each_pose_once_and_as_computed_alone(paper_design):
    """hand._SegmentTable: a pose looked up again (the check after the jammed groups' closings) takes its first entry.

    Its segments are those :meth:`_FingerGeometry.segments` computes for the
    poses of the first lookup (the same call), a later lookup computes only the
    poses it has not seen, and each row gets its own pose's entry.
    """
    from handeval.field import FIELD_ENGINE, build_field_model
    from handeval.field.hand import _FingerGeometry, _SegmentTable

    design = with_layout(paper_design, math.radians(120), 0.07)
    model = build_field_model(design, object_radius=0.04, finger=0, engine=FIELD_ENGINE)
    geometry = _FingerGeometry(model, design, nthread=2)
    rng = np.random.default_rng(3)
    poses = rng.uniform(0.0, 1.2, (40, model.nq))
    first = np.concatenate([poses[:30], poses[:10]])  # repeated rows
    table = _SegmentTable(geometry, 1)
    start, direction, entry = table.lookup(first)
    alone = geometry.segments(np.unique(first, axis=0), 1)
    assert len(start) == 30
    order = np.lexsort(first[:30].T[::-1])
    np.testing.assert_array_equal(start[entry[:30]][order], alone[0])  # bit for bit
    np.testing.assert_array_equal(direction[entry[:30]][order], alone[1])
    np.testing.assert_array_equal(entry[30:], entry[:10])
    computed = []
    segments = geometry.segments
    geometry.segments = lambda p, f: computed.append(len(p)) or segments(p, f)
    start, direction, again = table.lookup(poses[20:])  # 10 seen, 10 new
    assert computed == [10] and len(start) == 40
    np.testing.assert_array_equal(again[:10], entry[20:30])
    sorted_new = np.lexsort(poses[30:].T[::-1])  # the order the table computed them in (its call of segments)
    np.testing.assert_array_equal(start[again[10:]][sorted_new], segments(poses[30:][sorted_new], 1)[0])
