"""Planar geometry in the North-East frame: angles, hull outline, obstacle distances.

All functions are vectorised over poses (time-major arrays) so that clearance over a whole
run is one numpy expression.
"""
from __future__ import annotations

import math

import numpy as np
import shapely


def wrap_angle(a):
    """Wrap an angle (rad) to [-pi, pi)."""
    if isinstance(a, float):
        return (a + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def rotation(angle: float) -> np.ndarray:
    """R(angle) of eq. (2)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def rectangle_corners(cx, cy, heading, length, width) -> np.ndarray:
    """Corners (..., 4, 2) of rectangles centred at (cx, cy), long axis along ``heading``."""
    cx, cy, heading = np.broadcast_arrays(np.asarray(cx, float), np.asarray(cy, float),
                                          np.asarray(heading, float))
    hl, hw = 0.5 * length, 0.5 * width
    local = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    xs = cx[..., None] + c * local[:, 0] - s * local[:, 1]
    ys = cy[..., None] + s * local[:, 0] + c * local[:, 1]
    return np.stack([xs, ys], axis=-1)


def point_rectangle_distance(px, py, cx, cy, heading, length, width):
    """Signed distance from points to a rectangle (negative inside), vectorised over points."""
    dx, dy = np.asarray(px, float) - cx, np.asarray(py, float) - cy
    c, s = math.cos(heading), math.sin(heading)
    lx, ly = np.abs(c * dx + s * dy) - 0.5 * length, np.abs(-s * dx + c * dy) - 0.5 * width
    outside = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
    inside = np.minimum(np.maximum(lx, ly), 0.0)
    return outside + inside


def _segment_point_distance(ax, ay, bx, by, px, py):
    abx, aby = bx - ax, by - ay
    denom = abx * abx + aby * aby
    t = np.clip(((px - ax) * abx + (py - ay) * aby) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    return np.hypot(ax + t * abx - px, ay + t * aby - py)


def _polygons_overlap(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Separating-axis test for convex quads, vectorised: p, q (..., 4, 2) -> bool (...)."""
    overlap = np.ones(np.broadcast_shapes(p.shape[:-2], q.shape[:-2]), dtype=bool)
    for poly in (p, q):
        edges = np.roll(poly, -1, axis=-2) - poly
        normals = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)  # (..., 4, 2)
        for k in range(4):
            n = normals[..., k, :][..., None, :]
            pp = np.sum(p * n, axis=-1)
            qq = np.sum(q * n, axis=-1)
            separated = (pp.max(-1) < qq.min(-1)) | (qq.max(-1) < pp.min(-1))
            overlap &= ~separated
    return overlap


def rectangle_rectangle_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distance between convex quads (..., 4, 2); 0 where they overlap."""
    p, q = np.broadcast_arrays(p, q)
    best = None
    for a, b in ((p, q), (q, p)):
        ax, ay = a[..., :, 0], a[..., :, 1]
        bx, by = np.roll(a, -1, axis=-2)[..., :, 0], np.roll(a, -1, axis=-2)[..., :, 1]
        for k in range(4):
            px, py = b[..., k, 0][..., None], b[..., k, 1][..., None]
            d = _segment_point_distance(ax, ay, bx, by, px, py).min(-1)
            best = d if best is None else np.minimum(best, d)
    return np.where(_polygons_overlap(p, q), 0.0, best)


def hull_circle_clearance(x, y, psi, length, beam, cx, cy, radius):
    """Clearance (m) from the hull rectangle at poses (x, y, psi) to a circle; <= 0 touching."""
    x, y, psi = (np.asarray(a, float) for a in (x, y, psi))
    dx, dy = cx - x, cy - y
    c, s = np.cos(psi), np.sin(psi)
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    ex = np.maximum(np.abs(lx) - 0.5 * length, 0.0)
    ey = np.maximum(np.abs(ly) - 0.5 * beam, 0.0)
    return np.hypot(ex, ey) - radius


def hull_rectangle_clearance(x, y, psi, length, beam, cx, cy, orientation, size_l, size_w):
    """Clearance (m) from the hull rectangle to an oriented rectangle; 0 when touching."""
    hull = rectangle_corners(x, y, psi, length, beam)
    obst = rectangle_corners(cx, cy, orientation, size_l, size_w)
    return rectangle_rectangle_distance(hull, np.broadcast_to(obst, hull.shape))


def hull_polygon_clearance(x, y, psi, length, beam, polygon, offset_x=0.0, offset_y=0.0):
    """Clearance (m) from the hull rectangle at poses to a (possibly moving) polygon; 0 touching.

    ``polygon`` is a shapely Polygon at its t = 0 position; ``offset_x``, ``offset_y`` (m, scalars
    or arrays like ``x``) translate it at each pose. The hull is moved into the polygon's frame
    instead, so one vectorised shapely call covers the whole run.
    """
    x, y, psi = (np.asarray(a, float) for a in (x, y, psi))
    corners = rectangle_corners(x - offset_x, y - offset_y, psi, length, beam)
    flat = corners.reshape(-1, 4, 2)
    finite = np.isfinite(flat).all(axis=(1, 2))
    out = np.full(len(flat), np.nan)
    if finite.any():   # a pose that is not finite (a diverged run) has no clearance: NaN, as the others give
        out[finite] = shapely.distance(shapely.polygons(flat[finite]), polygon)
    return out.reshape(corners.shape[:-2])


def validated_polygon(vertices, where: str):
    """A shapely Polygon from ``[[x, y], ...]`` (m): >= 3 finite vertices, simple, area > 0.

    Raises ValueError naming ``where`` and the rule that failed.
    """
    pts = np.asarray(vertices, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise ValueError(f"{where}: expected at least 3 [x, y] vertices, got {len(pts)}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{where}: every vertex must be finite")
    poly = shapely.Polygon(pts)
    if not poly.is_valid or not poly.is_simple:
        raise ValueError(f"{where}: the polygon is not simple ({shapely.is_valid_reason(poly)}); "
                         "edges may not cross or touch")
    if not poly.area > 1e-9:
        raise ValueError(f"{where}: the polygon has zero area ({poly.area!r} m^2); allowed: area > 0")
    return poly


def minimum_enclosing_ellipse(points, tol: float = 1e-7, max_iter: int = 2000):
    """Minimum-area ellipse around 2-D points: (centre, semi_major, semi_minor, orientation_rad).

    Khachiyan's algorithm as analysed by Todd and Yildirim (2007, Discrete Applied Mathematics
    155, "On Khachiyan's algorithm for the computation of minimum-volume enclosing ellipsoids").
    The result is grown by the last iteration's residual so that every point lies inside.
    ``orientation_rad`` is the direction of the semi-major axis in the North-East frame.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    q = np.hstack([p, np.ones((n, 1))]).T            # (3, n)
    u = np.full(n, 1.0 / n)
    for _ in range(max_iter):
        x = q @ (u[:, None] * q.T)
        m = np.einsum("ij,ji->i", q.T, np.linalg.solve(x, q))
        j = int(np.argmax(m))
        step = (m[j] - 3.0) / (3.0 * (m[j] - 1.0))
        new = (1.0 - step) * u
        new[j] += step
        done = np.linalg.norm(new - u) < tol
        u = new
        if done:
            break
    c = p.T @ u
    cov = (p - c).T @ (u[:, None] * (p - c))
    a_mat = np.linalg.inv(cov) / 2.0                  # ellipse (z - c)^T A (z - c) <= 1
    worst = np.max(np.einsum("ij,jk,ik->i", p - c, a_mat, p - c))
    a_mat = a_mat / max(worst, 1.0)                   # every point inside
    evals, evecs = np.linalg.eigh(a_mat)              # ascending: the first is the long axis
    semi = 1.0 / np.sqrt(evals)
    major = evecs[:, 0]
    return (float(c[0]), float(c[1])), float(semi[0]), float(semi[1]), math.atan2(major[1], major[0])


def disc_sum_points(points, radius: float, n_arc: int = 32) -> np.ndarray:
    """Vertices of a convex polygon containing the Minkowski sum of ``points``' hull and a disc.

    Each point is surrounded by a regular ``n_arc``-gon circumscribing the disc (radius
    ``radius / cos(pi / n_arc)``, a face normal to each axis), so the hull of the result contains
    the exact sum and is exact on the faces of a rectangle.
    """
    p = np.asarray(points, dtype=float)
    if radius <= 0.0:
        return p
    ang = 2.0 * np.pi * (np.arange(n_arc) + 0.5) / n_arc     # faces (not corners) on the axes
    ring = (radius / math.cos(math.pi / n_arc)) * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return (p[:, None, :] + ring[None, :, :]).reshape(-1, 2)


def route_pose(route, speed: float, t):
    """Position and course on a polyline ``route`` (n, 2) followed at ``speed`` from t = 0.

    Past the last waypoint the course of the last leg is kept (a target ship does not stop).
    Returns (x, y, course_rad) arrays shaped like ``t``.
    """
    route = np.asarray(route, dtype=float)
    legs = np.diff(route, axis=0)
    lengths = np.hypot(legs[:, 0], legs[:, 1])
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    s = speed * np.asarray(t, dtype=float)
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(legs) - 1)
    along = s - starts[k]
    ux, uy = legs[k, 0] / lengths[k], legs[k, 1] / lengths[k]
    return route[k, 0] + along * ux, route[k, 1] + along * uy, np.arctan2(uy, ux)
