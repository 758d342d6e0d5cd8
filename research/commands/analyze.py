"""``shipgnc analyze [--plant NAME] [--controller NAME] [--speed MPS] [--out DIR] [--json]``.

Linear analysis of a controller's heading loop on a plant at straight-ahead motion (see
:mod:`shipgnc.research.analysis.report`): prints the Markdown report, or with ``--json`` exactly one
JSON object; with ``--out DIR`` (only then) it also writes Bode and Nyquist diagrams (PDF + PNG +
CSV) there.
"""
from __future__ import annotations

import json

from shipgnc.research.commands import check_speed, out_arg
from shipgnc.research.output import OutputDir


def register(sub) -> None:
    p = sub.add_parser("analyze", help="linear analysis: poles, margins, Bode/Nyquist, guidance rate")
    p.add_argument("--plant", default="tanker-model", help="plant name (default tanker-model)")
    p.add_argument("--controller", default="vf-smc", help="controller name (default vf-smc)")
    p.add_argument("--speed", type=float, default=0.5, help="operating speed U in m/s (default 0.5)")
    p.add_argument("--out", default=None, type=out_arg, help="write Bode and Nyquist plots (PDF + PNG + CSV) here; "
                                               "nothing is written without it")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument("--no-simulation", action="store_true",
                   help="skip the nonlinear checks (guidance rate, zigzag fit): linear results only")
    p.set_defaults(func=run)


def run(args) -> int:
    from shipgnc.research.analysis.report import analyze, to_json, to_markdown, write_plots
    from shipgnc.core.result import jsonable
    check_speed("--speed", args.speed, args.plant, 5.0)
    out = OutputDir(args.out, command="analyze").check() if args.out else None
    report = analyze(args.plant, args.controller, args.speed, simulate=not args.no_simulation)
    paths = []
    if out is not None:
        with out.staging() as stage:
            write_plots(report, stage.tmp)
        paths = stage.written
    if args.json:
        data = to_json(report)
        data["plots"] = [str(p) for p in paths]
        print(json.dumps(jsonable(data), allow_nan=False))
    else:
        print(to_markdown(report))
        if paths:
            print("Plots: " + ", ".join(str(p) for p in paths if p.suffix == ".png"))
    return 0
