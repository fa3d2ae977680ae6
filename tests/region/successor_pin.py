"""Small meshes whose successors are pinned to stored output (tests/region/data/successor_pin.npz).

The pinned arrays were computed by the successor rule of commit 7c3ef91 (the
first exact-streamline implementation, before its speed work) by running this
file: ``python tests/region/successor_pin.py`` rewrites the data file from the
code as it is now, so rerun it only when a change of the rule's results is
intended. Each case covers part of the rule: walls and held elements (palm
grid), flat elements (Qhull on a grid), excluded points and sinks (Sobol
points), 2-D, short look-aheads and the paper's one-crossing rule.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from handeval.region import PalmGoal, Triangulation, acquisition_region, lattice_points, scattered_points

DATA = Path(__file__).resolve().parent / "data" / "successor_pin.npz"
OBJECT_RADIUS = 0.04  # m


def _palm_case(rng: np.random.Generator):
    h = 0.005
    ax = np.arange(-0.03, 0.03 + h / 2, h)
    pts = lattice_points(ax, ax, np.arange(OBJECT_RADIUS - h, 0.08 + h / 2, h))
    rho = np.linalg.norm(pts[:, :2], axis=1)
    force = np.zeros_like(pts)
    force[:, :2] = -0.3 * pts[:, :2] / np.maximum(rho, 1e-12)[:, None]
    force[:, 2] = -1.0
    force += 0.2 * rng.standard_normal(pts.shape)
    valid = (pts[:, 2] >= OBJECT_RADIUS - 1e-12) & (rng.random(len(pts)) > 0.03)
    return Triangulation(pts), force, valid, {}


def _qhull_grid_case(rng: np.random.Generator):
    ax = np.linspace(-0.03, 0.03, 8)
    pts = lattice_points(ax, ax, ax + 0.06)
    force = np.tile([0.1, -0.05, -1.0], (len(pts), 1)) + 0.3 * rng.standard_normal(pts.shape)
    return Triangulation(pts, method="delaunay"), force, np.ones(len(pts), dtype=bool), {}


def _sobol_case(rng: np.random.Generator, **options):
    box = [[-0.04, 0.04], [-0.04, 0.04], [OBJECT_RADIUS, 0.1]]
    bulk = scattered_points(box, 900, seed=11, corners=True)
    floor = np.column_stack([scattered_points(box[:2], 120, seed=12), np.full(120, OBJECT_RADIUS)])
    pts = np.concatenate([bulk, floor])
    centre = np.array([0.0, 0.0, OBJECT_RADIUS])
    force = -(pts - centre) + 0.02 * rng.standard_normal(pts.shape)
    force[rng.random(len(pts)) < 0.05] = 0.0
    valid = rng.random(len(pts)) > 0.04
    return Triangulation(pts), force, valid, options


def _planar_case(rng: np.random.Generator):
    pts = scattered_points([[-0.05, 0.05], [OBJECT_RADIUS, 0.12]], 600, seed=13, corners=True)
    c = pts - np.array([0.0, OBJECT_RADIUS])
    force = np.column_stack([-c[:, 1] - 0.3 * c[:, 0], c[:, 0] - 0.5 * c[:, 1]])
    force += 0.005 * rng.standard_normal(pts.shape)
    valid = rng.random(len(pts)) > 0.03
    return Triangulation(pts), force, valid, {}


CASES = {
    "palm_grid": lambda rng: _palm_case(rng),
    "qhull_grid_flat": lambda rng: _qhull_grid_case(rng),
    "sobol": lambda rng: _sobol_case(rng),
    "sobol_lookahead5": lambda rng: _sobol_case(rng, lookahead=5),
    "sobol_paper_rule": lambda rng: _sobol_case(rng, lookahead=1, slide=False),
    "planar": lambda rng: _planar_case(rng),
}


def case_region(name: str):
    """The region of one pinned case and the SHA-256 of its inputs (points, forces, valid)."""
    tri, force, valid, options = CASES[name](np.random.default_rng(sum(map(ord, name))))
    goal = PalmGoal(OBJECT_RADIUS, radius=0.012, clearance=0.006)
    reg = acquisition_region(None, force, goal, valid=valid, triangulation=tri, **options)
    digest = hashlib.sha256()
    for arr in (tri.points, tri.simplices, force, valid):
        digest.update(np.ascontiguousarray(arr).tobytes())
    return reg, digest.hexdigest()


def write_pin(path: Path = DATA) -> None:
    """Recompute every case and store successor, exits, held and the input digests."""
    out = {}
    for name in CASES:
        reg, digest = case_region(name)
        out[f"{name}/successor"] = reg.successor
        out[f"{name}/exits"] = reg.exits
        out[f"{name}/held"] = reg.held
        out[f"{name}/inputs_sha256"] = np.array(digest)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **out)


if __name__ == "__main__":
    write_pin()
    with np.load(DATA) as data:
        for name in CASES:
            s = data[f"{name}/successor"]
            print(f"{name:18s} {len(s):6d} elements, {int((s >= 0).sum()):6d} successors, "
                  f"{int(data[f'{name}/exits'].sum()):5d} exits, {int(data[f'{name}/held'].sum()):5d} held")
