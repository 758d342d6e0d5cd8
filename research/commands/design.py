"""``shipgnc design --plant NAME --controller NAME [--speed U] [--json]``: the per-plant design.

Prints the parameters :mod:`shipgnc.controllers.design` derives for the controller from the
plant (identified Nomoto model, SMC gains, look-ahead, MPC model) and what was measured on the
plant (zigzag fit, turning radius). The same record goes into every run's
``Result.metadata["design"]``.
"""
from __future__ import annotations

import json

from shipgnc.research.commands import check_speed, emit


def register(sub) -> None:
    p = sub.add_parser("design", help="derive a controller's parameters from a plant")
    p.add_argument("--plant", required=True, help="registered plant name")
    p.add_argument("--controller", required=True, help="registered controller name")
    p.add_argument("--speed", type=float, default=None,
                   help="design speed (m/s); default the plant's design speed")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from shipgnc.controllers.design import design
    from shipgnc.core.path import MAX_SPEED_MPS
    from shipgnc.core.registry import controller_names, plant_names
    if args.plant not in plant_names():
        raise ValueError(f"--plant: {args.plant!r} unknown; allowed: {', '.join(plant_names())}")
    if args.controller not in controller_names():
        raise ValueError(f"--controller: {args.controller!r} unknown; allowed: {', '.join(controller_names())}")
    if args.speed is not None:
        check_speed("--speed", args.speed, args.plant, MAX_SPEED_MPS)
    record = design(args.plant, args.controller, args.speed)
    if args.json:
        print(json.dumps(record, allow_nan=False))
        return 0
    flat = {"plant": record["plant"], "controller": record["controller"], "speed_mps": record["speed_mps"]}
    for key, value in record["parameters"].items():
        if isinstance(value, dict):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    m = record["measured"]
    flat.update(turning_radius_m=m["turning_radius_m"], full_rudder_rate_rad_s=m["full_rudder_rate_rad_s"])
    emit(flat, False, width=30)
    return 0
