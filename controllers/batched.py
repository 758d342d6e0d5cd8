"""Vectorised twins of the SMC stacks (``vf-smc``, ``los-smc``, ``ilos-smc``, ``los-smc-vo``) for
:func:`shipgnc.core.batch_simulator.simulate_batch`.

:func:`batched_controller` takes the *scalar* controllers of N runs, as the registry builds them
(so every parameter is validated and defaulted exactly once, by the scalar classes), resets
them on their scenarios and reads their parameters, path segments, repelling-field
coefficients (eq. 18, :func:`~shipgnc.controllers.obstacle_field.gaussian_coefficients`) and
conflict domains (:class:`~shipgnc.controllers.velocity_obstacle.ConflictDomain`) into arrays of
shape (N,) or (N, n_obstacles). Each step then evaluates, with NumPy over the batch, the same
expressions in the same order as the scalar laws:

* path tracking and cross-track error, eq. (3) (:class:`shipgnc.core.path.PathTracker`), and the
  look-ahead switch of the vector-field guidance near the end of a segment (the scalar guidance's
  own method, called for the runs that are there: it is rare and branches on the field);
* vector-field guidance, eq. (11), or LOS / cross-track LOS / ILOS
  (:mod:`shipgnc.controllers.vector_field`, :mod:`shipgnc.controllers.los`);
* the risk-gated repelling field, eqs. (16)-(25), with the exact VO cone edges, side latching
  and the slow-down near obstacles (:mod:`shipgnc.controllers.batched_field`, after
  :mod:`shipgnc.controllers.obstacle_field` and :mod:`shipgnc.controllers.velocity_obstacle`);
* the integral SMC of eq. (10) with clamping anti-windup and the surge PI with its cached
  propeller feed-forward (:mod:`shipgnc.controllers.smc`).

The scalar functions branch on floats (``if y_e == 0``, ``min``, ``math.remainder``), so they are
restated here with ``np.where``/``np.minimum``; the ones that are plain arithmetic (eq. 18's
coefficients, the steady turning rate, the propeller feed-forward) are called as they are.
``math.remainder(a, 2 pi)`` becomes ``a - 2 pi rint(a / 2 pi)`` (equal for |a| < 3 pi up to one
rounding). tests/test_batched.py checks every state, info series and metric against
``simulate()`` to 1e-9 on varied scenarios with obstacles.

For ``vf-smc`` without obstacles the step runs as the C kernel of
:mod:`shipgnc.controllers.batched_kernel` (the same expressions, the same bits) once the kernel
is built and the batch's first step has matched this NumPy step.

Anything else returns None from :func:`batched_controller` and the caller falls back to one
``simulate()`` a run: another controller (NMPC, LTV-MPC, a plugin), a subclass of these classes,
an obstacle field of another type. The SMC's optional reference model is batched too.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from shipgnc.controllers import batched_kernel
from shipgnc.controllers.batched_field import HALF_PI, BatchedObstacleField, field_support, wrap
from shipgnc.controllers.los import LOSGuidance
from shipgnc.controllers.smc import HeadingSMC, SMCAutopilot, SpeedPI
from shipgnc.controllers.vector_field import VectorFieldGuidance
from shipgnc.core.interfaces import Cascade

SUPPORTED = ("vf-smc", "los-smc", "ilos-smc", "los-smc-vo")
_AUTOPILOT_KEYS = ("psi_err", "s", "int_psi_err", "delta_smc", "psi_ref", "r_ref", "psi_d", "U_d")


def batch_support(controller) -> str | None:
    """Why ``controller`` (a scalar controller, before reset) has no batched twin, or None."""
    if type(controller) is not Cascade or controller.name not in SUPPORTED:
        return f"controller {getattr(controller, 'name', type(controller).__name__)!r} has no batched twin"
    g, a = controller.guidance, controller.autopilot
    if type(g) not in (VectorFieldGuidance, LOSGuidance):
        return f"guidance {type(g).__name__}"
    if type(a) is not SMCAutopilot or type(a.heading) is not HeadingSMC or type(a.speed) is not SpeedPI:
        return "autopilot other than HeadingSMC + SpeedPI"
    return None


def batched_controller(controllers: Sequence, scenarios: Sequence, plant, seeds: Sequence,
                       tolerance: float = 1e-9) -> "BatchedSMCStack | None":
    """The batched twin of ``controllers`` (one scalar controller a run, not yet reset), or None.

    All must be of the same stack (same guidance class); parameters, scenarios and obstacles may
    differ from run to run. Before it is returned the twin is checked against the scalar
    controllers on every run's first step: the same info keys, and commands equal to
    ``tolerance`` (relative). Anything unsupported or different gives None, so a change to a
    scalar law that this module does not follow makes the caller fall back instead of differing.
    """
    if not controllers or any(batch_support(c) for c in controllers):
        return None
    if len({type(c.guidance) for c in controllers}) != 1:
        return None
    expected = []
    x0 = []
    for c, sc, seed in zip(controllers, scenarios, seeds):
        c.reset(sc, plant, seed)
        if field_support(c.guidance.field):
            return None
        x = plant.initial_state(*sc.initial_position_m, sc.initial_heading_rad, sc.initial_speed_mps,
                                sc.initial_yaw_rate_rad_s)
        x0.append(x)
        (d, n_c), info = c(0.0, plant.observe(x))
        expected.append((d, n_c, set(info)))
    stack = BatchedSMCStack(list(controllers))
    stack.reset(scenarios, plant, seeds)   # resets all again: the probe above stepped them
    with np.errstate(all="ignore"):
        d, n_c, _ = stack.step(0.0, plant.observe_array(np.array(x0)))
    for i, (di, ni, keys) in enumerate(expected):
        if keys != set(stack.info_keys(i)):
            return None
        for a, b in ((d[i], di), (n_c[i], ni)):
            if not abs(a - b) <= tolerance * max(1.0, abs(b)):
                return None
    return stack


def _same_bits(a, b) -> bool:
    """The same values bit for bit (signed zeros apart), NaN where the other is NaN (any NaN:
    its sign and payload carry nothing and differ between a vector and a scalar operation)."""
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    if a.shape != b.shape:
        return False
    nan = np.isnan(a)
    return bool(np.array_equal(nan, np.isnan(b)) and np.array_equal(a[~nan].view(np.int64), b[~nan].view(np.int64)))


def _same_step(want, got, states_want: dict, states_got: dict) -> bool:
    """Whether two steps' commands, info arrays and controller states are the same bits (NaN as NaN)."""
    (d0, n0, i0), (d1, n1, i1) = want, got
    if set(i0) != set(i1):
        return False
    pairs = [(d0, d1), (n0, n1)] + [(i0[k], i1[k]) for k in i0]
    pairs += [(states_want[k], states_got[k]) for k in ("z", "zs", "r_ref")]
    if (states_want.get("psi_ref") is None) != (states_got["psi_ref"] is None):
        return False
    if states_want.get("psi_ref") is not None:
        pairs.append((states_want["psi_ref"], states_got["psi_ref"]))
    return all(_same_bits(a, b) for a, b in pairs)


def _col(values, dtype=float) -> np.ndarray:
    return np.array(list(values), dtype=dtype)


class _Observed:
    """What the scalar guidance's look-ahead switch reads of an observation."""

    __slots__ = ("x", "y", "U")

    def __init__(self, x: float, y: float, U: float):
        self.x, self.y, self.U = x, y, U


class BatchedSMCStack:
    """N cascades guidance -> SMC autopilot stepped together (see the module docstring)."""

    def __init__(self, controllers: list):
        self.controllers = controllers
        self.is_los = type(controllers[0].guidance) is LOSGuidance

    # --- the protocol of shipgnc.core.batch_simulator --------------------------------------
    def name(self, i: int) -> str:
        """Name of run i's controller."""
        return self.controllers[i].name

    def describe(self, i: int) -> dict:
        """``describe()`` of run i's scalar controller."""
        return self.controllers[i].describe()

    def info_keys(self, i: int) -> list[str]:
        """The info keys run i's scalar controller reports (its field's as seen so far)."""
        base = (["y_e", "gamma_p", "segment", "lookahead_m", "y_int", "chi_v"] if self.is_los
                else ["y_e", "gamma_p", "segment", "theta", "chi_v"])
        return base + sorted(self.field.keys[i]) + list(_AUTOPILOT_KEYS)

    def reset(self, scenarios, plant, seeds) -> None:
        """Reset every scalar controller on its scenario and gather their data into arrays.

        A scalar controller reset since it was last called (``self.clean``) is not reset again:
        the reset of the SMC solves the design model's steady turning rate, the costliest part.
        """
        cs = self.controllers
        clean = getattr(self, "clean", set())
        for i, (c, sc, seed) in enumerate(zip(cs, scenarios, seeds)):
            if i not in clean:
                c.reset(sc, plant, seed)
        self.clean = set(range(len(cs)))
        n = len(cs)
        g = [c.guidance for c in cs]
        self._paths(g)
        self.speed = _col(x.speed for x in g)
        self.drift = _col((x.drift for x in g), bool)
        if self.is_los:
            self.lookahead = _col(x.lookahead_m for x in g)
            self.cross_mode = _col((x.mode == "cross-track" for x in g), bool)
            self.d_min, self.d_max = _col(x.d_min for x in g), _col(x.d_max for x in g)
            self.k_delta, self.sigma = _col(x.k_delta for x in g), _col(x.sigma for x in g)
            self.dt_g = _col(x.dt for x in g)
            self.y_int = np.zeros(n)
            self.segment = np.zeros(n, dtype=int)
        else:
            self.delta_m = _col(x.delta_m for x in g)
            self.k_theta, self.theta0 = _col(x.k_theta for x in g), _col(x.theta0 for x in g)
        self.field = BatchedObstacleField(g)
        # the look-ahead switch (PathLookahead._lookahead_switch) where it can act: a reach
        # field (run as it is, ship by ship) on a path with a turn
        look = [i for i in self.field.scalar_rows
                if g[i].path_lookahead and self.last_seg[i] > 0 and g[i].field.settings.variant == "reach"]
        self.look_rows = np.array(look, dtype=int)
        self.look_horizon = np.array([g[i].field.horizon_m for i in look])
        # U_d near an obstacle, computed as the scalar guidance does (path speed * ratio)
        self.speed_slow = np.array([sp * r for sp, r in zip(self.speed, self.field.slow_ratio)])
        hs = [c.autopilot.heading for c in cs]
        self.lam, self.K_d = _col(x.lam for x in hs), _col(x.K_d for x in hs)
        self.eta, self.phi = _col(x.eta for x in hs), _col(x.phi for x in hs)
        self.T, self.K = _col(x.model.T_s for x in hs), _col(x.model.K_per_s for x in hs)
        self.n3, self.n1 = _col(x.model.n3_s2_per_rad2 for x in hs), _col(x.model.n1 for x in hs)
        self.anti_windup = _col((x.anti_windup for x in hs), bool)
        self.dt, self.rudder_max = _col(x.dt for x in hs), _col(x.rudder_max for x in hs)
        self.z = np.zeros(n)
        # the optional reference model (HeadingSMC._reference), run i where use_ref[i]
        self.use_ref = _col((x.use_reference for x in hs), bool)
        self.any_ref = bool(self.use_ref.any())
        self.omega_ref = _col(x.omega_ref for x in hs)
        self.r_ref_max = _col(x.r_ref_max for x in hs)
        self.psi_ref = None   # set from the first measurement, as the scalar law does
        self.r_ref = np.zeros(n)
        sp = [c.autopilot.speed for c in cs]
        self.kp, self.ki = _col(x.kp for x in sp), _col(x.ki for x in sp)
        self.n_lo, self.n_hi = _col(x.lo for x in sp), _col(x.hi for x in sp)
        self.dt_s = _col(x.dt for x in sp)
        self.zs = np.zeros(n)
        self.ff_fast = _col(x.ff(v) for x, v in zip(sp, self.speed))
        self.ff_slow = _col(x.ff(v) for x, v in zip(sp, self.speed_slow))
        # vf-smc without obstacles: the C kernel (controllers/batched_kernel.py), checked against
        # this NumPy step on the first step of the batch
        self._kernel_ok = not self.is_los and not self.field.has_field.any() and not self.look_rows.size
        lib = batched_kernel.kernel() if self._kernel_ok else None
        self._kernel = batched_kernel.VectorFieldKernel(lib, self) if lib is not None else None
        self._kernel_pending = True

    def _paths(self, g) -> None:
        segs = [x.tracker.path._segments for x in g]
        n, s_max = len(segs), max(len(s) for s in segs)
        table = np.zeros((6, n, s_max))
        for i, s in enumerate(segs):
            table[:, i, :len(s)] = np.array(s, dtype=float).T
        self.seg_x0, self.seg_y0, self.seg_gamma, self.seg_len, self.seg_c, self.seg_s = table
        self.last_seg = _col((len(s) - 1 for s in segs), int)
        self.switch = _col(x.tracker.switch_radius_m for x in g)
        self.k = np.zeros(n, dtype=int)
        self.rows = np.arange(n)
        self._segment_rows(self.k)

    def _segment_rows(self, k) -> None:
        """Every ship's current segment (x_k, y_k, cos, sin, length - switch, gamma_p), gathered
        once per change of segment rather than every step."""
        rows = self.rows
        self.cur = (self.seg_x0[rows, k], self.seg_y0[rows, k], self.seg_c[rows, k], self.seg_s[rows, k],
                    self.seg_len[rows, k] - self.switch, self.seg_gamma[rows, k])

    # --- one control step --------------------------------------------------------------------
    def _track(self, x, y):
        """PathTracker.update for every ship: (y_e, gamma_p, k), eq. (3)."""
        k = self.k
        x0, y0, c, s, end, gamma = self.cur
        while True:
            can = k < self.last_seg
            if not can.any():
                break
            dx, dy = x - x0, y - y0
            along = dx * c + dy * s
            adv = can & ~(along < end)
            if not adv.any():
                break
            k = k + adv
            self._segment_rows(k)
            x0, y0, c, s, end, gamma = self.cur
        self.k = k
        dx, dy = x - x0, y - y0
        return -dx * s + dy * c, gamma, k

    def _lookahead(self, t, obs, ye, gamma, k, y_int=None):
        """The look-ahead switch of the scalar guidance (its own method, on run i's floats) for
        the runs that are within the reach horizon of the end of a segment that is not their last;
        ``y_int``: the LOS integral states (None: the vector field's law has none)."""
        rows = self.look_rows
        kr = k[rows]
        x, y = obs["x"][rows], obs["y"][rows]
        along = (x - self.seg_x0[rows, kr]) * self.seg_c[rows, kr] + (y - self.seg_y0[rows, kr]) * self.seg_s[rows, kr]
        near_end = (kr < self.last_seg[rows]) & (self.seg_len[rows, kr] - along < self.look_horizon)
        if not near_end.any():
            return ye, gamma, k
        switched = False
        for i in rows[near_end]:
            o = _Observed(float(obs["x"][i]), float(obs["y"][i]), float(obs["U"][i]))
            ki = int(k[i])
            ye_i, gamma_i, k_i = self.controllers[i].guidance._lookahead_switch(
                t, o, float(ye[i]), float(gamma[i]), ki, 0.0 if y_int is None else float(y_int[i]))
            if k_i != ki:
                if not switched:
                    ye, gamma, k, switched = ye.copy(), gamma.copy(), k.copy(), True
                ye[i], gamma[i], k[i] = ye_i, gamma_i, k_i
        if switched:
            self.k = k
            self._segment_rows(k)
        return ye, gamma, k

    def _guidance(self, t, obs):
        x, y = obs["x"], obs["y"]
        ye, gamma, k = self._track(x, y)
        if self.is_los:
            if self.look_rows.size:   # as LOSGuidance.__call__: on leg k, whose integral is 0 if it is new
                ye, gamma, k = self._lookahead(t, obs, ye, gamma, k, np.where(k != self.segment, 0.0, self.y_int))
            new_leg = k != self.segment
            self.segment = k
            self.y_int = np.where(new_leg, 0.0, self.y_int)
            delta = np.where(self.cross_mode,
                             (self.d_max - self.d_min) * np.exp(-self.k_delta * ye * ye) + self.d_min,
                             self.lookahead)
            y_eff = ye + self.sigma * self.y_int
            chi_v = wrap(gamma - np.arctan(y_eff / delta) - 0.0)
            self.y_int = np.where(self.sigma > 0.0,
                                  self.y_int + self.dt_g * delta * ye / (y_eff * y_eff + delta * delta), self.y_int)
            info = {"y_e": ye, "gamma_p": gamma, "segment": k.astype(float), "lookahead_m": delta,
                    "y_int": self.y_int, "chi_v": chi_v}
        else:
            if self.look_rows.size:
                ye, gamma, k = self._lookahead(t, obs, ye, gamma, k)
            theta = self.k_theta * np.abs(ye) + self.theta0
            a = np.abs(ye)
            exponent = theta * np.log(np.where(a > 0.0, a, 1.0) / self.delta_m)
            angle = np.where(ye == 0.0, 0.0, np.where(exponent > 700.0, HALF_PI,
                                                      np.arctan(np.exp(np.minimum(exponent, 700.0)))))
            chi_v = gamma - np.copysign(angle, ye)   # eq. (11) before drift compensation
            info = {"y_e": ye, "gamma_p": gamma, "segment": k.astype(float), "theta": theta, "chi_v": chi_v}
        near = np.zeros(x.shape, dtype=bool)
        chi_d = chi_v
        has_field = self.field.has_field
        if has_field.any():
            psi_r, near = self.field(x, y, chi_v, obs["U"], obs["psi"] + obs["beta"], info, t)
            chi_d = np.where(has_field, chi_v + psi_r, chi_v)   # eq. (24)
            near &= has_field
        beta = np.where(self.drift, obs["beta"], 0.0)
        return wrap(chi_d - beta), near, info

    def step(self, t, obs):
        """One control step for every ship: (delta_c rad, n_c rev/s, info arrays).

        With the C kernel (vf-smc without obstacles) the arrays are the kernel's, valid until the
        next step; its first step is taken both ways and compared bit for bit (else NumPy stays).
        """
        kern = self._kernel
        if kern is None:
            if self._kernel_ok:
                batched_kernel.count_steps(len(self.controllers))
            return self._numpy_step(t, obs)
        if not self._kernel_pending:
            got = kern.step(t, obs)
            if got is not None:
                return got
            self._kernel = None     # an observation the kernel does not read: NumPy from here on
            self._adopt(kern.states())
            return self._numpy_step(t, obs)
        before = self._states()
        want = self._numpy_step(t, obs)
        after = self._states()
        self._adopt(before)
        kern.adopt()
        got = kern.step(t, obs)
        self._adopt(after)
        self._kernel_pending = False
        if got is None or not _same_step(want, got, after, kern.states()):
            self._kernel = None
        return want

    def _states(self) -> dict:
        """The attributes a NumPy step replaces (it never writes into them)."""
        return {key: getattr(self, key) for key in ("z", "zs", "r_ref", "psi_ref", "k", "cur")
                if hasattr(self, key)}

    def _adopt(self, states: dict) -> None:
        # copies of the states; the segment indices keep their identity (the kernel notices a
        # change of segment by it)
        for key, value in states.items():
            setattr(self, key, value.copy() if isinstance(value, np.ndarray) and key not in ("k",) else value)

    def _numpy_step(self, t, obs):
        if self.field.scalar_rows and self.clean:
            self.clean -= set(self.field.scalar_rows)   # their fields are stepped as they are
        psi_d, near, info = self._guidance(t, obs)
        U_d = np.where(near, self.speed_slow, self.speed)
        psi, r = obs["psi"], obs["r"]
        lam = self.lam
        psi_c = psi_d   # the guidance's heading; psi_d becomes the reference's where it is used
        if self.any_ref:
            r_d, r_d_dot = self._reference(psi, r, psi_d)
            psi_d = np.where(self.use_ref, self.psi_ref, psi_d)
        else:
            r_d = r_d_dot = np.zeros_like(psi_d)
        err = wrap(psi - psi_d)
        sigma = r_d - 2.0 * lam * err - lam * lam * self.z
        sigma_dot = r_d_dot - 2.0 * lam * (r - r_d) - lam * lam * err
        s = r - sigma
        delta = (self.T * sigma_dot + (self.n3 * r * r + self.n1) * sigma
                 - self.K_d * s - self.eta * np.clip(s / self.phi, -1.0, 1.0)) / self.K   # eq. (10)
        saturated = np.abs(delta) >= self.rudder_max
        freeze = self.anti_windup & saturated & ((delta > 0) == (err < 0))
        self.z = np.where(freeze, self.z, self.z + err * self.dt)
        e_u = U_d - obs["u"]
        n_c = np.where(near, self.ff_slow, self.ff_fast) + self.kp * e_u + self.ki * self.zs
        lo, hi = self.n_lo, self.n_hi
        grow = ((lo < n_c) & (n_c < hi)) | ((n_c >= hi) & (e_u < 0)) | ((n_c <= lo) & (e_u > 0))
        self.zs = np.where(grow, self.zs + e_u * self.dt_s, self.zs)
        info.update({"psi_err": err, "s": s, "int_psi_err": self.z, "delta_smc": delta, "psi_ref": psi_d,
                     "r_ref": r_d, "psi_d": psi_c, "U_d": U_d})
        return delta, n_c, info

    def _reference(self, psi, r, psi_d):
        """HeadingSMC._reference for every ship (zeros where it is not used): (r_d, r_d_dot).

        Rate-limited, critically damped second-order model; ``self.psi_ref`` holds its heading.
        """
        if self.psi_ref is None:
            self.psi_ref, self.r_ref = np.array(psi, dtype=float), np.array(r, dtype=float)
        w, dt = self.omega_ref, self.dt
        acc = w * w * wrap(psi_d - self.psi_ref) - 2.0 * w * self.r_ref
        r_new = np.minimum(np.maximum(self.r_ref + acc * dt, -self.r_ref_max), self.r_ref_max)
        acc = (r_new - self.r_ref) / dt
        self.r_ref = r_new
        self.psi_ref = wrap(self.psi_ref + r_new * dt)
        use = self.use_ref
        return np.where(use, r_new, 0.0), np.where(use, acc, 0.0)
