"""The closed loop as one compiled step: a controller's CasADi twin fused with the plant's RK4.

``simulate()`` calls a Python controller once a control period, then the compiled RK4 step; for
the stacks whose every per-step operation has a CasADi form (:mod:`shipgnc.controllers.fused`:
``vf-smc`` without obstacles today) both can be one generated C function of the augmented state
(the plant's state and the controller's integrators) and the run's parameters, so that a step
costs one C call and a few stores instead of some twenty Python calls (issue 11's single run:
about 1.3 us a step instead of 6).

A *fuser* (registered by the controllers layer with :func:`register_fuser`; the kernel imports
no controller) takes a controller after its reset, the scenario and the plant and returns a
:class:`FusedTwin`, or None when it does not know that controller exactly. The twin is built
from the same expressions in the same order as the Python laws, so a fused run gives the same
numbers bit for bit (IEEE arithmetic and libm calls are the same in C and in ``math``); before a
twin is used, :func:`run_fused` compares its first step with the Python controller's, commands
and every info value, and falls back to the Python loop on any difference.

Events are the Python loop's, in the same order: a non-finite command ends the run as a
controller error (a heading of +-inf, where ``observe`` raises in the Python loop, ends it as
the diverged run that :func:`~shipgnc.core.simulator.finish_run` reports), then arrival, tested
on the observation of each step (the along-track test from the twin's output, the distance by
``math.hypot`` as in the Python loop).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

#: the fusers (controllers layer): ``fuser(controller, scenario, plant, h_s, substeps, mode) -> FusedTwin | None``
FUSERS: list[Callable] = []


def register_fuser(fuser: Callable) -> Callable:
    """Add ``fuser`` to :data:`FUSERS` (once); returns it (usable as a decorator)."""
    if fuser not in FUSERS:
        FUSERS.append(fuser)
    return fuser


@dataclass
class FusedTwin:
    """A controller's compiled closed-loop step for one run.

    ``name`` is the controller's (for messages). ``function(a, p) -> (a_next, out)``: ``a`` the augmented state (the plant's ``nx`` states,
    then the controller's states, ``initial_aux(x0)`` at the start), ``p`` the run's parameters; ``out`` holds the
    raw command ``(delta_c, n_c)``, the saturated command, the info values in the order of
    ``info_keys``, then the along-track distance of the *next* state on the present segment, the
    squared distance of the present state to the final waypoint and its along-track position past
    the end of the last segment. ``set_segment(p, k)`` writes segment k's
    parameters into ``p``; ``segment_of(x, y)`` is the controller's own path tracker (which
    segment the ship at x, y is on, advancing it), ``segment_end_m(k)`` the along-track distance
    at which it leaves segment k. ``sync(a)`` hands the controller's states back to the Python
    controller after the run; ``initial_aux(x0)`` gives their values at the start.
    """

    name: str
    function: object
    params: np.ndarray
    info_keys: tuple[str, ...]
    set_segment: Callable
    segment_of: Callable
    segment_end_m: Callable
    sync: Callable
    initial_aux: Callable


def find_twin(controller, scenario, plant, h_s: float, substeps: int, mode) -> FusedTwin | None:
    """The first registered fuser's twin of ``controller`` (reset on ``scenario``), or None."""
    for fuser in FUSERS:
        twin = fuser(controller, scenario, plant, h_s, substeps, mode)
        if twin is not None:
            return twin
    return None


def first_step_matches(twin: FusedTwin, controller, x0: np.ndarray, plant) -> bool:
    """Whether the twin's first step gives the Python controller's command and info, bit for bit
    (NaN equal to NaN). Leaves the controller advanced by one step: the caller resets it."""
    a = np.concatenate([np.asarray(x0, dtype=float), twin.initial_aux(x0)])
    p = twin.params.copy()
    twin.set_segment(p, twin.segment_of(float(x0[0]), float(x0[1])))
    _, out = twin.function(a, p)
    out = np.asarray(out, dtype=float).ravel()
    try:
        command, info = controller(0.0, plant.observe(x0))
    except Exception:   # the Python loop reports it: let it run
        return False
    want = [float(command[0]), float(command[1])] + [float(info.get(k, math.nan)) for k in twin.info_keys]
    got = [out[0], out[1]] + list(out[4:4 + len(twin.info_keys)])
    return (len(info) == len(twin.info_keys) and set(info) == set(twin.info_keys)
            and np.array_equal(np.array(got), np.array(want), equal_nan=True))


def run_fused(twin: FusedTwin, scenario, plant, states: np.ndarray, commands: np.ndarray, n_steps: int,
              duration_s: float | None = None):
    """The loop of ``simulate()`` on the fused twin for ``n_steps`` steps of the run's
    ``duration_s`` (default the scenario's). ``states[0]`` holds the initial state.

    Returns ``(info_arrays, last, status, message, success)`` as the Python loop leaves them
    (``states`` and ``commands`` filled in place up to ``last``).
    """
    sim = scenario.simulation
    h = sim.control_period_s
    nx = plant.nx
    keys = twin.info_keys
    n_info = len(keys)
    n_out = 4 + n_info + 3
    table = np.full((n_steps + 1, n_info), np.nan)
    xa = np.concatenate([states[0], twin.initial_aux(states[0])])
    xb = np.zeros_like(xa)
    out = np.zeros(n_out)
    p = twin.params.copy()
    fn = twin.function
    bufs = []
    for src, dst in ((xa, xb), (xb, xa)):
        buf, trig = fn.buffer()
        buf.set_arg(0, memoryview(src))
        buf.set_arg(1, memoryview(p))
        buf.set_res(0, memoryview(dst))
        buf.set_res(1, memoryview(out))
        bufs.append((buf, trig))
    out_mv = memoryview(out)
    p_mv = memoryview(p)
    table_mv = memoryview(table.reshape(-1))
    states_mv = memoryview(states.reshape(-1))
    commands_mv = memoryview(commands.reshape(-1))
    cur_mv, nxt_mv = memoryview(xa), memoryview(xb)
    trig, trig_next = bufs[0][1], bufs[1][1]
    isfinite = math.isfinite
    hypot = math.hypot
    # arrival: distance to the last waypoint (prefiltered on the twin's squared distance) and
    # along-track position past the end of the last segment, as the Python loop tests them
    xe, ye_end = scenario.path.waypoints_m[-1]
    arrival_r = sim.arrival_radius_m
    near2 = (arrival_r * (1.0 + 1e-6) + 1e-9) ** 2
    stop_on_arrival = sim.stop_on_arrival
    last_segment = len(scenario.path._segments) - 1
    k_seg = twin.segment_of(float(xa[0]), float(xa[1]))
    twin.set_segment(p_mv, k_seg)
    seg_end = twin.segment_end_m(k_seg)
    i_along, i_dist2, i_past = 4 + n_info, 5 + n_info, 6 + n_info
    duration = scenario.duration_s if duration_s is None else duration_s
    status, message, success = "timeout", f"reached the scenario duration ({duration:g} s)", True
    last = n_steps
    for k in range(n_steps):
        trig()
        d, nc = out_mv[0], out_mv[1]
        if not (isfinite(d) and isfinite(nc)):
            if math.isinf(cur_mv[2]):   # observe raises there (math.cos(inf)): a diverged run
                last = k
                break
            t = k * h
            status, success = "controller-error", False
            message = f"controller {twin.name} returned a non-finite command ({d!r}, {nc!r}) at t={t:.2f} s"
            last = k
            break
        commands_mv[k * 2] = out_mv[2]
        commands_mv[k * 2 + 1] = out_mv[3]
        table_mv[k * n_info:(k + 1) * n_info] = out_mv[4:4 + n_info]
        states_mv[(k + 1) * nx:(k + 2) * nx] = nxt_mv[:nx]
        if stop_on_arrival:
            # on this step's observation (the state before the step), as the Python loop
            px, py = cur_mv[0], cur_mv[1]
            if ((out_mv[i_dist2] <= near2 and hypot(px - xe, py - ye_end) <= arrival_r)
                    or out_mv[i_past] >= 0.0):
                status, message = "arrived", f"arrived at the final waypoint at t={k * h:.2f} s"
                last = k + 1
                break
        trig, trig_next = trig_next, trig
        cur_mv, nxt_mv = nxt_mv, cur_mv
        # the path tracker of the next step: it leaves the segment at its end (minus the switch radius)
        if k_seg < last_segment and not out_mv[i_along] < seg_end:
            k_seg = twin.segment_of(cur_mv[0], cur_mv[1])
            twin.set_segment(p_mv, k_seg)
            seg_end = twin.segment_end_m(k_seg)
    # the controller's integrators and path tracker as the Python loop would leave them
    twin.sync(nxt_mv if status == "arrived" else cur_mv)
    info_arrays = {key: np.ascontiguousarray(table[:, j]) for j, key in enumerate(keys)}
    return info_arrays, last, status, message, success
