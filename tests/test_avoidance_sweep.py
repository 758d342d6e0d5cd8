"""The turn sweep over static obstacles (``avoidance.sweep_static``, docs/AVOIDANCE.md).

A sluggish ship that has passed one obstacle turns back towards its path through every course
between its own and the vector-field course. The gate of eq. (21) tests only the desired
velocity, so with that course clear of the next obstacle the ship sailed into it, the side
being chosen (or flipped) once it was too close to turn. The sweep corrects the first course on
that turn that leads into a ConfP within the horizon instead.
"""
import math

import numpy as np
import pytest

from shipgnc.controllers.design import make_designed_controller
from shipgnc.controllers.obstacle_field import ObstacleField
from shipgnc.core.avoidance import AvoidanceSettings
from shipgnc.core.obstacles import Obstacle
from shipgnc.core.scenario import parse_scenario
from shipgnc.core.simulator import simulate

L, B = 2.58, 0.43


def _sweep_flag(obstacle, **settings) -> float:
    """Own ship at the origin at 0.5 m/s on course -60 deg, desired course +60 deg: the turn
    between them passes north (0 deg), where ``obstacle`` lies 10 m ahead."""
    info = {}
    ObstacleField([obstacle], AvoidanceSettings(**settings), L, B)(
        0.0, 0.0, math.radians(60.0), 0.5, math.radians(-60.0), info, t=0.0)
    return info.get("turn_sweep", 0.0)


def test_the_sweep_tests_static_obstacles_and_leaves_moving_ones_out():
    static = Obstacle("circle", (10.0, 0.0), radius_m=1.0)
    assert _sweep_flag(static) == 1.0
    assert _sweep_flag(static, sweep_static=False) == 0.0
    # a moving circle stays outside it (one crossing from starboard held the sweep on the far
    # side of every turn back: a full round turn)
    assert _sweep_flag(Obstacle("circle", (10.0, 0.0), radius_m=1.0, velocity_mps=(0.0, -0.1))) == 0.0
    # a turn that never points at the obstacle: nothing found
    beside = Obstacle("circle", (-10.0, 0.0), radius_m=1.0)
    assert _sweep_flag(beside) == 0.0


def test_sweep_static_is_a_validated_setting():
    with pytest.raises(ValueError, match="avoidance.sweep_static"):
        AvoidanceSettings(sweep_static="yes")
    assert AvoidanceSettings.from_mapping({"sweep_static": False}).sweep_static is False


# Random fields of experiments/monte_carlo_study.py (obstacles 12-32 m along a 40 m path) on
# which the designed vf-smc with the reach rule collided before the sweep: (plant, field,
# duration s). Fields 20-124 were traced while building it (the ship turning back to its path
# after the first obstacle met the second, its side chosen too late); 611-881 were drawn after
# it was fixed (fields 400-999), as were the nomoto and paper-tanker runs.
HARD = [("tanker-model", 20, 220.0), ("tanker-model", 88, 220.0), ("tanker-model", 110, 220.0),
        ("tanker-model", 611, 220.0), ("tanker-model", 781, 220.0), ("tanker-model", 881, 220.0),
        ("nomoto", 70, 300.0), ("nomoto", 236, 300.0), ("paper-tanker", 73, 300.0), ("paper-tanker", 118, 300.0)]


@pytest.mark.parametrize("plant, field, duration", HARD, ids=[f"{p}-{f}" for p, f, _ in HARD])
def test_a_second_obstacle_met_while_turning_back_is_avoided(plant, field, duration):
    from shipgnc.experiments.monte_carlo_study import random_field
    data = random_field(field)
    data["ship"]["model"] = plant
    data["duration_s"] = duration
    runs = {}
    for sweep in (False, True):
        data["avoidance"] = {"variant": "reach", "sweep_static": sweep}
        sc = parse_scenario(data)
        runs[sweep] = simulate(sc, make_designed_controller("vf-smc", sc), seed=field)
    assert runs[False].collided, "the hard member is no longer hard without the sweep: pick another field"
    res = runs[True]
    assert not res.collided and res.arrived, res.message
    assert float(np.min(res.clearance_m)) > 0.5
