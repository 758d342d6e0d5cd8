"""Simulator mechanics: zero-order hold, time-major arrays, events, failure reporting."""
import math

import numpy as np
import pytest

from shipgnc.core.registry import make_plant
from shipgnc.core.simulator import simulate
from shipgnc.research.plotting import plot_run
from tests.helpers import straight_scenario


class Constant:
    """Open-loop controller holding a fixed command."""

    name = "constant"

    def __init__(self, delta=0.1, bad_at=None, raise_at=None):
        self.delta, self.bad_at, self.raise_at = delta, bad_at, raise_at

    def reset(self, scenario, plant, seed=None):
        self.n = plant.propeller_for_speed(scenario.path.speed_mps)
        self.calls = 0

    def __call__(self, t, obs):
        self.calls += 1
        if self.raise_at is not None and t >= self.raise_at:
            raise RuntimeError("boom")
        if self.bad_at is not None and t >= self.bad_at:
            return (float("nan"), self.n), {"k": float(self.calls)}
        return (self.delta, self.n), {"k": float(self.calls)}


def test_zero_order_hold_matches_the_plant_step():
    sc = straight_scenario("nomoto", offset_m=0.0, duration_s=3.0)
    res = simulate(sc, Constant(0.2))
    plant = make_plant("nomoto")
    step = plant.step_function(sc.simulation.control_period_s, sc.simulation.substeps)
    x = res.states[0]
    for k in range(res.n - 1):
        x = np.asarray(step(x, res.commands[k])).ravel()
        assert np.array_equal(x, res.states[k + 1])
    assert res.time.shape == (31,) and res.time[-1] == pytest.approx(3.0)
    assert res.info["k"][0] == 1.0 and res.info["k"][-1] == res.info["k"][-2]


def test_commands_are_saturated_before_the_plant():
    res = simulate(straight_scenario("tanker-model", duration_s=2.0), Constant(5.0))
    assert np.all(res.series("delta_c") == pytest.approx(math.radians(35.0)))


def test_nan_command_is_reported_as_numerical_failure_not_plotted(tmp_path):
    res = simulate(straight_scenario("tanker-model", duration_s=5.0), Constant(0.1, bad_at=2.0))
    assert not res.success and res.status == "controller-error" and "non-finite" in res.message
    assert "t=2" in res.message
    assert np.all(np.isfinite(res.states))  # cut before the first bad row
    with pytest.raises(ValueError, match="failed run"):
        plot_run(res, tmp_path / "x")


def test_controller_exception_is_reported():
    res = simulate(straight_scenario("nomoto", duration_s=5.0), Constant(0.1, raise_at=1.0))
    assert not res.success and res.status == "controller-error"
    assert "RuntimeError: boom" in res.message and res.time[-1] == pytest.approx(1.0)


def test_arrival_and_collision_events():
    arrive = simulate(straight_scenario("nomoto", offset_m=0.0, duration_s=100.0, length_m=10.0), Constant(0.0))
    assert arrive.arrived and arrive.time[-1] < 25.0
    obstacle = {"shape": "circle", "center_m": [8.0, 0.0], "radius_m": 0.5}
    hit = simulate(straight_scenario("nomoto", offset_m=0.0, duration_s=60.0, obstacles=[obstacle]), Constant(0.0))
    assert hit.collided and hit.success
    assert hit.clearance_m[-1, 0] <= 0.0 < hit.clearance_m[-2, 0]  # stopped at first contact


def test_same_seed_same_result():
    from shipgnc.core.registry import make_controller
    sc = straight_scenario("tanker-model", offset_m=3.0, duration_s=20.0)
    a, b = simulate(sc, make_controller("vf-smc"), seed=7), simulate(sc, make_controller("vf-smc"), seed=7)
    assert np.array_equal(a.states, b.states)
    assert a.metadata["seed"] == 7 and a.metadata["versions"]["casadi"]


class ChangingInfo(Constant):
    """Info whose keys change: 'a' every step, 'b' only on even steps, 'c' instead of 'b' on
    steps that are multiples of 3 and odd (same count, other key), one dict object reused."""

    name = "changing-info"

    def reset(self, scenario, plant, seed=None):
        super().reset(scenario, plant, seed)
        self.shared = {}

    def __call__(self, t, obs):
        command, _ = super().__call__(t, obs)
        k = self.calls - 1
        info = self.shared   # the same object every step, mutated: the loop must copy it
        info.clear()
        info["a"] = float(k)
        if k % 2 == 0:
            info["b"] = 10.0 * k
        elif k % 3 == 0:
            info["c"] = -1.0 * k
        return command, info


def test_info_series_with_changing_keys_and_a_reused_dict():
    sc = straight_scenario("nomoto", offset_m=0.0, duration_s=2.0)
    res = simulate(sc, ChangingInfo(0.1))
    steps = np.arange(res.n - 1)
    assert list(res.info) == ["a", "b", "c"]    # in the order the keys first appear
    np.testing.assert_array_equal(res.info["a"][:-1], steps)
    b, c = res.info["b"][:-1], res.info["c"][:-1]
    even, odd3 = steps % 2 == 0, (steps % 2 == 1) & (steps % 3 == 0)
    np.testing.assert_array_equal(b[even], 10.0 * steps[even])
    assert np.all(np.isnan(b[~even]))
    np.testing.assert_array_equal(c[odd3], -1.0 * steps[odd3])
    assert np.all(np.isnan(c[~odd3]))


def test_info_series_with_the_same_keys_in_another_order():
    class Reordered(Constant):
        def __call__(self, t, obs):
            command, _ = super().__call__(t, obs)
            k = float(self.calls)
            return command, ({"x": k, "y": -k} if self.calls % 2 else {"y": -k, "x": k})
    res = simulate(straight_scenario("nomoto", offset_m=0.0, duration_s=1.0), Reordered(0.1))
    np.testing.assert_array_equal(res.info["x"][:-1], np.arange(1, res.n))
    np.testing.assert_array_equal(res.info["y"][:-1], -np.arange(1, res.n))


def test_info_series_with_as_many_keys_but_other_ones():
    class Swapped(Constant):
        def __call__(self, t, obs):
            command, _ = super().__call__(t, obs)
            k = float(self.calls)
            return command, ({"x": k, "y": -k} if self.calls % 2 else {"x": k, "z": 2 * k})
    res = simulate(straight_scenario("nomoto", offset_m=0.0, duration_s=1.0), Swapped(0.1))
    calls = np.arange(1, res.n)
    np.testing.assert_array_equal(res.info["x"][:-1], calls)
    y, z = res.info["y"][:-1], res.info["z"][:-1]
    np.testing.assert_array_equal(y[calls % 2 == 1], -calls[calls % 2 == 1])
    np.testing.assert_array_equal(z[calls % 2 == 0], 2 * calls[calls % 2 == 0])
    assert np.all(np.isnan(y[calls % 2 == 0])) and np.all(np.isnan(z[calls % 2 == 1]))
