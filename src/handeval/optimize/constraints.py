"""Feasibility of a design before any field is computed: finger length, actuator force, finger contact.

A violating design is infeasible: it is never simulated, scored or chosen as
the best (its trial is recorded as failed, with the reason).

*No finger-finger contact while closing* is checked on the hand's free
closing path: with no object and the independent transmission, every joint
of every finger settles where its spring balances the tendon,
``q_j(T) = clip(springref_j + r_j T / k_j, lower_j, upper_j)``, for tendon
tensions ``T`` from 0 to the actuator force (gravity and the palm, which can
only stop a finger earlier, are left out). All fingers take that pose
together; at :data:`CLOSING_POSES` poses along the path MuJoCo's collision
detection looks for geoms of two different fingers that touch (distance
<= 0). Superposition assumes exactly that this never happens; but closed
fingers of the paper's length meet at the palm centre in most layouts, so the
default constraint is the weaker "no contact at rest" (``poses = 1``), and the
confirmation's whole-hand field covers what superposition misses.
"""

from __future__ import annotations

import numpy as np

from handeval.design.types import HandDesign
from handeval.optimize.problem import Constraints

# Poses along the free closing path at which finger-finger contact is looked for (rest and fully closed included).
CLOSING_POSES = 24


def closing_path(design: HandDesign, poses: int = CLOSING_POSES) -> np.ndarray:
    """Joint angles of one finger along its free closing path, (poses, n_joints) rad."""
    finger = design.finger
    tensions = np.linspace(0.0, design.actuator.force, poses) if poses > 1 else np.zeros(1)
    springref = np.array([j.springref for j in finger.joints])
    stiffness = np.array([j.stiffness for j in finger.joints])
    radii = finger.pulley_radii
    q = springref[None, :] + tensions[:, None] * radii[None, :] / stiffness[None, :]
    return np.clip(q, finger.lower_limits, finger.upper_limits)


def closing_contact(design: HandDesign, poses: int = CLOSING_POSES) -> str:
    """The first pair of geoms of different fingers that touch along the closing path ("" if none)."""
    import mujoco

    from handeval.model import build_model

    model = build_model(design, allow_finger_contact=True)
    data = mujoco.MjData(model)
    n_fingers = design.n_fingers
    for q in closing_path(design, poses):
        data.qpos[:] = np.tile(q, n_fingers)
        mujoco.mj_forward(model, data)
        for contact in data.contact[: data.ncon]:
            a, b = model.geom(contact.geom[0]).name, model.geom(contact.geom[1]).name
            if contact.dist <= 0.0 and "palm" not in (a, b) and a.split("_")[0] != b.split("_")[0]:
                return f"{a} touches {b}"
    return ""


def design_violations(design: HandDesign, constraints: Constraints) -> list[str]:
    """Reasons ``design`` violates the layout-independent constraints (empty when feasible)."""
    reasons = []
    if constraints.total_length_max is not None and design.finger.length > constraints.total_length_max + 1e-12:
        reasons.append(f"finger length {design.finger.length * 1e3:.4g} mm > {constraints.total_length_max * 1e3:.4g} mm")
    if constraints.actuator_force_max is not None and design.actuator.force > constraints.actuator_force_max + 1e-12:
        reasons.append(f"actuator force {design.actuator.force:.4g} N > {constraints.actuator_force_max:.4g} N")
    return reasons


def layout_violations(design: HandDesign, constraints: Constraints) -> list[str]:
    """Reasons ``design`` (with its layout) violates the layout-dependent constraints."""
    if constraints.finger_contact == "allowed":
        return []
    if constraints.finger_contact == "rest":
        touching = closing_contact(design, poses=1)
        return [f"finger contact at rest ({touching})"] if touching else []
    touching = closing_contact(design)
    return [f"finger contact while closing ({touching})"] if touching else []


def violations(design: HandDesign, constraints: Constraints) -> list[str]:
    """Every reason ``design`` is infeasible (empty when feasible)."""
    return design_violations(design, constraints) or layout_violations(design, constraints)
