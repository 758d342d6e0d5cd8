"""COLREG rules 13-17: classification against hand-built geometries and the closed-loop behaviour
the rules ask for (head-on port to port, give way astern, stand on until 7 L)."""
import math

import pytest

from shipgnc.controllers.colreg import ColregPolicy, colreg_reference
from shipgnc.core.encounter_metrics import encounter_summary
from shipgnc.core.encounters import (GIVE_WAY, HEAD_ON, OVERTAKEN, OVERTAKING, SAFE, STAND_ON, ColregThresholds,
                                     classify, classify_geometry)
from shipgnc.core.registry import make_controller
from shipgnc.core.scenario import load_scenario
from shipgnc.core.simulator import simulate

L = 2.58


def test_sector_rules_on_hand_built_geometry():
    # own at the origin heading north at 0.5 m/s; targets 20 L away on collision courses
    r = 20 * L
    assert classify((0, 0), 0.0, 0.5, (r, 0), math.pi, 0.5, L) == HEAD_ON
    assert classify((0, 0), 0.0, 0.5, (r, r), -math.pi / 2, 0.5, L) == GIVE_WAY      # from starboard
    assert classify((0, 0), 0.0, 0.5, (r, -r), math.pi / 2, 0.5, L) == STAND_ON      # from port
    assert classify((0, 0), 0.0, 0.5, (r, 0), 0.0, 0.25, L) == OVERTAKING
    assert classify((0, 0), 0.0, 0.5, (-r, 0), 0.0, 1.0, L) == OVERTAKEN
    assert classify((0, 0), 0.0, 0.5, (r, 5 * L), math.pi, 0.5, L) == SAFE           # passes 5 L apart


def test_thresholds_are_the_published_angles():
    th = ColregThresholds()
    # head-on: 13 deg (alpha_crit_14); 14 deg off the bow is a crossing
    assert classify_geometry(12.9, 12.9, 180.0 - 25.8, 1, 1, th) == HEAD_ON
    assert classify_geometry(14.0, -14.0, 180.0 - 28.0, 1, 1, th) == GIVE_WAY
    # crossing sector ends 22.5 deg abaft the beam (112.5 deg)
    assert classify_geometry(112.0, -60.0, -90, 1, 1, th) == GIVE_WAY
    with pytest.raises(ValueError, match="colreg.head_on_deg"):
        ColregThresholds(head_on_deg=-1.0)


def test_policy_stands_on_until_7L_or_the_last_moment_and_latches():
    # 90 deg turn in 20 s: the last moment is 20 s before the CPA; TCPA here 52 s, range 14 L
    pol = ColregPolicy(L, turn_time_s=20.0)
    d = pol.decide(0, (0, 0), 0.0, 0.5, (10 * L, -10 * L), math.pi / 2, 0.5, L)
    assert d.situation == STAND_ON and not d.act
    d = pol.decide(0, (0, 0), 0.0, 0.5, (4 * L, -4 * L), math.pi / 2, 0.5, L)
    assert d.act
    # a slow-turning ship (the default 9 L/U: last moment 46 s) acts at 12 L (TCPA 44 s) on a
    # collision course, not on a course that passes 1.5 L clear, and keeps acting once its own
    # turn opens the DCPA; at 14 L (TCPA 52 s) it still stands on
    slow = ColregPolicy(L)
    assert not slow.decide(3, (0, 0), 0.0, 0.5, (10 * L, -10 * L), math.pi / 2, 0.5, L).act
    assert slow.decide(0, (0, 0), 0.0, 0.5, (8.5 * L, -8.5 * L), math.pi / 2, 0.5, L).act
    assert slow.decide(0, (0, 0), 0.5, 0.5, (8.5 * L, -8.5 * L), math.pi / 2, 0.5, L).act
    clear = ColregPolicy(L).decide(1, (0, 0), 0.0, 0.5, (8.5 * L, -10.0 * L), math.pi / 2, 0.5, L)
    assert clear.situation == STAND_ON and not clear.act
    # far out (TCPA 100 s) it stands on
    assert not ColregPolicy(L).decide(2, (0, 0), 0.0, 0.5, (18 * L, -18 * L), math.pi / 2, 0.5, L).act
    g = ColregPolicy(L).decide(1, (0, 0), 0.0, 0.5, (10 * L, 10 * L), -math.pi / 2, 0.5, L)
    assert g.situation == GIVE_WAY and g.side == 1.0 and g.act


def run(name, ctrl="vf-smc"):
    sc = load_scenario(name)
    r = simulate(sc, make_controller(ctrl, sc))
    assert r.success, r.message
    return r, encounter_summary(r)["encounters"][0]


@pytest.mark.parametrize("ctrl", ["vf-smc", "los-smc-vo"])
def test_head_on_passes_port_to_port(ctrl):
    r, e = run("head-on", ctrl)
    assert not r.collided and e["situation"] == HEAD_ON
    assert e["turn_side"] == "starboard" and e["passing_side"] == "port"


@pytest.mark.parametrize("ctrl", ["vf-smc", "los-smc-vo"])
def test_crossing_from_starboard_gives_way_astern(ctrl):
    r, e = run("crossing-give-way", ctrl)
    assert not r.collided and e["situation"] == GIVE_WAY
    assert e["turn_side"] == "starboard" and not e["crossed_ahead"]
    assert e["passing_side"] == "port"     # the target crosses ahead, left behind on the port side


def test_crossing_stand_on_keeps_course_until_the_rules_allow_action():
    r, e = run("crossing-stand-on")
    assert not r.collided and e["situation"] == STAND_ON
    th = ColregThresholds()
    # the first manoeuvre comes inside the stage-3 range (within one control period's closing)
    assert e["range_at_manoeuvre_L"] is None or e["range_at_manoeuvre_L"] <= th.stand_on_action_range_L + 0.1
    assert not any(v.startswith("Rule 17(a)") for v in e["violations"])


def test_rule_free_run_is_reported_as_a_violation():
    sc = load_scenario("head-on").with_avoidance(enabled=False)
    r = simulate(sc, make_controller("vf-smc", sc))
    s = encounter_summary(r)
    assert r.collided and s["colreg_violations"] >= 2
    assert "collision" in s["encounters"][0]["violations"]


def test_mpc_reference_offsets_to_starboard_when_giving_way_and_slows_when_standing_on():
    from shipgnc.core.obstacles import parse_obstacle
    from shipgnc.models.base import Observation
    own = Observation(0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.5, 0.0, 0.0, 10.0)
    ship = {"shape": "ship", "length_m": L, "beam_m": 0.43, "speed_mps": 0.5}
    gw = parse_obstacle({**ship, "center_m": [10 * L, 10 * L], "heading_deg": 270.0}, "gw")
    so_near = parse_obstacle({**ship, "center_m": [4 * L, -4 * L], "heading_deg": 90.0}, "so")
    so_far = parse_obstacle({**ship, "center_m": [18 * L, -18 * L], "heading_deg": 90.0}, "so")
    assert colreg_reference(ColregPolicy(L), own, [gw], 0.0) == (pytest.approx(3 * L), 1.0)
    assert colreg_reference(ColregPolicy(L), own, [so_far], 0.0) == (0.0, 1.0)      # stands on
    assert colreg_reference(ColregPolicy(L), own, [so_near], 0.0) == (0.0, 0.5)     # may act: slows
    assert colreg_reference(ColregPolicy(L, enabled=False), own, [gw], 0.0) == (0.0, 1.0)


@pytest.mark.parametrize("name", ["head-on", "crossing-give-way"])
def test_nmpc_gives_way_to_starboard(name):
    r, e = run(name, "nmpc")
    assert not r.collided
    assert e["turn_side"] in ("starboard", "none") and e["passing_side"] == "port"
    assert not e["crossed_ahead"]


def test_stand_on_ship_acts_in_time_at_the_hard_end_of_crossings_from_port():
    """Rule 17 on paper-tanker (90 deg turn 44.6 s, turning radius 4.7 L): a target crossing from
    port at 75-120 deg, speed ratio 0.9-1.1, on a collision course (DCPA under 0.3 L) to a point
    20-32 L ahead. At 7 L the CPA is then some 25 s away, less than the 90 deg turn, so the
    stand-on ship must act on the last moment of independent action (Rule 17(b)): with the 7 L
    rule alone 9 of these 12 draws collided and the other 3 turned to port (draws at 38-71 deg
    still collide sometimes: the field acts only inside its reach horizon, docs/ENCOUNTERS.md).
    Rule 17(c) (not to port) is measured there, not asserted here: with the margin we keep (1)
    two of these draws still turn to port, without collision; with 1.25 none did, but Imazu
    case 4 collided.
    It must not manoeuvre (course within 10 deg, speed within 25 %) before the CPA is 46 s away
    (the last moment of the default 9 L/U turn time: 1 x 46 s,
    Rule 17(a)(i))."""
    import numpy as np
    from shipgnc.core.encounter_metrics import manoeuvre_start
    from shipgnc.core.encounters import cpa, last_moment_s
    from shipgnc.core.scenario import parse_scenario
    rng = np.random.default_rng(1717)
    U, failures, drawn = 0.5, [], 0
    while drawn < 12:
        Dc, chi_t, ratio = rng.uniform(20, 32) * L, rng.uniform(75, 120), rng.uniform(0.9, 1.1)
        miss = rng.uniform(-0.3, 0.3) * L
        Ut, c = ratio * U, math.radians(chi_t)
        x0 = Dc - Ut * Dc / U * math.cos(c) - miss * math.sin(c)
        y0 = -Ut * Dc / U * math.sin(c) + miss * math.cos(c)
        if classify((0, 0), 0.0, U, (x0, y0), c, Ut, L) != STAND_ON:
            continue
        drawn += 1
        tgt = {"shape": "ship", "length_m": L, "beam_m": 0.43, "speed_mps": Ut, "center_m": [x0, y0],
               "heading_deg": chi_t}
        sc = parse_scenario({"name": f"so-{drawn}", "duration_s": (Dc + 60) / U * 1.8,
                             "ship": {"model": "paper-tanker"}, "simulation": {"control_period_s": 0.2},
                             "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": U},
                             "path": {"waypoints_m": [[0, 0], [Dc + 60, 0]], "speed_mps": U}, "obstacles": [tgt]})
        r = simulate(sc, make_controller("vf-smc", sc))
        chi, sog = r.series("psi") + r.series("beta"), r.series("U")
        k, side = manoeuvre_start(chi, sog)
        tx, ty, _ = sc.obstacles[0].pose(r.time)
        tcpa0, _ = cpa((0.0, 0.0), (U, 0.0), (x0, y0), (Ut * math.cos(c), Ut * math.sin(c)))
        t_last = float(tcpa0) - last_moment_s(L, U)      # when the last moment comes on the initial courses
        early = k is not None and r.time[k] < t_last
        if r.collided or not r.success or early:
            failures.append((drawn, round(Dc / L, 1), round(chi_t), round(ratio, 2), r.message,
                             None if k is None else round(float(r.time[k]), 1), round(t_last, 1), side))
    assert not failures, "\n".join(map(str, failures))


def test_the_default_turn_time_covers_every_registered_plant():
    """turn_time_LU (the 90 deg turn time used where a plant's own is not passed, which is every
    SMC stack) must be no shorter than any built-in plant's own at its design speed: a
    slower-turning plant added to the registry would otherwise act later than it can afford."""
    from shipgnc.controllers.colreg import turn_time_s
    from shipgnc.controllers.design import design_speed
    from shipgnc.core.registry import make_plant, plant_names
    th = ColregThresholds()
    for name in plant_names():
        plant = make_plant(name)
        if not type(plant).__module__.startswith("shipgnc."):   # a plugin's (tests/plugin_pkg), not a built-in
            continue
        U = design_speed(plant)
        t90 = turn_time_s(plant, U)
        assert 0.5 < t90 * U / plant.hull_length_m <= th.turn_time_LU, (name, t90 * U / plant.hull_length_m)


def test_an_overtaking_ship_passes_on_the_side_the_target_drifts_away_from():
    """Rule 13 leaves the side to the overtaking ship. A target ahead whose course differs from
    the own by more than OVERTAKE_DRIFT_DEG is passed astern of its drift (side -1, port, when it
    drifts to starboard); with nearly equal courses the geometric side stays (side None)."""
    from shipgnc.controllers.colreg import OVERTAKE_DRIFT_DEG
    # (target course, its east offset 10 L ahead: on a collision course (DCPA < 2 L), expected side)
    for course_deg, east_L, side in ((25.0, -2.5, -1.0), (-25.0, 2.5, 1.0), (OVERTAKE_DRIFT_DEG / 2, 0.3, None),
                                     (0.0, 0.3, None)):
        pol = ColregPolicy(L)
        d = pol.decide(0, (0, 0), 0.0, 0.5, (10 * L, east_L * L), math.radians(course_deg), 0.25, L)
        assert d.situation == OVERTAKING and d.side == side and d.act, (course_deg, d)


# Drawn overtaken encounters on paper-tanker (/work/scratch/colreg17, the class of
# docs/ENCOUNTERS.md): a target from the port quarter, 1.30-1.38 times the own speed, converging
# by 12.5-14.7 deg on a collision point 26-38 L ahead. Each collided for vf-smc (factory and
# designed) and los-smc-vo before the course hold: (target speed m/s, centre m, heading deg,
# path end m, duration s)
OVERTAKEN_HARD = [(0.65, [-26.233, -26.792], 12.53, 157.018, 565.3),
                  (0.6915, [-33.758, -34.236], 14.468, 159.454, 574.0),
                  (0.6672, [-19.981, -21.696], 14.703, 127.646, 459.5)]


def _overtaken(case):
    from shipgnc.core.scenario import parse_scenario
    speed, centre, heading, end, duration = case
    return parse_scenario({"name": "overtaken", "duration_s": duration, "ship": {"model": "paper-tanker"},
                           "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": 0.5},
                           "path": {"waypoints_m": [[0, 0], [end, 0]], "speed_mps": 0.5},
                           "obstacles": [{"shape": "ship", "length_m": L, "beam_m": 0.43, "speed_mps": speed,
                                          "center_m": centre, "heading_deg": heading}]})


@pytest.mark.parametrize("case", OVERTAKEN_HARD, ids=["a", "b", "c"])
def test_an_overtaken_ship_holds_its_avoiding_course_until_the_overtaker_is_past(case, monkeypatch):
    """Once the reach rule acts for a stand-on target, the desired course is not turned back
    towards the path until the target is no longer ahead (ours, Rule 8(a), (d);
    ObstacleField._hold_for_ships). Without the hold, the ship followed the cone edge as the
    overtaker's ConfP swept towards it and turned back into it."""
    import numpy as np
    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.controllers.obstacle_field import ObstacleField
    sc = _overtaken(case)
    for make in (lambda: make_controller("vf-smc", sc), lambda: make_designed_controller("vf-smc", sc),
                 lambda: make_controller("los-smc-vo", sc)):
        r = simulate(sc, make())
        assert r.arrived and not r.collided, r.message
        summary = encounter_summary(r)["encounters"][0]
        assert summary["situation"] == OVERTAKEN
        assert summary["min_distance_L"] > 1.0, summary   # Rule 8/16's 1 L
        assert float(np.min(r.clearance_m)) > 0.0
    with monkeypatch.context() as m:
        m.setattr(ObstacleField, "_hold_for_ships", lambda self, chi_v, total, *args: total)
        assert simulate(sc, make_controller("vf-smc", sc)).collided, "the hard member is no longer hard"


def test_the_course_hold_acts_for_closing_stand_on_targets_only():
    """_hold_for_ships by hand, own ship at the origin heading north at 0.5 m/s, the target on
    its port quarter: the first correction fixes the side and the course; a later correction
    that would turn back towards the path is replaced by the held course, one that turns further
    is taken and held; an opening range, a released engagement or a give-way target (overtaking)
    holds nothing."""
    from shipgnc.controllers.obstacle_field import AvoidanceSettings, ObstacleField
    sc = _overtaken(OVERTAKEN_HARD[0])
    field = ObstacleField(sc.obstacles, AvoidanceSettings.from_mapping({}), L, 0.43)
    field.engaged[0], field.colreg.latched[0] = -1.0, OVERTAKEN
    closing = [(None, None, (-5.0, -5.0), (0.65, 0.1))]    # (ConfP, Gaussian, centre m, velocity m/s)
    opening = [(None, None, (-5.0, -5.0), (-0.5, -0.1))]

    def hold(chi_v, total, placed=closing):
        return field._hold_for_ships(chi_v, total, 0.0, 0.0, 0.5, 0.0, placed)
    assert hold(0.0, -0.4) == -0.4                 # port, held at -0.4 rad
    assert hold(0.1, -0.2) == pytest.approx(-0.5)  # would turn back: held
    assert hold(0.1, -0.8) == -0.8                 # further to port: taken
    assert hold(0.0, 0.0) == pytest.approx(-0.7)   # no admissible course (no offset): held
    assert hold(0.0, 0.1, opening) == 0.1 and field.held_course is None   # the range opens
    assert hold(0.0, -0.3) == -0.3 and hold(0.0, 0.1) == pytest.approx(-0.3)
    field.engaged[0] = None                        # released by the reach rule
    assert hold(0.0, 0.1) == 0.1 and field.held_course is None
    field.engaged[0], field.colreg.latched[0] = 1.0, OVERTAKING
    assert hold(0.0, 0.4) == 0.4 and hold(0.0, 0.1) == 0.1


# Head-on members drawn on paper-tanker (own ship north at 0.5 m/s, one target of the own size on
# a collision point 19-35 L ahead, miss within 0.5 L) that the factory vf-smc passed closer than
# 1 L (Rule 8/16) before the give-way turn: (target speed m/s, centre m, heading deg, path end m,
# duration s); fast, wide, slow and 10 deg off reciprocal.
GIVE_WAY_HARD = [(0.4907, [163.163, -9.493], 173.613, 142.627, 513.5),
                 (0.3402, [138.91, -9.162], 169.391, 143.1, 515.2),
                 (0.2848, [100.38, -4.996], 172.532, 124.171, 447.0),
                 (0.3241, [135.312, -10.132], 169.502, 142.682, 513.7)]


def _give_way(case, **avoidance):
    from shipgnc.core.scenario import parse_scenario
    speed, centre, heading, end, duration = case
    return parse_scenario({"name": "give-way", "duration_s": duration, "ship": {"model": "paper-tanker"},
                           "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": 0.5},
                           "path": {"waypoints_m": [[0, 0], [end, 0]], "speed_mps": 0.5},
                           "avoidance": avoidance,
                           "obstacles": [{"shape": "ship", "length_m": L, "beam_m": 0.43, "speed_mps": speed,
                                          "center_m": centre, "heading_deg": heading}]})


@pytest.mark.parametrize("case", GIVE_WAY_HARD, ids=["fast", "wide", "slow", "off-reciprocal"])
def test_a_ship_meeting_head_on_turns_early_and_substantially_to_starboard(case):
    """The give-way turn (ours, Rules 8(b), 14; ObstacleField._gives_way_now): a ship meeting a
    target head-on steers at least 30 deg to starboard of its path from
    the moment the rules classify the target, until it is 3 L to starboard of its path, and passes
    the target clear: no collision, no closer than 1 L, the manoeuvre from beyond 7 L and to
    starboard, no violation at all, and never more than 4.5 L off its path. With the turn
    switched off, the factory vf-smc passes these closer than 1.1 L; with it, at least 0.75 L
    further off."""
    import numpy as np
    from shipgnc.controllers.design import make_designed_controller
    sc = _give_way(case)
    closest = []
    for make in (lambda: make_controller("vf-smc", sc), lambda: make_designed_controller("vf-smc", sc),
                 lambda: make_controller("los-smc-vo", sc)):
        r = simulate(sc, make())
        assert r.arrived and not r.collided, r.message
        summary = encounter_summary(r)["encounters"][0]
        closest.append(summary["min_distance_L"])
        assert summary["situation"] == HEAD_ON
        assert summary["violations"] == [], summary
        assert summary["min_distance_L"] > 1.0 and summary["range_at_manoeuvre_L"] >= 7.0
        assert summary["turn_side"] == "starboard"
        assert float(np.max(r.info["give_way_turn"])) == 1.0
        # the turn ends 3 L (PATH_OFFSET_L) to starboard of the path: the deviation is bounded
        assert float(np.max(np.abs(r.cross_track_m))) < 4.5 * L
    off = encounter_summary(simulate(_give_way(case, give_way_turn_deg=0.0), make_controller("vf-smc", sc)))
    assert off["encounters"][0]["min_distance_L"] < 1.1, "the hard member is no longer hard"
    assert closest[0] > off["encounters"][0]["min_distance_L"] + 0.75


def test_the_give_way_turn_starts_on_a_risk_and_lasts_until_the_rules_release_the_target():
    """_gives_way_now by hand: no latched give-way target, nothing; a latched head-on target at
    risk along chi_v starts it; it lasts while the rules keep the target latched, even once chi_v
    is clear of it; released with the target; a crossing (give-way or stand-on), overtaking or
    overtaken target never starts it."""
    from shipgnc.controllers.obstacle_field import AvoidanceSettings, ObstacleField
    sc = _give_way(GIVE_WAY_HARD[0])
    field = ObstacleField(sc.obstacles, AvoidanceSettings.from_mapping({}), L, 0.43)
    assert field.gives_way
    at_risk = (0.0, 0.0, 0.0, 0.5, 0.0)        # chi_v rad, x m, y m, U m/s, t s: heading at the target
    clear = (-math.pi / 2, 0.0, 0.0, 0.5, 0.0)  # heading away from it
    assert not field._gives_way_now(*at_risk)
    for situation in (GIVE_WAY, OVERTAKING, STAND_ON, OVERTAKEN):
        field.colreg.latched[0] = situation
        assert not field._gives_way_now(*at_risk)
    field.colreg.latched[0] = HEAD_ON
    assert not field._gives_way_now(*clear)    # latched, but chi_v is clear: it does not start
    assert field._gives_way_now(*at_risk) and field._gives_way_now(*clear)   # started: it lasts
    del field.colreg.latched[0]
    assert not field._gives_way_now(*at_risk)  # released by the rules
    no_turn = ObstacleField(sc.obstacles, AvoidanceSettings.from_mapping({"give_way_turn_deg": 0.0}), L, 0.43)
    assert not no_turn.gives_way
    with pytest.raises(ValueError, match="give_way_turn"):
        AvoidanceSettings.from_mapping({"give_way_turn_deg": 120.0})


# Crossing stand-on members (own ship north at 0.5 m/s; a target of the own size from port at
# 66-70 deg, 0.93-1.05 times the own speed, on a collision point 29-32 L ahead, miss within
# 0.5 L): held-out draws of docs/ENCOUNTERS.md that collided for the designed vf-smc on
# tanker-model and paper-tanker, and for los-smc-vo on paper-tanker, before the stand-on
# engagement was kept inside the passing distance and the ship slowed while acting:
# (target speed m/s, centre m, heading deg, path end m, duration s)
STAND_ON_HARD = [(0.5252, [46.476, -74.226], 68.537, 136.073, 489.9),
                 (0.4809, [50.569, -72.899], 66.232, 142.929, 514.5),
                 (0.4634, [52.635, -66.391], 69.996, 135.907, 489.3)]


def _stand_on(case, plant):
    from shipgnc.core.scenario import parse_scenario
    speed, centre, heading, end, duration = case
    return parse_scenario({"name": "stand-on", "duration_s": duration, "ship": {"model": plant},
                           "simulation": {"control_period_s": 0.1},
                           "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": 0.5},
                           "path": {"waypoints_m": [[0, 0], [end, 0]], "speed_mps": 0.5},
                           "obstacles": [{"shape": "ship", "length_m": L, "beam_m": 0.43, "speed_mps": speed,
                                          "center_m": centre, "heading_deg": heading}]})


@pytest.mark.parametrize("plant", ["tanker-model", "paper-tanker"])
@pytest.mark.parametrize("case", STAND_ON_HARD, ids=["a", "b", "c"])
def test_a_stand_on_ship_that_acts_keeps_clear_of_a_target_running_beside_it(case, plant, monkeypatch):
    """Once a stand-on ship acts (Rule 17(b)) its engagement with the target is kept while the
    target is inside the passing distance (2 L) and not yet released by the rules, and the ship
    slows to half the path speed while the range closes (ours, Rules 8(e), 17(b);
    ObstacleField._within_pass, _slows_for_stand_on), the course hold takes no step of more
    than a quarter turn as a turn further to its side (HOLD_STEP_MAX_RAD), and the field corrects
    the first course of the turn back that leads into the target (ObstacleField._swept_course).
    It passes clear: no collision, no closer than 1 L, the manoeuvre to starboard (Rule 17(c)).
    Without the four, every member collides (five of the six) or passes closer than 1 L on this
    plant for at least one of the controllers:
    released as the range opened beside the target, or with the held course wrapped round, the
    guidance turned the ship back across its bow; turned alone, the target crossed the way the
    slow hull turned."""
    import numpy as np
    from shipgnc.controllers import obstacle_field
    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.controllers.obstacle_field import ObstacleField
    sc = _stand_on(case, plant)
    makers = [lambda: make_designed_controller("vf-smc", sc), lambda: make_controller("los-smc-vo", sc)]
    for make in makers:
        r = simulate(sc, make())
        assert r.arrived and not r.collided, r.message
        summary = encounter_summary(r)["encounters"][0]
        assert summary["situation"] == STAND_ON
        assert summary["min_distance_L"] > 1.0, summary
        assert summary["turn_side"] == "starboard", summary
        assert not any(v.startswith("Rule 17(c)") for v in summary["violations"]), summary
        assert float(np.min(r.clearance_m)) > 0.0
    with monkeypatch.context() as m:
        m.setattr(ObstacleField, "_within_pass", lambda self, i, dx, dy: False)
        m.setattr(ObstacleField, "_slows_for_stand_on", lambda self, *args: False)
        m.setattr(obstacle_field, "HOLD_STEP_MAX_RAD", math.pi)   # any step to the held side taken
        m.setattr(ObstacleField, "_swept_course", lambda self, *args: None)
        worst = [simulate(sc, make()) for make in makers]
        assert any(r.collided or encounter_summary(r)["encounters"][0]["min_distance_L"] < 1.0 for r in worst), \
            "the hard member is no longer hard"


def test_the_stand_on_engagement_and_slow_down_by_hand():
    """_within_pass, _slows_for_stand_on and speed_ratio by hand, own ship at the origin heading
    north at 0.5 m/s, the target 1.5 L off on its starboard bow: inside 2 L and latched stand-on,
    the engagement is kept (overtaken is a stand-on situation too); at 2.5 L, not latched, or
    a give-way or head-on target, it is not. Slowing needs the reach rule engaged with a latched
    crossing stand-on target, a closing range and the target ahead of the own ship at the CPA;
    speed_ratio is then at most the MPCs' 0.5,
    also below the settings' slow_speed_ratio when near. The course hold takes a quarter turn
    or less further to its side, and holds against a larger step (the course wrapping round)."""
    from shipgnc.controllers.colreg import STAND_ON_SPEED_RATIO
    from shipgnc.controllers.obstacle_field import AvoidanceSettings, ObstacleField
    sc = _stand_on(STAND_ON_HARD[0], "paper-tanker")
    field = ObstacleField(sc.obstacles, AvoidanceSettings.from_mapping({}), L, 0.43)
    near_xy = (1.5 * L * math.cos(0.5), 1.5 * L * math.sin(0.5))
    far_xy = (2.5 * L * math.cos(0.5), 2.5 * L * math.sin(0.5))
    assert not field._within_pass(0, *near_xy)          # not latched
    for situation, kept in ((STAND_ON, True), (OVERTAKEN, True), (GIVE_WAY, False), (HEAD_ON, False)):
        field.colreg.latched[0] = situation
        assert field._within_pass(0, *near_xy) is kept
        assert not field._within_pass(0, *far_xy)
    # (ConfP, Gaussian, centre m, VO velocity m/s); the slow-down reads the target's own velocity,
    # 0.525 m/s on 68.5 deg: closing from the starboard bow and ahead at the CPA, closing from
    # the port quarter and astern at the CPA, or on the port bow and opening
    closing = [(None, None, near_xy, (0.0, 0.0))]
    astern = [(None, None, (-1.0, -4.0), (0.0, 0.0))]
    opening = [(None, None, (-near_xy[0], near_xy[1]), (0.0, 0.0))]
    field.colreg.latched[0] = STAND_ON
    assert not field._slows_for_stand_on(0.0, 0.0, 0.5, 0.0, closing, 0.0)   # not engaged
    field.engaged[0] = 1.0
    assert field._slows_for_stand_on(0.0, 0.0, 0.5, 0.0, closing, 0.0)
    assert not field._slows_for_stand_on(0.0, 0.0, 0.5, 0.0, astern, 0.0)
    assert not field._slows_for_stand_on(0.0, 0.0, 0.5, 0.0, opening, 0.0)
    field.colreg.latched[0] = OVERTAKEN
    assert not field._slows_for_stand_on(0.0, 0.0, 0.5, 0.0, closing, 0.0)
    field.slowing = False
    assert field.speed_ratio(False) == 1.0 and field.speed_ratio(True) == field.settings.slow_speed_ratio
    field.slowing = True
    assert field.speed_ratio(False) == STAND_ON_SPEED_RATIO == 0.5
    slow = ObstacleField(sc.obstacles, AvoidanceSettings.from_mapping({"slow_speed_ratio": 0.3}), L, 0.43)
    slow.slowing = True
    assert slow.speed_ratio(True) == 0.3
    # the hold: a step of a quarter turn or less to the held side is taken, a larger one held
    field.colreg.latched[0] = STAND_ON
    assert field._hold_for_ships(0.0, 0.5, 0.0, 0.0, 0.5, 0.0, closing) == 0.5
    assert field._hold_for_ships(0.0, 0.5 + 1.5, 0.0, 0.0, 0.5, 0.0, closing) == 2.0
    assert field._hold_for_ships(0.0, 2.0 + 1.7, 0.0, 0.0, 0.5, 0.0, closing) == pytest.approx(2.0)


def test_the_turn_sweep_finds_the_first_course_of_a_turn_that_leads_into_a_target_ship():
    """_swept_course by hand: own ship at the origin heading north at 0.5 m/s, a target of the own
    size 3 L to starboard sailing north at the same speed (beside it, no risk along the present
    course). A turn to starboard towards it (chi_v = 90 deg) meets its ConfP within the horizon
    on the way: the first such course is returned, a multiple of 5 deg between 0 and 90 deg whose
    relative velocity enters the ConfP and the courses before it do not; the same turn to port
    (away) or a turn under 5 deg gives None. A static circle in the target's place is swept too
    (``sweep_static``), and with ``sweep_static = false`` nothing is."""
    from shipgnc.controllers.obstacle_field import SWEEP_STEP_RAD, AvoidanceSettings, ObstacleField
    from shipgnc.controllers.velocity_obstacle import time_to_enter
    from shipgnc.core.scenario import parse_scenario
    beside = {"shape": "ship", "length_m": L, "beam_m": 0.43, "speed_mps": 0.5, "center_m": [0.0, 3 * L],
              "heading_deg": 0.0}
    sc = parse_scenario({"name": "beside", "duration_s": 100.0, "ship": {"model": "paper-tanker"},
                         "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": 0.5},
                         "path": {"waypoints_m": [[0, 0], [100, 0]], "speed_mps": 0.5}, "obstacles": [beside]})
    field = ObstacleField(sc.obstacles, AvoidanceSettings.from_mapping({}), L, 0.43)
    placed, horizon = field.at(0.0), field.horizon_m / 0.5
    dom, _, _, (ox, oy) = placed[0]

    def enters(c):
        return time_to_enter(dom, 0.0, 0.0, 0.5 * math.cos(c) - ox, 0.5 * math.sin(c) - oy) <= horizon
    assert not enters(0.0)                                   # beside it: no risk on the present course
    c = field._swept_course(0.0, math.radians(90.0), 0.0, 0.0, 0.5, placed, horizon)
    assert c is not None and 0.0 < c <= math.radians(90.0) and enters(c)
    k = round(c / SWEEP_STEP_RAD)
    assert c == pytest.approx(k * SWEEP_STEP_RAD) and not any(enters(j * SWEEP_STEP_RAD) for j in range(1, k))
    assert field._swept_course(0.0, math.radians(-90.0), 0.0, 0.0, 0.5, placed, horizon) is None
    assert field._swept_course(0.0, math.radians(4.0), 0.0, 0.0, 0.5, placed, horizon) is None
    static = parse_scenario({**{"name": "static", "duration_s": 100.0, "ship": {"model": "paper-tanker"},
                                "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": 0.5},
                                "path": {"waypoints_m": [[0, 0], [100, 0]], "speed_mps": 0.5}},
                             "obstacles": [{"shape": "circle", "center_m": [0.0, 3 * L], "radius_m": 1.0}]})
    # a static circle there: swept too (sweep_static, the default), unless switched off
    f2 = ObstacleField(static.obstacles, AvoidanceSettings.from_mapping({}), L, 0.43)
    c2 = f2._swept_course(0.0, math.radians(90.0), 0.0, 0.0, 0.5, f2.at(0.0), horizon)
    assert not f2.has_ships and c2 is not None and 0.0 < c2 <= math.radians(90.0)
    f3 = ObstacleField(static.obstacles, AvoidanceSettings.from_mapping({"sweep_static": False}), L, 0.43)
    assert not f3.sweep_indices


# A give-way crossing (tanker-model, the designed vf-smc; target from the starboard bow on course
# -30.4 deg at 1.19 times the own speed, on a collision point 29 L ahead) and an overtaking
# (kvlcc2, the factory vf-smc; target 0.68 times the own speed on course -9.9 deg, 35 L ahead)
# from the held-out draws of docs/ENCOUNTERS.md, each of which collided before the turn sweep:
# (plant, controller, own speed m/s, target length m, beam m, speed m/s, centre m, heading deg,
# path end m, duration s, situation)
SWEEP_HARD = [("tanker-model", "vf-smc:designed", 0.5, 2.58, 0.43, 0.5973, [-2.862, 43.783], -30.428,
               134.146, 482.9, GIVE_WAY),
              ("kvlcc2", "vf-smc", 1.179, 7.0, 1.166667, 0.8035, [82.131, 31.666], -9.858, 411.394, 628.1,
               OVERTAKING)]


def _one_target(name, plant, speed, length, beam, t_speed, centre, heading, end, duration):
    """The own ship at the origin heading north at ``speed`` (m/s) along a straight path to
    ``end`` (m), one target ship (length, beam m; speed m/s; centre m; heading deg)."""
    from shipgnc.core.scenario import parse_scenario
    return parse_scenario({"name": name, "duration_s": duration, "ship": {"model": plant},
                           "simulation": {"control_period_s": 0.1},
                           "initial": {"position_m": [0, 0], "heading_deg": 0, "speed_mps": speed},
                           "path": {"waypoints_m": [[0, 0], [end, 0]], "speed_mps": speed},
                           "obstacles": [{"shape": "ship", "length_m": length, "beam_m": beam, "speed_mps": t_speed,
                                          "center_m": centre, "heading_deg": heading}]})


@pytest.mark.parametrize("case", SWEEP_HARD, ids=["give-way-crossing", "overtaking"])
def test_a_ship_turning_back_to_its_path_does_not_turn_into_a_target_ship(case, monkeypatch):
    """The turn sweep (ours, Rule 8(d); ObstacleField._swept_course): the field corrects the first
    course on the turn from the own course to the guidance course that leads into a target
    ship's ConfP. Both members pass clear (no collision, no closer than 1 L) and arrive; without
    the sweep both collide."""
    from shipgnc.controllers.design import make_designed_controller
    from shipgnc.controllers.obstacle_field import ObstacleField
    plant, ctrl, speed, length, beam, t_speed, centre, heading, end, duration, situation = case
    sc = _one_target("sweep", plant, speed, length, beam, t_speed, centre, heading, end, duration)

    def make():
        name = ctrl.split(":")[0]
        return make_designed_controller(name, sc) if ctrl.endswith(":designed") else make_controller(name, sc)
    r = simulate(sc, make())
    assert r.arrived and not r.collided, r.message
    summary = encounter_summary(r)["encounters"][0]
    assert summary["situation"] == situation
    assert summary["min_distance_L"] > 1.0, summary
    with monkeypatch.context() as m:
        m.setattr(ObstacleField, "_swept_course", lambda self, *args: None)
        assert simulate(sc, make()).collided, "the hard member is no longer hard"


def test_an_overtaken_ship_that_acts_turns_away_from_a_converging_overtaker(monkeypatch):
    """ColregPolicy.decide by hand, own ship at the origin heading north at 0.5 m/s: an overtaker
    at 0.9 m/s on the starboard quarter converging at 25 deg (drifting to port), inside the
    stand-on action range (7 L), gives the port side (the way it drifts, away from it); its mirror
    on the port quarter the starboard side. Converging at 5 deg (under OVERTAKE_DRIFT_DEG) keeps
    the geometric side (None); outside 7 L the own ship stands on; with OVERTAKEN_TURN_AWAY off
    the geometric side is back."""
    from shipgnc.controllers import colreg
    cases = [((-4 * L, 4 * L), -25.0, -1.0), ((-4 * L, -4 * L), 25.0, 1.0), ((-5 * L, 0.6 * L), -5.0, None)]
    for xy, heading, side in cases:
        dec = ColregPolicy(L).decide(0, (0.0, 0.0), 0.0, 0.5, xy, math.radians(heading), 0.9, L)
        assert dec.situation == OVERTAKEN and dec.act, dec
        assert dec.side == side, (xy, heading, dec)
    far = ColregPolicy(L).decide(0, (0.0, 0.0), 0.0, 0.5, (-6 * L, 6 * L), math.radians(-25.0), 0.9, L)
    assert far.situation == OVERTAKEN and not far.act
    monkeypatch.setattr(colreg, "OVERTAKEN_TURN_AWAY", False)
    dec = ColregPolicy(L).decide(0, (0.0, 0.0), 0.0, 0.5, (-4 * L, 4 * L), math.radians(-25.0), 0.9, L)
    assert dec.act and dec.side is None


# Overtaken members (own ship north; an overtaker of the own size at 1.5-1.9 times the own speed
# from a quarter, converging at 20-28 deg on a collision point 24-38 L ahead): held-out draws of
# docs/ENCOUNTERS.md that collided for every controller before the overtaken ship turned away:
# (plant, own speed m/s, target length m, beam m, speed m/s, centre m, heading deg, path end m, duration s)
OVERTAKEN_AWAY_HARD = [("kvlcc2", 1.179, 7.0, 1.166667, 2.1132, [-104.253, 127.135], -25.461, 330.051, 503.9),
                  ("paper-tanker", 0.5, 2.58, 0.43, 0.9567, [-68.813, -88.127], 28.048, 159.116, 572.8),
                  ("tanker-model", 0.5, 2.58, 0.43, 0.8896, [-56.319, 67.966], -25.027, 151.373, 544.9)]


@pytest.mark.parametrize("case", OVERTAKEN_AWAY_HARD, ids=["kvlcc2-starboard-quarter", "paper-tanker-port-quarter",
                                                      "tanker-model-starboard-quarter"])
def test_an_overtaken_ship_keeps_clear_of_a_fast_converging_overtaker(case, monkeypatch):
    """Rule 17(a)(ii), (b) for an overtaken ship (ours: colreg.OVERTAKEN_TURN_AWAY): it stands on
    until the overtaker is inside 7 L, then turns the way the overtaker drifts, away from it. Each
    member passes clear (no collision, no closer than 1 L) with the factory vf-smc and with
    los-smc-vo, turning to the side away from the overtaker, and arrives; with the geometric side
    (the rule off) each collides for at least one of them."""
    from shipgnc.controllers import colreg
    sc = _one_target("overtaken", *case)
    centre = case[5]   # the overtaker's start (m): on the starboard quarter when east of the path
    away = "port" if centre[1] > 0 else "starboard"
    for ctrl in ("vf-smc", "los-smc-vo"):
        r = simulate(sc, make_controller(ctrl, sc))
        assert r.arrived and not r.collided, (ctrl, r.message)
        summary = encounter_summary(r)["encounters"][0]
        assert summary["situation"] == OVERTAKEN
        assert summary["min_distance_L"] > 1.0, (ctrl, summary)
        assert summary["turn_side"] == away, (ctrl, summary)
    monkeypatch.setattr(colreg, "OVERTAKEN_TURN_AWAY", False)
    assert any(simulate(sc, make_controller(ctrl, sc)).collided for ctrl in ("vf-smc", "los-smc-vo")), \
        "the hard member is no longer hard"
