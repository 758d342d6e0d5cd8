"""The compiled closed-loop twin (shipgnc.core.fused_loop, controllers/fused.py) against the Python
loop: the same states, commands, info series, status and message bit for bit on the hard members
of the class it takes (paths with hairpins and segments shorter than a step, a start beyond the
first segment, a switch radius, currents, cross-track errors where eq. (11)'s exponent passes
700 or is exactly 0, saturated rudders, arrival and timeout, four hulls, designed and default
controllers); everything else falls back to the Python controller; a twin whose first step
differs from the Python law is not used; a non-finite command is reported as the Python loop
reports it."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shipgnc.controllers import fused
from shipgnc.controllers.design import make_designed_controller
from shipgnc.controllers.smc import HeadingSMC
from shipgnc.core import fused_loop
from shipgnc.core.registry import make_controller, make_plant
from shipgnc.core.scenario import parse_scenario
from shipgnc.core.simulator import simulate

PLANTS = ("tanker-model", "paper-tanker", "kvlcc2", "esso-osaka-mss")


def _scenario(plant="tanker-model", waypoints=((0.0, 0.0), (80.0, 0.0)), start=(0.0, -5.0), heading_deg=0.0,
              speed=0.5, duration_s=60.0, current=(0.0, 0.0), obstacles=(), stop_on_arrival=True,
              arrival_radius_m=1.0):
    return parse_scenario({
        "name": "fused", "duration_s": duration_s, "ship": {"model": plant, "current_ned_mps": list(current)},
        "initial": {"position_m": list(start), "heading_deg": heading_deg, "speed_mps": speed},
        "path": {"waypoints_m": [list(w) for w in waypoints], "speed_mps": speed},
        "obstacles": [dict(o) for o in obstacles],
        "simulation": {"stop_on_arrival": stop_on_arrival, "arrival_radius_m": arrival_radius_m}})


@pytest.fixture
def count_fused(monkeypatch):
    """Counts the runs of the fused loop."""
    calls = []
    original = fused_loop.run_fused

    def counting(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)
    monkeypatch.setattr(fused_loop, "run_fused", counting)
    return calls


def assert_identical(a, b):
    assert (a.status, a.message, a.success, a.n) == (b.status, b.message, b.success, b.n)
    assert np.array_equal(a.states, b.states)
    assert np.array_equal(a.commands, b.commands)
    assert list(a.info) == list(b.info)
    for key in a.info:
        assert np.array_equal(a.info[key], b.info[key], equal_nan=True), key
    assert a.metadata["controller"] == b.metadata["controller"]


def both(sc, make, plant):
    """(fused run, Python run) of the controller ``make()`` builds."""
    fast = simulate(sc, make(), plant, compile_step=True)
    slow = simulate(sc, make(), plant, compile_step=True, fuse=False)
    return fast, slow


@st.composite
def cases(draw):
    plant = draw(st.sampled_from(PLANTS))
    L = make_plant(plant).hull_length_m
    scale = L / 2.58          # lengths drawn for the 2.58 m hull, scaled to the hull
    n_wp = draw(st.integers(2, 5))
    pts, x, y, course = [(0.0, 0.0)], 0.0, 0.0, 0.0
    for _ in range(n_wp - 1):
        # segments from shorter than a control step's travel to long ones; turns up to a hairpin
        length = draw(st.sampled_from([0.02, 0.5, 3.0, 15.0, 40.0])) * scale
        course += math.radians(draw(st.sampled_from([0.0, 30.0, -75.0, 120.0, 174.0, -174.0])))
        x, y = x + length * math.cos(course), y + length * math.sin(course)
        pts.append((x, y))
    where = draw(st.sampled_from(["offset", "on path", "beyond first", "far off"]))
    if where == "on path":       # y_e exactly 0 (the law's ratio == 0 branch)
        start, heading = (0.0, 0.0), math.degrees(math.atan2(pts[1][1], pts[1][0]))
    elif where == "beyond first":
        start, heading = (pts[1][0] + 0.3 * scale, pts[1][1]), draw(st.floats(-180, 180))
    elif where == "far off":     # |y_e| of 500 m scale: eq. (11)'s exponent above 700 (pi/2)
        start, heading = (0.0, draw(st.sampled_from([-1.0, 1.0])) * 600.0), draw(st.floats(-180, 180))
    else:
        start, heading = (0.0, draw(st.floats(-20.0, 20.0)) * scale), draw(st.floats(-180, 180))
    speed = draw(st.sampled_from([0.3, 0.5, 0.8])) * math.sqrt(scale)
    current = draw(st.sampled_from([(0.0, 0.0), (0.05, -0.1), (-0.2, 0.15)]))
    sc = _scenario(plant, pts, start, heading, speed, duration_s=draw(st.sampled_from([20.0, 80.0])) * math.sqrt(scale),
                   current=current, stop_on_arrival=draw(st.booleans()),
                   arrival_radius_m=draw(st.sampled_from([0.01, 1.0, 5.0])) * scale)
    params = {}
    if draw(st.booleans()):
        params["switch_radius_m"] = draw(st.sampled_from([0.5, 5.0])) * scale
    if draw(st.booleans()):
        params["drift_compensation"] = False
    if draw(st.booleans()):
        params["anti_windup"] = False
    designed = draw(st.booleans())
    return plant, sc, params, designed


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])   # the counter only grows
@given(cases())
def test_fused_equals_python_loop_bit_for_bit(count_fused, case):
    plant_name, sc, params, designed = case
    plant = make_plant(plant_name, current_ned_mps=sc.current_ned_mps)
    if designed:
        def make():
            return make_designed_controller("vf-smc", sc, make_plant(plant_name), **params)
    else:
        def make():
            return make_controller("vf-smc", sc, **params)
    before = len(count_fused)
    fast, slow = both(sc, make, plant)
    assert len(count_fused) == before + 1, "the fused loop did not run"
    assert_identical(fast, slow)


@pytest.mark.parametrize("designed", [False, True])
def test_segments_switch_and_integrators_saturate(count_fused, designed):
    """A zigzag path walked to its end: every segment switch, the rudder saturating with the
    integral frozen, arrival on the last waypoint; the controller's states after the run (the
    designed controller: with the heading reference model)."""
    sc = _scenario(waypoints=((0, 0), (30, 0), (30, 30), (0, 30), (0, 60)), start=(0.0, -8.0), heading_deg=90.0,
                   duration_s=400.0)
    plant = make_plant("tanker-model")
    if designed:
        ctl_fast, ctl_slow = (make_designed_controller("vf-smc", sc, plant) for _ in range(2))
        assert ctl_fast.autopilot.heading.use_reference
    else:
        ctl_fast, ctl_slow = make_controller("vf-smc"), make_controller("vf-smc")
    fast = simulate(sc, ctl_fast, plant, compile_step=True)
    slow = simulate(sc, ctl_slow, plant, compile_step=True, fuse=False)
    assert count_fused
    assert_identical(fast, slow)
    assert fast.status == "arrived"
    assert sorted(set(fast.info["segment"][:-1].tolist())) == [0.0, 1.0, 2.0, 3.0]
    assert np.any(np.abs(fast.commands[:, 0]) >= plant.actuators.rudder_max_rad - 1e-12)   # it saturates
    assert ctl_fast.autopilot.heading.z == ctl_slow.autopilot.heading.z
    assert ctl_fast.autopilot.speed.z == ctl_slow.autopilot.speed.z
    assert ctl_fast.guidance.tracker.k == ctl_slow.guidance.tracker.k == 3
    assert ctl_fast.autopilot.heading.psi_ref == ctl_slow.autopilot.heading.psi_ref
    assert ctl_fast.autopilot.heading.r_ref == ctl_slow.autopilot.heading.r_ref
    # a shorter run than the scenario's (simulate's duration_s): the same steps and message
    short = [simulate(sc, make_controller("vf-smc"), plant, compile_step=True, duration_s=7.25, fuse=f)
             for f in (True, False)]
    assert_identical(*short)
    assert short[0].message == "reached the scenario duration (7.25 s)"


@pytest.mark.parametrize("why", ["obstacle", "nomoto", "fuse=False", "compile_step=False", "los-smc", "ilos-smc",
                                 "wind", "subclass"])
def test_what_is_not_fused_runs_the_python_controller(count_fused, why):
    plant_name = "nomoto" if why == "nomoto" else "tanker-model"
    obstacles = [{"shape": "circle", "center_m": [40.0, 0.0], "radius_m": 3.0}] if why == "obstacle" else []
    sc = _scenario(plant_name, obstacles=obstacles, duration_s=20.0)
    if why == "wind":
        sc = parse_scenario({**_mapping(sc), "environment": {"wind": {"speed_mps": 1.0, "from_deg": 90.0}}})
    name = why if why in ("los-smc", "ilos-smc") else "vf-smc"
    kwargs = {"fuse": False} if why == "fuse=False" else {"compile_step": False} if why == "compile_step=False" else {}
    controller = make_controller(name, sc)
    if why == "subclass":   # a user's heading law derived from the paper's: its own __call__ may differ
        controller.autopilot.heading.__class__ = type("MyHeadingSMC", (HeadingSMC,), {})
    result = simulate(sc, controller, make_plant(plant_name), **kwargs)
    assert result.n > 1
    assert not count_fused, why


def _mapping(sc):
    return {"name": sc.name, "duration_s": sc.duration_s, "ship": {"model": sc.plant},
            "initial": {"position_m": list(sc.initial_position_m), "heading_deg": math.degrees(sc.initial_heading_rad),
                        "speed_mps": sc.initial_speed_mps},
            "path": {"waypoints_m": [list(w) for w in sc.path.waypoints_m], "speed_mps": sc.path.speed_mps}}


def test_a_twin_that_differs_on_the_first_step_is_not_used(count_fused, monkeypatch):
    """A twin built with another K (a scalar law changed without its twin): the first-step check
    finds it and the run is the Python loop's."""
    original = fused.fused_vf_smc

    def wrong(*args, **kwargs):
        twin = original(*args, **kwargs)
        if twin is not None:
            twin.params[fused._P["K"]] *= 1.0 + 1e-12
        return twin
    monkeypatch.setattr(fused_loop, "FUSERS", [wrong])
    sc = _scenario(duration_s=20.0)
    plant = make_plant("tanker-model")
    a = simulate(sc, make_controller("vf-smc"), plant, compile_step=True)
    b = simulate(sc, make_controller("vf-smc"), plant, compile_step=True, fuse=False)
    assert not count_fused
    assert_identical(a, b)


def test_non_finite_command_and_infinite_heading_are_reported_as_the_python_loop_does():
    """run_fused on a stand-in twin: a NaN command at step 3 ends the run as a controller error
    (the Python loop's message); an infinite heading (where observe raises) ends it at that step
    with no command, for finish_run to report as diverged."""
    nx = 8
    n_info = 2
    for bad_heading in (False, True):
        a = ca.SX.sym("a", nx + 1)
        p = ca.SX.sym("p", 1)
        step = a[nx]
        x_next = ca.vertcat(a[0] + 1.0, a[1], ca.if_else(step >= 2.0, math.inf, 0.0) if bad_heading else a[2],
                            a[3:nx], step + 1.0)
        d = ca.if_else(step >= 3.0, math.nan, 0.1) if not bad_heading else ca.if_else(step >= 3.0, math.nan, 0.1)
        out = ca.vertcat(d, 2.0, d, 2.0, step, 2.0 * step, 0.0, 1e9, -1.0)
        fn = ca.Function("stand_in", [a, p], [x_next, out])
        twin = fused_loop.FusedTwin("stand-in", fn, np.zeros(1), ("k", "twice"), lambda p, k: None,
                                    lambda x, y: 0, lambda k: math.inf, lambda a: None, lambda x0: [0.0])
        sc = _scenario(duration_s=2.0, stop_on_arrival=False)
        plant = make_plant("tanker-model")
        states, commands = np.zeros((21, nx)), np.zeros((21, 2))
        info, last, status, message, success = fused_loop.run_fused(twin, sc, plant, states, commands, 20)
        assert last == 3
        assert np.array_equal(info["k"][:3], [0.0, 1.0, 2.0]) and np.isnan(info["k"][3])
        assert np.array_equal(states[1:4, 0], [1.0, 2.0, 3.0])
        if bad_heading:
            assert (status, success) == ("timeout", True)   # finish_run finds the inf state: diverged
        else:
            assert (status, success) == ("controller-error", False)
            assert message == "controller stand-in returned a non-finite command (nan, 2.0) at t=0.30 s"


def test_a_feed_forward_that_fails_is_reported_by_the_python_loop(monkeypatch):
    """The twin solves the propeller feed-forward when it is built; if that raises, the run is the
    Python loop's, which reports the controller error at t = 0 instead of raising."""
    sc = _scenario(duration_s=5.0)
    plant = make_plant("tanker-model")
    ctl = make_controller("vf-smc")

    original = type(plant).propeller_for_speed
    calls = []

    def broken(self, speed_mps):   # the initial state's call succeeds, the controller's fails
        calls.append(speed_mps)
        if len(calls) > 1:
            raise ValueError("no self-propulsion point")
        return original(self, speed_mps)
    monkeypatch.setattr(type(plant), "propeller_for_speed", broken)
    result = simulate(sc, ctl, plant, compile_step=True)
    assert result.status == "controller-error" and not result.success
    assert "no self-propulsion point" in result.message and "t=0.00 s" in result.message


def test_building_the_twin_is_kept_out_of_the_wall_time(monkeypatch):
    """A twin that takes 0.5 s to load or compile (a stand-in for the first compile): the run's
    wall_time_s is the loop's, not the build's (as for the NMPC's compile)."""
    import time
    original = fused.fused_vf_smc

    def slow(*args, **kwargs):
        time.sleep(0.5)
        return original(*args, **kwargs)
    monkeypatch.setattr(fused_loop, "FUSERS", [slow])
    calls = []
    monkeypatch.setattr(fused_loop, "run_fused", lambda *a, **k: calls.append(1) or _original_run_fused(*a, **k))
    sc = _scenario(duration_s=20.0)
    result = simulate(sc, make_controller("vf-smc"), make_plant("tanker-model"), compile_step=True)
    assert calls, "the fused loop did not run"
    assert result.wall_time_s < 0.25, result.wall_time_s


_original_run_fused = fused_loop.run_fused
