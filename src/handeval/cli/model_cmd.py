"""``handeval model``: write the MJCF of a design."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from handeval.cli.app import app, output_path, quantity_option
from handeval.design import load_design
from handeval.model import ObjectSpec, model_xml


@app.command("model")
def model_command(
    design_file: Path = typer.Argument(..., help="Hand design TOML file."),
    output: Path = typer.Option(Path("hand.xml"), "-o", "--output", help="MJCF file to write."),
    finger: Optional[int] = typer.Option(None, "--finger", help="Write only this finger (0-based), in its own frame."),
    object_radius: Optional[str] = typer.Option(None, "--object-radius", help="Add a sphere of this radius, e.g. 40mm."),
    object_position: str = typer.Option(
        "0, 0, 100 mm", "--object-position", help="Object centre in the model frame, e.g. '0, 0, 100 mm'."
    ),
    free: bool = typer.Option(False, "--free", help="Make the object a free body instead of fixed (mocap)."),
    allow_finger_contact: bool = typer.Option(
        False, "--allow-finger-contact", help="Accept fingers that intersect each other at rest."
    ),
) -> None:
    """Write the MuJoCo model (MJCF) of DESIGN_FILE; view it with `python -m mujoco.viewer --mjcf FILE`."""
    from handeval.design.units import parse_list

    design = load_design(design_file)
    obj = None
    if object_radius is not None:
        radius = quantity_option(object_radius, "length", "--object-radius")
        position = parse_list(object_position, "length", "--object-position")
        if len(position) != 3:
            from handeval.design.errors import DesignError

            raise DesignError("--object-position", object_position, "three coordinates with a unit")
        obj = ObjectSpec(radius=radius, position=tuple(position), free=free)  # type: ignore[arg-type]
    xml = model_xml(design, finger=finger, obj=obj, allow_finger_contact=allow_finger_contact)
    output_path(output).write_text(xml)
    typer.echo(f"wrote {output}")
