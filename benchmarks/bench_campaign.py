"""Campaign throughput and memory: batched against one run a task, two cores, 10k vs 100k runs.

1. **One core.** The same Monte Carlo cases (``offset-start``, 120 s, tanker-model, ``vf-smc``,
   initial heading and offset drawn) as full campaign rows (scenario parsed, plant and controller
   built, simulated, metrics): one ``simulate()`` a run (:func:`run_case`, the sequential
   single-run loop) against :func:`run_task`, which steps them together with the batched
   simulator. CPU time of this process, in interleaved rounds (single runs, then a batch, four
   times), so the ratio is measured in one run and little affected by other jobs or by the
   speed of a virtual machine changing while it runs. Today's single run is the fused closed
   loop (:mod:`shipgnc.core.fused_loop`, built before timing). A second row runs the same rows
   with the single run as issue 11 measured it (:func:`issue_time_run_case`: the loop and speed
   stage of that time, from bench_simulation): the issue's own figures (2 700 runs a minute
   sequential, a prototype about 17x faster) were taken against it, and the target is read
   against it (ours: the same reference as the single-run target's 2x; against today's fused
   single run, 15x would be about 60x the issue's loop, beyond the ceiling below). The batched row is
   split into its stepping loop (the CPU time inside ``simulate_batch_iter``, which steps the
   whole batch in the call) and the rest: the per-run work that any loop must do for a campaign
   row (parse, design, the twin's first-step check, Results, metrics, the row). The sequential
   run over that rest is the ratio a batched simulator could reach if its simulation cost
   nothing.
2. **Two cores.** ``run_campaign(..., "processes", workers=2)``: wall time including the pool's
   start-up, as runs per minute, and the rows checked equal to the one-core batched rows. The
   target is read on a campaign of 49 152 runs, about a minute at the target rate: runs a minute
   over a minute, the fork server's start and each new worker's first task (it faults in its
   memory: 0.1-1.5 s on this virtual machine) included once, as a campaign pays them. A campaign
   of 8 192 runs (about 10 s, where that start is a tenth of the time) is shown beside it.
3. **Memory.** ``run_to_directory`` streaming a spec of 10 000 and of 100 000 short runs (10 s,
   nomoto plant) to Parquet, each in a fresh process; its peak resident set (VmHWM).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

MEMORY_SPEC = """
name = "memory"
controller = "vf-smc"
seed = 3
[scenario]
name = "short"
duration_s = 10.0
[scenario.ship]
model = "nomoto"
[scenario.initial]
position_m = [0.0, -3.0]
heading_deg = 0.0
speed_mps = 0.5
[scenario.path]
waypoints_m = [[0.0, 0.0], [60.0, 0.0]]
speed_mps = 0.5
[monte_carlo]
runs = RUNS
"scenario.initial.heading_deg" = {uniform = [-20.0, 20.0]}
"""


def _cases(n: int):
    from shipgnc.research.campaigns import distribution, monte_carlo_cases, scenario_mapping
    draws = {"scenario.initial.heading_deg": distribution({"uniform": [-20.0, 20.0]}),
             "scenario.initial.position_m.1": distribution({"uniform": [-10.0, 10.0]})}
    return monte_carlo_cases(scenario_mapping("offset-start"), "vf-smc", n, draws, root_seed=2026)


def issue_time_run_case(case) -> dict:
    """:func:`~shipgnc.research.campaign_runner.run_case` with the single run of issue-11 time
    (``previous_simulate``, ``to_issue_time`` and ``issue_time_observe`` of bench_simulation);
    parsing, design and metrics are today's, so it understates that time's cost."""
    from shipgnc.benchmarks.bench_simulation import issue_time_observe, previous_simulate, to_issue_time
    from shipgnc.core.scenario import parse_scenario
    from shipgnc.research import campaign_runner as cr
    scenario = parse_scenario(case.scenario, "case.scenario")
    plant = cr.build_plant(scenario.plant, case.plant_params, scenario.current_ned_mps)
    controller = cr.make_designed_controller(case.controller, scenario, cr._nominal_plant(scenario),
                                             **dict(case.params))
    to_issue_time(controller)
    return cr._row(case, cr.run_id(case), previous_simulate(scenario, controller, plant, seed=case.seed,
                                                            observe=issue_time_observe(plant)))


def _build_lane_step(case) -> None:
    """Build (or load) the lane step of the cases' plant and the batched vf-smc kernel now, as a
    long campaign would after its first LANES_AFTER_STEPS (KERNEL_AFTER_STEPS) ship-steps, so the
    timed batches run the campaign's steady state."""
    from shipgnc.controllers.batched_kernel import kernel
    from shipgnc.core.compiled_step import step_for
    from shipgnc.core.scenario import parse_scenario
    from shipgnc.research.campaign_runner import _nominal_plant
    kernel(build=True)
    scenario = parse_scenario(case.scenario)
    step_for(_nominal_plant(scenario), scenario.simulation.control_period_s,
             scenario.simulation.substeps).batch_function(1, 0, True)


def _build_fused(case) -> None:
    """Build (or load) the compiled closed-loop twin of the cases' designed controller
    (:mod:`shipgnc.core.fused_loop`), as a long sequential campaign would after its first
    ``COMPILE_AFTER_STEPS`` steps: the sequential rows then time what ``run_case`` does in its
    steady state."""
    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.core.scenario import parse_scenario
    from shipgnc.core.simulator import simulate
    from shipgnc.research.campaign_runner import _nominal_plant
    scenario = parse_scenario(case.scenario)
    plant = _nominal_plant(scenario)
    simulate(scenario, make_designed_controller(case.controller, scenario, plant, **dict(case.params)), plant,
             compile_step=True, duration_s=1.0)


def _peak_rss_mb() -> float:
    """This process's peak resident set (MB): VmHWM on Linux. Not ``ru_maxrss``, which Linux keeps
    across execve, so a child started from a large process reports its parent's peak (this bench
    reported the bench process's own 400-540 MB that way until it was found)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return float(line.split()[1]) / 1024
    except OSError:
        pass
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory_child(runs: int) -> None:
    """Run the memory spec with ``runs`` runs into a temporary directory; print JSON with the peak RSS."""
    from shipgnc.research.campaigns import expand_spec, run_to_directory
    text = MEMORY_SPEC.replace("RUNS", str(runs))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        counts = run_to_directory(expand_spec(text), os.path.join(tmp, "c"), text, progress=False)
        wall = time.perf_counter() - t0
    print(json.dumps({"runs": counts["ran"], "failed": counts["failed"], "wall_s": wall,
                      "maxrss_mb": _peak_rss_mb()}))


def _memory(runs: int) -> dict:
    code = f"from shipgnc.benchmarks.bench_campaign import memory_child; memory_child({runs})"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _same_rows(a, b, tol=1e-9) -> bool:
    import numpy as np
    if list(a.columns) != list(b.columns) or len(a) != len(b):
        return False
    for col in a.columns:
        x, y = a[col].to_numpy(), b[col].to_numpy()
        if x.dtype.kind == "f":
            if not np.allclose(x, y, rtol=tol, atol=tol, equal_nan=True):
                return False
        elif col != "metric_notes" and not (x == y).all():
            return False
    return True


def main(quick: bool = False) -> str:
    import pandas as pd

    from shipgnc.research.campaign_store import rows_frame
    from shipgnc.research.campaigns import BATCH_MAX, run_campaign, run_case, run_task
    # the batch a campaign steps (BATCH_MAX ships; the pool's 8 192 runs are 8 tasks of that size)
    n_seq, n_batch, n_short, n_pool = (8, 256, 512, 1024) if quick else (40, BATCH_MAX, 8192, 48 * BATCH_MAX)
    cases = _cases(max(2 * n_batch, n_pool))
    # warm up both paths on other cases of the same sizes: the compiled steps (cached on disk)
    # are loaded, the designs read, before anything is timed
    run_task(cases[n_batch:2 * n_batch])
    _build_fused(cases[-1])
    run_case(cases[-1])
    issue_time_run_case(cases[-2])
    _build_lane_step(cases[0])
    # interleaved rounds: a round of single runs, then a batch, so that a change in the speed of
    # this (shared, virtual) machine, which comes and goes over tens of seconds, hits both paths
    rounds = 2 if quick else 4
    per_round = n_seq // rounds
    single, batched, c_seq, c_batch, c_issue, issue = [], None, 0.0, 0.0, 0.0, []
    # the batched stepping loop's own CPU time (simulate_batch_iter steps the whole batch in the
    # call; Results are assembled later), to split a batched run into the simulation and the
    # work a run needs whichever loop runs it (parsing, design, metrics, the row)
    from shipgnc.research import campaign_runner
    stepping = [0.0]
    untimed = campaign_runner.simulate_batch_iter

    def timed_iter(*args, **kwargs):
        t_in = time.process_time()
        try:
            return untimed(*args, **kwargs)
        finally:
            stepping[0] += time.process_time() - t_in
    campaign_runner.simulate_batch_iter = timed_iter
    try:
        for r in range(rounds):
            t0 = time.process_time()
            single += [run_case(c) for c in cases[r * per_round:(r + 1) * per_round]]
            c_seq += time.process_time() - t0
            t0 = time.process_time()
            issue += [issue_time_run_case(c) for c in cases[r * per_round:(r + 1) * per_round]]
            c_issue += time.process_time() - t0
            t0 = time.process_time()
            batched = run_task(cases[:n_batch])
            c_batch += time.process_time() - t0
    finally:
        campaign_runner.simulate_batch_iter = untimed
    n_seq = len(single)
    t_seq, t_batch, t_issue = c_seq / n_seq, c_batch / (rounds * n_batch), c_issue / n_seq
    t_step = stepping[0] / (rounds * n_batch)
    t_rest = t_batch - t_step
    close = _same_rows(rows_frame(single), rows_frame(batched[:n_seq]))
    issue_close = _same_rows(rows_frame(single), rows_frame(issue))
    t0 = time.perf_counter()
    short = run_campaign(cases[:n_short], "processes", workers=2, progress=False)
    t_short = time.perf_counter() - t0
    t0 = time.perf_counter()
    pooled = run_campaign(cases[:n_pool], "processes", workers=2, progress=False)
    t_pool = time.perf_counter() - t0
    same = all(_same_rows(frame.iloc[:n_batch].reset_index(drop=True),
                          rows_frame(batched).reindex(columns=frame.columns), tol=0.0) for frame in (short, pooled))
    ratio = t_seq / t_batch
    rate = n_pool / t_pool * 60
    issue_ratio = t_issue / t_batch
    rows = [{"variant": "sequential single-run loop today (run_case: simulate(), fused closed loop), 1 core",
             "runs": n_seq, "per run (ms)": 1e3 * t_seq, "runs/min": 60 / t_seq, "vs sequential": 1.0,
             "target": "", "rows": "reference"},
            {"variant": "issue-time sequential loop (issue_time_run_case), 1 core: the issue's reference",
             "runs": n_seq, "per run (ms)": 1e3 * t_issue, "runs/min": 60 / t_issue, "vs sequential": t_seq / t_issue,
             "target": f"batched: {issue_ratio:.1f}x this row", "rows": "equal to 1e-9" if issue_close else "DIFFER"},
            {"variant": f"batched (run_task, {n_batch} ships), 1 core", "runs": rounds * n_batch,
             "per run (ms)": 1e3 * t_batch, "runs/min": 60 / t_batch, "vs sequential": ratio,
             "target": f">= 15x the issue-time loop: {issue_ratio:.1f}x, {'met' if issue_ratio >= 15 else 'MISSED'}",
             "rows": "equal to 1e-9" if close else "DIFFER"},
            {"variant": "  of which the batched stepping loop (simulate_batch_iter: 1 200 closed-loop steps)",
             "runs": rounds * n_batch, "per run (ms)": 1e3 * t_step, "runs/min": "",
             "vs sequential": "", "target": "", "rows": ""},
            {"variant": "  of which the rest (parse, design, twin check, Results, metrics, rows)",
             "runs": rounds * n_batch, "per run (ms)": 1e3 * t_rest, "runs/min": 60 / t_rest,
             "vs sequential": t_seq / t_rest,
             "target": f"ceiling with a free simulation: {t_seq / t_rest:.1f}x", "rows": ""},
            {"variant": f"batched, process pool (2 workers), a {t_short:.0f} s campaign, wall time incl. start-up",
             "runs": n_short, "per run (ms)": 1e3 * t_short / n_short, "runs/min": n_short / t_short * 60,
             "vs sequential": t_seq * n_short / t_short, "target": "(for reference)",
             "rows": "identical to 1 core" if same else "DIFFER"},
            {"variant": f"batched, process pool (2 workers), a {t_pool:.0f} s campaign, wall time incl. start-up",
             "runs": n_pool, "per run (ms)": 1e3 * t_pool / n_pool, "runs/min": rate,
             "vs sequential": t_seq * n_pool / t_pool,
             "target": f">= 50 000 runs/min: {'met' if rate >= 50000 else 'MISSED'}",
             "rows": "identical to 1 core" if same else "DIFFER"}]
    table = pd.DataFrame(rows).to_markdown(index=False, floatfmt=",.3g")
    sizes = (2000, 20000) if quick else (10000, 100000)
    mem = [_memory(n) for n in sizes]
    mem_rows = [{"runs streamed to Parquet": m["runs"], "failed": m["failed"], "wall (s)": m["wall_s"],
                 "runs/min": m["runs"] / m["wall_s"] * 60, "peak RSS (MB)": m["maxrss_mb"]} for m in mem]
    growth = mem[1]["maxrss_mb"] / mem[0]["maxrss_mb"]
    return (table + "\n\n" + pd.DataFrame(mem_rows).to_markdown(index=False, floatfmt=",.4g") +
            f"\n\nPeak RSS {sizes[1] // sizes[0]}x the runs: x{growth:.2f} ({'flat' if growth < 1.25 else 'GROWS'}). "
            f"120 s offset-start per run in the first table (metrics included); 10 s runs, sequential, in the second. "
            f"{os.cpu_count()} CPU(s), load average {os.getloadavg()[0]:.1f} at the end; one-core rows are CPU time "
            "of this process, the pool row wall time.")


if __name__ == "__main__":
    print(main())
