"""NMPC: path convergence, no collision, hard rudder limits, counted failures, NLP built once."""
from __future__ import annotations

import math

import numpy as np
import pytest

from shipgnc.controllers.nmpc import NMPC, ellipse_matrix
from shipgnc.controllers.velocity_obstacle import ConflictDomain
from shipgnc.core.metrics import summarize
from shipgnc.core.registry import make_controller, make_plant
from shipgnc.core.scenario import builtin_scenarios, load_scenario
from shipgnc.core.simulator import simulate
from tests.helpers import straight_scenario

FAST = {"horizon": 20, "dt_s": 1.0}  # the same 20 s preview as the default 40 x 0.5 s, cheaper


def scenario(duration=60.0, start=(0.0, -3.0), obstacles=(), plant="tanker-model", current=(0.0, 0.0)):
    """200 m straight path north, starting at ``start`` = (0, y) (m)."""
    return straight_scenario(plant, offset_m=-start[1], duration_s=duration, length_m=200.0, obstacles=obstacles,
                             current_ned_mps=current)


def check_limits(result, plant):
    act = plant.actuators
    assert np.max(np.abs(result.series("delta"))) <= act.rudder_max_rad + 1e-9
    assert np.max(np.abs(result.series("delta_c"))) <= act.rudder_max_rad + 1e-9
    # commanded rudder moves at most rate_max per control period (hard constraint of the NLP)
    dc = np.diff(result.series("delta_c")[:-1])
    assert np.max(np.abs(dc)) <= act.rudder_rate_max_rad_s * result.metadata["control_period_s"] + 1e-9
    flags = result.info["solve_failed"][:-1]
    assert set(np.unique(flags)) <= {0.0, 1.0}
    assert np.all(np.isfinite(result.info["solve_time_s"][:-1]))


def distinct_builtin_scenarios():
    """Built-in scenarios, dropping those that differ only in the VO risk gate (unused by NMPC)
    and the encounter scenarios with moving targets (Imazu, head-on...: tests/test_colreg*.py and
    experiments/imazu_table.py cover them)."""
    seen, out = set(), []
    for name in builtin_scenarios():
        sc = load_scenario(name)
        if any(o.is_moving for o in sc.obstacles):
            continue
        key = (sc.path, sc.obstacles, sc.initial_position_m, sc.initial_heading_rad, sc.current_ned_mps)
        if key not in seen:
            seen.add(key)
            out.append(name)
    return out


#: a known limitation, kept visible: in the walled pool (paper-tanker, path through the obstacle
#: centre) the NMPC takes the 3.4 m corridor between the obstacle's and the west wall's keep-outs
#: and its 20 s preview cannot turn the ship out of it in time (vf-smc passes; docs/BASELINES.md)
KNOWN_COLLISIONS = {"pool-test": "NMPC squeezes between the obstacle and the pool wall"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(reason=KNOWN_COLLISIONS[n], strict=True))
                                  if n in KNOWN_COLLISIONS else n for n in distinct_builtin_scenarios()])
def test_converges_without_collision_on_builtin_scenarios(name):
    sc = load_scenario(name)
    plant = make_plant(sc.plant)
    # paper-tanker (the paper scenarios' plant) regains the path about 150 s after the obstacles
    result = simulate(sc, NMPC(**FAST), duration_s=min(sc.duration_s, 200.0))
    m = summarize(result)
    assert result.success and not result.collided
    if sc.obstacles:
        assert m["min_clearance_m"] > 0.0
    assert m["final_abs_cross_track_m"] < 0.3
    assert m["solve_failures"] == int(np.sum(result.info["solve_failed"][:-1]))
    check_limits(result, plant)


def test_offset_start_converges_and_every_solve_is_accounted_for():
    sc = scenario(80.0)
    result = simulate(sc, make_controller("nmpc", sc, **FAST))
    ye = result.cross_track_m
    assert abs(ye[0]) == pytest.approx(3.0)
    assert np.max(np.abs(ye[result.time >= 60.0])) < 0.1
    assert summarize(result)["solve_failures"] == 0
    check_limits(result, make_plant("tanker-model"))


def test_obstacle_on_the_path_is_passed_with_clearance():
    obstacle = {"shape": "circle", "center_m": [25.0, 0.0], "radius_m": 1.0}
    sc = scenario(90.0, start=(0.0, 0.0), obstacles=[obstacle])
    result = simulate(sc, NMPC(**FAST))
    assert not result.collided
    assert float(np.min(result.clearance_m)) > 0.2
    # it went round and came back
    assert np.max(np.abs(result.cross_track_m)) > 1.0
    assert abs(result.cross_track_m[-1]) < 0.5


def test_failed_solves_are_counted_and_the_fallback_keeps_sailing():
    sc = scenario(20.0)
    result = simulate(sc, NMPC(max_iter=1, **FAST))  # one iteration cannot converge
    m = summarize(result)
    assert result.success
    assert m["solve_failures"] > 0
    assert m["solve_failures"] == int(np.sum(result.info["solve_failed"][:-1]))
    check_limits(result, make_plant("tanker-model"))


def test_nlp_is_built_once_and_reused_across_steps_and_resets():
    sc = scenario(5.0)
    plant = make_plant(sc.plant)
    ctrl = NMPC(**FAST)
    ctrl.reset(sc, plant)
    solver = ctrl.solver_
    obs = plant.observe(plant.initial_state(0.0, -3.0, 0.0, 0.5))
    ctrl(0.0, obs)
    ctrl(0.1, obs)
    assert ctrl.solver_ is solver
    ctrl.reset(sc, plant)
    assert ctrl.solver_ is solver


def _first_move(solver):
    sc = scenario(5.0)
    plant = make_plant(sc.plant)
    obs = plant.observe(plant.initial_state(0.0, -3.0, 0.0, 0.5))
    ctrl = NMPC(solver=solver, **FAST)
    ctrl.reset(sc, plant)
    (d, _), info = ctrl(0.0, obs)
    return d, info


def test_ipopt_first_move_turns_towards_the_path():
    d, info = _first_move("ipopt")
    assert info["solve_failed"] == 0.0
    assert d > 0.0  # 3 m to port of the path: turn to starboard


@pytest.mark.parametrize("solver", ["fatrop", "sqpmethod"])
def test_other_solvers_find_ipopts_optimum(solver):
    # a second, differently built solver (structure-exploiting interior point; SQP with qrqp)
    # on the same NLP must land on the same first move
    d_ref, _ = _first_move("ipopt")
    d, info = _first_move(solver)
    assert info["solve_failed"] == 0.0
    assert d == pytest.approx(d_ref, abs=1e-4)


def test_ellipse_matrix_puts_the_confp_boundary_at_one():
    dom = ConflictDomain((0.0, 0.0), 3.0, 1.0, math.radians(30.0))
    m11, m12, m22 = ellipse_matrix(dom)
    for t in np.linspace(0, 2 * math.pi, 7):
        a, b = 3.0 * math.cos(t), 1.0 * math.sin(t)  # obstacle frame
        c, s = math.cos(dom.orientation_rad), math.sin(dom.orientation_rad)
        dx, dy = c * a - s * b, s * a + c * b
        assert m11 * dx * dx + 2 * m12 * dx * dy + m22 * dy * dy == pytest.approx(1.0)


def test_bad_parameters_raise_value_error():
    with pytest.raises(ValueError, match="solver"):
        NMPC(solver="snopt")
    with pytest.raises(ValueError, match="horizon"):
        NMPC(horizon=1)
    with pytest.raises(ValueError, match="dt_s"):
        NMPC(dt_s=-1.0)


def test_deterministic():
    sc = scenario(10.0)
    a = simulate(sc, NMPC(**FAST))
    b = simulate(sc, NMPC(**FAST))
    assert np.array_equal(a.states, b.states)



def _spinning():
    """Fuzz finds (designed NMPC, fatrop): the paper-tanker started at 0.2 m/s turning at 20 deg/s,
    where the identified model's RK4 over 0.5 s blew up to NaN, and at 3 m/s on a path of short
    legs, where a trial point's n3 r^3 overflowed to inf. fatrop froze on both (casadi/casadi#3857)."""
    from shipgnc.core.scenario import parse_scenario
    base = {"ship": {"model": "paper-tanker"}}
    return [parse_scenario({**base, "name": "spinning", "duration_s": 5.0,
                            "initial": {"position_m": [0.0, 0.2], "heading_deg": 32.0, "speed_mps": 0.2,
                                        "yaw_rate_deg_s": -19.8},
                            "path": {"waypoints_m": [[0.0, 0.0], [-1.5, 5.7]], "speed_mps": 0.2}}),
            parse_scenario({**base, "name": "fast-legs", "duration_s": 20.0,
                            "ship": {"model": "paper-tanker", "current_ned_mps": [0.178, -0.227]},
                            "initial": {"position_m": [0.859, 1.995], "heading_deg": 276.75, "speed_mps": 3.0,
                                        "yaw_rate_deg_s": 5.663},
                            "path": {"waypoints_m": [[0.0, 0.0], [3.423, -3.498], [0.795, -11.113], [-1.728, 0.123],
                                                     [-12.363, -9.303]], "speed_mps": 3.0}})]


def test_the_control_model_saturates_its_yaw_rate_and_is_eq7_below_it():
    """The NLP's RK4 map F is eq. (7) with the yaw rate saturated at R_MODEL_MAX_RAD_S: where the
    RK4 stages stay below it (up to 0.1 rad/s for this stiff model over 0.5 s), F equals an RK4
    step of eq. (7) computed here from models.equations (to 1e-12); at a wild trial point
    (r = 1e103 rad/s, where n3 r^3 overflows) it stays finite."""
    from shipgnc.controllers import nmpc
    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.models.equations import kinematics, nomoto_rate, rk4
    sc = _spinning()[0]
    plant = make_plant("paper-tanker")
    ctrl = make_designed_controller("nmpc", sc, plant)
    ctrl.reset(sc, plant, 0)
    F, th = ctrl.built_["F"], ctrl.theta
    m = ctrl.model
    pm = np.array([0.5, 0.01, 0.02, -0.03, 0.001])

    def f(z, d):
        xd, yd, psid = kinematics(z[2], pm[0], pm[1], z[3], (pm[2], pm[3]))
        return np.array([xd, yd, psid, nomoto_rate(z[3], d, m.T_s, m.K_per_s, m.n3_s2_per_rad2, m.n1,
                                                   m.b0_rad_s + pm[4]), 0.0])
    for r in (-0.1, -0.03, 0.0, 0.05, 0.1):
        z = np.array([1.0, -2.0, 0.3, r, 0.1])
        want = rk4(f, z, 0.2, ctrl.dt_s)
        want[4] = 0.2
        assert np.allclose(np.asarray(F(z, 0.2, pm, th)).ravel(), want, rtol=1e-12, atol=1e-12)
    wild = np.asarray(F(np.array([1.0, -2.0, 0.3, 1e103, 0.1]), 0.2, pm, th)).ravel()
    assert np.all(np.isfinite(wild[[0, 1, 3, 4]])) and nmpc.R_MODEL_MAX_RAD_S < 2.0


@pytest.mark.parametrize("case", [0, 1], ids=["spinning", "fast-legs"])
def test_the_fuzzed_runs_that_froze_fatrop_complete(case):
    from shipgnc.controllers.design import make_designed_controller
    sc = _spinning()[case]
    plant = make_plant("paper-tanker")
    ctrl = make_designed_controller("nmpc", sc, plant)
    assert ctrl.solver_name == "fatrop" and ctrl.model.n3_s2_per_rad2 > 500.0   # designed at each speed
    result = simulate(sc, ctrl, plant)
    assert result.success and result.status in ("timeout", "arrived"), result.message
    assert result.info["solve_failed"][:-1].mean() < 0.5


def test_an_observation_that_is_not_finite_is_never_handed_to_the_solver(monkeypatch):
    """A step whose guess or parameters are not finite (here a NaN heading)
    is a failed solve (the fallback holds the last command), never a solver call: fatrop, given
    NaN, looped without end."""
    from shipgnc.controllers import nmpc
    from shipgnc.controllers.design import make_designed_controller
    sc = _spinning()[0]
    plant = make_plant("paper-tanker")
    ctrl = make_designed_controller("nmpc", sc, plant)
    ctrl.reset(sc, plant, 0)
    obs = plant.observe(plant.initial_state(0.0, 0.2, math.nan, 0.2, 0.0))

    def never(self, **inputs):   # the real solver might not return on these inputs
        raise AssertionError("the solver was handed inputs that are not finite")
    monkeypatch.setattr(nmpc.SolverBuffer, "__call__", never)
    (delta, _), info = ctrl(0.0, obs)
    assert info["solve_failed"] == 1.0 and delta == 0.0
