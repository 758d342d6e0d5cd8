"""CLI subcommands: each module has ``register(subparsers)`` that adds its parser and sets
``func(args) -> int`` as the handler. :mod:`shipgnc.research.cli` lists the modules."""


def emit(summary: dict, as_json: bool, width: int = 28) -> None:
    """Print a summary: exactly one JSON object (``--json``) or aligned ``key: value`` lines."""
    import json

    from shipgnc.core.result import jsonable
    if as_json:
        print(json.dumps(jsonable(summary), allow_nan=False))
        return
    for key, value in summary.items():
        if isinstance(value, dict):  # e.g. metric_notes: one indented line an entry
            print(f"{key:>{width}}:" + ("" if value else " -"))
            for sub, text in value.items():
                print(f"{'':>{width}}  {sub}: {text}")
            continue
        print(f"{key:>{width}}: {value:.6g}" if isinstance(value, float) else f"{key:>{width}}: {value}")


#: slowest speed a manoeuvre, design or analysis accepts, as a Froude number U / sqrt(g L) (ours):
#: below it a zigzag lasts thousands of ship lengths' time (esso-osaka-mss at 0.001 m/s filled
#: 10 GB) and the hulls' hydrodynamic models were not identified there
MIN_FROUDE = 0.01


def check_speed(flag: str, speed: float, plant_name: str, hi: float) -> None:
    """ValueError naming ``flag`` unless ``speed`` (m/s) lies in [Fn 0.01 of the plant, ``hi``]."""
    import math

    from shipgnc.core.registry import make_plant, plant_names
    if plant_name not in plant_names():
        raise ValueError(f"--plant: {plant_name!r} unknown; allowed: {', '.join(plant_names())}")
    lo = MIN_FROUDE * math.sqrt(9.81 * make_plant(plant_name).hull_length_m)
    if not (math.isfinite(speed) and lo <= speed <= hi):
        raise ValueError(f"{flag}: expected a speed in [{lo:.3g}, {hi:g}] m/s on {plant_name} (Froude number "
                         f">= {MIN_FROUDE:g}), got {speed!r}")


MAX_SEED = 2**63 - 1


def seed_arg(text: str) -> int:
    """argparse type of ``--seed``: an integer in [0, 2**63 - 1] (numpy's SeedSequence range we use)."""
    import argparse
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, {MAX_SEED}], got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, {MAX_SEED}], got {text!r}")
    return value


def out_arg(text: str) -> str:
    """argparse type of ``--out``: a non-empty folder name (``--out ""`` would otherwise read as
    no ``--out`` at all and write nothing without a word)."""
    import argparse
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a folder name, got {text!r}")
    return text
