"""Running campaign cases: tasks, the batched simulator where it applies, three backends.

A *task* is a list of cases run by :func:`run_task` in one worker. Inside a task the cases whose
controller has a batched twin (:mod:`shipgnc.controllers.batched`) and whose scenario the batched
loop supports (:func:`shipgnc.core.batch_simulator.batch_unsupported`) are grouped by plant and
stepped together by :func:`~shipgnc.core.batch_simulator.simulate_batch`; every other case (NMPC,
LTV-MPC, plugins, moving obstacles, polygons...) runs alone with ``simulate()``. A run that
fails -- a bad case, an exception anywhere -- becomes a row with ``status = "error"`` and its
message; it never ends the campaign. The rows do not depend on the backend, the number of
workers or how cases were cut into tasks (a batched run does not depend on its batch-mates).

Backends: ``"sequential"`` (this process), ``"processes"`` (a ``ProcessPoolExecutor``,
``forkserver``) and ``"dask"`` (a ``dask.distributed`` client: a scheduler address, or
``"local"`` for a LocalCluster). At most ``2 x workers`` tasks are in flight, so memory stays
flat however many runs a campaign has. Workers die with the campaign: each pool worker gets
``PR_SET_PDEATHSIG`` (Linux) and a thread that polls the campaign's pid and exits when it is
gone; on Ctrl-C or SIGTERM the pool is shut down and its workers terminated after the rows
already finished have been written.
"""
from __future__ import annotations

import itertools
import math
import os
import signal
import threading
import time
import warnings
from typing import Callable, Iterable, Sequence

from shipgnc.controllers.batched import SUPPORTED as BATCHED_CONTROLLERS
from shipgnc.controllers.batched import batch_support, batched_controller
from shipgnc.core.batch_simulator import batch_bytes_per_ship, batch_unsupported, simulate_batch_iter
from shipgnc.core.metrics import LAG_CHUNK_RUNS, summarize, summarize_many
from shipgnc.controllers.design import make_designed_controller
from shipgnc.core.scenario import parse_scenario
from shipgnc.core.simulator import simulate
from shipgnc.models.environment_plant import with_environment
from shipgnc.research.campaign_cases import Case, build_plant, run_id

BACKENDS = ("sequential", "processes", "dask")
#: ships stepped together at most. Measured on the 120 s offset-start runs (one core, 2 048 runs,
#: interleaved): 1 024 a batch is about 12 % faster a run than 512 (the per-step cost of each
#: NumPy call is shared by more ships); 2 048 gains nothing more and doubles the memory
BATCH_MAX = 1024
#: bytes a batch's arrays may take (states, commands, info and observed series of every ship;
#: :func:`shipgnc.core.batch_simulator.batch_bytes_per_ship`): long runs get smaller batches, so
#: a worker's memory does not grow with the duration of the runs (120 s runs: 1 024 ships, 1 200 s: ~200)
BATCH_MEMORY_BYTES = 256 * 2 ** 20
#: the info series the metrics row needs (heading error)
METRIC_INFO = ("psi_d",)
#: seconds a Dask scheduler address may take to answer
DASK_CONNECT_TIMEOUT_S = 5


def _row(case: Case, rid: str, result, row: dict | None = None) -> dict:
    """The campaign row of ``case``: its labels, seed, run id and the metrics ``row`` of
    ``result`` (computed here when not given)."""
    row = summarize(result) if row is None else row
    row.pop("wall_time_s", None)
    out = dict(case.labels)
    out["seed"] = case.seed
    out["run_id"] = rid
    out.update(row)
    return out


def _failure(case: Case, rid: str, exc: BaseException) -> dict:
    scenario = case.scenario.get("name") if isinstance(case.scenario, dict) else None
    plant = (case.scenario.get("ship") or {}).get("model") if isinstance(case.scenario, dict) else None
    out = dict(case.labels)
    out.update({"seed": case.seed, "run_id": rid, "scenario": scenario, "controller": case.controller,
                "plant": plant, "success": False, "status": "error",
                "message": f"{type(exc).__name__}: {exc}".splitlines()[0][:500],
                "collided": False, "arrived": False})
    return out


def _nominal_plant(scenario):
    """The scenario's nominal plant (what its controller is designed for), one object per process."""
    return build_plant(scenario.plant, {})


def run_case(case: Case) -> dict:
    """Simulate one case alone with ``simulate()``; its row (labels, seed, run_id, metrics, no wall time).

    An exception is returned as a failure row (``status = "error"``, ``message``), not raised.
    """
    rid = run_id(case)
    try:
        scenario = parse_scenario(case.scenario, "case.scenario")
        plant = with_environment(build_plant(scenario.plant, case.plant_params, scenario.current_ned_mps),
                                 scenario.environment, scenario.duration_s + scenario.simulation.control_period_s)
        # per-plant design of the scenario's nominal plant (a plant-parameter sweep keeps one
        # design, as a real controller would); the case's controller parameters win over it
        controller = make_designed_controller(case.controller, scenario, _nominal_plant(scenario),
                                              **dict(case.params))
        return _row(case, rid, simulate(scenario, controller, plant, seed=case.seed))
    except Exception as exc:  # a failing run is a row, never the end of the campaign
        return _failure(case, rid, exc)


def run_task(cases: Sequence[Case], batched: bool = True) -> list[dict]:
    """The rows of ``cases`` in order, batching what can be batched (see the module docstring)."""
    rows: list[dict | None] = [None] * len(cases)
    groups: dict[tuple, list] = {}
    for i, case in enumerate(cases):
        rid = run_id(case)
        if not batched or case.controller not in BATCHED_CONTROLLERS:
            rows[i] = run_case(case)
            continue
        try:
            scenario = parse_scenario(case.scenario, "case.scenario")
            plant = build_plant(scenario.plant, case.plant_params, scenario.current_ned_mps)
            controller = make_designed_controller(case.controller, scenario, _nominal_plant(scenario),
                                                  **dict(case.params))
        except Exception as exc:
            rows[i] = _failure(case, rid, exc)
            continue
        if batch_support(controller) or batch_unsupported(scenario):
            rows[i] = run_case(case)
            continue
        sim = scenario.simulation
        groups.setdefault((case.controller, id(plant), sim.control_period_s, sim.substeps), []).append(
            (i, case, rid, scenario, plant, controller))
    for members in groups.values():
        size = _ships_per_batch([m[3] for m in members], members[0][4])
        for start in range(0, len(members), size):
            chunk = members[start:start + size]
            for i, row in _run_batch(chunk):
                rows[i] = row
    return rows  # type: ignore[return-value]


def _ships_per_batch(scenarios, plant) -> int:
    """Ships a batch of ``scenarios`` may hold: :data:`BATCH_MAX`, fewer when their arrays would
    exceed :data:`BATCH_MEMORY_BYTES` (at least one)."""
    per_ship = max(batch_bytes_per_ship(sc, plant, len(METRIC_INFO)) for sc in scenarios)
    return max(1, min(BATCH_MAX, BATCH_MEMORY_BYTES // per_ship))


def _run_batch(chunk) -> list[tuple[int, dict]]:
    idx, cases, rids, scenarios, plants, controllers = zip(*chunk)
    seeds = [c.seed for c in cases]
    try:
        stack = batched_controller(list(controllers), list(scenarios), plants[0], seeds)
        if stack is not None:
            results = simulate_batch_iter(list(scenarios), stack, plants[0], seeds=seeds, info_keys=METRIC_INFO)
            rows = []
            # summarised LAG_CHUNK_RUNS at a time (their heading lags together) and dropped:
            # a batch's Results are never all held at once
            for start in range(0, len(idx), LAG_CHUNK_RUNS):
                stop = start + LAG_CHUNK_RUNS
                part = list(itertools.islice(results, LAG_CHUNK_RUNS))
                rows += [(i, _row(c, rid, r, m)) for i, c, rid, r, m in
                         zip(idx[start:stop], cases[start:stop], rids[start:stop], part, summarize_many(part))]
            return rows
    except Exception as exc:  # the batch as a whole failed: every run again on its own, so one bad run stays one row
        warnings.warn(f"batched run of {len(chunk)} cases failed ({type(exc).__name__}: {exc}); "
                      "running them one by one", RuntimeWarning, stacklevel=2)
    return [(i, run_case(c)) for i, c in zip(idx, cases)]


def make_tasks(cases: Iterable[Case], skip: set[str] | frozenset = frozenset(), *, batch_size: int | None = None,
               single_size: int = 1):
    """Cut ``cases`` (skipping the run ids in ``skip``) into tasks: up to ``batch_size`` (default
    :data:`BATCH_MAX`) consecutive cases of a batchable controller, ``single_size`` of any other."""
    if batch_size is None:
        batch_size = BATCH_MAX
    task: list[Case] = []
    kind = None
    for case in cases:
        if skip and run_id(case) in skip:
            continue
        k = case.controller in BATCHED_CONTROLLERS
        limit = batch_size if k else single_size
        if task and (k != kind or len(task) >= limit):
            yield task
            task = []
        task.append(case)
        kind = k
    if task:
        yield task


# --- worker processes ------------------------------------------------------------------------
def _die_with(parent_pid: int) -> None:
    """Make this worker exit when the campaign process ``parent_pid`` is gone."""
    try:  # the kernel kills us when our parent (the forkserver) dies
        import ctypes
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux
        pass

    def watch():
        while True:
            time.sleep(0.5)
            try:
                os.kill(parent_pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # the pid was reused by another user's process
                os._exit(1)

    threading.Thread(target=watch, name="shipgnc-parent-watch", daemon=True).start()
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    except ValueError:  # not the main thread (a Dask worker's event loop): nothing to ignore
        pass


def _pool_context():
    import multiprocessing as mp
    # forkserver: safe next to threads (a Dask client, tqdm's monitor), cheap with preload
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["shipgnc.research.campaign_runner"])
        return ctx
    return mp.get_context("spawn")


def start_pool_server(backend: str) -> None:
    """For the process pool: start the fork server now (it imports the simulator, about a second),
    so that it loads while this process still expands and checks the campaign; its workers are
    then forked from a warm server. Nothing for the other backends or without a fork server."""
    if backend != "processes" or _pool_context().get_start_method() != "forkserver":
        return
    from multiprocessing import forkserver
    forkserver.ensure_running()


def _process_pool(n_workers: int):
    from concurrent.futures import ProcessPoolExecutor
    return ProcessPoolExecutor(max_workers=n_workers, mp_context=_pool_context(), initializer=_die_with,
                               initargs=(os.getpid(),))


def _terminate_pool(pool) -> None:
    # the executor has no public way to stop running tasks; its worker processes are in
    # _processes, which shutdown() (or a broken pool) sets to None: take them first
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        try:
            proc.terminate()
        except (OSError, AttributeError):
            pass
    for proc in procs:
        try:
            proc.join(timeout=2)
        except (OSError, AttributeError, AssertionError):
            pass


def open_dask(address, n_workers: int, processes: bool = True):
    """(client, cluster or None): a LocalCluster for ``address`` None or "local" (its workers
    die with this process), else a client of the scheduler at ``address`` (ValueError naming
    --dask if none answers). Close both with :func:`close_dask`."""
    client, cluster = _dask_client(address, n_workers, processes)
    if cluster is not None and processes:
        client.run(_die_with, os.getpid())
    return client, cluster


def close_dask(client, cluster) -> None:
    """Close what :func:`open_dask` opened."""
    if client is not None:
        client.close()
    if cluster is not None:
        cluster.close()


def _dask_client(address, n_workers, processes):
    from distributed import Client, LocalCluster
    if address in (None, "local"):
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=processes,
                               dashboard_address=None)
        return Client(cluster), cluster
    try:
        return Client(address, timeout=DASK_CONNECT_TIMEOUT_S), None
    except Exception as exc:  # refused, timed out, or something that is not a Dask scheduler answered
        raise ValueError(f"--dask: no Dask scheduler answered at {address!r} within "
                         f"{DASK_CONNECT_TIMEOUT_S} s ({type(exc).__name__})") from None


def _execute_pool(tasks, on_rows, workers: int, batched: bool, in_flight: int) -> None:
    """The process-pool backend. A worker that dies (a crash in compiled code, the OOM killer)
    breaks the whole pool and every task in flight with it; the pool is then restarted and the
    lost cases run again one at a time, alone in the pool, so the one that kills its worker is
    found and becomes a failure row, and the others keep their results."""
    from collections import deque
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool
    pool = _process_pool(workers)
    pending: dict = {}          # future -> (task, run alone?)
    suspects: deque = deque()   # cases lost with a broken pool, to be run alone
    try:
        while True:
            if suspects:
                if not pending:
                    case = suspects.popleft()
                    pending[pool.submit(run_task, [case], batched)] = ([case], True)
            else:
                for task in tasks:
                    pending[pool.submit(run_task, task, batched)] = (task, False)
                    if len(pending) >= in_flight:
                        break
            if not pending:
                break
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = False
            for fut in done:
                task, alone = pending.pop(fut)
                try:
                    rows = fut.result()
                except BrokenProcessPool:
                    broken = True
                    if alone:   # it ran alone and its worker died: this case kills the worker
                        on_rows(task, [_failure(task[0], run_id(task[0]), RuntimeError(
                            "the worker process died while running this case alone (a crash in "
                            "compiled code or the out-of-memory killer)"))])
                    else:
                        suspects.extend(task)
                    continue
                on_rows(task, rows)
            if broken:
                for task, _alone in pending.values():   # lost with the pool
                    suspects.extend(task)
                pending.clear()
                _terminate_pool(pool)
                pool = _process_pool(workers)
    except BaseException:
        _terminate_pool(pool)
        raise
    pool.shutdown(wait=True)


def execute(tasks: Iterable[list[Case]], on_rows: Callable[[list[Case], list[dict]], None],
            backend: str = "sequential", *, workers: int = 1, dask_address=None, dask_processes: bool = True,
            client=None, batched: bool = True) -> None:
    """Run ``tasks`` on ``backend`` and hand each finished task's rows to ``on_rows(cases, rows)``:
    ``rows[i]`` is the row of ``cases[i]`` (the task's own Case objects, or one case of it run
    again alone after a worker died)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r} unknown; allowed: {', '.join(BACKENDS)}")
    if backend == "sequential":
        for task in tasks:
            on_rows(task, run_task(task, batched))
        return
    in_flight = 2 * max(1, workers)
    tasks = iter(tasks)
    if backend == "processes":
        _execute_pool(tasks, on_rows, workers, batched, in_flight)
        return
    from distributed import as_completed
    own_cluster = None
    own_client = None
    if client is None:
        own_client, own_cluster = open_dask(dask_address, workers, dask_processes)
        client = own_client
    try:
        seq = as_completed()
        of: dict = {}   # future -> its task
        for task in tasks:
            fut = client.submit(run_task, task, batched, pure=False)
            of[fut] = task
            seq.add(fut)
            if seq.count() >= in_flight:
                done = next(seq)
                on_rows(of.pop(done), done.result())
        for fut in seq:
            on_rows(of.pop(fut), fut.result())
    finally:
        close_dask(own_client, own_cluster)


def run_campaign(cases, backend: str = "sequential", *, workers: int | None = None,
                 dask_address: str | None = None, dask_processes: bool = True,
                 progress: bool = True, client=None, batched: bool = True):
    """Run ``cases`` on ``backend`` and return the DataFrame of rows in case order (in memory).

    Parameters
    ----------
    cases : iterable of Case
    backend : {"sequential", "processes", "dask"}
    workers : int, optional
        Pool size (processes) or LocalCluster workers (dask local); default: CPU count.
    dask_address : str, optional
        Scheduler address, or ``"local"`` (default) to start a LocalCluster for this call.
    dask_processes : bool
        LocalCluster with worker processes (True) or threads (False).
    progress : bool
        Show a progress bar (runs, failures, ETA).
    client : distributed.Client, optional
        An existing client to use instead of ``dask_address``.
    batched : bool
        Use the batched simulator where it applies (False: one ``simulate()`` a run).

    For campaigns that must survive a kill, use :func:`shipgnc.research.campaigns.run_to_directory`.
    """
    import pandas as pd

    from shipgnc.research.campaign_store import rows_frame
    cases = list(cases)
    if workers is not None and int(workers) < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    n_workers = int(workers or os.cpu_count() or 1)
    start_pool_server(backend)
    # where each case's row goes, by the identity of the Case objects the tasks hand back (no
    # run id to compute here: the workers compute them; one object listed twice gets both rows)
    slots: dict[int, list[int]] = {}
    for i, c in enumerate(cases):
        slots.setdefault(id(c), []).append(i)
    rows: list[dict | None] = [None] * len(cases)
    bar = ProgressBar(len(cases), backend, progress)
    t0 = time.perf_counter()

    def take(task, task_rows):
        for case, row in zip(task, task_rows):
            rows[slots[id(case)].pop()] = row
        bar.update(task_rows)
    try:
        execute(make_tasks(cases, batch_size=task_size(len(cases), n_workers, backend)), take, backend,
                workers=n_workers, dask_address=dask_address, dask_processes=dask_processes, client=client,
                batched=batched)
    finally:
        bar.close()
    frame = rows_frame(rows) if rows else pd.DataFrame()
    frame.index.name = "case"
    frame.attrs["wall_time_s"] = time.perf_counter() - t0
    frame.attrs["backend"] = backend
    return frame


def task_size(n: int, workers: int, backend: str) -> int:
    """Cases a task of a campaign of ``n`` runs: big enough to batch well, small enough that
    every worker gets some (two tasks a worker)."""
    if backend == "sequential":
        return BATCH_MAX
    return max(1, min(BATCH_MAX, math.ceil(n / (2 * workers))))


class ProgressBar:
    """tqdm bar of runs done, with the failures so far and tqdm's ETA."""

    def __init__(self, total: int, backend: str, enabled: bool, initial: int = 0):
        from tqdm import tqdm
        self.failures = 0
        self.bar = tqdm(total=total, initial=initial, desc=f"campaign ({backend})", unit="run",
                        disable=not enabled, smoothing=0.1)

    def update(self, rows: Sequence[dict]) -> None:
        """Count ``rows`` (and their failures)."""
        self.failures += sum(1 for r in rows if not r.get("success", False))
        self.bar.set_postfix(failed=self.failures, refresh=False)
        self.bar.update(len(rows))

    def close(self) -> None:
        """Close the bar."""
        self.bar.close()
