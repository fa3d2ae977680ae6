"""``handeval model``: write the MJCF of a design."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Optional

import typer

from handeval.cli.app import app, output_path, quantity_option
from handeval.design.errors import DesignError
from handeval.design.units import parse_list

if TYPE_CHECKING:
    from handeval.design import HandDesign
    from handeval.model import ObjectSpec

OBJECT_RADIUS_HELP = "Add a sphere of this radius, e.g. 40mm."
OBJECT_POSITION_HELP = (
    "Object centre in the model frame, e.g. '0, 0, 100 mm' (default: on the palm axis at the fingers' mid-height;"
    " for --finger, just in front of the finger)."
)


def object_from_options(
    design: HandDesign,
    object_radius: Optional[str],
    object_position: Optional[str],
    free: bool,
    finger: Optional[int],
) -> Optional[ObjectSpec]:
    """The object the ``--object-*`` options describe, or None without ``--object-radius``."""
    from handeval.model import ObjectSpec, default_object_position

    if object_radius is None:
        if object_position is not None or free:
            raise DesignError("--object-radius", None, "a radius when --object-position or --free is given")
        return None
    radius = quantity_option(object_radius, "length", "--object-radius")
    if not radius > 0:
        raise DesignError("--object-radius", object_radius, "a positive radius, e.g. 40mm")
    if object_position is None:
        position: tuple[float, ...] = default_object_position(design, radius, finger=finger)
    else:
        position = parse_list(object_position, "length", "--object-position")
        if len(position) != 3:
            raise DesignError("--object-position", object_position, "three coordinates sharing one unit, e.g. '0, 0, 100 mm'")
    return ObjectSpec(radius=radius, position=tuple(position), free=free)  # type: ignore[arg-type]


def check_finger_option(design: HandDesign, finger: Optional[int]) -> None:
    """``--finger`` must name a finger of the design (0-based)."""
    if finger is not None and not 0 <= finger < design.n_fingers:
        raise DesignError("--finger", finger, f"a finger index in 0..{design.n_fingers - 1}")


@app.command("model")
def model_command(
    design_file: Path = typer.Argument(..., help="Hand design TOML file."),
    output: Path = typer.Option(Path("hand.xml"), "-o", "--output", help="MJCF file to write."),
    finger: Optional[int] = typer.Option(None, "--finger", help="Write only this finger (0-based), in its own frame."),
    object_radius: Optional[str] = typer.Option(None, "--object-radius", help=OBJECT_RADIUS_HELP),
    object_position: Optional[str] = typer.Option(None, "--object-position", help=OBJECT_POSITION_HELP),
    free: bool = typer.Option(False, "--free", help="Make the object a free body instead of fixed (mocap)."),
    allow_finger_contact: bool = typer.Option(
        False, "--allow-finger-contact", help="Accept fingers that intersect each other at rest."
    ),
) -> None:
    """Write the MuJoCo model (MJCF) of DESIGN_FILE; view it with `python -m mujoco.viewer --mjcf FILE`."""
    from handeval.design import load_design
    from handeval.model import model_xml

    design = load_design(design_file)
    check_finger_option(design, finger)
    obj = object_from_options(design, object_radius, object_position, free, finger)
    xml = model_xml(design, finger=finger, obj=obj, allow_finger_contact=allow_finger_contact)
    output_path(output).write_text(xml)
    typer.echo(f"wrote {output}")
