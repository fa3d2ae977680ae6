"""The paper's Analysis II (IV-D, Table III, Figs. 7-9): the three-finger layout study.

:func:`paper_hand` is the Table III hand (cylinder phalanges, or the 60 x 10 mm
box variant of Fig. 8e) in code; the shipped ``examples/paper_hand.toml`` and
``examples/paper_hand_box.toml`` are the same designs (a test checks it).
:func:`paper_study` is the sweep at a named resolution; the shipped
``examples/paper_analysis2.toml`` is the same sweep at the "fine" grid.

Choices the paper leaves open (see ../shared/notes/paper.md) are ours and
named here: base joints 10 mm above the palm plate; one tendon per finger
at 40 N; the box variant compared at theta = 120 deg (Fig. 8b vs
8e) at each one's best spacing and at the cylinder's; Fig. 8 at the best
spacing for r = 40 mm (from the data). With the fingers standing straight at
rest, an object of radius r can rest on the palm centre only when
s > r + 5 mm (half the finger diameter), so s = 30 mm leaves a 40 mm sphere no
seat.
"""

from __future__ import annotations

import dataclasses
import math

from handeval.design.errors import DesignError
from handeval.design.layout import paper_layout
from handeval.design.types import Actuator, FingerDesign, HandDesign, Joint, Palm, Phalanx
from handeval.study.sweep import GridSpec, Parameter, Series, Study, paper_layout_of

MM = 1e-3
DEG = math.pi / 180.0

THETAS_DEG = (100.0, 120.0, 140.0, 160.0)
SPACINGS_MM = (0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0)
RADII_MM = (20.0, 30.0, 40.0, 50.0)

# The layout of Fig. 7b and of the box comparison (Figs. 8b and 8e).
REFERENCE_THETA_DEG = 120.0
REFERENCE_SPACING_MM = 30.0
# Fig. 8's sphere and Fig. 7's.
FIG8_RADIUS_MM = 40.0
FIG7_RADIUS_MM = 50.0


@dataclasses.dataclass(frozen=True)
class Resolution:
    """How finely a paper run samples.

    Attributes
    ----------
    finger_spacing, hand_spacing : float
        m.
    radii : tuple of float
        Sphere radii of the cylinder sweep, m.
    box_radii : tuple of float
        Sphere radii of the box variant, m.
    thetas, spacings : tuple of float
        rad, m.
    tendon_levels : int
        Levels of the tendon ramp.
    """

    finger_spacing: float
    hand_spacing: float
    radii: tuple[float, ...]
    box_radii: tuple[float, ...]
    thetas: tuple[float, ...]
    spacings: tuple[float, ...]
    tendon_levels: int


_ALL_THETAS = tuple(t * DEG for t in THETAS_DEG)
_ALL_SPACINGS = tuple(s * MM for s in SPACINGS_MM)
_ALL_RADII = tuple(r * MM for r in RADII_MM)

RESOLUTIONS: dict[str, Resolution] = {
    # A tiny run for CI: every stage and every output, one radius, a coarse grid.
    "test": Resolution(25 * MM, 20 * MM, (40 * MM,), (40 * MM,), _ALL_THETAS, (0.0, 30 * MM, 60 * MM), 2),
    # The default: the whole sweep in at most 5 minutes on two cores (12.5 mm finger grid: 6,956
    # simulations for 5 fields), with the paper's 8 tension levels: with 4, the 10 N steps slam the
    # free finger into the palm and ~6 % of the finger nodes stayed penetrated after the reruns.
    "quick": Resolution(12.5 * MM, 10 * MM, _ALL_RADII, (FIG8_RADIUS_MM * MM,), _ALL_THETAS, _ALL_SPACINGS, 8),
    # The paper's fidelity: 5 mm grids, the box variant at every radius.
    "fine": Resolution(5 * MM, 5 * MM, _ALL_RADII, _ALL_RADII, _ALL_THETAS, _ALL_SPACINGS, 8),
}


def paper_hand(shape: str = "cylinder") -> HandDesign:
    """The Table III hand at theta = 120 deg, s = 30 mm.

    Parameters
    ----------
    shape : {"cylinder", "box"}
        10 mm-diameter cylinders (Table III), or 60 mm wide x 10 mm deep boxes (Fig. 8e).
    """
    if shape == "cylinder":
        phalanges = tuple(Phalanx(length=L * MM, shape="cylinder", diameter=10 * MM) for L in (57, 40, 28))
        name = "paper_hand"
    elif shape == "box":
        phalanges = tuple(Phalanx(length=L * MM, shape="box", width=60 * MM, depth=10 * MM) for L in (57, 40, 28))
        name = "paper_hand_box"
    else:
        raise DesignError("shape", shape, "cylinder or box")
    joints = tuple(
        Joint(pulley_radius=r * MM, stiffness=0.1, preload=0.0, lower=lo * DEG, upper=hi * DEG)
        for r, lo, hi in ((12.5, 0, 120), (8.75, -20, 95), (3.5, 0, 95))
    )
    return HandDesign(
        name=name,
        finger=FingerDesign(phalanges=phalanges, joints=joints),
        fingers=paper_layout(REFERENCE_THETA_DEG * DEG, REFERENCE_SPACING_MM * MM),
        palm=Palm(radius=120 * MM, thickness=10 * MM, base_height=10 * MM),
        actuator=Actuator(force=40.0, transmission="independent"),
        object_radii=_ALL_RADII,
    )


def box_variant(design: HandDesign) -> HandDesign:
    """``design`` with every phalanx a box of the paper's Fig. 8e size (60 mm wide, 10 mm deep), lengths kept."""
    phalanges = tuple(Phalanx(length=p.length, shape="box", width=60 * MM, depth=10 * MM) for p in design.finger.phalanges)
    return design.replace(name=f"{design.name}_box", finger=dataclasses.replace(design.finger, phalanges=phalanges))


def paper_study(resolution: str = "quick", goal: str = "stable", design: HandDesign | None = None,
                whole_hand: str | None = None) -> tuple[Study, Resolution]:
    """The Analysis II sweep (cylinder series and box variant) at a named resolution.

    ``goal`` names the region's goal (:func:`handeval.region.goal_for`); the
    results carry the volumes under every goal either way. ``design`` (a hand
    with the paper's layout: fingers at 0, +theta, -theta, one spacing)
    replaces the Table III hand: the series "cylinder" is that design swept
    over the paper's layouts, and the box variant is its finger with the
    paper's boxes (:func:`box_variant`). Its own layout and object radii are
    not used. ``whole_hand`` is the study's ``[grid] whole_hand`` ("best",
    "flagged" or "off"); by default "best", and "off" at the test resolution.
    """
    if resolution not in RESOLUTIONS:
        raise DesignError("--resolution", resolution, f"one of {', '.join(RESOLUTIONS)}")
    res = RESOLUTIONS[resolution]
    if design is not None and paper_layout_of(design) is None:
        raise DesignError("--design", design.name, "a design with the paper's layout (fingers at 0, +theta, -theta, "
                          "one spacing): Analysis II sweeps theta and the spacing")
    hand = paper_hand("cylinder") if design is None else design
    box = paper_hand("box") if design is None else box_variant(design)
    sweep = (Parameter("layout.theta", res.thetas, "angle"), Parameter("layout.spacing", res.spacings, "length"))
    study = Study(
        name=f"paper_analysis2_{resolution}" + ("" if design is None else f"_{design.name}"),
        series=(
            Series("cylinder", hand, res.radii, sweep),
            # the box variant costs one field per radius; its layouts are cheap, so it gets the whole sweep
            Series("box", box, res.box_radii, sweep),
        ),
        # superposition checked against the whole hand at each radius's best layout (quick and fine; on the
        # quick grid, 2026-12-19: one best layout under the stable goal, 11,250 hand points, 25 s CPU, 51 s wall
        # at load 8.7; the test resolution stays off to keep the test suite quick)
        grid=GridSpec(finger_spacing=res.finger_spacing, hand_spacing=res.hand_spacing, goal=goal,
                      whole_hand=whole_hand if whole_hand is not None else "off" if resolution == "test" else "best"),
    )
    return study, res


__all__ = ["box_variant", "paper_hand", "paper_study", "RESOLUTIONS", "Resolution"]
