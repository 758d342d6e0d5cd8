"""``shipgnc compare SCENARIO[,SCENARIO...] --controllers A,B,... [--json] [--out DIR]``.

Runs every controller on the identical scenario (same plant, limits, seed and metrics), prints
one table a scenario (the metrics of :func:`research.metrics.summarize` plus the solve-time
figures) and a summary over scenarios, and with ``--out`` writes overlay plots (trajectory,
heading, rudder, cross-track error) and the tables as Markdown and CSV. All input is validated
before anything runs; outputs are written into a temporary folder and moved in at the end, so
bad input or a crash leaves nothing half-written.
"""
from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

DEFAULT_CONTROLLERS = "vf-smc,los-smc,ilos-smc,nmpc,ltv-mpc"
#: table columns (metric keys of summarize), in order
COLUMNS = ("controller", "status", "collided", "min_clearance_m", "max_abs_cross_track_m",
           "final_abs_cross_track_m", "rms_cross_track_m", "convergence_time_s", "overshoot_m",
           "max_abs_rudder_deg", "max_abs_rudder_rate_deg_s", "rudder_total_variation_deg",
           "heading_rms_error_deg", "solve_time_median_ms", "solve_time_p95_ms", "solve_time_max_ms",
           "solve_failures", "sim_time_s", "wall_time_s")
SUMMARY_COLUMNS = ("controller", "runs", "collisions", "arrived", "failed_runs", "mean_rms_cross_track_m",
                   "worst_min_clearance_m", "max_abs_rudder_deg", "solve_time_median_ms",
                   "solve_time_p95_ms", "solve_failures")


def register(sub) -> None:
    p = sub.add_parser("compare", help="run several controllers on identical scenarios; tables and overlay plots")
    p.add_argument("scenarios", help="comma-separated built-in scenario names or .toml paths")
    p.add_argument("--controllers", default=DEFAULT_CONTROLLERS,
                   help=f"comma-separated controller names (default {DEFAULT_CONTROLLERS})")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object (tables and summary)")
    p.add_argument("--out", default=None, help="write tables (Markdown + CSV) and overlay plots here")
    p.add_argument("--duration", type=float, default=None, help="override every scenario's duration (s)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=compare)


def _split(text: str, what: str) -> list[str]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise ValueError(f"{what}: expected a comma-separated list, got {text!r}")
    if len(set(items)) != len(items):
        raise ValueError(f"{what}: duplicate entries in {text!r}")
    return items


def prepare(args):
    """(scenarios, controller names) from the arguments; raises ValueError on bad input."""
    from research.registry import controller_names
    from research.scenario import load_scenario
    names = _split(args.controllers, "--controllers")
    unknown = [n for n in names if n not in controller_names()]
    if unknown:
        raise ValueError(f"--controllers: {', '.join(map(repr, unknown))} unknown; "
                         f"allowed: {', '.join(controller_names())}")
    if args.duration is not None and not (math.isfinite(args.duration) and 0.0 < args.duration <= 7200.0):
        raise ValueError(f"--duration: must be in (0, 7200] s, got {args.duration!r}")
    scenarios = [load_scenario(ref) for ref in _split(args.scenarios, "SCENARIO")]
    if len({s.name for s in scenarios}) != len(scenarios):
        raise ValueError("SCENARIO: two scenarios share a name; tables and files would collide")
    return scenarios, names


def run_comparison(scenario, controllers, *, seed: int = 0, duration_s: float | None = None):
    """Simulate each controller on ``scenario``: (list of Result, list of metric rows)."""
    from research.metrics import summarize
    from research.registry import make_controller
    from research.simulator import simulate
    results, rows = [], []
    for name in controllers:
        result = simulate(scenario, make_controller(name, scenario), seed=seed, duration_s=duration_s)
        results.append(result)
        metrics = summarize(result)
        metrics["controller"] = name
        rows.append(metrics)
    return results, rows


def table(rows):
    """DataFrame of the comparison columns (missing metrics as NaN)."""
    import pandas as pd
    return pd.DataFrame([{c: r.get(c, float("nan")) for c in COLUMNS} for r in rows], columns=list(COLUMNS))


def summary_table(all_rows: dict):
    """One row a controller over every scenario."""
    import numpy as np
    import pandas as pd
    by_ctrl: dict[str, list] = {}
    for rows in all_rows.values():
        for r in rows:
            by_ctrl.setdefault(r["controller"], []).append(r)
    out = []
    for name, rows in by_ctrl.items():
        clear = [r["min_clearance_m"] for r in rows if r.get("min_clearance_m") is not None]
        med = [r["solve_time_median_ms"] for r in rows if "solve_time_median_ms" in r]
        p95 = [r["solve_time_p95_ms"] for r in rows if "solve_time_p95_ms" in r]
        out.append({"controller": name, "runs": len(rows), "collisions": sum(bool(r["collided"]) for r in rows),
                    "arrived": sum(bool(r["arrived"]) for r in rows),
                    "failed_runs": sum(not r["success"] for r in rows),
                    "mean_rms_cross_track_m": float(np.mean([r["rms_cross_track_m"] for r in rows])),
                    "worst_min_clearance_m": float(min(clear)) if clear else float("nan"),
                    "max_abs_rudder_deg": float(max(r["max_abs_rudder_deg"] for r in rows)),
                    "solve_time_median_ms": float(np.median(med)) if med else float("nan"),
                    "solve_time_p95_ms": float(max(p95)) if p95 else float("nan"),
                    "solve_failures": (int(sum(r["solve_failures"] for r in rows if "solve_failures" in r))
                                       if med else float("nan"))})
    return pd.DataFrame(out, columns=list(SUMMARY_COLUMNS))


def plot_overlay(scenario, results, stem: Path) -> list[Path]:
    """Trajectories, heading, rudder and cross-track error of every controller on one figure."""
    import numpy as np
    from research.plotting import draw_obstacles, draw_path, figure, save
    fig, axes = figure(2, 2, size=(7.4, 5.6))
    ax = axes[0, 0]
    draw_path(ax, scenario)
    draw_obstacles(ax, scenario)
    colours = [f"C{i}" for i in range(10) if i != 3]  # C3 is red, the colour of the path
    for i, res in enumerate(results):
        name, c = res.metadata["controller"], colours[i % len(colours)]
        t = res.time
        ax.plot(res.series("y"), res.series("x"), color=c, label=name)
        axes[0, 1].plot(t, np.degrees(np.unwrap(res.series("psi"))), color=c, label=name)
        axes[1, 0].plot(t, np.degrees(res.series("delta")), color=c, label=name)
        axes[1, 1].plot(t, res.cross_track_m, color=c, label=name)
    # zoom on where the ships sailed (the path may run far beyond a shortened run)
    xs = np.concatenate([r.series("x") for r in results] + [np.array([o.center_m[0] for o in scenario.obstacles])])
    ys = np.concatenate([r.series("y") for r in results] + [np.array([o.center_m[1] for o in scenario.obstacles])])
    pad = 3.0
    ax.set_xlim(ys.min() - pad, ys.max() + pad)
    ax.set_ylim(xs.min() - pad, xs.max() + pad)
    ax.set_xlabel("East y (m)")
    ax.set_ylabel("North x (m)")
    ax.set_aspect("equal", adjustable="box")
    ax.legend(loc="best", fontsize=7)
    for a, label in ((axes[0, 1], "heading (deg)"), (axes[1, 0], "rudder (deg)"),
                     (axes[1, 1], "cross-track error (m)")):
        a.set_xlabel("time (s)")
        a.set_ylabel(label)
    axes[0, 1].set_title(scenario.name, fontsize=9)
    return save(fig, stem)


def _write(out: Path, scenarios, all_results, tables, summary) -> list[Path]:
    from research.result import atomic_write_text
    out.mkdir(parents=True, exist_ok=True)
    moved = []
    with tempfile.TemporaryDirectory(dir=out, prefix=".tmp-compare-") as tmp:
        tmp = Path(tmp)
        produced = []
        for sc in scenarios:
            df = tables[sc.name]
            stem = tmp / f"compare_{sc.name}"
            atomic_write_text(stem.with_suffix(".md"), f"# {sc.name}\n\n" + df.to_markdown(index=False, floatfmt=".4g") + "\n")
            atomic_write_text(stem.with_suffix(".csv"), df.to_csv(index=False, float_format="%.9g"))
            produced += [stem.with_suffix(".md"), stem.with_suffix(".csv")]
            produced += plot_overlay(sc, all_results[sc.name], tmp / f"compare_{sc.name}_overlay")
        atomic_write_text(tmp / "compare_summary.md", "# summary\n\n" + summary.to_markdown(index=False, floatfmt=".4g") + "\n")
        atomic_write_text(tmp / "compare_summary.csv", summary.to_csv(index=False, float_format="%.9g"))
        produced += [tmp / "compare_summary.md", tmp / "compare_summary.csv"]
        for p in produced:
            p.replace(out / p.name)
            moved.append(out / p.name)
    return moved


def compare(args) -> int:
    """Handler of ``shipgnc compare``: every controller on each scenario, one table each."""
    from research.result import jsonable
    scenarios, controllers = prepare(args)
    all_results, all_rows, tables = {}, {}, {}
    for sc in scenarios:
        results, rows = run_comparison(sc, controllers, seed=args.seed, duration_s=args.duration)
        all_results[sc.name], all_rows[sc.name], tables[sc.name] = results, rows, table(rows)
    summary = summary_table(all_rows)
    written = _write(Path(args.out), scenarios, all_results, tables, summary) if args.out else []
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
