"""KVLCC2 tanker, MMG standard method (plant ``kvlcc2``).

Source: H. Yasukawa and Y. Yoshimura (2015), "Introduction of MMG standard method for ship
maneuvering predictions", J. Mar. Sci. Technol. 20:37-52, doi:10.1007/s00773-014-0293-y
(the equations and the KVLCC2 coefficients of its Tables; 7.00 m model, scale 1:45.714).
Our own implementation; coefficient provenance and implementation disagreements in NOTES.md.

Equations (midship-fixed axes, v = v_m the sway velocity at midship, x_G forward of midship):

    (m + m_x) u_dot - (m + m_y) v r - x_G m r^2              = X_H + X_R + X_P
    (m + m_y) v_dot + (m + m_x) u r + x_G m r_dot            = Y_H + Y_R
    (I_zG + x_G^2 m + J_z) r_dot + x_G m (v_dot + u r)       = N_H + N_R

    hull:   X_H = 1/2 rho L d U^2 (-R'_0 + X'_vv v'^2 + X'_vr v' r' + X'_rr r'^2 + X'_vvvv v'^4)
            Y_H = 1/2 rho L d U^2 (Y'_v v' + Y'_R r' + Y'_vvv v'^3 + Y'_vvr v'^2 r' + Y'_vrr v' r'^2 + Y'_rrr r'^3)
            N_H = 1/2 rho L^2 d U^2 (N'_v v' + ... )
    prop.:  X_P = (1 - t_P) rho n^2 D^4 K_T(J),  K_T = k0 + k1 J + k2 J^2,  J = u (1 - w_P) / (n D)
            1 - w_P = (1 - w_P0) [1 + (1 - exp(-C1 |beta_P|)) (C2 - 1)],  beta_P = beta - x'_P r'
    rudder: X_R = -(1 - t_R) F_N sin(delta), Y_R = -(1 + a_H) F_N cos(delta),
            N_R = -(x_R + a_H x_H) F_N cos(delta), F_N = 1/2 rho A_R U_R^2 f_alpha sin(alpha_R),
            alpha_R = delta - atan2(v_R, u_R), v_R = U gamma_R beta_R, beta_R = beta - l'_R r',
            u_R = eps u (1 - w_P) sqrt(eta {1 + kappa (sqrt(1 + 8 K_T/(pi J^2)) - 1)}^2 + 1 - eta)

with U = sqrt(u^2 + v^2), beta = atan2(-v, u), v' = v/U, r' = r L/U. Positive delta gives
positive yaw rate (starboard), the framework convention, so no sign mapping is needed.

u_R is evaluated in the algebraically equal form
``eps sqrt(eta (uP + kappa (sqrt(uP^2 + 8 K_T (n D)^2/pi) - uP))^2 + (1 - eta) uP^2)``,
uP = u (1 - w_P), which is defined at J = 0 (no division by J).

Scale: ``length_m`` (default 7.00 m) Froude-scales the whole ship from the 7 m model
(lengths x s, mass x s^3, time x sqrt(s), n / sqrt(s), rudder rate / sqrt(s), s = length_m/7).
Reynolds effects (R'_0, w_P0 at full scale) are NOT corrected.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import casadi as ca

from shipgnc.models.actuators import ActuatorLimits
from shipgnc.models.base import SurgeSwayYawObservation, SymbolicPlant
from shipgnc.models.equations import kinematics

MODEL_LENGTH_M = 7.00
SCALE_MODEL = 45.714  # SIMMAN: 320 m / 7 m
APPROACH_SPEED_MODEL_MPS = 1.179  # Fn 0.142 (SIMMAN 2008/2020 case 1.2; MMG paper)


@dataclass(frozen=True)
class KVLCC2Coefficients:
    """KVLCC2 7 m model, Yasukawa & Yoshimura (2015) tables. Non-dimensional unless noted."""

    # principal particulars (7.00 m model)
    L: float = 7.00          # Lpp (m)
    B: float = 1.27          # breadth (m)
    d: float = 0.46          # draft (m)
    nabla: float = 3.27      # displacement volume (m^3)
    xG: float = 0.25         # LCG forward of midship (m), x'_G = 0.0357
    Cb: float = 0.810
    D: float = 0.216         # propeller diameter (m)
    HR: float = 0.345        # rudder span (m)
    AR: float = 0.0539       # rudder area (m^2)
    kzz: float = 0.25        # yaw radius of gyration / L (I_zG = m (kzz L)^2)
    # added masses
    mx: float = 0.022
    my: float = 0.223
    Jz: float = 0.011
    # hull
    R0: float = 0.022
    Xvv: float = -0.040
    Xvr: float = 0.002
    Xrr: float = 0.011
    Xvvvv: float = 0.771
    Yv: float = -0.315
    Yr: float = 0.083
    Yvvv: float = -1.607
    Yvvr: float = 0.379
    Yvrr: float = -0.391
    Yrrr: float = 0.008
    Nv: float = -0.137
    Nr: float = -0.049
    Nvvv: float = -0.030
    Nvvr: float = -0.294
    Nvrr: float = 0.055
    Nrrr: float = -0.013
    # propeller
    tP: float = 0.220
    wP0: float = 0.40
    xP: float = -0.48        # x'_P, effective propeller position in beta_P
    k0: float = 0.2931
    k1: float = -0.2753
    k2: float = -0.1385
    C1: float = 2.0
    C2_pos: float = 1.6      # beta_P > 0
    C2_neg: float = 1.1      # beta_P <= 0
    # rudder
    tR: float = 0.387
    aH: float = 0.312
    xH: float = -0.464       # x'_H
    xR: float = -0.500       # x'_R
    gammaR_neg: float = 0.395  # beta_R < 0
    gammaR_pos: float = 0.640  # beta_R > 0
    lR: float = -0.710       # l'_R
    eps: float = 1.09
    kappa: float = 0.50
    f_alpha: float = 2.747   # 6.13 Lambda / (Lambda + 2.25), Lambda = 1.827

    #: documented ranges (checked where a table of these fields is read: campaign plant_params).
    #: Ours, not the paper's: dimensions as :class:`~shipgnc.models.esso_osaka.HullParticulars`
    #: (the plant divides by L, d, D, HR and the mass); added masses, resistance and the
    #: rudder-inflow factors not negative; the thrust deduction tP, the wake fraction wP0 and
    #: the rudder's deduction tR in [0, 0.95] (1 - tP, 1 - wP0 and 1 - tR scale the thrust, the
    #: propeller inflow and the rudder's surge force: none may vanish or turn); k0 > 0 (the
    #: thrust curve's intercept: the self-propulsion shaft speed is the root of a quadratic in
    #: nD whose leading coefficient is k0); positions x'_P, x'_H, x'_R within a hull length of
    #: midship, l'_R within two; every other hull derivative within +-10, about six times the
    #: largest of the tables (|Y'_vvv| = 1.607)
    PARAM_RANGES = {"L": (0.0, 1000.0, "open"), "B": (0.0, 200.0, "open"), "d": (0.0, 100.0, "open"),
                    "nabla": (0.0, 1e7, "open"), "xG": (-500.0, 500.0), "Cb": (0.0, 1.0, "open"),
                    "D": (0.0, 50.0, "open"), "HR": (0.0, 100.0, "open"), "AR": (0.0, 1e4, "open"),
                    "kzz": (0.0, 1.0, "open"), "mx": (0.0, 10.0), "my": (0.0, 10.0), "Jz": (0.0, 10.0),
                    "R0": (0.0, 10.0),
                    **{name: (-10.0, 10.0) for name in (
                        "Xvv", "Xvr", "Xrr", "Xvvvv", "Yv", "Yr", "Yvvv", "Yvvr", "Yvrr", "Yrrr",
                        "Nv", "Nr", "Nvvv", "Nvvr", "Nvrr", "Nrrr", "k1", "k2")},
                    "tP": (0.0, 0.95), "wP0": (0.0, 0.95), "tR": (0.0, 0.95), "k0": (0.0, 10.0, "open"),
                    "xP": (-1.0, 1.0), "xH": (-1.0, 1.0), "xR": (-1.0, 1.0), "lR": (-2.0, 2.0),
                    "C1": (0.0, 10.0), "C2_pos": (0.0, 10.0), "C2_neg": (0.0, 10.0), "aH": (0.0, 10.0),
                    "gammaR_neg": (0.0, 10.0), "gammaR_pos": (0.0, 10.0), "eps": (0.0, 10.0, "open"),
                    "kappa": (0.0, 10.0), "f_alpha": (0.0, 20.0, "open")}

    @property
    def eta(self) -> float:
        return self.D / self.HR


def _model_actuators() -> ActuatorLimits:
    """Model-scale limits: 35 deg, 15.8 deg/s (brief; SIMMAN 2020 states 15.68 deg/s =
    2.32 deg/s full scale x sqrt(45.714)); servo T = 0.05 s (our choice, near-ideal rate-limited
    rudder as in the paper's simulations); shaft T = 0.5 s; n <= 30 rev/s."""
    return ActuatorLimits(rudder_max_rad=math.radians(35.0), rudder_rate_max_rad_s=math.radians(15.8),
                          rudder_time_constant_s=0.05, propeller_max_rps=30.0, propeller_min_rps=0.0,
                          propeller_time_constant_s=0.5)


def froude_actuators(length_m: float, model: ActuatorLimits | None = None) -> ActuatorLimits:
    """Model-scale actuator limits Froude-scaled to a hull of ``length_m``."""
    a = model or _model_actuators()
    s = length_m / MODEL_LENGTH_M
    return ActuatorLimits(rudder_max_rad=a.rudder_max_rad, rudder_rate_max_rad_s=a.rudder_rate_max_rad_s / math.sqrt(s),
                          rudder_time_constant_s=a.rudder_time_constant_s * math.sqrt(s),
                          propeller_max_rps=a.propeller_max_rps / math.sqrt(s),
                          propeller_min_rps=a.propeller_min_rps,
                          propeller_time_constant_s=a.propeller_time_constant_s * math.sqrt(s))


@dataclass(frozen=True)
class KVLCC2MMGPlant(SurgeSwayYawObservation, SymbolicPlant):
    """KVLCC2 MMG plant. ``length_m`` = 7.0 (model, default) or e.g. 320.0 (Froude-scaled ship).

    ``actuators`` defaults to the model-scale limits Froude-scaled to ``length_m``.
    ``wake_model``: "mmg2015" (the paper's C1/C2 formula, default) or "exp4" (w_P0 exp(-4 beta_P^2),
    as ShipMMG/shipmmg and ShipMMG.jl implement it).
    """

    length_m: float = MODEL_LENGTH_M
    coefficients: KVLCC2Coefficients = field(default_factory=KVLCC2Coefficients)
    actuators: ActuatorLimits | None = None
    rho_kg_m3: float = 1025.0
    wake_model: str = "mmg2015"
    u_floor_mps: float = 1e-3  # at model scale; scaled with sqrt(s)
    current_ned_mps: tuple[float, float] = (0.0, 0.0)

    name = "kvlcc2"
    state_names = ("x", "y", "psi", "u", "v", "r", "delta", "n")
    #: documented ranges (checked where a table of these fields is read: campaign plant_params)
    PARAM_RANGES = {"length_m": (0.0, 1000.0, "open"), "rho_kg_m3": (0.0, 2000.0, "open"),
                    "u_floor_mps": (0.0, 10.0, "open")}

    def __post_init__(self):
        if not (self.length_m > 0 and math.isfinite(self.length_m)):
            raise ValueError("length_m must be finite and > 0")
        if self.wake_model not in ("mmg2015", "exp4"):
            raise ValueError("wake_model must be 'mmg2015' or 'exp4'")
        if self.actuators is None:
            object.__setattr__(self, "actuators", froude_actuators(self.length_m))

    # --- dimensional particulars at this scale --------------------------------------------------
    @property
    def s(self) -> float:
        return self.length_m / self.coefficients.L

    @property
    def L(self) -> float:
        return self.length_m

    @property
    def hull_length_m(self) -> float:
        return self.length_m

    @property
    def hull_beam_m(self) -> float:
        return self.coefficients.B * self.s

    def dims(self) -> dict:
        c, s, rho = self.coefficients, self.s, self.rho_kg_m3
        L, d = c.L * s, c.d * s
        m = rho * c.nabla * s ** 3
        q2 = 0.5 * rho * L ** 2 * d
        return {"L": L, "d": d, "D": c.D * s, "AR": c.AR * s ** 2, "xG": c.xG * s, "m": m,
                "IzG": m * (c.kzz * L) ** 2, "mx": c.mx * q2, "my": c.my * q2,
                "Jz": c.Jz * 0.5 * rho * L ** 4 * d, "xR": c.xR * L, "xH": c.xH * L}

    @property
    def approach_speed_mps(self) -> float:
        """SIMMAN approach speed Fn 0.142 (1.179 m/s at 7 m), Froude-scaled to ``length_m``."""
        return APPROACH_SPEED_MODEL_MPS * math.sqrt(self.s)

    @property
    def design_speed_mps(self) -> float:
        """Design speed for the per-plant controller design: the approach speed (m/s)."""
        return self.approach_speed_mps

    @property
    def scale(self) -> float:
        """Froude scale lambda against the 320 m ship (45.714 for the 7 m model)."""
        return SCALE_MODEL * MODEL_LENGTH_M / self.length_m

    validation = ("no published KVLCC2 turning/zigzag numbers found; analytical cross-checks "
                  "(tests/test_plants_kvlcc2.py)")

    # --- forces ---------------------------------------------------------------------------------
    def forces(self, ca, u, v, r, delta, n):
        """(X, Y, N) at midship: hull + propeller + rudder (N, N, N m)."""
        c, g, rho = self.coefficients, self.dims(), self.rho_kg_m3
        L, d, D = g["L"], g["d"], g["D"]
        uf = self.u_floor_mps * math.sqrt(self.s)
        U = ca.sqrt(u * u + v * v + uf * uf)
        vp, rp = v / U, r * L / U
        beta = ca.atan2(-v, u)
        # hull
        qh = 0.5 * rho * L * d * U * U
        XH = qh * (-c.R0 + c.Xvv * vp ** 2 + c.Xvr * vp * rp + c.Xrr * rp ** 2 + c.Xvvvv * vp ** 4)
        YH = qh * (c.Yv * vp + c.Yr * rp + c.Yvvv * vp ** 3 + c.Yvvr * vp ** 2 * rp
                   + c.Yvrr * vp * rp ** 2 + c.Yrrr * rp ** 3)
        NH = qh * L * (c.Nv * vp + c.Nr * rp + c.Nvvv * vp ** 3 + c.Nvvr * vp ** 2 * rp
                       + c.Nvrr * vp * rp ** 2 + c.Nrrr * rp ** 3)
        # propeller
        bP = beta - c.xP * rp
        if self.wake_model == "mmg2015":
            C2 = ca.if_else(bP > 0, c.C2_pos, c.C2_neg)
            one_m_wP = (1 - c.wP0) * (1 + (1 - ca.exp(-c.C1 * ca.fabs(bP))) * (C2 - 1))
        else:
            one_m_wP = 1 - c.wP0 * ca.exp(-4.0 * bP ** 2)
        uP = u * one_m_wP
        nD = n * D
        # K_T(J) (nD)^2 with J = uP/(nD): thrust rho D^2 (k0 (nD)^2 + k1 uP nD + k2 uP^2), defined at n = 0
        XP = (1 - c.tP) * rho * D ** 2 * (c.k0 * nD ** 2 + c.k1 * uP * nD + c.k2 * uP ** 2)
        # rudder
        eta = c.eta
        KT_nd2 = c.k0 * nD ** 2 + c.k1 * uP * nD + c.k2 * uP ** 2  # K_T (nD)^2
        race = ca.sqrt(ca.fmax(uP * uP + 8.0 * KT_nd2 / math.pi, 0.0))
        uR = c.eps * ca.sqrt(eta * (uP + c.kappa * (race - uP)) ** 2 + (1 - eta) * uP ** 2 + uf * uf)
        bR = beta - c.lR * rp
        gR = ca.if_else(bR < 0, c.gammaR_neg, c.gammaR_pos)
        vR = U * gR * bR
        aR = delta - ca.atan2(vR, uR)
        FN = 0.5 * rho * g["AR"] * (uR * uR + vR * vR) * c.f_alpha * ca.sin(aR)
        XR = -(1 - c.tR) * FN * ca.sin(delta)
        YR = -(1 + c.aH) * FN * ca.cos(delta)
        NR = -(g["xR"] + c.aH * g["xH"]) * FN * ca.cos(delta)
        return XH + XP + XR, YH + YR, NH + NR

    def mass_matrix_3dof(self):
        """Rigid-body + added mass matrix in (u, v, r) (kg, kg m, kg m^2) of the MMG equations above
        (wind and wave loads enter through it: :mod:`shipgnc.models.environment_plant`)."""
        g = self.dims()
        m, xG = g["m"], g["xG"]
        return np.array([[m + g["mx"], 0.0, 0.0], [0.0, m + g["my"], xG * m],
                         [0.0, xG * m, g["IzG"] + xG * xG * m + g["Jz"]]])

    def accelerations(self, ca, u, v, r, delta, n):
        g = self.dims()
        m, mx, my, IzG, Jz, xG = g["m"], g["mx"], g["my"], g["IzG"], g["Jz"], g["xG"]
        X, Y, N = self.forces(ca, u, v, r, delta, n)
        u_dot = (X + (m + my) * v * r + xG * m * r * r) / (m + mx)
        # [[m+my, xG m], [xG m, IzG + xG^2 m + Jz]] [v_dot, r_dot] = [Y - (m+mx) u r, N - xG m u r]
        a11, a12, a22 = m + my, xG * m, IzG + xG * xG * m + Jz
        b1, b2 = Y - (m + mx) * u * r, N - xG * m * u * r
        det = a11 * a22 - a12 * a12
        v_dot = (a22 * b1 - a12 * b2) / det
        r_dot = (a11 * b2 - a12 * b1) / det
        return u_dot, v_dot, r_dot

    # --- contract -------------------------------------------------------------------------------
    def symbolic_derivatives(self, x, u):
        psi, su, sv, r, delta, n = x[2], x[3], x[4], x[5], x[6], x[7]
        xd, yd, psid = kinematics(psi, su, sv, r, self.current_ned_mps, lib=ca)  # eq. (5)
        ud, vd, rd = self.accelerations(ca, su, sv, r, delta, n)
        delta_dot, n_dot = self.actuators.symbolic_rates(ca, delta, n, u[0], u[1])
        return ca.vertcat(xd, yd, psid, ud, vd, rd, delta_dot, n_dot)

    def propeller_for_speed(self, speed_mps: float) -> float:
        """Self-propulsion n: X_H + X_P = 0 at (u, 0, 0, delta = 0) (X_R = 0 there since F_N = 0).

        (1 - t_P) rho D^2 (k0 (nD)^2 + k1 uP nD + k2 uP^2) = 1/2 rho L d u^2 R'_0, uP = (1-w_P0) u.
        """
        c, g, rho = self.coefficients, self.dims(), self.rho_kg_m3
        if speed_mps <= 0:
            return 0.0
        uP = (1 - c.wP0) * speed_mps
        R = 0.5 * rho * g["L"] * g["d"] * speed_mps ** 2 * c.R0
        k = (1 - c.tP) * rho * g["D"] ** 2
        a, b, cc = k * c.k0, k * c.k1 * uP, k * c.k2 * uP ** 2 - R
        nD = (-b + math.sqrt(b * b - 4 * a * cc)) / (2 * a)
        return nD / g["D"]

    def initial_state(self, x_m, y_m, psi_rad, speed_mps, yaw_rate_rad_s=0.0):
        return np.array([x_m, y_m, psi_rad, speed_mps, 0.0, yaw_rate_rad_s, 0.0,
                         self.propeller_for_speed(speed_mps)], dtype=float)
