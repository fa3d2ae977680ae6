"""Designs built in code for the field tests."""

import math

from handeval.design import (
    Actuator,
    FingerDesign,
    FingerPlacement,
    HandDesign,
    Joint,
    Palm,
    Phalanx,
)


def one_phalanx_design(
    *, length: float = 0.1, diameter: float = 0.01, pulley: float = 0.01, stiffness: float = 0.1, force: float = 20.0
) -> HandDesign:
    """A finger of one capsule phalanx with a torsional spring (springref 0), base 10 mm above the palm."""
    return HandDesign(
        name="one_phalanx",
        finger=FingerDesign(
            phalanges=(Phalanx(length=length, shape="capsule", diameter=diameter),),
            joints=(Joint(pulley_radius=pulley, stiffness=stiffness, lower=0.0, upper=math.radians(120)),),
        ),
        fingers=(FingerPlacement(angle=0.0, spacing=0.0),),
        palm=Palm(radius=0.15, base_height=0.01),
        actuator=Actuator(force=force),
    )


