"""Frozen, validated hand-design objects. All values are SI and radians.

Frames
------
*Hand frame*: z is the palm axis (pointing out of the palm, towards the
object), the palm's top surface is the plane z = 0 and the palm centre is the
origin.

*Finger frame*: the origin is the finger's base joint, z is parallel to the
palm axis, x points towards the palm centre (the closing direction), and
every joint axis is +y, so a positive joint angle curls the finger towards
+x. The straight finger (all joint angles zero) points along z, tilted by
:attr:`Palm.base_tilt` away from the palm axis, towards -x: along
``(-sin tau, 0, cos tau)``; the phalanx ``j`` has the absolute angle
``-tau + q_0 + ... + q_j`` from z towards +x. The palm's top surface is the
plane ``z = -base_height`` of every finger frame, whatever the tilt.
A finger placed at angle ``phi`` about
the palm axis with spacing ``s`` has its base at ``(s cos phi, s sin phi, h)``
in the hand frame, where ``h`` is :attr:`Palm.base_height`; see
:func:`handeval.design.layout.finger_transform`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from handeval.design.errors import DesignError

Shape = Literal["cylinder", "capsule", "box"]
SHAPES: tuple[str, ...] = ("cylinder", "capsule", "box")
Transmission = Literal["independent", "coupled"]
TRANSMISSIONS: tuple[str, ...] = ("independent", "coupled")

# The largest tilt of the finger bases away from the palm axis, rad (30 deg).
MAX_BASE_TILT = math.radians(30.0)

# A finger may touch the palm's top surface at rest (a cylinder standing on it),
# but not reach below it by more than this round-off allowance, m.
PALM_CLEARANCE_TOLERANCE = 1e-9


def _shown(value: Any, unit: str) -> Any:
    """``value`` as it appears in an error message: SI numbers with their unit."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return f"{value:g} {unit}".strip()
    return value


def _positive(field_name: str, value: Any, unit: str = "") -> None:
    """Raise :class:`DesignError` unless ``value`` is a positive, finite number (SI ``unit``)."""
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0):
        raise DesignError(field_name, _shown(value, unit), f"a positive, finite value{' in ' + unit if unit else ''}")


def _non_negative(field_name: str, value: Any, unit: str = "") -> None:
    """Raise :class:`DesignError` unless ``value`` is a non-negative, finite number (SI ``unit``)."""
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= 0):
        raise DesignError(
            field_name, _shown(value, unit), f"a non-negative, finite value{' in ' + unit if unit else ''}"
        )


def _finite(field_name: str, value: Any, unit: str = "") -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)):
        raise DesignError(field_name, value, f"a finite number{' in ' + unit if unit else ''}")


def _deg(value: float) -> str:
    return f"{math.degrees(value):.10g} deg"


@dataclass(frozen=True)
class Phalanx:
    """One rigid link of a finger.

    Attributes
    ----------
    length : float
        Distance from this phalanx's joint to the next joint (or the tip), m.
    shape : {"cylinder", "capsule", "box"}
        Collision shape. A capsule adds hemispherical caps beyond both ends.
    diameter : float or None
        Cylinder or capsule diameter, m.
    width : float or None
        Box size along the joint axis (finger-frame y), m.
    depth : float or None
        Box size along the closing direction (finger-frame x), m.
    """

    length: float
    shape: Shape = "cylinder"
    diameter: float | None = None
    width: float | None = None
    depth: float | None = None

    def __post_init__(self) -> None:
        # Keep only the sizes the shape uses, so equal shapes compare equal.
        if self.shape in ("cylinder", "capsule"):
            object.__setattr__(self, "width", None)
            object.__setattr__(self, "depth", None)
        elif self.shape == "box":
            object.__setattr__(self, "diameter", None)

    def validate(self, where: str = "finger", index: int = 0) -> None:
        """Check this phalanx; errors name the design-file key, e.g. ``finger.link_lengths[0]``."""
        _positive(f"{where}.link_lengths[{index}]", self.length, "m")
        if self.shape not in SHAPES:
            raise DesignError(f"{where}.shape[{index}]", self.shape, f"one of {', '.join(SHAPES)}")
        if self.shape in ("cylinder", "capsule"):
            if self.diameter is None:
                raise DesignError(f"{where}.diameter[{index}]", None, f"a diameter for a {self.shape}")
            _positive(f"{where}.diameter[{index}]", self.diameter, "m")
        else:
            for name in ("width", "depth"):
                value = getattr(self, name)
                if value is None:
                    raise DesignError(f"{where}.{name}[{index}]", None, "a box width and depth")
                _positive(f"{where}.{name}[{index}]", value, "m")

    def lowest_z(self, start: np.ndarray, direction_angle: float) -> float:
        """Lowest z of this phalanx's collision shape, m, in the finger frame.

        Parameters
        ----------
        start : (2,) float
            The (x, z) position of the phalanx's joint, m.
        direction_angle : float
            The phalanx's angle from the finger frame's z axis towards +x
            (the sum of the joint angles up to and including its own), rad.
        """
        end = start + self.length * np.array([math.sin(direction_angle), math.cos(direction_angle)])
        if self.shape == "capsule":
            return float(min(start[1], end[1]) - self.half_depth)
        # cylinder rim or box edge: the cross-section in the x-z plane is a rectangle
        return float(min(start[1], end[1]) - self.half_depth * abs(math.sin(direction_angle)))

    @property
    def half_depth(self) -> float:
        """Half the extent along the closing direction (x), m."""
        return 0.5 * (self.diameter if self.shape != "box" else self.depth)  # type: ignore[operator]

    @property
    def half_width(self) -> float:
        """Half the extent along the joint axis (y), m."""
        return 0.5 * (self.diameter if self.shape != "box" else self.width)  # type: ignore[operator]


@dataclass(frozen=True)
class Joint:
    """A compliant, tendon-driven hinge at the proximal end of a phalanx.

    The spring torque is ``-stiffness * (q - springref) `` with
    ``springref = rest - preload / stiffness``: at the rest angle the spring
    pushes the joint open (towards ``lower``) with the torque ``preload``.
    The tendon adds ``pulley_radius * T``.

    Attributes
    ----------
    pulley_radius : float
        Transmission ratio, m (joint torque per newton of tendon tension).
    stiffness : float
        Torsional spring stiffness, N*m/rad.
    preload : float
        Spring torque at the rest angle, opening, N*m.
    lower, upper : float
        Joint limits, rad.
    rest : float
        Rest angle, rad, where the spring (without preload) is relaxed and where
        simulations start.
    damping : float
        Viscous joint damping, N*m*s/rad.
    armature : float
        Rotor inertia added to the joint, kg*m^2.
    """

    pulley_radius: float
    stiffness: float
    lower: float
    upper: float
    preload: float = 0.0
    rest: float = 0.0
    damping: float = 0.02
    armature: float = 1e-5

    def validate(self, where: str = "finger", index: int = 0) -> None:
        """Check this joint; errors name the design-file key, e.g. ``finger.pulley_radii[1]``."""
        _positive(f"{where}.pulley_radii[{index}]", self.pulley_radius, "m")
        _positive(f"{where}.stiffness[{index}]", self.stiffness, "N*m/rad")
        for name, key, unit in (
            ("lower", "lower_limits", "rad"),
            ("upper", "upper_limits", "rad"),
            ("preload", "preload", "N*m"),
            ("rest", "rest_angles", "rad"),
        ):
            _finite(f"{where}.{key}[{index}]", getattr(self, name), unit)
        if not self.lower < self.upper:
            raise DesignError(
                f"{where}.lower_limits[{index}]",
                _deg(self.lower),
                f"a lower limit below the upper limit ({_deg(self.upper)})",
            )
        if not self.lower <= self.rest <= self.upper:
            raise DesignError(
                f"{where}.rest_angles[{index}]",
                _deg(self.rest),
                f"a rest angle within the limits [{_deg(self.lower)}, {_deg(self.upper)}]",
            )
        _non_negative(f"{where}.damping[{index}]", self.damping, "N*m*s/rad")
        _non_negative(f"{where}.armature[{index}]", self.armature, "kg*m^2")

    @property
    def springref(self) -> float:
        """The angle at which the spring torque is zero, rad."""
        return self.rest - self.preload / self.stiffness

    def spring_torque(self, q: float | np.ndarray) -> float | np.ndarray:
        """Spring torque at angle ``q`` (rad), N*m."""
        return -self.stiffness * (np.asarray(q) - self.springref)


@dataclass(frozen=True)
class FingerDesign:
    """A serial chain of phalanges, each with its joint, all driven by one tendon."""

    phalanges: tuple[Phalanx, ...]
    joints: tuple[Joint, ...]

    def validate(self, where: str = "finger") -> None:
        if len(self.phalanges) == 0:
            raise DesignError(f"{where}.link_lengths", [], "at least one phalanx")
        if len(self.joints) != len(self.phalanges):
            raise DesignError(
                f"{where}.pulley_radii",
                f"{len(self.joints)} joints",
                f"one joint (pulley radius) per phalanx ({len(self.phalanges)}, from link_lengths)",
            )
        for i, phalanx in enumerate(self.phalanges):
            phalanx.validate(where, i)
        for i, joint in enumerate(self.joints):
            joint.validate(where, i)

    def lowest_z(self, q: np.ndarray | None = None, base_tilt: float = 0.0) -> float:
        """Lowest point of the finger's collision shapes at joint angles ``q``, m.

        In the finger frame (base joint at the origin). ``q`` is (n_joints,)
        rad and defaults to the rest pose; ``base_tilt`` (rad) is the base's
        tilt away from the palm axis (:attr:`Palm.base_tilt`). The palm's top
        surface is at ``z = -palm.base_height``, so the finger clears the palm
        when ``lowest_z(q, palm.base_tilt) >= -base_height``.
        """
        q = self.rest_pose if q is None else np.asarray(q, dtype=float)
        start = np.zeros(2)
        angle = -float(base_tilt)
        lowest = math.inf
        for phalanx, q_j in zip(self.phalanges, q):
            angle += float(q_j)
            lowest = min(lowest, phalanx.lowest_z(start, angle))
            start = start + phalanx.length * np.array([math.sin(angle), math.cos(angle)])
        return lowest

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def length(self) -> float:
        """Total length of the straight finger, m."""
        return float(sum(p.length for p in self.phalanges))

    @property
    def pulley_radii(self) -> np.ndarray:
        """(n_joints,) pulley radii, m."""
        return np.array([j.pulley_radius for j in self.joints])

    @property
    def lower_limits(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper_limits(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    @property
    def rest_pose(self) -> np.ndarray:
        return np.array([j.rest for j in self.joints])


@dataclass(frozen=True)
class FingerPlacement:
    """Where a finger's base joint sits on the palm.

    Attributes
    ----------
    angle : float
        Angle of the base about the palm axis, rad.
    spacing : float
        Distance of the base joint from the palm centre, m (may be zero).
    """

    angle: float
    spacing: float

    def validate(self, where: str) -> None:
        _finite(f"{where}.angle", self.angle, "rad")
        _non_negative(f"{where}.spacing", self.spacing, "m")


@dataclass(frozen=True)
class Palm:
    """A disc-shaped palm plate whose top surface is the hand frame's z = 0.

    Attributes
    ----------
    radius : float
        Plate radius, m.
    thickness : float
        Plate thickness, m.
    base_height : float
        Height of every base joint axis above the palm's top surface, m.
    base_tilt : float
        Tilt of every finger's base away from the palm axis, rad, from 0 to
        :data:`MAX_BASE_TILT` (30 deg): at rest the fingers lean outward by
        this angle (a "splayed" rest pose). The joint angles and limits are
        measured from the tilted base, so a base joint at its upper limit
        ``u`` turns the first phalanx ``u - base_tilt`` from the palm axis.
    """

    radius: float = 0.12
    thickness: float = 0.01
    base_height: float = 0.01
    base_tilt: float = 0.0

    def validate(self, where: str = "palm") -> None:
        _positive(f"{where}.radius", self.radius, "m")
        _positive(f"{where}.thickness", self.thickness, "m")
        _non_negative(f"{where}.base_height", self.base_height, "m")
        tilt = self.base_tilt
        if not (isinstance(tilt, (int, float)) and not isinstance(tilt, bool) and math.isfinite(tilt)
                and 0.0 <= tilt <= MAX_BASE_TILT * (1 + 1e-12)):
            raise DesignError(
                f"{where}.base_tilt",
                _deg(tilt) if isinstance(tilt, (int, float)) and not isinstance(tilt, bool) and math.isfinite(tilt) else tilt,
                f"a tilt away from the palm axis from 0 to {math.degrees(MAX_BASE_TILT):g} deg",
            )


@dataclass(frozen=True)
class CoupledTransmission:
    """Geometry of the planar differential of the paper's Analysis I (Fig. 4).

    Attributes
    ----------
    x_gap : float
        Horizontal distance between the two tendon exit points, m.
    y_gap : float
        Height of the actuator's pulley above the exit points at rest, m.
    """

    x_gap: float
    y_gap: float

    def validate(self, where: str = "actuator.coupling") -> None:
        _positive(f"{where}.x_gap", self.x_gap, "m")
        _positive(f"{where}.y_gap", self.y_gap, "m")


@dataclass(frozen=True)
class Actuator:
    """The actuator and how its force becomes tendon tension.

    Attributes
    ----------
    force : float
        Maximum actuator force, N. With ``transmission="independent"`` every
        finger's tendon tension equals the actuator force.
    transmission : {"independent", "coupled"}
        ``independent``: one tendon per finger, T = actuator force.
        ``coupled``: one tendon across two fingers, pulled at its middle span
        (Analysis I); needs ``coupling``.
    coupling : CoupledTransmission or None
    """

    force: float = 40.0
    transmission: Transmission = "independent"
    coupling: CoupledTransmission | None = None

    def validate(self, where: str = "actuator") -> None:
        _positive(f"{where}.force", self.force, "N")
        if self.transmission not in TRANSMISSIONS:
            raise DesignError(
                f"{where}.transmission", self.transmission, f"one of {', '.join(TRANSMISSIONS)}"
            )
        if self.transmission == "coupled":
            if self.coupling is None:
                raise DesignError(f"{where}.coupling", None, "x_gap and y_gap for a coupled transmission")
            self.coupling.validate(f"{where}.coupling")


@dataclass(frozen=True)
class Contact:
    """Contact and joint-limit model.

    The defaults are stiff contacts and stiff limits, which ../shared/notes
    measured to give force errors of a few thousandths of a percent against exact
    statics (the MuJoCo defaults give up to 55%).

    Attributes
    ----------
    friction : float
        Coulomb sliding friction coefficient; 0 is frictionless (the paper's case).
    solref : (2,) float
        MuJoCo contact (timeconst s, dampratio).
    solimp : (5,) float
        MuJoCo contact impedance.
    limit_solref, limit_solimp
        The same for joint limits.
    margin : float
        Contact detection margin, m.
    """

    friction: float = 0.0
    solref: tuple[float, float] = (0.002, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.99, 0.99, 0.001, 0.5, 2.0)
    limit_solref: tuple[float, float] = (0.002, 1.0)
    limit_solimp: tuple[float, float, float, float, float] = (0.99, 0.99, 0.001, 0.5, 2.0)
    margin: float = 0.0

    def validate(self, where: str = "contact") -> None:
        _non_negative(f"{where}.friction", self.friction)
        for name, size in (("solref", 2), ("solimp", 5), ("limit_solref", 2), ("limit_solimp", 5)):
            value = getattr(self, name)
            if len(value) != size or not all(math.isfinite(v) for v in value):
                raise DesignError(f"{where}.{name}", value, f"{size} finite numbers")
        _positive(f"{where}.timeconst", self.solref[0], "s")
        _positive(f"{where}.limit_timeconst", self.limit_solref[0], "s")
        _non_negative(f"{where}.margin", self.margin, "m")


@dataclass(frozen=True)
class HandDesign:
    """A complete hand: one finger design replicated at several placements.

    Attributes
    ----------
    name : str
    finger : FingerDesign
    fingers : tuple of FingerPlacement
    palm : Palm
    actuator : Actuator
    contact : Contact
    gravity : bool
        Off by default: the paper's hands work underwater near neutral buoyancy.
    object_radii : tuple of float
        Sphere radii this design is meant to be evaluated with, m.
    density : float
        Density of the phalanges, kg/m^3 (used for their mass and inertia).
    """

    name: str
    finger: FingerDesign
    fingers: tuple[FingerPlacement, ...]
    palm: Palm = field(default_factory=Palm)
    actuator: Actuator = field(default_factory=Actuator)
    contact: Contact = field(default_factory=Contact)
    gravity: bool = False
    object_radii: tuple[float, ...] = ()
    density: float = 1000.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise DesignError("name", self.name, "a non-empty string")
        self.finger.validate("finger")
        if len(self.fingers) == 0:
            raise DesignError("fingers", [], "at least one finger placement")
        for i, placement in enumerate(self.fingers):
            placement.validate(f"fingers[{i}]")
        self.palm.validate("palm")
        self.actuator.validate("actuator")
        if self.actuator.transmission == "coupled" and len(self.fingers) != 2:
            raise DesignError(
                "actuator.transmission", "coupled", f"exactly two fingers, got {len(self.fingers)}"
            )
        self.contact.validate("contact")
        for i, radius in enumerate(self.object_radii):
            _positive(f"object_radii[{i}]", radius, "m")
        _positive("density", self.density, "kg/m^3")
        clearance = self.finger.lowest_z(None, self.palm.base_tilt) + self.palm.base_height
        if clearance < -PALM_CLEARANCE_TOLERANCE:
            raise DesignError(
                "palm.base_height",
                _shown(self.palm.base_height, "m"),
                f"fingers clear of the palm at rest (the finger reaches {-clearance * 1e3:.3g} mm into it;"
                f" base_height must be at least {(self.palm.base_height - clearance) * 1e3:.4g} mm)",
            )

    @property
    def n_fingers(self) -> int:
        return len(self.fingers)

    def replace(self, **changes: Any) -> "HandDesign":
        """A copy with top-level fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_toml(cls, source: "str | os.PathLike[str]") -> "HandDesign":
        """Load a design from a TOML file path, or parse TOML text.

        A string containing a newline or ``=`` is parsed as TOML text; anything
        else is treated as a path.
        """
        from handeval.design.toml_format import design_from_toml, load_design

        if isinstance(source, str) and ("\n" in source or "=" in source):
            return design_from_toml(source)
        return load_design(source)

    def to_toml(self) -> str:
        """This design as TOML text (SI values written in mm, deg, N)."""
        from handeval.design.toml_format import design_to_toml

        return design_to_toml(self)

    def single_finger(self, index: int) -> "HandDesign":
        """The design restricted to finger ``index`` (0-based)."""
        if not 0 <= index < self.n_fingers:
            raise DesignError("finger", index, f"a finger index in 0..{self.n_fingers - 1}")
        actuator = self.actuator
        if actuator.transmission == "coupled":
            actuator = Actuator(force=actuator.force)
        return dataclasses.replace(self, fingers=(self.fingers[index],), actuator=actuator)
