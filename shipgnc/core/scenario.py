"""Scenarios: validated, immutable descriptions loaded from TOML or built in code.

The file format (stable, documented in the README):

.. code-block:: toml

    name = "offset-start"
    duration_s = 120.0
    [ship]
    model = "tanker-model"          # a registered plant name
    [initial]
    position_m = [0.0, -5.0]         # [x north, y east], m
    heading_deg = 0.0                # clockwise from north
    speed_mps = 0.5
    [path]
    waypoints_m = [[0.0, 0.0], [80.0, 0.0]]
    speed_mps = 0.5
    [[obstacles]]
    shape = "circle"                 # or "rectangle", "polygon", "ship": see shipgnc.core.obstacles
    center_m = [30.0, 0.5]
    radius_m = 1.0
    sigma_m = [1.0, 1.0]             # repelling-field deviations sigma_x, sigma_y (obstacle frame)

Optional tables: ``[simulation]`` (control_period_s, substeps, stop_on_arrival,
arrival_radius_m), ``[avoidance]`` (enabled, risk_gate, and the repelling-field settings of
:class:`shipgnc.core.avoidance.AvoidanceSettings`), ``[environment]`` (current_ned_mps; the
sub-tables ``[environment.wind]`` speed_mps, from_deg, gust_std_mps, gust_time_constant_s, seed
and ``[environment.wave_drift]`` amplitude_m, from_deg, reflection, sigma_ratio,
time_constant_s, seed; see :mod:`shipgnc.models.environment`; ``[ship]`` current_ned_mps is the
older spelling of the current, still read) and ``[controller.NAME]`` tables of keyword parameters. Degrees appear only in the file; the
loaded object is in radians and SI.

Every problem raises :class:`ScenarioError` naming the key and the allowed values.
"""
from __future__ import annotations

import html
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from shipgnc.core.avoidance import AvoidanceSettings
from shipgnc.core.obstacles import MAX_COORD_M, Obstacle, parse_obstacle
from shipgnc.core.params import as_float, short_repr
from shipgnc.core.path import MAX_SPEED_MPS, WaypointPath
from shipgnc.models.environment import CALM, Environment, WaveDrift, Wind

SCENARIO_DIR = Path(__file__).with_name("scenarios")


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the offending key."""


def _num(table: Mapping, key: str, where: str, *, lo=None, hi=None, lo_open=False,
         default=None, required=True) -> float:
    if key not in table:
        if required and default is None:
            raise ScenarioError(f"{where}.{key}: missing (a number{_range(lo, hi, lo_open)})")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}.{key}: expected a number{_range(lo, hi, lo_open)}, got {value!r}")
    number = as_float(value)
    if not math.isfinite(number):
        raise ScenarioError(f"{where}.{key}: must be finite{_range(lo, hi, lo_open)}, got {short_repr(value)}")
    value = number
    if lo is not None and (value < lo or (lo_open and value == lo)) or hi is not None and value > hi:
        raise ScenarioError(f"{where}.{key}: {value!r} out of range{_range(lo, hi, lo_open)}")
    return value


def _range(lo, hi, lo_open) -> str:
    if lo is None and hi is None:
        return ""
    left = "(" if lo_open else "["
    return f" in {left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"


#: documented limits (ours): coordinates within MAX_COORD_M = 1 000 km of the origin (the plants'
#: models are local, flat-earth), a current of at most 5 m/s (faster than any ocean or tidal current
#: the plants are made for, and the limit of the ship's own speed), at most MAX_STEPS control steps
MAX_CURRENT_MPS = 5.0
MAX_STEPS = 500_000
MAX_NAME_CHARS = 200


def _vec(table: Mapping, key: str, where: str, n: int = 2, *, positive=False,
         default=None, limit: float = MAX_COORD_M) -> tuple[float, ...]:
    if key not in table:
        if default is not None:
            return default
        raise ScenarioError(f"{where}.{key}: missing (a list of {n} numbers)")
    value = table[key]
    if (not isinstance(value, (list, tuple)) or len(value) != n
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise ScenarioError(f"{where}.{key}: expected a list of {n} numbers, got {value!r}")
    out = tuple(as_float(v) for v in value)
    if not all(math.isfinite(v) for v in out):
        raise ScenarioError(f"{where}.{key}: must be finite, got {short_repr(value)}")
    if positive and not all(v > 0 for v in out):
        raise ScenarioError(f"{where}.{key}: every entry must be > 0, got {value!r}")
    if not all(abs(v) <= limit for v in out):
        raise ScenarioError(f"{where}.{key}: every entry must be within [-{limit:g}, {limit:g}], got {value!r}")
    return out


def _check_keys(table: Mapping, allowed: set[str], where: str) -> None:
    unknown = set(table) - allowed
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")


@dataclass(frozen=True)
class SimulationSettings:
    """control_period_s: controller sampling (ZOH), s; substeps: RK4 steps per period;
    stop_on_arrival; arrival_radius_m: distance to the last waypoint that counts as arrived."""

    control_period_s: float = 0.1
    substeps: int = 2
    stop_on_arrival: bool = True
    arrival_radius_m: float = 1.0


@dataclass(frozen=True)
class Scenario:
    """Everything that defines a run except the controller (SI units, radians)."""

    name: str
    duration_s: float
    plant: str
    initial_position_m: tuple[float, float]
    initial_heading_rad: float
    initial_speed_mps: float
    path: WaypointPath
    obstacles: tuple[Obstacle, ...] = ()
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    avoidance: Mapping[str, Any] = field(default_factory=dict)
    current_ned_mps: tuple[float, float] = (0.0, 0.0)
    controller_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    description: str = ""
    initial_yaw_rate_rad_s: float = 0.0
    #: wind and wave drift (its current mirrors ``current_ned_mps``, the one the plants use)
    environment: Environment = CALM

    def __repr__(self) -> str:
        return f"Scenario({', '.join(f'{k}={v}' for k, v in self._overview().items())})"

    def _repr_html_(self) -> str:
        rows = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                       f"<td style='text-align:left'>{html.escape(str(v))}</td></tr>"
                       for k, v in self._overview().items())
        caption = html.escape(self.description) if self.description else "shipgnc Scenario"
        return f"<table><caption>{caption}</caption>{rows}</table>"

    def _overview(self) -> dict[str, str]:
        """A few short fields for the reprs (degrees at this edge, as in the file)."""
        x0, y0 = self.initial_position_m
        shapes = ", ".join(o.shape for o in self.obstacles[:4]) + (", ..." if len(self.obstacles) > 4 else "")
        return {"name": repr(self.name), "plant": repr(self.plant), "duration_s": f"{self.duration_s:g}",
                "start": f"({x0:g}, {y0:g}) m, {math.degrees(self.initial_heading_rad):g} deg, "
                         f"{self.initial_speed_mps:g} m/s",
                "path": f"{len(self.path.waypoints_m)} waypoints, {self.path.length_m:.4g} m at "
                        f"{self.path.speed_mps:g} m/s",
                "obstacles": f"{len(self.obstacles)}" + (f" ({shapes})" if self.obstacles else "")}

    def with_avoidance(self, **changes) -> "Scenario":
        """A copy with avoidance settings changed (e.g. ``risk_gate=False``)."""
        merged = dict(self.avoidance)
        merged.update(changes)
        return replace(self, avoidance=merged)

    def replace(self, **changes) -> "Scenario":
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """JSON-ready description, degrees at the edge as in the file."""
        return {
            "name": self.name, "description": self.description, "duration_s": self.duration_s,
            "ship": {"model": self.plant, "current_ned_mps": list(self.current_ned_mps)},
            "initial": {"position_m": list(self.initial_position_m),
                        "heading_deg": math.degrees(self.initial_heading_rad),
                        "speed_mps": self.initial_speed_mps,
                        "yaw_rate_deg_s": math.degrees(self.initial_yaw_rate_rad_s)},
            "path": {"waypoints_m": [list(w) for w in self.path.waypoints_m],
                     "speed_mps": self.path.speed_mps},
            "obstacles": [o.to_dict() for o in self.obstacles],
            "simulation": {"control_period_s": self.simulation.control_period_s,
                           "substeps": self.simulation.substeps,
                           "stop_on_arrival": self.simulation.stop_on_arrival,
                           "arrival_radius_m": self.simulation.arrival_radius_m},
            "avoidance": dict(self.avoidance),
            "controller": {k: dict(v) for k, v in self.controller_params.items()},
            # the current stays under "ship" (the older spelling; a file may give it once)
            "environment": {k: v for k, v in self.environment.to_dict().items() if k != "current_ned_mps"},
        }


def parse_scenario(data: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate a TOML-like mapping into a :class:`Scenario` (raises :class:`ScenarioError`)."""
    from shipgnc.core.registry import plant_names
    try:
        return _parse(data, plant_names())
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def _table(data: Mapping, key: str, required: bool = True) -> Mapping:
    if key not in data:
        if required:
            raise ScenarioError(f"[{key}]: missing table")
        return {}
    if not isinstance(data[key], Mapping):
        raise ScenarioError(f"{key}: expected a table, got {type(data[key]).__name__}")
    return data[key]


def _parse(data: Mapping, plants: tuple[str, ...]) -> Scenario:
    _check_keys(data, {"name", "description", "duration_s", "ship", "initial", "path", "obstacles",
                       "simulation", "avoidance", "controller", "environment"}, "scenario")
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ScenarioError("name: missing or not a non-empty string")
    if len(name) > MAX_NAME_CHARS or any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise ScenarioError(f"name: expected at most {MAX_NAME_CHARS} printable characters, got {name[:40]!r}...")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"description: expected a string, got {type(description).__name__}")
    duration = _num(data, "duration_s", "scenario", lo=0.0, hi=7200.0, lo_open=True)

    ship = _table(data, "ship")
    _check_keys(ship, {"model", "current_ned_mps"}, "ship")
    model = ship.get("model")
    if model not in plants:
        raise ScenarioError(f"ship.model: {model!r} is not a known plant; allowed: {', '.join(plants)}")
    current = _vec(ship, "current_ned_mps", "ship", default=(0.0, 0.0))
    if math.hypot(*current) > MAX_CURRENT_MPS:
        raise ScenarioError(f"ship.current_ned_mps: current speed {math.hypot(*current):g} m/s out of range "
                            f"[0, {MAX_CURRENT_MPS:g}] m/s")

    env_t = _table(data, "environment", required=False)
    if "current_ned_mps" in env_t and "current_ned_mps" in ship:
        raise ScenarioError("environment.current_ned_mps: given twice (also as ship.current_ned_mps); keep one")
    environment = _parse_environment(env_t)
    if "current_ned_mps" in env_t:
        current = environment.current_ned_mps
        if math.hypot(*current) > MAX_CURRENT_MPS:
            raise ScenarioError(f"environment.current_ned_mps: current speed {math.hypot(*current):g} m/s out of "
                                f"range [0, {MAX_CURRENT_MPS:g}] m/s")
    environment = replace(environment, current_ned_mps=current)

    init = _table(data, "initial")
    _check_keys(init, {"position_m", "heading_deg", "speed_mps", "yaw_rate_deg_s"}, "initial")
    pos = _vec(init, "position_m", "initial")
    heading = math.radians(_num(init, "heading_deg", "initial", lo=-360.0, hi=360.0))
    speed = _num(init, "speed_mps", "initial", lo=0.0, hi=MAX_SPEED_MPS)
    yaw_rate = math.radians(_num(init, "yaw_rate_deg_s", "initial", lo=-30.0, hi=30.0,
                                 default=0.0, required=False))

    ptab = _table(data, "path")
    _check_keys(ptab, {"waypoints_m", "speed_mps"}, "path")
    wps = ptab.get("waypoints_m")
    if not isinstance(wps, list) or len(wps) < 2:
        raise ScenarioError("path.waypoints_m: expected a list of at least 2 [x, y] pairs")
    points = tuple(_vec({f"waypoints_m[{i}]": w}, f"waypoints_m[{i}]", "path") for i, w in enumerate(wps))
    path_speed = _num(ptab, "speed_mps", "path", lo=0.0, hi=MAX_SPEED_MPS, lo_open=True)
    try:
        path = WaypointPath(points, path_speed)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None

    raw_obs = data.get("obstacles", [])
    if not isinstance(raw_obs, list):
        raise ScenarioError("obstacles: expected an array of tables ([[obstacles]])")
    obstacles = tuple(_parse_obstacle(o, i) for i, o in enumerate(raw_obs))

    sim_t = _table(data, "simulation", required=False)
    _check_keys(sim_t, {"control_period_s", "substeps", "stop_on_arrival", "arrival_radius_m"}, "simulation")
    substeps = sim_t.get("substeps", 2)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or not 1 <= substeps <= 100:
        raise ScenarioError(f"simulation.substeps: expected an integer in [1, 100], got {substeps!r}")
    stop = sim_t.get("stop_on_arrival", True)
    if not isinstance(stop, bool):
        raise ScenarioError(f"simulation.stop_on_arrival: expected true or false, got {stop!r}")
    sim = SimulationSettings(
        control_period_s=_num(sim_t, "control_period_s", "simulation", lo=1e-3, hi=10.0,
                              default=0.1, required=False),
        substeps=substeps, stop_on_arrival=stop,
        arrival_radius_m=_num(sim_t, "arrival_radius_m", "simulation", lo=0.0, hi=1e4,
                              lo_open=True, default=1.0, required=False))

    avoidance = dict(_table(data, "avoidance", required=False))
    try:
        AvoidanceSettings.from_mapping(avoidance)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None

    if duration / sim.control_period_s > MAX_STEPS:
        raise ScenarioError(f"duration_s: {duration:g} s at control_period_s = {sim.control_period_s:g} s is "
                            f"{duration / sim.control_period_s:.0f} steps; at most {MAX_STEPS}")

    ctrl = _table(data, "controller", required=False)
    _check_controller_tables(ctrl)

    scenario = Scenario(
        name=name.strip(), duration_s=duration, plant=model, initial_position_m=pos,
        initial_heading_rad=heading, initial_speed_mps=speed, path=path, obstacles=obstacles,
        simulation=sim, avoidance=avoidance, current_ned_mps=current,
        controller_params={k: dict(v) for k, v in ctrl.items()},
        description=description, initial_yaw_rate_rad_s=yaw_rate, environment=environment)
    check_start_clear(scenario)
    return scenario


def _seed(table: Mapping, where: str) -> int:
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise ScenarioError(f"{where}.seed: expected an integer in [0, 2^63), got {seed!r}")
    return seed


def _parse_environment(env: Mapping) -> Environment:
    """``[environment]``: current, wind and wave drift (degrees in the file, radians inside)."""
    _check_keys(env, {"current_ned_mps", "wind", "wave_drift"}, "environment")
    current = _vec(env, "current_ned_mps", "environment", default=(0.0, 0.0))
    wind = waves = None
    if "wind" in env:
        w = _table(env, "wind")
        where = "environment.wind"
        _check_keys(w, {"speed_mps", "from_deg", "gust_std_mps", "gust_time_constant_s", "seed"}, where)
        wind = Wind(speed_mps=_num(w, "speed_mps", where, lo=0.0, hi=60.0),
                    from_rad=math.radians(_num(w, "from_deg", where, lo=-360.0, hi=360.0)),
                    gust_std_mps=_num(w, "gust_std_mps", where, lo=0.0, hi=30.0, default=0.0, required=False),
                    gust_time_constant_s=_num(w, "gust_time_constant_s", where, lo=0.0, hi=3600.0, lo_open=True,
                                              default=5.0, required=False),
                    seed=_seed(w, where))
    if "wave_drift" in env:
        w = _table(env, "wave_drift")
        where = "environment.wave_drift"
        _check_keys(w, {"amplitude_m", "from_deg", "reflection", "sigma_ratio", "time_constant_s", "seed"}, where)
        waves = WaveDrift(amplitude_m=_num(w, "amplitude_m", where, lo=0.0, hi=20.0),
                          from_rad=math.radians(_num(w, "from_deg", where, lo=-360.0, hi=360.0)),
                          reflection=_num(w, "reflection", where, lo=0.0, hi=1.0, lo_open=True, default=1.0,
                                          required=False),
                          sigma_ratio=_num(w, "sigma_ratio", where, lo=0.0, hi=2.0, default=0.0, required=False),
                          time_constant_s=_num(w, "time_constant_s", where, lo=0.0, hi=3600.0, lo_open=True,
                                               default=20.0, required=False),
                          seed=_seed(w, where))
    return Environment(current_ned_mps=current, wind=wind, waves=waves)


def _check_controller_tables(ctrl: Mapping) -> None:
    """Each ``[controller.NAME]`` names a registered controller; its keys and values fit the
    controller's parameter schema (when its factory has one, :mod:`shipgnc.core.params`)."""
    from shipgnc.core.registry import controller_names, controller_schema
    names = controller_names()
    for key, value in ctrl.items():
        if not isinstance(value, Mapping):
            raise ScenarioError(f"controller.{key}: expected a table of parameters")
        if key not in names:
            raise ScenarioError(f"controller.{key}: not a registered controller; allowed: {', '.join(names)}")
        schema = controller_schema(key)
        if schema is not None:
            try:
                schema.check(value, f"controller.{key}")
            except ValueError as exc:
                raise ScenarioError(str(exc)) from None


def _parse_obstacle(o: Any, i: int) -> Obstacle:
    try:
        return parse_obstacle(o, f"obstacles[{i}]")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


def check_start_clear(scenario: Scenario, plant=None, why: str = "") -> None:
    """Refuse a scenario whose start the plant cannot run: the hull touching an obstacle, or a
    start at rest (``initial.speed_mps = 0``) on a plant that is singular there
    (``plant.starts_at_rest`` False, e.g. tanker-model and paper-tanker).

    ``plant`` is the plant that will run (default: the scenario's, built from its name); ``why``
    is added to the message (``" with --plant esso-osaka-mss"``) when the hull is not the
    scenario's own.
    """
    from shipgnc.core.registry import plant_factory
    if plant is None:
        owner = plant_factory(scenario.plant)   # the default of a name: one probe a factory and start
        plant = _default_plant(scenario.plant, owner)
    else:
        owner = plant
    if not getattr(plant, "starts_at_rest", True) and not scenario.initial_speed_mps > 0.0:
        which = f"{getattr(plant, 'name', '?')}" + (f" ({why.strip()})" if why else "")
        raise ScenarioError(f"initial.speed_mps: {scenario.initial_speed_mps:g} m/s out of range for plant {which}: "
                            f"(0, {MAX_SPEED_MPS:g}] m/s (its model is singular at rest; start it moving, "
                            "or use nomoto, esso-osaka-mss or kvlcc2)")
    _check_start_finite(scenario, plant, why, owner)
    x, y = scenario.initial_position_m
    for i, obs in enumerate(scenario.obstacles):
        c = float(obs.clearance(np.array([x]), np.array([y]), np.array([scenario.initial_heading_rad]),
                                plant.hull_length_m, plant.hull_beam_m)[0])
        if c <= 0.0:
            raise ScenarioError(f"initial.position_m: the hull{why} starts inside obstacles[{i}] "
                                f"(clearance {c:.3f} m); move the start or the obstacle")


#: the default plant of each registered name, one object a factory: its CasADi functions are
#: built once (a fresh plant for every parsed scenario built them again: 3-6 ms a parse)
_DEFAULT_PLANTS: dict[str, tuple] = {}


def _default_plant(name: str, factory):
    """The plant ``make_plant(name)``, one object while ``factory`` is the name's factory."""
    from shipgnc.core.registry import make_plant
    known = _DEFAULT_PLANTS.get(name)
    if known is None or known[0] is not factory:
        known = _DEFAULT_PLANTS[name] = (factory, make_plant(name))
    return known[1]


#: starts found finite: id(owner) -> (weak reference to owner, {(speed, yaw rate)}), so that a
#: campaign parsing thousands of cases on one plant evaluates each start once (a campaign's
#: cases share their plant objects: build_plant memoises them)
_FINITE_STARTS: dict[int, tuple] = {}


def _check_start_finite(scenario: Scenario, plant, why: str = "", owner=None) -> None:
    """Refuse a start the plant's equations cannot evaluate: its start state (the shaft at the
    self-propulsion point of ``initial.speed_mps``) and the derivatives there, rudder amidships,
    must be finite numbers. A parameter set whose every value lies in its range can still make
    the model singular (a thrust curve without a self-propulsion point, a zero divisor): it is
    named here, before a run, rather than as a NaN at the first step. ``owner`` (the plant, or
    the factory of a default plant) keys the memo of starts already found finite."""
    import weakref
    speed = scenario.initial_speed_mps
    start = (speed, scenario.initial_yaw_rate_rad_s)
    owner = plant if owner is None else owner
    known = _FINITE_STARTS.get(id(owner))
    if known is not None and known[0]() is owner and start in known[1]:
        return
    which = f"{getattr(plant, 'name', '?')}" + (f" ({why.strip()})" if why else "")
    try:
        with np.errstate(all="ignore"):
            x0 = np.asarray(plant.initial_state(*scenario.initial_position_m, scenario.initial_heading_rad, speed,
                                                scenario.initial_yaw_rate_rad_s), dtype=float).ravel()
            u0 = np.zeros(plant.nu)
            if plant.nu > 1:
                u0[1] = float(plant.propeller_for_speed(speed))
            dx = plant.derivatives(0.0, x0, u0)
    except (ArithmeticError, ValueError, RuntimeError) as exc:
        raise ScenarioError(f"initial.speed_mps: plant {which} has no steady start at {speed:g} m/s "
                            f"({type(exc).__name__}: {exc}); check the plant's parameters") from None
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(u0)) and np.all(np.isfinite(dx))):
        bad = [n for n, v in zip(getattr(plant, "state_names", ()), dx) if not np.isfinite(v)]
        raise ScenarioError(f"initial.speed_mps: plant {which} gives non-finite values at its start at {speed:g} m/s "
                            f"(start state {np.round(x0, 6).tolist()}, shaft {u0[-1]:g} rev/s"
                            + (f", derivative of {', '.join(bad)}" if bad else "") + "); check the plant's parameters")
    try:
        ref = weakref.ref(owner)
    except TypeError:   # an owner that cannot be referenced weakly is probed every time
        return
    if known is None or known[0]() is not owner:
        if len(_FINITE_STARTS) > 256:
            _FINITE_STARTS.clear()
        known = _FINITE_STARTS[id(owner)] = (ref, set())
    if len(known[1]) < 100_000:
        known[1].add(start)


def load_scenario(ref: str | Path) -> Scenario:
    """Load a built-in scenario by name or a ``.toml`` file by path."""
    p = Path(ref)
    if p.suffix == ".toml" or p.exists():
        from shipgnc.core.result import parse_toml, read_text_file
        try:
            data = parse_toml(read_text_file(p, "scenario file"), str(ref))
        except (FileNotFoundError, ValueError) as exc:
            raise ScenarioError(str(exc)) from None
        return parse_scenario(data, str(ref))
    builtin = SCENARIO_DIR / f"{ref}.toml"
    if not builtin.is_file():
        raise ScenarioError(f"scenario {ref!r}: not a built-in name nor a .toml file; "
                            f"built-ins: {', '.join(builtin_scenarios())}")
    return parse_scenario(tomllib.loads(builtin.read_text(encoding="utf-8")), ref)


def builtin_scenarios() -> tuple[str, ...]:
    """Names of the built-in scenarios (``shipgnc/core/scenarios/*.toml``)."""
    return tuple(sorted(p.stem for p in SCENARIO_DIR.glob("*.toml")))
