"""Modified Abkowitz 3-DOF manoeuvring model, eqs. (26)-(27) (plant ``tanker-model``).

Accelerations (prime system I, U the instantaneous speed through water):

    u_dot = (U^2/L)   f1' / (m' - X'_udot)                                    eq. (26)
    v_dot = (U^2/L)   [(I'_z - N'_rdot) f2' - (m' x'_G - Y'_rdot) f3'] / f4'
    r_dot = (U^2/L^2) [(m' - Y'_vdot) f3' - (m' x'_G - N'_vdot) f2'] / f4'

with, in primes (u' = u/U, v' = v/U, r' = r L/U, n' = 60 n D/U, c' = c/U, dc = c' - c0'):

    f1' = eta1 u'^2 + eta2 n' u' + eta3 n'^2 - C_R + X_vv v'^2 + X_ee e^2
          + (X_rr + m' x'_G) r'^2 + (X_vr + m') v' r' + X_vvrr v'^2 r'^2          eq. (27)
    f2' = Y_0 (uA'/2)^2 + Y_v v' - Y_delta dc v' + (Y_r - m' u') r' + Y_delta/2 dc r'
          + Y_delta delta + Y_rrv r'^2 v' + Y_eee e^3
    f3' = N_0 (uA'/2)^2 + N_v v' - N_delta dc v' + (N_r - m' x'_G u') r' + N_delta/2 dc r'
          + N_delta delta + N_rrv r'^2 v' + N_eee e^3
    f4' = (m' - Y'_vdot)(I'_z - N'_rdot) - (m' x'_G - N'_vdot)(m' x'_G - Y'_rdot)

Choices where the sources are silent or inconsistent (ours, documented in docs/MODELS.md):

* Effective rudder angle ``e = delta - v'/c' + r'/(2 c')``: the angle of attack at a rudder at
  x = -L/2 (local sway v - r L/2). The MSS file prints a product; the reference's "usual
  definition" has the flow terms with the other sign convention. Ours is the one for which the
  rudder damps sway and yaw with Y_delta > 0, N_delta < 0, and it is exactly the structure of
  the printed N-equation. The printed Y-equation has the opposite signs on its two (c - c0)
  terms, which would make extra rudder inflow destabilise sway; we use the signs consistent with
  e (and with the N-equation): -Y_delta dc v' and +Y_delta/2 dc r'.
* Shaft rate in the thrust terms: n' = 60 n D / U (n in rev/s, i.e. the shaft speed in rpm
  times D / U). With this reading the self-propulsion point is n' = 93.2, and the MSS file's
  0.68 rps (40.8 rpm) at full scale propels the ship at 7.7 kn, next to the file's initial
  8 kn; the alternative n L / U would need 1.6 rps for 4.6 kn and a propeller race that needs
  9 deg of rudder to hold a straight course. At model scale (lambda = 125.97) the paper's
  0.5 m/s needs 10.75 rev/s.
* c0 is the rudder inflow at the self-propulsion point at the current speed (u' = 1,
  n' = n'_eq, eta3 n'^2 + eta2 n' + eta1 = C_R), so dc = 0 in steady straight motion at any speed
  and the model carries no hidden nominal speed.
* Sign of the rudder: the coefficient set turns the ship to port for positive delta
  (N_delta < 0); the plant input follows the Nomoto convention (positive rudder, positive yaw
  rate), so delta_Abkowitz = -delta.
* U is floored at a Froude number of 1e-3 (5 mm/s for the 2.58 m hull) inside the
  non-dimensionalisation to keep the model defined at rest.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from shipgnc.models.actuators import ActuatorLimits
from shipgnc.models.base import SurgeSwayYawObservation, SymbolicPlant
from shipgnc.models.equations import kinematics
from shipgnc.models.esso_osaka import ESSO_OSAKA, EssoOsakaCoefficients, HullParticulars, froude_scaled_particulars

# U floor as a Froude number (1e-3 sqrt(g L)): scale-consistent, keeps the model defined at rest
_U_FLOOR_FROUDE = 1e-3


def self_propulsion_n_prime(c: EssoOsakaCoefficients) -> float:
    """n' = 60 n D / U of steady straight motion: root of eta3 n'^2 + eta2 n' + eta1 - C_R = 0."""
    a, b, cc = c.eta3, c.eta2, c.eta1 - c.CR
    disc = b * b - 4 * a * cc
    if a <= 0 or disc < 0:
        raise ValueError("thrust coefficients have no positive self-propulsion point")
    return (-b + math.sqrt(disc)) / (2 * a)


def rudder_inflow(ca, hull: HullParticulars, u, n):
    """(uA_inf, c): induced axial velocity behind the propeller and rudder inflow speed (m/s)."""
    w, D = hull.wake_fraction, hull.propeller_diameter_m
    ua = (1 - w) * u
    uA = -ua + ca.sqrt(ua ** 2 + (8.0 / math.pi) * hull.thrust_coefficient_KT * (n * D) ** 2)
    Ap = math.pi * D ** 2 / 4.0
    Ar = hull.rudder_area_m2
    c = ca.sqrt(((Ap / Ar) * (ua + hull.rudder_flow_factor_k * uA)) ** 2 + ((Ar - Ap) / Ar) * ua ** 2)
    return uA, c


def abkowitz_accelerations(ca, coef: EssoOsakaCoefficients, hull: HullParticulars,
                           u, v, r, delta_abk, n, n_eq_prime: float):
    """(u_dot, v_dot, r_dot) of eqs. (26)-(27); ``coef`` entries may be CasADi symbols.

    ``n_eq_prime`` is the self-propulsion n' that fixes c0 (a number, so that identification
    with symbolic thrust coefficients keeps the same rudder-inflow reference as the plant).
    """
    L = hull.length_m
    U = ca.sqrt(u ** 2 + v ** 2 + _U_FLOOR_FROUDE ** 2 * 9.81 * L)
    up, vp, rp = u / U, v / U, r * L / U
    npr = 60.0 * n * hull.propeller_diameter_m / U
    uA, c = rudder_inflow(ca, hull, u, n)
    cp, uAp = c / U, uA / U
    # at U = 1 m/s, c0' = c0
    _, c0_unit = rudder_inflow(math_ops, hull, 1.0, n_eq_prime / (60.0 * hull.propeller_diameter_m))
    dc = cp - c0_unit
    e = delta_abk - vp / cp + rp / (2.0 * cp)
    mxg = coef.m * hull.xG_nd
    f1 = (coef.eta1 * up ** 2 + coef.eta2 * npr * up + coef.eta3 * npr ** 2 - coef.CR
          + coef.Xvv * vp ** 2 + coef.Xee * e ** 2 + (coef.Xrr + mxg) * rp ** 2
          + coef.Xvr_plus_m * vp * rp + coef.Xvvrr * vp ** 2 * rp ** 2)
    bias = (uAp / 2.0) ** 2
    f2 = (coef.Y0 * bias + coef.Yv * vp - coef.Ydelta * dc * vp + (coef.Yr - coef.m * up) * rp
          + 0.5 * coef.Ydelta * dc * rp + coef.Ydelta * delta_abk + coef.Yrrv * rp ** 2 * vp
          + coef.Yeee * e ** 3)
    f3 = (coef.N0 * bias + coef.Nv * vp - coef.Ndelta * dc * vp + (coef.Nr - mxg * up) * rp
          + 0.5 * coef.Ndelta * dc * rp + coef.Ndelta * delta_abk + coef.Nrrv * rp ** 2 * vp
          + coef.Neee * e ** 3)
    f4 = coef.m_minus_Yvdot * coef.Iz_minus_Nrdot - mxg * mxg
    scale = U ** 2 / L
    u_dot = scale * f1 / coef.m_minus_Xudot
    v_dot = scale * (coef.Iz_minus_Nrdot * f2 - mxg * f3) / f4
    r_dot = scale / L * (coef.m_minus_Yvdot * f3 - mxg * f2) / f4
    return u_dot, v_dot, r_dot


class _MathOps:
    """The two functions :func:`rudder_inflow` needs, on floats."""

    sqrt = staticmethod(math.sqrt)


math_ops = _MathOps()


@dataclass(frozen=True)
class AbkowitzPlant(SurgeSwayYawObservation, SymbolicPlant):
    """Esso Osaka modified-Abkowitz plant at model scale (``tanker-model``).

    Parameters
    ----------
    coefficients : EssoOsakaCoefficients
        Non-dimensional coefficients (default: Esso Osaka, our stand-in for ref. [55]).
    hull : HullParticulars
        Particulars, by default Froude-scaled to L = 2.58 m (lambda = 125.97).
    actuators : ActuatorLimits
        Rudder and shaft limits.
    outline_length_m, outline_beam_m : float
        Hull outline for clearance: the paper's 2.58 m x 0.43 m.
    current_ned_mps : tuple
        Constant current (north, east), m/s.
    """

    coefficients: EssoOsakaCoefficients = ESSO_OSAKA
    hull: HullParticulars = field(default_factory=froude_scaled_particulars)
    actuators: ActuatorLimits = field(default_factory=ActuatorLimits)
    outline_length_m: float = 2.58
    outline_beam_m: float = 0.43
    current_ned_mps: tuple[float, float] = (0.0, 0.0)

    name = "tanker-model"
    # at u = 0 with the shaft at rest the rudder inflow c is 0, and the effective rudder angle
    # delta - v'/c' + r'/(2 c') is 0/0: the first step is NaN (the U floor covers the hull terms)
    starts_at_rest = False
    state_names = ("x", "y", "psi", "u", "v", "r", "delta", "n")
    #: documented ranges of the outline (checked by ``__post_init__`` and campaign plant_params)
    PARAM_RANGES = {"outline_length_m": (0.0, 1000.0, "open"), "outline_beam_m": (0.0, 200.0, "open")}

    def __post_init__(self) -> None:
        for key, (lo, hi, _) in self.PARAM_RANGES.items():
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not (math.isfinite(value) and lo < value <= hi):
                raise ValueError(f"{key}: expected a finite number in ({lo:g}, {hi:g}], got {value!r}")
        if not isinstance(self.hull, HullParticulars):
            raise ValueError(f"hull: expected HullParticulars, got {type(self.hull).__name__}")
        self.hull.check("hull")

    @property
    def hull_length_m(self) -> float:
        return self.outline_length_m

    @property
    def hull_beam_m(self) -> float:
        return self.outline_beam_m

    def symbolic_derivatives(self, x, u):
        return self.symbolic_derivatives_with(ca, x, u, self.coefficients)

    def symbolic_derivatives_with(self, ca, x, u, coef: EssoOsakaCoefficients):
        """xdot with coefficients ``coef`` (possibly symbolic, for identification)."""
        psi, su, sv, r, delta, n = x[2], x[3], x[4], x[5], x[6], x[7]
        xd, yd, psid = kinematics(psi, su, sv, r, self.current_ned_mps, lib=ca)
        ud, vd, rd = abkowitz_accelerations(ca, coef, self.hull, su, sv, r, -delta, n,
                                            self_propulsion_n_prime(self.coefficients))
        delta_dot, n_dot = self.actuators.symbolic_rates(ca, delta, n, u[0], u[1])
        return ca.vertcat(xd, yd, psid, ud, vd, rd, delta_dot, n_dot)

    def propeller_for_speed(self, speed_mps: float) -> float:
        return (self_propulsion_n_prime(self.coefficients) * speed_mps
                / (60.0 * self.hull.propeller_diameter_m))

    def initial_state(self, x_m, y_m, psi_rad, speed_mps, yaw_rate_rad_s=0.0):
        return np.array([x_m, y_m, psi_rad, speed_mps, 0.0, yaw_rate_rad_s, 0.0,
                         self.propeller_for_speed(speed_mps)], dtype=float)
