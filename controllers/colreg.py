"""COLREG decisions for the avoidance: which way to turn, and whether to stand on (rules 13-17).

The situation of each target ship comes from the kernel's rule set
(:func:`shipgnc.core.encounters.classify`, thresholds and sources there and in
docs/ENCOUNTERS.md); this module turns it into what the guidance and the MPCs need:

* ``side``: +1 forces the avoidance to starboard (head-on, Rule 14(a); crossing give-way, Rules
  15-16, where a starboard turn passes astern of the stand-on ship); an overtaken ship that acts
  turns the way a converging overtaker drifts, away from it (``OVERTAKEN_TURN_AWAY``, ours, Rule
  17(b)); None keeps the geometric side (overtaking, Rule 13 lets the overtaking ship pass either
  side, though a drifting target is passed astern of its motion; a crossing stand-on ship once it
  acts, Rule 17(b): the action that best aids to avoid collision; no risk).
* ``act``: False while the own ship must keep its course and speed (stand-on, Rule 17(a)(i)),
  until the range falls below the stage-3 range (7 L, Rule 17(a)(ii): the stand-on ship may act
  when the give-way ship does not) or the CPA of a collision course comes closer than the own
  ship's last moment of independent action (:func:`shipgnc.core.encounters.stand_on_may_act`:
  ``last_moment_margin`` = 1 times its 90 deg turn time, Rule 17(b); crossing stand-on only:
  an overtaken ship keeps the 7 L range, with which it collided less), or while the own ship
  gives way to another target.
  Once a stand-on ship acts for a target it keeps acting until the target is passed (its own
  manoeuvre opens the DCPA, which must not send it back to standing on).

The 90 deg turn time is the plant's own (:func:`turn_time_s`, from its 35 deg turning circle)
when the caller passes it (``ColregPolicy(turn_time_s=...)``), else ``turn_time_LU`` own lengths
over the own speed (the slowest-turning plant of the registry).

The situation of a target is classified whenever a risk of collision exists (the avoidance may
act before the rules' classification range) and latched once the target is inside that range
(19 L), kept until the target is passed (TCPA < 0 and the range above the preferred distance,
2 L; an overtaken target also abaft the beam, Rule 13(d) "finally past and clear"), so a
manoeuvre that removes the risk does not undo its own reason.

Hooks (small functions the avoidance modules call):

* :meth:`ColregPolicy.decide` in the repelling field / VO gate (vf-smc, los-smc-vo): the side of
  the correction and the f_i = 0 of a stand-on target;
* :func:`colreg_reference` in the MPCs (nmpc, ltv-mpc): the tracked path offset 3 L to starboard
  while giving way or overtaking (an early and substantial action whatever the horizon), half
  speed while a stand-on target is close enough to act on; their keep-out regions are unchanged.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

from shipgnc.core.encounters import (DEFAULT_THRESHOLDS, GIVE_WAY, GIVE_WAY_SITUATIONS, HEAD_ON, OVERTAKEN, OVERTAKING,
                                     SAFE,
                                     SITUATIONS,
                                     STAND_ON, STAND_ON_SITUATIONS, ColregThresholds, bearings_deg, classify, cpa,
                                     last_moment_s, stand_on_may_act)

#: an overtaken target whose course differs from the own by more than this (deg) is passed on the
#: side it drifts away from (ours; Rule 13 leaves the side to the overtaking ship); below it the
#: own course's own swing would pick the side, and the geometric side stays
OVERTAKE_DRIFT_DEG = 10.0
#: an overtaken ship that acts turns the way a converging overtaker drifts (away from it), when
#: the overtaker's course differs from the own by more than OVERTAKE_DRIFT_DEG (ours, Rule 17(b);
#: False: the geometric side, as before; docs/ENCOUNTERS.md)
OVERTAKEN_TURN_AWAY = True
#: starboard offset of the path an MPC tracks while it gives way (head-on, crossing), own lengths (ours)
PATH_OFFSET_L = 3.0
#: speed reference ratio of an MPC whose stand-on target is close enough to act on, and of the
#: field while it slows for a crossing stand-on target (ObstacleField._slows_for_stand_on) (ours)
STAND_ON_SPEED_RATIO = 0.5


@dataclass(frozen=True)
class ColregDecision:
    """What the rules ask for one target now.

    Parameters
    ----------
    situation : str
        One of :data:`shipgnc.core.encounters.SITUATIONS`.
    side : float or None
        +1: avoid to starboard; None: the avoidance's own geometric choice.
    act : bool
        False: stand on (no avoidance correction for this target).
    """

    situation: str
    side: float | None
    act: bool


class ColregPolicy:
    """Per-run COLREG state of the targets (latched situations); call :meth:`decide` each step.

    Parameters
    ----------
    own_length_m : float
        Own hull length (m).
    thresholds : ColregThresholds
        Rule-set thresholds (angles in deg, distances in L).
    enabled : bool
        False: every target is "safe" with the geometric side (the paper's rule-free avoidance).
    turn_time_s : float, optional
        The own ship's time to alter course by 90 deg (s), e.g. :func:`turn_time_s` of its plant
        at the path speed; default ``thresholds.turn_time_LU`` own lengths over the own speed.
    """

    def __init__(self, own_length_m: float, thresholds: ColregThresholds = DEFAULT_THRESHOLDS,
                 enabled: bool = True, turn_time_s: float | None = None):
        if not (math.isfinite(own_length_m) and own_length_m > 0):
            raise ValueError(f"own_length_m must be finite and > 0, got {own_length_m!r}")
        if turn_time_s is not None and not (math.isfinite(turn_time_s) and turn_time_s > 0):
            raise ValueError(f"turn_time_s must be finite and > 0 s, got {turn_time_s!r}")
        self.own_length_m = float(own_length_m)
        self.th = thresholds
        self.enabled = bool(enabled)
        self.turn_time_s = turn_time_s
        self.latched: dict = {}
        self.acting: set = set()       # stand-on targets the own ship has begun to act for

    def decide(self, key, own_xy, own_course_rad: float, own_speed: float, tgt_xy, tgt_course_rad: float,
               tgt_speed: float, tgt_length_m: float) -> ColregDecision:
        """The decision for target ``key`` (any hashable, e.g. the obstacle index).

        Parameters
        ----------
        key : hashable
            Identifies the target across calls.
        own_xy, tgt_xy : pair of float
            Positions (north, east), m.
        own_course_rad, tgt_course_rad : float
            Courses over ground (rad).
        own_speed, tgt_speed : float
            Speeds over ground (m/s).
        tgt_length_m : float
            Target length (m); L = max(own, target) for the distance thresholds.
        """
        if not self.enabled:
            return ColregDecision(SAFE, None, True)
        L = max(self.own_length_m, float(tgt_length_m))
        ov = (own_speed * math.cos(own_course_rad), own_speed * math.sin(own_course_rad))
        tv = (tgt_speed * math.cos(tgt_course_rad), tgt_speed * math.sin(tgt_course_rad))
        tcpa, dcpa = cpa(own_xy, ov, tgt_xy, tv)
        rng = math.dist(own_xy, tgt_xy)
        situation = self.latched.get(key)
        passed = float(tcpa) <= 0.0 and rng > self.th.preferred_distance_L * L
        if passed:
            self.acting.discard(key)
        if situation == OVERTAKING:   # Rule 13(d): overtaking until past and clear: target abaft the beam
            beta, _, _ = bearings_deg(own_xy, own_course_rad, tgt_xy, tgt_course_rad)
            passed = passed and abs(float(beta)) > self.th.abaft_beam_deg
        if situation is not None and passed:
            del self.latched[key]          # passed and opening: released
            situation = None
        if situation is None:
            # classified whenever there is a risk (the avoidance may act before the rules' stage 2),
            # latched once inside the classification range
            situation = classify(own_xy, own_course_rad, own_speed, tgt_xy, tgt_course_rad, tgt_speed, L, self.th)
            if situation != SAFE and rng < self.th.classify_range_L * L:
                self.latched[key] = situation
        duty = any(k != key and s in GIVE_WAY_SITUATIONS for k, s in self.latched.items())
        # the last moment on the crossing only: when overtaken it measured worse (docs/ENCOUNTERS.md)
        if situation == STAND_ON and key not in self.acting:
            last = last_moment_s(self.own_length_m, own_speed, self.th, self.turn_time_s)
            if bool(stand_on_may_act(rng, float(tcpa), float(dcpa), L, last, self.th)):
                self.acting.add(key)
        if situation == OVERTAKING:
            # Rule 13 lets the overtaking ship pass either side: pass on the side the target drifts
            # away from (astern of its motion across the own course), not the geometric side,
            # which turned into a target drifting towards it (docs/ENCOUNTERS.md)
            drift = math.remainder(tgt_course_rad - own_course_rad, math.tau)   # + : drifting to starboard
            if abs(drift) > math.radians(OVERTAKE_DRIFT_DEG):
                return ColregDecision(situation, -1.0 if drift > 0.0 else 1.0, True)
        decision = decision_for(situation, rng, L, self.th, duty_elsewhere=duty or key in self.acting)
        if situation == OVERTAKEN and decision.act and OVERTAKEN_TURN_AWAY:
            # an overtaken ship that acts (Rule 17(a)(ii), (b)) turns the way a converging
            # overtaker drifts, away from it: the overtaker's relative motion then runs along the
            # own ship's side. The geometric side often turned towards it, across its track, and a
            # fast overtaker (1.8 times the own speed) hit the turning ship (docs/ENCOUNTERS.md)
            drift = math.remainder(tgt_course_rad - own_course_rad, math.tau)   # + : drifting to starboard
            if abs(drift) > math.radians(OVERTAKE_DRIFT_DEG):
                return ColregDecision(situation, 1.0 if drift > 0.0 else -1.0, True)
        return decision


def decision_for(situation: str, range_m: float, length_m: float,
                 th: ColregThresholds = DEFAULT_THRESHOLDS, duty_elsewhere: bool = False) -> ColregDecision:
    """Side and stand-on gate of a situation at a range (see the module docstring).

    Parameters
    ----------
    situation : str
        A situation of :mod:`shipgnc.core.encounters`.
    range_m : float
        Current range to the target (m).
    length_m : float
        L (m) of the distance thresholds.
    th : ColregThresholds
        Thresholds.
    duty_elsewhere : bool
        The own ship gives way to another target: it is manoeuvring anyway, so it does not stand
        on for this one (Rule 17 does not relieve it of a give-way duty). :meth:`ColregPolicy.decide`
        also sets it once the last moment of independent action has come (Rule 17(b)).
    """
    if situation in GIVE_WAY_SITUATIONS and situation != "overtaking":
        return ColregDecision(situation, 1.0, True)
    if situation in STAND_ON_SITUATIONS:
        may_act = duty_elsewhere or range_m < th.stand_on_action_range_L * length_m
        return ColregDecision(situation, None, may_act)
    return ColregDecision(situation, None, True)


#: rudder angle of the turning circle that gives a plant's 90 deg turn time (deg; the design's, ITTC)
TURN_RUDDER_DEG = 35.0
_TURN_TIMES: dict[str, float] = {}


def turn_time_s(plant, speed_mps: float) -> float:
    """The plant's time to alter course by 90 deg (s) at ``speed_mps``: ``time_to_90_s`` of its
    35 deg starboard turning circle (:func:`shipgnc.controllers.manoeuvres.turning_circle`, rudder
    servo and its rate limit included), cached in-process by the plant's parameters and speed.

    Parameters
    ----------
    plant : Plant
        The own ship's plant.
    speed_mps : float
        Approach speed (m/s), > 0.
    """
    from shipgnc.controllers.manoeuvres import turning_circle   # a manoeuvre simulation: only when asked
    from shipgnc.core.result import jsonable
    if not (math.isfinite(speed_mps) and speed_mps > 0):
        raise ValueError(f"speed_mps must be finite and > 0, got {speed_mps!r}")
    key = json.dumps({"type": type(plant).__name__, "plant": jsonable(plant.describe()),
                      "speed": float(speed_mps)}, sort_keys=True, default=str)
    if key not in _TURN_TIMES:
        figures = turning_circle(plant, TURN_RUDDER_DEG, speed_mps=speed_mps).metadata["manoeuvre"]["figures"]
        t90 = float(figures["time_to_90_s"])
        if not (math.isfinite(t90) and t90 > 0):
            raise ValueError(f"turn_time_s: the {TURN_RUDDER_DEG:g} deg turning circle of {plant.name} "
                             f"never reached 90 deg")
        _TURN_TIMES[key] = t90
    return _TURN_TIMES[key]


#: numeric code of each situation, for the ``colreg_i`` info series (plots)
SITUATION_CODES = {s: float(k) for k, s in enumerate(SITUATIONS)}


def colreg_reference(policy: ColregPolicy, obs, obstacles, t: float,
                     offset_L: float = PATH_OFFSET_L) -> tuple[float, float]:
    """(starboard offset m, speed ratio) of an MPC's reference under the rules.

    Offset ``offset_L`` own lengths to starboard of the path while the own ship gives way to a
    head-on or crossing target ship (an early and substantial starboard action, Rules 14-16,
    whatever the MPC's horizon) or overtakes one (on its starboard side, which Rule 13 allows);
    speed ratio ``STAND_ON_SPEED_RATIO`` while a stand-on target is inside the range where the own
    ship may act (Rules 17(a)(ii), 17(b) and 8(e): slacken speed rather than turn to port; also
    while giving way to another target, so the starboard offset does not run into the stand-on
    target's track), else 1.

    Parameters
    ----------
    policy : ColregPolicy
        The MPC's per-run policy.
    obs : Observation
        Own ship now.
    obstacles : sequence of Obstacle
        The scenario's obstacles (only moving target ships count).
    t : float
        Time (s).
    offset_L : float
        Offset in own lengths.
    """
    give_way, slow = False, False
    for j, o in enumerate(obstacles):
        if not policy.enabled or o.shape != "ship" or not o.is_moving:
            continue
        vn, ve = (float(v) for v in o.velocity(t))
        tx, ty, _ = (float(v) for v in o.pose(t))
        dec = policy.decide(j, (obs.x, obs.y), obs.psi + obs.beta, obs.U, (tx, ty), math.atan2(ve, vn),
                            math.hypot(vn, ve), o.size_m[0])
        give_way |= dec.situation in (HEAD_ON, GIVE_WAY, OVERTAKING)
        slow |= dec.situation in STAND_ON_SITUATIONS and dec.act
    return (offset_L * policy.own_length_m if give_way else 0.0), (STAND_ON_SPEED_RATIO if slow else 1.0)
