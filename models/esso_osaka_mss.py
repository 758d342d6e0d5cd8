"""Esso Osaka, a faithful full-scale reproduction of MSS ``VESSELS/EssoOsaka.m`` (plant ``esso-osaka-mss``).

Source: L. Moreira (2004), ``EssoOsaka.m`` in the Marine Systems Simulator (T. I. Fossen),
repository cybergalactic/MSS, commit 27266987b31ff4ced3885fb9a450fc6a08d3741f, itself a
transcription of M. A. Abkowitz (1980), Trans. SNAME 88, 283-318. Our own implementation of the
equations *as the file writes them*, quirks included (listed below and in docs/MODELS.md). All forces
are dimensional, with Q = rho/2:

    X = Q [eta1 L^2 u^2 + eta2 L^3 n u + eta3 L^4 n^2 - C_R S u^2 + X_vv L^2 v^2
           + X_ee L^2 c^2 e^2 + (X_rr + m xG) L^4 r^2 + (X_vr + m) L^3 v r
           + X_vvrr L^4 v^2 r^2 / Ucor^2]
    Y = Q [Y_0 L^2 (uA/2)^2 + Y_v L^2 U v + Y_d (c - c0) L^2 v + (Y_r - m u/Umax) L^3 U r
           - (Y_d/2) (c - c0) L^3 r + Y_d L^2 c^2 d + Y_rrv L^4 r^2 v / U + Y_eee L^2 c^2 e^3]
    N = Q [N_0 L^3 (uA/2)^2 + N_v L^3 U v - N_d (c - c0) L^3 v + (N_r - m xG u/Umax) L^4 U r
           + (N_d/2) (c - c0) L^4 r + N_d L^3 c^2 d + N_rrv L^5 r^2 v / U + N_eee L^3 c^2 e^3]
    e = d (v / c) + r L / (2 c)            (the file's product, kept)
    u_dot = X / ((m - X_udot)' Q L^3)
    v_dot, r_dot from the 2x2 sway-yaw mass matrix with N_vdot = Y_rdot = 0.

``d`` is the file's rudder angle, positive to PORT (N_d < 0). The plant input follows the
framework convention (positive rudder = starboard turn), so ``d = -delta``.

Quirks of the file, all reproduced unless stated (each is a departure of ``tanker-model``, see
the table in docs/MODELS.md):

1. effective rudder angle is a product, ``e = d v/c + r L/(2c)`` (not ``d - v/c + ...``), so
   ``e`` is not odd under the port/starboard mirror;
2. ``c0 = c(1)``: the rudder inflow at the initial 8 kn and 0.68 rev/s, not at an equilibrium,
   so the ``(c - c0)`` terms are non-zero on a straight course (``c0_speed_mps``, ``c0_rps``);
3. Coriolis terms scaled by ``u/Umax`` (Umax = 16 kn): ``(Y_r - m u/Umax) L^3 U r``;
4. inconsistent signs of the ``(c - c0)`` terms between the Y and N equations (kept);
5. resistance referred to the wetted surface S = L (1.7 T + B C_b) (Denny-Mumford), the
   propeller terms to L^2, L^3 n, L^4 n^2 (n in rev/s, so n' = n L/U);
6. ``X_vvrr`` divided by ``Ucapcor^2``, built from the *time integrals* of u and v: negligible
   after a few seconds; dropped (``xvvrr_mode="file"``, equal to the file's figures to 4
   digits), ``"speed"`` divides by U^2 (the intended term; not the file);
7. rudder force terms scaled by ``c^2`` (rudder inflow), not U^2; no actuator dynamics in the
   file (``actuator_mode="ideal"``);
8. the file starts off equilibrium (8 kn at 0.68 rev/s; equilibrium 0.644 rev/s) and executes
   the rudder at t = 19 s; forward Euler with 1 s steps;
9. positive file rudder turns to port (N_d < 0): ``d = -delta`` here;
10. U and c appear in divisions: floored at ``u_floor_mps`` so the model is defined at rest.

Validation (tests/test_plants_esso.py): 35 deg to port from 8 kn at 0.68 rev/s, ideal actuators,
RK4 0.1 s, figures from the execute against the MSS file run unmodified (issue 14): advance
2.13 L, transfer 1.24 L, tactical diameter 2.79 L, 90 deg at 214 s, 180 deg at 383 s, steady
u 3.837, v 0.615 m/s, r 0.00918 rad/s; all within 0.9 %.

Actuators: ``actuator_mode="servo"`` (default) gives rudder and shaft the framework's first-order
rate-limited servo with full-scale limits (2.32 deg/s SOLAS rudder rate);
``actuator_mode="ideal"`` reproduces the file, which has no actuator dynamics: the forces use the
(saturated) commands directly, and the states ``delta``, ``n`` only follow the commands through a
first-order filter (``ideal_state_time_constant_s``) so that ``observe`` can report them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import casadi as ca

from shipgnc.models.actuators import ActuatorLimits
from shipgnc.models.base import SurgeSwayYawObservation, SymbolicPlant
from shipgnc.models.equations import kinematics

KNOT = 0.5144  # the file's knot (m/s), used for its 8 kn start and 16 kn Umax


@dataclass(frozen=True)
class EssoMSSCoefficients:
    """The file's non-dimensional coefficients (prime system I), names as in the file."""

    m: float = 0.0181              # m'
    m_minus_Yvdot: float = 0.0352  # coef1
    Iz_minus_Nrdot: float = 0.00222  # coef2
    Xvr_plus_m: float = 0.0266     # coef3
    m_minus_Xudot: float = 0.0188  # coef4
    Yv: float = -0.0261
    Yr: float = 0.00365
    Nv: float = -0.0105
    Nr: float = -0.00480
    Nd: float = -0.00283
    N0: float = -0.00028
    Nrrv: float = 0.00611
    Xee: float = -0.00224
    Xvvrr: float = -0.00715
    Neee: float = 0.00116
    Yrrv: float = -0.0450
    rend1: float = -0.962e-5       # eta1
    rend2: float = -0.446e-5       # eta2
    rend3: float = 0.0309e-5       # eta3
    Xvv: float = -0.006
    Xrr: float = 0.00515
    Y0: float = 1.90e-6
    Yd: float = 0.00508
    Yeee: float = -0.00185
    Nvdot: float = 0.0
    Yrdot: float = 0.0
    CR: float = 0.00226

    #: documented ranges (checked where a table of these fields is read: campaign plant_params).
    #: Ours, the same as :class:`~shipgnc.models.esso_osaka.EssoOsakaCoefficients`' for the same
    #: prime-system quantities: the four mass terms (divisors of the equations) positive, every
    #: other coefficient within +-10, a thousand times the largest of the file (|Yrrv| = 0.045)
    PARAM_RANGES = {**{name: (-10.0, 10.0) for name in (
        "Xvr_plus_m", "Yv", "Yr", "Nv", "Nr", "Nd", "N0", "Nrrv", "Xee", "Xvvrr", "Neee", "Yrrv", "rend1",
        "rend2", "rend3", "Xvv", "Xrr", "Y0", "Yd", "Yeee", "Nvdot", "Yrdot", "CR")},
        **{name: (0.0, 10.0, "open") for name in ("m", "m_minus_Yvdot", "Iz_minus_Nrdot", "m_minus_Xudot")}}


@dataclass(frozen=True)
class EssoMSSParticulars:
    """The file's particulars (full scale; ``scale`` > 1 Froude-scales the hull down)."""

    L: float = 325.0        # Lpp (m)
    B: float = 53.0         # breadth (m)
    T: float = 21.73        # draft (m), the file's variable ``I``
    Cb: float = 0.831
    Ar: float = 119.817     # rudder area (m^2)
    xg_m: float = 10.30     # LCG forward of midship (m)
    rho: float = 1025.0
    w: float = 0.2          # wake fraction
    D: float = 9.10         # propeller diameter (m)
    KT: float = 0.59
    k: float = 0.95
    Umax: float = 16 * KNOT  # used in the Coriolis terms (quirk)

    #: documented ranges (campaign plant_params), ours: those of
    #: :class:`~shipgnc.models.esso_osaka.HullParticulars` for the same particulars (the plant
    #: divides by L, T, Ar, D and Umax), a block coefficient in (0, 1] and Umax up to 50 m/s
    PARAM_RANGES = {"L": (0.0, 1000.0, "open"), "B": (0.0, 200.0, "open"), "T": (0.0, 100.0, "open"),
                    "Cb": (0.0, 1.0, "open"), "Ar": (0.0, 1e4, "open"), "xg_m": (-500.0, 500.0),
                    "rho": (0.0, 2000.0, "open"), "w": (0.0, 0.95), "D": (0.0, 50.0, "open"),
                    "KT": (0.0, 5.0, "open"), "k": (0.0, 5.0), "Umax": (0.0, 50.0, "open")}

    def scaled(self, scale: float) -> "EssoMSSParticulars":
        """Froude-scaled copy (lengths / lambda, speeds / sqrt(lambda))."""
        s = float(scale)
        return EssoMSSParticulars(L=self.L / s, B=self.B / s, T=self.T / s, Cb=self.Cb,
                                  Ar=self.Ar / s ** 2, xg_m=self.xg_m / s, rho=self.rho, w=self.w,
                                  D=self.D / s, KT=self.KT, k=self.k, Umax=self.Umax / math.sqrt(s))

    @property
    def S(self) -> float:
        """Wetted surface, Denny-Mumford, as the file: L (1.7 T + B Cb)."""
        return self.L * (1.7 * self.T + self.B * self.Cb)

    @property
    def Ap(self) -> float:
        return math.pi * (self.D / 2) ** 2


def _full_scale_actuators(scale: float = 1.0) -> ActuatorLimits:
    """Framework limits at full scale: the model-scale servo constants Froude-scaled from 2.58 m.

    rate 2.32 deg/s (SOLAS II-1/29.3.2: 65 deg in 28 s); T_delta = 0.1 s * sqrt(325/2.58) = 1.12 s;
    T_n = 0.5 s * sqrt(lambda) = 5.6 s; n_max = 20 rev/s / sqrt(lambda) = 1.78 rev/s.
    """
    lam = 325.0 / 2.58
    s = math.sqrt(scale)  # a Froude-scaled copy: times / sqrt(scale), rates * sqrt(scale)
    return ActuatorLimits(rudder_max_rad=math.radians(35.0),
                          rudder_rate_max_rad_s=math.radians(65.0 / 28.0) * s,
                          rudder_time_constant_s=0.1 * math.sqrt(lam) / s,
                          propeller_max_rps=20.0 / math.sqrt(lam) * s, propeller_min_rps=0.0,
                          propeller_time_constant_s=0.5 * math.sqrt(lam) / s)


def _sqrt(ca, x):
    return ca.sqrt(x) if ca is not math else math.sqrt(x)


#: the departures of ``tanker-model`` from the file (docs/MODELS.md), each a switch of the plant
CORRECTIONS = (
    "rudder_angle",    # e = d - v/c + r L/(2c) instead of the file's product d v/c + r L/(2c)
    "dc_signs",        # Y: -Y_d (c - c0) v + (Y_d/2)(c - c0) r, the signs of the N equation
    "c0_equilibrium",  # c0 = rudder inflow of straight self-propelled motion at the current U
    "coriolis",        # (Y_r - m u/U) and (N_r - m x_G u/U) instead of u/Umax
    "rudder_speed",    # rudder terms (d, e^2, e^3) scaled by U^2 instead of c^2
    "resistance",      # C_R referred to L^2 U^2 instead of the wetted surface S u^2
    "shaft_reading",   # n' = 60 n D / U instead of n L / U in the thrust terms
    "xvvrr",           # X_vvrr v^2 r^2 L^4 / U^2 (the term the file loses to Ucapcor)
)


@dataclass(frozen=True)
class EssoOsakaMSSPlant(SurgeSwayYawObservation, SymbolicPlant):
    """Esso Osaka tanker exactly as MSS ``EssoOsaka.m`` writes it (full scale by default).

    Parameters
    ----------
    coefficients, particulars
        The file's numbers (defaults). ``scale`` > 1 Froude-scales the particulars.
    actuators
        Limits; default full scale (2.32 deg/s rudder rate, 35 deg), Froude-scaled by ``scale``.
    actuator_mode : "servo" | "ideal"
        "ideal": forces use the commands directly (the file); "servo": through the states.
    ideal_state_time_constant_s
        In "ideal" mode, time constant of the bookkeeping filter of the states delta, n.
    c0_speed_mps, c0_rps
        c0 = c(u, n) at this point: the file's c0 = c(1), its initial 8 kn and 0.68 rev/s
        (full-scale values; divided/multiplied by sqrt(scale)).
    xvvrr_mode : "file" | "speed"
        The file divides X_vvrr by ``Ucapcor^2``, where ``Ucapcor`` is built from the *time
        integrals* of u and v (a bug): it is 4 m/s at t = 0 and ~80 m/s at the rudder execute, so
        the term is negligible (see NOTES). "file" drops it (our equivalent of the file);
        "speed" divides by U^2 (the dimensionally intended term).
    u_floor_mps
        Floor on U (and on c) inside divisions so the model is defined at rest.
    corrections : tuple of str
        Replace quirks of the file by the ``tanker-model`` reading, one by one (names in
        :data:`CORRECTIONS`); with all of them and ``scale = 325/2.58`` the plant is
        ``tanker-model`` (the departures table of docs/MODELS.md is measured with this switch).
    """

    coefficients: EssoMSSCoefficients = field(default_factory=EssoMSSCoefficients)
    particulars_full: EssoMSSParticulars = field(default_factory=EssoMSSParticulars)
    scale: float = 1.0
    actuators: ActuatorLimits | None = None
    actuator_mode: str = "servo"
    ideal_state_time_constant_s: float = 1.0
    c0_speed_mps: float = 8 * KNOT
    c0_rps: float = 0.68
    xvvrr_mode: str = "file"
    u_floor_mps: float = 1e-3
    current_ned_mps: tuple[float, float] = (0.0, 0.0)
    corrections: tuple[str, ...] = ()

    name = "esso-osaka-mss"
    state_names = ("x", "y", "psi", "u", "v", "r", "delta", "n")
    #: documented ranges (checked where a table of these fields is read: campaign plant_params)
    PARAM_RANGES = {"scale": (0.0, 1e4, "open"), "ideal_state_time_constant_s": (1e-3, 1e4),
                    "c0_speed_mps": (0.0, 50.0, "open"), "c0_rps": (0.0, 100.0, "open"),
                    "u_floor_mps": (0.0, 10.0, "open")}

    def __post_init__(self):
        if self.actuator_mode not in ("servo", "ideal"):
            raise ValueError("actuator_mode must be 'servo' or 'ideal'")
        if self.xvvrr_mode not in ("file", "speed"):
            raise ValueError("xvvrr_mode must be 'file' or 'speed'")
        if not (self.scale > 0 and math.isfinite(self.scale)):
            raise ValueError("scale must be finite and > 0")
        unknown = set(self.corrections) - set(CORRECTIONS)
        if unknown:
            raise ValueError(f"corrections: unknown {sorted(unknown)}; allowed: {', '.join(CORRECTIONS)}")
        object.__setattr__(self, "corrections", tuple(self.corrections))
        if self.actuators is None:  # full-scale limits, Froude-scaled with the hull
            object.__setattr__(self, "actuators", _full_scale_actuators(self.scale))

    # --- particulars ---------------------------------------------------------------------------
    @property
    def p(self) -> EssoMSSParticulars:
        return self.particulars_full if self.scale == 1.0 else self.particulars_full.scaled(self.scale)

    @property
    def hull_length_m(self) -> float:
        return self.p.L

    @property
    def design_speed_mps(self) -> float:
        """The file's initial speed, 8 kn (4.1152 m/s at full scale), Froude-scaled (m/s)."""
        return self.c0_speed_mps / math.sqrt(self.scale)

    validation = "MSS EssoOsaka.m turning figures within 3 % (tests/test_plants_esso.py)"

    @property
    def hull_beam_m(self) -> float:
        return self.p.B

    # --- flow terms ----------------------------------------------------------------------------
    def rudder_inflow(self, ca, u, n):
        """(uA_inf, c) of the file, m/s."""
        p = self.p
        ua = (1 - p.w) * u
        uA = -ua + _sqrt(ca, ua * ua + (8.0 / math.pi) * p.KT * (n * p.D) ** 2)
        c = _sqrt(ca, ((p.Ap / p.Ar) * (ua + p.k * uA)) ** 2 + ((p.Ar - p.Ap) / p.Ar) * ua * ua)
        return uA, c

    @property
    def c0(self) -> float:
        """The file's c0 (m/s): c at its initial 8 kn and 0.68 rev/s, Froude-scaled."""
        s = math.sqrt(self.scale)
        return self.rudder_inflow(math, self.c0_speed_mps / s, self.c0_rps * s)[1]

    def _thrust_terms(self):
        """(a, b, c) of the surge balance a n^2 + b n u + c u^2 (straight motion, N/(rho/2))."""
        C, p, fix = self.coefficients, self.p, self.corrections
        if "shaft_reading" in fix:
            a, b = C.rend3 * p.L ** 2 * (60.0 * p.D) ** 2, C.rend2 * p.L ** 2 * 60.0 * p.D
        else:
            a, b = C.rend3 * p.L ** 4, C.rend2 * p.L ** 3
        area = p.L ** 2 if "resistance" in fix else p.S
        return a, b, C.rend1 * p.L ** 2 - C.CR * area

    def forces(self, ca, u, v, r, d_file, n):
        """(X, Y, N) of the file (N, N, N m); ``d_file`` positive to port."""
        C, p = self.coefficients, self.p
        L, Q = p.L, p.rho / 2.0
        uf = self.u_floor_mps / math.sqrt(self.scale)
        U = _sqrt(ca, u * u + v * v + uf * uf)
        uA, c = self.rudder_inflow(ca, u, n)
        c = _sqrt(ca, c * c + uf * uf)
        fix = self.corrections
        if "c0_equilibrium" in fix:  # c is homogeneous in (u, n): c0(U) = U c(1 m/s, n_eq(1 m/s))
            dc = c - U * self.rudder_inflow(math, 1.0, self.propeller_for_speed(1.0))[1]
        else:
            dc = c - self.c0
        if "rudder_angle" in fix:
            e = d_file - v / c + (r * L) / (2.0 * c)
        else:
            e = d_file * (v / c) + (r * L) / (2.0 * c)
        q2 = U * U if "rudder_speed" in fix else c * c
        sy = -1.0 if "dc_signs" in fix else 1.0
        xg = p.xg_m / L
        mxg = C.m * xg
        um = u / (U if "coriolis" in fix else p.Umax)
        a, b, _ = self._thrust_terms()
        resist = C.CR * (L ** 2 * U * U if "resistance" in fix else p.S * u * u)
        X = (C.rend1 * L ** 2 * u * u + b * n * u + a * n * n
             - resist + C.Xvv * L ** 2 * v * v + C.Xee * L ** 2 * q2 * e * e
             + (C.Xrr + mxg) * L ** 4 * r * r + C.Xvr_plus_m * L ** 3 * v * r)
        if self.xvvrr_mode == "speed" or "xvvrr" in fix:
            X = X + C.Xvvrr * L ** 4 * v * v * r * r / (U * U)
        Y = (C.Y0 * L ** 2 * (uA / 2) ** 2 + C.Yv * L ** 2 * U * v + sy * C.Yd * dc * L ** 2 * v
             + (C.Yr - C.m * um) * L ** 3 * U * r - sy * (C.Yd / 2) * dc * L ** 3 * r
             + C.Yd * L ** 2 * q2 * d_file + C.Yrrv * L ** 4 * r * r * v / U
             + C.Yeee * L ** 2 * q2 * e ** 3)
        N = (C.N0 * L ** 3 * (uA / 2) ** 2 + C.Nv * L ** 3 * U * v - C.Nd * dc * L ** 3 * v
             + (C.Nr - mxg * um) * L ** 4 * U * r + (C.Nd / 2) * dc * L ** 4 * r
             + C.Nd * L ** 3 * q2 * d_file + C.Nrrv * L ** 5 * r * r * v / U
             + C.Neee * L ** 3 * q2 * e ** 3)
        return Q * X, Q * Y, Q * N

    def accelerations(self, ca, u, v, r, d_file, n):
        C, p = self.coefficients, self.p
        L, Q = p.L, p.rho / 2.0
        X, Y, N = self.forces(ca, u, v, r, d_file, n)
        mxg = C.m * p.xg_m / L
        f4 = (C.m_minus_Yvdot * Q * L ** 3 * C.Iz_minus_Nrdot * Q * L ** 5
              - (mxg - C.Nvdot) * Q * L ** 4 * (mxg - C.Yrdot) * Q * L ** 4)
        u_dot = X / (C.m_minus_Xudot * Q * L ** 3)
        v_dot = (C.Iz_minus_Nrdot * Q * L ** 5 * Y - (mxg - C.Yrdot) * Q * L ** 4 * N) / f4
        r_dot = (C.m_minus_Yvdot * Q * L ** 3 * N - (mxg - C.Nvdot) * Q * L ** 4 * Y) / f4
        return u_dot, v_dot, r_dot

    def mass_matrix_3dof(self):
        """Rigid-body + added mass matrix in (u, v, r) (kg, kg m, kg m^2), the one of :meth:`accelerations`
        (wind and wave loads enter through it: :mod:`shipgnc.models.environment_plant`)."""
        C, p = self.coefficients, self.p
        L, Q = p.L, p.rho / 2.0
        mxg = C.m * p.xg_m / L
        return np.array([[C.m_minus_Xudot * Q * L ** 3, 0.0, 0.0],
                         [0.0, C.m_minus_Yvdot * Q * L ** 3, (mxg - C.Yrdot) * Q * L ** 4],
                         [0.0, (mxg - C.Nvdot) * Q * L ** 4, C.Iz_minus_Nrdot * Q * L ** 5]])

    # --- contract ------------------------------------------------------------------------------
    def symbolic_derivatives(self, x, u):
        psi, su, sv, r, delta, n = x[2], x[3], x[4], x[5], x[6], x[7]
        xd, yd, psid = kinematics(psi, su, sv, r, self.current_ned_mps, lib=ca)  # eq. (5)
        act = self.actuators
        if self.actuator_mode == "ideal":
            dcmd = ca.fmin(ca.fmax(u[0], -act.rudder_max_rad), act.rudder_max_rad)
            ncmd = ca.fmin(ca.fmax(u[1], act.propeller_min_rps), act.propeller_max_rps)
            tau = self.ideal_state_time_constant_s
            delta_dot, n_dot = (dcmd - delta) / tau, (ncmd - n) / tau
            d_eff, n_eff = dcmd, ncmd
        else:
            delta_dot, n_dot = act.symbolic_rates(ca, delta, n, u[0], u[1])
            d_eff, n_eff = delta, n
        ud, vd, rd = self.accelerations(ca, su, sv, r, -d_eff, n_eff)  # file rudder = -ours
        return ca.vertcat(xd, yd, psid, ud, vd, rd, delta_dot, n_dot)

    def propeller_for_speed(self, speed_mps: float) -> float:
        """n of straight steady motion: eta3 L^4 n^2 + eta2 L^3 n u + (eta1 L^2 - C_R S) u^2 = 0.

        (v = r = delta = 0 gives e = 0; the Y_0/N_0 bias does not enter the surge balance.)
        """
        a, b, cc = self._thrust_terms()
        b, cc = b * speed_mps, cc * speed_mps ** 2
        return (-b + math.sqrt(b * b - 4 * a * cc)) / (2 * a)

    def initial_state(self, x_m, y_m, psi_rad, speed_mps, yaw_rate_rad_s=0.0):
        return np.array([x_m, y_m, psi_rad, speed_mps, 0.0, yaw_rate_rad_s, 0.0,
                         self.propeller_for_speed(speed_mps)], dtype=float)
