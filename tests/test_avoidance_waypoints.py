"""Obstacles across a leg shortly after a waypoint: the designed wheel-over point.

The reach rule of the avoidance (docs/AVOIDANCE.md) looks along the desired velocity, which turns
onto the next leg only when the path tracker switches segments. Switching at the waypoint itself
(``switch_radius_m = 0``, the factory default) lets an obstacle across the next leg first come
into view closer than the plant's advance. The per-plant design (controllers/design.py) switches
one advance A (35 deg turning circle) before the waypoint, a ship's wheel-over point.

The hard members are three layouts a stress run over unseen layouts found (multi-leg paths, an
obstacle across a leg 7-43 m after its waypoint: inside the start-clear and open-passage rules of
the avoidable class): the designed controller with the switch at the waypoint collides on each.
Multi-leg paths are not yet inside the avoidable class: with the wheel-over point a random
family of them still collides now and then (docs/AVOIDANCE.md, "Paths with turns", gives the
measured rates); these cases keep the improvement from regressing.
"""
import numpy as np
import pytest

from shipgnc.controllers.design import design, make_designed_controller
from shipgnc.core.registry import make_plant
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
    at_waypoint = simulate(sc, make_designed_controller("vf-smc", sc, plant, switch_radius_m=0.0), plant)
    assert at_waypoint.collided, "the hard member is no longer hard: pick another layout"
    res = simulate(sc, make_designed_controller("vf-smc", sc, plant), plant)
    assert not res.collided and res.arrived, res.message
    assert float(np.min(res.clearance_m)) > 0.0
