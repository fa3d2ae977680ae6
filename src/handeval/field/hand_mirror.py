"""The mirror symmetry of a whole-hand model (y -> -y, fingers permuted), and the hand results it maps.

A hand whose layout is symmetric about its x-z plane (the paper's theta
layout: finger 0 on the x axis, fingers 1 and 2 mirror images of each other)
is its own mirror image once the fingers are renumbered. Its equilibrium at
the object position (x, -y, z) is then the mirror image of its equilibrium at
(x, y, z): the same joint angles with the fingers permuted, the force's y and
the moment's x and z negated (a pseudovector). MuJoCo's arithmetic on the hand
is not mirror exact (the mirrored fingers' contacts are solved in another
order), so where fingers meet and the answer is not unique (a jam, fingertips
that slide over one another one way or the other) the two simulations may pick
different answers; the mirrored one is as much an equilibrium of the hand's
dynamics as the direct one (bench/hand_field.py compares the two on the bench
grid).
"""

from __future__ import annotations

import re

import mujoco
import numpy as np

from handeval.field.settle_result import SettleResult

_M = np.array([1.0, -1.0, 1.0])  # the mirror y -> -y
# Positions (m), quaternion and axis components that differ by less than this count as equal: a layout's
# mirror images differ by rounding (a finger at angle pi sits at y = 1.5e-17 m), far below what a
# simulation that is not mirror exact anyway resolves.
_GEOMETRY_TOL = 1e-12
_FINGER = re.compile(r"^f(\d+)_(.+)$")

# per-element parameters that a mirror image keeps unchanged
_SAME = {
    mujoco.mjtObj.mjOBJ_BODY: ("body_mass", "body_inertia", "body_mocapid"),
    mujoco.mjtObj.mjOBJ_GEOM: (
        "geom_type", "geom_size", "geom_contype", "geom_conaffinity", "geom_condim", "geom_priority", "geom_friction",
        "geom_margin", "geom_gap", "geom_solref", "geom_solimp", "geom_solmix",
    ),
    mujoco.mjtObj.mjOBJ_SITE: ("site_type", "site_size"),
    mujoco.mjtObj.mjOBJ_JOINT: ("jnt_type", "jnt_range", "jnt_limited", "jnt_stiffness", "jnt_solref", "jnt_solimp"),
    mujoco.mjtObj.mjOBJ_TENDON: ("tendon_stiffness", "tendon_damping", "tendon_lengthspring", "tendon_range", "tendon_limited"),
    mujoco.mjtObj.mjOBJ_ACTUATOR: ("actuator_gear", "actuator_ctrlrange", "actuator_gainprm", "actuator_biasprm", "actuator_dyntype"),
}
_COUNT = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody", mujoco.mjtObj.mjOBJ_GEOM: "ngeom", mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_JOINT: "njnt", mujoco.mjtObj.mjOBJ_TENDON: "ntendon", mujoco.mjtObj.mjOBJ_ACTUATOR: "nu",
}


def _names(model: mujoco.MjModel, kind: mujoco.mjtObj) -> list[str]:
    return [mujoco.mj_id2name(model, kind, i) or "" for i in range(getattr(model, _COUNT[kind]))]


def _image_ids(model: mujoco.MjModel, kind: mujoco.mjtObj, perm: tuple[int, ...]) -> np.ndarray | None:
    """(k,) the id of each element's mirror image (finger i's ``f{i}_x`` -> ``f{perm[i]}_x``; others themselves), None if one is missing."""
    names = _names(model, kind)
    index = {name: i for i, name in enumerate(names)}
    out = np.arange(len(names))
    for i, name in enumerate(names):
        match = _FINGER.match(name)
        if match and int(match.group(1)) < len(perm):
            image = index.get(f"f{perm[int(match.group(1))]}_{match.group(2)}")
            if image is None:
                return None
            out[i] = image
    return out


def _mirrored_quat(quat: np.ndarray) -> np.ndarray:
    """(k, 4) the frames M R M of frames R (quaternions w, x, y, z), M the mirror y -> -y."""
    return quat * np.array([1.0, -1.0, 1.0, -1.0])


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return bool((np.abs(a - b) <= _GEOMETRY_TOL).all())


def _same_rotation(a: np.ndarray, b: np.ndarray) -> bool:
    """Rows of unit quaternions (k, 4) that are the same rotations (q and -q)."""
    return bool(np.all((np.abs(a - b) <= _GEOMETRY_TOL).all(axis=1) | (np.abs(a + b) <= _GEOMETRY_TOL).all(axis=1)))


def hand_mirror_permutation(model: mujoco.MjModel) -> tuple[int, ...] | None:
    """The finger renumbering under which ``model`` is its own mirror image in its x-z plane; None if there is none.

    ``perm[i]`` is the finger that finger i's mirror image is (fingers named
    ``f{i}_*``). Checked on the compiled model: every body, geom, site and joint
    of finger i lies where the mirror image of finger ``perm[i]``'s does (positions
    y-negated, frames M R M, hinge axes -M a, slide axes M a) with the same
    parameters, every other one is its own mirror image, the tendons, actuators,
    contact pairs and keyframes map onto each other, and gravity lies in the plane
    (positions and directions within :data:`_GEOMETRY_TOL`, every parameter exactly).
    """
    n = 0
    while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"f{n}_base") >= 0:
        n += 1
    if n == 0 or abs(model.opt.gravity[1]) > _GEOMETRY_TOL:
        return None
    base = [model.body(f"f{i}_base").id for i in range(n)]
    perm = []
    for i in range(n):
        matches = [k for k in range(n) if _close(model.body_pos[base[k]], model.body_pos[base[i]] * _M)]
        if len(matches) != 1:
            return None
        perm.append(matches[0])
    if sorted(perm) != list(range(n)) or any(perm[perm[i]] != i for i in range(n)):
        return None
    perm_t = tuple(perm)
    ids = {}
    for kind in _COUNT:
        image = _image_ids(model, kind, perm_t)
        if image is None:
            return None
        ids[kind] = image
        for name in _SAME[kind]:
            value = getattr(model, name)
            if not np.array_equal(value, value[image]):
                return None
    body, geom, site, joint = (ids[k] for k in (mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_JOINT))
    mocap = model.body_mocapid >= 0  # a mocap body (the object) is placed per simulation
    if not (mocap == mocap[body]).all():
        return None
    for pos, quat, image, keep in (
        (model.body_pos, model.body_quat, body, ~mocap),
        (model.geom_pos, model.geom_quat, geom, np.ones(model.ngeom, dtype=bool)),
        (model.site_pos, model.site_quat, site, np.ones(model.nsite, dtype=bool)),
    ):
        if not _close(pos[image][keep], (pos * _M)[keep]) or not _same_rotation(quat[image][keep], _mirrored_quat(quat)[keep]):
            return None
    if not _close(model.body_ipos[body], model.body_ipos * _M) or not _same_rotation(model.body_iquat[body], _mirrored_quat(model.body_iquat)):
        return None
    for parent, child in ((model.body_parentid, body), (model.geom_bodyid, geom), (model.site_bodyid, site), (model.jnt_bodyid, joint)):
        if not (body[parent] == parent[child]).all():
            return None
    hinge = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    slide = model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE
    if not (hinge | slide).all() or not _close(model.jnt_pos[joint], model.jnt_pos * _M):
        return None
    axis = np.where(hinge[:, None], -model.jnt_axis * _M, model.jnt_axis * _M)
    if not _close(model.jnt_axis[joint], axis):
        return None
    if not _maps_dof_params(model, joint):
        return None
    if not _maps_tendons(model, ids) or not _maps_pairs(model, geom):
        return None
    actuator = ids[mujoco.mjtObj.mjOBJ_ACTUATOR]
    tendon = ids[mujoco.mjtObj.mjOBJ_TENDON]
    if not (model.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON).all() or not (model.actuator_trnid[actuator, 0] == tendon[model.actuator_trnid[:, 0]]).all():
        return None
    qpos_image = mirror_qpos_index(model, perm_t)
    if model.nkey and not (model.key_qpos[:, qpos_image] == model.key_qpos).all():
        return None
    return perm_t


def _maps_dof_params(model: mujoco.MjModel, joint: np.ndarray) -> bool:
    dof = model.jnt_dofadr
    same = [model.dof_damping, model.dof_armature, model.dof_frictionloss]
    if not all(np.array_equal(v[dof[joint]], v[dof]) for v in same):
        return False
    return bool(np.array_equal(model.qpos_spring[model.jnt_qposadr[joint]], model.qpos_spring[model.jnt_qposadr]))


def _maps_tendons(model: mujoco.MjModel, ids: dict) -> bool:
    tendon = ids[mujoco.mjtObj.mjOBJ_TENDON]
    site, geom, joint = ids[mujoco.mjtObj.mjOBJ_SITE], ids[mujoco.mjtObj.mjOBJ_GEOM], ids[mujoco.mjtObj.mjOBJ_JOINT]
    wrap = mujoco.mjtWrap
    by_type = {int(wrap.mjWRAP_SITE): site, int(wrap.mjWRAP_SPHERE): geom, int(wrap.mjWRAP_CYLINDER): geom, int(wrap.mjWRAP_JOINT): joint}
    for t in range(model.ntendon):
        a, b = model.tendon_adr[t], model.tendon_adr[tendon[t]]
        num = model.tendon_num[t]
        if model.tendon_num[tendon[t]] != num:
            return False
        for w in range(num):
            kind, obj = int(model.wrap_type[a + w]), model.wrap_objid[a + w]
            if model.wrap_type[b + w] != kind or model.wrap_prm[b + w] != model.wrap_prm[a + w]:
                return False
            if kind == int(wrap.mjWRAP_PULLEY):
                continue
            if kind not in by_type or by_type[kind][obj] != model.wrap_objid[b + w]:
                return False
    return True


def _maps_pairs(model: mujoco.MjModel, geom: np.ndarray) -> bool:
    """The explicit contact pairs map onto pairs with the same parameters."""
    params = [model.pair_margin, model.pair_gap, model.pair_friction, model.pair_solref, model.pair_solimp, model.pair_dim]
    key = {(int(a), int(b)): p for p, (a, b) in enumerate(zip(model.pair_geom1, model.pair_geom2))}
    for p, (a, b) in enumerate(zip(model.pair_geom1, model.pair_geom2)):
        image = key.get((int(geom[a]), int(geom[b])))
        if image is None:
            image = key.get((int(geom[b]), int(geom[a])))
        if image is None or not all(np.array_equal(v[image], v[p]) for v in params):
            return False
    return True


def mirror_qpos_index(model: mujoco.MjModel, perm: tuple[int, ...]) -> np.ndarray:
    """(nq,) int: ``q_mirrored = q[index]`` is the mirror image of the hand pose ``q`` (finger joints permuted, angles kept)."""
    image = _image_ids(model, mujoco.mjtObj.mjOBJ_JOINT, perm)
    assert image is not None
    index = np.arange(model.nq)
    for j in range(model.njnt):
        index[model.jnt_qposadr[image[j]]] = model.jnt_qposadr[j]
    return index


def mirror_wrench(force: np.ndarray, moment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mirror image (y -> -y) of forces and moments (..., 3): the force's y negated, the moment's x and z (a
    pseudovector). Exact: only signs change."""
    return force * _M, moment * -_M


def mirror_rows(result: SettleResult, rows: np.ndarray, into: SettleResult, targets: np.ndarray, qpos_index: np.ndarray, levels: np.ndarray) -> None:
    """Write the mirror images of ``result``'s ``rows`` into ``into``'s ``targets``, at the levels ``levels`` (k, n_levels) bool.

    Forces y-negated, moments x and z negated, poses permuted (``mirror_qpos_index``);
    statuses, contacts, steps, depths and time steps unchanged.
    """
    force, moment = mirror_wrench(result.force[rows], result.moment[rows])
    values = {"force": force, "moment": moment, "qpos": result.qpos[rows][..., qpos_index]}
    for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth"):
        value = values[name] if name in values else getattr(result, name)[rows]
        target = getattr(into, name)
        mask = levels.reshape(levels.shape + (1,) * (value.ndim - 2))
        target[targets] = np.where(mask, value, target[targets])
    into.timestep[targets] = result.timestep[rows]
