"""Campaign cases: plain-data runs, deterministic seeds and draws, TOML specs expanded and checked.

A :class:`Case` is (scenario mapping, controller name, controller parameters, plant parameters,
seed, labels), plain data only, so it pickles cleanly and every worker rebuilds its plant and
controller from names. Its :func:`run_id` is a hash of everything that defines the run, so a
resumed campaign recognises the runs it has already finished.

:func:`load_spec` expands a whole spec and :func:`validate_cases` checks every case (scenario,
controller parameters, plant parameters) before the first run, so a bad value in the third
sweep entry is reported at once, with the field's name. A spec may expand to at most
:data:`MAX_RUNS` runs.
"""
from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from shipgnc.core.params import as_float, short_repr

#: the largest campaign a spec may expand to (runs); larger studies are several specs
MAX_RUNS = 1_000_000
SPEC_KEYS = ("name", "scenario", "controller", "seed", "params", "plant_params", "overrides", "sweep",
             "monte_carlo")


@dataclass(frozen=True)
class Case:
    """One simulation of a campaign (plain data only).

    Parameters
    ----------
    scenario : Mapping
        TOML-like scenario mapping (:func:`shipgnc.core.scenario.parse_scenario` input).
    controller : str
        Registered controller name.
    params : Mapping
        Controller keyword parameters (over the scenario's ``[controller.NAME]`` table).
    plant_params : Mapping
        Plant keyword parameters; a mapping for a dataclass-valued field replaces fields of its
        default (e.g. ``{"params": {"K_per_s": 0.05}}`` for the nomoto plant).
    seed : int
        Seed passed to the simulator (and the controller's ``reset``).
    labels : Mapping
        Values copied into the result row (the swept parameters).
    """

    scenario: Mapping[str, Any]
    controller: str
    params: Mapping[str, Any] = field(default_factory=dict)
    plant_params: Mapping[str, Any] = field(default_factory=dict)
    seed: int = 0
    labels: Mapping[str, Any] = field(default_factory=dict)


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr, allow_nan=True)


def run_id(case: Case) -> str:
    """16 hex digits identifying ``case`` by its scenario, controller, parameters and seed."""
    text = _canonical({"scenario": case.scenario, "controller": case.controller, "params": case.params,
                       "plant_params": case.plant_params, "seed": case.seed})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def spawn_seeds(n: int, root_seed: int = 0) -> list[int]:
    """``n`` independent 32-bit seeds from ``root_seed`` (numpy SeedSequence spawn)."""
    return list(iter_seeds(n, root_seed))


def iter_seeds(n: int, root_seed: int = 0, block: int = 4096):
    """The seeds of :func:`spawn_seeds`, generated ``block`` at a time (flat memory for large n)."""
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n!r}")
    root = np.random.SeedSequence(root_seed)
    done = 0
    while done < n:
        for s in root.spawn(min(block, n - done)):  # spawn continues the same sequence of children
            yield int(s.generate_state(1)[0])
        done += min(block, n - done)


_SCALARS = (str, int, float, bool, type(None))


def _copy_tree(value):
    """A deep copy of TOML-like data (dicts, lists and scalars, dispatched on the exact type:
    ``copy.deepcopy`` took most of a Monte Carlo case's construction); anything else through
    ``copy.deepcopy``."""
    kind = type(value)
    if kind is dict:
        return {k: _copy_tree(v) for k, v in value.items()}
    if kind is list:
        return [_copy_tree(v) for v in value]
    if kind in _SCALARS:
        return value
    return copy.deepcopy(value)


def scenario_mapping(scenario) -> dict:
    """A TOML-like mapping of a scenario given as a name, a path, a mapping or a Scenario."""
    from shipgnc.core.scenario import Scenario, load_scenario
    if isinstance(scenario, Mapping):
        return _copy_tree(dict(scenario))
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    return scenario.to_dict()


#: plant fields a campaign may not set: (field, reason)
_PLANT_REFUSED = {"current_ned_mps": "not a plant parameter here: the current belongs to the scenario "
                                     "(scenario.ship.current_ned_mps, whose speed the scenario limits)"}


@functools.lru_cache(maxsize=256)
def _plant(name: str, params_json: str, current: tuple):
    from shipgnc.core.params import checked_fields
    from shipgnc.core.registry import make_plant
    defaults = make_plant(name)
    # every field checked by its type hint and documented range (PARAM_RANGES), nested tables
    # replacing fields of the default's value (shipgnc.core.params.checked_fields)
    kwargs = checked_fields(defaults, json.loads(params_json), "plant_params", refused=_PLANT_REFUSED)
    try:
        return make_plant(name, current_ned_mps=current, **kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"plant_params: {name}: {exc}") from None


def build_plant(name: str, plant_params: Mapping[str, Any], current_ned_mps=(0.0, 0.0)):
    """The registered plant ``name`` with ``plant_params`` (nested mappings for dataclass fields).

    Memoised per (name, parameters, current) in each process: equal plants are one object, so
    their symbolic RK4 step is built once (plants are immutable, so sharing them is safe).
    """
    return _plant(name, _canonical(dict(plant_params)), tuple(float(c) for c in current_ned_mps))


def set_path(case_parts: dict, path: str, value) -> None:
    """Apply one dotted parameter path to the parts {'scenario', 'controller', 'plant'} in place."""
    head, _, rest = path.partition(".")
    if head not in ("scenario", "controller", "plant") or not rest:
        raise ValueError(f"parameter path {path!r}: must start with 'scenario.', 'controller.' or 'plant.'")
    node = case_parts[head]
    keys = rest.split(".")
    for k in keys[:-1]:
        if isinstance(node, list):
            try:
                node = node[int(k)]
            except (ValueError, IndexError):
                raise ValueError(f"parameter path {path!r}: {k!r} is not an index of a list of {len(node)}") from None
        elif isinstance(node, dict):
            node = node.setdefault(k, {})
        else:
            raise ValueError(f"parameter path {path!r}: {k!r} is inside a value, not a table")
    last = keys[-1]
    if isinstance(node, list):
        try:
            idx = int(last)
        except ValueError:
            raise ValueError(f"parameter path {path!r}: {last!r} is not a list index") from None
        if not -len(node) <= idx < len(node):
            raise ValueError(f"parameter path {path!r}: index {idx} out of range")
        node[idx] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ValueError(f"parameter path {path!r}: {last!r} is inside a value, not a table")


def make_case(scenario, controller: str, overrides: Mapping[str, Any], seed: int,
              params: Mapping[str, Any] | None = None, plant_params: Mapping[str, Any] | None = None) -> Case:
    """A :class:`Case` with dotted ``overrides`` applied; the overrides become its labels."""
    parts = {"scenario": scenario_mapping(scenario), "controller": _copy_tree(dict(params or {})),
             "plant": _copy_tree(dict(plant_params or {}))}
    for path, value in overrides.items():
        set_path(parts, path, value)
    return Case(parts["scenario"], controller, parts["controller"], parts["plant"], int(seed), dict(overrides))


def sweep_cases(scenario, controller: str, grid: Mapping[str, Sequence], root_seed: int = 0,
                params=None, plant_params=None) -> list[Case]:
    """Cartesian product of ``grid`` (dotted path -> values), one spawned seed a case."""
    keys = list(grid)
    combos = list(itertools.product(*(list(grid[k]) for k in keys)))
    seeds = spawn_seeds(len(combos), root_seed)
    return [make_case(scenario, controller, dict(zip(keys, combo)), s, params, plant_params)
            for combo, s in zip(combos, seeds)]


def monte_carlo_cases(scenario, controller: str, runs: int, draws: Mapping[str, Callable],
                      root_seed: int = 0, params=None, plant_params=None) -> list[Case]:
    """``runs`` cases; ``draws`` maps a dotted path to ``f(rng) -> value`` evaluated with the
    case's own generator (seeded from its spawned seed), here, before any task is sent."""
    return list(iter_monte_carlo(scenario, controller, runs, draws, root_seed, params, plant_params))


def iter_monte_carlo(scenario, controller: str, runs: int, draws: Mapping[str, Callable],
                     root_seed: int = 0, params=None, plant_params=None):
    """The cases of :func:`monte_carlo_cases`, one at a time."""
    base = scenario_mapping(scenario)
    for s in iter_seeds(runs, root_seed):
        rng = np.random.default_rng(s)
        values = {k: _plain(f(rng)) for k, f in draws.items()}
        yield make_case(base, controller, values, s, params, plant_params)


class CampaignSpec:
    """An expanded spec whose cases are generated on demand (``len``, iteration), in spec order.

    The sweep points are built at once (they are few); the Monte Carlo cases of each point are
    drawn while iterating, so a campaign of a million runs never holds a million cases.
    """

    def __init__(self, grid_cases: list[Case], runs: int | None, draws: Mapping[str, Callable], seed: int):
        self.grid_cases, self.runs, self.draws, self.seed = grid_cases, runs, dict(draws), seed

    def __len__(self) -> int:
        return len(self.grid_cases) * (self.runs or 1)

    def __iter__(self):
        if not self.runs:
            yield from self.grid_cases
            return
        for j, base in enumerate(self.grid_cases):
            for c in iter_monte_carlo(base.scenario, base.controller, self.runs, self.draws, self.seed + 1 + j,
                                      base.params, base.plant_params):
                yield replace(c, labels={**base.labels, **c.labels})


def distribution(spec: Mapping[str, Any], where: str = "distribution") -> Callable:
    """``{uniform = [lo, hi]}`` (finite, lo <= hi) or ``{normal = [mean, std]}`` (finite, std >= 0)
    as ``f(rng) -> float``; anything else is a ValueError naming ``where``."""
    usage = "expected {uniform = [lo, hi]} or {normal = [mean, std]} with finite numbers"
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise ValueError(f"{where}: {usage}, got {spec!r}")
    (kind, args), = spec.items()
    if kind not in ("uniform", "normal") or not (isinstance(args, (list, tuple)) and len(args) == 2) or \
            not all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args):
        raise ValueError(f"{where}: {usage}, got {spec!r}")
    a, b = as_float(args[0]), as_float(args[1])
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{where}: {kind} bounds must be finite numbers, got [{a:g}, {b:g}]")
    if kind == "uniform":
        if a > b:
            raise ValueError(f"{where}: uniform needs lo <= hi, got [{a:g}, {b:g}]")
        if not math.isfinite(b - a):   # NumPy refuses a span beyond the largest double
            raise ValueError(f"{where}: uniform span hi - lo must be finite (at most {np.finfo(float).max:g}), "
                             f"got [{a:g}, {b:g}]")
        return lambda rng: float(rng.uniform(a, b))
    if b < 0:
        raise ValueError(f"{where}: normal std must be >= 0, got {b:g}")
    return lambda rng: float(rng.normal(a, b))


def _plain(v):
    return float(v) if isinstance(v, (np.floating, float)) else v


def _check_value(value, where: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where}: {value!r} is not a finite number")
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_value(v, f"{where}[{i}]")
    elif isinstance(value, Mapping):
        for k, v in value.items():
            _check_value(v, f"{where}.{k}")


def load_spec(text: str, source: str = "<spec>", *, max_runs: int = MAX_RUNS) -> list[Case]:
    """Cases from a TOML campaign spec (format in docs/CAMPAIGNS.md), as a list (:func:`expand_spec`)."""
    return list(expand_spec(text, source, max_runs=max_runs))


def expand_spec(text: str, source: str = "<spec>", *, max_runs: int = MAX_RUNS) -> CampaignSpec:
    """A TOML campaign spec (format in docs/CAMPAIGNS.md), shape-checked, as a :class:`CampaignSpec`.

    Every problem is a ValueError naming ``source`` and the field. The number of runs is known
    and capped at ``max_runs`` before a single case is built.
    """
    from shipgnc.core.result import parse_toml
    data = parse_toml(text, source)   # invalid TOML and deep nesting named by the file
    unknown = set(data) - set(SPEC_KEYS)
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {sorted(unknown)}; allowed: {sorted(SPEC_KEYS)}")
    if "scenario" not in data:
        raise ValueError(f"{source}: scenario: missing (a built-in name, a .toml path or a table)")
    if "name" in data and not isinstance(data["name"], str):
        raise ValueError(f"{source}: name: expected a string, got {short_repr(data['name'])}")
    controller = data.get("controller", "vf-smc")
    from shipgnc.core.registry import controller_names
    if controller not in controller_names():
        raise ValueError(f"{source}: controller: {controller!r} unknown; allowed: {', '.join(controller_names())}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ValueError(f"{source}: seed: expected an integer in [0, 2**63), got {seed!r}")
    for key in ("params", "plant_params", "overrides", "sweep", "monte_carlo"):
        if key in data and not isinstance(data[key], Mapping):
            raise ValueError(f"{source}: {key}: expected a table ([{key}]), got {data[key]!r}")
    if not isinstance(data["scenario"], (str, Mapping)):
        raise ValueError(f"{source}: scenario: expected a built-in name, a .toml path or a table")
    try:
        scenario = scenario_mapping(data["scenario"])
    except (ValueError, OSError) as exc:
        raise ValueError(f"{source}: scenario: {exc}") from None
    params, plant_params = dict(data.get("params", {})), dict(data.get("plant_params", {}))
    _check_value(params, f"{source}: params")
    _check_value(plant_params, f"{source}: plant_params")
    overrides = dict(data.get("overrides", {}))
    sweep = dict(data.get("sweep", {}))
    mc = dict(data.get("monte_carlo", {}))
    for key in list(overrides) + list(sweep) + [k for k in mc if k != "runs"]:
        if key.split(".")[0] not in ("scenario", "controller", "plant") or "." not in key:
            raise ValueError(f"{source}: {key!r}: parameter paths start with scenario., controller. or plant.")
    for key in sweep:
        if key in mc and key != "runs":
            raise ValueError(f"{source}: sweep.{key}: also in [monte_carlo]; a path is swept in [sweep] "
                             f"or drawn in [monte_carlo], not both")
    for key in overrides:
        also = [t for t, table in (("sweep", sweep), ("monte_carlo", mc)) if key in table]
        if also:
            raise ValueError(f"{source}: overrides.{key}: also in [{also[0]}]; a path is fixed in [overrides] "
                             f"or varied in [sweep] / [monte_carlo], not both")
        _check_value(overrides[key], f"{source}: overrides.{key}")
    # [overrides]: fixed values at dotted paths, applied once to the base scenario and parameters
    # (no label column: every run has them); [sweep] and [monte_carlo] then act on the result
    parts = {"scenario": scenario, "controller": params, "plant": plant_params}
    for key, value in overrides.items():
        try:
            set_path(parts, key, _copy_tree(value))
        except ValueError as exc:
            raise ValueError(f"{source}: overrides.{key}: {exc}") from None
    points = 1
    for key, values in sweep.items():
        if not isinstance(values, list) or not values:
            raise ValueError(f"{source}: sweep.{key}: expected a non-empty list of values, got {values!r}")
        _check_value(values, f"{source}: sweep.{key}")
        points *= len(values)
    runs = mc.pop("runs", 1 if mc else None)
    if runs is not None and (isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= max_runs):
        raise ValueError(f"{source}: monte_carlo.runs: expected an integer in [1, {max_runs}], got {runs!r}")
    total = points * (runs or 1)
    if total > max_runs:
        raise ValueError(f"{source}: the spec expands to {total} runs ({points} sweep points x {runs or 1}); "
                         f"at most {max_runs} a campaign")
    draws = {k: distribution(v, f"{source}: monte_carlo.{k}") for k, v in mc.items()}
    try:
        grid_cases = sweep_cases(scenario, controller, sweep, seed, params, plant_params) if sweep else \
            [make_case(scenario, controller, {}, spawn_seeds(1, seed)[0], params, plant_params)]
        if runs:  # every drawn path must exist in the scenario: check it on the first draw
            next(iter_monte_carlo(grid_cases[0].scenario, controller, 1, draws, seed + 1))
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    return CampaignSpec(grid_cases, runs, draws, seed)


def validate_cases(cases: Sequence[Case], source: str = "<campaign>") -> list[str]:
    """Check every case before anything runs; returns their :func:`run_id`.

    Each scenario is parsed (every field in range, the hull clear of obstacles at the start);
    each distinct controller parameter set and plant parameter set is built once. The first
    problem is a ValueError naming the case, its labels and the field.
    """
    from shipgnc.core.registry import make_controller
    from shipgnc.core.scenario import check_start_clear, parse_scenario
    ids, seen, ctrl_ok, plant_ok = [], {}, set(), set()
    for i, case in enumerate(cases):
        where = f"{source}: case {i}" + (f" ({_canonical(dict(case.labels))})" if case.labels else "")
        try:
            scenario = parse_scenario(case.scenario, "scenario")
            key = (scenario.plant, _canonical(dict(case.plant_params)), scenario.current_ned_mps)
            if key not in plant_ok:
                build_plant(scenario.plant, case.plant_params, scenario.current_ned_mps)
                plant_ok.add(key)
            if case.plant_params:   # parse_scenario checked the start against the default hull
                check_start_clear(scenario, build_plant(scenario.plant, case.plant_params, scenario.current_ned_mps),
                                  why=" of these plant_params")
            ckey = (case.controller, _canonical(dict(case.params)), _canonical(scenario.controller_params))
            if ckey not in ctrl_ok:
                make_controller(case.controller, scenario, **dict(case.params))
                ctrl_ok.add(ckey)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{where}: {exc}") from None
        rid = run_id(case)
        if rid in seen:
            raise ValueError(f"{where}: the same run as case {seen[rid]} (same scenario, parameters and seed)")
        seen[rid] = i
        ids.append(rid)
    return ids
