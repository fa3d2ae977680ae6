"""Designs for the statics tests: one-phalanx fingers of each shape and the paper finger in each shape."""

from __future__ import annotations

import dataclasses

from handeval.design import FingerDesign, FingerPlacement, HandDesign, Joint, Palm, Phalanx

# One-phalanx finger: 80 mm long, pulley 10 mm, spring 0.1 N*m/rad, travel 0..2 rad.
ONE_LENGTH = 0.08
ONE_PULLEY = 0.01
ONE_STIFFNESS = 0.1
ONE_UPPER = 2.0


def phalanx(shape: str, length: float, *, diameter: float = 0.01, width: float = 0.03, depth: float = 0.01) -> Phalanx:
    if shape == "box":
        return Phalanx(length, "box", width=width, depth=depth)
    return Phalanx(length, shape, diameter=diameter)


def one_phalanx_design(shape: str, *, preload: float = 0.0, rest: float = 0.0) -> HandDesign:
    joint = Joint(
        pulley_radius=ONE_PULLEY, stiffness=ONE_STIFFNESS, lower=0.0, upper=ONE_UPPER, preload=preload, rest=rest
    )
    finger = FingerDesign(phalanges=(phalanx(shape, ONE_LENGTH),), joints=(joint,))
    return HandDesign(name=f"one_{shape}", finger=finger, fingers=(FingerPlacement(0.0, 0.0),), palm=Palm(base_height=0.01))


def with_shape(design: HandDesign, shape: str) -> HandDesign:
    """The design with every phalanx of the given shape (boxes 60 mm wide, 10 mm deep as in Fig. 8e)."""
    phalanges = tuple(
        phalanx(shape, p.length, diameter=0.01, width=0.06, depth=0.01) for p in design.finger.phalanges
    )
    return design.replace(finger=dataclasses.replace(design.finger, phalanges=phalanges))
