"""Campaigns: Monte Carlo runs and parameter sweeps of simulations, locally or on a Dask cluster.

The pieces (this module gathers their public names):

* :mod:`~shipgnc.research.campaign_cases` -- :class:`Case` (plain data), seeds, dotted parameter
  paths, TOML specs expanded lazily (:func:`expand_spec`, at most :data:`MAX_RUNS` runs) and
  checked case by case before the first run (:func:`validate_cases`), :func:`run_id`;
* :mod:`~shipgnc.research.campaign_runner` -- tasks, the batched simulator where it applies,
  the ``sequential`` / ``processes`` / ``dask`` backends, :func:`run_campaign` (in memory);
* :mod:`~shipgnc.research.campaign_store` -- ``DIR/results.parquet`` part files, the manifest,
  the directory lock, :func:`read_results`;
* :mod:`~shipgnc.research.campaign_summary` -- outcome rates with Wilson intervals and metric
  distributions.

:func:`run_to_directory` is the durable campaign of ``shipgnc campaign SPEC --out DIR``: the
rows go to disk in chunks as runs finish, ``resume=True`` runs only what is missing, and the
rows are the same whichever backend, number of workers or interruptions produced them.
Parameter paths are dotted: ``scenario.initial.heading_deg``, ``scenario.initial.position_m.1``
(list index), ``controller.delta_m``, ``plant.params.K_per_s`` (a nested plant dataclass field).
"""
from __future__ import annotations

import time
from pathlib import Path

from shipgnc.core.simulator import package_versions
from shipgnc.research.campaign_cases import (MAX_RUNS, CampaignSpec, Case, build_plant, distribution, expand_spec,
                                             iter_seeds, load_spec, make_case, monte_carlo_cases, run_id,
                                             scenario_mapping, set_path, spawn_seeds, sweep_cases, validate_cases)
from shipgnc.research.campaign_runner import (BACKENDS, BATCH_MAX, ProgressBar, close_dask, execute, make_tasks,
                                              open_dask, run_campaign, run_case, run_task, start_pool_server,
                                              task_size)
from shipgnc.research.campaign_store import ResultStore, StoreError, read_results
from shipgnc.research.campaign_summary import distribution_table, outcomes, summarize_campaign, wilson_interval

__all__ = ["MAX_RUNS", "BACKENDS", "BATCH_MAX", "CampaignSpec", "Case", "ResultStore", "StoreError",
           "build_plant", "distribution", "distribution_table", "expand_spec", "iter_seeds", "load_spec",
           "make_case", "monte_carlo_cases", "outcomes", "read_results", "run_campaign", "run_case", "run_id",
           "run_task", "run_to_directory", "scenario_mapping", "set_path", "spawn_seeds", "summarize_campaign",
           "sweep_cases", "validate_cases", "wilson_interval", "execute", "make_tasks", "ProgressBar"]


def run_to_directory(cases, out, spec_text: str, *, backend: str = "sequential", workers: int = 1,
                     dask_address: str | None = None, dask_processes: bool = True, resume: bool = False,
                     progress: bool = True, batched: bool = True, chunk_rows: int = 2000,
                     flush_s: float = 10.0, client=None, source: str = "<campaign>") -> dict:
    """Run a campaign into ``out`` durably (see the module docstring); returns counts.

    Parameters
    ----------
    cases : iterable of Case with ``len``
        E.g. a :class:`CampaignSpec`; iterated twice (checked, then run), never held whole.
    out : path
        Campaign directory: ``results.parquet/``, ``manifest.json``, ``.lock``.
    spec_text : str
        The spec (stored in the manifest; ``resume`` requires the same text).
    backend, workers, dask_address, dask_processes, client
        As for :func:`run_campaign`.
    resume : bool
        Continue the campaign in ``out``: runs whose ``run_id`` is stored are skipped.
    progress : bool
        Progress bar (runs done, failures, ETA).
    batched : bool
        Use the batched simulator where it applies.
    chunk_rows, flush_s : int, float
        A part is written every ``chunk_rows`` rows or ``flush_s`` seconds, whichever first.
    source : str
        Named in validation errors (the spec's path).

    Returns
    -------
    dict
        ``runs`` (in the spec), ``skipped`` (already stored), ``ran``, ``failed`` (this call),
        ``out``, ``wall_time_s``.
    """
    if int(workers) < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    t0 = time.perf_counter()
    start_pool_server(backend)            # the pool's fork server loads while the spec is checked
    ids = validate_cases(cases, source)   # everything checked before anything is written or run
    store = ResultStore(out, spec_text, resume=resume, n_runs=len(ids), versions=package_versions(), run_ids=ids)
    own_dask = (None, None)
    if backend == "dask" and client is None:   # connected before DIR is touched: a bad address writes nothing
        own_dask = open_dask(dask_address, int(workers), dask_processes)
        client = own_dask[0]
    try:
        with store:
            done = store.finished_ids() & set(ids)
            buffer: list[dict] = []
            state = {"flushed": time.monotonic(), "ran": 0}
            bar = ProgressBar(len(ids), backend, progress, initial=len(done))

            def flush():
                if buffer:
                    store.append(buffer)
                    buffer.clear()
                state["flushed"] = time.monotonic()

            def take(task, rows):
                buffer.extend(rows)
                state["ran"] += len(rows)
                bar.update(rows)
                if len(buffer) >= chunk_rows or time.monotonic() - state["flushed"] >= flush_s:
                    flush()
            remaining = len(ids) - len(done)
            size = task_size(remaining, int(workers), backend)
            try:
                execute(make_tasks(cases, skip=done, batch_size=size), take, backend, workers=int(workers),
                        dask_address=dask_address, dask_processes=dask_processes, client=client, batched=batched)
            finally:
                flush()   # the runs finished so far, also on Ctrl-C / SIGTERM
                bar.close()
    finally:
        close_dask(*own_dask)
    return {"runs": len(ids), "skipped": len(done), "ran": state["ran"], "failed": bar.failures,
            "out": str(Path(out)), "wall_time_s": time.perf_counter() - t0}
