"""Velocity-obstacle collision risk for static obstacles: eqs. (19)-(23), (25).

Conflict position (ConfP). The paper draws it as a ship-domain ellipse around the obstacle
(ref. [53]) without giving its size. Ours: the Minkowski sum of the obstacle and a disc of radius
``margin`` = hull half-diagonal sqrt(L^2+B^2)/2 + ``domain_margin_m``, approximated by an ellipse
in the obstacle frame -- semi-axes R + margin for a circle of radius R; sqrt(2) l/2 + margin and
sqrt(2) w/2 + margin for an l x w rectangle (the smallest ellipse through its corners, grown by
the margin). While the ship's reference point stays outside the ConfP no point of its hull can
touch the obstacle.

Cone (eqs. 22-23). With P the vector from the ship to the ConfP centre and e the ConfP
half-width perpendicular to P (the support distance of the ellipse, exact for a circle),

    alpha = arcsin(e / |P|),   P_left = R(-alpha + pi/2) P/|P|,   P_right = R(alpha - pi/2) P/|P|

and v is in the VO (eq. 21) when v . P_left >= 0 and v . P_right >= 0, with v != 0. R(theta)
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


def cone(domain: ConflictDomain, x: float, y: float):
    """(alpha rad, P_left, P_right) of eqs. (22)-(23) for a ship at (x, y)."""
    px, py = domain.center_m[0] - x, domain.center_m[1] - y
    dist = math.hypot(px, py)
    if dist == 0.0:
        return math.pi / 2, (0.0, 0.0), (0.0, 0.0)
    ux, uy = px / dist, py / dist
    e = domain.half_width(-uy, ux)
    alpha = math.pi / 2 if e >= dist else math.asin(e / dist)  # eq. (23)
    return alpha, rot(-alpha + math.pi / 2, ux, uy), rot(alpha - math.pi / 2, ux, uy)  # eq. (22)


def in_velocity_obstacle(domain: ConflictDomain, x: float, y: float, vx: float, vy: float) -> bool:
    """Eq. (21): is the velocity (vx, vy) (m/s) inside the VO cone of ``domain``?"""
    if vx == 0.0 and vy == 0.0:
        return False
    alpha, (lx, ly), (rx, ry) = cone(domain, x, y)
    if lx == 0.0 and ly == 0.0:
        return True
    return vx * lx + vy * ly >= 0.0 and vx * rx + vy * ry >= 0.0
