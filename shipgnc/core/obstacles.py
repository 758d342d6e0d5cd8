"""Obstacles of a scenario: static or moving circles, rectangles, polygons and target ships.

File format (one ``[[obstacles]]`` table each; degrees only in the file):

.. code-block:: toml

    [[obstacles]]
    shape = "circle"                 # center_m, radius_m
    [[obstacles]]
    shape = "rectangle"              # center_m, size_m = [length, width], orientation_deg
    [[obstacles]]
    shape = "polygon"                # vertices_m = [[x, y], ...]: >= 3, simple, area > 0
    vertices_m = [[0, 0], [0, 50], [0.3, 50], [0.3, 0]]   # e.g. a pool wall
    [[obstacles]]
    shape = "ship"                   # a target ship: hull rectangle length_m x beam_m
    length_m = 2.58
    beam_m = 0.43
    speed_mps = 0.5
    center_m = [60, 0]               # with heading_deg: a straight line from center_m
    heading_deg = 180
    # or: waypoints_m = [[60, 0], [0, 0]]  (a route followed at speed_mps, starting at the first)

Any circle, rectangle or polygon may carry ``velocity_mps = [v_north, v_east]``: it then moves
at that constant velocity from its t = 0 position (orientation fixed). ``sigma_m`` (the repelling
field's deviations, eq. 17) is optional everywhere. The pose at time t is :meth:`Obstacle.pose`
(vectorised over t, for the simulator's clearance and the MPC horizons).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import shapely

from shipgnc.core.geometry import (hull_circle_clearance, hull_polygon_clearance, hull_rectangle_clearance,
                                   rectangle_corners, route_pose, validated_polygon)
from shipgnc.core.params import as_float, short_repr

SHAPES = ("circle", "rectangle", "polygon", "ship")
#: target-ship / obstacle speed range accepted from files (m/s)
MAX_SPEED_MPS = 50.0
#: most vertices of a polygon and waypoints of a target ship's route accepted from files
MAX_POINTS = 10_000


class ObstacleError(ValueError):
    """Invalid obstacle data; the message names the field and the allowed range."""


#: coordinates and sizes within 1 000 km (as the scenario's, shipgnc.core.scenario.MAX_COORD_M);
#: repelling-field deviations sigma_m in [1 cm, 10 km] (a narrower or wider Gaussian is numerically
#: a spike or a constant, and 1/sigma^2 over- or underflows)
MAX_COORD_M = 1e6
SIGMA_RANGE_M = (1e-2, 1e4)


def _finite_pair(value, where: str, limit: float = MAX_COORD_M) -> tuple[float, float]:
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise ObstacleError(f"{where}: expected a list of 2 numbers, got {value!r}")
    out = (as_float(value[0]), as_float(value[1]))
    if not all(math.isfinite(v) for v in out):
        raise ObstacleError(f"{where}: must be finite, got {value!r}")
    if not all(abs(v) <= limit for v in out):
        raise ObstacleError(f"{where}: every entry must be within [-{limit:g}, {limit:g}], got {value!r}")
    return out


@dataclass(frozen=True)
class Obstacle:
    """An obstacle (SI, radians), static unless it has a velocity or is a ship.

    Parameters
    ----------
    shape : str
        "circle", "rectangle", "polygon" or "ship".
    center_m : tuple
        (x, y) at t = 0 (m): the centre; for a polygon the centroid of its vertices' area; for a
        ship on a route the first waypoint.
    radius_m : float
        Circle radius (m).
    size_m : tuple
        Rectangle (length along orientation, width) (m); a ship's (length, beam).
    orientation_rad : float
        gamma_o (rad): a rectangle's long axis; a ship's heading at t = 0 (on a route, the
        course of the first leg); a polygon's is 0 (its outline does not rotate).
    sigma_m : tuple
        Repelling-field deviations (sigma_x along gamma_o, sigma_y across) (m).
    vertices_m : tuple
        Polygon vertices relative to ``center_m`` (m).
    velocity_mps : tuple
        Constant (v_north, v_east) (m/s) of a moving circle, rectangle or polygon, or of a ship on a
        straight line.
    speed_mps : float
        A ship's speed along its route (m/s).
    route_m : tuple
        A ship's waypoints (m), empty for a straight-line ship.
    """

    shape: str
    center_m: tuple[float, float]
    radius_m: float = 0.0
    size_m: tuple[float, float] = (0.0, 0.0)
    orientation_rad: float = 0.0
    sigma_m: tuple[float, float] = (1.0, 1.0)
    vertices_m: tuple[tuple[float, float], ...] = ()
    velocity_mps: tuple[float, float] = (0.0, 0.0)
    speed_mps: float = 0.0
    route_m: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ObstacleError(f"obstacle.shape: {self.shape!r} not allowed; allowed: {', '.join(map(repr, SHAPES))}")
        if self.shape == "circle" and not self.radius_m > 0:
            raise ObstacleError(f"obstacle.radius_m: must be > 0, got {self.radius_m!r}")
        if self.shape in ("rectangle", "ship") and not all(v > 0 and math.isfinite(v) for v in self.size_m):
            raise ObstacleError(f"obstacle.size_m: both entries must be finite and > 0, got {self.size_m!r}")
        if self.shape == "polygon":
            validated_polygon(self.vertices_m, "obstacle.vertices_m")
        if not all(v > 0 and math.isfinite(v) for v in self.sigma_m):
            raise ObstacleError(f"obstacle.sigma_m: both entries must be finite and > 0, got {self.sigma_m!r}")
        if self.route_m and (self.shape != "ship" or len(self.route_m) < 2):
            raise ObstacleError("obstacle.waypoints_m: a route needs shape 'ship' and at least 2 waypoints")

    # --- shape -----------------------------------------------------------------------------
    @property
    def extent_m(self) -> float:
        """Radius of the smallest circle around the obstacle's centre that contains it (m)."""
        if self.shape == "circle":
            return self.radius_m
        if self.shape == "polygon":
            return float(np.max(np.hypot(*np.asarray(self.vertices_m).T)))
        return 0.5 * math.hypot(*self.size_m)

    def outline_local(self) -> np.ndarray:
        """Outline vertices (n, 2) relative to the centre at orientation 0 (m); a circle: 64-gon.

        Rotate by :meth:`pose`'s orientation and translate to get the outline at time t.
        """
        if self.shape == "circle":
            a = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
            return self.radius_m * np.stack([np.cos(a), np.sin(a)], axis=1)
        if self.shape == "polygon":
            return np.asarray(self.vertices_m, dtype=float)
        return rectangle_corners(0.0, 0.0, 0.0, *self.size_m)

    def outline_at(self, t: float = 0.0) -> np.ndarray:
        """Outline vertices (n, 2) in the North-East frame at time ``t`` (s)."""
        x, y, g = (float(v) for v in self.pose(t))
        c, s = math.cos(g), math.sin(g)
        loc = self.outline_local()
        return np.stack([x + c * loc[:, 0] - s * loc[:, 1], y + s * loc[:, 0] + c * loc[:, 1]], axis=1)

    # --- motion ----------------------------------------------------------------------------
    @property
    def is_moving(self) -> bool:
        """True for a ship with speed or an obstacle with a non-zero velocity."""
        return self.speed_mps > 0.0 if self.shape == "ship" else any(v != 0.0 for v in self.velocity_mps)

    def pose(self, t):
        """(x, y, orientation_rad) at time(s) ``t`` (s), arrays shaped like ``t``.

        Constant velocity from ``center_m``; a ship on a route follows it at ``speed_mps`` and
        keeps its last leg's course past the last waypoint; only ships turn.
        """
        t = np.asarray(t, dtype=float)
        if self.route_m:
            return route_pose(self.route_m, self.speed_mps, t)
        vx, vy = self.velocity_mps
        return (self.center_m[0] + vx * t, self.center_m[1] + vy * t,
                np.full_like(t, self.orientation_rad))

    def velocity(self, t):
        """(v_north, v_east) (m/s) at time(s) ``t`` (s), arrays shaped like ``t``."""
        t = np.asarray(t, dtype=float)
        if self.route_m:
            _, _, course = route_pose(self.route_m, self.speed_mps, t)
            return self.speed_mps * np.cos(course), self.speed_mps * np.sin(course)
        return np.full_like(t, self.velocity_mps[0]), np.full_like(t, self.velocity_mps[1])

    # --- clearance -------------------------------------------------------------------------
    def clearance(self, x, y, psi, length_m: float, beam_m: float, t=0.0) -> np.ndarray:
        """Hull-outline clearance (m) at poses (x, y, psi) and times ``t`` (s); <= 0 touching.

        ``t`` is a scalar or an array like ``x``: each pose is compared with the obstacle's pose
        at the same instant.
        """
        ox, oy, og = self.pose(t)
        if self.shape == "circle":
            return hull_circle_clearance(x, y, psi, length_m, beam_m, ox, oy, self.radius_m)
        if self.shape == "polygon":
            poly = shapely.Polygon(np.asarray(self.vertices_m) + np.asarray(self.center_m))
            return hull_polygon_clearance(x, y, psi, length_m, beam_m, poly,
                                          ox - self.center_m[0], oy - self.center_m[1])
        x = np.asarray(x, float)
        ox, oy, og = (np.broadcast_to(v, x.shape) for v in (ox, oy, og))
        return hull_rectangle_clearance(x, y, psi, length_m, beam_m, ox, oy, og, *self.size_m)

    def to_dict(self) -> dict:
        """The file form (degrees, world vertices); :func:`parse_obstacle` reads it back."""
        d: dict[str, Any] = {"shape": self.shape, "sigma_m": list(self.sigma_m)}
        if self.shape == "ship":
            d.update(length_m=self.size_m[0], beam_m=self.size_m[1], speed_mps=self.speed_mps)
            if self.route_m:
                d["waypoints_m"] = [list(w) for w in self.route_m]
            else:
                d["center_m"] = list(self.center_m)
                d["heading_deg"] = math.degrees(self.orientation_rad)
            return d
        if self.shape == "polygon":
            cx, cy = self.center_m
            d["vertices_m"] = [[cx + vx, cy + vy] for vx, vy in self.vertices_m]
        else:
            d["center_m"] = list(self.center_m)
        if self.shape == "circle":
            d["radius_m"] = self.radius_m
        elif self.shape == "rectangle":
            d["size_m"] = list(self.size_m)
            d["orientation_deg"] = math.degrees(self.orientation_rad)
        if self.is_moving:
            d["velocity_mps"] = list(self.velocity_mps)
        return d


def _number(o: Mapping, key: str, where: str, lo: float, hi: float, default=None) -> float:
    if key not in o:
        if default is None:
            raise ObstacleError(f"{where}.{key}: missing (a number in ({lo}, {hi}])")
        return default
    v = o[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(as_float(v)) or not lo < v <= hi:
        raise ObstacleError(f"{where}.{key}: {short_repr(v)} out of range; allowed: a finite number in ({lo}, {hi}]")
    return float(v)


_KEYS = {"circle": {"center_m", "radius_m"}, "rectangle": {"center_m", "size_m", "orientation_deg"},
         "polygon": {"vertices_m"},
         "ship": {"length_m", "beam_m", "speed_mps", "center_m", "heading_deg", "waypoints_m"}}


def parse_obstacle(o: Any, where: str) -> Obstacle:
    """Validate one ``[[obstacles]]`` table (raises :class:`ObstacleError` naming the field)."""
    if not isinstance(o, Mapping):
        raise ObstacleError(f"{where}: expected a table")
    shape = o.get("shape")
    if shape not in SHAPES:
        raise ObstacleError(f"{where}.shape: {shape!r} not allowed; allowed: {', '.join(map(repr, SHAPES))}")
    allowed = _KEYS[shape] | {"shape", "sigma_m"} | ({"velocity_mps"} if shape != "ship" else set())
    unknown = set(o) - allowed
    if unknown:
        raise ObstacleError(f"{where}: unknown key(s) {sorted(unknown)} for shape {shape!r}; allowed: {sorted(allowed)}")
    sigma = _finite_pair(o["sigma_m"], f"{where}.sigma_m") if "sigma_m" in o else None
    if sigma is not None and not all(SIGMA_RANGE_M[0] <= v <= SIGMA_RANGE_M[1] for v in sigma):
        raise ObstacleError(f"{where}.sigma_m: every entry must be in [{SIGMA_RANGE_M[0]:g}, "
                            f"{SIGMA_RANGE_M[1]:g}] m, got {o['sigma_m']!r}")
    velocity = _finite_pair(o["velocity_mps"], f"{where}.velocity_mps") if "velocity_mps" in o else (0.0, 0.0)
    if math.hypot(*velocity) > MAX_SPEED_MPS:
        raise ObstacleError(f"{where}.velocity_mps: speed {math.hypot(*velocity):g} m/s out of range [0, {MAX_SPEED_MPS}]")
    kw: dict[str, Any] = {"velocity_mps": velocity}
    if sigma is not None:
        kw["sigma_m"] = sigma
    if shape == "circle":
        center = _finite_pair(o.get("center_m"), f"{where}.center_m")
        return Obstacle("circle", center, radius_m=_number(o, "radius_m", where, 0.0, 1e4), **kw)
    if shape == "rectangle":
        center = _finite_pair(o.get("center_m"), f"{where}.center_m")
        size = _finite_pair(o.get("size_m"), f"{where}.size_m")
        if not all(v > 0 for v in size):
            raise ObstacleError(f"{where}.size_m: every entry must be > 0, got {o['size_m']!r}")
        orient = o.get("orientation_deg", 0.0)
        if isinstance(orient, bool) or not isinstance(orient, (int, float)) or not -360.0 <= orient <= 360.0:
            raise ObstacleError(f"{where}.orientation_deg: {orient!r} out of range [-360, 360]")
        return Obstacle("rectangle", center, size_m=size, orientation_rad=math.radians(orient), **kw)
    if shape == "polygon":
        raw = o.get("vertices_m")
        if not isinstance(raw, list) or not 3 <= len(raw) <= MAX_POINTS:
            raise ObstacleError(f"{where}.vertices_m: expected a list of 3 to {MAX_POINTS} [x, y] vertices, "
                                f"got {len(raw) if isinstance(raw, list) else type(raw).__name__}")
        pts = [_finite_pair(v, f"{where}.vertices_m[{k}]") for k, v in enumerate(raw)]
        try:
            poly = validated_polygon(pts, f"{where}.vertices_m")
        except ValueError as exc:
            raise ObstacleError(str(exc)) from None
        c = poly.centroid
        local = tuple((x - c.x, y - c.y) for x, y in pts)
        return Obstacle("polygon", (c.x, c.y), vertices_m=local, **kw)
    # a target ship
    length = _number(o, "length_m", where, 0.0, 500.0)
    beam = _number(o, "beam_m", where, 0.0, 100.0)
    speed = o.get("speed_mps")
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not 0.0 <= speed <= MAX_SPEED_MPS:
        raise ObstacleError(f"{where}.speed_mps: {speed!r} out of range; allowed: a number in [0, {MAX_SPEED_MPS}]")
    kw.pop("velocity_mps")
    kw.setdefault("sigma_m", (2.0 * length, 3.0 * beam))
    if "waypoints_m" in o:
        if "heading_deg" in o or "center_m" in o:
            raise ObstacleError(f"{where}: give either waypoints_m or center_m + heading_deg, not both")
        raw = o["waypoints_m"]
        if not isinstance(raw, list) or not 2 <= len(raw) <= MAX_POINTS:
            raise ObstacleError(f"{where}.waypoints_m: expected a list of 2 to {MAX_POINTS} [x, y] pairs")
        route = tuple(_finite_pair(w, f"{where}.waypoints_m[{k}]") for k, w in enumerate(raw))
        if any(math.dist(a, b) < 1e-6 for a, b in zip(route[:-1], route[1:])):
            raise ObstacleError(f"{where}.waypoints_m: consecutive waypoints must differ (legs > 0 m)")
        course = math.atan2(route[1][1] - route[0][1], route[1][0] - route[0][0])
        return Obstacle("ship", route[0], size_m=(length, beam), orientation_rad=course, speed_mps=float(speed),
                        route_m=route, **kw)
    if "center_m" not in o or "heading_deg" not in o:
        raise ObstacleError(f"{where}: a ship needs waypoints_m, or center_m and heading_deg")
    center = _finite_pair(o["center_m"], f"{where}.center_m")
    heading = o["heading_deg"]
    if isinstance(heading, bool) or not isinstance(heading, (int, float)) or not -360.0 <= heading <= 360.0:
        raise ObstacleError(f"{where}.heading_deg: {heading!r} out of range [-360, 360]")
    h = math.radians(heading)
    return Obstacle("ship", center, size_m=(length, beam), orientation_rad=h, speed_mps=float(speed),
                    velocity_mps=(speed * math.cos(h), speed * math.sin(h)), **kw)
