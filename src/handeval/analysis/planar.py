"""Analysis I of the paper (IV-C, Figs. 4 and 5): the planar two-finger hand with a coupled tendon.

``planar_analysis(design)`` computes the hand's 2-D force field on a disc (a
sphere fixed with its centre in the finger plane y = 0, at every point of an
(x, z) grid), the triangulated acquisition region and its area. The field is
method 3 of the paper with the coupled transmission of
:mod:`handeval.model.transmission`, settled by
:func:`handeval.analysis.planar_settle.settle_coupled`; the region is
:func:`handeval.region.acquisition_region` in 2-D (x, z), with the palm normal
+z and the goal :class:`handeval.region.PalmGoal` at the palm centre.

The grid is symmetric about the hand's midline x = 0 (nodes at multiples of
the spacing) and its z rows start at the seat height (the object resting on
the palm), so the goal's seat is a grid node.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import xarray as xr

from handeval._version import __version__
from handeval.analysis.planar_model import PlanarModel, build_planar_model
from handeval.analysis.planar_settle import CoupledResult, CoupledSettings, penetration_limit, settle_coupled
from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.field.dataset import AXES, NETCDF_ENGINE
from handeval.field.engine import STATUS_NAMES
from handeval.model.settings import EngineSettings
from handeval.region import GOAL_NAMES, PalmGoal, Region, StableGoal, acquisition_region, seat_summary
from handeval.region.superpose import grid_axis, grid_points_from_axes

# Grid spacing (m) and actuator-force levels of each named resolution.
RESOLUTIONS: dict[str, tuple[float, int]] = {
    "test": (0.02, 2),  # a few dozen points: CI
    "coarse": (0.01, 3),
    "paper": (0.005, 4),
}
# Statuses whose force is data (converged, step-capped, no-contact).
VALID_STATUS_MAX = 2


def planar_grid(design: HandDesign, object_radius: float, spacing: float) -> np.ndarray:
    """Object centres of the planar field, (n, 3) m, hand frame, y = 0.

    x covers the space between the finger bases, ``[-s, s]``, on nodes
    ``k * spacing`` (symmetric about x = 0); z runs from the seat height
    ``object_radius`` (the object on the palm) to the fingertips' rest height
    plus one object radius, on nodes ``object_radius + k * spacing``.
    """
    if not (np.isfinite(spacing) and spacing > 0):
        raise DesignError("spacing", spacing, "a positive grid spacing in m")
    s = design.fingers[0].spacing
    top = design.palm.base_height + design.finger.length + object_radius
    x = grid_axis(-s, s, spacing, 0.0)
    x = x[(x >= -s - 1e-12) & (x <= s + 1e-12)]
    z = grid_axis(object_radius, top, spacing, object_radius)
    z = z[z >= object_radius - 1e-12]
    xz = grid_points_from_axes((x, z))
    return np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]])


def _default_radius(design: HandDesign, object_radius: float | None) -> float:
    if object_radius is not None:
        if not (np.isfinite(object_radius) and object_radius > 0):
            raise DesignError("object_radius", object_radius, "a positive radius in m")
        return float(object_radius)
    if not design.object_radii:
        raise DesignError("object_radii", [], "an object radius (object_radii in the design, or --radius)")
    return float(design.object_radii[0])


def _attrs(design: HandDesign, pm: PlanarModel, object_radius: float, settings: CoupledSettings) -> dict:
    attrs: dict = {
        "design_toml": design.to_toml(),
        "design_name": design.name,
        "object_radius": float(object_radius),
        "finger": -1,
        "frame": "hand",
        "analysis": "planar coupled (Analysis I)",
        "x_gap": pm.tendon.x_gap,
        "y_gap": pm.tendon.y_gap,
        "initial_gap": pm.tendon.initial_gap,
        "travel": pm.tendon.travel,
        "levels": settings.levels,
        "max_tension_factor": settings.max_tension_factor,
        "handeval_version": __version__,
        "mujoco_version": mujoco.__version__,
    }
    option = pm.model.opt
    attrs["engine_timestep"] = float(option.timestep)
    attrs["engine_integrator"] = mujoco.mjtIntegrator(option.integrator).name
    attrs["engine_refsafe"] = not option.disableflags & int(mujoco.mjtDisableBit.mjDSBL_REFSAFE)
    for f in dataclasses.fields(settings):
        if f.name in ("levels", "max_tension_factor"):
            continue
        value = getattr(settings, f.name)
        if f.name == "penetration_limit" and value is None:
            value = penetration_limit(design)
        attrs[f"settle_{f.name}"] = value
    return {name: netcdf_attr(value) for name, value in attrs.items()}


def netcdf_attr(value: object) -> object:
    """``value`` as a netCDF attribute: booleans (Python or NumPy) as int8 0/1.

    netCDF has no boolean type (h5netcdf refuses one); every flag of the planar
    file, variable or attribute, is int8 0/1.
    """
    if isinstance(value, (bool, np.bool_)):
        return np.int8(bool(value))
    return value


def field_dataset(result: CoupledResult, positions: np.ndarray, attrs: dict, joints: list[str]) -> xr.Dataset:
    """The planar field as an :class:`xarray.Dataset` (dims point, level, axis, finger, joint).

    Variables follow the ForceField schema of docs/interfaces.md where they
    can (``points``, ``force``, ``moment``, ``contact_count``, ``status``), with
    the coupled transmission's per-point ``tension`` (point, level) and
    ``actuator_force`` (level,) instead of a per-level tension.
    """
    nj = len(joints)
    ds = xr.Dataset(
        {
            "points": (("point", "axis"), positions.copy()),
            "force": (("point", "level", "axis"), result.force),
            "moment": (("point", "level", "axis"), result.moment),
            "finger_force": (("point", "level", "finger", "axis"), result.finger_force),
            "actuator_force": (("level",), result.actuator_force.copy()),
            "tension": (("point", "level"), result.tension),
            "applied_tension": (("point", "level"), result.applied_tension),
            "gap_length": (("point", "level"), result.gap_length),
            "travel_limit": (("point", "level"), result.travel_limit.astype(np.int8)),
            "contact_count": (("point", "level"), result.contact_count.astype(np.int32)),
            "status": (("point", "level"), result.status.astype(np.int8)),
            "steps": (("point", "level"), result.steps.astype(np.int32)),
            "max_depth": (("point", "level"), result.max_depth),
            "qpos": (("point", "level", "joint"), result.qpos[:, :, :nj]),
        },
        coords={"axis": list(AXES), "level": np.arange(len(result.actuator_force)), "finger": [0, 1], "joint": joints},
        attrs=attrs,
    )
    for name, unit in (
        ("points", "m"),
        ("force", "N"),
        ("moment", "N*m"),
        ("finger_force", "N"),
        ("actuator_force", "N"),
        ("tension", "N"),
        ("applied_tension", "N"),
        ("gap_length", "m"),
        ("max_depth", "m"),
        ("qpos", "rad"),
    ):
        ds[name].attrs["units"] = unit
    ds["status"].attrs["flag_values"] = np.array(sorted(STATUS_NAMES), dtype=np.int8)
    ds["status"].attrs["flag_meanings"] = " ".join(STATUS_NAMES[k] for k in sorted(STATUS_NAMES))
    return ds


def planar_field(
    design: HandDesign,
    *,
    object_radius: float | None = None,
    spacing: float = RESOLUTIONS["coarse"][0],
    points: np.ndarray | None = None,
    settings: CoupledSettings | None = None,
    engine: EngineSettings | None = None,
) -> xr.Dataset:
    """The 2-D force field of the planar coupled hand on a disc.

    Parameters
    ----------
    design : HandDesign
        Two fingers at 0 and 180 deg, same spacing, ``transmission = "coupled"``.
    object_radius : float or None, m
        Default ``design.object_radii[0]``.
    spacing : float, m
        Grid spacing of :func:`planar_grid` (ignored when ``points`` is given).
    points : (n, 3) float or None, m
        Object centres (hand frame, y = 0) instead of the grid.
    settings : CoupledSettings or None
    engine : EngineSettings or None
        Default :data:`handeval.analysis.planar_model.PLANAR_ENGINE`.

    Returns
    -------
    xarray.Dataset
        See :func:`field_dataset`.
    """
    radius = _default_radius(design, object_radius)
    settings = settings or CoupledSettings()
    pm = build_planar_model(design, object_radius=radius, engine=engine)
    positions = planar_grid(design, radius, spacing) if points is None else np.asarray(points, dtype=float)
    result = settle_coupled(pm, positions, settings)
    joints = [pm.model.joint(j).name for j in range(pm.model.njnt)]
    return field_dataset(result, positions, _attrs(design, pm, radius, settings), joints)


def default_goal(object_radius: float, spacing: float, name: str = "stable") -> "StableGoal | PalmGoal":
    """The goal at the palm, sized for a planar grid of ``spacing`` m.

    ``"stable"`` (default): a stable rest pressed onto the palm, within half a
    radius (or one spacing) of the seat height. ``"paper"``: the paper's goal,
    within half a radius (or one spacing) of the seat point.
    """
    size = max(0.5 * object_radius, spacing)
    if name == "stable":
        return StableGoal(object_radius=object_radius, clearance=size)
    if name == "paper":
        return PalmGoal(object_radius=object_radius, radius=size, clearance=size)
    raise DesignError("goal", name, f"one of {', '.join(GOAL_NAMES)}")


def grid_spacing(field: xr.Dataset) -> float:
    """The smallest distance between distinct x (or z) values of the field's points, m."""
    steps = []
    for axis in (0, 2):
        values = np.unique(np.round(field["points"].values[:, axis], 12))
        if len(values) > 1:
            steps.append(float(np.min(np.diff(values))))
    return min(steps) if steps else float(field.attrs["object_radius"])


def planar_region(field: xr.Dataset, *, goal: "StableGoal | PalmGoal | None" = None, level: int = -1) -> Region:
    """The 2-D acquisition region of a planar field, in (x, z), palm normal +z."""
    points = field["points"].values[:, [0, 2]]
    forces = field["force"].values[:, level][:, [0, 2]]
    status = field["status"].values[:, level]
    goal = goal or default_goal(float(field.attrs["object_radius"]), grid_spacing(field))
    return acquisition_region(points, forces, goal, palm_normal=[0.0, 1.0], valid=status <= VALID_STATUS_MAX)


@dataclasses.dataclass(frozen=True, eq=False)
class PlanarAnalysis:
    """The field, the region and the goal of one planar analysis.

    Attributes
    ----------
    field : xarray.Dataset
    region : Region
        In (x, z), m.
    goal : StableGoal or PalmGoal
    regions_by_goal : dict
        The region under every goal name (:data:`handeval.region.GOAL_NAMES`).
    """

    field: xr.Dataset
    region: Region
    goal: "StableGoal | PalmGoal"
    regions_by_goal: dict = dataclasses.field(default_factory=dict)

    @property
    def area(self) -> float:
        """Area of the acquisition region, m^2."""
        return self.region.volume

    def summary(self) -> dict:
        """Counts, area (m^2) and status counts of the last level, JSON-ready."""
        status = self.field["status"].values[:, -1]
        out: dict = {"design": self.field.attrs["design_name"], "object_radius_m": self.field.attrs["object_radius"]}
        out.update({k: (float(v) if isinstance(v, float) else int(v)) for k, v in self.region.summary().items()})
        out["area_m2"] = out.pop("volume")
        out["goal_area_m2"] = out.pop("goal_volume")
        out["goal"] = "stable" if isinstance(self.goal, StableGoal) else "paper"
        for name, region in self.regions_by_goal.items():
            out[f"area_{name}_m2"] = float(region.volume)
        if "stable" in self.regions_by_goal and "paper" in self.regions_by_goal:
            out["seat"] = seat_summary(self.regions_by_goal["stable"], self.regions_by_goal["paper"].goal)["text"]
        out["n_points"] = int(len(status))
        out["status_counts"] = {STATUS_NAMES[k]: int((status == k).sum()) for k in sorted(STATUS_NAMES)}
        out["travel_limit_points"] = int(self.field["travel_limit"].values[:, -1].sum())
        out["actuator_force_N"] = float(self.field["actuator_force"].values[-1])
        return out


def planar_analysis(
    design: HandDesign,
    *,
    object_radius: float | None = None,
    spacing: float = RESOLUTIONS["coarse"][0],
    settings: CoupledSettings | None = None,
    goal: "str | StableGoal | PalmGoal" = "stable",
) -> PlanarAnalysis:
    """Field, region and area of the planar coupled hand (see :func:`planar_field`).

    ``goal``: a goal name ("stable", the default, or "paper"; sized by
    :func:`default_goal`) or a goal object. The regions under both named goals
    are kept in ``regions_by_goal``.
    """
    field = planar_field(design, object_radius=object_radius, spacing=spacing, settings=settings)
    radius = float(field.attrs["object_radius"])
    by_goal = {name: planar_region(field, goal=default_goal(radius, spacing, name)) for name in GOAL_NAMES}
    if isinstance(goal, str):
        chosen = default_goal(radius, spacing, goal)
        return PlanarAnalysis(field=field, region=by_goal[goal], goal=chosen, regions_by_goal=by_goal)
    return PlanarAnalysis(field=field, region=planar_region(field, goal=goal), goal=goal, regions_by_goal=by_goal)


def save_planar(analysis: PlanarAnalysis, folder: str | Path) -> dict[str, Path]:
    """Write the data: ``planar_field.nc`` (all levels), ``planar_field.csv``
    (last level, one row per point), ``planar_region.csv`` (one row per
    triangle) and ``planar_summary.json``. Returns the paths by kind."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {
        "netcdf": folder / "planar_field.nc",
        "csv": folder / "planar_field.csv",
        "region_csv": folder / "planar_region.csv",
        "summary": folder / "planar_summary.json",
    }
    analysis.field.to_netcdf(paths["netcdf"], engine=NETCDF_ENGINE, mode="w")
    ds = analysis.field
    pts, force = ds["points"].values, ds["force"].values[:, -1]
    columns = {
        "x_m": pts[:, 0],
        "z_m": pts[:, 2],
        "force_x_N": force[:, 0],
        "force_z_N": force[:, 2],
        "tension_N": ds["tension"].values[:, -1],
        "gap_length_m": ds["gap_length"].values[:, -1],
        "travel_limit": ds["travel_limit"].values[:, -1],
        "status": ds["status"].values[:, -1],
    }
    _write_csv(paths["csv"], columns)
    region = analysis.region
    centroids = region.centroids
    _write_csv(
        paths["region_csv"],
        {
            "centroid_x_m": centroids[:, 0],
            "centroid_z_m": centroids[:, 1],
            "force_x_N": region.element_force[:, 0],
            "force_z_N": region.element_force[:, 1],
            "area_m2": region.element_volume,
            "successor": region.successor,
            "reaches_goal": region.reaches_goal.astype(int),
            "goal": region.goal.astype(int),
            "excluded": region.excluded.astype(int),
        },
    )
    paths["summary"].write_text(json.dumps(analysis.summary(), indent=2) + "\n")
    return paths


def _write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    names = list(columns)
    rows = zip(*(np.asarray(columns[n]) for n in names))
    lines = [",".join(names)]
    for row in rows:
        lines.append(",".join(repr(float(v)) if isinstance(v, np.floating) else str(v) for v in row))
    path.write_text("\n".join(lines) + "\n")
