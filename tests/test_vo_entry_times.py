"""The ellipse ConfP's time to enter: the scalar path, the array path and the stacked pass of the
reach rule's search (:func:`~shipgnc.controllers.velocity_obstacle.nearest_admissible_course`)
give the same numbers bit for bit, on the hard members of the class (the ship inside the ConfP
or on its boundary, velocities along a tangent or through the centre, zero relative velocity,
moving obstacles), and a finite time lands on the ellipse."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings, strategies as st

from shipgnc.controllers.velocity_obstacle import (ConflictDomain, _StackedEllipses, nearest_admissible_course,
                                                   time_to_enter, times_to_enter)

finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def ray_cases(draw):
    """(domain, x, y, vx, vy): a ConfP ellipse and a relative velocity from a start point drawn
    outside it, inside it, on its boundary, or with the velocity on a tangent or zero."""
    a = draw(st.floats(0.3, 40.0))
    b = draw(st.floats(0.3, 1.0)) * a
    cx, cy = draw(st.floats(-50, 50)), draw(st.floats(-50, 50))
    g = draw(st.floats(-4.0, 4.0))
    dom = ConflictDomain((cx, cy), a, b, g)
    where = draw(st.sampled_from(["outside", "inside", "boundary", "centre"]))
    t = draw(st.floats(0.0, 2 * math.pi))
    r = {"outside": draw(st.floats(1.0, 6.0)), "inside": draw(st.floats(0.0, 1.0)), "boundary": 1.0,
         "centre": 0.0}[where]
    ex, ey = a * r * math.cos(t), b * r * math.sin(t)
    x, y = cx + ex * math.cos(g) - ey * math.sin(g), cy + ex * math.sin(g) + ey * math.cos(g)
    kind = draw(st.sampled_from(["any", "tangent", "zero", "at centre"]))
    if kind == "zero":
        vx = vy = 0.0
    elif kind == "at centre":
        d = math.hypot(cx - x, cy - y) or 1.0
        vx, vy = (cx - x) / d, (cy - y) / d
    else:
        c = draw(st.floats(-math.pi, math.pi))
        if kind == "tangent" and where == "outside":   # along an edge of the exact tangent cone
            from shipgnc.controllers.velocity_obstacle import cone_edges
            base, al, ar = cone_edges(dom, x, y)
            c = base + draw(st.sampled_from([-al, ar]))
        s = draw(st.floats(0.01, 20.0))
        vx, vy = s * math.cos(c), s * math.sin(c)
    return dom, x, y, vx, vy


@settings(max_examples=400, deadline=None)
@given(ray_cases())
def test_scalar_and_array_paths_agree_bit_for_bit(case):
    dom, x, y, vx, vy = case
    t = time_to_enter(dom, x, y, vx, vy)
    arr = times_to_enter(dom, x, y, np.array([vx, vx]), np.array([vy, vy]))
    assert arr[0] == t and arr[1] == t
    if 0.0 < t < math.inf:   # the entry point lies on the ellipse (its normalised radius is 1)
        c, s = math.cos(dom.orientation_rad), math.sin(dom.orientation_rad)
        wx, wy = x + t * vx - dom.center_m[0], y + t * vy - dom.center_m[1]
        rho = math.hypot((c * wx + s * wy) / dom.semi_major_m, (-s * wx + c * wy) / dom.semi_minor_m)
        assert abs(rho - 1.0) < 1e-6


@settings(max_examples=150, deadline=None)
@given(st.lists(ray_cases(), min_size=1, max_size=6), st.floats(-math.pi, math.pi), st.floats(0.05, 5.0),
       st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=6, max_size=6))
def test_stacked_rows_equal_each_confp(cases, chi, speed, motions):
    """Each row of the stacked pass is times_to_enter of its ConfP, to the bit, from one own
    position (each case's ConfP moved so that the position relative to it is the drawn one)."""
    x, y = 3.0, -2.0
    domains, velocities = [], []
    for (dom, x0, y0, _, _), (ox, oy) in zip(cases, motions):
        # the same geometry seen from (x, y)
        domains.append(ConflictDomain((dom.center_m[0] + x - x0, dom.center_m[1] + y - y0),
                                      dom.semi_major_m, dom.semi_minor_m, dom.orientation_rad))
        velocities.append((ox, oy))
    courses = chi + np.linspace(-math.pi, math.pi, 73)
    vx, vy = speed * np.cos(courses), speed * np.sin(courses)
    rows = _StackedEllipses(domains, velocities, x, y).times(vx, vy)
    for k, (dom, (ox, oy)) in enumerate(zip(domains, velocities)):
        assert np.array_equal(rows[k], times_to_enter(dom, x, y, vx - ox, vy - oy))


def test_search_hand_case():
    """A circle of radius 2 m dead ahead at 10 m, horizon 20 s at 1 m/s: the nearest admissible
    course is the first course clear of the tangent at asin(2 / 10) = 11.54 deg, on starboard at
    the tie (search to 1/16 deg); a second circle far beyond the reach changes nothing."""
    near = ConflictDomain((10.0, 0.0), 2.0, 2.0, 0.0)
    far = ConflictDomain((500.0, 0.0), 2.0, 2.0, 0.0)
    edge = math.degrees(math.asin(0.2))
    for domains in ([near], [near, far], [far, near]):
        off, side = nearest_admissible_course(domains, [(0.0, 0.0)] * len(domains), 0.0, 0.0, 0.0, 1.0, 20.0)
        assert side == 1.0
        assert edge < math.degrees(off) <= edge + 1.0 / 16.0 + 1e-9
