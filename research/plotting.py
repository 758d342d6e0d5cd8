"""Publication-style plotting shared by the CLI and the experiments (PDF + PNG, data beside).

One style for every figure: serif fonts, 9 pt, thin grid, units on every axis, degrees at the
edge only.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from shipgnc.core.obstacles import parse_obstacle
from shipgnc.core.result import atomic_write
from shipgnc.models.environment import Environment

STYLE = {
    "font.family": "serif", "font.size": 9, "axes.labelsize": 9, "legend.fontsize": 8,
    "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.5, "lines.linewidth": 1.2,
    "figure.dpi": 110, "savefig.dpi": 150, "savefig.bbox": "tight",
}


#: longest user string (scenario, controller or plant name) drawn on a figure
FIGURE_TEXT_MAX = 60


def figure_text(text, limit: int = FIGURE_TEXT_MAX) -> str:
    """A user string as figure text: drawn as it reads (``$`` escaped, so never parsed as
    mathtext), control characters dropped, cut to ``limit`` characters with an ellipsis."""
    s = "".join(ch for ch in str(text) if ch.isprintable())
    if len(s) > limit:
        s = s[:limit - 3] + "..."
    return s.replace("$", r"\$")


def figure(nrows=1, ncols=1, size=(6.4, 3.6), **kw):
    """A matplotlib figure and axes in the project style (constrained layout)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update(STYLE)
    kw.setdefault("layout", "constrained")
    return plt.subplots(nrows, ncols, figsize=size, **kw)


#: per-format metadata: no creation date in PDFs, so reruns are byte-identical
SAVE_METADATA = {"pdf": {"CreationDate": None}, "png": {}}


def save(fig, stem: Path) -> list[Path]:
    """Save ``stem.pdf`` and ``stem.png`` atomically (temporary file + rename); returns the paths.

    A kill during the write leaves no partial figure under its final name; the PDF carries no
    creation date, so the same figure gives the same bytes on every run.
    """
    import matplotlib.pyplot as plt
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_name(stem.name + ".pdf"), stem.with_name(stem.name + ".png")]
    try:
        for p in paths:
            fmt = p.suffix[1:]
            atomic_write(p, lambda tmp, fmt=fmt: fig.savefig(tmp, format=fmt, metadata=SAVE_METADATA[fmt]))
    finally:
        plt.close(fig)
    return paths


def draw_obstacles(ax, scenario, with_sigma: bool = True, t_end_s: float | None = None) -> None:
    """Obstacles (filled, at t = 0) in East (horizontal) / North (vertical) axes; sigma ellipse dashed.

    A moving obstacle or target ship also gets its track (dotted) and its outline (hollow) at
    ``t_end_s`` (default: the scenario duration).
    """
    from matplotlib.patches import Ellipse
    t_end = scenario.duration_s if t_end_s is None else t_end_s
    for o in scenario.obstacles:
        _draw_outline(ax, o, t_end)
        if with_sigma:
            cx, cy = o.center_m
            ang = 90.0 - np.degrees(o.orientation_rad)  # East-North axes
            ax.add_patch(Ellipse((cy, cx), 2 * o.sigma_m[0], 2 * o.sigma_m[1], angle=ang, fill=False,
                                 ls="--", lw=0.7, color="0.35"))


def _draw_outline(ax, o, t_end: float) -> None:
    from matplotlib.patches import Polygon
    ax.add_patch(Polygon(o.outline_at(0.0)[:, ::-1], closed=True, color="0.35", zorder=3))
    if o.is_moving and t_end > 0:
        ts = np.linspace(0.0, t_end, 200)
        x, y, _ = o.pose(ts)
        ax.plot(y, x, ":", color="0.35", lw=0.9)
        ax.add_patch(Polygon(o.outline_at(t_end)[:, ::-1], closed=True, fill=False, ec="0.35", zorder=3))


def draw_path(ax, scenario) -> None:
    """The path polyline in East (horizontal) / North (vertical) axes."""
    wp = np.array(scenario.path.waypoints_m)
    ax.plot(wp[:, 1], wp[:, 0], "r-", lw=0.9, label="path")


def plot_run(result, stem: Path) -> list[Path]:
    """Trajectory, heading, speed, rudder and cross-track of one run (``stem.pdf`` + ``stem.png``).

    A failed run (numerical or controller failure) is refused with ValueError, never plotted.
    """
    if not result.success:
        raise ValueError(f"refusing to plot a failed run: {result.message}")
    fig, axes = figure(2, 2, size=(7.2, 5.4))
    x, y = result.series("x"), result.series("y")
    ax = axes[0, 0]
    wp = np.array(result.metadata["scenario"]["path"]["waypoints_m"])
    ax.plot(wp[:, 1], wp[:, 0], "r-", lw=0.9, label="path")
    ax.plot(y, x, "b-", label="ship")
    _draw_obstacle_dicts(ax, result.metadata["scenario"]["obstacles"], float(result.time[-1]))
    ax.set_xlabel("East y (m)")
    ax.set_ylabel("North x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best")
    t = result.time
    ax = axes[0, 1]
    ax.plot(t, np.degrees(np.unwrap(result.series("psi"))), label=r"$\psi$")
    if "psi_d" in result.info:
        ax.plot(t, np.degrees(np.unwrap(result.info["psi_d"])), "--", label=r"$\psi_d$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("heading (deg)")
    ax.legend()
    ax = axes[1, 0]
    ax.plot(t, np.degrees(result.series("delta")), label=r"$\delta$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("rudder (deg)")
    ax.legend()
    _draw_wind(axes[0, 0], ax, result)
    ax = axes[1, 1]
    ax.plot(t, result.cross_track_m, label=r"$y_e$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cross-track error (m)")
    ax.legend()
    return save(fig, stem)


def _draw_wind(ax_map, ax_time, result) -> None:
    """Wind of the run's [environment]: an arrow (where it blows) on the map, the gusty speed on a
    second axis of ``ax_time``; nothing without wind."""
    env = Environment.from_dict(result.metadata.get("scenario", {}).get("environment", {}) or {})
    if env.wind is None:
        return
    speed = env.parameter_series(result.time)[:, 0]
    tw = ax_time.twinx()
    tw.plot(result.time, speed, "-", color="tab:green", lw=0.8, label="wind speed")
    tw.set_ylabel("wind speed (m/s)", color="tab:green")
    tw.grid(False)
    go = env.wind.from_rad + np.pi       # the direction the wind blows to
    x0, x1 = ax_map.get_xlim()
    y0, y1 = ax_map.get_ylim()
    size = 0.12 * max(x1 - x0, y1 - y0)
    ex, ny = x0 + 0.15 * (x1 - x0), y1 - 0.15 * (y1 - y0)
    ax_map.annotate("", xy=(ex + size * np.sin(go), ny + size * np.cos(go)), xytext=(ex, ny),
                    arrowprops={"arrowstyle": "->", "color": "tab:green", "lw": 1.2})
    ax_map.text(ex, ny, f"wind {env.wind.speed_mps:g} m/s\nfrom {np.degrees(env.wind.from_rad) % 360:.0f} deg",
                fontsize=7, color="tab:green", va="top")


def _draw_obstacle_dicts(ax, obstacles, t_end: float = 0.0) -> None:
    for i, o in enumerate(obstacles):
        _draw_outline(ax, parse_obstacle(o, f"obstacles[{i}]"), t_end)
