"""Obstacles across a leg shortly after a waypoint: the wheel-over point and the look-ahead switch.

The reach rule of the avoidance (docs/AVOIDANCE.md) looks along the desired velocity, which turns
onto the next leg only when the path tracker switches segments. Switching at the waypoint itself
(``switch_radius_m = 0``, the factory default) lets an obstacle across the next leg first come
into view closer than the plant's advance. Two rules act on it:

* the per-plant design (controllers/design.py) switches one advance A (35 deg turning circle)
  before the waypoint, a ship's wheel-over point;
* the look-ahead switch of the vector-field guidance and of ``los-smc-vo`` (``path_lookahead``, on
  by default, controllers/path_lookahead.py): within
  the reach horizon H of a segment's end, the next leg is tested by the reach rule, and an
  obstacle beyond the waypoint that it would meet within H makes the guidance take up the next
  leg at once.

``HARD``: three layouts of the first stress run (an obstacle across a leg 7-43 m after its
waypoint), each colliding with the designed controller switching at the waypoint without the
look-ahead. ``AFTER_TURN``: the hard members of the class the look-ahead switch was built for, from
a second stress run (/work/scratch/multileg, seeds 5050): a rectangle across the leg after a
60-120 deg turn, its ConfP 0.8-2.3 L after the waypoint, on four plants; each collides without the
look-ahead and passes with it. The measured rates are in docs/AVOIDANCE.md, "Paths with turns".
The turn sweep over static obstacles (``avoidance.sweep_static``, added later) passes every one
of these layouts on its own as well; the premise runs switch it off.
"""
import numpy as np
import pytest

from shipgnc.controllers.design import design, make_designed_controller
from shipgnc.core.registry import make_controller, make_plant
from shipgnc.core.scenario import parse_scenario
from shipgnc.core.simulator import simulate

# (plant, speed m/s, duration s, waypoints, obstacles): found by the stress run (seed 404)
HARD = [
    ('paper-tanker', 0.5, 773.1, [[0.0, 0.0], [31.376, 0.0], [45.454, 97.966], [102.805, 159.883]],
     [{'shape': 'rectangle',
       'sigma_m': [2.34, 0.3922], 'center_m': [58.5881, 114.9857],
       'size_m': [7.9862, 1.358], 'orientation_deg': 19.1713}]),
    ('tanker-model', 0.5, 452.4, [[0.0, 0.0], [32.931, 0.0], [65.885, 32.874], [69.061, 78.945]],
     [{'shape': 'rectangle',
       'sigma_m': [6.1811, 0.6525], 'center_m': [41.2133, 6.7279],
       'size_m': [2.0758, 1.9519], 'orientation_deg': -67.4335}]),
    ('kvlcc2', 1.179, 501.7, [[0.0, 0.0], [87.024, 0.0], [195.076, 60.513], [236.618, -49.659]],
     [{'shape': 'rectangle',
       'sigma_m': [3.8016, 0.0934], 'center_m': [212.4731, 13.4553],
       'size_m': [6.2491, 2.7909], 'orientation_deg': -119.3527}]),
]


# (plant, controller, speed m/s, duration s, waypoints, obstacles): control period 0.2 s
AFTER_TURN = [
    ('paper-tanker', 'designed', 0.5, 836.8, [[0.0, 0.0], [31.948, 0.0], [-12.2006, 99.6513], [-66.4164, 25.9295]],
     [{'shape': 'rectangle', 'sigma_m': [0.1614, 0.1831], 'center_m': [30.1453, 4.4669], 'size_m': [3.0409, 1.325],
       'orientation_deg': 212.8608}]),
    ('nomoto', 'designed', 0.5, 918.7,
     [[0.0, 0.0], [31.3485, 0.0], [24.551, 85.8803], [109.1035, 69.6044], [121.0833, 19.4143]],
     [{'shape': 'rectangle', 'sigma_m': [1.246, 0.1114], 'center_m': [30.4599, 84.2992], 'size_m': [7.7137, 2.2259],
       'orientation_deg': 87.8543}]),
    ('tanker-model', 'factory', 0.5, 492.7, [[0.0, 0.0], [33.1633, 0.0], [10.4383, -39.8077], [-32.9674, -1.5652]],
     [{'shape': 'rectangle', 'sigma_m': [3.3, 5.2983], 'center_m': [5.4714, -35.5646], 'size_m': [4.816, 1.0767],
       'orientation_deg': 217.9522}]),
    ('kvlcc2', 'factory', 1.179, 537.6, [[0.0, 0.0], [75.9821, 0.0], [42.3681, -149.8342], [155.5498, -196.941]],
     [{'shape': 'rectangle', 'sigma_m': [1.4119, 0.3838], 'center_m': [53.2152, -156.3225],
       'size_m': [22.2853, 1.5861], 'orientation_deg': 58.9405}]),
]


#: the turn sweep over static obstacles off (AvoidanceSettings.sweep_static): the premise runs
#: show the look-ahead and the wheel-over switch on their own
NO_SWEEP = {"sweep_static": False}


def _scenario(plant, speed, duration, waypoints, obstacles, period=0.1):
    return parse_scenario({"name": "after-turn", "duration_s": duration, "ship": {"model": plant},
                           "simulation": {"control_period_s": period},
                           "initial": {"position_m": [0.0, 0.0], "heading_deg": 0.0, "speed_mps": speed},
                           "path": {"waypoints_m": waypoints, "speed_mps": speed}, "obstacles": obstacles})


def test_the_design_switches_one_advance_before_the_waypoint():
    rec = design("tanker-model", "vf-smc")
    assert rec["parameters"]["switch_radius_m"] == pytest.approx(rec["measured"]["advance_m"])
    assert 0.0 < rec["measured"]["advance_m"] < rec["measured"]["tactical_diameter_m"]
    assert design("paper-tanker", "los-smc")["parameters"]["switch_radius_m"] > 0.0


@pytest.mark.parametrize("case", HARD, ids=[c[0] for c in HARD])
def test_an_obstacle_just_after_a_turn_is_avoided(case):
    plant_name, speed, duration, waypoints, obstacles = case
    sc = _scenario(plant_name, speed, duration, waypoints, obstacles)
    plant = make_plant(plant_name)
    # hard without the three rules (the turn sweep over static obstacles covers the class too)
    at_waypoint = simulate(sc, make_designed_controller("vf-smc", sc, plant, switch_radius_m=0.0,
                                                        path_lookahead=False, avoidance=NO_SWEEP), plant)
    assert at_waypoint.collided, "the hard member is no longer hard: pick another layout"
    swept = simulate(sc, make_designed_controller("vf-smc", sc, plant, switch_radius_m=0.0,
                                                  path_lookahead=False), plant)
    assert not swept.collided, swept.message
    for params in ({}, {"switch_radius_m": 0.0}, {"path_lookahead": False}):
        res = simulate(sc, make_designed_controller("vf-smc", sc, plant, **params), plant)
        assert not res.collided and res.arrived, (params, res.message)
        assert float(np.min(res.clearance_m)) > 0.0


def _controller(kind, sc, plant, name="vf-smc", **params):
    if kind == "designed":
        return make_designed_controller(name, sc, plant, **params)
    return make_controller(name, None, **params)


# los-smc-vo shares the look-ahead switch (controllers/path_lookahead.py); the first three layouts
# are hard for it too (the kvlcc2 one it passes without the switch)
AFTER_TURN_RUNS = [(c, "vf-smc") for c in AFTER_TURN] + [(c, "los-smc-vo") for c in AFTER_TURN[:3]]


@pytest.mark.parametrize("case, name", AFTER_TURN_RUNS, ids=[f"{c[0]}-{n}" for c, n in AFTER_TURN_RUNS])
def test_an_obstacle_right_after_a_sharp_turn_is_avoided_with_the_look_ahead(case, name):
    plant_name, kind, speed, duration, waypoints, obstacles = case
    sc = _scenario(plant_name, speed, duration, waypoints, obstacles, period=0.2)
    plant = make_plant(plant_name)
    without = simulate(sc, _controller(kind, sc, plant, name, path_lookahead=False, avoidance=NO_SWEEP), plant)
    assert without.collided, "the hard member is no longer hard: pick another layout"
    swept = simulate(sc, _controller(kind, sc, plant, name, path_lookahead=False), plant)
    assert not swept.collided, swept.message   # the turn sweep alone passes too
    res = simulate(sc, _controller(kind, sc, plant, name), plant)
    assert not res.collided and res.arrived, res.message
    assert float(np.min(res.clearance_m)) > 0.0
    # the rule, not chance: the ship left a segment before its switch point
    seg, switch = res.info["segment"], _controller(kind, sc, plant, name).guidance.switch_radius_m
    early = []
    for j in np.flatnonzero(np.diff(seg)) + 1:
        k = int(seg[j]) - 1
        _, s, _ = sc.path.cross_track(float(res.states[j - 1, 0]), float(res.states[j - 1, 1]), k)
        early.append(s < sc.path.segment(k)[3] - switch - 1.0)
    assert any(early)


def test_the_look_ahead_switch_never_acts_on_a_single_leg_or_without_obstacles():
    """One segment: the guidance with and without the rule gives the same floats."""
    sc = _scenario("tanker-model", 0.5, 120.0, [[0.0, 0.0], [60.0, 0.0]],
                   [{"shape": "circle", "center_m": [25.0, 0.3], "radius_m": 1.5}], period=0.2)
    plant = make_plant("tanker-model")
    a = simulate(sc, make_controller("vf-smc", None), plant)
    b = simulate(sc, make_controller("vf-smc", None, path_lookahead=False), plant)
    assert np.array_equal(a.states, b.states)
    free = _scenario("tanker-model", 0.5, 200.0, AFTER_TURN[2][4], [], period=0.2)
    a = simulate(free, make_controller("vf-smc", None), plant)
    b = simulate(free, make_controller("vf-smc", None, path_lookahead=False), plant)
    assert np.array_equal(a.states, b.states)
    for scen in (sc, free):
        a = simulate(scen, make_controller("los-smc-vo", None), plant)
        b = simulate(scen, make_controller("los-smc-vo", None, path_lookahead=False), plant)
        assert np.array_equal(a.states, b.states)
