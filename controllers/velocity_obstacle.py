"""Velocity-obstacle collision risk for static obstacles: eqs. (19)-(23), (25).

Conflict position (ConfP). The paper draws it as a ship-domain ellipse around the obstacle
(ref. [53]) without giving its size. Ours: the Minkowski sum of the obstacle and a disc of radius
``margin`` = hull half-diagonal sqrt(L^2+B^2)/2 + ``domain_margin_m``, approximated by an ellipse
in the obstacle frame -- semi-axes R + margin for a circle of radius R; sqrt(2) l/2 + margin and
sqrt(2) w/2 + margin for an l x w rectangle (the smallest ellipse through its corners, grown by
the margin). While the ship's reference point stays outside the ConfP no point of its hull can
touch the obstacle.

Cone (eqs. 22-23). With P the vector from the ship to the ConfP centre,

    alpha = arcsin(e / |P|),   P_left = R(-alpha + pi/2) P/|P|,   P_right = R(alpha - pi/2) P/|P|

and v is in the VO (eq. 21) when v . P_left >= 0 and v . P_right >= 0, with v != 0. For a
circular ConfP this is exact. For an ellipse the tangent cone is not symmetric about P and
arcsin(e/|P|) with any single e is wrong on one side (seen along its long axis it is too narrow),
so we use the exact tangent half-angles alpha_left, alpha_right of the ellipse in eq. (22), one for
each edge (:func:`cone_edges`). R(theta)
is eq. (2) in the North-East frame, so a positive theta turns to starboard: P_left is the
inward normal of the port edge of the cone. Inside the ConfP (|P| <= e) alpha = pi/2 and any
velocity with a component toward the centre is in the VO.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ConflictDomain:
    """ConfP ellipse: centre (m), semi-axes along / across ``orientation_rad`` (m)."""

    center_m: tuple[float, float]
    semi_major_m: float
    semi_minor_m: float
    orientation_rad: float

    @classmethod
    def around(cls, obstacle, margin_m: float) -> "ConflictDomain":
        if obstacle.shape == "circle":
            r = obstacle.radius_m + margin_m
            return cls(tuple(obstacle.center_m), r, r, 0.0)
        lx, ly = obstacle.size_m
        return cls(tuple(obstacle.center_m), math.sqrt(2) * lx / 2 + margin_m,
                   math.sqrt(2) * ly / 2 + margin_m, obstacle.orientation_rad)

    def half_width(self, nx: float, ny: float) -> float:
        """Support distance of the ellipse along unit vector (nx, ny) (m)."""
        c, s = math.cos(self.orientation_rad), math.sin(self.orientation_rad)
        along, across = c * nx + s * ny, -s * nx + c * ny
        return math.hypot(self.semi_major_m * along, self.semi_minor_m * across)

    def contains(self, x: float, y: float) -> bool:
        c, s = math.cos(self.orientation_rad), math.sin(self.orientation_rad)
        dx, dy = x - self.center_m[0], y - self.center_m[1]
        a, b = (c * dx + s * dy) / self.semi_major_m, (-s * dx + c * dy) / self.semi_minor_m
        return a * a + b * b <= 1.0


def rot(theta: float, vx: float, vy: float) -> tuple[float, float]:
    """R(theta) (vx, vy), eq. (2)."""
    c, s = math.cos(theta), math.sin(theta)
    return c * vx - s * vy, s * vx + c * vy


def cone_edges(domain: ConflictDomain, x: float, y: float) -> tuple[float, float, float]:
    """(bearing of the ConfP centre, alpha_left, alpha_right) of the exact tangent cone (rad).

    The ellipse is the affine image of a unit circle, and affine maps keep tangency: the tangent
    points from the ship are mapped from those of the unit circle, so the edges are exact for any
    ellipse (for a circle alpha_left = alpha_right = arcsin(R/|P|), eq. 23). Inside the ConfP
    both half-angles are pi/2.
    """
    cx, cy = domain.center_m
    base = math.atan2(cy - y, cx - x)
    c, s = math.cos(domain.orientation_rad), math.sin(domain.orientation_rad)
    wx, wy = x - cx, y - cy
    px, py = (c * wx + s * wy) / domain.semi_major_m, (-s * wx + c * wy) / domain.semi_minor_m
    rho = math.hypot(px, py)
    if rho <= 1.0:
        return base, math.pi / 2, math.pi / 2
    theta0, spread = math.atan2(py, px), math.acos(1.0 / rho)
    halves = []
    for t in (theta0 + spread, theta0 - spread):
        qa, qb = domain.semi_major_m * math.cos(t), domain.semi_minor_m * math.sin(t)
        qx, qy = cx + c * qa - s * qb, cy + s * qa + c * qb
        halves.append(math.remainder(math.atan2(qy - y, qx - x) - base, 2 * math.pi))
    lo, hi = min(halves), max(halves)
    return base, -lo, hi   # port edge at base - alpha_left, starboard edge at base + alpha_right


def cone(domain: ConflictDomain, x: float, y: float):
    """(alpha, P_left, P_right) of eqs. (22)-(23) for a ship at (x, y).

    ``alpha`` is (alpha_left, alpha_right) of :func:`cone_edges`; for a circle both equal
    arcsin(e/|P|) and the normals are exactly eq. (22): P_left = R(-alpha + pi/2) P/|P|,
    P_right = R(alpha - pi/2) P/|P|.
    """
    base, a_left, a_right = cone_edges(domain, x, y)
    ux, uy = math.cos(base), math.sin(base)
    return (a_left, a_right), rot(-a_left + math.pi / 2, ux, uy), rot(a_right - math.pi / 2, ux, uy)


def in_velocity_obstacle(domain: ConflictDomain, x: float, y: float, vx: float, vy: float) -> bool:
    """Eq. (21): is the velocity (vx, vy) (m/s) inside the VO cone of ``domain``?"""
    if vx == 0.0 and vy == 0.0:
        return False
    _, (lx, ly), (rx, ry) = cone(domain, x, y)
    return vx * lx + vy * ly >= 0.0 and vx * rx + vy * ry >= 0.0
