"""Risk-gated repelling field around static obstacles: eqs. (16)-(18), (24)-(25).

The paper's eq. (16) divides two components of the same scaled vector, so the Gaussian
magnitude cancels and psi_r would be just the bearing from the obstacle to the ship; eq. (24)
takes the arctangent of a vector. We keep the paper's intent (documented in docs/AVOIDANCE.md):

* the anisotropic Gaussian of eqs. (17)-(18),
  ``G(p) = exp(-(a dx^2 + 2 b dx dy + c dy^2))``, sets *where and how strongly* the field acts;
* its direction ``n = (p - p0)/|p - p0|`` (eq. 17) sets *which way*: the correction turns the
  vector-field course chi_v toward n, i.e. away from the obstacle;
* the result is a bounded course correction added to psi_v (eq. 24)::

      psi_d = psi_v + sum_i f_i psi_r,i                               (eq. 24, f_i of eq. 25)

  With the risk gate on (the paper's cases a, c and the multi-obstacle runs), f_i = 1 while the
  velocity the guidance is about to choose (the vector-field course chi_v at the current speed)
  lies in obstacle i's VO cone, and the correction is the Gaussian share of the turn that leaves
  the cone::

      psi_r,i = s_i * min(A G_i(p), escape_i),   escape_i = edge angle - (chi_v - bearing) + margin

  so it is exactly zero outside every cone, never turns the course beyond the cone edge (the
  tangent to the ConfP, plus a 10 deg margin) and the ship passes at the ConfP distance instead
  of being pushed radially away. With the gate off (cases b and d) f_i = 1 everywhere and the
  field pushes radially: the course turns toward n_i by ``min(A G_i, psi_r_max, angle(chi_v, n_i))``,
  which is what makes those runs longer, as in the paper.
* Why the desired velocity in the gate: the paper's "if the ship chooses a velocity from the VO
  set, the ship collides". Testing the actual velocity instead makes the gate chatter: the
  correction takes the ship out of the cone, the gate opens, the vector field turns it back in.
* Symmetric case: when the obstacle is dead ahead (centre within 1 cm of the course line), n is
  opposite to chi_v and
  the side is undetermined; the rule is to alter course to starboard (s = +1) and pass the
  obstacle on the port side, as COLREG rules 8 and 14 suggest.
* The side is latched once an obstacle's correction becomes noticeable (A G > 0.05 rad) and kept
  while its risk lasts (released when f_i = 0): a ship that passes close to the tie direction
  must not flip-flop between sides.
* Course hold (ours, COLREG Rule 8): while the reach rule acts for a target ship the own ship
  stands on for (crossing stand-on, overtaken) and the range to it closes, the desired course
  is not turned back towards the path; following the cone edge of a converging target turned
  the ship back into it (:meth:`ObstacleField._hold_for_ships`, docs/ENCOUNTERS.md).

Eq. (18) as printed has ``-cos(2 gamma_o)`` in b, which couples x and y even for an unrotated
obstacle (b = -1/(4 sigma_x^2) at gamma_o = 0); the standard rotated Gaussian has sin(2 gamma_o)
in both terms. In the North-East frame with gamma_o clockwise from north (sigma_x along the
obstacle's long axis) the coefficients are

    a = cos^2/(2 sx^2) + sin^2/(2 sy^2),  b = sin(2g)/(4 sx^2) - sin(2g)/(4 sy^2),
    c = sin^2/(2 sx^2) + cos^2/(2 sy^2)

(the sign of b flips against the mathematical x-right/y-up frame, which is mirrored).
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from shipgnc.core.avoidance import AvoidanceSettings
from shipgnc.controllers.colreg import PATH_OFFSET_L, SITUATION_CODES, STAND_ON_SPEED_RATIO, ColregPolicy
from shipgnc.core.encounters import HEAD_ON, STAND_ON, STAND_ON_SITUATIONS, cpa, is_risk
from shipgnc.controllers.velocity_obstacle import (cone_edges, in_cone, local_domain,
                                                  local_polygon_domain,
                                                  nearest_admissible_course, time_to_enter)


#: the situations in which the give-way turn acts: head-on (Rule 14(a), each ship alters course to
#: starboard). Not a give-way crossing (Rules 15, 16): the same turn passed every drawn crossing
#: clear on paper-tanker and tanker-model but, on kvlcc2, turned back parallel to its path 3 L out
#: while a converging target from starboard still crossed its bow (held-out collisions 1 -> 4 of 72);
#: without the 3 L end it ran 6-17 L off its path (docs/ENCOUNTERS.md)
GIVE_WAY_TURN_SITUATIONS = (HEAD_ON,)
#: the largest change of the held course in one control period that the course hold takes as a
#: turn further to its side (rad); a larger one is the desired course wrapping round the other way
HOLD_STEP_MAX_RAD = 0.5 * math.pi
#: the step (rad) in which the turn sweep tries the courses between the own course and the
#: guidance course (:meth:`ObstacleField._swept_course`)
SWEEP_STEP_RAD = math.radians(5.0)


def gaussian_coefficients(sigma_x: float, sigma_y: float, gamma_o: float) -> tuple[float, float, float]:
    """(a, b, c) of eq. (18) in the North-East frame (see the module docstring)."""
    cg, sg, s2 = math.cos(gamma_o), math.sin(gamma_o), math.sin(2.0 * gamma_o)
    a = cg * cg / (2 * sigma_x ** 2) + sg * sg / (2 * sigma_y ** 2)
    b = s2 / (4 * sigma_x ** 2) - s2 / (4 * sigma_y ** 2)
    c = sg * sg / (2 * sigma_x ** 2) + cg * cg / (2 * sigma_y ** 2)
    return a, b, c


def gaussian(abc: tuple[float, float, float], dx: float, dy: float) -> float:
    """G = exp(-(a dx^2 + 2 b dx dy + c dy^2)) of eq. (17), in (0, 1]."""
    a, b, c = abc
    return math.exp(-(a * dx * dx + 2 * b * dx * dy + c * dy * dy))


#: the obstacle counts as dead ahead when its centre is within this distance (m) of the course line
HEAD_ON_TOLERANCE_M = 0.01
#: an obstacle's side is latched once its correction A G exceeds this (rad)
LATCH_THRESHOLD_RAD = 0.05


def repelling_side(chi_v: float, dx: float, dy: float) -> float:
    """+1 (turn to starboard) or -1 (port): the side of n = (dx, dy) relative to chi_v.

    When the obstacle centre is ahead within ``HEAD_ON_TOLERANCE_M`` of the course line (the
    symmetric case, where floating-point noise would otherwise decide), or the ship sits on the
    centre: starboard (COLREG).
    """
    c, s = math.cos(chi_v), math.sin(chi_v)
    lateral = dx * s - dy * c        # > 0: the obstacle lies to starboard of the course line
    ahead = -(dx * c + dy * s)       # > 0: the obstacle is ahead
    if abs(lateral) <= HEAD_ON_TOLERANCE_M and ahead >= 0.0:
        return 1.0
    return -1.0 if lateral > 0.0 else 1.0


def repelling_correction(chi_v: float, dx: float, dy: float, g: float,
                         amplitude_rad: float, max_correction_rad: float, side: float | None = None) -> float:
    """psi_r (rad) for one obstacle: turn chi_v toward n = (dx, dy)/|.| by min(A G, max, angle).

    ``dx, dy`` = ship position minus obstacle centre (m); ``side`` = +1 starboard / -1 port
    (default :func:`repelling_side`). The angle bound is the rotation from chi_v to n on that
    side, so the correction never turns the course past the repelling direction.
    """
    if g <= 0.0:
        return 0.0
    if side is None:
        side = repelling_side(chi_v, dx, dy)
    if dx == 0.0 and dy == 0.0:
        return side * min(amplitude_rad * g, max_correction_rad)
    diff = math.remainder(math.atan2(dy, dx) - chi_v, 2 * math.pi)  # chi_v -> n, in [-pi, pi]
    angle = abs(diff) if side * diff >= 0.0 else 2 * math.pi - abs(diff)
    return side * min(amplitude_rad * g, max_correction_rad, angle)


def cone_edge_correction(dom, x: float, y: float, chi_v: float, g: float, st: "AvoidanceSettings",
                         side: float | None, edges: tuple[float, float, float] | None = None) -> float:
    """Gated correction: the Gaussian share A G of the turn that takes chi_v out of the VO cone.

    psi_r = s * min(A G, escape), escape = angle from chi_v to the cone edge on side s plus
    ``escape_margin_rad``. It is zero outside the cone and never turns the course further than the
    edge (tangent to the ConfP), so the ship passes at the ConfP distance instead of being pushed
    radially away; the side s is the nearer edge (ties: starboard) unless latched. ``edges``:
    :func:`cone_edges` of ``dom`` at (x, y) if already computed.
    """
    base, a_left, a_right = cone_edges(dom, x, y) if edges is None else edges
    off = math.remainder(chi_v - base, 2 * math.pi)      # > 0: chi_v to starboard of the centre line
    if side is None:
        side = 1.0 if off >= -1e-12 else -1.0
    edge = a_right if side > 0 else a_left
    escape = (edge - side * off) + st.escape_margin_rad  # rotation on side s to reach the edge
    if escape <= 0.0:
        return 0.0
    return side * min(st.amplitude_rad * g, escape, math.pi)


def _in_bounding_cone(dom, x: float, y: float, vx: float, vy: float) -> bool:
    """Could (vx, vy) be in the VO cone of ``dom`` seen from (x, y)? False only when it lies
    outside the cone of the circle of radius ``dom.semi_major_m`` around the ConfP centre, which
    contains the ConfP: a cheap exact pre-test for eq. (21).
    """
    px, py = dom.center_m[0] - x, dom.center_m[1] - y
    d2, r = px * px + py * py, dom.semi_major_m
    if d2 <= r * r:
        return True
    dot = px * vx + py * vy
    # inside the circle's cone: dot >= |v| |p| cos(alpha), cos^2(alpha) = 1 - r^2 / d^2
    return dot > 0.0 and dot * dot >= (vx * vx + vy * vy) * (d2 - r * r)


class ObstacleField:
    """Evaluates eq. (24) for a set of static or moving obstacles (ConfP shapes precomputed).

    Parameters
    ----------
    obstacles : sequence of Obstacle
        The scenario's obstacles; moving ones are placed at their pose at each call's ``t``.
    settings : AvoidanceSettings
        Field, gate and variant settings.
    hull_length_m, hull_beam_m : float
        Own-ship hull (m): the ConfP margin is the half-diagonal plus ``domain_margin_m``; the
        reach horizon is ``horizon_lengths`` hull lengths.
    """

    def __init__(self, obstacles, settings: AvoidanceSettings, hull_length_m: float, hull_beam_m: float):
        self.settings = settings
        self.obstacles = tuple(obstacles)
        self.margin_m = 0.5 * math.hypot(hull_length_m, hull_beam_m) + settings.domain_margin_m
        # ConfP (ours): a circle's is the circle grown by the margin; with the reach variant any
        # other shape's is its convex hull grown by the margin (a polygon); the literal variant
        # keeps the earlier ellipses
        literal = settings.variant == "literal"
        self.local = [local_domain(o, self.margin_m, exact=False) if literal or o.shape == "circle"
                      else local_polygon_domain(o, self.margin_m) for o in self.obstacles]
        # a polygon's sigma_x lies along the long axis of its enclosing ellipse
        self.gauss_axis = [local_domain(o, self.margin_m).orientation_rad if o.shape == "polygon" else 0.0
                           for o in self.obstacles]
        self.horizon_m = settings.horizon_lengths * hull_length_m
        self._static = [self._placed(i, 0.0) for i, o in enumerate(self.obstacles)]
        # COLREG rules 13-17 for target ships (controllers/colreg.py); off in the paper-literal variant
        self.colreg = ColregPolicy(hull_length_m, enabled=settings.variant != "literal")
        # the side chosen for each obstacle is kept while its risk lasts (no flip-flopping when
        # the obstacle is nearly dead ahead); released when f_i returns to 0
        self.sides: list[float | None] = [None] * len(self.obstacles)
        self.reach_side: float | None = None
        self.engaged: list[float | None] = [None] * len(self.obstacles)
        # the desired course (rad) held while the reach rule acts for a target ship (Rule 8)
        self.held_course: float | None = None
        self.held_side = 0.0
        # the give-way turn (Rules 8(b), 14): only with the rules and target ships
        # the target ships (moving, shape "ship"), whom the rules and the turn sweep are for
        self.ship_indices = tuple(i for i, o in enumerate(self.obstacles) if o.shape == "ship" and o.is_moving)
        self.has_ships = self.colreg.enabled and bool(self.ship_indices)
        self.gives_way = self.has_ships and settings.give_way_turn_rad > 0.0
        #: the obstacles the turn sweep tests: the target ships the rules act on, and with
        #: sweep_static the obstacles that do not move (a moving circle crossing from starboard
        #: held the sweep on the far side of every turn back: a full round turn, docs/AVOIDANCE.md)
        self.sweep_indices = tuple(i for i, o in enumerate(self.obstacles)
                                   if (self.has_ships and i in self.ship_indices)
                                   or (settings.sweep_static and not o.is_moving))
        self.giving_way: set[int] = set()   # the targets the turn acts for, until the rules release them
        self.give_way_offset_m = PATH_OFFSET_L * hull_length_m
        self.slowing = False   # slowing for a stand-on target after the last call (speed_ratio)

    def _placed(self, i: int, t: float):
        """(ConfP, Gaussian coefficients, centre, velocity) of obstacle i at time t."""
        o = self.obstacles[i]
        x, y, g = (float(v) for v in o.pose(t))
        # a polygon's sigma_x lies along its ConfP's long axis (its outline has no orientation)
        gamma = g + self.gauss_axis[i]
        abc = gaussian_coefficients(o.sigma_m[0], o.sigma_m[1], gamma)
        vel = (0.0, 0.0)
        if o.is_moving and self.settings.vo_velocity == "relative":
            vn, ve = o.velocity(t)
            vel = (float(vn), float(ve))
        return self.local[i].placed(x, y, g), abc, (x, y), vel

    def _apply_colreg(self, i: int, f: float, x: float, y: float, chi: float, U: float, t: float,
                      info: dict) -> float:
        """f_i after the COLREG decision for obstacle i (a moving target ship): 0 while the own ship
        stands on; the side forced to starboard where the rules say so (controllers/colreg.py)."""
        o = self.obstacles[i]
        if o.shape != "ship" or not o.is_moving or not self.colreg.enabled:
            return f
        vn, ve = (float(v) for v in o.velocity(t))
        cx, cy, _ = (float(v) for v in o.pose(t))
        dec = self.colreg.decide(i, (x, y), chi, U, (cx, cy), math.atan2(ve, vn), math.hypot(vn, ve), o.size_m[0])
        info[f"colreg_{i}"] = SITUATION_CODES[dec.situation]
        if not dec.act:
            self.sides[i] = None
            return 0.0
        if f and dec.side is not None:
            self.sides[i] = dec.side
            if self.reach_side is None:
                self.reach_side = dec.side
        return f

    def _hold_for_ships(self, chi_v: float, total: float, x: float, y: float, vx: float, vy: float,
                        placed) -> float:
        """The correction after the course hold (ours, Rule 8(a), (d)): while the reach rule is
        engaged with a target ship the own ship stands on for and the range to it is closing,
        the desired course chi_v + total is never turned back towards the path, only further to
        the side it started on. A ship that followed the moving cone edge turned back onto a
        converging overtaker as the edge swept towards it (docs/ENCOUNTERS.md).

        ``x, y``: own position (m); ``vx, vy``: own velocity over ground (m/s); ``placed``:
        :meth:`at` of this step (the targets' centres, and the velocities the VO uses: the
        targets' own with the default ``vo_velocity = "relative"``, zero otherwise).
        """
        latched = self.colreg.latched
        for i, (e, o) in enumerate(zip(self.engaged, self.obstacles)):
            if e is None or o.shape != "ship" or not o.is_moving or latched.get(i) not in STAND_ON_SITUATIONS:
                continue
            (cx, cy), (ox, oy) = placed[i][2], placed[i][3]
            # the range closes (the relative velocity points at the target), or the target is
            # not yet passed and clear (inside the preferred distance): the engagement's release
            # test in __call__, so for a target engaged before this step it holds whenever the
            # target is still engaged
            if (cx - x) * (vx - ox) + (cy - y) * (vy - oy) > 0.0 or self._within_pass(i, cx - x, cy - y):
                break
        else:
            self.held_course = None
            return total
        course = chi_v + total
        if self.held_course is None:
            if total == 0.0:
                return total
            self.held_course, self.held_side = course, (1.0 if total > 0.0 else -1.0)
            return total
        # a step to the held side of more than a quarter turn is the course wrapping round
        # the other way (the reach rule's plan flipped side behind the ship), not a further turn
        if not 0.0 <= self.held_side * math.remainder(course - self.held_course, math.tau) <= HOLD_STEP_MAX_RAD:
            return math.remainder(self.held_course - chi_v, math.tau)
        self.held_course = course
        return total

    def _slows_for_stand_on(self, x: float, y: float, vx: float, vy: float, placed, t: float) -> bool:
        """Whether the reach rule acts for a crossing target ship the own ship stands on for, the
        range to it closes and, at the CPA of the present velocities, the target would be ahead of
        the own ship (ours, Rules 8(e), 17(b): slacken speed as well as turn; the speed ratio is
        the MPCs' :data:`~shipgnc.controllers.colreg.STAND_ON_SPEED_RATIO`). A stand-on ship that
        acts at the last moment turns to starboard, away from a target crossing from port: the
        target then crosses the way it turns, and a slow-turning hull (paper-tanker) turned alone
        collided with it. With the target astern at the CPA, slowing would put the own ship in
        its way (measured: more collisions, docs/ENCOUNTERS.md). Not when overtaken: the
        overtaker would then close faster. ``placed``: :meth:`at` of this step; ``t``: time (s),
        for the target's own velocity."""
        latched = self.colreg.latched
        for i, e in enumerate(self.engaged):
            if e is None or latched.get(i) != STAND_ON:
                continue
            (cx, cy) = placed[i][2]
            ox, oy = (float(v) for v in self.obstacles[i].velocity(t))
            if (cx - x) * (vx - ox) + (cy - y) * (vy - oy) <= 0.0:
                continue                       # the range opens
            tcpa, _ = cpa((x, y), (vx, vy), (cx, cy), (ox, oy))
            tc = max(0.0, float(tcpa))
            # ahead of the own ship at the CPA: slowing lets it cross ahead; astern, slowing
            # would put the own ship in its way
            if (cx + ox * tc - x - vx * tc) * vx + (cy + oy * tc - y - vy * tc) * vy > 0.0:
                return True
        return False

    def speed_ratio(self, near: bool) -> float:
        """The ratio of the path speed the guidance asks for after this step's call: the
        settings' ``slow_speed_ratio`` when ``near`` (an obstacle near and ahead), at most
        :data:`~shipgnc.controllers.colreg.STAND_ON_SPEED_RATIO` while slowing for a stand-on
        target (:meth:`_slows_for_stand_on`), else 1."""
        ratio = self.settings.slow_speed_ratio if near else 1.0
        return min(ratio, STAND_ON_SPEED_RATIO) if self.slowing else ratio

    def _swept_course(self, chi: float, chi_v: float, x: float, y: float, U: float, placed,
                      horizon_s: float) -> float | None:
        """The first course on the turn from the own course ``chi`` to ``chi_v`` (the short way,
        in steps of SWEEP_STEP_RAD, the present course excluded) whose velocity relative to one
        of the swept obstacles (``sweep_indices``: the target ships, and the static obstacles
        with ``sweep_static``) enters its ConfP within ``horizon_s``; None when the whole turn
        is clear."""
        turn = math.remainder(chi_v - chi, math.tau)
        n = int(abs(turn) / SWEEP_STEP_RAD)
        if n < 1:
            return None
        step = math.copysign(SWEEP_STEP_RAD, turn)
        for k in range(1, n + 1):
            c = chi + k * step
            vx, vy = U * math.cos(c), U * math.sin(c)
            for i in self.sweep_indices:
                dom, _, _, (ox, oy) = placed[i]
                if (_in_bounding_cone(dom, x, y, vx - ox, vy - oy)
                        and time_to_enter(dom, x, y, vx - ox, vy - oy) <= horizon_s):
                    return c
        return None

    def _within_pass(self, i: int, dx: float, dy: float) -> bool:
        """Whether obstacle i, at (dx, dy) m from the own ship, is a target ship the own ship
        stands on for that the rules have not yet released and that is inside the preferred
        passing distance (``preferred_distance_L``). An engagement with it is kept, and the
        course held, though the range opens: released there, the guidance turned the ship back
        towards its path across the bow of a target running beside it (docs/ENCOUNTERS.md)."""
        o = self.obstacles[i]
        if o.shape != "ship" or not o.is_moving or self.colreg.latched.get(i) not in STAND_ON_SITUATIONS:
            return False
        L = max(self.colreg.own_length_m, float(o.size_m[0]))
        return math.hypot(dx, dy) < self.colreg.th.preferred_distance_L * L

    def _gives_way_now(self, chi_v: float, x: float, y: float, U: float, t: float) -> bool:
        """Whether the give-way turn acts (ours, Rules 8(b), 8(d), 14; ``give_way_turn_rad``).

        It starts when a target ship in a situation of :data:`GIVE_WAY_TURN_SITUATIONS` (head-on;
        the rules' latched situation) would be a risk of collision
        (:func:`~shipgnc.core.encounters.is_risk`) were the own ship to sail ``chi_v`` at ``U``
        (m/s) from ``x, y`` (m), and it lasts until the rules release that target (passed and
        clear, Rule 8(d)). Released as soon as ``chi_v`` was clear of the risk, the ship turned
        back onto its path while still closing and passed at 1-1.5 L. Not when overtaking: Rule 13
        leaves the side open, and closing slowly the turn and its release alternated (the ship
        weaved behind its target, docs/ENCOUNTERS.md)."""
        colreg = self.colreg
        giving = self.giving_way
        giving.intersection_update(colreg.latched)      # released by the rules: passed and clear
        for i, situation in colreg.latched.items():
            if situation not in GIVE_WAY_TURN_SITUATIONS or i in giving:
                continue
            o = self.obstacles[i]
            cx, cy, _ = (float(v) for v in o.pose(t))
            vn, ve = (float(v) for v in o.velocity(t))
            tcpa, dcpa = cpa((x, y), (U * math.cos(chi_v), U * math.sin(chi_v)), (cx, cy), (vn, ve))
            if is_risk(0.0, float(tcpa), float(dcpa), U, max(colreg.own_length_m, float(o.size_m[0])), colreg.th):
                giving.add(i)
        return bool(giving)

    def reaches_ahead(self, x: float, y: float, chi_v: float, chi_next: float, U: float, t: float,
                      leg: tuple[float, float, float, float]) -> bool:
        """Does the next leg lead into an obstacle that the present course does not (the look-ahead switch)?

        ``leg`` = (x_w, y_w, cos gamma, sin gamma) of the next segment, from its first waypoint
        (m, North-East); ``chi_next``: the course (rad) the guidance would choose on it at the
        ship's position (x, y); ``chi_v``: the present course. True when, for an obstacle whose
        centre lies beyond that waypoint along the leg, the velocity along the leg from the waypoint
        or along ``chi_next`` from the ship, at the speed over ground ``U`` (m/s) and relative to
        the obstacle's, enters its ConfP within the reach horizon T_H = H / U, while ``chi_v`` does
        not. Pure: no side or latch state changes. Only with the reach rule (variant "reach", gate
        on); target ships under the COLREG rules are left to them (a stand-on ship keeps its course).
        """
        st = self.settings
        if st.variant != "reach" or not st.risk_gate:
            return False
        horizon_s = self.horizon_m / max(U, 1e-3)
        xw, yw, c, s = leg
        ax, ay = U * math.cos(chi_next), U * math.sin(chi_next)
        dvx, dvy = U * math.cos(chi_v), U * math.sin(chi_v)
        for i, (dom, _, (cx, cy), (ox, oy)) in enumerate(self.at(t)):
            o = self.obstacles[i]
            if o.shape == "ship" and o.is_moving and self.colreg.enabled:
                continue
            if (cx - xw) * c + (cy - yw) * s <= 0.0:
                continue          # not beyond the waypoint: the present leg's business
            on_leg = time_to_enter(dom, xw, yw, U * c - ox, U * s - oy) <= horizon_s
            if not (on_leg or _in_bounding_cone(dom, x, y, ax - ox, ay - oy)
                    and time_to_enter(dom, x, y, ax - ox, ay - oy) <= horizon_s):
                continue
            if not (_in_bounding_cone(dom, x, y, dvx - ox, dvy - oy)
                    and time_to_enter(dom, x, y, dvx - ox, dvy - oy) <= horizon_s):
                return True
        return False

    def at(self, t: float):
        """[(ConfP, Gaussian coefficients, centre, velocity used by the VO)] of every obstacle at ``t`` (s)."""
        return [self._placed(i, t) if o.is_moving else self._static[i] for i, o in enumerate(self.obstacles)]

    def __call__(self, x: float, y: float, chi_v: float, U: float, chi: float, info: dict,
                 t: float = 0.0, path_course: float | None = None,
                 cross_track_m: float | None = None) -> tuple[float, bool]:
        """Total correction psi_r (rad) and whether any obstacle is near and ahead.

        ``chi_v``: vector-field course (rad); ``U``, ``chi``: speed over ground (m/s) and
        course (rad) of the ship, used by the VO test; ``t``: time (s), for moving obstacles;
        ``path_course``, ``cross_track_m``: the path angle gamma_p (rad) the give-way turn is
        measured from and the cross-track error y_e (m, > 0 to starboard of the path) that ends
        it at :data:`~shipgnc.controllers.colreg.PATH_OFFSET_L` own lengths (without them: from
        ``chi_v``, and no end).
        Per-obstacle f_i, G_i, psi_r_i go to ``info`` (and ``reach``: 1 while the reach rule acts).
        """
        st = self.settings
        total = 0.0
        near = slows = False
        give_way, shift = False, 0.0
        if self.gives_way:
            # the give-way turn (ours, Rules 8(b), 14): while it acts, the course the field
            # corrects is at least give_way_turn_rad to starboard of the path's (a guidance with
            # a short look-ahead turns back towards its path steeply: a turn from chi_v left it
            # heading at the target) until the ship is PATH_OFFSET_L to starboard of its path (the
            # MPCs' offset), then parallel to it (held longer, a crossing ran 7 L out and met its
            # target again on the way back). The field works from that course: applied after it,
            # the floor overrode the reach rule, whose plan then found no admissible course
            give_way = self._gives_way_now(chi_v, x, y, U, t)
            if give_way:
                if path_course is None:
                    base = chi_v + st.give_way_turn_rad
                elif cross_track_m is not None and cross_track_m >= self.give_way_offset_m:
                    base = path_course
                else:
                    base = path_course + st.give_way_turn_rad
                shift = max(0.0, math.remainder(base - chi_v, math.tau))
                chi_v += shift
            info["give_way_turn"] = 1.0 if shift else 0.0
        use_desired = st.gate_velocity in ("desired", "either")
        use_actual = st.gate_velocity in ("actual", "either")
        placed = self.at(t)
        horizon_s = self.horizon_m / max(U, 1e-3)
        if self.sweep_indices and st.variant == "reach" and st.risk_gate:
            # the turn sweep (ours, Rule 8(d)): the field corrects the first course on the way
            # from the own course to chi_v that leads into a target ship's ConfP (or, with
            # sweep_static, a static obstacle's), not chi_v: a sluggish ship turning back to its path
            # sails every course in between; with chi_v clear of a target beside it, it turned
            # across the target's bow, and with chi_v clear of the next static obstacle it sailed
            # into it before the gate saw the risk
            swept = self._swept_course(chi, chi_v, x, y, U, placed, horizon_s)
            info["turn_sweep"] = 0.0 if swept is None else 1.0
            if swept is not None:
                step = math.remainder(swept - chi_v, math.tau)
                shift += step
                chi_v += step
        dvx, dvy = U * math.cos(chi_v), U * math.sin(chi_v)
        vx, vy = U * math.cos(chi), U * math.sin(chi)
        urgent, urgent_set = False, []
        for i, (dom, abc, (cx, cy), (ox, oy)) in enumerate(placed):
            dx, dy = x - cx, y - cy
            g = gaussian(abc, dx, dy)
            edges = None
            if not st.risk_gate:
                f = 1.0
            elif not (use_desired and _in_bounding_cone(dom, x, y, dvx - ox, dvy - oy)
                      or use_actual and _in_bounding_cone(dom, x, y, vx - ox, vy - oy)):
                f = 0.0          # outside the cone of a circle around the ConfP: outside its cone
            else:
                edges = cone_edges(dom, x, y)
                f = 1.0 if ((use_desired and in_cone(edges, dvx - ox, dvy - oy))
                            or (use_actual and in_cone(edges, vx - ox, vy - oy))) else 0.0
            if f == 0.0:
                self.sides[i] = None
            elif self.sides[i] is None and st.amplitude_rad * g > LATCH_THRESHOLD_RAD:
                self.sides[i] = repelling_side(chi_v, dx, dy)
            f = self._apply_colreg(i, f, x, y, chi, U, t, info)
            if st.risk_gate and st.bound == "cone-edge":
                psi_r = f * cone_edge_correction(dom, x, y, chi_v, g, st, self.sides[i], edges) if f else 0.0
            else:
                psi_r = repelling_correction(chi_v, dx, dy, g, st.amplitude_rad, st.max_correction_rad,
                                             self.sides[i])
            total += f * psi_r
            if (st.variant == "reach" and st.risk_gate and f
                    and time_to_enter(dom, x, y, dvx - ox, dvy - oy) <= horizon_s):
                urgent_set.append(i)
            dist = math.hypot(dx, dy)
            if dist < dom.semi_major_m + st.awareness_m and (dx * (dvx - ox) + dy * (dvy - oy)) < 0.0:
                near = True
            info[f"risk_{i}"] = f
            info[f"G_{i}"] = g
            info[f"psi_r_{i}"] = f * psi_r
        if st.variant == "reach" and st.risk_gate:
            # an obstacle stays engaged (its passing side kept) until it is no longer ahead
            for i, side_i in enumerate(self.engaged):
                if side_i is not None:
                    (cx, cy), (ox, oy) = placed[i][2], placed[i][3]
                    if ((cx - x) * (vx - ox) + (cy - y) * (vy - oy) <= 0.0
                            and not self._within_pass(i, cx - x, cy - y)):
                        self.engaged[i] = None
            newly = [i for i in urgent_set if self.engaged[i] is None]
            urgent = bool(newly) or any(e is not None for e in self.engaged)
        if urgent:
            # reach (ours): at least the turn to the nearest course that enters no ConfP within
            # the horizon, plus the escape margin, whatever sigma gives; the side: kept while the
            # rule acts; when it starts, starboard while the own ship gives way (the give-way
            # turn's side), else the side the paper's correction already turns to
            if self.reach_side is None and give_way:
                self.reach_side = 1.0
            elif self.reach_side is None and total != 0.0:
                self.reach_side = math.copysign(1.0, total)
            off, side = nearest_admissible_course([p[0] for p in placed], [p[3] for p in placed], x, y,
                                                  chi_v, U, horizon_s, self.reach_side,
                                                  [p[2] for p in placed], self.engaged)
            self.reach_side = side
            course = chi_v + off
            cc, sc = math.cos(course), math.sin(course)
            for i in newly:   # pass it on the side the chosen course leaves it
                (cx, cy), (ox, oy) = placed[i][2], placed[i][3]
                cross = (U * cc - ox) * (cy - y) - (U * sc - oy) * (cx - x)
                self.engaged[i] = -1.0 if cross > 0.0 else 1.0
            turn = off + side * st.escape_margin_rad if off != 0.0 else 0.0
            if abs(turn) > abs(total) or total * turn < 0.0 or off != 0.0:
                total = turn
            total = self._hold_for_ships(chi_v, total, x, y, vx, vy, placed)
            slows = self._slows_for_stand_on(x, y, vx, vy, placed, t)
        else:
            self.reach_side = None
            self.held_course = None
        info["reach"] = 1.0 if urgent else 0.0
        if self.has_ships:
            info["stand_on_slow"] = 1.0 if slows else 0.0
        self.slowing = slows
        total += shift
        info["psi_r"] = total
        return total, near
