"""Integral sliding-mode heading autopilot on the first-order nonlinear Nomoto model, eqs. (8)-(10),
and a surge-speed controller on the propeller.

    s0 = psi~ + lambda int psi~,   s = s0_dot + lambda s0 = r - r_d + 2 lambda psi~ + lambda^2 int psi~   eq. (8)
    sigma = r - s = r_d - 2 lambda psi~ - lambda^2 int psi~
    delta = (1/K) (T sigma_dot + (n3 r^2 + n1) sigma - K_d s - eta sat(s / phi))                       eq. (10)

so that ``T s_dot = -(n3 r^2 + n1 + K_d) s - eta sat(s/phi) + b0`` (eq. 9): s -> 0 for |b0| <= eta,
and on s = 0 the heading error obeys a double pole at -lambda. Paper: lambda = 0.1 rad/s,
K_d = 0.4, eta = 1 (rad/s), design model T = 7.7515 s, K = 0.1129 1/s, n3 = 0.0669 s^2/deg^2.

Choices where the paper is silent (ours):

* ``sgn`` is replaced by ``sat(s/phi)`` with boundary layer phi = 0.5 rad/s (the paper uses "the
  saturation function" against chattering but gives no width). Inside the layer the law is
  linear with gain (K_d + eta/phi)/K on s.
* The guidance output is treated as a set-point: r_d = r_d_dot = 0, so
  sigma_dot = -2 lambda r - lambda^2 psi~ needs no differentiation of psi_d.
* Anti-windup: the integral of psi~ is frozen while the rudder command saturates and psi~ would
  drive it further (clamping).
* Heading error psi~ = wrap(psi - psi_d) in [-pi, pi).
* Optional (``reference_model=True``, off by default): psi_d passes through a critically damped
  second-order reference model (omega 0.3 rad/s) whose rate is limited to 80 % of the design
  model's full-rudder turning rate; then r_d and r_d_dot are the reference's.
"""
from __future__ import annotations

import functools
import math

from shipgnc.models.nomoto import PAPER_NOMOTO, NomotoParams


class HeadingSMC:
    """Heading autopilot of eq. (10). Parameters in SI (rad, s); see the module docstring."""

    def __init__(self, model: NomotoParams = PAPER_NOMOTO, lam: float = 0.1, K_d: float = 0.4,
                 eta: float = 1.0, boundary_layer: float = 0.5, anti_windup: bool = True,
                 reference_model: bool = False,
                 reference_omega_rad_s: float = 0.3, reference_rate_fraction: float = 0.8):
        for name, v in (("lam", lam), ("K_d", K_d), ("eta", eta), ("boundary_layer", boundary_layer)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"HeadingSMC.{name} must be finite and > 0, got {v!r}")
        self.model = model
        self.lam, self.K_d, self.eta, self.phi = lam, K_d, eta, boundary_layer
        self.anti_windup = anti_windup
        self.use_reference = reference_model
        self.omega_ref = reference_omega_rad_s
        # never ask for more than this fraction of the design model's full-rudder turning rate
        self.rate_fraction = reference_rate_fraction
        self.params = {"T_s": model.T_s, "K_per_s": model.K_per_s, "n3_s2_per_rad2": model.n3_s2_per_rad2,
                       "n1": model.n1, "lam": lam, "K_d": K_d, "eta": eta, "boundary_layer": boundary_layer,
                       "anti_windup": anti_windup,
                       "reference_model": reference_model, "reference_omega_rad_s": reference_omega_rad_s,
                       "reference_rate_fraction": reference_rate_fraction}

    def reset(self, dt_s: float, rudder_max_rad: float) -> None:
        self.z = 0.0          # integral of the heading error (rad s)
        self.dt = dt_s
        self._two_lam, self._lam2 = 2.0 * self.lam, self.lam * self.lam
        self.rudder_max = rudder_max_rad
        self.psi_ref = None   # reference-model state, set from the first measurement
        self.r_ref = 0.0
        self.r_ref_max = self.rate_fraction * abs(self.model.steady_rate(rudder_max_rad))

    def _reference(self, psi: float, r: float, psi_d: float) -> tuple[float, float, float]:
        """Rate-limited, critically damped second-order reference model: (psi_ref, r_d, r_d_dot)."""
        if self.psi_ref is None:
            self.psi_ref, self.r_ref = psi, r
        w, dt = self.omega_ref, self.dt
        acc = w * w * math.remainder(psi_d - self.psi_ref, math.tau) - 2.0 * w * self.r_ref
        r_new = min(max(self.r_ref + acc * dt, -self.r_ref_max), self.r_ref_max)
        acc = (r_new - self.r_ref) / dt
        self.r_ref = r_new
        self.psi_ref = math.remainder(self.psi_ref + r_new * dt, math.tau)
        return self.psi_ref, r_new, acc

    def __call__(self, psi: float, r: float, psi_d: float) -> tuple[float, dict]:
        m = self.model
        if self.use_reference:
            psi_d, r_d, r_d_dot = self._reference(psi, r, psi_d)
        else:
            r_d = r_d_dot = 0.0
        err = math.remainder(psi - psi_d, math.tau)
        z = self.z
        # 2 lam and lam^2 formed once (Python multiplies left to right: the same floats)
        two_lam, lam2 = self._two_lam, self._lam2
        sigma = r_d - two_lam * err - lam2 * z
        sigma_dot = r_d_dot - two_lam * (r - r_d) - lam2 * err
        s = r - sigma
        q = s / self.phi   # sat(s / phi) = s / phi clipped to [-1, 1]
        q = -1.0 if q < -1.0 else 1.0 if q > 1.0 else q
        delta = (m.T_s * sigma_dot + (m.n3_s2_per_rad2 * r * r + m.n1) * sigma
                 - self.K_d * s - self.eta * q) / m.K_per_s
        if not (self.anti_windup and abs(delta) >= self.rudder_max and (delta > 0) == (err < 0)):
            z = self.z = z + err * self.dt
        return delta, {"psi_err": err, "s": s, "int_psi_err": z, "delta_smc": delta, "psi_ref": psi_d,
                       "r_ref": r_d}


class SpeedPI:
    """Surge speed controller: propeller feedforward from the plant's steady state + PI on u.

    n_c = n_ff(U_d) + kp (U_d - u) + ki int (U_d - u), with the integral clamped while the shaft
    command saturates. Gains in rev/s per m/s (ours: kp = 20, ki = 2).
    """

    def __init__(self, kp_rps_per_mps: float = 20.0, ki_rps_per_m: float = 2.0):
        self.kp, self.ki = kp_rps_per_mps, ki_rps_per_m
        self.params = {"kp_rps_per_mps": kp_rps_per_mps, "ki_rps_per_m": ki_rps_per_m}

    def reset(self, plant, dt_s: float) -> None:
        # the self-propulsion point is solved once per reference speed of the run, not every step
        self.ff = functools.lru_cache(maxsize=16)(plant.propeller_for_speed)
        lo, hi = plant.input_bounds()
        # Python floats: NumPy scalars would make every comparison below (each step) 3x dearer
        self.lo, self.hi = float(lo[1]), float(hi[1])
        self.dt = dt_s
        self.z = 0.0
        self._ff_U = self._ff_n = math.nan   # the last (U_d, feed-forward) pair; NaN never equals

    def _feed_forward(self, U_d: float) -> float:
        n_ff = self.ff(U_d)
        self._ff_U, self._ff_n = U_d, n_ff
        return n_ff

    def __call__(self, u: float, U_d: float) -> float:
        err = U_d - u
        z = self.z
        # the feed-forward of the last reference speed, without the cache's hashing (same float)
        n_ff = self._ff_n if U_d == self._ff_U else self._feed_forward(U_d)
        n = n_ff + self.kp * err + self.ki * z
        lo, hi = self.lo, self.hi
        if (lo < n < hi) or (n >= hi and err < 0) or (n <= lo and err > 0):
            self.z = z + err * self.dt
        return n


class SMCAutopilot:
    """Autopilot = :class:`HeadingSMC` on the rudder + :class:`SpeedPI` on the propeller."""

    def __init__(self, heading: HeadingSMC | None = None, speed: SpeedPI | None = None):
        self.heading = heading or HeadingSMC()
        self.speed = speed or SpeedPI()
        self.params = {"heading": self.heading.params, "speed": self.speed.params}

    def reset(self, scenario, plant, seed=None) -> None:
        dt = scenario.simulation.control_period_s
        self.heading.reset(dt, plant.actuators.rudder_max_rad)
        self.speed.reset(plant, dt)

    def __call__(self, t, obs, psi_d, U_d):
        delta, info = self.heading(obs.psi, obs.r, psi_d)
        return (delta, self.speed(obs.u, U_d)), info
