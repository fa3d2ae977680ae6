"""Engine settings: the MuJoCo options that are not part of a hand design."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from handeval.design.errors import DesignError

Integrator = Literal["Euler", "implicit", "implicitfast", "RK4", "discrete"]
INTEGRATORS: tuple[str, ...] = ("Euler", "implicit", "implicitfast", "RK4", "discrete")


@dataclass(frozen=True)
class EngineSettings:
    """MuJoCo solver options used when a design is compiled.

    Attributes
    ----------
    timestep : float
        Simulation step, s.
    integrator : str
        MuJoCo integrator name.
    iterations : int
        Constraint solver iterations per step.
    tolerance : float
        Constraint solver tolerance.
    noslip_iterations : int
        Noslip solver iterations (0 = off); helps frictional sticking.
    impratio : float
        Frictional-to-normal impedance ratio.
    cone : {"pyramidal", "elliptic"}
    refsafe : bool
        MuJoCo's ``refsafe`` flag. Off by default, because it silently clamps
        the contact time constant to at least 2 timesteps, which makes the
        contacts soft and the forces wrong.
    """

    timestep: float = 0.002
    integrator: Integrator = "implicitfast"
    iterations: int = 100
    tolerance: float = 1e-10
    noslip_iterations: int = 0
    impratio: float = 1.0
    cone: Literal["pyramidal", "elliptic"] = "elliptic"
    refsafe: bool = False

    def __post_init__(self) -> None:
        if not self.timestep > 0:
            raise DesignError("engine.timestep", self.timestep, "a positive time step in s")
        if self.integrator not in INTEGRATORS:
            raise DesignError("engine.integrator", self.integrator, f"one of {', '.join(INTEGRATORS)}")
        if self.cone not in ("pyramidal", "elliptic"):
            raise DesignError("engine.cone", self.cone, "pyramidal or elliptic")
        if self.iterations < 1:
            raise DesignError("engine.iterations", self.iterations, "a positive integer")

    def replace(self, **changes: object) -> "EngineSettings":
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]
