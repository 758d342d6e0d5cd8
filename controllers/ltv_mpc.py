"""LTV-MPC on cvxpy + OSQP: heading / cross-track dynamics linearised along the last prediction.

Prediction model (path frame of the current segment, angle gamma_p; Nomoto design model)::

    y_e_dot   = u sin(psi~) + v cos(psi~) + c_perp                psi~ = psi - gamma_p (rad), eq. (6)
    psi~_dot  = r
    r_dot     = (K delta + b^ - n3 r^3 - n1 r) / T   eq. (7), b^ from :class:`YawBiasObserver`

with u, v the measured surge and sway speeds (m/s, held; the drift angle) and c_perp the cross-path component of the estimated
current (m/s). Along the previous predicted trajectory (psi~_bar_k, r_bar_k) the model is
linearised, ``z_dot = A_k z + B delta + c_k``, and discretised with a second-order Taylor
expansion over the prediction step dt: ``Ad = I + A dt + A^2 dt^2/2``,
``Bd = (I dt + A dt^2/2) B``; the affine term likewise. The non-zero entries of Ad, Bd and the
offsets are cvxpy Parameters (one vector of length N each), so the QP is DPP: it is built and
compiled once in ``reset`` and each step only writes ``Parameter.value`` and calls OSQP, warm
started from its previous solution.

Scaling: the variables are y_e / 1 m, psi~ / 0.5 rad, r / 0.05 rad/s and delta / delta_max, so
every entry is O(1) and OSQP (adaptive rho) converges in tens of iterations.

Cost::

    sum_k q_y y_e^2 + q_chi (y_e_dot / U)^2 + q_r r^2 + r_d delta^2 + r_dd (delta_k - delta_{k-1})^2

(scaled units; y_e_dot / U = sin of the course error, linearised like the dynamics, so that a
steady crab angle against a current costs nothing) with hard |delta| <= delta_max and |delta_k - delta_{k-1}| <= rate_max dt
(rate_max h for the first move). Path following only: this baseline has no obstacle terms
(documented in docs/BASELINES.md); it tracks the segment the :class:`PathTracker` is on.

This module also holds the two small estimators both MPCs share (no CasADi here).
"""
from __future__ import annotations

import math
import time

import numpy as np

from controllers.smc import SpeedPI
from models.nomoto import PAPER_NOMOTO, NomotoParams
from research.path import PathTracker

SCALE_Y_M, SCALE_PSI_RAD, SCALE_R_RAD_S = 1.0, 0.5, 0.05
#: rows of the stage-coefficient Parameter: Ad entries, Bd entries, offsets, course-rate terms
COEFFICIENTS = ("a_yp", "a_yr", "a_pr", "a_rr", "b_p", "b_r", "c_y", "c_p", "c_r", "v_p", "v_c")


def current_estimate(obs) -> tuple[float, float]:
    """Current (north, east) in m/s: ground velocity (U, beta) minus water-relative (u, v)."""
    chi = obs.psi + obs.beta
    c, s = math.cos(obs.psi), math.sin(obs.psi)
    return (obs.U * math.cos(chi) - (obs.u * c - obs.v * s),
            obs.U * math.sin(chi) - (obs.u * s + obs.v * c))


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


class LTVMPC:
    """LTV-MPC path follower (``ltv-mpc``); see the module docstring.

    Parameters
    ----------
    horizon : int
        N prediction steps.
    dt_s : float
        Prediction step (s); the controller still runs at the scenario's control period.
    q_cross, q_course, q_rate, r_rudder, r_rudder_rate : float
        Weights on scaled y_e, psi~, r, delta and the rudder increment.
    terminal_factor : float
        Terminal weight multiplier on y_e and psi~.
    model : NomotoParams
        Design model (default: the paper's, as the SMC uses).
    bias_gain : float
        Gain of :class:`YawBiasObserver`.
    solver : str
        "OSQP" (default) or "CLARABEL".
    """

    name = "ltv-mpc"

    def __init__(self, horizon: int = 40, dt_s: float = 0.5, q_cross: float = 1.0, q_course: float = 16.0,
                 q_rate: float = 0.2, r_rudder: float = 0.05, r_rudder_rate: float = 0.5,
                 terminal_factor: float = 5.0, model: NomotoParams | dict = PAPER_NOMOTO,
                 bias_gain: float = 0.3, sway_filter_s: float = 0.0, solver: str = "OSQP",
                 switch_radius_m: float = 0.0):
        if isinstance(model, dict):
            model = NomotoParams(**model)
        if not (math.isfinite(sway_filter_s) and sway_filter_s >= 0.0):
            raise ValueError(f"sway_filter_s must be finite and >= 0, got {sway_filter_s!r}")
        self.sway_filter_s = sway_filter_s
        if not (isinstance(horizon, int) and 2 <= horizon <= 400):
            raise ValueError(f"horizon must be an integer in [2, 400], got {horizon!r}")
        if not (math.isfinite(dt_s) and 0.0 < dt_s <= 5.0):
            raise ValueError(f"dt_s must be in (0, 5] s, got {dt_s!r}")
        if solver not in ("OSQP", "CLARABEL"):
            raise ValueError(f"solver must be 'OSQP' or 'CLARABEL', got {solver!r}")
        for key, v in (("q_cross", q_cross), ("q_course", q_course), ("q_rate", q_rate), ("r_rudder", r_rudder),
                       ("r_rudder_rate", r_rudder_rate), ("terminal_factor", terminal_factor)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{key} must be finite and >= 0, got {v!r}")
        self.horizon, self.dt_s, self.model, self.solver = horizon, dt_s, model, solver
        self.weights = (q_cross, q_course, q_rate, r_rudder, r_rudder_rate, terminal_factor)
        self.bias_gain, self.switch_radius_m = bias_gain, switch_radius_m
        self.params = {"horizon": horizon, "dt_s": dt_s, "q_cross": q_cross, "q_course": q_course,
                       "q_rate": q_rate, "r_rudder": r_rudder, "r_rudder_rate": r_rudder_rate,
                       "terminal_factor": terminal_factor, "bias_gain": bias_gain, "sway_filter_s": sway_filter_s, "solver": solver,
                       "model": {"T_s": model.T_s, "K_per_s": model.K_per_s,
                                 "n3_s2_per_rad2": model.n3_s2_per_rad2, "n1": model.n1}}
        self.problem_ = None

    def describe(self) -> dict:
        return {"name": self.name, **self.params}

    # -- the QP, built once ---------------------------------------------------------------
    def _build(self, rudder_max_rad: float) -> None:
        import cvxpy as cp
        N = self.horizon
        qy, qp, qr, rd, rdd, tf = self.weights
        y, p, r = cp.Variable(N + 1), cp.Variable(N + 1), cp.Variable(N + 1)
        d = cp.Variable(N)
        # every stage coefficient in one (11, N) Parameter: one value write (and check) a step
        coef = cp.Parameter((len(COEFFICIENTS), N))
        par = {k: coef[i] for i, k in enumerate(COEFFICIENTS)}
        z0 = cp.Parameter(3)
        d_prev = cp.Parameter()
        step0 = cp.Parameter(nonneg=True)  # first rudder move bound (scaled)
        step = self.model_rate_step_scaled
        cons = [y[0] == z0[0], p[0] == z0[1], r[0] == z0[2],
                y[1:] == y[:-1] + cp.multiply(par["a_yp"], p[:-1]) + cp.multiply(par["a_yr"], r[:-1]) + par["c_y"],
                p[1:] == p[:-1] + cp.multiply(par["a_pr"], r[:-1]) + cp.multiply(par["b_p"], d) + par["c_p"],
                r[1:] == cp.multiply(par["a_rr"], r[:-1]) + cp.multiply(par["b_r"], d) + par["c_r"],
                cp.abs(d) <= 1.0, cp.abs(d[0] - d_prev) <= step0, cp.abs(cp.diff(d)) <= step]
        course = cp.multiply(par["v_p"], p[1:]) + par["v_c"]  # y_e_dot / U ~ sin(course error)
        cost = (qy * cp.sum_squares(y[1:N]) + qp * cp.sum_squares(course[:-1]) + qr * cp.sum_squares(r[1:])
                + tf * (qy * cp.square(y[N]) + qp * cp.square(course[-1]))
                + rd * cp.sum_squares(d) + rdd * (cp.square(d[0] - d_prev) + cp.sum_squares(cp.diff(d))))
        self.problem_ = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem_.is_dpp():
            raise RuntimeError("LTV-MPC problem is not DPP")
        self.vars_, self.coef_, self.z0_, self.d_prev_, self.step0_ = (y, p, r, d), coef, z0, d_prev, step0
        self._built_for = rudder_max_rad

    def reset(self, scenario, plant, seed=None) -> None:
        self.h = scenario.simulation.control_period_s
        self.rudder_max = plant.actuators.rudder_max_rad
        rate = plant.actuators.rudder_rate_max_rad_s
        self.model_rate_step_scaled = min(2.0, rate * self.dt_s / self.rudder_max)
        self.step0_value = min(2.0, rate * self.h / self.rudder_max)
        if self.problem_ is None or self._built_for != self.rudder_max:
            self._build(self.rudder_max)
        self.tracker = PathTracker(scenario.path, self.switch_radius_m)
        self.speed = SpeedPI()
        self.speed.reset(plant, self.h)
        self.U_d = scenario.path.speed_mps
        self.observer = YawBiasObserver(self.model, self.bias_gain)
        self.observer.reset(self.h, self.rudder_max)
        self.sway = LowPass(self.sway_filter_s, self.h)
        self.last_cmd = 0.0
        self.plan_p = None  # previous predicted psi~ (rad) and r (rad/s), length N+1
        self.plan_r = None
        self.plan_d = None
        self.iterations_ = []

    def _set_parameters(self, U: float, V: float, c_perp: float, b: float, psi_e: float, r0: float) -> None:
        N, dt, m = self.horizon, self.dt_s, self.model
        if self.plan_p is None:
            pb, rb = np.full(N + 1, psi_e), np.full(N + 1, r0)
        else:  # previous prediction, shifted by one control period
            tt = np.arange(N + 1) * dt + self.h
            grid = np.arange(N + 1) * dt
            pb, rb = np.interp(tt, grid, self.plan_p), np.interp(tt, grid, self.plan_r)
        a_all = U * np.cos(pb) - V * np.sin(pb)                     # d y_dot / d psi~
        fy_all = U * np.sin(pb) + V * np.cos(pb) - a_all * pb + c_perp  # affine part of y_dot
        pv = {"v_p": a_all[1:] * SCALE_PSI_RAD / U, "v_c": fy_all[1:] / U}
        a, fy, pb, rb = a_all[:-1], fy_all[:-1], pb[:-1], rb[:-1]
        damp = (3.0 * m.n3_s2_per_rad2 * rb ** 2 + m.n1) / m.T_s
        fr = (2.0 * m.n3_s2_per_rad2 * rb ** 3 + b) / m.T_s  # affine part of r_dot
        kb = m.K_per_s / m.T_s * self.rudder_max             # r_dot per scaled rudder
        # second-order Taylor of the chain y <- psi~ <- r (Sy, Sp, Sr scale the states)
        Sy, Sp, Sr = SCALE_Y_M, SCALE_PSI_RAD, SCALE_R_RAD_S
        a_rr = 1.0 - damp * dt + 0.5 * (damp * dt) ** 2
        pv["a_yp"] = a * dt * Sp / Sy
        pv["a_yr"] = 0.5 * a * dt * dt * Sr / Sy
        pv["a_pr"] = (dt - 0.5 * damp * dt * dt) * Sr / Sp
        pv["a_rr"] = a_rr
        pv["b_p"] = np.full(N, 0.5 * dt * dt * kb / Sp)
        pv["b_r"] = (dt - 0.5 * damp * dt * dt) * kb / Sr
        pv["c_y"] = fy * dt / Sy
        pv["c_p"] = 0.5 * dt * dt * fr / Sp
        pv["c_r"] = (dt - 0.5 * damp * dt * dt) * fr / Sr
        self.coef_.value = np.vstack([pv[k] for k in COEFFICIENTS])

    def __call__(self, t, obs):
        t0 = time.perf_counter()
        y_e, gamma, seg = self.tracker.update(obs.x, obs.y)
        b = self.observer.update(obs.r, obs.delta)
        cx, cy = current_estimate(obs)
        c_perp = -cx * math.sin(gamma) + cy * math.cos(gamma)
        psi_e = math.remainder(obs.psi - gamma, 2 * math.pi)
        U = max(obs.u, 0.05)
        self._set_parameters(U, self.sway.update(obs.v), c_perp, b, psi_e, obs.r)
        self.z0_.value = np.array([y_e / SCALE_Y_M, psi_e / SCALE_PSI_RAD, obs.r / SCALE_R_RAD_S])
        self.d_prev_.value = self.last_cmd / self.rudder_max
        self.step0_.value = self.step0_value
        ts = time.perf_counter()
        failed = 0.0
        try:
            if self.solver == "OSQP":
                # the first solve after reset sets OSQP up afresh: a reused controller must not
                # warm start from its previous run (bit-identical results for the same scenario)
                self.problem_.solve(solver="OSQP", warm_start=self.plan_p is not None, eps_abs=1e-4, eps_rel=1e-4,
                                    max_iter=4000, adaptive_rho=True)
            else:
                self.problem_.solve(solver="CLARABEL")
            ok = self.problem_.status in ("optimal", "optimal_inaccurate")
        except Exception:  # solver error: counted, fallback used
            ok = False
        solve_s = time.perf_counter() - ts
        y, p, r, d = self.vars_
        if ok and d.value is not None:
            delta = float(d.value[0]) * self.rudder_max
            self.plan_p, self.plan_r = p.value * SCALE_PSI_RAD, r.value * SCALE_R_RAD_S
            self.plan_d = d.value * self.rudder_max
        else:
            failed = 1.0
            delta = self.last_cmd  # fallback: hold the last command
        step = self.step0_value * self.rudder_max
        delta = min(max(delta, self.last_cmd - step, -self.rudder_max), self.last_cmd + step, self.rudder_max)
        self.last_cmd = delta
        stats = self.problem_.solver_stats
        iters = float(stats.num_iters) if (stats is not None and stats.num_iters is not None) else float("nan")
        n_c = self.speed(obs.u, self.U_d)
        psi_d = gamma + (self.plan_p[1] if self.plan_p is not None else psi_e)
        info = {"y_e": y_e, "gamma_p": gamma, "segment": float(seg), "psi_d": math.remainder(psi_d, 2 * math.pi),
                "U_d": self.U_d, "b_hat": b, "solve_time_s": solve_s, "solve_failed": failed,
                "qp_iterations": iters, "step_time_s": time.perf_counter() - t0}
        return (delta, n_c), info


def make_ltv_mpc(**params) -> LTVMPC:
    """Build ``ltv-mpc`` (keyword parameters of :class:`LTVMPC`)."""
    return LTVMPC(**params)
