"""Many scenarios stepped together: the batched twin of :func:`shipgnc.core.simulator.simulate`.

``simulate_batch(scenarios, controller, plant, seeds)`` runs N scenarios on one plant in lock
step: each control period it observes all ships at once (the plant's ``observe_array`` over the
rows of the (N, nx) state), calls a *batched* controller once (arrays in, arrays out; the stacks
of :mod:`shipgnc.controllers.batched`), saturates the commands and advances every ship with the
plant's RK4 step mapped over the batch (the same CasADi function ``simulate()`` uses, compiled
by :mod:`shipgnc.core.compiled_step` as a C loop over chunks of ships; the batch is padded to
a whole number of chunks with copies of ship 0 that are never read). Each ship keeps its own
events exactly as ``simulate()`` orders them (non-finite command, arrival, end of its own
duration); a finished ship is carried along and ignored. Every run is then assembled by the
same :func:`shipgnc.core.simulator.finish_run` as a single run (divergence, collision, cut,
cross-track error, metadata), so a batched Result equals ``simulate()``'s up to the rounding
of NumPy against ``math`` (about 1e-15, tests/test_batched.py holds it to 1e-9).

The batched controller protocol (duck-typed, so the kernel imports no controller):
``reset(scenarios, plant, seeds)``; ``step(t, obs) -> (delta_c, n_c, info)`` with ``obs`` the dict
of ``observe_array`` and arrays of shape (N,); ``info_keys(i)``, ``name(i)`` and ``describe(i)``
give what the scalar controller of run i would report.

What it does not support is refused by :func:`batch_unsupported` (the campaign runner then runs
those scenarios one by one with ``simulate()``): obstacles other than the static circle and
rectangle of :class:`shipgnc.core.scenario.Obstacle` (moving obstacles, polygons, any subclass
or new field with a non-default value) and any scenario field this module does not know
set to a non-default value, and wind or wave loads (``[environment]``; a current alone is part of
the plant and supported). A batch needs one plant, one control period
and one number of substeps.
"""
from __future__ import annotations

import dataclasses
import math
import time as _time
from typing import Iterator, Sequence

import numpy as np

from shipgnc.core.compiled_step import step_for
from shipgnc.core.result import Result
from shipgnc.core.obstacles import Obstacle
from shipgnc.core.scenario import Scenario
from shipgnc.core.simulator import finish_run

#: control steps whose rows the batched loop gathers step-major before writing them into its
#: ship-major stores (32 steps of 1 024 ships of 8 states: 2 MB)
STORE_BLOCK = 32
#: the Scenario fields whose every value the batched loop handles like simulate()
KNOWN_SCENARIO_FIELDS = frozenset({
    "name", "duration_s", "plant", "initial_position_m", "initial_heading_rad", "initial_speed_mps",
    "path", "obstacles", "simulation", "avoidance", "current_ned_mps", "controller_params",
    "description", "initial_yaw_rate_rad_s", "environment"})
KNOWN_OBSTACLE_FIELDS = frozenset({"shape", "center_m", "radius_m", "size_m", "orientation_rad", "sigma_m", "vertices_m"})
SUPPORTED_SHAPES = ("circle", "rectangle")


def _non_default(obj, known: frozenset) -> str | None:
    for f in dataclasses.fields(obj):
        if f.name in known:
            continue
        default = (f.default if f.default is not dataclasses.MISSING
                   else f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        value = getattr(obj, f.name)
        try:
            same = bool(value == default)
        except Exception:  # arrays, odd types: not provably the default
            same = False
        if not same:
            return f.name
    return None


def batch_unsupported(scenario: Scenario) -> str | None:
    """Why :func:`simulate_batch` cannot run ``scenario``, or None when it can.

    Parameters
    ----------
    scenario : Scenario
        The scenario to check.

    Returns
    -------
    str or None
        A short reason ("obstacles[2]: shape 'polygon'", "scenario.wind is set", ...).
    """
    if type(scenario) is not Scenario:
        return f"scenario type {type(scenario).__name__}"
    extra = _non_default(scenario, KNOWN_SCENARIO_FIELDS)
    if extra:
        return f"scenario.{extra} is set"
    if getattr(getattr(scenario, "environment", None), "has_loads", False):
        return "scenario.environment has wind or wave loads"
    for i, obs in enumerate(scenario.obstacles):
        if type(obs) is not Obstacle:
            return f"obstacles[{i}]: type {type(obs).__name__}"
        if obs.shape not in SUPPORTED_SHAPES:
            return f"obstacles[{i}]: shape {obs.shape!r}"
        extra = _non_default(obs, KNOWN_OBSTACLE_FIELDS)
        if extra:
            return f"obstacles[{i}].{extra} is set (moving or new obstacle kind)"
    return None


def _state_columns(obs: dict, block: np.ndarray) -> dict[str, int]:
    """The fields of ``obs`` (an ``observe_array`` of the (N, nx) ``block``) that are views of one
    column of ``block``: field -> column index. The others are computed from the state."""
    out = {}
    cols = [block[:, j] for j in range(block.shape[1])]
    for key, value in obs.items():
        if not isinstance(value, np.ndarray) or value.shape != (block.shape[0],):
            continue
        for j, col in enumerate(cols):
            if value.ctypes.data == col.ctypes.data and value.strides == col.strides and value.dtype == col.dtype:
                out[key] = j
                break
    return out


def _control_steps(scenario: Scenario) -> int:
    """Control steps the batched loop runs for ``scenario`` (its duration in whole periods)."""
    return int(math.floor(scenario.duration_s / scenario.simulation.control_period_s + 1e-9))


def batch_bytes_per_ship(scenario: Scenario, plant, n_info: int) -> int:
    """Peak bytes :func:`simulate_batch` holds for one ship of ``scenario`` on ``plant`` keeping
    ``n_info`` info series: its states, commands and info series, one row a control step, the
    observed fields that are not state columns (U and beta, stored by the loop) and what the
    batch's runs and rows take besides (about six series more; the other observed fields are
    views of the states), and the loop's blocks of :data:`STORE_BLOCK` steps of each. Measured
    with tracemalloc on 1 024 ships of 1 201 steps, tanker-model, in a campaign task: 138 MiB at
    peak (blocks included), this estimate 183 MiB."""
    return 8 * (_control_steps(scenario) + 1 + STORE_BLOCK) * (plant.nx + plant.nu + n_info + 8)


def simulate_batch(scenarios: Sequence[Scenario], controller, plant, *, seeds: Sequence[int | None],
                   info_keys: Sequence[str] | None = None, compile_step: bool | str = "auto") -> list[Result]:
    """Run ``scenarios`` together on ``plant`` with a batched ``controller``; one Result each.

    :func:`simulate_batch_iter` as a list (the parameters and results are the same).
    """
    return list(simulate_batch_iter(scenarios, controller, plant, seeds=seeds, info_keys=info_keys,
                                    compile_step=compile_step))


def simulate_batch_iter(scenarios: Sequence[Scenario], controller, plant, *, seeds: Sequence[int | None],
                        info_keys: Sequence[str] | None = None,
                        compile_step: bool | str = "auto") -> Iterator[Result]:
    """Run ``scenarios`` together on ``plant`` with a batched ``controller``; their Results one
    at a time.

    The whole batch is stepped (and bad input refused) in this call; each run's Result is then
    assembled when the iterator reaches it, so that a caller that summarises and drops them as
    they come (a campaign) never holds a whole batch of Results: less memory, and memory that is
    reused while it is still in cache.

    Parameters
    ----------
    scenarios : sequence of Scenario
        N scenarios sharing one control period and number of substeps (durations, paths,
        obstacles, start states may all differ); each must pass :func:`batch_unsupported`.
    controller : batched controller
        See the module docstring (e.g. :func:`shipgnc.controllers.batched.batched_controller`).
    plant : SymbolicPlant
        The plant of every run.
    seeds : sequence of int or None
        One seed a run (passed to the controller's reset and stored in the metadata).
    info_keys : sequence of str, optional
        Info series to keep (default: all the controller reports). A campaign keeps only what
        its metrics need (``("psi_d",)``), which keeps the batch's memory small.
    compile_step : bool or "auto"
        As for :func:`shipgnc.core.simulator.simulate`.

    Returns
    -------
    iterator of Result
        In the order of ``scenarios``.
    """
    n = len(scenarios)
    if n == 0:
        return iter(())
    if len(seeds) != n:
        raise ValueError(f"seeds: expected {n} seeds, got {len(seeds)}")
    h = scenarios[0].simulation.control_period_s
    substeps = scenarios[0].simulation.substeps
    for i, sc in enumerate(scenarios):
        why = batch_unsupported(sc)
        if why:
            raise ValueError(f"scenarios[{i}]: not supported by the batched simulator: {why}")
        if sc.simulation.control_period_s != h or sc.simulation.substeps != substeps:
            raise ValueError(f"scenarios[{i}].simulation: control_period_s and substeps must match scenarios[0]")
    nx, nu = plant.nx, plant.nu
    n_steps = np.array([_control_steps(sc) for sc in scenarios])
    horizon = int(n_steps.max())
    # ship-major, so that each run's rows are contiguous and its Result takes views (no copies)
    states = np.empty((n, horizon + 1, nx))
    commands = np.zeros((n, horizon + 1, nu))
    xa = np.array([plant.initial_state(*sc.initial_position_m, sc.initial_heading_rad, sc.initial_speed_mps,
                                       sc.initial_yaw_rate_rad_s) for sc in scenarios], dtype=float).reshape(n, nx)
    states[:, 0] = xa
    lo, hi = plant.input_bounds()
    step, rows = step_for(plant, h, substeps).batch_function(n, n * horizon, compile_step)
    # (rows, nx) row-major is CasADi's (nx, rows) column-major: the buffers see the arrays as they
    # are. Rows beyond n pad the batch to the compiled chunk size: copies of ship 0, never read.
    xa = np.vstack([xa, np.repeat(xa[:1], rows - n, axis=0)])
    xb, ubuf = np.zeros((rows, nx)), np.zeros((rows, nu))
    buffers = []
    for src, dst in ((xa, xb), (xb, xa)):
        buf, trig = step.buffer()
        buf.set_arg(0, memoryview(src.reshape(-1)))
        buf.set_arg(1, memoryview(ubuf.reshape(-1)))
        buf.set_res(0, memoryview(dst.reshape(-1)))
        buffers.append((buf, trig))

    stop = np.array([sc.simulation.stop_on_arrival for sc in scenarios])
    radius = np.array([sc.simulation.arrival_radius_m for sc in scenarios])
    end = np.array([sc.path.waypoints_m[-1] for sc in scenarios], dtype=float).reshape(n, 2)
    seg = np.array([sc.path._segments[-1] for sc in scenarios], dtype=float).reshape(n, 6)
    last = n_steps.copy()
    status = ["timeout"] * n
    message = [f"reached the scenario duration ({sc.duration_s:g} s)" for sc in scenarios]
    success = [True] * n
    active = n_steps > 0

    n_min = int(n_steps.min())
    wall0 = _time.perf_counter()
    controller.reset(scenarios, plant, list(seeds))
    info_store: dict[str, np.ndarray] = {}
    # the observed fields that are not columns of the state (U, beta), one row a step, from the
    # loop's own observation: the runs' observation is then assembled without observing again
    derived: dict[str, np.ndarray] = {}
    columns: dict[str, int] = {}
    # each step's rows go first into blocks of STORE_BLOCK steps, step-major (contiguous writes),
    # and a full block into the ship-major stores at once: a step's row of every ship lies a whole
    # run apart in those, so writing it there directly touches a page a ship every step
    state_block, command_block = np.empty((STORE_BLOCK, n, nx)), np.empty((STORE_BLOCK, n, nu))
    obs_blocks: dict[str, np.ndarray] = {}    # the derived observed fields'
    info_blocks: dict[str, np.ndarray] = {}   # the kept info series'
    # (block, its store, the store's row of the block's first step, refilled with NaN when flushed)
    flushes = [(state_block, states, 1, False), (command_block, commands, 0, False)]

    def flush(k0: int, count: int) -> None:
        """Steps k0 .. k0 + count - 1 from the blocks into the stores (states one row later)."""
        for block, store, offset, refill in flushes:
            store[:, k0 + offset:k0 + offset + count] = block[:count].swapaxes(0, 1)
            if refill:   # an info key a step does not report stays NaN there, as in simulate()
                block.fill(np.nan)

    done = 0   # states[:, :done + 1] are filled (once the blocks are flushed)
    k0 = 0     # first step held in the blocks
    cur, nxt, which = xa, xb, 0
    with np.errstate(all="ignore"):
        for k in range(horizon):
            if not active.any():
                break
            t = k * h
            slot = k - k0
            obs = plant.observe_array(cur[:n])
            if k == 0:
                columns = _state_columns(obs, cur[:n])
                for key in obs:
                    if key not in columns:
                        derived[key] = np.empty((n, horizon + 1))
                        obs_blocks[key] = np.empty((STORE_BLOCK, n))
                        flushes.append((obs_blocks[key], derived[key], 0, False))
            for key, block in obs_blocks.items():
                block[slot] = obs[key]
            d, nc, info = controller.step(t, obs)
            bad = active & ~(np.isfinite(d) & np.isfinite(nc))
            if bad.any():
                for i in np.flatnonzero(bad):
                    status[i], success[i], last[i] = "controller-error", False, k
                    message[i] = (f"controller {controller.name(i)} returned a non-finite command "
                                  f"({float(d[i])!r}, {float(nc[i])!r}) at t={t:.2f} s")
                active &= ~bad
            np.minimum(np.maximum(d, lo[0]), hi[0], out=ubuf[:n, 0])
            np.minimum(np.maximum(nc, lo[1]), hi[1], out=ubuf[:n, 1])
            command_block[slot] = ubuf[:n]
            for key in (info if info_keys is None else info_keys):
                if key not in info:
                    continue
                block = info_blocks.get(key)
                if block is None:
                    info_store[key] = np.full((n, horizon + 1), np.nan)
                    block = info_blocks[key] = np.full((STORE_BLOCK, n), np.nan)
                    flushes.append((block, info_store[key], 0, True))
                block[slot] = info[key]
            buffers[which][1]()
            state_block[slot] = nxt[:n]
            done = k + 1
            if slot == STORE_BLOCK - 1:
                flush(k0, STORE_BLOCK)
                k0 += STORE_BLOCK
            cur, nxt, which = nxt, cur, 1 - which
            x, y = obs["x"], obs["y"]
            dist = np.hypot(x - end[:, 0], y - end[:, 1])
            past = (x - seg[:, 0]) * seg[:, 4] + (y - seg[:, 1]) * seg[:, 5] - seg[:, 3]
            arrived = active & stop & ((dist <= radius) | (past >= 0.0))
            if arrived.any():
                for i in np.flatnonzero(arrived):
                    status[i], last[i] = "arrived", k + 1
                    message[i] = f"arrived at the final waypoint at t={t:.2f} s"
                active &= ~arrived
            if k + 1 >= n_min:
                active &= n_steps > k + 1
    if done > k0:
        flush(k0, done - k0)
    wall = (_time.perf_counter() - wall0) / n

    plant_description = plant.describe()
    # every run's observation (what finish_run would compute run by run): the state's columns
    # as views, the derived fields from the loop, and the last filled row observed here
    with np.errstate(all="ignore"):
        if done == 0:
            observed_all = {key: np.asarray(v).reshape(n, horizon + 1)
                            for key, v in plant.observe_array(states.reshape(n * (horizon + 1), nx)).items()}
        else:
            final = plant.observe_array(states[:, done])
            observed_all = {}
            for key in final:
                if key in columns:
                    observed_all[key] = states[:, :, columns[key]]
                else:
                    derived[key][:, done] = final[key]
                    observed_all[key] = derived[key]

    def each():
        for i, sc in enumerate(scenarios):
            m = int(last[i]) + 1
            keys = controller.info_keys(i)
            # views of run i's own rows (contiguous): finish_run writes only into row m - 1 of its run
            info_i = {key: info_store[key][i, :m] for key in keys if key in info_store}
            yield finish_run(sc, plant, states[i, :m], commands[i, :m], info_i, int(last[i]),
                             status[i], message[i], success[i], wall, seed=seeds[i],
                             controller_name=controller.name(i), controller_params=controller.describe(i),
                             plant_description=plant_description,
                             observed={key: v[i, :m] for key, v in observed_all.items()})
    return each()
