"""Time-varying vector-field guidance law, eq. (11), with the obstacle field of eq. (24).

    psi_v = gamma_p - sgn(y_e) atan((|y_e| / Delta)^theta(t, y_e)) - beta        eq. (11)
    theta(t, y_e) = 0.4 |y_e| + 1                                                 (paper, sec. 3)

with y_e the cross-track error of eq. (3) (m), gamma_p the path angle (rad) and beta the drift
angle (rad; drift compensation). Assuming perfect heading tracking this gives eq. (12)-(13):

    y_e_dot = -sgn(y_e) U |y_e|^theta / sqrt(Delta^(2 theta) + |y_e|^(2 theta))

Delta (m) is not given by the paper. Ours: the default Delta = 8 m (3.1 L for the 2.58 m hull),
the smallest value tested with an overshoot below one ship length from 1-20 L offsets on both
model-scale plants (tests/test_closed_loop.py): a smaller Delta makes the guidance loop (rate
U/Delta near the path) faster than the heading loop that the paper's lambda = 0.1 rad/s sets.
The per-plant design (:mod:`shipgnc.controllers.design`) sets Delta to the plant's steady
turning radius at 35 deg (12.0 m on ``paper-tanker``).

Local rate. Writing (|y_e|/Delta)^theta = (|y_e|/Delta) Phi(y_e), Phi = (|y_e|/Delta)^(0.4 |y_e|):
the paper's bound Phi >= 0.86 holds for |y_e|^(0.4 |y_e|) (Delta = 1 m); with eq. (11)'s
(|y_e|/Delta) the minimum is exp(-0.4 Delta / e) at |y_e| = Delta / e, i.e. 0.31 at Delta = 8 m
(0.17 at Delta = 12 m): near Delta/e the field turns toward the path three times more gently
than the linear U/Delta suggests.
(|y_e|/Delta)^theta is evaluated in the log domain so that large offsets saturate cleanly at
pi/2 instead of overflowing.
"""
from __future__ import annotations

import math

from shipgnc.controllers.obstacle_field import AvoidanceSettings, ObstacleField
from shipgnc.controllers.path_lookahead import PathLookahead
from shipgnc.core.path import PathTracker

HALF_PI = 0.5 * math.pi


def theta_paper(y_e: float) -> float:
    """theta(t, y_e) = 0.4 |y_e| + 1 (y_e in m)."""
    return 0.4 * abs(y_e) + 1.0


def vector_field_angle(y_e: float, delta_m: float, theta: float) -> float:
    """atan((|y_e|/Delta)^theta) in [0, pi/2) (rad), overflow-safe."""
    ratio = abs(y_e) / delta_m
    if ratio == 0.0:   # y_e = 0, or so small that |y_e| / Delta underflows: the limit, 0
        return 0.0
    exponent = theta * math.log(ratio)
    if exponent > 700.0:
        return HALF_PI
    return math.atan(math.exp(exponent))


def vector_field_course(gamma_p: float, y_e: float, delta_m: float, theta: float) -> float:
    """gamma_p - sgn(y_e) atan((|y_e|/Delta)^theta): the desired course before drift compensation."""
    return gamma_p - math.copysign(vector_field_angle(y_e, delta_m, theta), y_e)


def cross_track_rate(y_e: float, U: float, delta_m: float, theta: float) -> float:
    """Closed form eq. (13) of y_e_dot under perfect heading tracking (m/s)."""
    if y_e == 0.0:
        return 0.0
    a = abs(y_e)
    log_ratio = theta * (math.log(a) - math.log(delta_m))
    # |y|^th / sqrt(D^2th + |y|^2th) = 1 / sqrt(1 + (D/|y|)^2th)
    return -math.copysign(U / math.sqrt(1.0 + math.exp(-2.0 * log_ratio)) if log_ratio > -350 else 0.0, y_e)


class VectorFieldGuidance(PathLookahead):
    """Guidance of eq. (11) (+ eq. 24 with obstacles): observation -> (psi_d, U_d, info).

    Parameters
    ----------
    delta_m : float
        Delta of eq. (11) (m), > 0. Default 8 m (3.1 L, ours; the per-plant design uses the
        turning radius).
    theta_gain_per_m, theta_offset : float
        theta = theta_gain_per_m |y_e| + theta_offset (paper: 0.4 1/m and 1).
    drift_compensation : bool
        Subtract the drift angle beta (paper: yes).
    switch_radius_m : float
        Waypoint switching distance before a segment end (m).
    path_lookahead : bool
        The look-ahead switch (ours, docs/AVOIDANCE.md "Paths with turns"): within the reach
        horizon H of a segment's end, switch to the next segment early when the next leg (from
        its waypoint, or the course the guidance would choose on it) enters within H the ConfP
        of an obstacle beyond the waypoint and the present course does not. Acts only with
        obstacles, the reach rule and a next segment (never on single-leg paths).
    avoidance : dict, optional
        Overrides of :class:`AvoidanceSettings` (merged over the scenario's ``[avoidance]``).
    """

    def __init__(self, delta_m: float = 8.0, theta_gain_per_m: float = 0.4, theta_offset: float = 1.0,
                 drift_compensation: bool = True, switch_radius_m: float = 0.0, path_lookahead: bool = True,
                 avoidance: dict | None = None):
        if not (math.isfinite(delta_m) and delta_m > 0):
            raise ValueError(f"delta_m must be finite and > 0 m, got {delta_m!r}")
        if not (theta_offset >= 1.0 and theta_gain_per_m >= 0.0):
            raise ValueError("theta_offset must be >= 1 and theta_gain_per_m >= 0 (theta >= 1 keeps USGES)")
        self.params = {"delta_m": delta_m, "theta_gain_per_m": theta_gain_per_m, "theta_offset": theta_offset,
                       "drift_compensation": drift_compensation, "switch_radius_m": switch_radius_m,
                       "path_lookahead": path_lookahead, "avoidance": dict(avoidance or {})}
        self.delta_m = delta_m
        self.k_theta = theta_gain_per_m
        self.theta0 = theta_offset
        self.drift = drift_compensation
        self.switch_radius_m = switch_radius_m
        self.path_lookahead = path_lookahead
        self.avoidance_overrides = dict(avoidance or {})

    def reset(self, scenario, plant, seed=None) -> None:
        self.tracker = PathTracker(scenario.path, self.switch_radius_m)
        self.speed = scenario.path.speed_mps
        settings = AvoidanceSettings.from_mapping({**scenario.avoidance, **self.avoidance_overrides})
        self.settings = settings
        self.field = (ObstacleField(scenario.obstacles, settings, plant.hull_length_m, plant.hull_beam_m)
                      if scenario.obstacles and settings.enabled else None)

    def course_on(self, gamma_p: float, y_e: float, y_int: float = 0.0) -> float:
        """eq. (11) before drift compensation on a segment of path angle ``gamma_p`` at
        cross-track error ``y_e`` (m) (the look-ahead switch's courses; ``y_int`` unused)."""
        return vector_field_course(gamma_p, y_e, self.delta_m, self.k_theta * abs(y_e) + self.theta0)

    def __call__(self, t, obs):
        y_e, gamma_p, k = self.tracker.update(obs.x, obs.y)
        if self.path_lookahead and self.field is not None:
            y_e, gamma_p, k = self._lookahead_switch(t, obs, y_e, gamma_p, k)
        theta = self.k_theta * abs(y_e) + self.theta0
        chi_v = vector_field_course(gamma_p, y_e, self.delta_m, theta)
        beta = obs.beta if self.drift else 0.0
        info = {"y_e": y_e, "gamma_p": gamma_p, "segment": float(k), "theta": theta, "chi_v": chi_v}
        U_d = self.speed
        chi_d = chi_v
        if self.field is not None:
            psi_r, near = self.field(obs.x, obs.y, chi_v, obs.U, obs.psi + obs.beta, info, t, gamma_p, y_e)
            chi_d = chi_v + psi_r
            ratio = self.field.speed_ratio(near)   # slowed near an obstacle, or for a stand-on target
            if ratio != 1.0:
                U_d = self.speed * ratio
        psi_d = math.remainder(chi_d - beta, math.tau)
        return psi_d, U_d, info
