"""The compiled closed-loop twin of ``vf-smc`` without obstacles (:mod:`shipgnc.core.fused_loop`).

One CasADi function advances the plant and the controller by a control period: the observation's
drift angle (eq. 5, :func:`~shipgnc.models.equations.kinematics`), the cross-track error of
eq. (3), the vector-field course of eq. (11), the integral SMC of eq. (10) with its clamping
anti-windup, the surge PI with its feed-forward, the saturation of both commands and the plant's
RK4 step (the very expression the compiled step evaluates). Every expression is the Python law's,
written in the same order with the same operations, and every parameter is an input (no constant
folding), so a fused run gives the Python loop's numbers bit for bit (tests/test_fused.py; the
kernel also compares the first step of every run and falls back on any difference). Branches
become ``if_else``; ``math.remainder``, ``copysign``, ``atan2``, ``log``, ``exp`` and ``atan`` are
the same libm calls in the generated C.

Fused: a :class:`~shipgnc.core.interfaces.Cascade` of exactly
:class:`~shipgnc.controllers.vector_field.VectorFieldGuidance` (no obstacle field after its reset:
a scenario without obstacles, or avoidance disabled) and
:class:`~shipgnc.controllers.smc.SMCAutopilot` of :class:`~shipgnc.controllers.smc.HeadingSMC`
(with or without its reference model) and :class:`~shipgnc.controllers.smc.SpeedPI`, on a plant with the
3-DOF state (x, y, psi, u, v, r, delta, n) and its standard observation (``tanker-model``,
``paper-tanker``, ``kvlcc2``, ``esso-osaka-mss``; not under wind or wave loads). Anything else runs
the Python controller. The path tracker stays in Python (the twin reports when the next state
reaches the end of its segment).

Compiling, as for the RK4 step (:mod:`shipgnc.core.compiled_step`): where the plant's RK4 step is
compiled, a cached library is used at once, and a new one (about 1 s) is built when
``compile_step=True`` or once this process has run ``COMPILE_AFTER_STEPS`` steps of the plant;
``compile_step=False``, or a plant whose step runs in the virtual machine, never fuses.
"""
from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from shipgnc.controllers.smc import HeadingSMC, SMCAutopilot, SpeedPI
from shipgnc.controllers.vector_field import HALF_PI, VectorFieldGuidance
from shipgnc.core.compiled_step import COMPILE_AFTER_STEPS, compiled_function, step_for
from shipgnc.core.fused_loop import FusedTwin, register_fuser
from shipgnc.core.interfaces import Cascade
from shipgnc.models.base import SurgeSwayYawObservation
from shipgnc.models.equations import kinematics

STATE_NAMES = ("x", "y", "psi", "u", "v", "r", "delta", "n")
#: the info keys of the cascade, in the order it reports them
INFO_KEYS = ("y_e", "gamma_p", "segment", "theta", "chi_v", "psi_err", "s", "int_psi_err", "delta_smc",
             "psi_ref", "r_ref", "psi_d", "U_d")
#: the parameter vector: (name, index)
PARAMS = ("sx0", "sy0", "gamma", "sc", "ss", "segment", "delta_m", "k_theta", "theta0", "drift", "speed",
          "T", "K", "n3", "n1", "two_lam", "lam2", "K_d", "eta", "phi", "dt_h", "rudder_max", "anti_windup",
          "r_d", "r_d_dot", "kp", "ki", "n_ff", "pi_lo", "pi_hi", "dt_u", "lo0", "hi0", "lo1", "hi1",
          "cx", "cy", "xe", "ye", "lx0", "ly0", "lc", "ls", "llen", "omega_ref", "r_ref_max")
_P = {name: i for i, name in enumerate(PARAMS)}


def supported(controller, plant) -> str | None:
    """Why ``controller`` (reset) on ``plant`` has no fused twin here, or None."""
    if type(controller) is not Cascade:
        return "not a Cascade"
    g, a = controller.guidance, controller.autopilot
    if type(g) is not VectorFieldGuidance or g.field is not None:
        return "guidance other than the vector field without obstacles"
    if type(a) is not SMCAutopilot or type(a.heading) is not HeadingSMC or type(a.speed) is not SpeedPI:
        return "autopilot other than HeadingSMC + SpeedPI"
    if (not isinstance(plant, SurgeSwayYawObservation) or type(plant).observe is not SurgeSwayYawObservation.observe
            or tuple(plant.state_names) != STATE_NAMES):
        return f"plant {getattr(plant, 'name', type(plant).__name__)!r}"
    return None


def _closed_loop(plant, h_s: float, substeps: int, reference: bool) -> ca.Function:
    """``fused_vf_smc(a, p) -> (a_next, out)`` (see :class:`~shipgnc.core.fused_loop.FusedTwin`);
    ``a`` = (state, the SMC's integral, the PI's integral[, the reference model's psi_ref and r_ref])."""
    nx = plant.nx
    n_aux = 4 if reference else 2
    a = ca.SX.sym("a", nx + n_aux)
    p = ca.SX.sym("p", len(PARAMS))
    P = {name: p[i] for name, i in _P.items()}
    x = a[:nx]
    z_h, z_u = a[nx], a[nx + 1]
    px, py, psi, u, v, r = x[0], x[1], x[2], x[3], x[4], x[5]
    # the observation's drift angle (SurgeSwayYawObservation.observe -> observation)
    gx, gy, _ = kinematics(psi, u, v, r, (P["cx"], P["cy"]), lib=ca)
    beta = ca.if_else(ca.hypot(gx, gy) > 1e-9, ca.remainder(ca.atan2(gy, gx) - psi, math.tau), 0.0)
    # VectorFieldGuidance.__call__: WaypointPath.cross_track, vector_field_course
    dx, dy = px - P["sx0"], py - P["sy0"]
    y_e = -dx * P["ss"] + dy * P["sc"]
    theta = P["k_theta"] * ca.fabs(y_e) + P["theta0"]
    ratio = ca.fabs(y_e) / P["delta_m"]
    exponent = theta * ca.log(ratio)
    angle = ca.if_else(ratio == 0.0, 0.0, ca.if_else(exponent > 700.0, HALF_PI, ca.atan(ca.exp(exponent))))
    chi_v = P["gamma"] - ca.copysign(angle, y_e)
    psi_d = ca.remainder(chi_v - ca.if_else(P["drift"] > 0.5, beta, 0.0), math.tau)
    if reference:
        # HeadingSMC._reference (its state starts at the first observation: a[nx + 2:] = psi0, r0)
        psi_ref, r_ref = a[nx + 2], a[nx + 3]
        w, dt = P["omega_ref"], P["dt_h"]
        acc = w * w * ca.remainder(psi_d - psi_ref, math.tau) - 2.0 * w * r_ref
        r_new = ca.fmin(ca.fmax(r_ref + acc * dt, -P["r_ref_max"]), P["r_ref_max"])
        acc = (r_new - r_ref) / dt
        psi_ref_next = ca.remainder(psi_ref + r_new * dt, math.tau)
        psi_target, r_d, r_d_dot = psi_ref_next, r_new, acc
    else:
        psi_target, r_d, r_d_dot = psi_d, P["r_d"], P["r_d_dot"]
    # HeadingSMC.__call__ (without the reference model r_d = r_d_dot = 0)
    err = ca.remainder(psi - psi_target, math.tau)
    sigma = r_d - P["two_lam"] * err - P["lam2"] * z_h
    sigma_dot = r_d_dot - P["two_lam"] * (r - r_d) - P["lam2"] * err
    s = r - sigma
    q = ca.fmin(ca.fmax(s / P["phi"], -1.0), 1.0)   # = the law's clamp for every non-NaN s (NaN: delta is NaN)
    delta = (P["T"] * sigma_dot + (P["n3"] * r * r + P["n1"]) * sigma - P["K_d"] * s - P["eta"] * q) / P["K"]
    frozen = ca.logic_and(P["anti_windup"] > 0.5,
                          ca.logic_and(ca.fabs(delta) >= P["rudder_max"], (delta > 0) == (err < 0)))
    z_h_next = ca.if_else(frozen, z_h, z_h + err * P["dt_h"])
    # SpeedPI.__call__
    e_u = P["speed"] - u
    n_c = P["n_ff"] + P["kp"] * e_u + P["ki"] * z_u
    lo, hi = P["pi_lo"], P["pi_hi"]
    integrate = ca.logic_or(ca.logic_and(lo < n_c, n_c < hi),
                            ca.logic_or(ca.logic_and(n_c >= hi, e_u < 0), ca.logic_and(n_c <= lo, e_u > 0)))
    z_u_next = ca.if_else(integrate, z_u + e_u * P["dt_u"], z_u)
    # simulate(): saturation to the plant's bounds (the law's clamp for every non-NaN command)
    ud = ca.fmin(ca.fmax(delta, P["lo0"]), P["hi0"])
    un = ca.fmin(ca.fmax(n_c, P["lo1"]), P["hi1"])
    x_next = plant.step_function(h_s, substeps)(x, ca.vertcat(ud, un))
    info = ca.vertcat(y_e, P["gamma"], P["segment"], theta, chi_v, err, s, z_h_next, delta, psi_target, r_d,
                      psi_d, P["speed"])
    # events: the next state's along-track distance on this segment (the tracker's switch), the
    # present state's squared distance to the last waypoint and its along-track position past the end
    along_next = (x_next[0] - P["sx0"]) * P["sc"] + (x_next[1] - P["sy0"]) * P["ss"]
    dist2 = (px - P["xe"]) * (px - P["xe"]) + (py - P["ye"]) * (py - P["ye"])
    past = (px - P["lx0"]) * P["lc"] + (py - P["ly0"]) * P["ls"] - P["llen"]
    out = ca.vertcat(delta, n_c, ud, un, info, along_next, dist2, past)
    a_next = [x_next, z_h_next, z_u_next] + ([psi_ref_next, r_new] if reference else [])
    return ca.Function("fused_vf_smc_ref" if reference else "fused_vf_smc", [a, p], [ca.vertcat(*a_next), out],
                       ["a", "p"], ["a_next", "out"])


class _Entry:
    """The fused functions of one (plant, h, substeps) (without and with the heading reference
    model), compiled once cached or asked for."""

    def __init__(self, plant, h_s: float, substeps: int):
        self.plant, self.h_s, self.substeps = plant, h_s, substeps
        self.compiled = {}
        self._looked_up, self._failed = set(), set()

    def function(self, mode, reference: bool):
        fn = self.compiled.get(reference)
        if fn is None and mode is not True and step_for(self.plant, self.h_s, self.substeps).compiled is None:
            # the plant's RK4 step itself runs in the virtual machine (a sweep over plant parameter
            # sets, each new): no library is looked up (building the graph to hash it takes ~15 ms)
            return None
        if fn is None and reference not in self._looked_up:
            self._looked_up.add(reference)
            fn = compiled_function(_closed_loop(self.plant, self.h_s, self.substeps, reference), build=False)
        if fn is None and reference not in self._failed and (
                mode is True or step_for(self.plant, self.h_s, self.substeps).steps >= COMPILE_AFTER_STEPS):
            fn = compiled_function(_closed_loop(self.plant, self.h_s, self.substeps, reference), build=True,
                                   what="the closed-loop step of vf-smc",
                                   fallback="vf-smc runs its Python controller (the same numbers)")
            if fn is None:
                self._failed.add(reference)
        if fn is not None:
            self.compiled[reference] = fn
        return fn


@functools.lru_cache(maxsize=64)
def _entry(plant, h_s: float, substeps: int) -> _Entry:
    return _Entry(plant, h_s, substeps)


@register_fuser
def fused_vf_smc(controller, scenario, plant, h_s: float, substeps: int, mode) -> FusedTwin | None:
    """The fused twin of a reset ``vf-smc`` cascade on ``plant``, or None (see the module docstring)."""
    if mode is False or supported(controller, plant) is not None:
        return None
    try:
        fn = _entry(plant, float(h_s), int(substeps)).function(mode, bool(controller.autopilot.heading.use_reference))
    except TypeError:   # a plant that cannot be hashed
        return None
    if fn is None:
        return None
    g, ap = controller.guidance, controller.autopilot
    hd, sp = ap.heading, ap.speed
    try:   # the feed-forward is solved here; a failure is the Python loop's to report (at t = 0)
        n_ff = float(sp.ff(g.speed))
    except Exception:
        return None
    lo, hi = plant.input_bounds()
    path = scenario.path
    lx0, ly0, _, llen, lc, ls = path._segments[-1]
    xe, ye = path.waypoints_m[-1]
    values = {"delta_m": g.delta_m, "k_theta": g.k_theta, "theta0": g.theta0, "drift": 1.0 if g.drift else 0.0,
              "speed": g.speed, "T": hd.model.T_s, "K": hd.model.K_per_s, "n3": hd.model.n3_s2_per_rad2,
              "n1": hd.model.n1, "two_lam": hd._two_lam, "lam2": hd._lam2, "K_d": hd.K_d, "eta": hd.eta,
              "phi": hd.phi, "dt_h": hd.dt, "rudder_max": hd.rudder_max,
              "anti_windup": 1.0 if hd.anti_windup else 0.0, "r_d": 0.0, "r_d_dot": 0.0,
              "kp": sp.kp, "ki": sp.ki, "n_ff": n_ff, "pi_lo": sp.lo, "pi_hi": sp.hi, "dt_u": sp.dt,
              "lo0": float(lo[0]), "hi0": float(hi[0]), "lo1": float(lo[1]), "hi1": float(hi[1]),
              "cx": float(plant.current_ned_mps[0]), "cy": float(plant.current_ned_mps[1]),
              "xe": float(xe), "ye": float(ye), "lx0": lx0, "ly0": ly0, "lc": lc, "ls": ls, "llen": llen,
              "omega_ref": hd.omega_ref, "r_ref_max": hd.r_ref_max}
    params = np.zeros(len(PARAMS))
    for name, value in values.items():
        params[_P[name]] = float(value)
    if not np.all(np.isfinite(params[[_P[k] for k in values]])):
        return None
    segments = path._segments
    i_seg = _P["sx0"]

    def set_segment(p, k: int) -> None:
        x0, y0, gamma, _, c, s = segments[k]
        for j, value in enumerate((x0, y0, gamma, c, s, float(k))):
            p[i_seg + j] = value

    def segment_of(x: float, y: float) -> int:   # the guidance's own tracker (a reset makes a new one)
        return g.tracker.update(x, y)[2]

    def segment_end_m(k: int) -> float:
        return segments[k][3] - g.tracker.switch_radius_m

    reference = hd.use_reference

    def initial_aux(x0) -> list[float]:   # the integrators start at 0, the reference at the first observation
        return [0.0, 0.0] + ([float(x0[2]), float(x0[5])] if reference else [])

    def sync(a) -> None:
        nx = plant.nx
        hd.z, sp.z = float(a[nx]), float(a[nx + 1])
        if reference:
            hd.psi_ref, hd.r_ref = float(a[nx + 2]), float(a[nx + 3])

    return FusedTwin(controller.name, fn, params, INFO_KEYS, set_segment, segment_of, segment_end_m, sync,
                     initial_aux)
