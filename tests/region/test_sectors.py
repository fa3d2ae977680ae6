"""Sector volumes about the palm axis: the grid artefact and scattered points (issue 4)."""

from __future__ import annotations

import numpy as np
import pytest
from region_fields import GOAL_RADIUS, OBJECT_RADIUS, scatter_box, seat, sink_field, sink_grid
from tolerances import REGION_SECTOR_SPREAD

from handeval.design import DesignError
from handeval.region import PalmGoal, acquisition_region, sector_volumes

GOAL = PalmGoal(OBJECT_RADIUS, radius=GOAL_RADIUS, clearance=GOAL_RADIUS)


def test_scattered_points_bring_the_sector_spread_under_2_percent():
    pts = scatter_box(3, 5000, seed=3)
    reg = acquisition_region(pts, sink_field(pts), GOAL)
    sectors = sector_volumes(reg, 3)
    assert sectors.volumes.sum() == pytest.approx(reg.volume, rel=1e-12)
    assert sectors.counts.sum() == reg.count
    assert sectors.spread < REGION_SECTOR_SPREAD
    # The grid's spread at the same point budget, for the record (bench/region.py prints both).
    grid = sink_grid(3, 7)
    grid_spread = sector_volumes(acquisition_region(grid, sink_field(grid), GOAL), 3).spread
    assert np.isfinite(grid_spread)


def test_sectors_locate_an_off_axis_region():
    """A sink at 60 deg about the palm axis lands in sector 0 of [0, 120) deg, none elsewhere."""
    pts = sink_grid(3, 6, margin=10)
    centre = seat(3) + 0.03 * np.array([np.cos(np.pi / 3), np.sin(np.pi / 3), 0.0])
    force = sink_field(pts, radius=0.012, center=centre)
    goal = np.linalg.norm(pts - centre, axis=1) <= 0.009
    reg = acquisition_region(pts, force, goal)
    assert reg.count > reg.goal_count > 0
    s = sector_volumes(reg, 3)
    assert s.volumes[0] == pytest.approx(reg.volume) and s.volumes[1] == 0 and s.volumes[2] == 0
    shifted = sector_volumes(reg, 3, start_angle=np.pi / 2)  # [90, 210), [210, 330), [330, 90): 60 deg is last
    assert shifted.volumes[2] == pytest.approx(reg.volume)
    assert s.spread == pytest.approx(3.0)
    flipped = sector_volumes(reg, 3, axis=[0, 0, -1])  # angles run the other way: 60 deg -> 300 deg
    assert flipped.volumes[2] == pytest.approx(reg.volume)


def test_sectors_in_2d_and_bad_input():
    pts = sink_grid(2, 10)
    reg = acquisition_region(pts, sink_field(pts), GOAL)
    s = sector_volumes(reg, 2, center=seat(2), start_angle=np.pi / 2)  # left and right halves
    # The 2-D Kuhn mesh and the sink are both point-symmetric about the seat (a grid point).
    assert s.spread < 1e-9
    with pytest.raises(DesignError, match="n_sectors"):
        sector_volumes(reg, 0)
