"""Hull-outline clearance against hand-computed distances."""
import math

import numpy as np
import pytest

from shipgnc.core.geometry import (hull_circle_clearance, hull_rectangle_clearance, point_rectangle_distance,
                               rectangle_corners, wrap_angle)

L, B = 2.58, 0.43


def test_circle_ahead_abeam_and_diagonal():
    # ship at origin heading north; circle r = 1 at 5 m ahead: 5 - L/2 - 1
    assert hull_circle_clearance(0.0, 0.0, 0.0, L, B, 5.0, 0.0, 1.0) == pytest.approx(5 - L / 2 - 1)
    # abeam to starboard at 3 m: 3 - B/2 - 1
    assert hull_circle_clearance(0.0, 0.0, 0.0, L, B, 0.0, 3.0, 1.0) == pytest.approx(3 - B / 2 - 1)
    # heading east (90 deg): the same circle 3 m east is now ahead
    assert hull_circle_clearance(0.0, 0.0, math.pi / 2, L, B, 0.0, 3.0, 1.0) == pytest.approx(3 - L / 2 - 1)
    # off the bow corner: distance from corner (L/2, B/2) to centre (3, 2) minus r
    d = math.hypot(3 - L / 2, 2 - B / 2) - 0.5
    assert hull_circle_clearance(0.0, 0.0, 0.0, L, B, 3.0, 2.0, 0.5) == pytest.approx(d)
    # touching / overlapping is <= 0
    assert hull_circle_clearance(0.0, 0.0, 0.0, L, B, 1.5, 0.0, 0.3) < 0.0


def test_rectangle_clearance_and_overlap():
    # obstacle 2 x 1 m centred 5 m ahead, unrotated: gap = 5 - L/2 - 1
    assert hull_rectangle_clearance(0.0, 0.0, 0.0, L, B, 5.0, 0.0, 0.0, 2.0, 1.0) == pytest.approx(5 - L / 2 - 1)
    # rotated 90 deg: its 2 m side now spans east-west, gap = 5 - L/2 - 0.5
    assert hull_rectangle_clearance(0.0, 0.0, 0.0, L, B, 5.0, 0.0, math.pi / 2, 2.0, 1.0) == pytest.approx(5 - L / 2 - 0.5)
    # overlapping gives exactly 0
    assert hull_rectangle_clearance(0.0, 0.0, 0.3, L, B, 0.5, 0.1, 1.0, 2.0, 1.0) == 0.0
    # vectorised over poses
    xs = np.array([0.0, 1.0, 2.0])
    gaps = hull_rectangle_clearance(xs, np.zeros(3), np.zeros(3), L, B, 5.0, 0.0, 0.0, 2.0, 1.0)
    assert gaps == pytest.approx(5 - L / 2 - 1 - xs)


def test_point_rectangle_signed_distance_and_corners():
    assert point_rectangle_distance(0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 1.0) == pytest.approx(-0.5)
    assert point_rectangle_distance(3.0, 0.0, 0.0, 0.0, 0.0, 2.0, 1.0) == pytest.approx(2.0)
    corners = rectangle_corners(1.0, 2.0, math.pi / 2, 2.0, 1.0)
    assert sorted(map(tuple, np.round(corners, 12))) == sorted([(0.5, 3.0), (1.5, 3.0), (1.5, 1.0), (0.5, 1.0)])
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)


def test_polygon_clearance_of_poses_that_are_not_finite_is_nan_not_an_error():
    """A diverged run's last row (NaN or inf) meets a polygon obstacle in the simulator's
    clearance: GEOS refused the ring ("Points of LinearRing do not form a closed linestring")
    and the run raised instead of being reported as diverged. Such poses give NaN; the finite
    ones the hand-computed distance (a 2 x 1 m hull at x = 5 m, heading north, to the unit
    square at the origin: 5 - 1 - 1 = 3 m)."""
    import shapely

    from shipgnc.core.geometry import hull_polygon_clearance
    square = shapely.Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1)])
    x = np.array([5.0, np.nan, np.inf, 5.0])
    y = np.array([0.0, 0.0, 0.0, np.nan])
    c = hull_polygon_clearance(x, y, np.zeros(4), 2.0, 1.0, square)
    assert c[0] == pytest.approx(3.0) and np.isnan(c[1:]).all()
