"""Every kind of bad design input, as edits of examples/paper_hand.toml.

Each case is ``(id, toml_text, field, phrase, stage)``: loading (``stage="load"``)
or building the full-hand model (``stage="build"``) must raise a
:class:`~handeval.design.DesignError` whose ``field`` is ``field`` and whose
message contains ``phrase``. tests/design and tests/cli both run this table
(Python API and command line).
"""

from __future__ import annotations

from pathlib import Path

PAPER_HAND = (Path(__file__).resolve().parents[2] / "examples" / "paper_hand.toml").read_text()
PAPER_BOX = (Path(__file__).resolve().parents[2] / "examples" / "paper_hand_box.toml").read_text()


def edit(old: str, new: str, base: str = PAPER_HAND) -> str:
    """``base`` with the one occurrence of ``old`` replaced by ``new``."""
    assert base.count(old) == 1, f"{old!r} must occur exactly once in the base design"
    return base.replace(old, new)


def add_to_table(table: str, line: str, base: str = PAPER_HAND) -> str:
    """``base`` with ``line`` added as the first key of ``[table]`` (``""``: the root)."""
    if table == "":
        return line + "\n" + base
    return edit(f"[{table}]\n", f"[{table}]\n{line}\n", base)


CASES: list[tuple[str, str, str, str, str]] = [
    # non-positive lengths, radii and stiffness
    ("zero link length", edit('"57, 40, 28 mm"', '"57, 0, 28 mm"'), "finger.link_lengths[1]", "positive", "load"),
    ("negative link length", edit('"57, 40, 28 mm"', '"-57, 40, 28 mm"'), "finger.link_lengths[0]", "positive", "load"),
    ("zero diameter", edit('diameter = "10 mm"', 'diameter = "0 mm"'), "finger.diameter[0]", "positive", "load"),
    ("negative diameter", edit('diameter = "10 mm"', 'diameter = "-10 mm"'), "finger.diameter[0]", "positive", "load"),
    ("zero box width", edit('width = "60 mm"', 'width = "0 mm"', PAPER_BOX), "finger.width[0]", "positive", "load"),
    ("negative box depth", edit('depth = "10 mm"', 'depth = "-1 mm"', PAPER_BOX), "finger.depth[0]", "positive", "load"),
    ("zero pulley radius", edit('"12.5, 8.75, 3.5 mm"', '"12.5, 0, 3.5 mm"'), "finger.pulley_radii[1]", "positive", "load"),
    (
        "negative pulley radius",
        edit('"12.5, 8.75, 3.5 mm"', '"12.5, 8.75, -3.5 mm"'),
        "finger.pulley_radii[2]",
        "positive",
        "load",
    ),
    ("zero stiffness", edit('"0.1 N*m/rad"', '"0 N*m/rad"'), "finger.stiffness[0]", "positive", "load"),
    ("negative stiffness", edit('"0.1 N*m/rad"', '"-0.1 N*m/rad"'), "finger.stiffness[0]", "positive", "load"),
    ("zero palm radius", edit('radius = "120 mm"', 'radius = "0 mm"'), "palm.radius", "positive", "load"),
    ("negative palm thickness", edit('thickness = "10 mm"', 'thickness = "-10 mm"'), "palm.thickness", "positive", "load"),
    ("zero object radius", edit('"20, 30, 40, 50 mm"', '"0, 30, 40, 50 mm"'), "object_radii[0]", "positive", "load"),
    ("negative spacing", edit('spacing = "30 mm"', 'spacing = "-30 mm"'), "fingers[0].spacing", "non-negative", "load"),
    ("zero actuator force", edit('force = "40 N"', 'force = "0 N"'), "actuator.force", "positive", "load"),
    # joint limits
    ("lower equals upper", edit('"0, -20, 0 deg"', '"0, -20, 95 deg"'), "finger.lower_limits[2]", "below the upper", "load"),
    ("lower above upper", edit('"0, -20, 0 deg"', '"130, -20, 0 deg"'), "finger.lower_limits[0]", "below the upper", "load"),
    # pulley radii count
    ("two pulley radii for three joints", edit('"12.5, 8.75, 3.5 mm"', '"12.5, 8.75 mm"'), "finger.pulley_radii", "3 pulley radii", "load"),
    ("four pulley radii for three joints", edit('"12.5, 8.75, 3.5 mm"', '"12.5, 8.75, 3.5, 2 mm"'), "finger.pulley_radii", "3 pulley radii", "load"),
    # unknown keys at every table level
    ("unknown key at the root", add_to_table("", 'nmae = "x"'), "nmae", "unknown key", "load"),
    ("unknown key in [finger]", add_to_table("finger", 'stifness = "0.1 N*m/rad"'), "finger.stifness", "unknown key", "load"),
    ("unknown key in [layout]", add_to_table("layout", 'spacng = "30 mm"'), "layout.spacng", "unknown key", "load"),
    ("unknown key in [palm]", add_to_table("palm", 'base_heigth = "10 mm"'), "palm.base_heigth", "unknown key", "load"),
    ("unknown key in [actuator]", add_to_table("actuator", 'forse = "40 N"'), "actuator.forse", "unknown key", "load"),
    (
        "unknown key in [actuator.coupling]",
        PAPER_HAND + '\n[actuator.coupling]\nx_gap = "120 mm"\ny_gap = "40 mm"\nz_gap = "1 mm"\n',
        "actuator.coupling.z_gap",
        "unknown key",
        "load",
    ),
    ("unknown key in [contact]", PAPER_HAND + "\n[contact]\nfricton = 0.5\n", "contact.fricton", "unknown key", "load"),
    (
        "unknown key in [[fingers]]",
        edit('[layout]\ntheta = "120 deg"\nspacing = "30 mm"\n', '[[fingers]]\nangel = "0 deg"\nangle = "0 deg"\nspacing = "30 mm"\n'),
        "fingers[0].angel",
        "unknown key",
        "load",
    ),
    ("unknown table", PAPER_HAND + '\n[pallm]\nradius = "1 m"\n', "pallm", "unknown key", "load"),
    # missing and wrong units
    ("missing unit (string)", edit('diameter = "10 mm"', 'diameter = "10"'), "finger.diameter", "unit is missing", "load"),
    ("missing unit (bare number)", edit('spacing = "30 mm"', "spacing = 30"), "layout.spacing", "bare number has no unit", "load"),
    ("missing unit in a list", edit('"57, 40, 28 mm"', '"57, 40, 28"'), "finger.link_lengths", "unit is missing", "load"),
    ("length unit for a force", edit('force = "40 N"', 'force = "40 mm"'), "actuator.force", "'mm' is a unit of length", "load"),
    ("length unit for an angle", edit('theta = "120 deg"', 'theta = "120 mm"'), "layout.theta", "'mm' is a unit of length", "load"),
    ("torque unit for a stiffness", edit('"0.1 N*m/rad"', '"0.1 N*m"'), "finger.stiffness", "'N*m' is a unit of torque", "load"),
    ("unknown unit", edit('diameter = "10 mm"', 'diameter = "10 furlong"'), "finger.diameter", "not a known unit", "load"),
    # other malformed input
    ("unknown shape", edit('shape = "cylinder"', 'shape = "cylnder"'), "finger.shape[0]", "one of cylinder", "load"),
    ("box without depth", edit('depth = "10 mm"      # along the closing direction\n', "", PAPER_BOX), "finger.depth[0]", "box width and depth", "load"),
    ("diameter on a box finger", add_to_table("finger", 'diameter = "10 mm"', PAPER_BOX), "finger.diameter", "only for cylinder", "load"),
    ("missing required key", edit('link_lengths = "57, 40, 28 mm"        # total finger length 125 mm\n', ""), "finger.link_lengths", "required key", "load"),
    ("not TOML", PAPER_HAND + "\nthis is not toml\n", "design file", "valid TOML", "load"),
    # fingers in the palm at rest: capsule caps reach below the base joint
    (
        "capsule finger in the palm",
        edit('base_height = "10 mm"', 'base_height = "0 mm"', edit('shape = "cylinder"', 'shape = "capsule"')),
        "palm.base_height",
        "clear of the palm",
        "load",
    ),
    (
        "bent finger in the palm",
        add_to_table("finger", 'rest_angles = "30, 0, 0 deg"', edit('base_height = "10 mm"', 'base_height = "1 mm"')),
        "palm.base_height",
        "clear of the palm",
        "load",
    ),
    # fingers in each other at rest: s = 0 puts all three bases at the palm centre
    ("fingers intersect at s = 0", edit('spacing = "30 mm"', 'spacing = "0 mm"'), "fingers", "do not intersect", "build"),
    (
        "box fingers intersect at s = 10 mm",
        edit('spacing = "30 mm"', 'spacing = "10 mm"', PAPER_BOX),
        "fingers",
        "do not intersect",
        "build",
    ),
]
