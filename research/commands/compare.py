"""``shipgnc compare SCENARIO[,SCENARIO...] --controllers A,B,... [--json] [--out DIR]``.

Runs every controller on the identical scenario (same plant, limits, seed and metrics), prints
one table a scenario (the metrics of :func:`shipgnc.core.metrics.summarize` plus the solve-time
figures) and a summary over scenarios, and with ``--out`` writes overlay plots (trajectory,
heading, rudder, cross-track error), the tables as Markdown and CSV and each run's time series
(``series_SCENARIO_CONTROLLER.csv``); ``--animate FILE`` draws the runs together as a GIF/MP4. All input is validated
before anything runs; outputs are written into a temporary folder and moved in at the end, so
bad input or a crash leaves nothing half-written.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from shipgnc.research.animation import animate, check_animation_path
from shipgnc.research.commands import out_arg, seed_arg
from shipgnc.research.output import OutputDir, safe_stem
from shipgnc.research.compare import COLUMNS, compare as run_comparison, plot_overlay, summary_table, table

DEFAULT_CONTROLLERS = "vf-smc,los-smc,ilos-smc,nmpc,ltv-mpc"


def register(sub) -> None:
    p = sub.add_parser("compare", help="run several controllers on identical scenarios; tables and overlay plots")
    p.add_argument("scenarios", help="comma-separated built-in scenario names or .toml paths")
    p.add_argument("--controllers", default=DEFAULT_CONTROLLERS,
                   help=f"comma-separated controller names (default {DEFAULT_CONTROLLERS})")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object (tables and summary)")
    p.add_argument("--out", default=None, type=out_arg, help="write tables (Markdown + CSV) and overlay plots here")
    p.add_argument("--animate", default=None, metavar="FILE",
                   help="animate every controller's run together (.gif or .mp4); with several "
                        "scenarios, one file each: FILE's stem + _SCENARIO")
    p.add_argument("--duration", type=float, default=None, help="override every scenario's duration (s)")
    p.add_argument("--seed", type=seed_arg, default=0)
    p.set_defaults(func=compare_command)


def _split(text: str, what: str) -> list[str]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise ValueError(f"{what}: expected a comma-separated list, got {text!r}")
    if len(set(items)) != len(items):
        raise ValueError(f"{what}: duplicate entries in {text!r}")
    return items


def prepare(args):
    """(scenarios, controller names) from the arguments; raises ValueError on bad input."""
    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.core.registry import controller_names
    from shipgnc.core.scenario import load_scenario
    names = _split(args.controllers, "--controllers")
    unknown = [n for n in names if n not in controller_names()]
    if unknown:
        raise ValueError(f"--controllers: {', '.join(map(repr, unknown))} unknown; "
                         f"allowed: {', '.join(controller_names())}")
    if args.duration is not None and not (math.isfinite(args.duration) and 0.0 < args.duration <= 7200.0):
        raise ValueError(f"--duration: must be in (0, 7200] s, got {args.duration!r}")
    scenarios = [load_scenario(ref) for ref in _split(args.scenarios, "SCENARIO")]
    if len({safe_stem(s.name) for s in scenarios}) != len(scenarios):
        raise ValueError("SCENARIO: two scenarios share a name; tables and files would collide")
    for sc in scenarios:  # every controller's parameters checked before the first run
        for name in names:
            make_designed_controller(name, sc)
    return scenarios, names


def _write(out: OutputDir, scenarios, all_results, tables, summary) -> list[Path]:
    from shipgnc.core.result import atomic_write_text
    with out.staging() as stage:
        for sc in scenarios:
            df = tables[sc.name]
            stem = safe_stem("compare", sc.name)
            atomic_write_text(stage.path(stem, suffix=".md"),
                              f"# {sc.name}\n\n" + df.to_markdown(index=False, floatfmt=".4g") + "\n")
            atomic_write_text(stage.path(stem, suffix=".csv"), df.to_csv(index=False, float_format="%.9g"))
            for res in all_results[sc.name]:  # each run's time series, failed runs included
                atomic_write_text(stage.path("series", sc.name, str(res.metadata.get("controller")), suffix=".csv"),
                                  res.to_pandas().to_csv(float_format="%.9g"))
            drawable = [r for r in all_results[sc.name] if r.success]  # a failed run is never drawn
            if drawable:
                plot_overlay(sc, drawable, stage.path(stem, "overlay"))
        atomic_write_text(stage.path("compare_summary", suffix=".md"),
                          "# summary\n\n" + summary.to_markdown(index=False, floatfmt=".4g") + "\n")
        atomic_write_text(stage.path("compare_summary", suffix=".csv"),
                          summary.to_csv(index=False, float_format="%.9g"))
    return stage.written


def compare_command(args) -> int:
    """Handler of ``shipgnc compare``: every controller on each scenario, one table each."""
    from shipgnc.core.result import jsonable
    out = OutputDir(args.out, command="compare").check() if args.out else None
    movie = check_animation_path(args.animate) if getattr(args, "animate", None) else None
    scenarios, controllers = prepare(args)
    all_results, all_rows, tables = {}, {}, {}
    for sc in scenarios:
        results, rows = run_comparison(sc, controllers, seed=args.seed, duration_s=args.duration)
        all_results[sc.name], all_rows[sc.name], tables[sc.name] = results, rows, table(rows)
    summary = summary_table(all_rows)
    written = _write(out, scenarios, all_results, tables, summary) if args.out else []
    if movie is not None:
        for sc in scenarios:
            drawable = [r for r in all_results[sc.name] if r.success]  # a failed run is never drawn
            target = movie if len(scenarios) == 1 else movie.with_name(f"{movie.stem}_{safe_stem(sc.name)}{movie.suffix}")
            if drawable:
                written.append(animate(sc, drawable, target))
    if args.json:
        payload = {"scenarios": {name: [{c: r.get(c) for c in COLUMNS} for r in rows] for name, rows in all_rows.items()},
                   "summary": summary.to_dict(orient="records"), "controllers": controllers,
                   "written": [str(p) for p in written]}
        print(json.dumps(jsonable(payload), allow_nan=False))
    else:
        import pandas as pd
        with pd.option_context("display.max_columns", None, "display.width", 250):
            for sc in scenarios:
                print(f"\n== {sc.name} ==")
                print(tables[sc.name].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
            print("\n== summary ==")
            print(summary.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
        for p in written:
            print(f"wrote {p}")
    failed = [(n, r["controller"]) for n, rows in all_rows.items() for r in rows if not r["success"]]
    for name, ctrl in failed:
        print(f"shipgnc compare: {ctrl} on {name} failed", file=sys.stderr)
    return 1 if failed else 0
