"""``handeval render``: a PNG picture of a design at rest or closed."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from handeval.cli.app import app
from handeval.cli.model_cmd import OBJECT_POSITION_HELP, OBJECT_RADIUS_HELP, check_finger_option, object_from_options
from handeval.design.errors import DesignError


@app.command("render")
def render_command(
    design_file: Path = typer.Argument(..., help="Hand design TOML file."),
    output: Path = typer.Option(Path("hand.png"), "-o", "--output", help="PNG file to write."),
    pose: str = typer.Option("rest", "--pose", help="rest, or closed (every joint at its upper limit)."),
    finger: Optional[int] = typer.Option(None, "--finger", help="Draw only this finger (0-based), in its own frame."),
    object_radius: Optional[str] = typer.Option(None, "--object-radius", help=OBJECT_RADIUS_HELP),
    object_position: Optional[str] = typer.Option(None, "--object-position", help=OBJECT_POSITION_HELP),
    backend: str = typer.Option(
        "auto", "--backend", help="auto (MuJoCo offscreen if OpenGL works, else matplotlib), mujoco or matplotlib."
    ),
    width: int = typer.Option(960, "--width", help="Image width, pixels."),
    height: int = typer.Option(720, "--height", help="Image height, pixels."),
    allow_finger_contact: bool = typer.Option(
        False, "--allow-finger-contact", help="Accept fingers that intersect each other at rest."
    ),
) -> None:
    """Write a picture of DESIGN_FILE: MuJoCo offscreen (MUJOCO_GL=egl or osmesa) or a matplotlib drawing."""
    from handeval.model.render_options import BACKENDS, POSES

    if pose not in POSES:
        raise DesignError("--pose", pose, f"one of {', '.join(POSES)}")
    if backend not in BACKENDS:
        raise DesignError("--backend", backend, f"one of {', '.join(BACKENDS)}")
    for name, value in (("--width", width), ("--height", height)):
        if not 16 <= value <= 8192:
            raise DesignError(name, value, "a size between 16 and 8192 pixels")
    from handeval.design import load_design
    from handeval.model.render import RenderUnavailable, render_design

    design = load_design(design_file)
    check_finger_option(design, finger)
    obj = object_from_options(design, object_radius, object_position, False, finger)
    try:
        used = render_design(
            design,
            output,
            pose=pose,  # type: ignore[arg-type]
            finger=finger,
            obj=obj,
            backend=backend,
            allow_finger_contact=allow_finger_contact,
            width=width,
            height=height,
        )
    except RenderUnavailable as error:
        raise DesignError("--backend", backend, f"a working OpenGL backend ({error})") from None
    typer.echo(f"wrote {output} ({used})")
