"""Simulation speed: ``vf-smc`` on each plant, 120 s ``offset-start``, against two references.

* **Previous loop** (:func:`previous_simulate`): ``simulate()``'s loop as it was before issue 11,
  kept here verbatim as the reference -- the RK4 step in CasADi's virtual machine through one
  ``FunctionBuffer`` rebound to the next state row every step, and the info dict written key by
  key into per-key arrays; the same result assembly (``finish_run``) follows.
* **Issue-time single run** (:func:`issue_time_controller` and :func:`issue_time_observe` in
  :func:`previous_simulate`): the single run as issue 11 measured it, which is the reference of
  its 2x target -- the previous loop, the plant's observation and the vf-smc controller's
  per-step code as they were then, each verbatim from commit 2401595 (the last before the
  single-run work): the speed stage (:class:`IssueTimeSpeedPI`: the self-propulsion point
  solved again every step, NumPy-scalar shaft bounds), the heading SMC
  (:class:`IssueTimeHeadingSMC`), the path tracker (:class:`IssueTimePathTracker`: two
  cross-track evaluations a step) and the observation (``Observation(...)`` built by keyword
  handling). The issue's own breakdown (12 us a step, 3.3 of them the controller) includes that
  code, so a reference with today's controller would understate the speed-up; the row "previous
  loop, today's controller" shows the loop's share alone. Vector-field guidance and the cascade
  are today's (their later changes are a bug fix and a constant, not speed).
* **solve_ivp loop** (:func:`reference_loop`): the loop written the obvious way, the controller
  then ``scipy.integrate.solve_ivp`` (RK45) over each control interval.

``simulate()`` runs ``vf-smc`` without obstacles as one compiled closed-loop step
(:mod:`shipgnc.core.fused_loop`) on the 3-DOF hulls; the column "simulate(), Python controller"
is the same call with ``fuse=False`` (the Python controller each step, the compiled RK4), which
is what ``simulate()`` does for every other stack. Both give the same states bit for bit.

Every variant runs the same controller, scenario and plant in the same process, interleaved,
and is timed in CPU time of this process (``time.process_time``), so other jobs on a shared
machine change the ratios little; the table gives medians.
"""
from __future__ import annotations

import math
import os
import statistics
import time as _time

import numpy as np
from scipy.integrate import solve_ivp

from shipgnc.controllers.smc import HeadingSMC, SpeedPI
from shipgnc.controllers.vector_field import VectorFieldGuidance
from shipgnc.core.path import PathTracker
from shipgnc.models.base import Observation
from shipgnc.models.equations import kinematics
from shipgnc.core.registry import make_controller, make_plant
from shipgnc.core.scenario import load_scenario
from shipgnc.core.simulator import finish_run, simulate


def previous_simulate(scenario, controller, plant, seed=0, observe=None):
    """``simulate()``'s loop before issue 11 (VM step rebound each step, per-key info), same result;
    ``observe`` replaces ``plant.observe`` (:func:`issue_time_observe`)."""
    sim = scenario.simulation
    h = sim.control_period_s
    duration = scenario.duration_s
    n_steps = int(math.floor(duration / h + 1e-9))
    nx, nu = plant.nx, plant.nu
    states = np.zeros((n_steps + 1, nx))
    commands = np.zeros((n_steps + 1, nu))
    x0, y0 = scenario.initial_position_m
    states[0] = plant.initial_state(x0, y0, scenario.initial_heading_rad, scenario.initial_speed_mps,
                                    scenario.initial_yaw_rate_rad_s)
    lo, hi = plant.input_bounds()
    lo0, hi0, lo1, hi1 = float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])
    step = plant.step_function(h, sim.substeps)
    buf, trigger = step.buffer()
    ubuf = np.zeros(nu)
    buf.set_arg(1, memoryview(ubuf))
    wall0 = _time.perf_counter()
    controller.reset(scenario, plant, seed)
    observe = plant.observe if observe is None else observe
    path = scenario.path
    info_arrays: dict[str, np.ndarray] = {}
    status, message, success = "timeout", f"reached the scenario duration ({duration:g} s)", True
    last = n_steps
    for k in range(n_steps):
        t = k * h
        xk = states[k]
        obs = observe(xk)
        command, info = controller(t, obs)
        d, nc = command
        ubuf[0] = lo0 if d < lo0 else hi0 if d > hi0 else d
        ubuf[1] = lo1 if nc < lo1 else hi1 if nc > hi1 else nc
        commands[k] = ubuf
        for key, value in info.items():
            arr = info_arrays.get(key)
            if arr is None:
                arr = info_arrays[key] = np.full(n_steps + 1, np.nan)
            arr[k] = value
        buf.set_arg(0, memoryview(xk))
        buf.set_res(0, memoryview(states[k + 1]))
        trigger()
        if getattr(controller, "terminated", False):
            status, message, last = "completed", "ended", k + 1
            break
        if sim.stop_on_arrival:
            dist, past = path.end_distance(obs.x, obs.y)
            if dist <= sim.arrival_radius_m or past >= 0.0:
                status, message, last = "arrived", f"arrived at the final waypoint at t={t:.2f} s", k + 1
                break
    wall = _time.perf_counter() - wall0
    return finish_run(scenario, plant, states, commands, info_arrays, last, status, message, success, wall,
                      seed=seed, controller_name=controller.name, controller_params=controller.describe())


class IssueTimeSpeedPI(SpeedPI):
    """:class:`~shipgnc.controllers.smc.SpeedPI` as it was when issue 11 was filed (verbatim)."""

    def reset(self, plant, dt_s: float) -> None:
        self.ff = plant.propeller_for_speed
        self.lo, self.hi = plant.input_bounds()[0][1], plant.input_bounds()[1][1]
        self.dt = dt_s
        self.z = 0.0

    def __call__(self, u: float, U_d: float) -> float:
        err = U_d - u
        n = self.ff(U_d) + self.kp * err + self.ki * self.z
        if (self.lo < n < self.hi) or (n >= self.hi and err < 0) or (n <= self.lo and err > 0):
            self.z += err * self.dt
        return n


def _sat(x: float) -> float:
    """Saturation to [-1, 1], the boundary-layer replacement of sgn (issue-time helper, verbatim)."""
    return -1.0 if x < -1.0 else 1.0 if x > 1.0 else x


class IssueTimeHeadingSMC(HeadingSMC):
    """:class:`~shipgnc.controllers.smc.HeadingSMC`'s per-step code at issue time (verbatim, 2401595)."""

    def _reference(self, psi: float, r: float, psi_d: float) -> tuple[float, float, float]:
        if self.psi_ref is None:
            self.psi_ref, self.r_ref = psi, r
        w, dt = self.omega_ref, self.dt
        acc = w * w * math.remainder(psi_d - self.psi_ref, 2 * math.pi) - 2.0 * w * self.r_ref
        r_new = min(max(self.r_ref + acc * dt, -self.r_ref_max), self.r_ref_max)
        acc = (r_new - self.r_ref) / dt
        self.r_ref = r_new
        self.psi_ref = math.remainder(self.psi_ref + r_new * dt, 2 * math.pi)
        return self.psi_ref, r_new, acc

    def __call__(self, psi: float, r: float, psi_d: float) -> tuple[float, dict]:
        m, lam = self.model, self.lam
        if self.use_reference:
            psi_d, r_d, r_d_dot = self._reference(psi, r, psi_d)
        else:
            r_d = r_d_dot = 0.0
        err = math.remainder(psi - psi_d, 2 * math.pi)
        sigma = r_d - 2.0 * lam * err - lam * lam * self.z
        sigma_dot = r_d_dot - 2.0 * lam * (r - r_d) - lam * lam * err
        s = r - sigma
        delta = (m.T_s * sigma_dot + (m.n3_s2_per_rad2 * r * r + m.n1) * sigma
                 - self.K_d * s - self.eta * _sat(s / self.phi)) / m.K_per_s
        saturated = abs(delta) >= self.rudder_max
        if not (self.anti_windup and saturated and (delta > 0) == (err < 0)):
            self.z += err * self.dt
        return delta, {"psi_err": err, "s": s, "int_psi_err": self.z, "delta_smc": delta, "psi_ref": psi_d,
                       "r_ref": r_d}


class IssueTimePathTracker(PathTracker):
    """:class:`~shipgnc.core.path.PathTracker` at issue time (verbatim, 2401595)."""

    def update(self, x: float, y: float) -> tuple[float, float, int]:
        path = self.path
        last = path.n_segments - 1
        while self.k < last:
            _, s, _ = path.cross_track(x, y, self.k)
            if s < path._segments[self.k][3] - self.switch_radius_m:
                break
            self.k += 1
        ye, _, gamma = path.cross_track(x, y, self.k)
        return ye, gamma, self.k


class IssueTimeGuidance(VectorFieldGuidance):
    """Today's vector-field guidance on the issue-time path tracker."""

    def reset(self, scenario, plant, seed=None) -> None:
        super().reset(scenario, plant, seed)
        self.tracker = IssueTimePathTracker(scenario.path, self.switch_radius_m)


def issue_time_observe(plant):
    """The plant's ``observe`` at issue time (verbatim, 2401595) for the Abkowitz and nomoto
    plants; None (today's) for any other."""
    from shipgnc.models.abkowitz import AbkowitzPlant
    from shipgnc.models.nomoto import NomotoPlant
    if isinstance(plant, AbkowitzPlant):
        def observe(x) -> Observation:
            px, py, psi, su, sv, r, delta, n = x.tolist()
            gx, gy, _ = kinematics(psi, su, sv, r, plant.current_ned_mps)
            speed = math.hypot(gx, gy)
            beta = math.remainder(math.atan2(gy, gx) - psi, 2 * math.pi) if speed > 1e-9 else 0.0
            return Observation(px, py, psi, su, sv, r, speed, beta, delta, n)
        return observe
    if isinstance(plant, NomotoPlant):
        def observe(x) -> Observation:
            px, py, psi, surge, r, delta, n = x.tolist()
            cx, cy = plant.current_ned_mps
            if cx == 0.0 and cy == 0.0:
                return Observation(px, py, psi, surge, 0.0, r, abs(surge), 0.0, delta, n)
            gx, gy, _ = kinematics(psi, surge, 0.0, r, plant.current_ned_mps)
            speed = math.hypot(gx, gy)
            beta = math.remainder(math.atan2(gy, gx) - psi, 2 * math.pi) if speed > 1e-9 else 0.0
            return Observation(px, py, psi, surge, 0.0, r, speed, beta, delta, n)
        return observe
    return None


def to_issue_time(controller):
    """A vf-smc cascade given the issue-time per-step code: speed stage, heading SMC (the same
    parameters: only the class changes) and path tracker."""
    controller.autopilot.speed = IssueTimeSpeedPI(**controller.autopilot.speed.params)
    controller.autopilot.heading.__class__ = IssueTimeHeadingSMC
    controller.guidance.__class__ = IssueTimeGuidance
    return controller


def issue_time_controller():
    """vf-smc with the issue-time per-step code: the controller of the issue's single-run measurement."""
    return to_issue_time(make_controller("vf-smc"))


def reference_loop(scenario, controller, plant) -> np.ndarray:
    """The obvious loop: controller, then solve_ivp over each control interval; returns the states."""
    h = scenario.simulation.control_period_s
    n = int(round(scenario.duration_s / h))
    x = plant.initial_state(*scenario.initial_position_m, scenario.initial_heading_rad, scenario.initial_speed_mps)
    controller.reset(scenario, plant, 0)
    lo, hi = plant.input_bounds()
    traj = [x]
    for k in range(n):
        cmd, _ = controller(k * h, plant.observe(x))
        u = np.clip(np.asarray(cmd, float), lo, hi)
        sol = solve_ivp(lambda t, y: plant.derivatives(t, y, u), (k * h, (k + 1) * h), x)
        x = sol.y[:, -1]
        traj.append(x)
    return np.vstack(traj)


class Replay:
    """Replays a run's commands and info dicts: the loop's own cost without the control law's."""

    name = "replay"

    def __init__(self, result):
        keys = list(result.info)
        self.steps = [((float(c[0]), float(c[1])), {k: float(result.info[k][i]) for k in keys})
                      for i, c in enumerate(result.commands)]

    def reset(self, scenario, plant, seed=None):
        self.k = -1

    def __call__(self, t, obs):
        self.k += 1
        return self.steps[self.k]

    def describe(self):
        return {"name": self.name}


def _cpu(fn) -> float:
    t0 = _time.process_time()
    fn()
    return _time.process_time() - t0


def main(quick: bool = False) -> str:
    base = load_scenario("offset-start")
    rows = ["| plant | simulate() median (ms) | issue-time single run (ms) | speed-up vs issue time | "
            "simulate(), Python controller (ms) | its speed-up vs issue time | "
            "previous loop, today's controller (ms) | speed-up vs previous loop | real-time factor | "
            "solve_ivp loop (ms) | speed-up vs solve_ivp | identical states | target |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    repeats = 5 if quick else 25
    loop_rows = ["| plant | simulate() loop, replayed controller (us/step) | previous loop (us/step) | speed-up |",
                 "|---|---|---|---|"]
    for plant_name in ("tanker-model", "nomoto"):
        sc = base.replace(plant=plant_name)
        plant = make_plant(plant_name)
        obs_issue = issue_time_observe(plant)
        new = simulate(sc, make_controller("vf-smc"), plant, compile_step=True)   # compile (cached) and warm up
        py = simulate(sc, make_controller("vf-smc"), plant, compile_step=True, fuse=False)
        old = previous_simulate(sc, make_controller("vf-smc"), plant)
        issue = previous_simulate(sc, issue_time_controller(), plant, observe=obs_issue)
        same = ("yes" if all(np.array_equal(new.states, o.states) for o in (py, old, issue))
                else f"max diff {max(np.max(np.abs(new.states - o.states)) for o in (py, old, issue)):.1e}")
        t_new, t_py, t_old, t_issue = [], [], [], []
        for _ in range(repeats):  # interleaved, so a burst of load hits all four
            t_new.append(_cpu(lambda: simulate(sc, make_controller("vf-smc"), plant)))
            t_py.append(_cpu(lambda: simulate(sc, make_controller("vf-smc"), plant, fuse=False)))
            t_old.append(_cpu(lambda: previous_simulate(sc, make_controller("vf-smc"), plant)))
            t_issue.append(_cpu(lambda: previous_simulate(sc, issue_time_controller(), plant, observe=obs_issue)))
        med, med_old, med_issue = statistics.median(t_new), statistics.median(t_old), statistics.median(t_issue)
        med_py = statistics.median(t_py)
        ref = statistics.median(_cpu(lambda: reference_loop(sc, make_controller("vf-smc"), plant))
                                for _ in range(1 if quick else 3))
        replay = Replay(new)
        l_new, l_old = [], []
        for _ in range(repeats):
            l_new.append(_cpu(lambda: simulate(sc, replay, plant)))
            l_old.append(_cpu(lambda: previous_simulate(sc, replay, plant)))
        loop_rows.append(f"| {plant_name} | {statistics.median(l_new) * 1e6 / new.n:.2f} | "
                         f"{statistics.median(l_old) * 1e6 / new.n:.2f} | "
                         f"{statistics.median(l_old) / statistics.median(l_new):.2f}x |")
        ratio = med_issue / med
        # the ratio within each interleaved repetition: its quartiles show how far the verdict
        # rests on the machine's phase (this VM's speed moves 1.5-2x between phases)
        q1, _, q3 = statistics.quantiles([b / a for a, b in zip(t_new, t_issue)], n=4)
        target = ""
        if plant_name == "tanker-model":
            verdict = "met" if ratio >= 2.0 else "MISSED"
            if q1 < 2.0 <= q3:
                verdict += " (its quartiles straddle 2x)"
            target = f">= 2x the issue-time run: {verdict}"
        rows.append(f"| {plant_name} | {med * 1e3:.2f} | {med_issue * 1e3:.2f} | {ratio:.2f}x ({q1:.2f}-{q3:.2f}) | "
                    f"{med_py * 1e3:.2f} | {med_issue / med_py:.2f}x | {med_old * 1e3:.2f} | "
                    f"{med_old / med:.2f}x | {sc.duration_s / med:,.0f} | "
                    f"{ref * 1e3:,.0f} | {ref / med:,.0f}x | {same} | {target} |")
    rows.append("")
    rows += loop_rows
    rows.append("")
    rows.append(f"120 s scenario `offset-start`, control period {base.simulation.control_period_s} s, RK4 with "
                f"{base.simulation.substeps} substeps; CPU time of the whole call (loop, result assembly), median of "
                f"{repeats} interleaved repetitions; in brackets the quartiles of the ratio within each repetition. Second table: the same loops driving a controller that replays the run's recorded commands and info (what the loop itself costs). Load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPU(s).")
    return "\n".join(rows)


if __name__ == "__main__":
    print(main())
