"""Rudder servo and propeller shaft: the actuator model shared by every plant.

Rudder (state ``delta``, rad): a first-order servo with a rate limit,

    delta_dot = clip((delta_c - delta) / T_delta, -rate_max, rate_max),   |delta_c| <= delta_max.

* ``delta_max`` = 35 deg: the paper's Assumption 3.
* ``rate_max``: SOLAS II-1 Reg. 29.3.2 asks for 35 deg on one side to 30 deg on the other in at
  most 28 s, i.e. 65/28 = 2.32 deg/s at full scale. Time scales with sqrt(lambda) under Froude
  scaling, so a rate scales with 1/sqrt(lambda): 2.32 * sqrt(325/2.58) = 26.1 deg/s for the
  2.58 m model.  (Our choice; the paper gives no rate.)
* ``T_delta`` = 0.1 s: a model-scale servo (our choice) that never overshoots its command.

Propeller (state ``n``, rev/s): first-order shaft dynamics ``n_dot = (n_c - n) / T_n`` with
``T_n`` = 0.5 s (our choice for an electric model-scale drive) and ``0 <= n_c <= n_max`` = 20 rev/s (the tanker-model needs 10.75 rev/s for 0.5 m/s and
15.8 rev/s for the Froude equivalent of its 16 kn top speed).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: Froude scale factor between the Esso Osaka (325 m) and the paper's 2.58 m hull.
LAMBDA_PAPER = 325.0 / 2.58
SOLAS_RUDDER_RATE_FULL_SCALE_RAD_S = math.radians(65.0 / 28.0)


@dataclass(frozen=True)
class ActuatorLimits:
    """Actuator limits and servo constants (SI units, radians).

    Parameters
    ----------
    rudder_max_rad : float
        Rudder saturation |delta| <= rudder_max_rad (rad). Paper: 35 deg.
    rudder_rate_max_rad_s : float
        Rudder rate limit (rad/s). Default: SOLAS rate Froude-scaled to the 2.58 m model.
    rudder_time_constant_s : float
        Rudder servo time constant (s).
    propeller_max_rps, propeller_min_rps : float
        Shaft-speed command range (rev/s).
    propeller_time_constant_s : float
        Shaft time constant (s).
    """

    rudder_max_rad: float = math.radians(35.0)
    rudder_rate_max_rad_s: float = SOLAS_RUDDER_RATE_FULL_SCALE_RAD_S * math.sqrt(LAMBDA_PAPER)
    rudder_time_constant_s: float = 0.1
    propeller_max_rps: float = 20.0
    propeller_min_rps: float = 0.0
    propeller_time_constant_s: float = 0.5

    #: documented ranges (checked where a table of these fields is read: campaign plant_params)
    PARAM_RANGES = {"rudder_max_rad": (0.0, math.pi / 2, "open"), "rudder_rate_max_rad_s": (0.0, 100.0, "open"),
                    "rudder_time_constant_s": (1e-3, 1e4), "propeller_max_rps": (0.0, 1e3, "open"),
                    "propeller_min_rps": (0.0, 1e3), "propeller_time_constant_s": (1e-3, 1e4)}

    def __post_init__(self) -> None:
        for name in ("rudder_max_rad", "rudder_rate_max_rad_s", "rudder_time_constant_s",
                     "propeller_max_rps", "propeller_time_constant_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"ActuatorLimits.{name} must be finite and > 0, got {value!r}")
        if not (0.0 <= self.propeller_min_rps < self.propeller_max_rps):
            raise ValueError("ActuatorLimits.propeller_min_rps must be in [0, propeller_max_rps)")
        if self.rudder_max_rad > math.pi / 2:
            raise ValueError("ActuatorLimits.rudder_max_rad must be in (0, pi/2]")

    def symbolic_rates(self, ca, delta, n, delta_c, n_c):
        """Return (delta_dot, n_dot) as CasADi expressions (commands saturated first)."""
        dc = ca.fmin(ca.fmax(delta_c, -self.rudder_max_rad), self.rudder_max_rad)
        nc = ca.fmin(ca.fmax(n_c, self.propeller_min_rps), self.propeller_max_rps)
        rate = self.rudder_rate_max_rad_s
        delta_dot = ca.fmin(ca.fmax((dc - delta) / self.rudder_time_constant_s, -rate), rate)
        n_dot = (nc - n) / self.propeller_time_constant_s
        return delta_dot, n_dot
