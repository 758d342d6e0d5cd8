"""``shipgnc campaign SPEC.toml [--out DIR [--resume]] [--workers N | --dask ADDRESS|local [--threads]] [--json]``.

Expands and checks the whole spec (format in docs/CAMPAIGNS.md) before the first run, then runs
it sequentially, on a local process pool (``--workers N``, N > 1) or on a Dask cluster (``--dask
local`` starts a LocalCluster, any other value is a scheduler address). With ``--out DIR`` the
runs go to ``DIR/results.parquet`` in chunks as they finish (:func:`shipgnc.research.campaigns.run_to_directory`);
``--resume`` continues a campaign that was stopped. Prints a grouped summary as Markdown, or one
JSON object with ``--json``. Every bad option or spec value exits with status 2 and one line.
"""
from __future__ import annotations

import json
import os
import tomllib
import warnings
from pathlib import Path

from shipgnc.research.commands import out_arg

MAX_WORKERS = 1024
#: workers a CPU for a pool on this machine (ours: a run is CPU-bound, a few extra hide start-up)
LOCAL_WORKERS_PER_CPU = 4


def register(sub) -> None:
    p = sub.add_parser("campaign", help="run a Monte Carlo / parameter-sweep campaign from a TOML spec")
    p.add_argument("spec", help="campaign spec (.toml)")
    p.add_argument("--out", default=None, type=out_arg, metavar="DIR",
                   help="campaign directory: results.parquet (appended as runs finish) and manifest.json")
    p.add_argument("--resume", action="store_true", help="continue the campaign in --out DIR (same spec)")
    p.add_argument("--dask", default=None, metavar="ADDRESS|local",
                   help="run on a Dask cluster: a scheduler address or 'local' for a LocalCluster")
    p.add_argument("--workers", type=int, default=1,
                   help="process-pool size (or LocalCluster workers with --dask local); 1 = sequential")
    p.add_argument("--threads", action="store_true", help="with --dask local: worker threads, not processes")
    p.add_argument("--no-batch", action="store_true",
                   help="one simulate() a run, never the batched simulator (for comparison)")
    p.add_argument("--flush-rows", type=int, default=2000, metavar="N",
                   help="with --out: write a results part every N finished runs (or every 10 s)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def local_worker_limit() -> int:
    """Most workers of a pool on this machine (process pool or ``--dask local``): more processes
    than this only queue for the CPUs (1 024 LocalCluster workers on 2 cores did not start in 3
    minutes)."""
    return max(8, LOCAL_WORKERS_PER_CPU * (os.cpu_count() or 1))


def _check_args(args) -> None:
    from shipgnc.research.cli import UsageError
    if not 1 <= args.workers <= MAX_WORKERS:
        raise UsageError(f"--workers: expected an integer in [1, {MAX_WORKERS}], got {args.workers}")
    local = local_worker_limit()
    if args.dask in (None, "local") and args.workers > local:
        raise UsageError(f"--workers: at most {local} for a pool on this machine ({LOCAL_WORKERS_PER_CPU} a CPU, "
                         f"{os.cpu_count() or 1} CPUs), got {args.workers}; a cluster: --dask ADDRESS")
    if args.threads and args.dask is None:
        raise UsageError("--threads: only with --dask local (the process pool has no thread mode)")
    if args.threads and args.dask not in ("local",):
        raise UsageError("--threads: only with --dask local (a remote cluster's workers are its own)")
    if not 1 <= args.flush_rows <= 10**7:
        raise UsageError(f"--flush-rows: expected an integer in [1, 10000000], got {args.flush_rows}")
    if args.resume and not args.out:
        raise UsageError("--resume: needs --out DIR (the campaign to continue)")
    if args.out and Path(args.out).suffix.lower() in (".csv", ".parquet", ".json"):
        raise UsageError(f"--out: expected a directory, got a file name {args.out!r} "
                         "(results go to DIR/results.parquet)")
    if args.dask is not None and not args.dask.strip():
        raise UsageError("--dask: expected a scheduler address (tcp://host:8786) or 'local'")


def run(args) -> int:
    from shipgnc.core.result import jsonable, read_text_file
    from shipgnc.research.campaign_store import manifest_notes, read_manifest
    from shipgnc.research.campaigns import (expand_spec, read_results, run_campaign, run_to_directory,
                                            summarize_campaign)
    _check_args(args)
    spec_path = Path(args.spec)
    text = read_text_file(spec_path, "campaign spec")
    cases = expand_spec(text, str(spec_path))
    backend = "dask" if args.dask is not None else ("processes" if args.workers > 1 else "sequential")
    workers = args.workers if args.workers > 1 or args.dask else 1
    if args.dask == "local" and args.workers == 1:
        workers = min(2, os.cpu_count() or 1)
    progress = not (args.no_progress or args.json)
    sweep = list(tomllib.loads(text).get("sweep", {}))
    if args.out:
        counts = run_to_directory(cases, args.out, text, backend=backend, workers=workers, dask_address=args.dask,
                                  dask_processes=not args.threads, resume=args.resume, progress=progress,
                                  batched=not args.no_batch, chunk_rows=args.flush_rows, source=str(spec_path))
        frame = read_results(args.out)
        # the checks of `shipgnc summarize`: a manifest to trust, no more runs than it holds
        for note in manifest_notes(args.out, read_manifest(args.out), frame):
            warnings.warn(note, UserWarning, stacklevel=1)
        wall = counts["wall_time_s"]
    else:
        from shipgnc.research.campaigns import validate_cases
        validate_cases(cases, str(spec_path))
        frame = run_campaign(cases, backend, workers=workers, dask_address=args.dask,
                             dask_processes=not args.threads, progress=progress, batched=not args.no_batch)
        counts = {"runs": len(frame), "skipped": 0, "ran": len(frame),
                  "failed": int((~frame["success"].astype(bool)).sum()) if len(frame) else 0, "out": None}
        wall = frame.attrs["wall_time_s"]
    summary = summarize_campaign(frame, [k for k in sweep if k in frame])
    if args.json:
        print(json.dumps(jsonable({**{k: v for k, v in counts.items() if k != "wall_time_s"}, "backend": backend,
                                   "summary": summary.to_dict(orient="records")}), allow_nan=False))
    else:
        done = f", {counts['skipped']} already done" if counts["skipped"] else ""
        print(f"{counts['runs']} runs ({backend}, {counts['ran']} ran in {wall:.1f} s{done}, "
              f"{counts['failed']} failed)" + (f"; results in {args.out}" if args.out else "") + "\n")
        print(summary.to_markdown(index=False, floatfmt=".4g"))
    return 0
