"""Identification of the first-order nonlinear Nomoto model, eq. (7), from one manoeuvring test.

    T r_dot + n3 r^3 + n1 r = K delta + b0                                          eq. (7)

Eq. (7) is unchanged when all five coefficients are multiplied by one constant, so only four
combinations are identifiable. Both methods estimate them in the rate form

    r_dot = a delta + b - c r^3 - d r,   (a, b, c, d) = (K, b0, n3, n1) / T

and report K = a/|d|, T = 1/|d|, n3 = c/|d|, b0 = b/|d| and n1 = sign(d): with n1 fixed to 1
(the default, a course-stable ship) d is constrained to be positive; ``free_n1=True`` lets the
sign of n1 follow the data (n1 = -1 for a course-unstable ship). Units: SI radians, K (1/s),
T (s), n3 (s^2/rad^2), b0 (rad/s); the rudder is held between samples (zero-order hold).

Methods
-------
``"ls"`` -- the paper's LS-SVM in spirit: a linear-kernel LS-SVM is ridge regression with an
unpenalised bias, here applied to eq. (7) integrated over consecutive windows of
``window_s`` seconds (so no second derivative of a noisy heading is needed)::

    r(t_j) - r(t_i) = a int delta dt + b (t_j - t_i) - c int r^3 dt - d (psi(t_j) - psi(t_i))

with psi and r from a smoothing spline of the heading (smoothing chosen by generalised
cross-validation) or the logged yaw rate when there is one. Standard errors:
sigma^2 (X'X + L)^-1 X'X (X'X + L)^-1 with sigma^2 from the residuals.

``"shooting"`` -- simulation error: minimise sum_k (psi_k - psi_hat_k)^2 over (a, b, c, d) and the
states at nodes every ``segment_s`` seconds, the model integrated by RK4 (one step a sample)
between nodes and continuity imposed at the nodes (multiple shooting; CasADi + IPOPT), started
from the ``"ls"`` estimate. At the optimum the trajectory is continuous, so the Gauss-Newton
covariance sigma^2 (J'J)^-1 uses the Jacobian J of the single-shooting heading residuals with
respect to (a, b, c, d, psi_0, r_0); the covariance of (K, T, n3, b0) follows by the delta method.

Prediction (:meth:`NomotoFit.predict`) is a free-run simulation from the first sample, or, with
``one_step=True``, the paper's one-step-ahead heading prediction from the measured state.
"""
from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from shipgnc.models.equations import nomoto_rate, rk4
from shipgnc.models.identification.rate_model import (estimate_initial_state, k_step_ahead, rate_params_to_nomoto,
                                              scaled_inverse_gram, simulate_rate_model, smooth_heading)
from shipgnc.models.nomoto import NomotoParams, NomotoPlant
from shipgnc.models.testlog import TestLog

__all__ = ["METHODS", "NomotoFit", "simulate_rate_model", "k_step_ahead"]

METHODS = ("ls", "shooting")
PARAM_NAMES = ("K", "T", "n3", "b0")


def _record(X, rudder_rad=None, heading_rad=None, yaw_rate_rad_s=None):
    """(t, delta, psi, r or None) from a TestLog or from arrays."""
    if isinstance(X, TestLog):
        return X.time_s, X.rudder_rad, X.heading_rad, X.yaw_rate_rad_s
    if rudder_rad is None or heading_rad is None:
        raise ValueError("fit/predict needs a TestLog or (time_s, rudder_rad, heading_rad) arrays")
    log = TestLog(time_s=X, rudder_rad=rudder_rad, heading_rad=heading_rad, yaw_rate_rad_s=yaw_rate_rad_s)
    return log.time_s, log.rudder_rad, log.heading_rad, log.yaw_rate_rad_s


class NomotoFit:
    """Estimator of eq. (7) in the scikit-learn style (hyper-parameters only in ``__init__``).

    Parameters
    ----------
    method : {"ls", "shooting"}
        Regularised least squares on the integrated rate equation, or multiple-shooting
        simulation-error fit (see the module docstring).
    free_n1 : bool
        Let the sign of n1 follow the data; otherwise n1 = 1.
    window_s : float
        Integration window of ``"ls"`` (s).
    ridge : float
        Ridge weight of ``"ls"`` relative to the mean diagonal of X'X (the LS-SVM 1/gamma).
    segment_s : float
        Shooting interval (s) of ``"shooting"``.
    max_iter : int
        IPOPT iteration limit.

    Attributes (after :meth:`fit`)
    ------------------------------
    K_, T_, n3_, n1_, b0_ : float
        Estimates in SI radians (1/s, s, s^2/rad^2, -, rad/s).
    K_std_, T_std_, n3_std_, b0_std_ : float
        Standard errors; ``covariance_`` (4, 4) of (K, T, n3, b0).
    theta_ : ndarray (4,)
        (a, b, c, d) = (K, b0, n3, n1)/T.
    x0_ : ndarray (2,)
        Initial (psi rad, r rad/s) of the training record (fitted by "shooting").
    residual_std_rad_ : float
        Heading residual standard deviation (shooting) or rate-equation residual (ls).
    train_rms_rad_, train_one_step_rms_rad_ : float
        Free-run and one-step-ahead heading RMS error on the training record.
    fit_time_s_, success_, message_, n_samples_ : float, bool, str, int
    """

    def __init__(self, method: str = "shooting", free_n1: bool = False, window_s: float = 30.0,
                 ridge: float = 1e-8, segment_s: float = 5.0, max_iter: int = 200):
        self.method = method
        self.free_n1 = free_n1
        self.window_s = window_s
        self.ridge = ridge
        self.segment_s = segment_s
        self.max_iter = max_iter

    def get_params(self, deep: bool = True) -> dict:
        return {k: getattr(self, k) for k in ("method", "free_n1", "window_s", "ridge", "segment_s", "max_iter")}

    def set_params(self, **params) -> "NomotoFit":
        for key, value in params.items():
            if key not in self.get_params():
                raise ValueError(f"NomotoFit has no parameter {key!r}; allowed: {', '.join(self.get_params())}")
            setattr(self, key, value)
        return self

    def _check(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method: {self.method!r} unknown; allowed: {', '.join(METHODS)}")
        for key in ("window_s", "segment_s"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{key} must be finite and > 0, got {v!r}")
        if not (math.isfinite(self.ridge) and self.ridge >= 0):
            raise ValueError(f"ridge must be finite and >= 0, got {self.ridge!r}")

    # ------------------------------------------------------------------------------------------
    def fit(self, X, rudder_rad=None, heading_rad=None, yaw_rate_rad_s=None) -> "NomotoFit":
        """Estimate from a :class:`~shipgnc.models.testlog.TestLog` (or arrays t, delta, psi[, r])."""
        self._check()
        t0 = time.perf_counter()
        t, delta, psi, r_meas = _record(X, rudder_rad, heading_rad, yaw_rate_rad_s)
        if t.size < 20:
            raise ValueError(f"the record has {t.size} samples; at least 20 are needed")
        if np.ptp(delta) == 0.0:
            raise ValueError("rudder_deg is constant over the record: K and T are not identifiable")
        r_reg = r_meas if r_meas is not None else smooth_heading(t, psi)[1]
        theta, cov_theta, resid = self._fit_ls(t, delta, psi, r_reg)
        x0 = np.array([psi[0], r_reg[0]])
        self.success_, self.message_ = True, "least squares"
        if self.method == "shooting":
            theta, x0, cov_theta, resid = self._fit_shooting(t, delta, psi, r_reg, theta)
        self.theta_ = np.asarray(theta, dtype=float)
        self.theta_covariance_ = cov_theta
        values, n1, cov = rate_params_to_nomoto(self.theta_, cov_theta)
        if not self.free_n1 and (n1 < 0 or self.theta_[3] <= 1e-8):
            raise ValueError("the fit with n1 = 1 gives T < 0 or T at its bound (a course-unstable "
                             "record); use free_n1 (--free-n1)")
        self.K_, self.T_, self.n3_, self.b0_ = (float(v) for v in values)
        self.n1_ = float(n1)
        self.covariance_ = cov
        std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        self.K_std_, self.T_std_, self.n3_std_, self.b0_std_ = (float(v) for v in std)
        self.x0_ = x0
        self.residual_std_rad_ = float(resid)
        self.n_samples_ = int(t.size)
        self.train_rms_rad_ = self.heading_rms(X, rudder_rad, heading_rad, yaw_rate_rad_s, x0=x0)
        self.train_one_step_rms_rad_ = self.heading_rms(X, rudder_rad, heading_rad, yaw_rate_rad_s,
                                                        one_step=True)
        self.fit_time_s_ = time.perf_counter() - t0
        return self

    def _fit_ls(self, t, delta, psi, r):
        """Twice-integrated rate equation over windows, with per-window nuisance offsets.

        On window w starting at sample i, for every sample k of the window (tau = t_k - t_i):
        psi_k = alpha_w + beta_w tau + a D2_k + b tau^2/2 - c R3_k - d I_k, with D2 the double
        integral of the held rudder, R3 that of r^3 and I the integral of the measured heading.
        alpha_w, beta_w absorb the unknown heading and rate at the window start.
        """
        h = np.diff(t)
        window = min(self.window_s, (t[-1] - t[0]) / 3.0)  # at least three windows
        m = max(int(round(window / float(np.median(h)))), 4)
        starts = np.arange(0, t.size, m)
        if starts[-1] > t.size - 4:
            starts = starts[:-1]
        W = starts.size
        if W < 3:
            raise ValueError(f"window_s = {self.window_s} s leaves {W} window(s); at least 3 are needed")
        cum_d = np.concatenate([[0.0], np.cumsum(delta[:-1] * h)])               # int delta (ZOH)
        cum_d2 = np.concatenate([[0.0], np.cumsum(cum_d[:-1] * h + 0.5 * delta[:-1] * h * h)])
        r3 = r ** 3
        cum_r3 = np.concatenate([[0.0], np.cumsum(0.5 * (r3[1:] + r3[:-1]) * h)])
        cum_r3_2 = np.concatenate([[0.0], np.cumsum(0.5 * (cum_r3[1:] + cum_r3[:-1]) * h)])
        cum_psi = np.concatenate([[0.0], np.cumsum(0.5 * (psi[1:] + psi[:-1]) * h)])
        win = np.searchsorted(starts, np.arange(t.size), side="right") - 1
        i0 = starts[win]
        tau = t - t[i0]
        D2 = cum_d2 - cum_d2[i0] - cum_d[i0] * tau
        R3 = cum_r3_2 - cum_r3_2[i0] - cum_r3[i0] * tau
        I = cum_psi - cum_psi[i0]
        A = np.zeros((t.size, 4 + 2 * W))
        A[:, 0], A[:, 1], A[:, 2], A[:, 3] = D2, 0.5 * tau ** 2, -R3, -I
        rows = np.arange(t.size)
        A[rows, 4 + win] = 1.0
        A[rows, 4 + W + win] = tau
        y = psi
        scale = np.sqrt(np.mean(A ** 2, axis=0))
        scale[scale == 0] = 1.0
        As = A / scale
        G = As.T @ As
        pen = np.zeros(A.shape[1])
        pen[[0, 2, 3]] = self.ridge * np.trace(G[:4, :4]) / 4   # the bias b0 and nuisances are free
        Hinv = np.linalg.pinv(G + np.diag(pen))
        z = Hinv @ As.T @ y
        if z[2] < 0:  # n3 >= 0: refit without the cubic term
            keep = [j for j in range(A.shape[1]) if j != 2]
            zk = np.linalg.pinv(G[np.ix_(keep, keep)] + np.diag(pen[keep])) @ As[:, keep].T @ y
            z = np.zeros(A.shape[1])
            z[keep] = zk
        e = y - As @ z
        s2 = float(e @ e) / max(y.size - A.shape[1], 1)
        cov_z = s2 * Hinv @ G @ Hinv
        theta = z[:4] / scale[:4]
        cov = cov_z[:4, :4] / np.outer(scale[:4], scale[:4])
        return theta, cov, math.sqrt(s2)

    def _fit_shooting(self, t, delta, psi, r_guess, theta0):
        n = t.size
        h = np.diff(t)
        M = max(int(round(self.segment_s / float(np.median(h)))), 1)
        nseg = int(math.ceil((n - 1) / M))
        pad = nseg * M - (n - 1)
        u_pad = np.concatenate([delta[:-1], np.zeros(pad)])
        h_pad = np.concatenate([h, np.zeros(pad)])      # h = 0: the padded steps do nothing
        w = np.concatenate([np.ones(n - 1), np.zeros(pad)])
        y = np.concatenate([psi[1:], np.zeros(pad)])
        F = _rk4_step()
        Fall = F.mapaccum("seg", M).map(nseg)
        p_scale = np.maximum(np.abs(theta0), 1e-3 * np.max(np.abs(theta0)))
        p_scale[1] = max(abs(theta0[1]), 1e-2 * abs(theta0[0]) * 0.1, 1e-8)
        r_scale = max(float(np.std(r_guess)), 1e-4)
        z = ca.MX.sym("z", 4)
        S = ca.MX.sym("S", 2, nseg)
        p = z * p_scale
        nodes = ca.vertcat(S[0, :], S[1, :] * r_scale)
        X = Fall(nodes, ca.DM(u_pad).T, ca.DM(h_pad).T, ca.repmat(p, 1, nseg * M))
        s_ref = 1e-3
        e = (X[0, :] - ca.DM(y).T) * ca.DM(w).T / s_ref
        e0 = (nodes[0, 0] - psi[0]) / s_ref
        J = 0.5 * (ca.sumsqr(e) + e0 ** 2) / n
        ends = X[:, [(j + 1) * M - 1 for j in range(nseg - 1)]]
        g = ca.vec((nodes[:, 1:] - ends) / ca.DM([1.0, r_scale]))
        w_all = ca.vertcat(z, ca.vec(S))
        nlp = {"x": w_all, "f": J, "g": g}
        node_idx = np.arange(nseg) * M
        S0 = np.vstack([psi[node_idx], r_guess[node_idx] / r_scale])
        lbx = np.full(4 + 2 * nseg, -np.inf)
        lbx[2] = 0.0                                       # n3 >= 0
        if not self.free_n1:
            lbx[3] = 1e-9 / p_scale[3]                     # n1 = 1: T > 0
        z0 = theta0 / p_scale
        z0[2] = max(z0[2], 0.0)
        if not self.free_n1 and z0[3] <= 0:
            z0[3] = 1.0
        w0 = np.concatenate([z0, S0.ravel(order="F")])
        # A log in the wrong units (ms for s, rad for deg) gives a start whose segments overflow:
        # refused here, before IPOPT, whose first evaluation would only find the same NaN.
        f0, g0 = (np.asarray(v, dtype=float) for v in ca.Function("nomoto_ms_start", [w_all], [J, g])(w0))
        if not (np.all(np.isfinite(f0)) and np.all(np.isfinite(g0))):
            raise FitFailed(f"the model started from the least-squares estimate is not finite over a "
                            f"{self.segment_s:g} s shooting segment; check the log's units (time_s in s, "
                            "angles in deg)")
        # show_eval_warnings off: a NaN met during the iterations (a trial step too long) is IPOPT's
        # to handle by backtracking, or ends in a return status we report; CasADi would print each
        solver = ca.nlpsol("nomoto_ms", "ipopt", nlp, {
            "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "show_eval_warnings": False,
            "ipopt.tol": 1e-12, "ipopt.acceptable_tol": 1e-9, "ipopt.max_iter": int(self.max_iter)})
        sol = solver(x0=w0, lbx=lbx, lbg=0.0, ubg=0.0)
        stats = solver.stats()
        xopt = np.asarray(sol["x"]).ravel()
        theta = xopt[:4] * p_scale
        x0 = np.array([xopt[4], xopt[5] * r_scale])
        self.success_ = bool(stats["success"])
        self.message_ = f"IPOPT: {stats['return_status']} after {stats['iter_count']} iterations"
        # Gauss-Newton covariance from the single-shooting Jacobian
        sim = F.mapaccum("sim", n - 1)
        ps, xs = ca.MX.sym("p", 4), ca.MX.sym("x0", 2)
        traj = sim(xs, ca.DM(delta[:-1]).T, ca.DM(h).T, ca.repmat(ps, 1, n - 1))
        res = ca.horzcat(xs[0], traj[0, :]).T
        jac = ca.Function("nomoto_gn", [ps, xs], [res, ca.jacobian(res, ca.vertcat(ps, xs))])
        res_v, Jm = jac(theta, x0)
        resid = np.asarray(res_v).ravel() - psi
        Jm = np.asarray(Jm)
        if not (np.all(np.isfinite(resid)) and np.all(np.isfinite(Jm))):
            raise FitFailed(f"the fitted model's heading is not finite over the log ({self.message_}); "
                            "check the log's units (time_s in s, angles in deg)")
        for _ in range(8):  # Gauss-Newton polish of the IPOPT point on the single-shooting residual
            step = np.linalg.lstsq(Jm, -resid, rcond=None)[0]
            cand_p, cand_x = theta + step[:4], x0 + step[4:]
            if (cand_p[2] < 0) or (not self.free_n1 and cand_p[3] <= 0):
                break
            rv, Jc = jac(cand_p, cand_x)
            rc = np.asarray(rv).ravel() - psi
            if not rc @ rc < resid @ resid:
                break
            gain = 1.0 - (rc @ rc) / (resid @ resid)
            theta, x0, resid, Jm = cand_p, cand_x, rc, np.asarray(Jc)
            if gain < 1e-12:
                break
        dof = max(n - 6, 1)
        s2 = float(resid @ resid) / dof
        cov_full = s2 * scaled_inverse_gram(Jm)
        return theta, x0, cov_full[:4, :4], math.sqrt(s2)

    # ------------------------------------------------------------------------------------------
    def _fitted(self) -> None:
        if not hasattr(self, "theta_"):
            raise ValueError("this NomotoFit is not fitted yet; call fit() first")

    def predict(self, X, rudder_rad=None, heading_rad=None, yaw_rate_rad_s=None, *,
                one_step: bool = False, horizon_s: float | None = None, x0=None) -> np.ndarray:
        """Predicted heading (rad) on a record.

        Free run (default) from ``x0 = (psi0, r0)``, by default fitted to the first 10 s of
        the measured heading (:func:`~shipgnc.models.identification.rate_model.estimate_initial_state`).
        ``one_step=True``: one sample ahead from the measured heading and rate at every sample,
        as in the paper's Fig. 5; ``horizon_s``: that many seconds ahead (the first samples,
        which have no prediction, are NaN). The rate is the logged yaw rate, or the heading's
        Savitzky-Golay derivative.
        """
        self._fitted()
        if heading_rad is None and not isinstance(X, TestLog):
            raise ValueError("predict needs a TestLog or (time_s, rudder_rad, heading_rad) arrays")
        t, delta, psi, r_meas = _record(X, rudder_rad, heading_rad, yaw_rate_rad_s)
        r_est = r_meas if r_meas is not None else smooth_heading(t, psi)[1]
        if one_step or horizon_s is not None:
            steps = 1
            if horizon_s is not None:
                if not (math.isfinite(horizon_s) and horizon_s > 0):
                    raise ValueError(f"horizon_s must be finite and > 0, got {horizon_s!r}")
                steps = max(int(round(horizon_s / float(np.median(np.diff(t))))), 1)
            out = np.full_like(psi, np.nan)
            if one_step and horizon_s is None:
                out[0] = psi[0]
            out[steps:] = k_step_ahead(self.theta_, t, delta, psi, r_est, steps)
            return out
        if x0 is None:
            x0 = estimate_initial_state(self.theta_, t, delta, psi, r_est[0])
        return simulate_rate_model(self.theta_, t, delta, x0[0], x0[1])[:, 0]

    def heading_rms(self, X, rudder_rad=None, heading_rad=None, yaw_rate_rad_s=None, *,
                    one_step: bool = False, horizon_s: float | None = None, x0=None) -> float:
        """RMS heading prediction error (rad): free run, one-step or ``horizon_s`` ahead."""
        t, delta, psi, r = _record(X, rudder_rad, heading_rad, yaw_rate_rad_s)
        pred = self.predict(t, delta, psi, r, one_step=one_step, horizon_s=horizon_s, x0=x0)
        return float(np.sqrt(np.nanmean((pred - psi) ** 2)))

    def score(self, X, rudder_rad=None, heading_rad=None, yaw_rate_rad_s=None) -> float:
        """Coefficient of determination R^2 of the free-run heading prediction."""
        t, delta, psi, r = _record(X, rudder_rad, heading_rad, yaw_rate_rad_s)
        pred = self.predict(t, delta, psi, r)
        return float(1.0 - np.sum((psi - pred) ** 2) / np.sum((psi - psi.mean()) ** 2))

    def to_params(self) -> NomotoParams:
        """The estimate as :class:`~shipgnc.models.nomoto.NomotoParams` (n3 clipped at 0)."""
        self._fitted()
        return NomotoParams(T_s=self.T_, K_per_s=self.K_, n3_s2_per_rad2=max(self.n3_, 0.0),
                            n1=self.n1_, b0_rad_s=self.b0_)

    def to_plant(self, **kwargs) -> NomotoPlant:
        """A :class:`~shipgnc.models.nomoto.NomotoPlant` with the estimate (other fields from ``kwargs``)."""
        return NomotoPlant(params=self.to_params(), **kwargs)

    def summary(self) -> dict:
        """JSON-ready estimate (SI radians): K, T, n3, n1, b0, standard errors, method, fit stats."""
        self._fitted()
        return {"method": self.method, "K": self.K_, "T": self.T_, "n3": self.n3_, "n1": self.n1_,
                "b0": self.b0_, "K_std": self.K_std_, "T_std": self.T_std_, "n3_std": self.n3_std_,
                "b0_std": self.b0_std_, "n3_per_deg2": self.n3_ * (math.pi / 180) ** 2,
                "free_n1": bool(self.free_n1), "success": self.success_, "message": self.message_,
                "n_samples": self.n_samples_, "train_heading_rms_deg": math.degrees(self.train_rms_rad_),
                "train_one_step_rms_deg": math.degrees(self.train_one_step_rms_rad_),
                "residual_std": self.residual_std_rad_, "fit_time_s": self.fit_time_s_}


class FitFailed(ArithmeticError):
    """The fit failed numerically (a non-finite trajectory or residual): not bad input as such,
    though wrong units in a log are the usual cause."""


_STEP_CACHE: dict = {}


def _rk4_step():
    """CasADi RK4 step F(x=(psi, r), delta, h, theta) of the rate form (cached per process)."""
    if "F" not in _STEP_CACHE:
        x, u, h, p = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("h"), ca.SX.sym("p", 4)

        def f(s, delta):
            # the rate form is eq. (7) with T = 1 and (K, b0, n3, n1) = theta = (a, b, c, d)
            return ca.vertcat(s[1], nomoto_rate(s[1], delta, 1.0, p[0], p[2], p[3], p[1]))
        _STEP_CACHE["F"] = ca.Function("F", [x, u, h, p], [rk4(f, x, u, h)])
    return _STEP_CACHE["F"]
