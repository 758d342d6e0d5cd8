"""Fixed-period simulation with zero-order hold and a compiled fixed-step RK4 inside.

Each control period ``h`` (``scenario.simulation.control_period_s``): observe the plant, call
the controller once, saturate its command to the plant's input bounds, hold it while the
compiled RK4 map (``substeps`` steps, derived from the plant's single CasADi definition)
advances the state by ``h``. Arrays are preallocated and time-major. The RK4 map is called
through a CasADi ``FunctionBuffer`` writing straight into the preallocated state array, so a
step costs about a microsecond beyond the controller itself.

Events: a controller that sets ``terminated = True`` (an open-loop manoeuvre that has run its
course) ends the run after that step with status "completed"; arrival (distance to the final waypoint below ``arrival_radius_m``, or past the end of
the last segment) stops the run when ``stop_on_arrival``; a collision (hull outline touching an
obstacle) ends it at the first contact sample; a non-finite or diverging state (|u|, |v| >
50 m/s, |r| > 10 rad/s) ends it with ``success = False``; so does an exception raised by the
controller. Collision and divergence are checked on the whole trajectory in one vectorised pass
after the loop and the result is cut at the first event, which is equivalent because the plant
does not depend on either.
"""
from __future__ import annotations

import contextlib
import functools
import importlib.metadata
import itertools
import math
import operator
import platform
import time as _time
from typing import Any

import numpy as np

from shipgnc.core.compiled_step import step_for
from shipgnc.core.result import Result
from shipgnc.core.scenario import Scenario
from shipgnc.models.environment_plant import EnvironmentPlant, with_environment

_DIVERGENCE_LIMITS = {"u": 50.0, "v": 50.0, "r": 10.0}
#: |observation field| above which a state counts as diverged (m/s, m/s, rad/s); public for
#: loops built from the kernel's pieces (the Gymnasium environment)
DIVERGENCE_LIMITS = _DIVERGENCE_LIMITS


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str], ...]:
    out = {"python": platform.python_version()}
    for pkg in ("shipgnc", "numpy", "scipy", "casadi", "control", "cvxpy", "osqp"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return tuple(out.items())


def package_versions() -> dict[str, str]:
    """Versions of Python and the numerical packages (read once per process)."""
    return dict(_versions())


def simulate(scenario: Scenario, controller, plant=None, *, seed: int | None = 0,
             duration_s: float | None = None, compile_step: bool | str = "auto", fuse: bool = True) -> Result:
    """Run ``controller`` on ``scenario`` (plant from the scenario unless given).

    ``compile_step`` chooses the RK4 step: the compiled twin (:mod:`shipgnc.core.compiled_step`,
    ``"auto"``: when cached, or once this process has run enough steps of this plant), always
    (True) or never (False, CasADi's virtual machine). Both give the same numbers.

    ``fuse`` (default True): a controller with a compiled closed-loop twin
    (:mod:`shipgnc.core.fused_loop`; ``vf-smc`` without obstacles) runs as one compiled step
    with the plant's RK4, under the same ``compile_step`` rule; the numbers are the Python
    controller's, bit for bit. False always calls the Python controller.
    """
    from shipgnc.core.registry import make_plant
    if plant is None:
        plant = make_plant(scenario.plant, current_ned_mps=scenario.current_ned_mps)
    sim = scenario.simulation
    h = sim.control_period_s
    duration = scenario.duration_s if duration_s is None else float(duration_s)
    # wind and wave loads of [environment] (models/environment_plant.py), also on a given plant
    # (a campaign's): a plant already under loads is taken as it is
    if not isinstance(plant, EnvironmentPlant):
        plant = with_environment(plant, scenario.environment, duration + h)
    n_steps = int(math.floor(duration / h + 1e-9))
    nx, nu = plant.nx, plant.nu
    states = np.zeros((n_steps + 1, nx))
    commands = np.zeros((n_steps + 1, nu))
    x0, y0 = scenario.initial_position_m
    states[0] = plant.initial_state(x0, y0, scenario.initial_heading_rad, scenario.initial_speed_mps,
                                    scenario.initial_yaw_rate_rad_s)
    lo, hi = plant.input_bounds()
    lo0, hi0, lo1, hi1 = float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])

    step = step_for(plant, h, sim.substeps).function(n_steps, compile_step)
    # two buffers bound once and used in turn (a -> b, then b -> a): no rebinding in the loop
    xa, xb, ubuf = states[0].copy(), np.zeros(nx), np.zeros(nu)
    # the loop writes through flat memoryviews: a slice copy or an item store there costs a
    # fraction of NumPy's __setitem__ (and the same bytes land in the same arrays)
    u_mv = memoryview(ubuf)
    states_mv = memoryview(states.reshape(-1))
    commands_mv = memoryview(commands.reshape(-1))
    xa_mv, xb_mv = memoryview(xa), memoryview(xb)
    buf_ab, trig_ab = step.buffer()
    buf_ba, trig_ba = step.buffer()
    for buf, src, dst in ((buf_ab, xa, xb), (buf_ba, xb, xa)):
        buf.set_arg(0, memoryview(src))
        buf.set_arg(1, memoryview(ubuf))
        buf.set_res(0, memoryview(dst))

    wall0 = _time.perf_counter()
    controller.reset(scenario, plant, seed)
    twin = None
    if fuse and compile_step is not False and n_steps > 0:
        from shipgnc.core.fused_loop import find_twin, first_step_matches, run_fused
        t_lookup = _time.perf_counter()
        twin = find_twin(controller, scenario, plant, h, sim.substeps, compile_step)
        # loading or compiling the twin's library is not the run's time (as the NMPC's compile)
        wall0 += _time.perf_counter() - t_lookup
        if twin is not None:
            # the twin's first step against the Python controller's (then reset again)
            same = first_step_matches(twin, controller, states[0], plant)
            controller.reset(scenario, plant, seed)
            if same:
                info_arrays, last, status, message, success = run_fused(twin, scenario, plant, states, commands,
                                                                        n_steps, duration)
                return finish_run(scenario, plant, states, commands, info_arrays, last, status, message, success,
                                  _time.perf_counter() - wall0, seed=seed, controller_name=twin.name,
                                  controller_params=controller.describe())
    observe = plant.observe
    isfinite = math.isfinite
    # arrival, inlined: distance to the last waypoint and along-track position past its end
    xe, ye_end = scenario.path.waypoints_m[-1]
    sx0, sy0, _, seg_len, sc, ss = scenario.path._segments[-1]
    arrival_r = sim.arrival_radius_m
    hypot = math.hypot
    stop_on_arrival = sim.stop_on_arrival
    # each step's info dict, copied (a controller may reuse or mutate its dict); turned into
    # one array a key after the loop (_info_arrays), where the keys are checked
    info_rows: list[dict] = []
    rows_append = info_rows.append
    status, message, success = "timeout", f"reached the scenario duration ({duration:g} s)", True
    last = n_steps
    cur, nxt, trig, trig_next = xa, xb, trig_ab, trig_ba
    nxt_mv, cur_mv = xb_mv, xa_mv
    for k in range(n_steps):
        t = k * h
        try:
            obs = observe(cur)
        except (ValueError, OverflowError):   # math.cos(inf): a diverged state, which finish_run reports
            if all(map(isfinite, cur)):
                raise
            last = k
            break
        try:
            command, info = controller(t, obs)
        except Exception as exc:  # reported, never hidden
            status, success = "controller-error", False
            message = f"controller {getattr(controller, 'name', '?')} raised at t={t:.2f} s: {type(exc).__name__}: {exc}"
            last = k
            break
        d, nc = command
        if not (isfinite(d) and isfinite(nc)):
            status, success = "controller-error", False
            message = (f"controller {getattr(controller, 'name', '?')} returned a non-finite command "
                       f"({d!r}, {nc!r}) at t={t:.2f} s")
            last = k
            break
        u_mv[0] = ud = lo0 if d < lo0 else hi0 if d > hi0 else d
        u_mv[1] = un = lo1 if nc < lo1 else hi1 if nc > hi1 else nc
        commands_mv[k * nu] = ud
        commands_mv[k * nu + 1] = un
        rows_append(info.copy() if type(info) is dict else dict(info))
        trig()
        states_mv[(k + 1) * nx:(k + 2) * nx] = nxt_mv
        cur, nxt, trig, trig_next = nxt, cur, trig_next, trig
        cur_mv, nxt_mv = nxt_mv, cur_mv
        if getattr(controller, "terminated", False):
            status, message = "completed", f"the controller ended the run at t={t + h:.2f} s"
            last = k + 1
            break
        if stop_on_arrival:
            px, py = obs.x, obs.y
            if hypot(px - xe, py - ye_end) <= arrival_r or (px - sx0) * sc + (py - sy0) * ss - seg_len >= 0.0:
                status, message = "arrived", f"arrived at the final waypoint at t={t:.2f} s"
                last = k + 1
                break
    wall = _time.perf_counter() - wall0
    return finish_run(scenario, plant, states, commands, _info_arrays(info_rows, n_steps + 1),
                      last, status, message, success,
                      wall, seed=seed, controller_name=getattr(controller, "name", type(controller).__name__),
                      controller_params=controller.describe() if hasattr(controller, "describe") else {})


def _info_arrays(rows: list[dict], n: int) -> dict[str, np.ndarray]:
    """One array of length ``n`` a key from the per-step info dicts ``rows`` (step k in
    ``rows[k]``), NaN where a step did not report a key; keys in the order they first appear."""
    out: dict[str, np.ndarray] = {}
    if not rows:
        return out
    keys = tuple(rows[0])
    m, nk = len(rows), len(keys)
    table = None
    if nk and all(map(nk.__eq__, map(len, rows))):
        # the common case, every step reporting the same keys: one C-level pass over the rows
        # (a step with a missing key raises KeyError: same count, other keys -> the general case)
        try:
            pick = operator.itemgetter(*keys) if nk > 1 else (lambda d, _k=keys[0]: (d[_k],))
            table = np.fromiter(itertools.chain.from_iterable(map(pick, rows)), float, count=m * nk)
        except KeyError:
            table = None
    if table is not None:
        table = table.reshape(m, nk).T
        for j, key in enumerate(keys):
            arr = out[key] = np.full(n, np.nan)
            arr[:m] = table[j]
        return out
    for k, info in enumerate(rows):
        for key, value in info.items():
            arr = out.get(key)
            if arr is None:
                arr = out[key] = np.full(n, np.nan)
            arr[k] = value
    return out


def finish_run(scenario: Scenario, plant, states: np.ndarray, commands: np.ndarray,
               info_arrays: dict[str, np.ndarray], last: int, status: str, message: str, success: bool,
               wall: float, *, seed, controller_name: str, controller_params: dict,
               plant_description: dict | None = None, observed: dict | None = None) -> Result:
    """Assemble the :class:`Result` of a finished loop (shared by :func:`simulate` and the batched loop).

    ``states`` and ``commands`` hold at least ``last + 1`` rows, ``info_arrays`` one array of at
    least ``last + 1`` entries a key (NaN where not reported); ``last`` is the index of the final
    state. Numerical failure and collisions are found here, on the whole trajectory, and the
    result is cut at the first event (see the module docstring). ``observed``, when given, is
    ``plant.observe_array`` of those rows already computed (the batched loop observes all its
    runs in one call); it must hold at least ``last + 1`` entries a field.
    """
    sim = scenario.simulation
    h = sim.control_period_s
    path = scenario.path
    info_arrays = dict(info_arrays)
    n = last + 1
    if n >= 2:
        commands[last] = commands[last - 1]
        for arr in info_arrays.values():
            arr[last] = arr[last - 1]
    states, commands = states[:n], commands[:n]
    info = {k: v[:n] for k, v in info_arrays.items()}
    times = np.arange(n) * h

    # numerical failure: first non-finite or diverging row
    if observed is None:
        with np.errstate(invalid="ignore", over="ignore"):   # a diverged run: found and reported below
            observed = plant.observe_array(states)
    else:
        observed = {k: v[:n] for k, v in observed.items()}
    finite = np.isfinite(states)
    bad = np.zeros(n, bool) if finite.all() else ~finite.all(axis=1)   # the row test only when needed
    for key, limit in _DIVERGENCE_LIMITS.items():
        with np.errstate(invalid="ignore"):
            bad |= ~(np.abs(observed[key]) <= limit)
    cut = None
    if bad.any():
        cut = int(np.argmax(bad))
        status, success = "diverged", False
        message = (f"numerical failure: state not finite or diverging at t={times[cut]:.2f} s "
                   f"({'NaN/inf' if not np.all(np.isfinite(states[cut])) else 'exceeds limits'})")
    # a diverged run's rows (inf, NaN) are measured without floating-point warnings: its status says it
    quiet = np.errstate(all="ignore") if cut is not None else contextlib.nullcontext()
    clearance = np.zeros((n, len(scenario.obstacles)))
    with quiet:
        for j, obs_j in enumerate(scenario.obstacles):
            # each sample against the obstacle's pose at the same instant (moving obstacles, ships)
            clearance[:, j] = obs_j.clearance(observed["x"], observed["y"], observed["psi"],
                                              plant.hull_length_m, plant.hull_beam_m, t=times)
    if clearance.size:
        with np.errstate(invalid="ignore"):
            hit = np.any(clearance <= 0.0, axis=1)
        if hit.any():
            first = int(np.argmax(hit))
            if cut is None or first < cut:
                cut = first
                j = int(np.argmin(clearance[first]))
                status, success = "collided", True
                message = f"collision with obstacles[{j}] at t={times[first]:.2f} s"
    if cut is not None:
        keep = cut + 1
        states, commands, times = states[:keep], commands[:keep], times[:keep]
        observed = {k: v[:keep] for k, v in observed.items()}
        info = {k: v[:keep] for k, v in info.items()}
        clearance = clearance[:keep]

    with (np.errstate(all="ignore") if status == "diverged" else contextlib.nullcontext()):
        cross = path.cross_track_array(observed["x"], observed["y"])
    metadata: dict[str, Any] = {
        "scenario": scenario.to_dict(),
        "controller": controller_name,
        "controller_params": controller_params,
        "plant": plant.describe() if plant_description is None else plant_description,
        "seed": seed,
        "own_length_m": plant.hull_length_m,
        "control_period_s": h,
        "substeps": sim.substeps,
        "versions": package_versions(),
    }
    return Result(time=times, states=states, commands=commands, state_names=tuple(plant.state_names),
                  input_names=tuple(plant.input_names), observed=observed, info=info,
                  cross_track_m=cross, clearance_m=clearance, success=success, status=status,
                  message=message, metadata=metadata, wall_time_s=wall)
