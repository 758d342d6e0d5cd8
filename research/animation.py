"""Animations of runs: ``shipgnc run ... --animate FILE.gif|.mp4`` and ``compare --animate``.

One frame every ``len(time) / max_frames`` samples (rendering cost grows with the frame count,
not the run length). Each frame draws, in East (horizontal) / North (vertical) axes:

* the path and, for every run, its track so far and its hull outline (length x beam of the
  run's plant, a pointed bow) at its pose;
* every obstacle at its pose at the frame's time (:meth:`shipgnc.core.obstacles.Obstacle.outline_at`:
  moving obstacles and target ships move), with its repelling-field sigma ellipse (dashed);
* the velocity-obstacle cone of obstacle i, from the ship to the tangents of its conflict
  domain (ConfP), while the run's ``info["risk_i"]`` (the gate f_i of eq. 25) is non-zero.

Writers: GIF through Pillow (matplotlib's ``PillowWriter``), MP4 through the ffmpeg binary that
``imageio-ffmpeg`` ships (``pip install 'shipgnc[animation]'``), so no system ffmpeg is needed.
The file is written under a temporary name and renamed: never a half-written animation.
"""
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np

from shipgnc.controllers.velocity_obstacle import cone_edges, local_domain
from shipgnc.core.avoidance import AvoidanceSettings
from shipgnc.core.registry import make_plant

WRITERS = {".gif": "pillow", ".mp4": "ffmpeg"}
DEFAULT_MAX_FRAMES = 120
DEFAULT_FPS = 12
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive")


def check_animation_path(path) -> Path:
    """The animation file as a Path; ValueError naming ``--animate`` for an unusable one.

    Parameters
    ----------
    path : str or Path
        Target file; its suffix chooses the writer (``.gif`` or ``.mp4``).

    Returns
    -------
    Path
        The path, validated (suffix known, writer installed, not a directory).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in WRITERS:
        raise ValueError(f"--animate: {str(path)!r} must end in .gif or .mp4")
    if p.is_dir():
        raise ValueError(f"--animate: {str(path)!r} is a directory; give a file name")
    # the folder must be creatable and writable now, not after the run: the nearest existing
    # ancestor must be a directory we can write into (tried with a temporary file, gone at once)
    ancestor = p.parent
    while not os.path.lexists(ancestor) and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"--animate: {str(path)!r} cannot be created: {str(ancestor)!r} is not a directory")
    try:
        with tempfile.TemporaryFile(dir=ancestor):
            pass
    except OSError as exc:
        raise ValueError(f"--animate: {str(path)!r} cannot be written in {str(ancestor)!r} "
                         f"({exc.strerror or type(exc).__name__})") from None
    if suffix == ".mp4":
        _ffmpeg_exe()
    return p


def _ffmpeg_exe() -> str:
    try:
        import imageio_ffmpeg  # optional extra: only MP4 needs it
    except ModuleNotFoundError:
        raise ValueError("--animate: writing .mp4 needs imageio-ffmpeg "
                         "(pip install 'shipgnc[animation]'); .gif works without it") from None
    return imageio_ffmpeg.get_ffmpeg_exe()


def frame_indices(n_samples: int, max_frames: int = DEFAULT_MAX_FRAMES) -> np.ndarray:
    """Sample indices of the frames: evenly spaced, first and last included, at most ``max_frames``.

    Parameters
    ----------
    n_samples : int
        Length of the longest run (samples).
    max_frames : int
        Frame budget (>= 2).

    Returns
    -------
    numpy.ndarray
        Increasing, unique sample indices.
    """
    if int(max_frames) < 2:
        raise ValueError(f"max_frames must be >= 2, got {max_frames!r}")
    if n_samples <= 1:
        return np.zeros(1, dtype=int)
    return np.unique(np.linspace(0, n_samples - 1, min(int(max_frames), n_samples)).round().astype(int))


def hull_outline(x: float, y: float, psi: float, length_m: float, beam_m: float) -> np.ndarray:
    """Hull outline (5, 2) in North-East coordinates: a box with a pointed bow, centred at (x, y).

    Parameters
    ----------
    x, y : float
        Position north and east (m).
    psi : float
        Heading (rad, clockwise from north).
    length_m, beam_m : float
        Hull length and beam (m).

    Returns
    -------
    numpy.ndarray
        Vertices (north, east), stern port corner first.
    """
    half_l, half_b = 0.5 * length_m, 0.5 * beam_m
    local = np.array([[-half_l, -half_b], [0.5 * half_l, -half_b], [half_l, 0.0],
                      [0.5 * half_l, half_b], [-half_l, half_b]])
    c, s = math.cos(psi), math.sin(psi)
    return np.stack([x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]], axis=1)


def _hull_size(result) -> tuple[float, float]:
    plant = make_plant(result.metadata.get("plant", {}).get("name") or result.metadata["scenario"]["ship"]["model"])
    return plant.hull_length_m, plant.hull_beam_m


def _extent(scenario, results) -> tuple[float, float, float, float]:
    """(east_min, east_max, north_min, north_max) covering the tracks and obstacles (m); the path
    is clipped to it (a long path would shrink the ships to dots)."""
    t_end = max(float(r.time[-1]) for r in results)
    east = [r.series("y") for r in results]
    north = [r.series("x") for r in results]
    for o in scenario.obstacles:
        for t in (0.0, t_end):
            out = o.outline_at(t)
            north.append(out[:, 0])
            east.append(out[:, 1])
    e, n = np.concatenate(east), np.concatenate(north)
    pad = 0.05 * max(np.ptp(e), np.ptp(n), 1.0)
    return e.min() - pad, e.max() + pad, n.min() - pad, n.max() + pad


def animate(scenario, results, path, *, labels=None, max_frames: int = DEFAULT_MAX_FRAMES,
            fps: int = DEFAULT_FPS, dpi: int = 80) -> Path:
    """Write an animation of one or more runs of ``scenario`` to ``path`` (.gif or .mp4).

    Parameters
    ----------
    scenario : Scenario
        The scenario the runs share (path and obstacles).
    results : Result or sequence of Result
        The runs; drawn together, each with its own colour.
    path : str or Path
        Output file; the suffix chooses the writer.
    labels : sequence of str, optional
        Legend labels (default: each run's controller name).
    max_frames : int
        Frame budget; frames are evenly spaced over the longest run.
    fps : int
        Frames per second of the file.
    dpi : int
        Resolution (the frame is 6.4 x 4.8 in).

    Returns
    -------
    Path
        The file written.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from matplotlib.patches import Ellipse, Polygon

    from shipgnc.research.plotting import STYLE, figure_text

    path = check_animation_path(path)
    results = [results] if hasattr(results, "time") else list(results)
    if not results:
        raise ValueError("animate: no results to draw")
    if not (isinstance(fps, int) and 1 <= fps <= 60):
        raise ValueError(f"fps must be an integer in [1, 60], got {fps!r}")
    labels = list(labels) if labels is not None else [str(r.metadata.get("controller", f"run {i}"))
                                                      for i, r in enumerate(results)]
    longest = max(results, key=lambda r: r.n)
    frames = frame_indices(longest.n, max_frames)
    times = longest.time[frames]
    hulls = [_hull_size(r) for r in results]
    settings = AvoidanceSettings.from_mapping(scenario.avoidance)
    domains = []
    for (length, beam) in hulls[:1]:
        margin = 0.5 * math.hypot(length, beam) + settings.domain_margin_m
        domains = [local_domain(o, margin) for o in scenario.obstacles]

    plt.rcParams.update(STYLE)
    # a fixed layout: a layout engine would be re-solved on every frame (most of the cost)
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=dpi)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.11, top=0.93)
    e0, e1, n0, n1 = _extent(scenario, results)
    ax.set_xlim(e0, e1)
    ax.set_ylim(n0, n1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("East y (m)")
    ax.set_ylabel("North x (m)")
    wp = np.array(scenario.path.waypoints_m)
    ax.plot(wp[:, 1], wp[:, 0], "r-", lw=0.9, label="path")
    obstacle_patches, sigma_patches = [], []
    for o in scenario.obstacles:
        poly = Polygon(o.outline_at(0.0)[:, ::-1], closed=True, color="0.35", zorder=3)
        ell = Ellipse((0.0, 0.0), 2 * o.sigma_m[0], 2 * o.sigma_m[1], fill=False, ls="--", lw=0.7, color="0.35")
        obstacle_patches.append(ax.add_patch(poly))
        sigma_patches.append(ax.add_patch(ell))
    tracks, ship_patches, cones = [], [], []
    for k, (res, label) in enumerate(zip(results, labels)):
        colour = COLOURS[k % len(COLOURS)]
        tracks.append(ax.plot([], [], "-", color=colour, lw=1.1, label=figure_text(label))[0])
        ship_patches.append(ax.add_patch(Polygon(np.zeros((5, 2)), closed=True, fc=colour, ec="k", lw=0.5, zorder=4)))
        cones.append([ax.add_patch(Polygon(np.zeros((3, 2)), closed=True, fc=colour, alpha=0.15, ec=colour,
                                           lw=0.5, visible=False)) for _ in scenario.obstacles])
    ax.legend(loc="upper right", fontsize=7)
    title = ax.set_title("")
    reach = 1.5 * max(e1 - e0, n1 - n0)

    def draw(j):
        t = float(times[j])
        for o, poly, ell in zip(scenario.obstacles, obstacle_patches, sigma_patches):
            poly.set_xy(o.outline_at(t)[:, ::-1])
            ox, oy, og = (float(v) for v in o.pose(t))
            ell.set_center((oy, ox))
            ell.set_angle(90.0 - math.degrees(og))
        for res, (length, beam), line, ship, res_cones in zip(results, hulls, tracks, ship_patches, cones):
            k = min(int(np.searchsorted(res.time, t, side="right")) - 1, res.n - 1)
            x, y, psi = res.series("x"), res.series("y"), res.series("psi")
            line.set_data(y[:k + 1], x[:k + 1])
            ship.set_xy(hull_outline(x[k], y[k], psi[k], length, beam)[:, ::-1])
            for i, (o, cone) in enumerate(zip(scenario.obstacles, res_cones)):
                risk = res.info.get(f"risk_{i}")
                active = risk is not None and np.isfinite(risk[k]) and risk[k] > 0.0
                cone.set_visible(bool(active))
                if active:
                    ox, oy, og = (float(v) for v in o.pose(t))
                    base, a_left, a_right = cone_edges(domains[i].placed(ox, oy, og), x[k], y[k])
                    left, right = base - min(a_left, 1.5), base + min(a_right, 1.5)
                    cone.set_xy([(y[k], x[k]), (y[k] + reach * math.sin(left), x[k] + reach * math.cos(left)),
                                 (y[k] + reach * math.sin(right), x[k] + reach * math.cos(right))])
        title.set_text(f"{figure_text(scenario.name)}   t = {t:6.1f} s")
        return []

    anim = animation.FuncAnimation(fig, draw, frames=len(frames), blit=False, repeat=False)
    suffix = path.suffix.lower()
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        if suffix == ".gif":
            writer = animation.PillowWriter(fps=fps)
        else:
            matplotlib.rcParams["animation.ffmpeg_path"] = _ffmpeg_exe()
            writer = animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
        # the writers pick the format from the file's suffix, so the hidden temporary file keeps it
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{suffix}")
        os.close(fd)
        try:
            anim.save(tmp, writer=writer, dpi=dpi)
            os.chmod(tmp, 0o644)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    finally:
        plt.close(fig)
    return path
