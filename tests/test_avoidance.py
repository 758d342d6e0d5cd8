"""Obstacle avoidance: eqs. (18), (21)-(23) by hand, the symmetric case, the paper's scenarios and
a property test over random obstacle layouts."""
import math

import numpy as np
import pytest

from shipgnc.controllers.obstacle_field import (AvoidanceSettings, ObstacleField, gaussian, gaussian_coefficients,
                                        repelling_correction, repelling_side)
from shipgnc.controllers.velocity_obstacle import ConflictDomain, cone, cone_edges, in_velocity_obstacle
from shipgnc.core.metrics import summarize
from shipgnc.core.registry import make_controller
from shipgnc.core.scenario import Obstacle, ScenarioError, load_scenario, parse_scenario
from shipgnc.core.simulator import simulate

L, B = 2.58, 0.43
PAPER = ["paper-a", "paper-b", "paper-c", "paper-d", "paper-multi-round", "paper-multi-rect", "pool-test"]


# --- eq. (18) -------------------------------------------------------------------------------
def test_gaussian_coefficients_hand_values():
    a, b, c = gaussian_coefficients(2.0, 1.0, 0.0)
    assert (a, b, c) == pytest.approx((1 / 8, 0.0, 1 / 2))
    a, b, c = gaussian_coefficients(2.0, 1.0, math.pi / 2)
    assert (a, b, c) == pytest.approx((1 / 2, 0.0, 1 / 8), abs=1e-15)
    # 45 deg: a = c = (1/8 + 1/2)/2, b = 1/16 - 1/4
    a, b, c = gaussian_coefficients(2.0, 1.0, math.pi / 4)
    assert a == pytest.approx(0.3125) and c == pytest.approx(0.3125) and b == pytest.approx(-0.1875)


@pytest.mark.parametrize("gamma_deg", [0.0, 30.0, 75.0, 120.0, -40.0])
def test_gaussian_is_the_rotated_obstacle_frame_form(gamma_deg):
    """G equals exp(-(along^2/(2 sx^2) + across^2/(2 sy^2))) in the obstacle frame."""
    g = math.radians(gamma_deg)
    abc = gaussian_coefficients(3.0, 1.2, g)
    rng = np.random.default_rng(1)
    for dx, dy in rng.normal(size=(20, 2)) * 3:
        along = dx * math.cos(g) + dy * math.sin(g)
        across = -dx * math.sin(g) + dy * math.cos(g)
        assert gaussian(abc, dx, dy) == pytest.approx(math.exp(-(along ** 2 / 18.0 + across ** 2 / 2.88)))
    # long axis really along gamma_o: the field reaches further along it
    assert gaussian(abc, 2 * math.cos(g), 2 * math.sin(g)) > gaussian(abc, -2 * math.sin(g), 2 * math.cos(g))


# --- eqs. (21)-(23) -------------------------------------------------------------------------
def test_cone_half_angle_and_normals_hand_values():
    dom = ConflictDomain((10.0, 0.0), 5.0, 5.0, 0.0)      # circle of radius 5 m, ship at origin
    (a_left, a_right), pl, pr = cone(dom, 0.0, 0.0)
    assert a_left == pytest.approx(math.asin(0.5)) == pytest.approx(math.pi / 6)  # eq. (23)
    assert a_right == pytest.approx(a_left)
    # P_left = R(pi/2 - alpha) P/|P|, P_right = R(alpha - pi/2) P/|P| with P/|P| = (1, 0)
    assert pl == pytest.approx((math.cos(math.pi / 3), math.sin(math.pi / 3)))
    assert pr == pytest.approx((math.cos(-math.pi / 3), math.sin(-math.pi / 3)))


@pytest.mark.parametrize("angle_deg,inside", [(0.0, True), (29.9, True), (-29.9, True), (30.1, False),
                                              (-30.1, False), (90.0, False), (180.0, False)])
def test_cone_membership_at_the_edges(angle_deg, inside):
    dom = ConflictDomain((10.0, 0.0), 5.0, 5.0, 0.0)
    a = math.radians(angle_deg)
    assert in_velocity_obstacle(dom, 0.0, 0.0, math.cos(a), math.sin(a)) is inside
    assert in_velocity_obstacle(dom, 0.0, 0.0, 0.0, 0.0) is False  # a ship at rest is not at risk


def test_rotated_conflict_domain_exact_tangent_cone():
    # ellipse a = 4 m along 90 deg (east), b = 1 m: seen from 10 m south on its minor axis the
    # tangent half-angle is atan(a / sqrt(d^2 - b^2)) (hand geometry), not asin(a/d)
    dom = ConflictDomain((10.0, 0.0), 4.0, 1.0, math.pi / 2)
    (a_left, a_right), _, _ = cone(dom, 0.0, 0.0)
    assert a_left == pytest.approx(math.atan(4.0 / math.sqrt(99.0)))
    assert a_right == pytest.approx(a_left)
    # seen from 10 m west along its major axis: atan(b / sqrt(d^2 - a^2)), wider than asin(b/d)
    (b_left, b_right), _, _ = cone(dom, 10.0, -10.0)
    assert b_left == pytest.approx(math.atan(1.0 / math.sqrt(84.0)))
    assert b_left > math.asin(0.1)
    # rotated off-axis view: the cone is asymmetric and each edge is tangent to the ellipse
    dom2 = ConflictDomain((0.0, 0.0), 4.0, 1.0, math.radians(30))
    base, al, ar = cone_edges(dom2, -8.0, -3.0)
    assert al != pytest.approx(ar)
    for edge in (base - al, base + ar):
        ts = np.linspace(0.0, 60.0, 60001)
        px, py = -8.0 + ts * math.cos(edge), -3.0 + ts * math.sin(edge)
        c, s_ = math.cos(math.radians(30)), math.sin(math.radians(30))
        q = ((c * px + s_ * py) / 4.0) ** 2 + ((-s_ * px + c * py) / 1.0) ** 2
        assert q.min() == pytest.approx(1.0, abs=1e-3)   # the edge ray just touches the ellipse
    assert in_velocity_obstacle(dom, 0.0, 0.0, 1.0, math.tan(math.radians(20)))
    assert not in_velocity_obstacle(dom, 10.0, -10.0, 1.0, 1.0)


def test_ship_inside_conflict_domain():
    dom = ConflictDomain((0.0, 0.0), 3.0, 3.0, 0.0)
    (a_left, a_right), _, _ = cone(dom, 1.0, 0.5)
    assert a_left == a_right == pytest.approx(math.pi / 2)
    assert in_velocity_obstacle(dom, 1.0, 0.5, -1.0, 0.0)      # toward the centre: at risk
    assert not in_velocity_obstacle(dom, 1.0, 0.5, 1.0, 0.2)   # moving out: not


def test_conflict_domain_contains_the_obstacle_plus_hull():
    circ = Obstacle("circle", (0.0, 0.0), radius_m=1.0)
    dom = ConflictDomain.around(circ, 1.3)
    assert dom.semi_major_m == dom.semi_minor_m == pytest.approx(2.3)
    rect = Obstacle("rectangle", (0.0, 0.0), size_m=(4.0, 2.0), orientation_rad=0.3)
    dom = ConflictDomain.around(rect, 0.0)
    from shipgnc.core.geometry import rectangle_corners
    for cx, cy in rectangle_corners(0.0, 0.0, 0.3, 4.0, 2.0):
        assert dom.contains(cx * 0.999, cy * 0.999)


# --- eq. (24) correction -------------------------------------------------------------------
def test_correction_bounded_and_turns_away():
    # obstacle to starboard ahead (ship at origin heading north, obstacle at (5, 1))
    psi_r = repelling_correction(0.0, -5.0, -1.0, 1.0, 4.0, math.pi / 2)
    assert psi_r == pytest.approx(-math.pi / 2)              # turn to port, bounded by psi_r_max
    assert repelling_side(0.0, -5.0, 1.0) == 1.0             # obstacle to port: starboard
    small = repelling_correction(0.0, -5.0, 1.0, 0.01, 4.0, math.pi / 2)
    assert small == pytest.approx(0.04)                      # A G when small
    # moving straight away: the correction cannot turn past the repelling direction
    assert repelling_correction(0.0, 5.0, 0.0, 1.0, 4.0, math.pi / 2) == 0.0


def test_symmetric_case_turns_to_starboard_deterministically():
    assert repelling_side(0.0, -10.0, 0.0) == 1.0
    assert repelling_side(math.radians(200), -10 * math.cos(math.radians(200)) + 1e-13,
                          -10 * math.sin(math.radians(200))) == 1.0
    sc = load_scenario("pool-test")           # obstacle centre exactly on the path
    res = simulate(sc, make_controller("vf-smc"))
    assert not res.collided
    # passes to starboard of the original course: the obstacle ends on the ship's port side
    chi = math.radians(200.0)
    k = int(np.argmin(res.clearance_m[:, 0]))
    lateral = -(res.series("x")[k] - 20.0) * math.sin(chi) + (res.series("y")[k] + 10.0) * math.cos(chi)
    assert lateral > 0.0


def test_outside_every_cone_the_repelling_contribution_is_exactly_zero():
    res = simulate(load_scenario("paper-c"), make_controller("vf-smc"))
    risk = res.info["risk_0"][:-1]
    assert np.any(risk == 0.0) and np.any(risk == 1.0)
    assert np.all(res.info["psi_r"][:-1][risk == 0.0] == 0.0)


# --- scenarios ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def paper_runs():
    return {n: simulate(load_scenario(n), make_controller("vf-smc")) for n in PAPER}


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_no_collision(name, paper_runs):
    res = paper_runs[name]
    assert res.success and not res.collided, res.message
    assert summarize(res)["min_clearance_m"] > 0.0


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_collide_without_avoidance(name):
    sc = load_scenario(name).with_avoidance(enabled=False)
    assert simulate(sc, make_controller("vf-smc")).collided


@pytest.mark.parametrize("name", [n for n in PAPER if n != "pool-test"])
def test_cross_track_converges_after_the_last_obstacle(name, paper_runs):
    res = paper_runs[name]
    assert abs(res.cross_track_m[-1]) < 0.05
    assert res.arrived


def test_rectangle_risk_gate_shortens_path_and_reduces_rudder(paper_runs):
    from shipgnc.experiments.common import window_path_length
    on, off = paper_runs["paper-c"], paper_runs["paper-d"]
    assert window_path_length(on) < window_path_length(off)
    assert summarize(on)["rudder_total_variation_deg"] < summarize(off)["rudder_total_variation_deg"]


def test_no_risk_and_no_avoidance_flags(capsys):
    from shipgnc.research.cli import main
    import json
    assert main(["run", "paper-c", "--json", "--no-risk"]) == 0
    off = json.loads(capsys.readouterr().out)
    assert main(["run", "paper-c", "--json", "--no-avoidance"]) == 0
    none = json.loads(capsys.readouterr().out)
    assert none["collided"] and not off["collided"]


@pytest.mark.parametrize("bad,needle", [
    ({"radius_m": 0.0}, "radius_m"), ({"radius_m": -2.0}, "radius_m"),
    ({"sigma_m": [1.0, -1.0]}, "sigma_m"), ({"center_m": [0.5, 0.0]}, "inside"),
    ({"shape": "rectangle", "size_m": [0.0, 1.0]}, "size_m")])
def test_bad_obstacle_data_is_refused(bad, needle):
    obstacle = {"shape": "circle", "center_m": [30.0, 0.0], "radius_m": 1.0}
    obstacle.update(bad)
    if obstacle["shape"] == "rectangle":
        obstacle.pop("radius_m")
    data = {"name": "bad", "duration_s": 10.0, "ship": {"model": "tanker-model"},
            "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": 0.5},
            "path": {"waypoints_m": [[0, 0], [50, 0]], "speed_mps": 0.5}, "obstacles": [obstacle]}
    with pytest.raises(ScenarioError, match=needle):
        parse_scenario(data)
    with pytest.raises(ValueError, match="amplitude_rad"):
        AvoidanceSettings(amplitude_rad=-1.0)


@pytest.mark.parametrize("table,message", [
    ({"max_correction_deg": 720.0}, r"avoidance.max_correction_deg: 720.0 out of range \[0, 180\] deg"),
    ({"give_way_turn_deg": -1.0}, r"avoidance.give_way_turn_deg: -1.0 out of range \[0, 90\] deg"),
    ({"escape_margin_deg": float("nan")}, r"avoidance.escape_margin_deg: nan out of range"),
    ({"amplitude_deg": 5.0, "amplitude_rad": 0.1}, "amplitude_deg and amplitude_rad both given")])
def test_avoidance_degrees_are_checked_under_the_name_the_file_uses(table, message):
    """A ``*_deg`` key is checked in degrees under its own name (not the radian field it fills),
    and a value given both in degrees and in radians is refused."""
    with pytest.raises(ValueError, match=message):
        AvoidanceSettings.from_mapping(table)
    assert AvoidanceSettings.from_mapping({"give_way_turn_deg": 45.0}).give_way_turn_rad == pytest.approx(math.pi / 4)


# --- property test --------------------------------------------------------------------------
TURN_RADIUS_M = 4.44        # steady 35 deg turning radius of tanker-model at 0.5 m/s (1.7 L)
GAP_M = 30.0               # free water between obstacles: vf-smc needs about 25 m to rejoin the path


def random_layout(rng):
    """1-3 circles / rotated rectangles on or near the path, up to 2 L long.

    Placement rule (from the turning circle): the first obstacle's boundary is at least one
    tactical diameter (2 R = 8.9 m) plus 4 m ahead of the start, so the ship can turn away from
    it; consecutive obstacles are separated by 30 m of free water (3.4 tactical diameters), the
    distance vf-smc needs to come back to within a metre of the path after an avoidance. With 20 m
    (two tactical diameters plus 4 m) about 1 layout in 40 failed: the ship reached the second
    obstacle still turning back from the first.
    """
    obs, s = [], 2 * TURN_RADIUS_M + 4.0
    for _ in range(rng.integers(1, 4)):
        if rng.random() < 0.5:
            r = rng.uniform(0.3, 1.5 * L) / 2 + 0.2
            ext, o = r, {"shape": "circle", "radius_m": r, "sigma_m": [r + L, r + L]}
        else:
            lo, wi, ang = rng.uniform(0.5, 2 * L), rng.uniform(0.3, L), rng.uniform(-90, 90)
            ext = 0.5 * math.hypot(lo, wi)
            o = {"shape": "rectangle", "size_m": [lo, wi], "orientation_deg": ang, "sigma_m": [lo / 2 + L, wi / 2 + L]}
        s += ext + 2.0
        o["center_m"] = [s, rng.uniform(-1.0, 1.0) * min(ext, 1.0)]
        obs.append(o)
        s += ext + GAP_M
    return obs, s + 60.0


def test_property_random_obstacles_no_collision():
    rng = np.random.default_rng(20261213)
    clearances = []
    for trial in range(30):
        obstacles, length = random_layout(rng)
        sc = parse_scenario({"name": f"random-{trial}", "duration_s": length / 0.5 * 1.6,
                             "ship": {"model": "tanker-model"},
                             "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": 0.5},
                             "path": {"waypoints_m": [[0, 0], [length, 0]], "speed_mps": 0.5},
                             "obstacles": obstacles})
        res = simulate(sc, make_controller("vf-smc"))
        assert res.success and not res.collided, f"trial {trial}: {res.message} {obstacles}"
        clearances.append(float(np.min(res.clearance_m)))
        # the layout really is in the way: without avoidance the ship hits something
        blind = simulate(sc.with_avoidance(enabled=False), make_controller("vf-smc"))
        assert blind.collided, f"trial {trial}: obstacles not in the way"
    print(f"minimum clearance over the property test: {min(clearances):.3f} m")
    assert min(clearances) > 0.0
