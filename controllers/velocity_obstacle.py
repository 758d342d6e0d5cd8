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

import functools
import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.geometry

from shipgnc.core.geometry import disc_sum_points, minimum_enclosing_ellipse


@dataclass(frozen=True)
class ConflictDomain:
    """ConfP ellipse: centre (m), semi-axes along / across ``orientation_rad`` (m)."""

    center_m: tuple[float, float]
    semi_major_m: float
    semi_minor_m: float
    orientation_rad: float

    @classmethod
    def around(cls, obstacle, margin_m: float, t: float = 0.0, exact: bool = True) -> "ConflictDomain":
        """The ConfP of ``obstacle`` grown by ``margin_m`` (m), at its pose at time ``t`` (s).

        ``exact`` (default): an ellipse that contains the Minkowski sum of the obstacle and the
        disc of radius ``margin_m`` (circle: R + margin; otherwise the minimum-area ellipse
        around the outline's vertices each surrounded by the disc, :func:`local_domain`).
        ``exact=False``: the earlier rectangle rule (the ellipse through the corners, semi-axes
        grown by the margin), which does not contain the grown rectangle when it is elongated;
        kept for the literal variant.
        """
        local = local_domain(obstacle, float(margin_m), bool(exact))
        x, y, g = (float(v) for v in obstacle.pose(t))
        return local.placed(x, y, g)

    def placed(self, x: float, y: float, orientation: float) -> "ConflictDomain":
        """This domain, given in an obstacle's frame, moved to the obstacle pose (x, y, orientation)."""
        c, s = math.cos(orientation), math.sin(orientation)
        ox, oy = self.center_m
        return ConflictDomain((x + c * ox - s * oy, y + s * ox + c * oy), self.semi_major_m, self.semi_minor_m,
                              self.orientation_rad + orientation)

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


@dataclass(frozen=True)
class PolygonDomain:
    """ConfP as a convex polygon: the obstacle's convex hull grown by the margin (m).

    ``vertices_m`` (n, 2) counter-clockwise in the (x north, y east) plane; ``center_m`` the
    obstacle's reference point. Exact up to the polygonal arcs, which circumscribe the margin
    disc, so the ConfP contains the grown obstacle; a thin wall gets a thin ConfP (an ellipse
    around it would reach sqrt(2) times further across it).
    """

    center_m: tuple[float, float]
    vertices_m: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices_m, dtype=float)
        e = np.roll(v, -1, axis=0) - v
        normals = np.stack([e[:, 1], -e[:, 0]], axis=1)          # outward for counter-clockwise
        normals /= np.hypot(normals[:, 0], normals[:, 1])[:, None]
        d = v - np.asarray(self.center_m)
        # derived arrays, cached (the dataclass stays frozen and compares by its fields)
        object.__setattr__(self, "_v", v)
        object.__setattr__(self, "_n", normals)
        object.__setattr__(self, "_c", np.sum(normals * v, axis=1))
        object.__setattr__(self, "_n_list", normals.tolist())
        object.__setattr__(self, "_c_list", self._c.tolist())
        object.__setattr__(self, "_reach", float(np.max(np.hypot(d[:, 0], d[:, 1]))))

    @property
    def semi_major_m(self) -> float:
        """Largest distance from the centre to the ConfP boundary (m)."""
        return self._reach

    def placed(self, x: float, y: float, orientation: float) -> "PolygonDomain":
        """This domain, given in an obstacle's frame, moved to the obstacle pose (x, y, orientation)."""
        c, s = math.cos(orientation), math.sin(orientation)
        v = self._v
        ox, oy = self.center_m
        px, py = x + c * v[:, 0] - s * v[:, 1], y + s * v[:, 0] + c * v[:, 1]
        return PolygonDomain((x + c * ox - s * oy, y + s * ox + c * oy), tuple(zip(px.tolist(), py.tolist())))

    def _edges(self):
        return self._n, self._c

    def contains(self, x: float, y: float) -> bool:
        """Is (x, y) inside the ConfP (boundary included)?"""
        return all(nx * x + ny * y <= c for (nx, ny), c in zip(self._n_list, self._c_list))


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
    if isinstance(domain, PolygonDomain):
        if domain.contains(x, y):
            return base, math.pi / 2, math.pi / 2
        rel = [math.remainder(math.atan2(vy - y, vx - x) - base, 2 * math.pi) for vx, vy in domain.vertices_m]
        return base, -min(rel), max(rel)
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
    return in_cone(cone_edges(domain, x, y), vx, vy)


def in_cone(edges: tuple[float, float, float], vx: float, vy: float) -> bool:
    """Eq. (21) on precomputed :func:`cone_edges` ``(base, alpha_left, alpha_right)`` (rad).

    The same test as P_left . v >= 0 and P_right . v >= 0 of eq. (22), written with the normals
    R(-alpha_left + pi/2) u and R(alpha_right - pi/2) u of the centre direction u.
    """
    if vx == 0.0 and vy == 0.0:
        return False
    base, a_left, a_right = edges
    ux, uy = math.cos(base), math.sin(base)
    lx, ly = rot(-a_left + math.pi / 2, ux, uy)
    rx, ry = rot(a_right - math.pi / 2, ux, uy)
    return vx * lx + vy * ly >= 0.0 and vx * rx + vy * ry >= 0.0


def _polygon_times_to_enter(domain: PolygonDomain, x: float, y: float, vx, vy) -> np.ndarray:
    """Cyrus-Beck clipping of the rays (x, y) + t (vx, vy) against the convex ConfP (s)."""
    n, c = domain._edges()
    num = c - (n[:, 0] * x + n[:, 1] * y)                        # >= 0 on the inner side of edge k
    if np.all(num >= 0.0):                                        # inside: 0 unless moving out
        cx, cy = domain.center_m
        return np.where((x - cx) * vx + (y - cy) * vy <= 0.0, 0.0, np.inf)
    den = n[:, 0][:, None] * vx[None, :] + n[:, 1][:, None] * vy[None, :]   # (edges, velocities)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # +-inf: never the binding edge
        ratio = num[:, None] / den
    t_in = np.max(np.where(den < 0.0, ratio, -np.inf), axis=0)
    t_out = np.min(np.where(den > 0.0, ratio, np.inf), axis=0)
    never = np.any((den == 0.0) & (num[:, None] < 0.0), axis=0)
    hit = ~never & (t_in <= t_out) & (t_in >= 0.0)
    return np.where(hit, t_in, np.inf)


@functools.lru_cache(maxsize=256)
def local_polygon_domain(obstacle, margin_m: float) -> PolygonDomain:
    """The polygonal ConfP of a non-circular ``obstacle`` in its own frame (cached)."""
    pts = disc_sum_points(obstacle.outline_local(), margin_m, n_arc=8)
    hull = shapely.MultiPoint([tuple(p) for p in pts]).convex_hull
    ring = shapely.geometry.polygon.orient(hull, 1.0).exterior.coords[:-1]
    return PolygonDomain((0.0, 0.0), tuple((float(a), float(b)) for a, b in ring))


@functools.lru_cache(maxsize=256)
def local_domain(obstacle, margin_m: float, exact: bool = True) -> ConflictDomain:
    """The ConfP of ``obstacle`` in its own frame (centre offset, axes relative to gamma_o).

    Cached per (obstacle, margin): a target ship's ConfP is computed once and only moved.
    """
    if obstacle.shape == "circle":
        r = obstacle.radius_m + margin_m
        return ConflictDomain((0.0, 0.0), r, r, 0.0)
    if not exact and obstacle.shape in ("rectangle", "ship"):
        lx, ly = obstacle.size_m
        return ConflictDomain((0.0, 0.0), math.sqrt(2) * lx / 2 + margin_m, math.sqrt(2) * ly / 2 + margin_m, 0.0)
    pts = disc_sum_points(obstacle.outline_local(), margin_m)
    hull = shapely.MultiPoint([tuple(p) for p in pts]).convex_hull   # same ellipse, fewer points
    centre, a, b, g = minimum_enclosing_ellipse(np.asarray(hull.exterior.coords[:-1]))
    return ConflictDomain(centre, a, b, g)


def time_to_enter(domain: ConflictDomain, x: float, y: float, vx: float, vy: float) -> float:
    """Time (s) until (x, y) moving at (vx, vy) (m/s, relative) enters ``domain``; inf if never.

    Inside the domain: 0 unless the motion leads out of it (then inf). Ray-ellipse
    intersection in the ellipse's normalised frame.
    """
    if isinstance(domain, PolygonDomain):      # scalar Cyrus-Beck: a plain loop beats numpy here
        t_in, t_out, inside = 0.0, math.inf, True
        for (nx, ny), c in zip(domain._n_list, domain._c_list):
            num, den = c - (nx * x + ny * y), nx * vx + ny * vy
            inside = inside and num >= 0.0
            if den == 0.0:
                if num < 0.0:
                    t_in = math.inf
            elif den < 0.0:
                t_in = max(t_in, num / den)
            else:
                t_out = min(t_out, num / den)
        if inside:
            cx, cy = domain.center_m
            return 0.0 if (x - cx) * vx + (y - cy) * vy <= 0.0 else math.inf
        return t_in if t_in <= t_out else math.inf
    # the ellipse in floats: the same operations as times_to_enter's (so the same numbers, IEEE
    # arithmetic being the same in math and NumPy), at a twentieth of a one-element array's cost
    pp, uu, pu = _normalised_ray(domain, x, y, vx, vy)
    if pp <= 1.0:
        return 0.0 if pu <= 0.0 else math.inf
    disc = pu * pu - uu * (pp - 1.0)
    if uu > 0.0 and pu < 0.0 and disc >= 0.0:
        return (-pu - math.sqrt(disc)) / uu
    return math.inf


def times_to_enter(domain: ConflictDomain, x: float, y: float, vx, vy) -> np.ndarray:
    """:func:`time_to_enter` vectorised over relative velocities ``vx``, ``vy`` (arrays, m/s)."""
    if isinstance(domain, PolygonDomain):
        return _polygon_times_to_enter(domain, x, y, np.asarray(vx, float), np.asarray(vy, float))
    pp, uu, pu = _normalised_ray(domain, x, y, np.asarray(vx, float), np.asarray(vy, float))
    if pp <= 1.0:
        return np.where(pu <= 0.0, 0.0, np.inf)
    return _entry_from_terms(pp, uu, pu)


def _normalised_ray(domain: ConflictDomain, x: float, y: float, vx, vy):
    """(|p|^2, |u|^2, p.u) of the ray (x, y) + t (vx, vy) in the normalised frame of the
    ellipse ``domain`` (where it is the unit circle): the ray enters at the smaller root of
    |p + t u|^2 = 1. ``vx``, ``vy`` floats or arrays (the same operations on either)."""
    c, s, px, py = _normalised_position(domain, x, y)
    ux, uy = _normalised_velocity(c, s, domain.semi_major_m, domain.semi_minor_m, vx, vy)
    return px * px + py * py, ux * ux + uy * uy, px * ux + py * uy


def _normalised_position(domain: ConflictDomain, x: float, y: float):
    """(cos, sin of the ellipse's orientation, p_x, p_y): the point (x, y) in the ellipse's
    normalised frame."""
    c, s = math.cos(domain.orientation_rad), math.sin(domain.orientation_rad)
    wx, wy = x - domain.center_m[0], y - domain.center_m[1]
    return c, s, (c * wx + s * wy) / domain.semi_major_m, (-s * wx + c * wy) / domain.semi_minor_m


def _normalised_velocity(c, s, a, b, vx, vy):
    """(u_x, u_y): the velocity (vx, vy) in the normalised frame of an ellipse of orientation
    cos ``c``, sin ``s`` and semi-axes ``a``, ``b`` (floats or broadcastable arrays)."""
    return (c * vx + s * vy) / a, (-s * vx + c * vy) / b


def _entry_from_terms(pp, uu, pu) -> np.ndarray:
    """Entry times (s) of rays that start outside the unit circle (pp > 1), arrays of the
    terms of :func:`_normalised_ray`; inf for a ray that misses it or moves away."""
    disc = pu * pu - uu * (pp - 1.0)
    hit = (uu > 0.0) & (pu < 0.0) & (disc >= 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-pu - np.sqrt(np.maximum(disc, 0.0))) / np.where(uu > 0.0, uu, 1.0)
    return np.where(hit, t, np.inf)


class _StackedEllipses:
    """k ellipse ConfPs moving at ``velocities``, seen from (x, y): :func:`times_to_enter` of each
    for many own velocities in one pass (the same element operations, so the same numbers; one
    set of NumPy calls for all k instead of one a ConfP). The terms that do not depend on the
    velocity are formed once."""

    def __init__(self, domains, velocities, x: float, y: float):
        rows = []
        for d, (ox, oy) in zip(domains, velocities):
            c, s, px, py = _normalised_position(d, x, y)
            rows.append((c, s, d.semi_major_m, d.semi_minor_m, px, py, px * px + py * py, ox, oy))
        # (k, 1) columns
        (self.c, self.s, self.a, self.b, self.px, self.py, self.pp,
         self.ox, self.oy) = np.array(rows, dtype=float).T[:, :, None]
        self.inside = bool(np.any(self.pp <= 1.0))

    def times(self, vx: np.ndarray, vy: np.ndarray) -> np.ndarray:
        """(k, m) entry times (s) of the own velocities ``vx``, ``vy`` (m,)."""
        ux, uy = _normalised_velocity(self.c, self.s, self.a, self.b, vx - self.ox, vy - self.oy)
        uu, pu = ux * ux + uy * uy, self.px * ux + self.py * uy
        out = _entry_from_terms(self.pp, uu, pu)
        if self.inside:   # from inside a ConfP: 0 unless moving out of it
            out = np.where(self.pp <= 1.0, np.where(pu <= 0.0, 0.0, np.inf), out)
        return out


#: course offsets searched for an admissible velocity: 0, +5, -5, +10, -10, ... +180 deg (starboard first)
_OFFSETS = np.concatenate([[0.0], np.stack([np.arange(5, 181, 5), -np.arange(5, 181, 5)], 1).ravel()]) * math.pi / 180
#: steps back from the first admissible offset, to 1/16 deg (rad)
_REFINE = np.arange(0, 80) / 16.0 * math.pi / 180


def nearest_admissible_course(domains, velocities, x: float, y: float, chi: float, speed: float,
                              horizon_s: float, side: float | None = None, centres=None,
                              pass_sides=None) -> tuple[float, float]:
    """The course change (rad) nearest to ``chi`` whose velocity enters no ConfP within ``horizon_s``.

    ``domains``: ConfPs at the current instant; ``velocities``: each obstacle's (v_north, v_east)
    (m/s), so the test is on the relative velocity (a finite-horizon VO). Courses are searched in
    5 deg steps from 0 to 180 deg on each side, starboard first at ties, then to 1/16 deg. ``side`` (+1 starboard,
    -1 port) restricts the search to that side while it has an admissible course.
    ``pass_sides[j]`` (+1, -1 or None) with ``centres[j]``: obstacle j must stay on the port
    (+1: the ship passes it to starboard) or starboard (-1) side of the relative velocity, so a
    ship committed to one side is never sent across the obstacle's front. Returns
    (offset_rad, side); when no course is admissible, the one that enters latest.
    """
    active = []
    for j, (dom, (ox, oy)) in enumerate(zip(domains, velocities)):
        reach_m = (speed + math.hypot(ox, oy)) * horizon_s
        if math.hypot(dom.center_m[0] - x, dom.center_m[1] - y) - dom.semi_major_m > reach_m and (
                pass_sides is None or pass_sides[j] is None):
            continue                      # cannot be entered within the horizon at any course
        active.append(j)

    # the ellipse ConfPs in one pass (rows of a matrix), each polygon on its own
    ellipses = [j for j in active if not isinstance(domains[j], PolygonDomain)]
    polygons = [j for j in active if isinstance(domains[j], PolygonDomain)]
    sided = [] if pass_sides is None else [j for j in active if pass_sides[j] is not None]
    row = {j: r for r, j in enumerate(ellipses + polygons)}
    stacked = (_StackedEllipses([domains[j] for j in ellipses], [velocities[j] for j in ellipses], x, y)
               if ellipses else None)

    def entry_times(offsets):
        courses = chi + offsets
        vx, vy = speed * np.cos(courses), speed * np.sin(courses)
        if not active:
            return np.full(courses.shape, np.inf)
        if not polygons and not sided:
            times = stacked.times(vx, vy)
            return times[0] if len(ellipses) == 1 else times.min(axis=0)
        times = np.empty((len(active), courses.size))
        if stacked is not None:
            times[:len(ellipses)] = stacked.times(vx, vy)
        for j in polygons:
            (ox, oy) = velocities[j]
            times[row[j]] = times_to_enter(domains[j], x, y, vx - ox, vy - oy)
        for j in sided:
            (ox, oy) = velocities[j]
            dx, dy = centres[j][0] - x, centres[j][1] - y
            cross = (vx - ox) * dy - (vy - oy) * dx        # > 0: obstacle to starboard of the velocity
            times[row[j]] = np.where(pass_sides[j] * cross < 0.0, times[row[j]], 0.0)
        return times.min(axis=0)   # the earliest entry of each course (min is exact: any order)

    t_min = entry_times(_OFFSETS)
    ok = t_min > horizon_s
    if side is not None:
        on_side = ok & ((np.sign(_OFFSETS) == side) | (_OFFSETS == 0.0))
        if on_side.any():
            ok = on_side
    k = int(np.argmax(ok)) if ok.any() else int(np.argmax(t_min))
    off = float(_OFFSETS[k])
    if ok.any() and off != 0.0:
        # refine inside the last 5 deg so that the course follows the cone edge smoothly (a
        # 1 deg staircase in psi_d makes the rudder chatter)
        sgn = 1.0 if off > 0.0 else -1.0
        fine = off - sgn * _REFINE
        ok_fine = entry_times(fine) > horizon_s
        if ok_fine.any():
            off = float(fine[int(np.argmax(~ok_fine)) - 1]) if not ok_fine.all() else float(fine[-1])
    return off, (1.0 if off >= 0.0 else -1.0)
