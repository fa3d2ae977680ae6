"""Reading and writing hand designs as TOML files.

The format is documented key by key in ``docs/design-format.md``. Every key is
checked: an unknown key is an error, so a typo is never silently ignored. All
quantities carry explicit units and are converted by :mod:`handeval.design.units`.
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import Any

from handeval.design.errors import DesignError
from handeval.design.layout import paper_layout
from handeval.design.types import (
    SHAPES,
    Actuator,
    Contact,
    CoupledTransmission,
    FingerDesign,
    FingerPlacement,
    HandDesign,
    Joint,
    Palm,
    Phalanx,
)
from handeval.design.units import format_quantity, parse_list, parse_scalar


class _Table:
    """A TOML table whose keys are consumed one by one; leftovers are errors."""

    def __init__(self, data: Any, path: str):
        if not isinstance(data, dict):
            raise DesignError(path or "<root>", data, "a table")
        self._data = dict(data)
        self._path = path

    def where(self, key: str) -> str:
        return f"{self._path}.{key}" if self._path else key

    def has(self, key: str) -> bool:
        return key in self._data

    def raw(self, key: str, default: Any = None) -> Any:
        return self._data.pop(key, default)

    def require(self, key: str) -> Any:
        if key not in self._data:
            raise DesignError(self.where(key), None, "this required key")
        return self._data.pop(key)

    def table(self, key: str) -> "_Table":
        return _Table(self._data.pop(key, {}), self.where(key))

    def finish(self) -> None:
        if self._data:
            key = sorted(self._data)[0]
            raise DesignError(self.where(key), self._data[key], "no such key (unknown key; check its spelling)")


def _per_joint(table: _Table, key: str, dimension: str, n: int, default: float | None) -> tuple[float, ...]:
    """A per-joint quantity: one value for all joints or a list of exactly n."""
    if not table.has(key):
        if default is None:
            table.require(key)
        return (default,) * n  # type: ignore[return-value]
    values = parse_list(table.raw(key), dimension, table.where(key))
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise DesignError(table.where(key), len(values), f"1 or {n} values, one per joint (link_lengths has {n})")
    return values


def _per_phalanx_text(table: _Table, key: str, n: int, default: str) -> tuple[str, ...]:
    value = table.raw(key, default)
    values = [value] if isinstance(value, str) else value
    if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
        raise DesignError(table.where(key), value, "a string or a list of strings")
    if len(values) == 1:
        return tuple(values) * n
    if len(values) != n:
        raise DesignError(table.where(key), len(values), f"1 or {n} values, one per phalanx")
    return tuple(values)


def _optional_per_phalanx(table: _Table, key: str, n: int) -> tuple[float | None, ...]:
    if not table.has(key):
        return (None,) * n
    values = parse_list(table.raw(key), "length", table.where(key))
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise DesignError(table.where(key), len(values), f"1 or {n} values, one per phalanx")
    return values


def _finger_from_table(table: _Table) -> FingerDesign:
    lengths = parse_list(table.require("link_lengths"), "length", table.where("link_lengths"))
    n = len(lengths)
    shapes = _per_phalanx_text(table, "shape", n, "cylinder")
    diameters = _optional_per_phalanx(table, "diameter", n)
    widths = _optional_per_phalanx(table, "width", n)
    depths = _optional_per_phalanx(table, "depth", n)
    for i, shape in enumerate(shapes):
        if shape not in SHAPES:
            raise DesignError(f"{table.where('shape')}[{i}]", shape, f"one of {', '.join(SHAPES)}")
    round_shapes = [shape for shape in shapes if shape in ("cylinder", "capsule")]
    for key, used in (("diameter", bool(round_shapes)), ("width", "box" in shapes), ("depth", "box" in shapes)):
        if all(v is not None for v in {"diameter": diameters, "width": widths, "depth": depths}[key]) and not used:
            raise DesignError(
                table.where(key),
                f"{key} given for shape {', '.join(sorted(set(shapes)))}",
                "diameter only for cylinder or capsule phalanges, width and depth only for box phalanges",
            )
    phalanges = tuple(
        Phalanx(length=lengths[i], shape=shapes[i], diameter=diameters[i], width=widths[i], depth=depths[i])  # type: ignore[arg-type]
        for i in range(n)
    )
    radii_raw = table.require("pulley_radii")
    radii = parse_list(radii_raw, "length", table.where("pulley_radii"))
    if len(radii) != n:
        raise DesignError(
            table.where("pulley_radii"), radii_raw, f"{n} pulley radii, one per joint (link_lengths has {n})"
        )
    stiffness = _per_joint(table, "stiffness", "stiffness", n, None)
    preload = _per_joint(table, "preload", "torque", n, 0.0)
    lower = _per_joint(table, "lower_limits", "angle", n, None)
    upper = _per_joint(table, "upper_limits", "angle", n, None)
    damping = _per_joint(table, "damping", "damping", n, Joint.damping)
    armature = _per_joint(table, "armature", "inertia", n, Joint.armature)
    if table.has("rest_angles"):
        rest = _per_joint(table, "rest_angles", "angle", n, None)
    else:
        rest = tuple(min(max(0.0, lo), hi) for lo, hi in zip(lower, upper))
    table.finish()
    joints = tuple(
        Joint(
            pulley_radius=radii[i],
            stiffness=stiffness[i],
            preload=preload[i],
            lower=lower[i],
            upper=upper[i],
            rest=rest[i],
            damping=damping[i],
            armature=armature[i],
        )
        for i in range(n)
    )
    return FingerDesign(phalanges=phalanges, joints=joints)


def _placements(root: _Table) -> tuple[FingerPlacement, ...]:
    has_layout, has_fingers = root.has("layout"), root.has("fingers")
    if has_layout and has_fingers:
        raise DesignError("layout", "both [layout] and [[fingers]]", "one of [layout] or [[fingers]]")
    if has_layout:
        layout = root.table("layout")
        theta = parse_scalar(layout.require("theta"), "angle", layout.where("theta"))
        spacing = parse_scalar(layout.require("spacing"), "length", layout.where("spacing"))
        layout.finish()
        return paper_layout(theta, spacing)
    if not has_fingers:
        raise DesignError("fingers", None, "a [layout] table (theta, spacing) or a [[fingers]] list")
    entries = root.raw("fingers")
    if not isinstance(entries, list) or not entries:
        raise DesignError("fingers", entries, "a non-empty [[fingers]] array of tables")
    placements = []
    for i, entry in enumerate(entries):
        table = _Table(entry, f"fingers[{i}]")
        angle = parse_scalar(table.require("angle"), "angle", table.where("angle"))
        spacing = parse_scalar(table.require("spacing"), "length", table.where("spacing"))
        table.finish()
        placements.append(FingerPlacement(angle, spacing))
    return tuple(placements)


def _solimp(table: _Table, key: str, default: tuple[float, ...]) -> tuple[float, ...]:
    value = table.raw(key, list(default))
    if not isinstance(value, list) or len(value) != 5 or not all(isinstance(v, (int, float)) for v in value):
        raise DesignError(table.where(key), value, "a list of 5 numbers (MuJoCo solimp)")
    return tuple(float(v) for v in value)


def _contact(table: _Table) -> Contact:
    d = Contact()
    friction = parse_scalar(table.raw("friction", 0.0), "dimensionless", table.where("friction"))
    timeconst = parse_scalar(table.raw("timeconst", f"{d.solref[0]} s"), "time", table.where("timeconst"))
    dampratio = parse_scalar(table.raw("dampratio", d.solref[1]), "dimensionless", table.where("dampratio"))
    solimp = _solimp(table, "solimp", d.solimp)
    limit_timeconst = parse_scalar(
        table.raw("limit_timeconst", f"{d.limit_solref[0]} s"), "time", table.where("limit_timeconst")
    )
    limit_dampratio = parse_scalar(
        table.raw("limit_dampratio", d.limit_solref[1]), "dimensionless", table.where("limit_dampratio")
    )
    limit_solimp = _solimp(table, "limit_solimp", d.limit_solimp)
    margin = parse_scalar(table.raw("margin", "0 m"), "length", table.where("margin"))
    table.finish()
    return Contact(
        friction=friction,
        solref=(timeconst, dampratio),
        solimp=solimp,  # type: ignore[arg-type]
        limit_solref=(limit_timeconst, limit_dampratio),
        limit_solimp=limit_solimp,  # type: ignore[arg-type]
        margin=margin,
    )


def design_from_dict(data: dict[str, Any], default_name: str = "hand") -> HandDesign:
    """Build a validated :class:`HandDesign` from parsed TOML data.

    Raises
    ------
    DesignError
        On any unknown key, missing or wrong unit, or invalid value.
    """
    root = _Table(data, "")
    name = root.raw("name", default_name)
    if not isinstance(name, str):
        raise DesignError("name", name, "a string")
    gravity = root.raw("gravity", False)
    if not isinstance(gravity, bool):
        raise DesignError("gravity", gravity, "true or false")
    density = parse_scalar(root.raw("density", "1000 kg/m^3"), "density", "density")
    object_radii = parse_list(root.raw("object_radii"), "length", "object_radii") if root.has("object_radii") else ()
    finger = _finger_from_table(root.table("finger"))
    placements = _placements(root)

    palm_table = root.table("palm")
    defaults = Palm()
    palm = Palm(
        radius=parse_scalar(palm_table.raw("radius", f"{defaults.radius} m"), "length", "palm.radius"),
        thickness=parse_scalar(palm_table.raw("thickness", f"{defaults.thickness} m"), "length", "palm.thickness"),
        base_height=parse_scalar(
            palm_table.raw("base_height", f"{defaults.base_height} m"), "length", "palm.base_height"
        ),
        base_tilt=parse_scalar(palm_table.raw("base_tilt", "0 deg"), "angle", "palm.base_tilt"),
    )
    palm_table.finish()

    actuator_table = root.table("actuator")
    force = parse_scalar(actuator_table.raw("force", "40 N"), "force", "actuator.force")
    transmission = actuator_table.raw("transmission", "independent")
    coupling = None
    if actuator_table.has("coupling"):
        coupling_table = actuator_table.table("coupling")
        coupling = CoupledTransmission(
            x_gap=parse_scalar(coupling_table.require("x_gap"), "length", "actuator.coupling.x_gap"),
            y_gap=parse_scalar(coupling_table.require("y_gap"), "length", "actuator.coupling.y_gap"),
        )
        coupling_table.finish()
    actuator_table.finish()
    actuator = Actuator(force=force, transmission=transmission, coupling=coupling)

    contact = _contact(root.table("contact"))
    root.finish()
    return HandDesign(
        name=name,
        finger=finger,
        fingers=placements,
        palm=palm,
        actuator=actuator,
        contact=contact,
        gravity=gravity,
        object_radii=tuple(object_radii),
        density=density,
    )


def read_toml_file(path: str | Path, what: str) -> dict[str, Any]:
    """Read and parse a TOML file; an unreadable file or bad TOML is a :class:`DesignError`.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is ("design file", "study file", ...), used as the error's field.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise DesignError(what, str(path), f"a readable file ({error.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise DesignError(what, str(path), f"valid TOML ({error})") from None


def load_design(path: str | os.PathLike[str]) -> HandDesign:
    """Load and validate a hand design from a TOML file.

    Parameters
    ----------
    path : str or Path
        The design file; see ``docs/design-format.md``.
    """
    path = Path(path)
    return design_from_dict(read_toml_file(path, "design file"), default_name=path.stem)


def design_from_toml(text: str, default_name: str = "hand") -> HandDesign:
    """Parse a design from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise DesignError("design", text[:40], f"valid TOML ({error})") from None
    return design_from_dict(data, default_name=default_name)


def _q(value: float, dimension: str, unit: str) -> str:
    return format_quantity(value, dimension, unit)


def _qlist(values: list[float], dimension: str, unit: str) -> list[str]:
    return [format_quantity(v, dimension, unit) for v in values]


def design_to_dict(design: HandDesign) -> dict[str, Any]:
    """The TOML-ready dictionary of ``design``; :func:`design_from_dict` inverts it."""
    f = design.finger
    finger: dict[str, Any] = {
        "link_lengths": _qlist([p.length for p in f.phalanges], "length", "mm"),
        "shape": [p.shape for p in f.phalanges],
    }
    for key in ("diameter", "width", "depth"):
        values = [getattr(p, key) for p in f.phalanges]
        if any(v is not None for v in values):
            if any(v is None for v in values):
                # mixed shapes: fill unused entries with a placeholder of the same dimension
                values = [v if v is not None else 1e-3 for v in values]
            finger[key] = _qlist(values, "length", "mm")
    finger.update(
        pulley_radii=_qlist(list(f.pulley_radii), "length", "mm"),
        stiffness=_qlist([j.stiffness for j in f.joints], "stiffness", "N*m/rad"),
        preload=_qlist([j.preload for j in f.joints], "torque", "N*m"),
        lower_limits=_qlist([j.lower for j in f.joints], "angle", "deg"),
        upper_limits=_qlist([j.upper for j in f.joints], "angle", "deg"),
        rest_angles=_qlist([j.rest for j in f.joints], "angle", "deg"),
        damping=_qlist([j.damping for j in f.joints], "damping", "N*m*s/rad"),
        armature=_qlist([j.armature for j in f.joints], "inertia", "kg*m^2"),
    )
    actuator: dict[str, Any] = {
        "force": _q(design.actuator.force, "force", "N"),
        "transmission": design.actuator.transmission,
    }
    if design.actuator.coupling is not None:
        actuator["coupling"] = {
            "x_gap": _q(design.actuator.coupling.x_gap, "length", "mm"),
            "y_gap": _q(design.actuator.coupling.y_gap, "length", "mm"),
        }
    c = design.contact
    out: dict[str, Any] = {
        "name": design.name,
        "gravity": design.gravity,
        "density": _q(design.density, "density", "kg/m^3"),
        "finger": finger,
        "fingers": [
            {"angle": _q(p.angle, "angle", "deg"), "spacing": _q(p.spacing, "length", "mm")} for p in design.fingers
        ],
        "palm": {
            "radius": _q(design.palm.radius, "length", "mm"),
            "thickness": _q(design.palm.thickness, "length", "mm"),
            "base_height": _q(design.palm.base_height, "length", "mm"),
            # written only when set, so an untilted design's text (and the field keys made from it) is unchanged
            **({"base_tilt": _q(design.palm.base_tilt, "angle", "deg")} if design.palm.base_tilt else {}),
        },
        "actuator": actuator,
        "contact": {
            "friction": c.friction,
            "timeconst": _q(c.solref[0], "time", "s"),
            "dampratio": c.solref[1],
            "solimp": list(c.solimp),
            "limit_timeconst": _q(c.limit_solref[0], "time", "s"),
            "limit_dampratio": c.limit_solref[1],
            "limit_solimp": list(c.limit_solimp),
            "margin": _q(c.margin, "length", "mm"),
        },
    }
    if design.object_radii:
        out["object_radii"] = _qlist(list(design.object_radii), "length", "mm")
    return out


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"cannot write {value} to TOML")
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def design_to_toml(design: HandDesign) -> str:
    """Serialise ``design`` as TOML text that :func:`design_from_toml` reads back exactly."""
    data = design_to_dict(design)
    lines: list[str] = []
    tables: list[tuple[str, dict[str, Any]]] = []
    for key, value in data.items():
        if isinstance(value, dict) or (isinstance(value, list) and value and isinstance(value[0], dict)):
            continue
        lines.append(f"{key} = {_toml_value(value)}")

    def emit_table(name: str, table: dict[str, Any]) -> None:
        lines.append("")
        lines.append(f"[{name}]")
        nested = []
        for key, value in table.items():
            if isinstance(value, dict):
                nested.append((f"{name}.{key}", value))
            else:
                lines.append(f"{key} = {_toml_value(value)}")
        for sub_name, sub in nested:
            emit_table(sub_name, sub)

    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
    for name, table in tables:
        emit_table(name, table)
    for entry in data["fingers"]:
        lines.append("")
        lines.append("[[fingers]]")
        for key, value in entry.items():
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"
