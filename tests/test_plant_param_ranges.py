"""Hostile plant parameter sets (campaign ``plant_params`` and ``plant.*`` paths).

Every number a built-in plant takes, nested coefficient tables included, has a documented range;
a value outside it (NaN, inf, beyond either end) is refused naming its dotted field; and a set of
values that are each in range but together make the model singular at the start (a thrust curve
without a self-propulsion point) is refused naming the start and the plant's parameters. A set
that passes runs: its row is a run (arrived, timeout, diverged), never an exception.
"""
import math
from dataclasses import fields, is_dataclass

import numpy as np
import pytest

from shipgnc.core.registry import make_plant, plant_names
from shipgnc.core.scenario import ScenarioError, check_start_clear, parse_scenario
from shipgnc.research.campaigns import build_plant, make_case, run_case, validate_cases

BUILTIN = ("nomoto", "tanker-model", "paper-tanker", "esso-osaka-mss", "kvlcc2")


def _numbers(obj, prefix=()):
    """(dotted path, value, range or None) of every number of dataclass ``obj``, recursively."""
    ranges = getattr(type(obj), "PARAM_RANGES", {})
    for f in fields(obj):
        value = getattr(obj, f.name)
        if is_dataclass(value) and not isinstance(value, type):
            yield from _numbers(value, prefix + (f.name,))
        elif isinstance(value, (int, float)) and not isinstance(value, bool) and f.init:
            yield prefix + (f.name,), value, ranges.get(f.name)


def _table(path, value):
    out = node = {}
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    return out


def test_the_builtin_plants_are_registered():
    assert set(BUILTIN) <= set(plant_names())


@pytest.mark.parametrize("name", BUILTIN)
def test_every_number_of_a_plant_has_a_documented_range(name):
    missing = [".".join(p) for p, _, rng in _numbers(make_plant(name)) if rng is None]
    assert not missing, f"{name}: numbers without PARAM_RANGES: {missing}"


@pytest.mark.parametrize("name", BUILTIN)
def test_out_of_range_values_are_refused_naming_the_field(name):
    checked = 0
    for path, value, (lo, hi, *open_) in _numbers(make_plant(name)):
        if path == ("current_ned_mps",):
            continue
        where = "plant_params." + ".".join(path)
        below = lo if open_ else lo - max(1.0, abs(lo))
        for bad in (math.nan, math.inf, -math.inf, below, hi + max(1.0, abs(hi)), "1.0", [value]):
            with pytest.raises(ValueError) as info:
                build_plant(name, _table(path, bad))
            assert where in str(info.value), (bad, str(info.value))
            checked += 1
        # the default lies in its own range (a range that refused it would be a typo)
        assert (lo < value if open_ else lo <= value) and value <= hi, (path, value, lo, hi)
    assert checked >= 7 * 5


SCENARIO = {"name": "params", "duration_s": 20.0,
            "initial": {"position_m": [0.0, -3.0], "heading_deg": 10.0, "speed_mps": 0.5},
            "path": {"waypoints_m": [[0.0, 0.0], [60.0, 0.0]], "speed_mps": 0.5}}


def _scenario(name):
    return {**SCENARIO, "ship": {"model": name}}


@pytest.mark.parametrize("name, params", [
    # each in range; together no self-propulsion point (the thrust curve never balances the drag)
    ("kvlcc2", {"coefficients": {"k2": 5.0}}),
    ("kvlcc2", {"coefficients": {"k0": 0.01, "k1": 0.0, "k2": 3.0}}),
    ("esso-osaka-mss", {"coefficients": {"Xee": 5.0, "CR": -3.0}}),
    ("tanker-model", {"coefficients": {"Xvv": 0.0, "CR": -5.0}}),
])
def test_a_singular_start_is_refused_before_any_run(name, params):
    case = make_case(_scenario(name), "vf-smc", {}, seed=1, plant_params=params)
    with pytest.raises(ValueError, match=r"case 0: initial\.speed_mps: plant .* has no steady start at 0\.5 m/s.*"
                                         r"check the plant's parameters"):
        validate_cases([case])


@pytest.mark.parametrize("name", BUILTIN)
def test_the_default_plants_start_finite(name):
    scenario = parse_scenario(_scenario(name), "s")
    check_start_clear(scenario, make_plant(name))


@pytest.mark.parametrize("name", ["kvlcc2", "esso-osaka-mss", "tanker-model"])
def test_in_range_parameter_sets_run_or_are_refused_by_name(name):
    """The hard members of the class: every coefficient drawn anywhere in its range at once."""
    rng = np.random.default_rng(sum(map(ord, name)))
    items = [(p, v, r) for p, v, r in _numbers(make_plant(name))
             if p[0] in ("coefficients", "particulars_full", "hull")]
    ran = refused = 0
    for k in range(6):
        params: dict = {}
        for path, default, (lo, hi, *open_) in items:
            node = params
            for key in path[:-1]:
                node = node.setdefault(key, {})
            if k % 2 == 0:   # anywhere in the range
                value = rng.uniform(lo, hi)
            else:            # the default scaled by a factor in [-1, 3] (sign flips included), kept in range
                value = float(np.clip(default * rng.uniform(-1.0, 3.0), lo, hi))
                if open_ and value <= lo:
                    value = lo + 1e-3 * (hi - lo)
            node[path[-1]] = float(value)
        case = make_case({**_scenario(name), "duration_s": 5.0}, "vf-smc", {}, seed=k, plant_params=params)
        try:
            validate_cases([case])
        except ValueError as exc:
            assert "plant_params." in str(exc) or "check the plant's parameters" in str(exc), str(exc)
            refused += 1
            continue
        row = run_case(case)
        assert row["status"] in ("arrived", "timeout", "diverged"), row["message"]
        if row["status"] == "diverged":
            assert row["message"].startswith("numerical failure"), row["message"]
        ran += 1
    assert ran + refused == 6
    print(f"{name}: {ran} ran, {refused} refused")



def test_a_state_that_turns_infinite_is_a_diverged_run_not_an_exception():
    """A heading that becomes inf (math.cos(inf) raises) ends the single-run loop as a numerical
    failure, as NaN does, and the batched loop agrees."""
    from dataclasses import dataclass

    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.core.batch_simulator import simulate_batch
    from shipgnc.controllers.batched import batched_controller
    from shipgnc.core.simulator import simulate
    from shipgnc.models.kvlcc2 import KVLCC2MMGPlant

    @dataclass(frozen=True)
    class Blows(KVLCC2MMGPlant):   # the yaw equation overflows 5 m along the path
        def symbolic_derivatives(self, x, u):
            import casadi as ca
            xdot = super().symbolic_derivatives(x, u)
            return ca.vertcat(xdot[:2], xdot[2] + ca.if_else(x[0] > 5.0, 1e308 * 1e308, 0.0), xdot[3:])

    scenario = parse_scenario(_scenario("kvlcc2"), "s")
    plant = Blows()
    for compile_step in (False, "auto"):
        result = simulate(scenario, make_designed_controller("vf-smc", scenario, plant), plant, seed=1,
                          compile_step=compile_step)
        assert result.status == "diverged" and not result.success, result.message
        assert result.message.startswith("numerical failure") and "NaN/inf" in result.message
        assert 0.0 < result.time[-1] < scenario.duration_s
    ctrl = make_designed_controller("vf-smc", scenario, plant)
    batched = simulate_batch([scenario], batched_controller([ctrl], [scenario], plant, [1]), plant, seeds=[1])[0]
    assert batched.status == "diverged" and batched.time[-1] == result.time[-1]
