"""First-order nonlinear Nomoto model with bias, eq. (7), on the kinematics of eq. (5).

    T r_dot + n3 r^3 + n1 r = K delta + b0                                     eq. (7)

State ``(x, y, psi, u, r, delta, n)``; the ship does not sway (v = 0). Surge follows the shaft
through a first-order lag ``u_dot = (k_u n - u) / T_u`` (our choice: the paper gives no surge
model for its Nomoto plant); ``k_u`` defaults to the straight-line speed per rev/s of the
``tanker-model`` plant so both built-in plants answer the same propeller command alike.

Units of n3. The paper prints T = 7.7515, K = 0.1129, n3 = 0.0669 without units. With r in
rad/s, a 20/20 zigzag of this ship turns at about 0.03 rad/s, so n3 r^3 ~ 2e-6 against
r ~ 3e-2: four orders of magnitude below the linear term, hence unidentifiable from that test.
With r in deg/s (r ~ 2 deg/s) the two are of the same order. We therefore read n3 as
0.0669 s^2/deg^2 = 0.0669 * (180/pi)^2 = 219.6 s^2/rad^2 (``PAPER_NOMOTO``); the literal
SI reading is kept as ``PAPER_NOMOTO_RAD_READING``. K (1/s) and T (s) are unit-free in angle.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from shipgnc.models.actuators import ActuatorLimits
from shipgnc.models.base import Observation, SymbolicPlant, _new_observation, observation
from shipgnc.models.equations import ground_speed_and_drift, kinematics, nomoto_rate

DEG2_PER_RAD2 = (180.0 / math.pi) ** 2
#: straight-line speed per shaft rev/s of the tanker-model plant (m/s per rev/s):
#: 60 D / n'_eq with D = 9.10/125.97 m and n'_eq = 93.2 (see :mod:`shipgnc.models.abkowitz`)
TANKER_SPEED_PER_RPS = 0.046495


@dataclass(frozen=True)
class NomotoParams:
    """Parameters of eq. (7) in SI radians.

    Parameters
    ----------
    T_s : float
        Time constant T (s), > 0.
    K_per_s : float
        Rudder gain K (1/s), != 0; positive rudder gives positive (starboard) yaw rate.
    n3_s2_per_rad2 : float
        Cubic coefficient n3 (s^2/rad^2), >= 0.
    n1 : float
        Linear coefficient (1 for a course-stable ship, -1 unstable).
    b0_rad_s : float
        Constant bias b0 (rad/s), e.g. a propeller-induced yaw moment.
    """

    T_s: float
    K_per_s: float
    n3_s2_per_rad2: float = 0.0
    n1: float = 1.0
    b0_rad_s: float = 0.0

    #: documented ranges (checked where a table of these fields is read: campaign plant_params,
    #: a controller's design model); K_per_s != 0 is checked by ``__post_init__``
    #: T_s and n3 grow like L/U and (L/U)^2: the design model of the full-scale esso-osaka-mss at
    #: 1.2 m/s identifies with T = 1.4e4 s and n3 = 1.6e7 s^2 (controllers/design.py), which the
    #: former bounds 1e4 s and 1e6 s^2 refused (a valid scenario exited 2 naming a field nobody wrote)
    PARAM_RANGES = {"T_s": (0.0, 1e6, "open"), "K_per_s": (-100.0, 100.0), "n3_s2_per_rad2": (0.0, 1e12),
                    "n1": (-100.0, 100.0), "b0_rad_s": (-10.0, 10.0)}

    def __post_init__(self) -> None:
        for name in ("T_s", "K_per_s", "n3_s2_per_rad2", "n1", "b0_rad_s"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"NomotoParams.{name} must be finite")
        if self.T_s <= 0.0:
            raise ValueError(f"NomotoParams.T_s must be > 0 s, got {self.T_s}")
        if self.K_per_s == 0.0:
            raise ValueError("NomotoParams.K_per_s must be non-zero")
        if self.n3_s2_per_rad2 < 0.0:
            raise ValueError("NomotoParams.n3_s2_per_rad2 must be >= 0")

    @classmethod
    def from_degrees(cls, T_s: float, K_per_s: float, n3_s2_per_deg2: float, n1: float = 1.0,
                     b0_deg_s: float = 0.0) -> "NomotoParams":
        """Build from a parameter set identified with r in deg/s (n3 in s^2/deg^2)."""
        return cls(T_s, K_per_s, n3_s2_per_deg2 * DEG2_PER_RAD2, n1, math.radians(b0_deg_s))

    def rate_derivative(self, r, delta):
        """r_dot (rad/s^2) of eq. (7) with these parameters; floats, arrays or CasADi expressions.

        Parameters
        ----------
        r : float, array or CasADi expression
            Yaw rate (rad/s).
        delta : float, array or CasADi expression
            Rudder angle (rad).
        """
        return nomoto_rate(r, delta, self.T_s, self.K_per_s, self.n3_s2_per_rad2, self.n1, self.b0_rad_s)

    def steady_rate(self, delta_rad: float) -> float:
        """Steady yaw rate (rad/s) for a constant rudder (real root of the cubic).

        Memoised on the parameters and the angle: a controller reset asks for it every run.
        """
        return _steady_rate(float(self.n3_s2_per_rad2), float(self.n1),
                            float(self.K_per_s * delta_rad + self.b0_rad_s))


@functools.lru_cache(maxsize=1024)
def _steady_rate(n3: float, n1: float, forcing: float) -> float:
    roots = np.roots([n3, 0.0, n1, -forcing] if n3 > 0 else [n1, -forcing])
    real = roots[np.abs(roots.imag) < 1e-9].real
    return float(real[np.argmin(np.abs(real))]) if real.size else float("nan")


#: the paper's identified parameters, n3 read per deg^2 (see module docstring)
PAPER_NOMOTO = NomotoParams.from_degrees(T_s=7.7515, K_per_s=0.1129, n3_s2_per_deg2=0.0669)
#: the same numbers read literally in SI radians (n3 = 0.0669 s^2/rad^2)
PAPER_NOMOTO_RAD_READING = NomotoParams(T_s=7.7515, K_per_s=0.1129, n3_s2_per_rad2=0.0669)


@dataclass(frozen=True)
class NomotoPlant(SymbolicPlant):
    """Nomoto steering plant (``nomoto``): eq. (7) + eq. (5) + actuators.

    Parameters
    ----------
    params : NomotoParams
        Steering parameters (default: the paper's, n3 per deg^2).
    actuators : ActuatorLimits
        Rudder and shaft limits.
    length_m, beam_m : float
        Hull outline used for clearance (paper: 2.58 m x 0.43 m).
    speed_per_rps : float
        Straight-line surge speed per shaft rev/s (m/s per rev/s).
    surge_time_constant_s : float
        Surge lag T_u (s).
    current_ned_mps : tuple
        Constant current (north, east) in m/s.
    """

    params: NomotoParams = PAPER_NOMOTO
    actuators: ActuatorLimits = field(default_factory=ActuatorLimits)
    length_m: float = 2.58
    beam_m: float = 0.43
    speed_per_rps: float = TANKER_SPEED_PER_RPS
    surge_time_constant_s: float = 5.0
    current_ned_mps: tuple[float, float] = (0.0, 0.0)

    name = "nomoto"
    state_names = ("x", "y", "psi", "u", "r", "delta", "n")
    #: documented ranges (checked where a table of these fields is read: campaign plant_params)
    PARAM_RANGES = {"length_m": (0.0, 1000.0, "open"), "beam_m": (0.0, 200.0, "open"),
                    "speed_per_rps": (0.0, 100.0, "open"), "surge_time_constant_s": (1e-3, 1e4)}

    def __post_init__(self) -> None:
        for key in ("length_m", "beam_m", "speed_per_rps", "surge_time_constant_s"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"NomotoPlant.{key} must be finite and > 0, got {value!r}")

    @property
    def hull_length_m(self) -> float:
        return self.length_m

    @property
    def hull_beam_m(self) -> float:
        return self.beam_m

    def symbolic_derivatives(self, x, u):
        psi, surge, r, delta, n = x[2], x[3], x[4], x[5], x[6]
        xd, yd, psid = kinematics(psi, surge, 0.0, r, self.current_ned_mps, lib=ca)
        delta_dot, n_dot = self.actuators.symbolic_rates(ca, delta, n, u[0], u[1])
        u_dot = (self.speed_per_rps * n - surge) / self.surge_time_constant_s
        r_dot = self.params.rate_derivative(r, delta)
        return ca.vertcat(xd, yd, psid, u_dot, r_dot, delta_dot, n_dot)

    def observe(self, x) -> Observation:
        px, py, psi, surge, r, delta, n = x.tolist()
        cx, cy = self.current_ned_mps
        if cx == 0.0 and cy == 0.0:
            return _new_observation(Observation, (px, py, psi, surge, 0.0, r, abs(surge), 0.0, delta, n))
        return observation(px, py, psi, surge, 0.0, r, delta, n, self.current_ned_mps)

    def observe_array(self, states):
        states = np.asarray(states, dtype=float)
        psi, surge = states[:, 2], states[:, 3]
        zero = np.zeros_like(surge)
        speed, beta = ground_speed_and_drift(psi, surge, zero, self.current_ned_mps)
        return {"x": states[:, 0], "y": states[:, 1], "psi": psi, "u": surge, "v": zero,
                "r": states[:, 4], "U": speed, "beta": beta, "delta": states[:, 5], "n": states[:, 6]}

    def propeller_for_speed(self, speed_mps: float) -> float:
        return speed_mps / self.speed_per_rps

    def initial_state(self, x_m, y_m, psi_rad, speed_mps, yaw_rate_rad_s=0.0):
        return np.array([x_m, y_m, psi_rad, speed_mps, yaw_rate_rad_s, 0.0,
                         self.propeller_for_speed(speed_mps)], dtype=float)
