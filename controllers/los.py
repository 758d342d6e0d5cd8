"""Line-of-sight guidance baselines: LOS, cross-track-dependent LOS and integral LOS (ILOS).

All three feed the same :class:`shipgnc.controllers.smc.SMCAutopilot` as the paper's stack, so the
guidance law is the only difference (``los-smc``, ``ilos-smc``; ``los-smc-vo`` adds the paper's
repelling field and VO gate, eqs. (16)-(25), exactly as :mod:`shipgnc.controllers.vector_field` does).

LOS, look-ahead-based steering (Fossen 2011, Handbook sec. 10.3.2)::

    psi_d = gamma_p - atan(y_e / Delta) (- beta)                                  (LOS)

with y_e the cross-track error of eq. (3) (m, positive to starboard), gamma_p the path angle
(rad), Delta > 0 the look-ahead distance (m) and beta the drift angle (optional drift
compensation, as in eq. 11). The look-ahead is either constant or cross-track dependent, the
variant the paper cites [14] (Lekkas and Fossen 2012)::

    Delta(y_e) = (Delta_max - Delta_min) exp(-k_Delta y_e^2) + Delta_min

(short look-ahead, hence aggressive steering, far from the path; long and smooth on it).

ILOS (Borhaug, Pavlov and Pettersen 2008, CDC, "Integral LOS control for path following of
underactuated marine surface vessels in the presence of constant ocean currents")::

    psi_d     = gamma_p - atan((y_e + sigma y_int) / Delta)
    y_int_dot = Delta y_e / ((y_e + sigma y_int)^2 + Delta^2)

with sigma > 0 the integral gain (1/s... dimensionless here: y_int is in m). The denominator
slows the integration far from the path, which is its anti-windup. Integrated with forward Euler
at the control period. Under a constant side current, LOS without drift compensation keeps a
steady offset y_e = -Delta tan(beta_ss) (beta_ss the crab angle); ILOS drives it to zero.

Choices (ours): Delta = 5.16 m (2 L; the vector field's default is 8 m, and the per-plant design
of :mod:`shipgnc.controllers.design` sets both to the plant's turning radius), Delta_min = 2.58 m (L),
Delta_max = 10.32 m (4 L), k_Delta = 0.1 1/m^2, sigma = 0.1; LOS and ILOS without drift
compensation by default (the classic laws, where ILOS has something to remove); ``los-smc-vo``
with drift compensation on, as ``vf-smc``.
"""
from __future__ import annotations

import math

from shipgnc.controllers.obstacle_field import AvoidanceSettings, ObstacleField
from shipgnc.controllers.path_lookahead import PathLookahead
from shipgnc.controllers.vf_smc import build_cascade, cascade_schema
from shipgnc.core.interfaces import Cascade
from shipgnc.core.path import PathTracker

LOOKAHEAD_MODES = ("constant", "cross-track")


def los_heading(gamma_p: float, y_e: float, delta_m: float, beta: float = 0.0) -> float:
    """psi_d = gamma_p - atan(y_e / Delta) - beta (rad), wrapped to [-pi, pi)."""
    return math.remainder(gamma_p - math.atan(y_e / delta_m) - beta, 2 * math.pi)


def cross_track_lookahead(y_e: float, delta_min_m: float, delta_max_m: float, k_per_m2: float) -> float:
    """Delta(y_e) = (Delta_max - Delta_min) exp(-k y_e^2) + Delta_min (m)."""
    return (delta_max_m - delta_min_m) * math.exp(-k_per_m2 * y_e * y_e) + delta_min_m


class LOSGuidance(PathLookahead):
    """LOS or ILOS guidance: observation -> (psi_d, U_d, info).

    Parameters
    ----------
    lookahead_m : float
        Constant look-ahead Delta (m), > 0.
    lookahead : str
        "constant" or "cross-track" (Delta(y_e) of the module docstring).
    lookahead_min_m, lookahead_max_m : float
        Delta_min, Delta_max (m) of the cross-track-dependent look-ahead.
    lookahead_gain_per_m2 : float
        k_Delta (1/m^2).
    integral_gain : float
        sigma of ILOS (dimensionless); 0 gives plain LOS.
    drift_compensation : bool
        Subtract the measured drift angle beta.
    switch_radius_m : float
        Waypoint switching distance before a segment end (m).
    path_lookahead : bool
        The look-ahead switch of the vector-field guidance (:mod:`shipgnc.controllers.path_lookahead`,
        ours): near a segment's end, switch early when the next leg enters an obstacle's ConfP
        that the present course does not. Acts only with the obstacle field (``avoidance``), the
        reach rule and a next segment, so never in ``los-smc`` and ``ilos-smc``.
    avoidance : dict or None
        None: no obstacle field. A dict (possibly empty): add the repelling field + VO gate
        with these overrides of the scenario's ``[avoidance]`` settings.
    """

    def __init__(self, lookahead_m: float = 5.16, lookahead: str = "constant", lookahead_min_m: float = 2.58,
                 lookahead_max_m: float = 10.32, lookahead_gain_per_m2: float = 0.1, integral_gain: float = 0.0,
                 drift_compensation: bool = False, switch_radius_m: float = 0.0, path_lookahead: bool = True,
                 avoidance: dict | None = None):
        if lookahead not in LOOKAHEAD_MODES:
            raise ValueError(f"lookahead: {lookahead!r} not allowed; allowed: {', '.join(LOOKAHEAD_MODES)}")
        for key, v in (("lookahead_m", lookahead_m), ("lookahead_min_m", lookahead_min_m),
                       ("lookahead_max_m", lookahead_max_m)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"{key} must be finite and > 0 m, got {v!r}")
        if lookahead_max_m < lookahead_min_m:
            raise ValueError("lookahead_max_m must be >= lookahead_min_m")
        for key, v in (("lookahead_gain_per_m2", lookahead_gain_per_m2), ("integral_gain", integral_gain),
                       ("switch_radius_m", switch_radius_m)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{key} must be finite and >= 0, got {v!r}")
        self.lookahead_m, self.mode = float(lookahead_m), lookahead
        self.d_min, self.d_max, self.k_delta = float(lookahead_min_m), float(lookahead_max_m), float(lookahead_gain_per_m2)
        self.sigma, self.drift = float(integral_gain), bool(drift_compensation)
        self.switch_radius_m = float(switch_radius_m)
        self.path_lookahead = bool(path_lookahead)
        self.avoidance_overrides = None if avoidance is None else dict(avoidance)
        self.params = {"lookahead_m": lookahead_m, "lookahead": lookahead, "lookahead_min_m": lookahead_min_m,
                       "lookahead_max_m": lookahead_max_m, "lookahead_gain_per_m2": lookahead_gain_per_m2,
                       "integral_gain": integral_gain, "drift_compensation": drift_compensation,
                       "switch_radius_m": switch_radius_m, "path_lookahead": path_lookahead, "avoidance": avoidance}

    def reset(self, scenario, plant, seed=None) -> None:
        self.tracker = PathTracker(scenario.path, self.switch_radius_m)
        self.speed = scenario.path.speed_mps
        self.dt = scenario.simulation.control_period_s
        self.y_int = 0.0  # ILOS integral state (m)
        self.segment = 0
        self.field = None
        if self.avoidance_overrides is not None:
            self.settings = AvoidanceSettings.from_mapping({**scenario.avoidance, **self.avoidance_overrides})
            if scenario.obstacles and self.settings.enabled:
                self.field = ObstacleField(scenario.obstacles, self.settings, plant.hull_length_m, plant.hull_beam_m)

    def lookahead_at(self, y_e: float) -> float:
        """The look-ahead distance Delta (m) used at cross-track error ``y_e`` (m)."""
        if self.mode == "constant":
            return self.lookahead_m
        return cross_track_lookahead(y_e, self.d_min, self.d_max, self.k_delta)

    def course_on(self, gamma_p: float, y_e: float, y_int: float = 0.0) -> float:
        """The LOS course before drift compensation, psi_d of the module docstring with beta = 0
        (rad), on a segment of path angle ``gamma_p`` at cross-track error ``y_e`` (m) with the
        ILOS integral state ``y_int`` (m): what :meth:`__call__` steers (the look-ahead switch's
        courses)."""
        return los_heading(gamma_p, y_e + self.sigma * y_int, self.lookahead_at(y_e))

    def __call__(self, t, obs):
        y_e, gamma_p, k = self.tracker.update(obs.x, obs.y)
        if self.path_lookahead and self.field is not None:   # on leg k, whose integral is 0 if it is new
            y_e, gamma_p, k = self._lookahead_switch(t, obs, y_e, gamma_p, k,
                                                     self.y_int if k == self.segment else 0.0)
        if k != self.segment:  # a new leg: its offset has nothing to do with the last one's
            self.segment, self.y_int = k, 0.0
        delta = self.lookahead_at(y_e)
        y_eff = y_e + self.sigma * self.y_int
        chi_v = los_heading(gamma_p, y_eff, delta)
        if self.sigma > 0.0:  # Borhaug et al. (2008), forward Euler
            self.y_int += self.dt * delta * y_e / (y_eff * y_eff + delta * delta)
        info = {"y_e": y_e, "gamma_p": gamma_p, "segment": float(k), "lookahead_m": delta,
                "y_int": self.y_int, "chi_v": chi_v}
        U_d, chi_d = self.speed, chi_v
        if self.field is not None:
            psi_r, near = self.field(obs.x, obs.y, chi_v, obs.U, obs.psi + obs.beta, info, t, gamma_p, y_e)
            chi_d = chi_v + psi_r
            ratio = self.field.speed_ratio(near)   # slowed near an obstacle, or for a stand-on target
            if ratio != 1.0:
                U_d = self.speed * ratio
        beta = obs.beta if self.drift else 0.0
        return math.remainder(chi_d - beta, 2 * math.pi), U_d, info


#: documented ranges of the LOS parameters (ours). Lengths up to 1e5 m: the design takes them
#: from the turning circle (up to 2 R), and a hull may be 1 000 m long (the plants' ranges); the
#: full-scale esso-osaka-mss at 2 m/s designs a maximum look-ahead of 1 133 m
LOS_RANGES = {"lookahead_m": (0.0, 1e5, "open"), "lookahead_min_m": (0.0, 1e5, "open"),
              "lookahead_max_m": (0.0, 1e5, "open"), "lookahead_gain_per_m2": (0.0, 100.0),
              "integral_gain": (0.0, 10.0), "switch_radius_m": (0.0, 1e5)}
SCHEMA = cascade_schema(LOSGuidance, LOS_RANGES)


def make_los_smc(**params) -> Cascade:
    """baseline: LOS guidance psi_d = gamma_p - atan(y_e/Delta) + the same SMC autopilot.

    Constant look-ahead unless ``lookahead="cross-track"``.
    """
    return build_cascade("los-smc", SCHEMA, LOSGuidance, params)


def make_ilos_smc(**params) -> Cascade:
    """baseline: integral LOS (Borhaug, Pavlov, Pettersen 2008, sigma = 0.1) + the same SMC autopilot."""
    return build_cascade("ilos-smc", SCHEMA, LOSGuidance, params, {"integral_gain": 0.1})


def make_los_smc_vo(**params) -> Cascade:
    """baseline: LOS + the paper's repelling field/VO gate (eq. 24) + the same SMC autopilot (drift compensated)."""
    return build_cascade("los-smc-vo", SCHEMA, LOSGuidance, params, {"avoidance": {}, "drift_compensation": True})


make_los_smc.schema = make_ilos_smc.schema = make_los_smc_vo.schema = SCHEMA
