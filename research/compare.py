"""Compare controllers on identical scenarios: runs, metric tables and overlay plots.

:func:`compare` runs each named controller on the same scenario (same plant, limits, seed and
metrics); :func:`table` and :func:`summary_table` give the comparison columns; :func:`plot_overlay`
draws every run on one figure. ``shipgnc compare`` (:mod:`shipgnc.research.commands.compare`)
is the command-line front end.
"""
from __future__ import annotations

from pathlib import Path

#: table columns (metric keys of summarize), in order
COLUMNS = ("controller", "status", "success", "arrived", "collided", "min_clearance_m", "max_abs_cross_track_m",
           "final_abs_cross_track_m", "rms_cross_track_m", "convergence_time_s", "overshoot_m",
           "max_abs_rudder_deg", "max_abs_rudder_rate_deg_s", "rudder_total_variation_deg",
           "heading_rms_error_deg", "rudder_saturation_fraction", "heading_lag_s", "solve_time_median_ms", "solve_time_p95_ms", "solve_time_max_ms",
           "solve_failures", "colreg_situations", "colreg_violations", "min_target_distance_L",
           "sim_time_s", "wall_time_s")
SUMMARY_COLUMNS = ("controller", "runs", "collisions", "arrived", "failed_runs", "mean_rms_cross_track_m",
                   "worst_min_clearance_m", "max_abs_rudder_deg", "solve_time_median_ms",
                   "solve_time_p95_ms", "solve_failures")


def compare(scenario, controllers, *, seed: int = 0, duration_s: float | None = None):
    """Simulate each controller on the identical ``scenario``: (list of Result, list of metric rows).

    ``controllers`` are registered names; every run has the same plant, limits, seed and metrics,
    and each controller its per-plant design (:mod:`shipgnc.controllers.design`) unless the
    scenario's ``[controller.NAME]`` table gives parameters (recorded in ``metadata["design"]``).
    """
    from shipgnc.core.metrics import summarize
    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.core.simulator import simulate
    results, rows = [], []
    for name in controllers:
        controller = make_designed_controller(name, scenario)
        result = simulate(scenario, controller, seed=seed, duration_s=duration_s)
        result.metadata["design"] = controller.design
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
    from shipgnc.research.plotting import draw_obstacles, draw_path, figure, figure_text, save
    fig, axes = figure(2, 2, size=(7.4, 5.6))
    ax = axes[0, 0]
    draw_path(ax, scenario)
    draw_obstacles(ax, scenario)
    colours = [f"C{i}" for i in range(10) if i != 3]  # C3 is red, the colour of the path
    for i, res in enumerate(results):
        name, c = figure_text(res.metadata["controller"]), colours[i % len(colours)]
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
    axes[0, 1].set_title(figure_text(scenario.name), fontsize=9)
    return save(fig, stem)


