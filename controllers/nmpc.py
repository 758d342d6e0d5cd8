"""Nonlinear MPC (``nmpc``) in CasADi: multiple shooting, RK4, soft keep-out ellipses.

Control model (our choice, docs/BASELINES.md): the paper's design Nomoto model, eq. (7), on the
kinematics of eq. (5) with the current estimated from the observation, i.e. the same knowledge
the vector-field + SMC stack is designed with::

    x_dot = u cos(psi) - v sin(psi) + V_cx,  y_dot = u sin(psi) + v cos(psi) + V_cy,  psi_dot = r,
    r_dot = (K delta + b^ - n3 r^3 - n1 r) / T,             delta_prev+ = delta

u, v are the measured surge and sway speeds (held over the horizon: the drift angle enters as
the paper's -beta does in eq. 11), b^ the yaw-bias estimate of
:class:`shipgnc.controllers.mpc_common.YawBiasObserver` (offset-free tracking despite the mismatch with the
course-unstable tanker-model) and ``delta_prev`` an augmented state carrying the previous rudder
command so that the rudder-rate limit is a constraint of a single stage (required by fatrop's
stage structure). State z = (x, y, psi, r, delta_prev), input w = (delta, s): the rudder and
one keep-out slack per stage, shared by the ellipses (two inputs whatever the obstacle count).

    min  sum_k  q_y y_e,k^2 + q_chi (1 - cos chi~_k) + r_d (delta_k/dmax)^2 + r_dd (ddelta_k/(rate dt))^2
                + rho s_k                           (exact penalty: s = 0 whenever feasible)
    s.t. z_{k+1} = RK4(z_k, delta_k),  z_0 = z_meas, |delta_k| <= dmax,
         |delta_k - delta_prev,k| <= rate dt_k  (dt_0 = control period),
         || E_j (p_k - c_j) || - 1 >= -s_k,  s_k >= 0           (every keep-out ellipse j)

with y_e,k the cross-track error (eq. 3) to the segment predicted for stage k and chi~ the
course error (cos chi~ from the ground velocity, so no angle wrapping). The keep-out ellipse of
obstacle j is its conflict position (:class:`shipgnc.controllers.velocity_obstacle.ConflictDomain`, the
obstacle grown by the hull half-diagonal and a margin), the same region the VO gate of the
paper's stack uses. The NLP is built once (cached on the controller by its structure: horizon
and number of obstacles; the model, weights, limits and dt are parameters) and each step only
updates the parameter vector and the warm start (previous primal-dual solution, shifted by one
control period). Its functions are compiled to C once per structure and cached on disk
(:mod:`shipgnc.controllers.casadi_cache`), and the solver is called on bound NumPy buffers
(:class:`SolverBuffer`). A failed solve (solver status not success, or an exception)
applies the previous plan shifted by one period and is counted in ``info['solve_failed']``.

Solvers: ``"ipopt"`` (warm-started interior point), ``"fatrop"`` (structure-exploiting IP,
stage structure detected automatically), ``"sqpmethod"`` (SQP with CasADi's qrqp QP solver).
"""
from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from shipgnc.controllers.casadi_cache import JIT_MODES, building, cached_nlpsol
from shipgnc.controllers.colreg import ColregPolicy, colreg_reference
from shipgnc.controllers.mpc_common import TrackingStateMixin, current_estimate, ellipse_matrix, mpc_ranges
from shipgnc.controllers.velocity_obstacle import ConflictDomain
from shipgnc.core.params import ParamSchema
from shipgnc.models.equations import kinematics, nomoto_rate, rk4
from shipgnc.models.nomoto import PAPER_NOMOTO, NomotoParams

NZ = 5
SOLVERS = ("ipopt", "fatrop", "sqpmethod")
#: the control model's yaw rate enters eq. (7) saturated at this (rad/s, 57 deg/s: no hull of the
#: registry turns a tenth as fast). At a trial point far out, n3 r^3 overflowed to inf inside the
#: NLP, and fatrop froze on an infinite constraint value (casadi/casadi#3857)
R_MODEL_MAX_RAD_S = 1.0


#: NLP parameters that are numbers of the problem, not of its structure: one compiled NLP serves
#: every model, weight set and actuator (see shipgnc.controllers.casadi_cache)
THETA_NAMES = ("K_per_s", "T_s", "n3_s2_per_rad2", "n1", "b0_rad_s", "q_cross", "q_course", "r_rudder",
               "r_rudder_rate", "terminal_factor", "rudder_max_rad", "rudder_rate_max_rad_s", "slack_penalty",
               "dt_s")


def theta_vector(model: NomotoParams, weights: tuple, rudder_max: float, rate_max: float, slack_penalty: float,
                 dt_s: float) -> np.ndarray:
    """The values of :data:`THETA_NAMES`, in order."""
    return np.array([model.K_per_s, model.T_s, model.n3_s2_per_rad2, model.n1, model.b0_rad_s, *weights,
                     rudder_max, rate_max, slack_penalty, dt_s], float)


def tracking_cost(z, stage_path, pm, q_cross, q_course):
    """Stage tracking cost ``q_y y_e^2 + q_chi 2 (1 - cos chi~)`` of the module docstring (CasADi).

    Parameters
    ----------
    z : casadi.SX or MX
        Stage state (x m, y m, psi rad, r rad/s, delta_prev rad).
    stage_path : casadi.SX or MX
        Segment of the stage: start (north m, east m), cos gamma_p, sin gamma_p.
    pm : casadi.SX or MX
        (u m/s, v m/s, V_cx m/s, V_cy m/s, b^ rad/s), held over the horizon.
    q_cross, q_course : float or expression
        Weights on y_e^2 (1/m^2) and on 2 (1 - cos chi~).
    """
    px, py, cg, sg = stage_path[0], stage_path[1], stage_path[2], stage_path[3]
    ye = -(z[0] - px) * sg + (z[1] - py) * cg                            # eq. (3)
    gx, gy, _ = kinematics(z[2], pm[0], pm[1], z[3], (pm[2], pm[3]), lib=ca)  # eq. (5)
    cos_err = (gx * cg + gy * sg) / ca.sqrt(gx ** 2 + gy ** 2 + 1e-6)
    return q_cross * ye ** 2 + q_course * 2.0 * (1.0 - cos_err)


def build_nlp(horizon: int, n_obs: int) -> dict:
    """Symbolic NLP of the module docstring for N = ``horizon`` and ``n_obs`` keep-out ellipses.

    Parameter vector p = (z0 (5), u, v, V_cx, V_cy, b^, the stage path (4 x (N+1), column-major),
    the ellipses (7 x max(n_obs, 1): centre now, matrix, velocity), theta (:data:`THETA_NAMES`)). Returns dict(nlp=..., equality
    flags of g, nw inputs per stage, F = the RK4 map F(z, delta, pm, theta)).
    """
    N, nw = horizon, 1 + (1 if n_obs else 0)  # rudder, and one keep-out slack shared by the ellipses
    zs, ws_ = ca.SX.sym("z", NZ), ca.SX.sym("d")
    pm = ca.SX.sym("pm", 5)  # u, v, V_cx, V_cy, b
    th = ca.SX.sym("theta", len(THETA_NAMES))
    K, T, n3, n1, b0, qy, qchi, rd, rdd, tf, rudder_max, rate_max, rho, dt = (th[i] for i in range(len(THETA_NAMES)))
    U, V, vcx, vcy, b = pm[0], pm[1], pm[2], pm[3], pm[4]

    def f(z, d):
        psi, r = z[2], z[3]
        xd, yd, psid = kinematics(psi, U, V, r, (vcx, vcy), lib=ca)   # eq. (5)
        # eq. (7) with the yaw rate saturated at R_MODEL_MAX_RAD_S, beyond any ship: the same
        # model wherever a ship can be, and no overflow at a solver's wild trial point
        r_m = ca.fmin(ca.fmax(r, -R_MODEL_MAX_RAD_S), R_MODEL_MAX_RAD_S)
        return ca.vertcat(xd, yd, psid, nomoto_rate(r_m, d, T, K, n3, n1, b0 + b), 0.0)

    zn = rk4(f, zs, ws_, dt)
    zn[4] = ws_
    F = ca.Function("F", [zs, ws_, pm, th], [zn])
    p_init = ca.SX.sym("z0", NZ)
    p_path = ca.SX.sym("path", 4, N + 1)       # x_k, y_k, cos gamma, sin gamma per stage
    p_obs = ca.SX.sym("obs", 7, max(n_obs, 1))  # c_x, c_y, m11, m12, m22, v_x, v_y (now)
    params = ca.vertcat(p_init, pm, ca.vec(p_path), ca.vec(p_obs), th)
    g, eq, J = [], [], 0
    Z = [ca.SX.sym(f"z{k}", NZ) for k in range(N + 1)]
    W = [ca.SX.sym(f"w{k}", nw) for k in range(N)]
    w = []

    def stage_track(z, k):
        return tracking_cost(z, p_path[:, k], pm, qy, qchi)

    for k in range(N):
        z, wk = Z[k], W[k]
        w += [z, wk]
        d = wk[0]
        if k == 0:
            g.append(z - p_init)
            eq += [True] * NZ
        g.append(Z[k + 1] - F(z, d, pm, th))
        eq += [True] * NZ
        g.append(d - z[4])
        eq.append(False)
        for j in range(n_obs):
            # constant-velocity prediction of obstacle j: its centre k dt after now
            dx = z[0] - p_obs[0, j] - p_obs[5, j] * (k * dt)
            dy = z[1] - p_obs[1, j] - p_obs[6, j] * (k * dt)
            q = p_obs[2, j] * dx * dx + 2 * p_obs[3, j] * dx * dy + p_obs[4, j] * dy * dy
            g.append(ca.sqrt(q + 1e-9) - 1.0 + wk[1])
            eq.append(False)
        if n_obs:
            J += rho * wk[1]
        J += (stage_track(z, k) if k > 0 else 0) + rd * (d / rudder_max) ** 2 \
            + rdd * ((d - z[4]) / (rate_max * dt)) ** 2
    w.append(Z[N])
    J += tf * stage_track(Z[N], N)
    return {"nlp": {"x": ca.vertcat(*w), "p": params, "f": J, "g": ca.vertcat(*g)}, "equality": eq,
            "nw": nw, "F": F}


def solver_options(name: str, equality: list, max_iter: int, warm: bool, tol: float = 1e-6,
                   warm_mu_init: float = 1e-3, raise_on_fail: bool = False) -> dict:
    """Quiet, warm-start friendly nlpsol options for ``name`` ("ipopt", "fatrop", "sqpmethod").

    ``tol``: convergence tolerance; ``warm_mu_init``: initial barrier parameter of the
    interior-point solvers when warm started (a small one keeps a good guess good);
    ``raise_on_fail``: an unsuccessful solve raises RuntimeError (CasADi's ``error_on_fail``), so
    that success is known without reading the solver statistics (about 0.1 ms a call).
    """
    fail = bool(raise_on_fail)
    if name == "ipopt":
        opts = {"ipopt": {"print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": tol,
                          "acceptable_tol": 1e-4, "acceptable_iter": 5},
                "print_time": False, "error_on_fail": fail, "calc_lam_p": False}
        if warm:
            opts["ipopt"].update({"warm_start_init_point": "yes", "warm_start_bound_push": 1e-6,
                                  "warm_start_mult_bound_push": 1e-6, "warm_start_slack_bound_push": 1e-6,
                                  "mu_init": warm_mu_init})
        return opts
    if name == "fatrop":
        opts = {"structure_detection": "auto", "equality": list(equality), "print_time": False,
                "error_on_fail": fail, "calc_lam_p": False,
                "fatrop": {"print_level": 0, "max_iter": max_iter, "tol": tol}}
        if warm:
            opts["fatrop"].update({"mu_init": warm_mu_init, "bound_push": 1e-4})
        return opts
    if name == "sqpmethod":
        return {"qpsol": "qrqp", "print_header": False, "print_iteration": False, "print_status": False,
                "print_time": False, "error_on_fail": fail, "calc_lam_p": False, "max_iter": max_iter,
                "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
                "convexify_strategy": "eigen-clip", "tol_pr": tol, "tol_du": tol}
    raise ValueError(f"solver {name!r} unknown; allowed: {', '.join(SOLVERS)}")


class SolverBuffer:
    """Zero-copy calls of an nlpsol through CasADi's FunctionBuffer.

    Converting the eight NumPy inputs to CasADi matrices and the six outputs back costs about
    0.3-0.4 ms per call for this NLP (a third of the solve); here the inputs and outputs are
    NumPy arrays bound once (``self.inp[name]``, ``self.out[name]``) and a call only runs the
    solver on them.
    """

    def __init__(self, solver: ca.Function):
        self.solver = solver
        self.buf, self._eval = solver.buffer()
        self.inp = {n: np.zeros(solver.nnz_in(i)) for i, n in enumerate(solver.name_in())}
        self.out = {n: np.zeros(solver.nnz_out(i)) for i, n in enumerate(solver.name_out())}
        for i, n in enumerate(solver.name_in()):
            self.buf.set_arg(i, memoryview(self.inp[n]))
        for i, n in enumerate(solver.name_out()):
            self.buf.set_res(i, memoryview(self.out[n]))

    def __call__(self, **inputs) -> dict:
        """Copy ``inputs`` (missing: zeros) into the bound arrays, solve; outputs in ``self.out``."""
        for n, arr in self.inp.items():
            v = inputs.get(n)
            if v is None:
                arr.fill(0.0)
            else:
                arr[:] = v
        self._eval()
        return self.out

    def stats(self) -> dict:
        """Solver statistics of the last buffered call (``success``, ``iter_count``, timings)."""
        return self.buf.stats()


class NMPC(TrackingStateMixin):
    """NMPC path follower with obstacle keep-out (``nmpc``); see the module docstring.

    Parameters
    ----------
    horizon : int
        N shooting intervals (default 40).
    dt_s : float
        Shooting interval (s); default 0.5 s, so N = 40 sees 20 s (about 4 ship lengths) ahead.
    solver : str
        "ipopt", "fatrop" or "sqpmethod".
    q_cross : float
        Weight on y_e^2 (1/m^2). q_course: on 2 (1 - cos chi~). r_rudder, r_rudder_rate: on the
        rudder (per delta_max) and rudder increment (per rate_max dt), squared.
    terminal_factor : float
        Weight multiplier of the terminal tracking term.
    margin_m : float
        Keep-out margin beyond obstacle + hull half-diagonal (m).
    slack_penalty : float
        rho of the L1 exact penalty on the keep-out slacks.
    max_iter : int
        Iteration limit per solve; reaching it counts as a failure.
    tol, warm_mu_init : float
        Solver tolerance and the initial barrier parameter of warm-started solves.
    jit : bool or "auto"
        Compile the NLP functions to C and cache the compiled solver on disk
        (:mod:`shipgnc.controllers.casadi_cache`): about 10 s the first time for a given horizon and
        number of obstacles (the model, weights, limits and dt_s are NLP parameters, so they
        share the entry), a ~0.1 s load afterwards, about half the solve time per step.
        "auto" (default): compile if a C compiler is found, else the virtual machine; with an
        empty cache the first run steers with the virtual machine while the compile runs in
        a background process (announced on stderr);
        True: require a compiler; False: never compile.
    warm_start : bool
        Use the shifted previous solution (False: cold start from a roll-out, every step).
    model : NomotoParams
        Design model (default: the paper's).
    colreg : bool
        COLREG rules 13-17 for target ships (:func:`shipgnc.controllers.colreg.colreg_reference`):
        while the own ship gives way to a head-on or crossing target, or overtakes one, the tracked
        path is offset 3 L to starboard (an early starboard action whatever the horizon); a
        stand-on ship that may act halves its speed; the keep-out regions stay as they are.
        Default on.
    """

    name = "nmpc"

    def __init__(self, horizon: int = 40, dt_s: float = 0.5, solver: str = "fatrop", q_cross: float = 1.0,
                 q_course: float = 16.0, r_rudder: float = 0.1, r_rudder_rate: float = 0.5,
                 terminal_factor: float = 5.0, margin_m: float = 0.5, slack_penalty: float = 1000.0,
                 max_iter: int = 100, warm_start: bool = True, model: NomotoParams | dict = PAPER_NOMOTO,
                 bias_gain: float = 0.3, sway_filter_s: float = 0.0, switch_radius_m: float = 0.0,
                 tol: float = 1e-3, warm_mu_init: float = 1e-4, jit: bool | str = "auto", colreg: bool = True):
        if not isinstance(colreg, bool):
            raise ValueError(f"colreg must be true or false, got {colreg!r}")
        self.colreg = colreg
        if isinstance(model, dict):
            model = NomotoParams(**model)
        if not (math.isfinite(sway_filter_s) and sway_filter_s >= 0.0):
            raise ValueError(f"sway_filter_s must be finite and >= 0, got {sway_filter_s!r}")
        self.sway_filter_s = sway_filter_s
        for key, v in (("tol", tol), ("warm_mu_init", warm_mu_init)):
            if not (math.isfinite(v) and 0.0 < v < 1.0):
                raise ValueError(f"{key} must be in (0, 1), got {v!r}")
        if jit not in JIT_MODES:
            raise ValueError(f"jit must be true, false or \"auto\", got {jit!r}")
        self.tol, self.warm_mu_init, self.jit = tol, warm_mu_init, jit
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
        if not (isinstance(horizon, int) and 2 <= horizon <= 400):
            raise ValueError(f"horizon must be an integer in [2, 400], got {horizon!r}")
        if not (math.isfinite(dt_s) and 0.0 < dt_s <= 5.0):
            raise ValueError(f"dt_s must be in (0, 5] s, got {dt_s!r}")
        for key, v in (("q_cross", q_cross), ("q_course", q_course), ("r_rudder", r_rudder),
                       ("r_rudder_rate", r_rudder_rate), ("terminal_factor", terminal_factor),
                       ("margin_m", margin_m), ("slack_penalty", slack_penalty)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{key} must be finite and >= 0, got {v!r}")
        if not (isinstance(max_iter, int) and max_iter >= 1):
            raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
        self.horizon, self.dt_s, self.solver_name, self.model = horizon, dt_s, solver, model
        self.weights = (q_cross, q_course, r_rudder, r_rudder_rate, terminal_factor)
        self.margin_m, self.slack_penalty, self.max_iter = margin_m, slack_penalty, max_iter
        self.warm_start, self.bias_gain, self.switch_radius_m = warm_start, bias_gain, switch_radius_m
        self.params = {"horizon": horizon, "dt_s": dt_s, "solver": solver, "q_cross": q_cross,
                       "q_course": q_course, "r_rudder": r_rudder, "r_rudder_rate": r_rudder_rate,
                       "terminal_factor": terminal_factor, "margin_m": margin_m,
                       "slack_penalty": slack_penalty, "max_iter": max_iter, "warm_start": warm_start,
                       "tol": tol, "warm_mu_init": warm_mu_init, "jit": jit,
                       "bias_gain": bias_gain, "sway_filter_s": sway_filter_s, "control_model": "nomoto+kinematics",
                       "colreg": colreg,
                       "model": {"T_s": model.T_s, "K_per_s": model.K_per_s,
                                 "n3_s2_per_rad2": model.n3_s2_per_rad2, "n1": model.n1}}
        self._cache: dict = {}

    def describe(self) -> dict:
        """Parameters; after a reset also how the NLP functions ran ("compiled" or "vm")."""
        out = {"name": self.name, **self.params}
        if hasattr(self, "built_"):
            out["nlp_functions"] = "vm" if self.built_["source"] == "vm" else "compiled"
        return out

    def reset(self, scenario, plant, seed=None) -> None:
        act = plant.actuators
        self.h = scenario.simulation.control_period_s
        self.rudder_max, self.rate_max = act.rudder_max_rad, act.rudder_rate_max_rad_s
        n_obs = len(scenario.obstacles)
        stale = n_obs in self._cache and self._cache[n_obs]["source"] == "vm-building" and not building()
        if n_obs not in self._cache or stale:  # built once per structure (again once a background compile is done)
            built = build_nlp(self.horizon, n_obs)
            opts = solver_options(self.solver_name, built["equality"], self.max_iter, self.warm_start, self.tol,
                                  self.warm_mu_init, raise_on_fail=True)
            # jit="auto" with an empty cache: steer with the virtual machine at once while the
            # compiled solver is built in a background process for later runs (a first step in
            # about 0.5 s instead of about 10 s; the compile stays out of wall_time_s)
            solver, built["source"] = cached_nlpsol("nmpc_" + self.solver_name, self.solver_name, built["nlp"],
                                                    opts, self.jit, background=self.jit == "auto")
            built["solver"] = SolverBuffer(solver)
            # IPOPT's warm-start options need multipliers: its first step starts cold (fatrop's
            # small mu_init converges from the roll-out guess, so one fatrop solver does both)
            if self.warm_start and self.solver_name == "ipopt":
                cold_opts = solver_options(self.solver_name, built["equality"], self.max_iter, False, self.tol,
                                           raise_on_fail=True)
                built["cold"] = SolverBuffer(cached_nlpsol("nmpc_ipopt_cold", "ipopt", built["nlp"], cold_opts,
                                                           self.jit, background=self.jit == "auto")[0])
            else:
                built["cold"] = built["solver"]
            built["ng"] = int(built["nlp"]["g"].shape[0])
            built["nx"] = int(built["nlp"]["x"].shape[0])
            self._cache[n_obs] = built
        self.built_ = b = self._cache[n_obs]
        self.solver_, self.cold_solver_ = b["solver"], b["cold"]
        N, nw = self.horizon, b["nw"]
        stride = NZ + nw
        self._iz = np.array([[k * stride + i for i in range(NZ)] for k in range(N)] + [[N * stride + i for i in range(NZ)]])
        self._id = np.arange(N) * stride + NZ
        lbx, ubx = np.full(b["nx"], -np.inf), np.full(b["nx"], np.inf)
        lbx[self._id], ubx[self._id] = -self.rudder_max, self.rudder_max
        for j in range(nw - 1):
            lbx[self._id + 1 + j] = 0.0
        self.lbx, self.ubx = lbx, ubx
        lbg, ubg = np.zeros(b["ng"]), np.zeros(b["ng"])
        rows_per_stage = NZ + 1 + n_obs
        self._rate_rows = np.array([NZ + k * rows_per_stage + NZ for k in range(N)])
        for k in range(N):
            r0 = NZ + k * rows_per_stage + NZ
            step = self.rate_max * (self.h if k == 0 else self.dt_s)
            lbg[r0], ubg[r0] = -step, step
            lbg[r0 + 1:r0 + 1 + n_obs], ubg[r0 + 1:r0 + 1 + n_obs] = 0.0, np.inf
        self.lbg, self.ubg = lbg, ubg
        hull_half_diag = 0.5 * math.hypot(plant.hull_length_m, plant.hull_beam_m)
        obs_par = np.zeros((7, max(n_obs, 1)))
        obs_par[2, :] = obs_par[4, :] = 1e-6
        obs_par[0, :] = 1e6
        self.obstacles_ = tuple(scenario.obstacles)
        self.keep_out_margin_m = hull_half_diag + self.margin_m
        self.obs_grid_ = obs_par
        self.moving_ = [j for j, o in enumerate(self.obstacles_) if o.is_moving]
        self.colreg_ = ColregPolicy(plant.hull_length_m, enabled=self.colreg)
        self.path_offset_m_, self.speed_ratio_ = 0.0, 1.0
        self._place_obstacles(0.0, range(n_obs))
        self.theta = theta_vector(self.model, self.weights, self.rudder_max, self.rate_max, self.slack_penalty,
                                  self.dt_s)
        self.path = scenario.path
        self.reset_tracking(scenario, plant)
        self.sol_ = None  # previous successful (x, lam_x, lam_g)
        self.stats_ = []

    # -- helpers ---------------------------------------------------------------------------
    def _rollout(self, z0: np.ndarray, pm: np.ndarray) -> np.ndarray:
        F = self.built_["F"]
        zs = np.zeros((self.horizon + 1, NZ))
        zs[0] = z0
        for k in range(self.horizon):
            zs[k + 1] = np.asarray(F(zs[k], z0[4], pm, self.theta)).ravel()
        return zs

    def _stage_path(self, zs: np.ndarray, k0: int) -> np.ndarray:
        out = self._stage_path_centre(zs, k0)
        d = self.path_offset_m_
        if d:   # the COLREG starboard offset: each stage's segment origin moved d to its right
            st = out.reshape(4, -1, order="F")
            st[0] -= d * st[3]
            st[1] += d * st[2]
            out = st.ravel(order="F")
        return out

    def _stage_path_centre(self, zs: np.ndarray, k0: int) -> np.ndarray:
        """Segment of each stage from the predicted positions (switching by along-track)."""
        path, out, k = self.path, np.zeros((4, self.horizon + 1)), k0
        for i in range(self.horizon + 1):
            while k < path.n_segments - 1:
                x0, y0, gam, length = path.segment(k)
                if (zs[i, 0] - x0) * math.cos(gam) + (zs[i, 1] - y0) * math.sin(gam) < length - self.switch_radius_m:
                    break
                k += 1
            x0, y0, gam, _ = path.segment(k)
            out[:, i] = (x0, y0, math.cos(gam), math.sin(gam))
        return out.ravel(order="F")

    def cold_guess(self, z0: np.ndarray, pm: np.ndarray):
        """Cold initial guess: the roll-out of the model holding the previous rudder command."""
        w = np.zeros(self.built_["nx"])
        zs = self._rollout(z0, pm)
        w[self._iz.ravel()] = zs.ravel()
        w[self._id] = z0[4]
        return w, zs

    def _guess(self, z0, pm):
        """Shifted previous solution (interpolated by one control period), else a roll-out."""
        if self.sol_ is None or not self.warm_start:
            w, zs = self.cold_guess(z0, pm)
            return w, None, None, zs
        x, lam_x, lam_g = self.sol_
        frac = self.h / self.dt_s
        w = x.copy()
        zs = x[self._iz]
        zs_new = zs.copy()
        zs_new[:-1] = (1 - frac) * zs[:-1] + frac * zs[1:]
        zs_new[0] = z0
        w[self._iz.ravel()] = zs_new.ravel()
        return w, lam_x, lam_g, zs_new

    def _place_obstacles(self, t: float, columns) -> None:
        """Keep-out ellipses of ``columns`` at time ``t`` (s): ConfP centre and matrix now, velocity.

        Moving obstacles are predicted at constant velocity over the horizon (stage k at k dt).
        """
        for j in columns:
            o = self.obstacles_[j]
            dom = ConflictDomain.around(o, self.keep_out_margin_m, t=t)
            vn, ve = (float(v) for v in o.velocity(t))
            self.obs_grid_[:, j] = (*dom.center_m, *ellipse_matrix(dom), vn, ve)
        self.obs_par = self.obs_grid_.ravel(order="F")

    def __call__(self, t, obs):
        t0 = time.perf_counter()
        y_e, gamma, seg = self.tracker.update(obs.x, obs.y)
        if self.moving_:
            self._place_obstacles(t, self.moving_)
            self.path_offset_m_, self.speed_ratio_ = colreg_reference(self.colreg_, obs, self.obstacles_, t)
        b_hat = self.observer.update(obs.r, obs.delta)
        vcx, vcy = current_estimate(obs)
        pm = np.array([max(obs.u, 0.05), self.sway.update(obs.v), vcx, vcy, b_hat])
        z0 = np.array([obs.x, obs.y, obs.psi, obs.r, self.last_cmd])
        w0, lam_x, lam_g, zs = self._guess(z0, pm)
        p = np.concatenate([z0, pm, self._stage_path(zs, seg), self.obs_par, self.theta])
        self.last_p_ = p  # the parameter vector of this step's NLP (benchmarks replay it)
        solver = self.solver_ if lam_x is not None else self.cold_solver_
        ts = time.perf_counter()
        if not self._prediction_finite(w0, p):
            # a guess or parameter that is not finite (a NaN observation, or a roll-out that blew
            # up: before the yaw-rate saturation, the designed paper-tanker model's from 20 deg/s).
            # fatrop, given NaN, looped without end (one step ran for more than 10 minutes, beyond
            # SIGTERM's reach); ipopt failed at once. Not solved: the step is a failed solve
            ok, sol = False, None
        else:
            try:
                sol = solver(x0=w0, p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg, lam_x0=lam_x,
                             lam_g0=lam_g)
                ok = solver.buf.ret() == 0
            except RuntimeError:  # an unsuccessful solve raises (raise_on_fail), as does an evaluation error
                ok, sol = False, None
        solve_s = time.perf_counter() - ts
        try:  # bookkeeping, after the timed solve: not needed for this step's decision
            iters = float(solver.stats().get("iter_count", np.nan))
        except RuntimeError:
            iters = float("nan")
        x = sol["x"].copy() if sol is not None else None
        if ok and np.all(np.isfinite(x)):
            self.sol_ = (x, sol["lam_x"].copy(), sol["lam_g"].copy())
            delta, failed = float(x[self._id[0]]), 0.0
            self._plan_age = 0
        else:
            failed = 1.0
            delta = self._fallback()
        step = self.rate_max * self.h
        delta = min(max(delta, self.last_cmd - step, -self.rudder_max), self.last_cmd + step, self.rudder_max)
        self.last_cmd = delta
        n_c = self.speed(obs.u, self.U_d * self.speed_ratio_)
        plan = self.sol_[0] if self.sol_ is not None else w0
        psi_next = plan[self._iz[1, 2]]
        slack = float(np.sum(plan[self._id[:, None] + 1 + np.arange(self.built_["nw"] - 1)])) \
            if self.built_["nw"] > 1 else 0.0
        info = {"y_e": y_e, "gamma_p": gamma, "segment": float(seg), "psi_d": math.remainder(psi_next, 2 * math.pi),
                "U_d": self.U_d, "b_hat": b_hat, "solve_time_s": solve_s, "solve_failed": failed,
                "nlp_iterations": iters, "slack_sum": slack, "step_time_s": time.perf_counter() - t0}
        return (delta, n_c), info

    def _prediction_finite(self, w0: np.ndarray, p: np.ndarray) -> bool:
        """Whether the solver's inputs, the initial guess ``w0`` and the parameters ``p``, are
        finite. With the model's yaw rate saturated (:data:`R_MODEL_MAX_RAD_S`), a finite state,
        rudder and parameter vector give a finite prediction, so the inputs are what to check
        (two array tests, a few microseconds; calling the model's F from here cost 60 us)."""
        return bool(np.isfinite(w0).all() and np.isfinite(p).all())

    def _fallback(self) -> float:
        """The previous plan's rudder one control period later (or hold the last command)."""
        if self.sol_ is None:
            return self.last_cmd
        self._plan_age = getattr(self, "_plan_age", 0) + 1
        t_plan = self._plan_age * self.h
        grid = np.arange(self.horizon) * self.dt_s
        return float(np.interp(t_plan, grid, self.sol_[0][self._id]))


def make_nmpc(**params) -> NMPC:
    """baseline: CasADi NMPC, Nomoto+kinematics, multiple shooting, soft keep-out ellipses (fatrop/ipopt).

    Keyword parameters of :class:`NMPC` (:data:`SCHEMA`).
    """
    return NMPC(**SCHEMA.check(params, "controller.nmpc"))


SCHEMA = ParamSchema.from_callables(NMPC, ranges=mpc_ranges(NMPC))
make_nmpc.schema = SCHEMA
