"""The environment a free object moves in for methods 1 and 2.

MuJoCo's fluid model (``option.density``, ``option.viscosity``, the
inertia-based model of ``computation/fluid.rst``) gives drag but no buoyancy.
Buoyancy is modelled here as an applied upward force ``rho_fluid * V * g`` on
every body, through MuJoCo's per-body gravity compensation
(``body.gravcomp = rho_fluid / rho_body``): for a sphere the centre of buoyancy
is its centre of mass, so the compensation force is exactly the buoyant force.

Under gravity the hand's palm faces up: gravity is ``-z`` in the hand frame.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from handeval.design.errors import DesignError


@dataclass(frozen=True)
class Medium:
    """A fluid and a gravity setting.

    Attributes
    ----------
    name : str
    fluid_density : float
        kg/m^3 (MuJoCo ``option.density``; 0 disables quadratic drag).
    fluid_viscosity : float
        Pa*s (MuJoCo ``option.viscosity``; 0 disables linear drag).
    gravity : bool
        Gravity along ``-z`` of the hand frame (palm facing up).
    object_density : float
        Density of the spherical object, kg/m^3 (its mass and inertia).
    buoyancy : bool
        Apply the buoyant force ``fluid_density * volume * g`` to every body
        (object and phalanges), via ``gravcomp``. Only meaningful with gravity.
    """

    name: str
    fluid_density: float
    fluid_viscosity: float
    gravity: bool
    object_density: float
    buoyancy: bool = False

    def __post_init__(self) -> None:
        for field in ("fluid_density", "fluid_viscosity"):
            value = getattr(self, field)
            if not value >= 0:
                raise DesignError(f"medium.{field}", value, "a non-negative value (SI)")
        if not self.object_density > 0:
            raise DesignError("medium.object_density", self.object_density, "a positive density in kg/m^3")

    def replace(self, **changes: object) -> "Medium":
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    def gravcomp(self, body_density: float) -> float:
        """The gravity-compensation fraction that models buoyancy of a body of ``body_density``."""
        if not (self.buoyancy and self.gravity):
            return 0.0
        return self.fluid_density / body_density


#: Shipped environments. ``water`` is the default: exactly neutral buoyancy is
#: equivalent to no gravity (weight and buoyancy cancel), which keeps method 1
#: comparable with method 3 (no gravity) while the object still feels water's
#: drag. ``water-gravity`` is a slightly heavy object (5% denser than water)
#: with buoyancy on every body; ``air`` and ``air-no-gravity`` have air's drag.
MEDIA: dict[str, Medium] = {
    "water": Medium("water", 1000.0, 1.0e-3, gravity=False, object_density=1000.0),
    "water-gravity": Medium("water-gravity", 1000.0, 1.0e-3, gravity=True, object_density=1050.0, buoyancy=True),
    "air": Medium("air", 1.2, 1.8e-5, gravity=True, object_density=1000.0),
    "air-no-gravity": Medium("air-no-gravity", 1.2, 1.8e-5, gravity=False, object_density=1000.0),
    # Method 1's quasi-static mode (with a slow ramp, :data:`handeval.methods.direct.QUASI_STATIC_RUN`):
    # no gravity and a viscous fluid, 10 Pa*s (a heavy syrup), so that the object moves along the
    # force, overdamped: a 40 mm water-density sphere's velocity relaxes in m / (6 pi mu r) = 0.04 s.
    # In that limit the direct test asks method 3's question.
    "quasi-static": Medium("quasi-static", 0.0, 10.0, gravity=False, object_density=1000.0),
}


def resolve_medium(medium: "str | Medium") -> Medium:
    """A :class:`Medium` from a preset name (see :data:`MEDIA`) or a Medium."""
    if isinstance(medium, Medium):
        return medium
    if medium not in MEDIA:
        raise DesignError("medium", medium, f"one of {', '.join(MEDIA)} or a Medium")
    return MEDIA[medium]
