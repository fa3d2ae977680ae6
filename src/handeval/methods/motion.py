"""Settling, creep, limit-cycle and tunnelling checks on sampled trajectories.

../shared/notes/mujoco.md ("Friction") records how soft friction misbehaves in
MuJoCo: it creeps (slow monotone drift that never stops), falls into limit
cycles (oscillation that never decays), and with large steps the object can
tunnel through a finger. These checks look at a window of samples at the end
of a run and classify what they see; callers flag it, never hide it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Motion bit flags, shared by methods 1 and 2 (``flags`` arrays).
FLAG_CREEP = 1
FLAG_LIMIT_CYCLE = 2
FLAG_TUNNELLED = 4
FLAG_INFEASIBLE = 8
FLAG_WARNING = 16
FLAG_NO_FINGER_CONTACT = 32
FLAG_STEP_CAPPED = 64
FLAG_NAMES: dict[int, str] = {
    FLAG_CREEP: "creep",
    FLAG_LIMIT_CYCLE: "limit-cycle",
    FLAG_TUNNELLED: "tunnelled",
    FLAG_INFEASIBLE: "infeasible-start",
    FLAG_WARNING: "simulation-warning",
    FLAG_NO_FINGER_CONTACT: "no-finger-contact",
    FLAG_STEP_CAPPED: "step-capped",
}


def flag_names(flags: int) -> list[str]:
    """The names of the bits set in ``flags``."""
    return [name for bit, name in FLAG_NAMES.items() if flags & bit]


@dataclass(frozen=True)
class SettleCriteria:
    """When a free object and the fingers count as at rest.

    Attributes
    ----------
    window : float
        Length of the window the criteria are evaluated over, s.
    object_speed : float
        Largest mean object speed (path length / window) that counts as at rest, m/s.
    joint_speed : float
        Largest mean finger-joint speed that counts as at rest, rad/s.
    cycle_ratio : float
        An unsettled window whose net displacement is below ``cycle_ratio``
        times its path length is a limit cycle (it goes back and forth);
        otherwise it is creep (it drifts one way).
    tunnel_fraction : float
        A penetration deeper than this fraction of the thinner of the object
        radius and the phalanx half-depth counts as tunnelling (stiff contacts
        penetrate by micrometres; tunnelling by millimetres).
    """

    window: float = 0.2
    object_speed: float = 1e-3
    joint_speed: float = 1e-2
    cycle_ratio: float = 0.5
    tunnel_fraction: float = 0.5


@dataclass
class WindowMotion:
    """Motion of each simulation over a window of samples.

    Attributes
    ----------
    settled : (n,) bool
    creep : (n,) bool
        Not settled, and drifting one way.
    limit_cycle : (n,) bool
        Not settled, and going back and forth.
    object_speed : (n,) float
        Mean object speed over the window, m/s.
    joint_speed : (n,) float
        Largest mean joint speed over the window, rad/s.
    """

    settled: np.ndarray
    creep: np.ndarray
    limit_cycle: np.ndarray
    object_speed: np.ndarray
    joint_speed: np.ndarray


def _path_and_net(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Path length and net displacement over axis 1 of (n, k, d) samples (norm over d)."""
    steps = np.linalg.norm(np.diff(samples, axis=1), axis=-1)
    net = np.linalg.norm(samples[:, -1] - samples[:, 0], axis=-1)
    return steps.sum(axis=1), net


def window_motion(
    object_positions: np.ndarray, joint_positions: np.ndarray, duration: float, criteria: SettleCriteria
) -> WindowMotion:
    """Classify the motion over a window.

    Parameters
    ----------
    object_positions : (n, k, 3) float
        Object centre at k >= 2 evenly spaced samples, m.
    joint_positions : (n, k, n_joints) float
        Finger joint angles at the same samples, rad.
    duration : float
        Time between the first and last sample, s.
    criteria : SettleCriteria
    """
    obj_path, obj_net = _path_and_net(object_positions)
    joint_steps = np.abs(np.diff(joint_positions, axis=1))
    joint_path = joint_steps.sum(axis=1)  # (n, n_joints)
    joint_net = np.abs(joint_positions[:, -1] - joint_positions[:, 0])
    obj_speed = obj_path / duration
    joint_speed = joint_path.max(axis=1) / duration if joint_path.size else np.zeros(len(obj_path))
    obj_moving = obj_speed > criteria.object_speed
    joints_moving = joint_path / duration > criteria.joint_speed
    settled = ~obj_moving & ~joints_moving.any(axis=1)
    obj_cycle = obj_moving & (obj_net < criteria.cycle_ratio * obj_path)
    joint_cycle = (joints_moving & (joint_net < criteria.cycle_ratio * joint_path)).any(axis=1)
    limit_cycle = ~settled & (obj_cycle | joint_cycle)
    creep = ~settled & ~limit_cycle
    return WindowMotion(settled, creep, limit_cycle, obj_speed, joint_speed)


def tunnel_depth(object_radius: float, phalanx_half_depth: float, criteria: SettleCriteria) -> float:
    """The penetration depth that counts as tunnelling, m."""
    return criteria.tunnel_fraction * min(object_radius, phalanx_half_depth)
