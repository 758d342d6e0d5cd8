"""``shipgnc manoeuvre {zigzag,turning,pullout} --plant NAME --angle DEG [--out DIR] [--plot] [--json]``.

Runs one standard manoeuvre (:mod:`shipgnc.controllers.manoeuvres`) and prints its ITTC figures of merit
(degrees, seconds, metres). ``--out DIR`` writes the record as a test log in the CSV format of
:mod:`shipgnc.models.testlog` (``KIND_PLANT_ANGLE.csv``) and the figures as JSON; ``--plot`` adds a
PDF + PNG figure (in ``--out`` or ``./out``). Everything is written to a temporary folder first.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from shipgnc.controllers import manoeuvres
from shipgnc.controllers.manoeuvres import figures, figures_in_degrees
from shipgnc.core.path import MAX_SPEED_MPS
from shipgnc.models.testlog import log_from_result, write_log
from shipgnc.research.commands import emit, out_arg, seed_arg
from shipgnc.research.output import OutputDir, safe_stem


def register(sub) -> None:
    p = sub.add_parser("manoeuvre", help="run a zigzag, turning-circle or pull-out test on a plant")
    p.add_argument("kind", choices=("zigzag", "turning", "pullout"), help="the test")
    p.add_argument("--plant", default="tanker-model", help="plant name (default tanker-model)")
    p.add_argument("--angle", type=float, default=None,
                   help="rudder angle a (deg, within the plant's rudder limit; > 0 for a zigzag); "
                        "default 20 (zigzag, pull-out), 35 (turning)")
    p.add_argument("--heading-angle", type=float, default=None,
                   help="zigzag heading switch b (deg, in (0, 90]), default = --angle")
    p.add_argument("--speed", type=float, default=0.5, help="approach speed (m/s), default 0.5")
    p.add_argument("--duration", type=float, default=None, help="record length (s); default automatic")
    p.add_argument("--dt", type=float, default=0.1, help="sampling period (s), default 0.1")
    p.add_argument("--port-first", action="store_true", help="zigzag: first rudder to port")
    p.add_argument("--port", action="store_true",
                   help="rudder to port: turning and pull-out negate --angle (a negative --angle "
                        "does the same); zigzag: same as --port-first")
    p.add_argument("--noise-deg", type=float, default=0.0,
                   help="heading measurement noise (deg, std) added to the written log")
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of the measurement noise")
    p.add_argument("--out", default=None, type=out_arg, help="write the log (CSV) and figures (JSON) here")
    p.add_argument("--plot", action="store_true", help="draw the test (PDF + PNG)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.set_defaults(func=run)


def make_manoeuvre(kind: str, plant, angle_deg: float | None, heading_deg: float | None = None,
                   speed_mps: float = 0.5, duration_s: float | None = None, dt_s: float = 0.1,
                   port_first: bool = False):
    """Run the named test; raises ValueError on bad settings."""
    _check_range("--speed", speed_mps, 0.0, MAX_SPEED_MPS, "m/s")
    _check_range("--dt", dt_s, 0.0, 10.0, "s")
    if duration_s is not None:
        _check_range("--duration", duration_s, 0.0, MAX_DURATION_S, "s")
    # the ranges the tests themselves accept (controllers/manoeuvres.py), named by option: a zigzag
    # steers a > 0 (--port-first for port) and switches at b > 0; a turning circle or pull-out
    # takes either side; every rudder angle within the plant's limit
    limit = math.degrees(plant.actuators.rudder_max_rad)
    if angle_deg is not None:
        if kind == "zigzag" and not (math.isfinite(angle_deg) and 0.0 < angle_deg <= limit):
            raise ValueError(f"--angle: expected a value in (0, {limit:g}] deg for a zigzag (the plant's rudder "
                             f"limit; --port-first for port), got {angle_deg!r}")
        if kind != "zigzag" and not (math.isfinite(angle_deg) and angle_deg != 0.0 and abs(angle_deg) <= limit):
            raise ValueError(f"--angle: expected a non-zero value in [-{limit:g}, {limit:g}] deg (the plant's "
                             f"rudder limit), got {angle_deg!r}")
    if heading_deg is not None and not (math.isfinite(heading_deg) and 0.0 < heading_deg <= 90.0):
        raise ValueError(f"--heading-angle: expected a value in (0, 90] deg, got {heading_deg!r}")
    if kind == "zigzag":
        return manoeuvres.zigzag(plant, 20.0 if angle_deg is None else angle_deg, heading_deg,
                                 speed_mps=speed_mps, duration_s=duration_s, dt_s=dt_s,
                                 first_side=-1 if port_first else 1)
    if kind == "turning":
        return manoeuvres.turning_circle(plant, 35.0 if angle_deg is None else angle_deg,
                                         speed_mps=speed_mps, duration_s=duration_s, dt_s=dt_s)
    if kind == "pullout":
        kw = {} if duration_s is None else {"turn_s": duration_s / 2, "release_s": duration_s / 2}
        return manoeuvres.pull_out(plant, 20.0 if angle_deg is None else angle_deg,
                                   speed_mps=speed_mps, dt_s=dt_s, **kw)
    raise ValueError(f"kind: {kind!r} unknown; allowed: zigzag, turning, pullout")


MAX_DURATION_S = 7200.0  # the longest record a command makes (the scenario duration limit)


def _check_range(flag: str, value: float, lo: float, hi: float, unit: str) -> None:
    """ValueError naming ``flag`` unless ``lo < value <= hi`` (finite)."""
    if not (math.isfinite(value) and lo < value <= hi):
        raise ValueError(f"{flag}: expected a value in ({lo:g}, {hi:g}] {unit}, got {value!r}")


def run(args) -> int:
    """Handler of ``shipgnc manoeuvre``: validate (``--out`` first), run the test, write."""
    from shipgnc.core.registry import make_plant, plant_names
    out = OutputDir(args.out or "out", command="manoeuvre").check() if (args.out or args.plot) else None
    if args.plant not in plant_names():
        raise ValueError(f"--plant: {args.plant!r} unknown; allowed: {', '.join(plant_names())}")
    if not (math.isfinite(args.noise_deg) and 0 <= args.noise_deg <= 180):
        raise ValueError(f"--noise-deg: expected a value in [0, 180] deg, got {args.noise_deg!r}")
    plant = make_plant(args.plant)
    angle = args.angle
    if args.port and args.kind != "zigzag":
        angle = -abs(35.0 if angle is None and args.kind == "turning" else 20.0 if angle is None else angle)
    try:
        result = make_manoeuvre(args.kind, plant, angle, args.heading_angle, args.speed,
                                args.duration, args.dt, args.port_first or args.port)
    except manoeuvres.ManoeuvreFailed as exc:   # numerical failure (e.g. --dt too long for the plant)
        print(f"shipgnc manoeuvre: {exc} (a shorter --dt may help)", file=sys.stderr)
        return 1
    settings = result.metadata["manoeuvre"]["settings"]
    figs = figures_in_degrees(figures(result))
    a = math.degrees(settings["rudder_rad"])
    stem = f"{args.kind}_{args.plant}_{abs(a):g}" + ("_port" if a < 0 else "")
    if args.kind == "zigzag":
        stem = f"zigzag_{args.plant}_{a:g}-{math.degrees(settings['heading_rad']):g}" + (
            "_port" if args.port_first or args.port else "")
    if out is not None:
        write_outputs(result, out, stem, args.plot, math.radians(args.noise_deg), args.seed)
    summary = {"test": args.kind, "plant": args.plant, "rudder_deg": a, "speed_mps": args.speed,
               "duration_s": float(result.time[-1]), **figs}
    if args.kind == "zigzag":
        summary["heading_switch_deg"] = math.degrees(settings["heading_rad"])
    emit(summary, args.json, width=28)
    return 0


def write_outputs(result, out: OutputDir, stem: str, plot: bool, noise_rad: float = 0.0,
                  seed: int = 0) -> list[Path]:
    """Log CSV + figures JSON (+ plot) into ``out`` via a staging folder; returns the final paths."""
    from shipgnc.core.result import atomic_write_text, jsonable
    stem = safe_stem(stem)
    with out.staging() as stage:
        man = result.metadata["manoeuvre"]
        log = log_from_result(result, heading_noise_rad=noise_rad, seed=seed)
        comment = (f"shipgnc manoeuvre {man['kind']} on {man['plant']}; settings (SI, rad): "
                   f"{json.dumps(jsonable(man['settings']))}")
        write_log(stage.path(stem, suffix=".csv"), log, comment)
        meta = {"kind": man["kind"], "plant": man["plant"], "settings": man["settings"],
                "figures": figures_in_degrees(man["figures"])}
        atomic_write_text(stage.path(stem, suffix=".json"), json.dumps(jsonable(meta), indent=2, allow_nan=False))
        if plot:
            plot_manoeuvre(result, stage.path(stem))
    return stage.written


def plot_manoeuvre(result, stem: Path) -> list[Path]:
    """Heading and rudder against time, and the track (East/North)."""
    import numpy as np
    from shipgnc.research.plotting import figure, save
    fig, axes = figure(1, 2, size=(7.2, 3.2))
    t = result.time
    ax = axes[0]
    ax.plot(t, np.degrees(result.observed["psi"] - result.observed["psi"][0]), label=r"$\Delta\psi$")
    ax.plot(t, np.degrees(result.observed["delta"]), "--", label=r"$\delta$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("heading change, rudder (deg)")
    ax.legend()
    ax = axes[1]
    ax.plot(result.observed["y"], result.observed["x"])
    ax.set_xlabel("East y (m)")
    ax.set_ylabel("North x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    man = result.metadata["manoeuvre"]
    fig.suptitle(f"{man['kind']} on {man['plant']}")
    return save(fig, stem)
