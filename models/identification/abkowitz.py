"""Identification of the modified-Abkowitz coefficients of eqs. (26)-(27) from several manoeuvres.

Equation error on velocity increments. For every log interval [t_k, t_k+1] the measured change
of (u, v, r) is compared with the trapezoid integral of the model accelerations of eq. (26)
evaluated at the measured (u, v, r, n) with the logged (held) rudder,

    x_{k+1} - x_k  ~  h/2 [a(x_k, delta_k; theta) + a(x_{k+1}, delta_k; theta)],   x = (u, v, r),

summed over windows of ``window`` intervals (no numerical differentiation of noisy data). The
free coefficients ``theta`` enter through :func:`shipgnc.models.abkowitz.abkowitz_accelerations` with
CasADi symbols, so any subset may be freed; with the mass terms fixed the problem is linear in
theta and Gauss-Newton converges in one step. Each channel (u, v, r) is weighted by the inverse
of its residual variance (re-estimated once), and the Fisher information is

    F = J' W J,   cov(theta) = F^-1,

with J the Jacobian of the residuals with respect to theta (relative units: theta_i =
theta_ref,i (1 + z_i)). Standard errors are sqrt(diag(F^-1)); 95 % intervals +-1.96 of them.

Identifiability. :meth:`AbkowitzFit.identifiability` evaluates F on each test alone (relative
units, at a given measurement noise, by default the residual noise of the fit) and reports its
rank, condition number and the coefficients whose relative standard error exceeds 50 % ("not identifiable from
this test"). Measured on the tanker-model at 0.5 m/s with 1 mm/s noise on u, v and
0.01 deg/s on r (docs/IDENTIFICATION.md has the table): every test alone gives a full-rank
Fisher matrix, but a 20/20 zigzag leaves X_vv, X_rr, X_vr+m, X_vvrr, Y_r, Y_0 and Y_eee above
50 %, a 10/10 zigzag adds X_ee, Y_v, Y_delta and Y_rrv (too little drift and rudder), and a
turning circle alone cannot separate the linear sway derivatives (Y_v, Y_r, Y_delta above
50 %, condition number ~3e6 against ~8e3 for a zigzag). The yaw-moment coefficients (N_v, N_r,
N_delta, N_0, N_rrv) are determined by every zigzag to a few per cent. Y_0 (1.9e-6) and X_vv
are not identifiable from any of the five tests nor from all together. The thrust /
resistance terms (eta1, eta2, eta3, C_R) are not freed by default: freed with the others they
make F rank-deficient (20 of 21, condition 2e16), since u' = u/U = cos(beta) stays near 1 and
eta1 u'^2 cannot be told from C_R; the added-mass terms (m - X_udot, m - Y_vdot,
I_z - N_rdot) scale whole equations and are held at their reference values, as is usual when
they come from empirical formulas.
"""
from __future__ import annotations

import math
import time

import numpy as np

from shipgnc.models.testlog import TestLog

#: coefficients estimated by default (all force/moment derivatives except the thrust terms)
DEFAULT_FREE = ("Xvv", "Xrr", "Xee", "Xvr_plus_m", "Xvvrr",
                "Yv", "Yr", "Ydelta", "Y0", "Yrrv", "Yeee",
                "Nv", "Nr", "Ndelta", "N0", "Nrrv", "Neee")
_NEEDED = ("u_mps", "v_mps", "yaw_rate_rad_s", "propeller_rps")
_CSV = {"u_mps": "u_mps", "v_mps": "v_mps", "yaw_rate_rad_s": "yaw_rate_deg_s",
        "propeller_rps": "propeller_rps"}
UNIDENTIFIABLE_REL_STD = 0.5


class AbkowitzFit:
    """Estimator of the coefficients of eqs. (26)-(27) (scikit-learn style).

    Parameters
    ----------
    plant : AbkowitzPlant or None
        Hull particulars, self-propulsion point and the reference coefficients that fixed
        coefficients keep and the fit starts from (default: ``AbkowitzPlant()``).
    free : tuple of str
        Names of the coefficients to estimate (fields of ``EssoOsakaCoefficients``).
    window : int
        Log intervals summed into one residual (>= 1).
    max_iter : int
        Gauss-Newton iterations (the default free set is linear: one suffices).

    Attributes (after :meth:`fit`)
    ------------------------------
    coefficients_ : EssoOsakaCoefficients
        Reference set with the estimates substituted.
    estimates_, std_ : dict
        Estimated value and standard error of each free coefficient.
    covariance_ : ndarray
        Covariance of the free coefficients (their order is ``free``).
    fisher_ : ndarray
        Fisher information in relative units (z_i = theta_i / theta_ref,i - 1).
    channel_std_ : dict
        Residual standard deviation of the u, v, r increments (m/s, m/s, rad/s).
    rank_, condition_ : int, float
        Numerical rank and condition number of ``fisher_`` (unit-diagonal scaling).
    fit_time_s_ : float
    """

    def __init__(self, plant=None, free: tuple[str, ...] = DEFAULT_FREE, window: int = 5, max_iter: int = 5):
        self.plant = plant
        self.free = free
        self.window = window
        self.max_iter = max_iter

    def _setup(self):
        from shipgnc.models.abkowitz import AbkowitzPlant
        from shipgnc.models.esso_osaka import EssoOsakaCoefficients
        plant = self.plant if self.plant is not None else AbkowitzPlant()
        names = EssoOsakaCoefficients.names()
        free = tuple(self.free)
        if not free:
            raise ValueError("free: at least one coefficient must be estimated")
        bad = [f for f in free if f not in names]
        if bad:
            raise ValueError(f"free: unknown coefficient(s) {bad}; allowed: {', '.join(names)}")
        if len(set(free)) != len(free):
            raise ValueError("free: duplicate coefficient names")
        if not (isinstance(self.window, int) and self.window >= 1):
            raise ValueError(f"window must be an integer >= 1, got {self.window!r}")
        return plant, free

    def _residual_function(self, plant, free):
        """CasADi Function (z, per-interval data) -> increments predicted (3, n_intervals)."""
        import casadi as ca
        from shipgnc.models.abkowitz import abkowitz_accelerations, self_propulsion_n_prime
        ref = plant.coefficients
        z = ca.SX.sym("z", len(free))
        values = {}
        for i, name in enumerate(free):
            r0 = getattr(ref, name)
            values[name] = (r0 if r0 != 0 else 1e-6) * (1 + z[i])
        coef = ref.with_values(**values)
        x = ca.SX.sym("x", 4)  # u, v, r, n at one end
        d = ca.SX.sym("d")     # held rudder (plant convention)
        acc = abkowitz_accelerations(ca, coef, plant.hull, x[0], x[1], x[2], -d, x[3],
                                     self_propulsion_n_prime(ref))
        fa = ca.Function("acc", [z, x, d], [ca.vertcat(*acc)])
        xb, h = ca.SX.sym("xb", 4), ca.SX.sym("h")
        inc = 0.5 * h * (fa(z, x, d) + fa(z, xb, d))  # trapezoid with the held rudder
        return ca.Function("abk_inc", [z, x, xb, d, h], [inc, ca.jacobian(inc, z)])

    @staticmethod
    def check_under_way(log: TestLog, where: str) -> None:
        """ValueError naming ``where`` and ``u_mps`` unless every sample of ``log`` has a positive
        surge speed: the prime system divides by the speed U, and a log at rest (u = 0) leaves the
        least-squares problem without data (NaN)."""
        if log.u_mps is None:
            return
        slow = ~(np.asarray(log.u_mps, dtype=float) > 0.0)
        if slow.any():
            raise ValueError(f"{where}: u_mps: {int(slow.sum())} of {log.n} samples are <= 0 m/s (smallest "
                             f"{float(np.min(log.u_mps)):g}); the Abkowitz fit needs u_mps > 0 throughout "
                             "(the prime system divides by the speed U)")

    def _data(self, logs):
        blocks = []
        for j, log in enumerate(logs):
            if not isinstance(log, TestLog):
                raise ValueError(f"logs[{j}]: expected a TestLog, got {type(log).__name__}")
            missing = [_CSV[k] for k in _NEEDED if getattr(log, k) is None]
            if missing:
                raise ValueError(f"logs[{j}] ({log.name}): column(s) {missing} needed for Abkowitz identification")
            self.check_under_way(log, f"logs[{j}] ({log.name})")
            X = np.column_stack([log.u_mps, log.v_mps, log.yaw_rate_rad_s, log.propeller_rps])
            blocks.append((np.diff(log.time_s), X, log.rudder_rad))
        return blocks

    def _increments(self, fun, z, blocks):
        """Per block: (residual (3, m), Jacobian (3, m, nz)) of measured - predicted increments."""
        out = []
        for h, X, delta in blocks:
            n = X.shape[0]
            pred, jac = fun.map(n - 1)(z, X[:-1].T, X[1:].T, delta[:-1].reshape(1, -1), h.reshape(1, -1))
            pred = np.asarray(pred)
            jac = np.asarray(jac).reshape(3, n - 1, z.size)  # map stacks the (3, nz) blocks side by side
            meas = np.diff(X[:, :3], axis=0).T
            w = self.window
            m = (n - 1) // w
            res = (meas[:, :m * w] - pred[:, :m * w]).reshape(3, m, w).sum(axis=2)
            J = -jac[:, :m * w, :].reshape(3, m, w, z.size).sum(axis=2)
            out.append((res, J))
        return out

    def fit(self, logs) -> "AbkowitzFit":
        """Estimate from a list of :class:`~shipgnc.models.testlog.TestLog` (each needs u, v, r, n)."""
        t0 = time.perf_counter()
        plant, free = self._setup()
        if isinstance(logs, TestLog):
            logs = [logs]
        blocks = self._data(list(logs))
        fa = self._residual_function(plant, free)
        z = np.zeros(len(free))
        sigma = np.maximum(np.sqrt(np.mean(np.concatenate(
            [np.diff(b[1][:, :3], axis=0) for b in blocks]) ** 2, axis=0)), 1e-15)
        for it in range(max(int(self.max_iter), 1)):
            parts = self._increments(fa, z, blocks)
            res = np.concatenate([p[0] for p in parts], axis=1)          # (3, M)
            J = np.concatenate([p[1] for p in parts], axis=1)            # (3, M, nz)
            if it > 0:  # weight each channel by its residual variance
                sigma = np.maximum(np.sqrt(np.mean(res ** 2, axis=1)), 1e-15)
            r_w = (res / sigma[:, None]).ravel()
            J_w = (J / sigma[:, None, None]).reshape(-1, z.size)
            norm = np.maximum(np.linalg.norm(J_w, axis=0), 1e-300)
            step = np.linalg.lstsq(J_w / norm, -r_w, rcond=1e-13)[0] / norm
            z = z + step
            if it >= 1 and np.max(np.abs(step)) < 1e-9:
                break
        parts = self._increments(fa, z, blocks)
        res = np.concatenate([p[0] for p in parts], axis=1)
        J = np.concatenate([p[1] for p in parts], axis=1)
        dof = max(res.shape[1] - len(free) / 3.0, 1.0)
        sigma = np.sqrt(np.sum(res ** 2, axis=1) / dof)
        sigma = np.maximum(sigma, 1e-15)
        J_w = (J / sigma[:, None, None]).reshape(-1, z.size)
        F = J_w.T @ J_w
        cov_z = _scaled_pinv(F)
        refv = np.array([getattr(plant.coefficients, f) if getattr(plant.coefficients, f) != 0 else 1e-6
                         for f in free])
        theta = refv * (1 + z)
        self.covariance_ = cov_z * np.outer(refv, refv)
        std = np.sqrt(np.clip(np.diag(self.covariance_), 0, None))
        self.estimates_ = {f: float(v) for f, v in zip(free, theta)}
        self.std_ = {f: float(s) for f, s in zip(free, std)}
        self.coefficients_ = plant.coefficients.with_values(**self.estimates_)
        self.fisher_ = F
        self.channel_std_ = {"u_mps": float(sigma[0]), "v_mps": float(sigma[1]), "r_rad_s": float(sigma[2])}
        self.rank_, self.condition_ = _rank_condition(F)
        self.free_ = free
        self._plant, self._fa, self._sigma = plant, fa, sigma
        self.fit_time_s_ = time.perf_counter() - t0
        return self

    def interval(self, name: str, level: float = 0.95) -> tuple[float, float]:
        """Normal-theory confidence interval of one coefficient (default 95 %)."""
        from scipy.stats import norm
        if name not in self.estimates_:
            raise ValueError(f"{name!r} was not estimated; estimated: {', '.join(self.estimates_)}")
        q = float(norm.ppf(0.5 + level / 2))
        return self.estimates_[name] - q * self.std_[name], self.estimates_[name] + q * self.std_[name]

    def identifiability(self, logs, labels=None, noise=None) -> list[dict]:
        """Per test: Fisher rank, condition number, relative standard errors, unidentifiable set.

        Parameters
        ----------
        logs : list of TestLog
            The tests, each assessed alone.
        labels : list of str or None
            Names for the report (default: the log names).
        noise : dict or None
            Measurement noise to assume, ``{"u_mps", "v_mps", "r_rad_s"}`` standard deviations
            (white, per sample; a window increment then has sqrt(2) times it). Default: the
            residual noise of the combined fit (which is only discretisation error on
            noise-free data).

        The Fisher matrix of each test is evaluated at the fitted coefficients in relative
        units; a coefficient whose relative standard error exceeds 50 % is listed as not
        identifiable from that test.
        """
        if not hasattr(self, "estimates_"):
            raise ValueError("this AbkowitzFit is not fitted yet; call fit() first")
        if isinstance(logs, TestLog):
            logs = [logs]
        logs = list(logs)
        labels = labels or [getattr(lg, "name", f"test{i}") for i, lg in enumerate(logs)]
        refv = np.array([getattr(self._plant.coefficients, f) or 1e-6 for f in self.free_])
        z = np.array([self.estimates_[f] for f in self.free_]) / refv - 1
        sigma = self._sigma if noise is None else math.sqrt(2.0) * np.array(
            [float(noise[k]) for k in ("u_mps", "v_mps", "r_rad_s")])
        report = []
        for label, log in zip(labels, logs):
            (res, J), = self._increments(self._fa, z, self._data([log]))
            J_w = (J / sigma[:, None, None]).reshape(-1, z.size)
            F = J_w.T @ J_w
            rank, cond = _rank_condition(F)
            rel = np.sqrt(np.clip(np.diag(_scaled_pinv(F)), 0, None)) * np.abs(refv) / np.maximum(
                np.abs(refv * (1 + z)), 1e-300)
            report.append({"test": label, "rank": rank, "n_free": int(z.size), "condition": cond,
                           "relative_std": {f: float(v) for f, v in zip(self.free_, rel)},
                           "not_identifiable": [f for f, v in zip(self.free_, rel) if not v <= UNIDENTIFIABLE_REL_STD]})
        return report

    def summary(self) -> dict:
        """JSON-ready estimates, standard errors, 95 % intervals and fit statistics."""
        return {"estimates": self.estimates_, "std": self.std_,
                "ci95": {f: list(self.interval(f)) for f in self.estimates_},
                "channel_std": self.channel_std_, "rank": self.rank_, "condition": self.condition_,
                "fit_time_s": self.fit_time_s_}


def _scaled_pinv(F: np.ndarray) -> np.ndarray:
    d = np.sqrt(np.clip(np.diag(F), 1e-300, None))
    return np.linalg.pinv(F / np.outer(d, d), rcond=1e-12) / np.outer(d, d)


def _rank_condition(F: np.ndarray) -> tuple[int, float]:
    d = np.sqrt(np.clip(np.diag(F), 1e-300, None))
    sv = np.linalg.svd(F / np.outer(d, d), compute_uv=False)
    rank = int(np.sum(sv > sv[0] * 1e-10))
    return rank, float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
