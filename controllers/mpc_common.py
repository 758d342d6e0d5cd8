"""Pieces both MPCs (:mod:`~shipgnc.controllers.nmpc`, :mod:`~shipgnc.controllers.ltv_mpc`) share.

Keep-out ellipse matrices, the current estimate from an observation, the sway low-pass, the
yaw-bias observer of eq. (7) and the per-run tracking state (path tracker, speed loop, observer,
sway filter). No CasADi and no solver here.
"""
from __future__ import annotations

import inspect
import math

from shipgnc.controllers.smc import SpeedPI
from shipgnc.core.path import PathTracker
from shipgnc.models.equations import kinematics
from shipgnc.models.nomoto import NomotoParams


def ellipse_matrix(domain) -> tuple[float, float, float]:
    """(m11, m12, m22) of M with d^T M d = 1 on a ConfP ellipse (North-East, m^-2)."""
    c, s = math.cos(domain.orientation_rad), math.sin(domain.orientation_rad)
    ia, ib = 1.0 / domain.semi_major_m ** 2, 1.0 / domain.semi_minor_m ** 2
    return c * c * ia + s * s * ib, c * s * (ia - ib), s * s * ia + c * c * ib


def current_estimate(obs) -> tuple[float, float]:
    """Current (north, east) in m/s: ground velocity (U, beta) minus water-relative (u, v)."""
    chi = obs.psi + obs.beta
    wx, wy, _ = kinematics(obs.psi, obs.u, obs.v, obs.r)  # eq. (5) without current
    return obs.U * math.cos(chi) - wx, obs.U * math.sin(chi) - wy


#: documented ranges of the MPCs' keyword parameters (ours; :mod:`shipgnc.core.params` checks
#: them, each class its own consistency); names a controller lacks are left out per schema
MPC_RANGES = {"horizon": (2, 400), "dt_s": (0.0, 5.0, "open"), "q_cross": (0.0, 1e6), "q_course": (0.0, 1e6),
              "q_rate": (0.0, 1e6), "r_rudder": (0.0, 1e6), "r_rudder_rate": (0.0, 1e6),
              "terminal_factor": (0.0, 1e6), "bias_gain": (0.0, 10.0), "sway_filter_s": (0.0, 1e4),
              "switch_radius_m": (0.0, 1e5), "margin_m": (0.0, 1e3), "slack_penalty": (0.0, 1e9),
              "max_iter": (1, 10_000), "tol": (0.0, 1.0, "open"), "warm_mu_init": (0.0, 1.0, "open")}


def mpc_ranges(cls) -> dict:
    """The entries of :data:`MPC_RANGES` that ``cls.__init__`` has."""
    names = inspect.signature(cls.__init__).parameters
    return {k: v for k, v in MPC_RANGES.items() if k in names}


class LowPass:
    """First-order filter x+ = x + (h / (tau + h)) (u - x), initialised at the first sample.

    Used on the measured sway v (the drift the prediction models hold constant): the unfiltered
    sway follows the turn and makes the loop oscillate. tau = 0 passes the signal through.
    """

    def __init__(self, tau_s: float, h_s: float):
        self.k = h_s / (tau_s + h_s)
        self.x = None

    def update(self, u: float) -> float:
        self.x = u if self.x is None else self.x + self.k * (u - self.x)
        return self.x


class YawBiasObserver:
    """Estimate the bias b of eq. (7) from the one-step yaw-rate prediction error (rad/s).

    b_{k+1} = b_k + gain T (r_meas - r_pred) / h, r_pred the Euler prediction of eq. (7) from the
    previous sample with the measured rudder; clamped to |b| <= K delta_max. This gives the MPCs
    offset-free steady state against the plant-model mismatch (the tanker-model is course
    unstable and turns with zero rudder, the Nomoto design model is stable and does not).
    """

    def __init__(self, model: NomotoParams, gain: float = 0.3):
        if not (0.0 <= gain <= 1.0):
            raise ValueError(f"bias_gain must be in [0, 1], got {gain!r}")
        self.model, self.gain = model, gain

    def reset(self, h_s: float, rudder_max_rad: float) -> None:
        self.h, self.b, self.prev = h_s, 0.0, None
        self.b_max = abs(self.model.K_per_s) * rudder_max_rad

    def update(self, r: float, delta: float) -> float:
        if self.prev is not None:
            r0, d0 = self.prev
            m = self.model
            r_pred = r0 + self.h * (m.rate_derivative(r0, d0) + self.b / m.T_s)
            self.b += self.gain * m.T_s * (r - r_pred) / self.h
            self.b = min(max(self.b, -self.b_max), self.b_max)
        self.prev = (r, delta)
        return self.b


class TrackingStateMixin:
    """Per-run state both MPCs share: path tracker, speed loop, yaw-bias observer, sway filter.

    Needs ``switch_radius_m``, ``h`` (s), ``model``, ``bias_gain``, ``rudder_max`` (rad) and
    ``sway_filter_s`` (s) on the controller.
    """

    def reset_tracking(self, scenario, plant) -> None:
        self.tracker = PathTracker(scenario.path, self.switch_radius_m)
        self.speed = SpeedPI()
        self.speed.reset(plant, self.h)
        self.U_d = scenario.path.speed_mps
        self.observer = YawBiasObserver(self.model, self.bias_gain)
        self.observer.reset(self.h, self.rudder_max)
        self.sway = LowPass(self.sway_filter_s, self.h)
        self.last_cmd = 0.0
