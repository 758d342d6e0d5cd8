"""Polyline paths, cross-track error (eqs. 1-3) and waypoint switching.

A :class:`WaypointPath` is immutable; the segment a controller is on lives in a
:class:`PathTracker` that the controller creates in ``reset``. Segment k runs from waypoint k
to k+1 with path angle gamma_p = atan2(dy, dx) (clockwise from north). The cross-track error of
eq. (3) is

    y_e = -(x - x_k) sin(gamma_p) + (y - y_k) cos(gamma_p)

(positive when the ship is to starboard of the path). The tracker switches to the next segment
once the along-track distance passes the segment end minus ``switch_radius_m``; the last
segment is extended beyond its end.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


#: upper bound of any speed in a scenario (m/s): 30 m/s (58 kn) is above the top speed of any
#: displacement ship at full scale, and below the simulator's divergence limit (50 m/s)
MAX_SPEED_MPS = 30.0

#: relative distance (of at least 1 m) within which two segments count as equally near in
#: :meth:`WaypointPath.cross_track_array` (the earlier one is kept)
TIE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class WaypointPath:
    """A polyline of waypoints (m, North-East) to follow at ``speed_mps``."""

    waypoints_m: tuple[tuple[float, float], ...]
    speed_mps: float

    def __post_init__(self) -> None:
        wps = tuple((float(a), float(b)) for a, b in self.waypoints_m)
        object.__setattr__(self, "waypoints_m", wps)
        if len(wps) < 2:
            raise ValueError("path.waypoints_m needs at least 2 waypoints")
        for i, (a, b) in enumerate(wps):
            if not (math.isfinite(a) and math.isfinite(b)):
                raise ValueError(f"path.waypoints_m[{i}] must be finite")
        for i in range(len(wps) - 1):
            if math.hypot(wps[i + 1][0] - wps[i][0], wps[i + 1][1] - wps[i][1]) < 1e-6:
                raise ValueError(f"path.waypoints_m[{i}] and [{i + 1}] coincide (segment of zero length)")
        if not (math.isfinite(self.speed_mps) and 0.0 < self.speed_mps <= MAX_SPEED_MPS):
            raise ValueError(f"path.speed_mps must be in (0, {MAX_SPEED_MPS:g}] m/s, got {self.speed_mps!r}")
        segs = []
        for (x0, y0), (x1, y1) in zip(wps[:-1], wps[1:]):
            gamma = math.atan2(y1 - y0, x1 - x0)
            segs.append((x0, y0, gamma, math.hypot(x1 - x0, y1 - y0), math.cos(gamma), math.sin(gamma)))
        # derived, hot-path data (x_k, y_k, gamma_p, length, cos, sin) of every segment
        object.__setattr__(self, "_segments", tuple(segs))

    @property
    def n_segments(self) -> int:
        return len(self.waypoints_m) - 1

    def segment(self, k: int) -> tuple[float, float, float, float]:
        """(x_k, y_k, gamma_p rad, length m) of segment k."""
        return self._segments[k][:4]

    @property
    def length_m(self) -> float:
        return sum(self.segment(k)[3] for k in range(self.n_segments))

    def cross_track(self, x: float, y: float, k: int) -> tuple[float, float, float]:
        """(y_e m, along-track s m, gamma_p rad) relative to segment k, eq. (3)."""
        x0, y0, gamma, _, c, s = self._segments[k]
        dx, dy = x - x0, y - y0
        return -dx * s + dy * c, dx * c + dy * s, gamma

    def cross_track_array(self, x, y) -> np.ndarray:
        """Signed distance to the nearest segment (m), vectorised; what metrics report."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        if self.n_segments == 1:
            # one unbounded segment: the loop below reduces to hypot(along - along, ye), which is
            # |ye| where along and ye are finite and NaN or inf elsewhere (never "better" than
            # inf, so 0 there); ye + 0.0 is ye with -0.0 made +0.0, as where(ye >= 0, |ye|, -|ye|)
            x0, y0, gamma, _ = self.segment(0)
            c, s = math.cos(gamma), math.sin(gamma)
            dx, dy = x - x0, y - y0
            along = dx * c + dy * s
            ye = -dx * s + dy * c
            return np.where(np.isfinite(along) & np.isfinite(ye), ye + 0.0, 0.0)
        best = np.full(x.shape, np.inf)
        signed = np.zeros(x.shape)
        for k in range(self.n_segments):
            x0, y0, gamma, length = self.segment(k)
            c, s = math.cos(gamma), math.sin(gamma)
            dx, dy = x - x0, y - y0
            along = dx * c + dy * s
            ye = -dx * s + dy * c
            lo = -np.inf if k == 0 else 0.0
            hi = np.inf if k == self.n_segments - 1 else length
            clamped = np.clip(along, lo, hi)
            dist = np.hypot(along - clamped, ye)
            # a later segment wins only if nearer by more than rounding: in the wedge beyond a
            # corner both segments are nearest at their shared waypoint (equal distances, signs
            # that differ on the inside of a sharp turn), and an ulp decided the sign
            better = dist < (best if k == 0 else best - TIE_TOLERANCE * np.maximum(1.0, best))
            best = np.where(better, dist, best)
            signed = np.where(better, np.where(ye >= 0, dist, -dist), signed)
        return signed

    def end_distance(self, x: float, y: float) -> tuple[float, float]:
        """(distance to final waypoint m, along-track past the end m) on the last segment."""
        x0, y0, _, length, c, s = self._segments[-1]
        xe, ye = self.waypoints_m[-1]
        return math.hypot(x - xe, y - ye), (x - x0) * c + (y - y0) * s - length


class PathTracker:
    """Which segment the ship is on; switching by along-track progress."""

    def __init__(self, path: WaypointPath, switch_radius_m: float = 0.0):
        self.path = path
        self.switch_radius_m = float(switch_radius_m)
        self.k = 0

    def update(self, x: float, y: float) -> tuple[float, float, int]:
        """Advance if needed and return (y_e m, gamma_p rad, segment index)."""
        path = self.path
        k = self.k
        last = len(path._segments) - 1
        ye, s, gamma = path.cross_track(x, y, k)
        while k < last and not s < path._segments[k][3] - self.switch_radius_m:
            k = self.k = k + 1
            ye, s, gamma = path.cross_track(x, y, k)
        return ye, gamma, k
