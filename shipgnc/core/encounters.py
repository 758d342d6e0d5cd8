"""COLREG rules 13-17: encounter classification and per-run encounter metrics (pure functions).

Conventions (North-East frame, angles clockwise from north):

* beta : relative bearing of the target seen from the own ship, from the own course over
  ground, wrapped to (-180, 180] deg; beta > 0 is to starboard.
* alpha : contact angle, the bearing of the own ship seen from the target, from the target's
  course, wrapped the same way; alpha < 0 means the own ship is on the target's port side.
* dchi : target course minus own course.

Classification (:func:`classify`), the rule set of the Ocean Engineering 2023 COLREG evaluator
(doi:10.1016/j.oceaneng.2023.115991) as encoded in both public configurations of it
(NTNU-TTO/SFI-AutoShip-COLAV-simulator ``config/evaluator.yaml`` and the marinehdk/colav-simulator
``oe2023_simulated-v1.yaml``; the two agree on every angle):

* head-on (Rule 14): |beta| <= 13 and |alpha| <= 13 and |dchi| >= 180 - 2*13 deg;
* overtaking, own ship gives way (Rule 13): own ship abaft the target's beam (|alpha| > 112.5,
  COLREG 13(b) "more than 22.5 degrees abaft her beam"), target within 45 deg of the own bow and
  the own ship faster;
* overtaken, own ship stands on (Rules 13, 17): the mirror image;
* crossing, own ship gives way (Rules 15, 16): 10 < beta <= 112.5 and -112.5 <= alpha < -10;
* crossing, own ship stands on (Rules 15, 17): -112.5 <= beta < -10 and 10 < alpha <= 112.5.

Where the evaluator leaves a gap (a risk of collision that none of the sectors above covers,
e.g. a target within 10 deg of the bow that is not head-on) we follow Rule 15's own test: the
own ship gives way if it sees the target to starboard of the line of sight *and* the target
sees it to port (alpha < 0), else it stands on (ours).

Distances are in ship lengths L = max(own length, target length), so the same file holds at
model and at full scale. The OE2023 evaluator's distances (marinehdk reading of the paper's
tables 2-6: near miss 50 m, minimum acceptable 100 m, preferred 200 m, stage entries 1900 / 700 /
200 m) are for a 100 m ship in our reading (L_ref = 100 m is our choice: it makes them 0.5 / 1 /
2 L and 19 / 7 / 2 L); the time-free stage ranges replace the evaluator's 2500/1100 m (NTNU).
See docs/ENCOUNTERS.md.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

HEAD_ON = "head-on"
GIVE_WAY = "crossing-give-way"
STAND_ON = "crossing-stand-on"
OVERTAKING = "overtaking"
OVERTAKEN = "overtaken"
SAFE = "safe"
SITUATIONS = (HEAD_ON, GIVE_WAY, STAND_ON, OVERTAKING, OVERTAKEN, SAFE)
#: the situations in which the own ship must keep out of the way (and turn to starboard)
GIVE_WAY_SITUATIONS = (HEAD_ON, GIVE_WAY, OVERTAKING)
STAND_ON_SITUATIONS = (STAND_ON, OVERTAKEN)
RULES = {HEAD_ON: "Rule 14", GIVE_WAY: "Rules 15-16", STAND_ON: "Rules 15, 17",
         OVERTAKING: "Rule 13", OVERTAKEN: "Rules 13, 17", SAFE: "-"}


@dataclass(frozen=True)
class ColregThresholds:
    """Rule-set thresholds: angles in degrees (as published), distances in ship lengths L.

    Parameters
    ----------
    head_on_deg : float
        alpha_crit_14 of OE2023: 13 deg.
    overtaking_bow_deg : float
        alpha_crit_13 of OE2023: the overtaken ship within 45 deg of the overtaking ship's bow.
    crossing_min_deg : float
        alpha_crit_15 of OE2023: 10 deg.
    abaft_beam_deg : float
        112.5 deg: COLREG Rule 13(b) (22.5 deg abaft the beam); OE2023 overtaking sector.
    manoeuvre_course_deg : float
        Course change that marks the start of a manoeuvre: theta_sm_lim = 10 deg of OE2023 (the
        smallest starboard manoeuvre the evaluator counts).
    manoeuvre_speed_ratio : float
        Relative speed reduction that marks a manoeuvre: 0.25 (OE2023, marinehdk reading; NTNU's
        configuration has 0.5).
    near_miss_L, min_distance_L, preferred_distance_L : float
        0.5, 1 and 2 L: OE2023 r_nm 50 m, r_min 100 m, r_pref 200 m at L_ref = 100 m (ours).
    classify_range_L : float
        Stage-2 entry (the rules apply; the situation is fixed here): 19 L (OE2023 1900 m).
    stand_on_action_range_L : float
        Stage-3 entry (Rule 17(a)(ii): the stand-on ship may act): 7 L (OE2023 700 m).
    turn_time_LU : float
        Time the own ship needs to alter course by 90 deg, in own lengths over own speed (L / U),
        where the plant's own figure is not known: 9 L/U, ours (the slowest-turning plant of the
        registry, paper-tanker, reaches 90 deg of a 35 deg turning circle at 0.5 m/s in 44.6 s =
        8.65 L/U; tanker-model 3.59, kvlcc2 4.35, esso-osaka-mss 3.01, nomoto 7.47).
    last_moment_margin : float
        The last moment of independent action (Rule 17(a)(ii)/(b), :func:`stand_on_may_act`) is
        this many times the 90 deg turn time before the CPA: 1, ours (1.25 cut the drawn crossing
        collisions a little further, 28 instead of 33 of 360, but made Imazu case 4 collide;
        docs/ENCOUNTERS.md).
    risk_horizon_L : float
        A target is a risk only if its CPA lies within this many lengths of run of the own
        ship (TCPA * own speed); 40 L, ours (about the Imazu starting range at our scale).
    """

    head_on_deg: float = 13.0
    overtaking_bow_deg: float = 45.0
    crossing_min_deg: float = 10.0
    abaft_beam_deg: float = 112.5
    manoeuvre_course_deg: float = 10.0
    manoeuvre_speed_ratio: float = 0.25
    near_miss_L: float = 0.5
    min_distance_L: float = 1.0
    preferred_distance_L: float = 2.0
    classify_range_L: float = 19.0
    stand_on_action_range_L: float = 7.0
    risk_horizon_L: float = 40.0
    turn_time_LU: float = 9.0
    last_moment_margin: float = 1.0

    def __post_init__(self) -> None:
        for key, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"colreg.{key}: must be a finite number > 0, got {value!r}")
        if not self.head_on_deg < 90.0 or not self.crossing_min_deg < self.abaft_beam_deg <= 180.0:
            raise ValueError("colreg: need head_on_deg < 90 and crossing_min_deg < abaft_beam_deg <= 180")
        if not self.stand_on_action_range_L < self.classify_range_L:
            raise ValueError("colreg.stand_on_action_range_L: must be below classify_range_L")


DEFAULT_THRESHOLDS = ColregThresholds()


def _wrap_deg(a):
    """Wrap degrees to (-180, 180]."""
    return 180.0 - np.mod(180.0 - np.asarray(a, dtype=float), 360.0)


def bearings_deg(own_xy, own_course_rad, tgt_xy, tgt_course_rad):
    """(beta, alpha, dchi) in degrees, wrapped to (-180, 180]; vectorised over samples.

    Parameters
    ----------
    own_xy, tgt_xy : pair of float or arrays
        Positions (north, east), m.
    own_course_rad, tgt_course_rad : float or array
        Courses over ground (rad, clockwise from north).
    """
    dx, dy = np.asarray(tgt_xy[0]) - np.asarray(own_xy[0]), np.asarray(tgt_xy[1]) - np.asarray(own_xy[1])
    los = np.degrees(np.arctan2(dy, dx))
    beta = _wrap_deg(los - np.degrees(own_course_rad))
    alpha = _wrap_deg(los + 180.0 - np.degrees(tgt_course_rad))
    dchi = _wrap_deg(np.degrees(tgt_course_rad) - np.degrees(own_course_rad))
    return beta, alpha, dchi


def cpa(own_xy, own_v, tgt_xy, tgt_v):
    """(signed TCPA s, DCPA m) under constant velocities; vectorised over samples.

    TCPA < 0: the CPA has passed. With equal velocities TCPA = 0 and DCPA is the range.
    Public formula (e.g. colav-simulator ``math_functions.cpa``): t = -(r . v)/|v|^2.
    """
    rx, ry = np.asarray(tgt_xy[0]) - np.asarray(own_xy[0]), np.asarray(tgt_xy[1]) - np.asarray(own_xy[1])
    vx, vy = np.asarray(tgt_v[0]) - np.asarray(own_v[0]), np.asarray(tgt_v[1]) - np.asarray(own_v[1])
    vv = vx * vx + vy * vy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(vv > 1e-12, -(rx * vx + ry * vy) / np.where(vv > 1e-12, vv, 1.0), 0.0)
    return t, np.hypot(rx + t * vx, ry + t * vy)


def classify_geometry(beta_deg: float, alpha_deg: float, dchi_deg: float, own_speed: float, tgt_speed: float,
                      th: ColregThresholds = DEFAULT_THRESHOLDS) -> str:
    """The situation from the angles alone (the caller has decided there is a risk).

    Parameters
    ----------
    beta_deg, alpha_deg, dchi_deg : float
        Relative bearing, contact angle and course difference (deg), see the module docstring.
    own_speed, tgt_speed : float
        Speeds over ground (m/s).
    th : ColregThresholds
        Thresholds.

    Returns
    -------
    str
        One of :data:`SITUATIONS` except "safe".
    """
    ab, aa = abs(beta_deg), abs(alpha_deg)
    if ab <= th.head_on_deg and aa <= th.head_on_deg and abs(dchi_deg) >= 180.0 - 2.0 * th.head_on_deg:
        return HEAD_ON
    if aa > th.abaft_beam_deg and ab < th.overtaking_bow_deg and own_speed > tgt_speed:
        return OVERTAKING
    if ab > th.abaft_beam_deg and aa < th.overtaking_bow_deg and tgt_speed > own_speed:
        return OVERTAKEN
    lo, hi = th.crossing_min_deg, th.abaft_beam_deg
    if lo < beta_deg <= hi and -hi <= alpha_deg < -lo:
        return GIVE_WAY
    if -hi <= beta_deg < -lo and lo < alpha_deg <= hi:
        return STAND_ON
    # a gap of the sector rules (ours): Rule 15's own test
    return GIVE_WAY if alpha_deg < 0.0 else STAND_ON


def is_risk(range_m: float, tcpa_s: float, dcpa_m: float, own_speed: float, length_m: float,
            th: ColregThresholds = DEFAULT_THRESHOLDS) -> bool:
    """Risk of collision: closing, CPA ahead within the horizon, DCPA below the preferred distance."""
    del range_m
    horizon_s = th.risk_horizon_L * length_m / max(own_speed, 1e-6)
    return bool(0.0 < tcpa_s <= horizon_s and dcpa_m < th.preferred_distance_L * length_m)


def last_moment_s(own_length_m: float, own_speed: float, th: ColregThresholds = DEFAULT_THRESHOLDS,
                  turn_time_s: float | None = None) -> float:
    """TCPA (s) below which a stand-on ship acts on its own: margin x its 90 deg turn time.

    Parameters
    ----------
    own_length_m : float
        Own hull length (m).
    own_speed : float or array
        Own speed over ground (m/s).
    th : ColregThresholds
        ``last_moment_margin`` and, without ``turn_time_s``, ``turn_time_LU``.
    turn_time_s : float, optional
        The own ship's time to alter course by 90 deg (s), e.g. from its turning circle
        (:func:`shipgnc.controllers.colreg.turn_time_s`); default ``turn_time_LU`` L / U.
    """
    if turn_time_s is None:
        return th.last_moment_margin * th.turn_time_LU * own_length_m / np.maximum(own_speed, 1e-6)
    return th.last_moment_margin * float(turn_time_s)


def stand_on_may_act(range_m: float, tcpa_s: float, dcpa_m: float, length_m: float, last_moment: float,
                     th: ColregThresholds = DEFAULT_THRESHOLDS) -> bool:
    """Rule 17(a)(ii)/(b): may a stand-on ship manoeuvre now?

    Yes inside the stage-3 range (``stand_on_action_range_L`` L, OE2023) or, whatever the range,
    once the CPA of a collision course (DCPA below ``min_distance_L`` L) is less than
    ``last_moment`` seconds away: the last moment at which the own ship's own manoeuvre still
    avoids the collision (Rule 17(b): "when ... collision cannot be avoided by the action of the
    give-way vessel alone, she shall take such action as will best aid to avoid collision").
    Otherwise it keeps its course and speed (Rule 17(a)(i)). Vectorised over samples.

    Parameters
    ----------
    range_m, tcpa_s, dcpa_m : float or array
        Range, constant-velocity TCPA and DCPA now (m, s, m).
    length_m : float
        L (m) of the distance thresholds.
    last_moment : float or array
        :func:`last_moment_s` of the own ship (s).
    th : ColregThresholds
        Thresholds.
    """
    range_m, tcpa_s, dcpa_m = np.asarray(range_m), np.asarray(tcpa_s), np.asarray(dcpa_m)
    return ((range_m < th.stand_on_action_range_L * length_m)
            | ((tcpa_s > 0.0) & (tcpa_s <= last_moment) & (dcpa_m < th.min_distance_L * length_m)))


def classify(own_xy, own_course_rad: float, own_speed: float, tgt_xy, tgt_course_rad: float, tgt_speed: float,
             length_m: float, th: ColregThresholds = DEFAULT_THRESHOLDS) -> str:
    """The COLREG situation of one target now: "safe" without a risk of collision.

    Parameters
    ----------
    own_xy, tgt_xy : pair of float
        Positions (north, east), m.
    own_course_rad, tgt_course_rad : float
        Courses over ground (rad).
    own_speed, tgt_speed : float
        Speeds over ground (m/s).
    length_m : float
        L for the distance thresholds (m): max of the two ship lengths.
    th : ColregThresholds
        Thresholds.
    """
    ov = (own_speed * math.cos(own_course_rad), own_speed * math.sin(own_course_rad))
    tv = (tgt_speed * math.cos(tgt_course_rad), tgt_speed * math.sin(tgt_course_rad))
    tcpa, dcpa = cpa(own_xy, ov, tgt_xy, tv)
    rng = math.dist(own_xy, tgt_xy)
    if not is_risk(rng, float(tcpa), float(dcpa), own_speed, length_m, th):
        return SAFE
    beta, alpha, dchi = bearings_deg(own_xy, own_course_rad, tgt_xy, tgt_course_rad)
    return classify_geometry(float(beta), float(alpha), float(dchi), own_speed, tgt_speed, th)
