"""``shipgnc run SCENARIO [--controller NAME] [--json] [--out DIR] [--plot] [--animate FILE]``."""
from __future__ import annotations

import sys
from pathlib import Path

from shipgnc.research.animation import animate, check_animation_path
from shipgnc.research.commands import emit, out_arg, seed_arg
from shipgnc.research.output import OutputDir, safe_stem
from shipgnc.research.plotting import plot_run


def register(sub) -> None:
    p = sub.add_parser("run", help="simulate one scenario with one controller")
    p.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    p.add_argument("--controller", default="vf-smc", help="controller name (default vf-smc)")
    p.add_argument("--plant", default=None, help="override the scenario's plant")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object of metrics")
    p.add_argument("--out", default=None, type=out_arg, help="write time series (CSV), metadata (JSON) and plots here")
    p.add_argument("--plot", action="store_true", help="draw the run (PDF + PNG, in --out or ./out)")
    p.add_argument("--animate", default=None, metavar="FILE",
                   help="write an animation of the run (.gif, or .mp4 with shipgnc[animation])")
    p.add_argument("--no-risk", action="store_true", help="switch the velocity-obstacle risk gate off")
    p.add_argument("--no-avoidance", action="store_true", help="switch the repelling field off")
    p.add_argument("--seed", type=seed_arg, default=0)
    p.set_defaults(func=run)


def prepare(args):
    """Scenario and controller from the arguments (raises ValueError on bad input)."""
    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.core.registry import controller_names, plant_names
    from shipgnc.core.scenario import check_start_clear, load_scenario
    scenario = load_scenario(args.scenario)
    if args.plant is not None:
        if args.plant not in plant_names():
            raise ValueError(f"--plant: {args.plant!r} unknown; allowed: {', '.join(plant_names())}")
        scenario = scenario.replace(plant=args.plant)
        # load_scenario checked the start against the scenario's own hull; this one may be larger
        check_start_clear(scenario, why=f" of --plant {args.plant}")
    if getattr(args, "no_risk", False):
        scenario = scenario.with_avoidance(risk_gate=False)
    if getattr(args, "no_avoidance", False):
        scenario = scenario.with_avoidance(enabled=False)
    if args.controller not in controller_names():
        raise ValueError(f"--controller: {args.controller!r} unknown; allowed: {', '.join(controller_names())}")
    # per-plant design (controllers/design.py); the scenario's [controller.NAME] table wins over it
    return scenario, make_designed_controller(args.controller, scenario)


def run(args) -> int:
    """Handler of ``shipgnc run``: validate everything (``--out`` included), simulate, write."""
    from shipgnc.core.metrics import summarize
    from shipgnc.core.simulator import simulate
    out = OutputDir(args.out or "out", command="run").check() if (args.out or args.plot) else None
    movie = check_animation_path(args.animate) if getattr(args, "animate", None) else None
    scenario, controller = prepare(args)
    result = simulate(scenario, controller, seed=args.seed)
    result.metadata["design"] = controller.design
    metrics = summarize(result)
    if out is not None:
        write_outputs(result, out, plot=args.plot)
    if movie is not None and result.success:  # a failed run is reported, never drawn
        animate(scenario, result, movie)
    emit(metrics, args.json)
    if not result.success:
        note = " (not plotted)" if (args.plot or movie is not None) else ""
        print(f"shipgnc run: run failed{note}: {result.message}", file=sys.stderr)
        return 1
    return 0


def write_outputs(result, out: OutputDir, plot: bool) -> list[Path]:
    """Time series, metadata (and a figure, unless the run failed) into ``out``, via a staging
    folder: nothing half-written, nothing outside ``out``. Returns the final paths."""
    stem = safe_stem(result.metadata["scenario"]["name"], result.metadata["controller"])
    with out.staging() as stage:
        result.save(stage.tmp, stem)
        if plot and result.success:  # a failed run is reported, never drawn
            plot_run(result, stage.path(stem))
    return stage.written
