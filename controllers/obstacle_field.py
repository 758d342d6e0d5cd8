"""Risk-gated repelling field around static obstacles: eqs. (16)-(18), (24)-(25).

The paper's eq. (16) divides two components of the same scaled vector, so the Gaussian
magnitude cancels and psi_r would be just the bearing from the obstacle to the ship; eq. (24)
takes the arctangent of a vector. We keep the paper's intent (documented in docs/AVOIDANCE.md):

* the anisotropic Gaussian of eqs. (17)-(18),
  ``G(p) = exp(-(a dx^2 + 2 b dx dy + c dy^2))``, sets *where and how strongly* the field acts;
* its direction ``n = (p - p0)/|p - p0|`` (eq. 17) sets *which way*: the correction turns the
  vector-field course chi_v toward n, i.e. away from the obstacle;
* the result is a bounded course correction added to psi_v (eq. 24)::

      psi_r,i = s_i * min(A * G_i(p), psi_r_max, angle(chi_v, n_i)),  s_i = side of n_i w.r.t. chi_v
      psi_d   = psi_v + sum_i f_i psi_r,i                              (eq. 24, f_i of eq. 25)

  so the correction never turns the course past the repelling direction, vanishes when the ship
  already moves straight away, and is at most psi_r_max.
* Symmetric case: when the obstacle is dead ahead, n is exactly opposite to chi_v and the side is
  undetermined; the rule is to pass it on the port side, i.e. to alter course to starboard
  (s = +1), as COLREG rules 8 and 14 suggest. It is deterministic and self-reinforcing: once the
  ship moves to starboard, n lies to starboard and the side stays the same.

Eq. (18) as printed has ``-cos(2 gamma_o)`` in b, which couples x and y even for an unrotated
obstacle (b = -1/(4 sigma_x^2) at gamma_o = 0); the standard rotated Gaussian has sin(2 gamma_o)
in both terms. In the North-East frame with gamma_o clockwise from north (sigma_x along the
obstacle's long axis) the coefficients are

    a = cos^2/(2 sx^2) + sin^2/(2 sy^2),  b = sin(2g)/(4 sx^2) - sin(2g)/(4 sy^2),
    c = sin^2/(2 sx^2) + cos^2/(2 sy^2)

(the sign of b flips against the mathematical x-right/y-up frame, which is mirrored).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

from controllers.velocity_obstacle import ConflictDomain, in_velocity_obstacle


@dataclass(frozen=True)
class AvoidanceSettings:
    """Repelling field and risk-gate settings (all ours where the paper is silent).

    Parameters
    ----------
    enabled : bool
        Add the repelling field at all (``--no-avoidance`` switches it off).
    risk_gate : bool
        Gate each obstacle's field by the VO test of eq. (25) (``--no-risk`` switches it off;
        then f_i = 1 everywhere, the paper's cases b and d).
    amplitude_rad : float
        A of eq. (17): course correction (rad) per unit Gaussian value. Ours: 4 rad, so the
        correction reaches psi_r_max where G >= 0.39 (about 1.4 sigma from the centre).
    max_correction_rad : float
        psi_r_max, bound of one obstacle's correction (rad). Ours: 90 deg.
    domain_margin_m : float
        Clearance margin added to the conflict-position ellipse beyond the obstacle and the
        hull's half-diagonal (m). Ours: 0.5 m (about one beam).
    slow_speed_ratio : float
        U_d / path speed while an obstacle is near and ahead (the paper's ship slows before
        obstacles). Ours: 0.6.
    awareness_m : float
        An obstacle is "near" when the ship is within its ConfP semi-major axis plus this (m).
    """

    enabled: bool = True
    risk_gate: bool = True
    amplitude_rad: float = 4.0
    max_correction_rad: float = math.pi / 2
    domain_margin_m: float = 0.5
    slow_speed_ratio: float = 0.6
    awareness_m: float = 8.0
    gate_velocity: str = "desired"

    _DEG_KEYS = {"amplitude_deg": "amplitude_rad", "max_correction_deg": "max_correction_rad"}

    def __post_init__(self) -> None:
        if self.gate_velocity not in ("desired", "actual"):
            raise ValueError(f"avoidance.gate_velocity: {self.gate_velocity!r} not allowed; allowed: 'desired', 'actual'")
        for key in ("enabled", "risk_gate"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"avoidance.{key}: expected true or false")
        checks = {"amplitude_rad": (0.0, 100.0), "max_correction_rad": (0.0, math.pi),
                  "domain_margin_m": (0.0, 1e3), "slow_speed_ratio": (0.05, 1.0),
                  "awareness_m": (0.0, 1e4)}
        for key, (lo, hi) in checks.items():
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ValueError(f"avoidance.{key}: {v!r} out of range [{lo}, {hi}]")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "AvoidanceSettings":
        """From a scenario ``[avoidance]`` table (degrees accepted as ``*_deg``)."""
        allowed = {f.name for f in fields(cls)} | set(cls._DEG_KEYS)
        unknown = set(data) - allowed
        if unknown:
            raise ValueError(f"avoidance: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
        kwargs = {}
        for key, value in data.items():
            if key in cls._DEG_KEYS:
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ValueError(f"avoidance.{key}: expected a number of degrees, got {value!r}")
                kwargs[cls._DEG_KEYS[key]] = math.radians(value)
            else:
                kwargs[key] = value
        return cls(**kwargs)


def gaussian_coefficients(sigma_x: float, sigma_y: float, gamma_o: float) -> tuple[float, float, float]:
    """(a, b, c) of eq. (18) in the North-East frame (see the module docstring)."""
    cg, sg, s2 = math.cos(gamma_o), math.sin(gamma_o), math.sin(2.0 * gamma_o)
    a = cg * cg / (2 * sigma_x ** 2) + sg * sg / (2 * sigma_y ** 2)
    b = s2 / (4 * sigma_x ** 2) - s2 / (4 * sigma_y ** 2)
    c = sg * sg / (2 * sigma_x ** 2) + cg * cg / (2 * sigma_y ** 2)
    return a, b, c


def gaussian(abc: tuple[float, float, float], dx: float, dy: float) -> float:
    """G = exp(-(a dx^2 + 2 b dx dy + c dy^2)) of eq. (17), in (0, 1]."""
    a, b, c = abc
    return math.exp(-(a * dx * dx + 2 * b * dx * dy + c * dy * dy))


HEAD_ON_TOLERANCE_RAD = math.radians(2.0)


def repelling_correction(chi_v: float, dx: float, dy: float, g: float,
                         amplitude_rad: float, max_correction_rad: float) -> float:
    """psi_r (rad) for one obstacle: turn chi_v toward n = (dx, dy)/|.| by min(A G, max, angle).

    ``dx, dy`` = ship position minus obstacle centre (m). When the obstacle lies within
    ``HEAD_ON_TOLERANCE_RAD`` (2 deg) of dead ahead, or the ship sits on its centre, the side is
    starboard (positive), so floating-point noise cannot pick the side.
    """
    if g <= 0.0:
        return 0.0
    if dx == 0.0 and dy == 0.0:
        return min(amplitude_rad * g, max_correction_rad)
    diff = math.remainder(math.atan2(dy, dx) - chi_v, 2 * math.pi)  # chi_v -> n, in [-pi, pi]
    side = 1.0 if (diff >= 0.0 or abs(diff) >= math.pi - HEAD_ON_TOLERANCE_RAD) else -1.0
    angle = abs(diff) if side * diff >= 0.0 else 2 * math.pi - abs(diff)
    return side * min(amplitude_rad * g, max_correction_rad, angle)


class ObstacleField:
    """Evaluates eq. (24) for a fixed set of obstacles (precomputes eq. 18 and the ConfP)."""

    def __init__(self, obstacles, settings: AvoidanceSettings, hull_length_m: float, hull_beam_m: float):
        self.settings = settings
        self.obstacles = tuple(obstacles)
        self.abc = [gaussian_coefficients(o.sigma_m[0], o.sigma_m[1], o.orientation_rad) for o in self.obstacles]
        hull_half_diagonal = 0.5 * math.hypot(hull_length_m, hull_beam_m)
        self.domains = [ConflictDomain.around(o, hull_half_diagonal + settings.domain_margin_m)
                        for o in self.obstacles]

    def __call__(self, x: float, y: float, chi_v: float, U: float, chi: float, info: dict) -> tuple[float, bool]:
        """Total correction psi_r (rad) and whether any obstacle is near and ahead.

        ``chi_v``: vector-field course (rad); ``U``, ``chi``: speed over ground (m/s) and
        course (rad) of the ship, used by the VO test. Per-obstacle f_i, G_i, psi_r_i go to
        ``info``.
        """
        st = self.settings
        total = 0.0
        near = False
        gate_course = chi_v if st.gate_velocity == "desired" else chi
        vx, vy = U * math.cos(gate_course), U * math.sin(gate_course)
        for i, (obs, abc, dom) in enumerate(zip(self.obstacles, self.abc, self.domains)):
            dx, dy = x - obs.center_m[0], y - obs.center_m[1]
            g = gaussian(abc, dx, dy)
            f = 1.0 if (not st.risk_gate or in_velocity_obstacle(dom, x, y, vx, vy)) else 0.0
            psi_r = repelling_correction(chi_v, dx, dy, g, st.amplitude_rad, st.max_correction_rad)
            total += f * psi_r
            dist = math.hypot(dx, dy)
            if dist < dom.semi_major_m + st.awareness_m and (dx * vx + dy * vy) < 0.0:
                near = True
            info[f"risk_{i}"] = f
            info[f"G_{i}"] = g
            info[f"psi_r_{i}"] = f * psi_r
        info["psi_r"] = total
        return total, near
