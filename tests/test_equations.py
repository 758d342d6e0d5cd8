"""Equations of the paper against hand-computed values, and each defined once.

The arithmetic of every expected value is written out in the test; nothing here compares the
code with a copy of itself.
"""
import math
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from shipgnc.controllers.vector_field import cross_track_rate, theta_paper, vector_field_angle, vector_field_course
from shipgnc.core.path import PathTracker, WaypointPath
from shipgnc.models import NomotoParams, NomotoPlant, PAPER_NOMOTO, PAPER_NOMOTO_RAD_READING
from shipgnc.models.equations import ground_speed_and_drift, kinematics, nomoto_rate, rk4

ROOT = Path(__file__).resolve().parents[1]


def test_cross_track_eq3_hand_values():
    # path from (0,0) heading 45 deg; point (0, 2): y_e = -(0) sin45 + 2 cos45 = sqrt(2)
    path = WaypointPath(((0.0, 0.0), (10.0, 10.0)), 0.5)
    ye, along, gamma = path.cross_track(0.0, 2.0, 0)
    assert gamma == pytest.approx(math.pi / 4)
    assert ye == pytest.approx(math.sqrt(2.0))
    assert along == pytest.approx(math.sqrt(2.0))
    # to port of a northbound path is negative
    north = WaypointPath(((0.0, 0.0), (10.0, 0.0)), 0.5)
    assert north.cross_track(3.0, -1.5, 0)[0] == pytest.approx(-1.5)
    assert north.cross_track_array(np.array([3.0]), np.array([-1.5]))[0] == pytest.approx(-1.5)


def test_cross_track_beyond_a_hairpin_corner_keeps_the_earlier_segments_sign():
    """Path north to (10, 0), then back to (0, 1) (a 174 deg turn). A point beyond the corner,
    (10 + a, b) with small a, b > 0, is nearest to both segments at their shared waypoint: the
    distance hypot(a, b) twice (by hand), with sign + (starboard of the first leg) or - (port
    of the second). The earlier segment's sign is kept; before, the last ulp of the two equal
    distances chose, so a run and its batched twin (states equal to 1e-14) could report
    opposite signs."""
    path = WaypointPath(((0.0, 0.0), (10.0, 0.0), (0.0, 1.0)), 0.5)
    rng = np.random.default_rng(3)
    a, b = rng.uniform(0.01, 0.5, 400), rng.uniform(0.01, 0.04, 400)
    xs = np.concatenate([10.0 + a, np.nextafter(10.0 + a, np.inf), np.nextafter(10.0 + a, -np.inf)])
    ys = np.concatenate([b, b, b])
    got = path.cross_track_array(xs, ys)
    assert np.allclose(got, np.hypot(xs - 10.0, ys), rtol=1e-12, atol=0.0)


def test_cross_track_of_a_single_segment_is_the_signed_offset_and_0_where_undefined():
    """One segment (its own fast path): the offset from the unbounded line through it, by hand
    for an eastbound line (y_e = y - y0, +0.0 for -0.0), the same bits as the two-segment path
    along the same line on points beside its first half, and 0 where the position or the offset
    is not finite (the segment loop's nearest distance is never finite there)."""
    one = WaypointPath(((0.0, 2.0), (80.0, 2.0)), 0.5)
    two = WaypointPath(((0.0, 2.0), (40.0, 2.0), (80.0, 2.0)), 0.5)
    rng = np.random.default_rng(11)
    x, y = rng.uniform(-500.0, 40.0, 2000), rng.uniform(-300.0, 300.0, 2000)
    got = one.cross_track_array(x, y)
    np.testing.assert_array_equal(got, y - 2.0)
    np.testing.assert_array_equal(got.view(np.int64), two.cross_track_array(x, y).view(np.int64))
    with np.errstate(all="ignore"):
        special = one.cross_track_array(np.array([np.nan, np.inf, 3.0, 3.0, 1e308, 3.0]),
                                        np.array([0.0, 1.0, np.nan, -np.inf, 1e308, 2.0]))
    np.testing.assert_array_equal(special, [0.0, 0.0, 0.0, 0.0, 1e308 - 2.0, 0.0])   # 1e308: finite, its offset
    assert math.copysign(1.0, special[-1]) == 1.0      # on the line: +0.0
    # a line at 30 deg: the signed distance of points 5 m to port and starboard
    skew = WaypointPath(((0.0, 0.0), (10 * math.cos(math.pi / 6), 10 * math.sin(math.pi / 6))), 0.5)
    px, py = 4 * math.cos(math.pi / 6), 4 * math.sin(math.pi / 6)
    nx, ny = -math.sin(math.pi / 6), math.cos(math.pi / 6)   # starboard of the line
    np.testing.assert_allclose(skew.cross_track_array(np.array([px + 5 * nx, px - 5 * nx]),
                                                      np.array([py + 5 * ny, py - 5 * ny])), [5.0, -5.0], atol=1e-12)


def test_waypoint_switching_uses_the_next_segment():
    path = WaypointPath(((0.0, 0.0), (10.0, 0.0), (10.0, 10.0)), 0.5)
    tracker = PathTracker(path)
    assert tracker.update(5.0, 0.0)[2] == 0
    ye, gamma, k = tracker.update(10.5, 1.0)   # past the end of segment 0
    assert k == 1 and gamma == pytest.approx(math.pi / 2)
    assert ye == pytest.approx(-0.5)           # 0.5 m north of the eastbound leg is to port


def test_kinematics_eq5_hand_values():
    # psi = 30 deg, u = 1, v = 0.2: x_dot = cos30 - 0.2 sin30 = 0.866025 - 0.1, y_dot = sin30 + 0.2 cos30
    xd, yd, psid = kinematics(math.radians(30.0), 1.0, 0.2, 0.05)
    assert (xd, yd, psid) == pytest.approx((0.7660254, 0.6732051, 0.05), abs=1e-7)
    # psi = 90 deg (heading east): surge goes east, sway to starboard goes south
    assert kinematics(math.pi / 2, 1.0, 0.2, 0.05) == pytest.approx((-0.2, 1.0, 0.05), abs=1e-15)
    # psi = 180 deg: surge goes south, sway goes west; a current (0.1 N, -0.3 E) adds on
    assert kinematics(math.pi, 1.0, 0.2, 0.0, (0.1, -0.3)) == pytest.approx((-0.9, -0.5, 0.0), abs=1e-15)
    # psi = 0: body and North-East axes coincide
    assert kinematics(0.0, 0.7, -0.1, 0.0) == pytest.approx((0.7, -0.1, 0.0), abs=0.0)


def test_cross_track_rate_eq6_hand_values():
    # path at gamma_p = 30 deg, heading 60 deg: y_e_dot = U sin(psi - gamma_p + beta)
    gamma = math.radians(30)
    for (u, v), expected in (((1.0, 0.0), 0.5),                      # sin 30
                             ((0.0, 1.0), math.sqrt(3) / 2)):        # pure sway: beta = 90, sin 120
        xd, yd, _ = kinematics(math.radians(60), u, v, 0.0)
        assert -xd * math.sin(gamma) + yd * math.cos(gamma) == pytest.approx(expected, rel=1e-12)
    # the same through the path module: move 1 s along the kinematics, y_e grows by 0.5 m
    path = WaypointPath(((0.0, 0.0), (10 * math.cos(gamma), 10 * math.sin(gamma))), 0.5)
    xd, yd, _ = kinematics(math.radians(60), 1.0, 0.0, 0.0)
    assert path.cross_track(xd * 1.0, yd * 1.0, 0)[0] == pytest.approx(0.5, rel=1e-12)


def test_ground_speed_and_drift_hand_values():
    # heading north at 1 m/s in a 1 m/s easterly set: ground velocity (1, 1), U = sqrt 2, beta = 45 deg
    U, beta = ground_speed_and_drift(0.0, 1.0, 0.0, (0.0, 1.0))
    assert float(U) == pytest.approx(math.sqrt(2.0)) and float(beta) == pytest.approx(math.pi / 4)
    # no current: U = sqrt(1 + 0.01) = 1.004988, beta = atan(0.1) = 0.0996687, at any heading
    U, beta = ground_speed_and_drift(np.array([0.0, math.pi / 2, 3.0]), 1.0, 0.1)
    assert U == pytest.approx(np.full(3, 1.0049876)) and beta == pytest.approx(np.full(3, 0.0996687))
    # at rest the drift angle is defined as 0
    assert float(ground_speed_and_drift(1.0, 0.0, 0.0)[1]) == 0.0


def test_nomoto_rate_eq7_hand_values():
    # K = 0.1, T = 10, n3 = 2, n1 = 1, r = 0.1, delta = 0.2:
    # T r_dot = K delta - n3 r^3 - n1 r = 0.02 - 2 * 0.001 - 0.1 = -0.082  ->  r_dot = -0.0082
    assert nomoto_rate(0.1, 0.2, 10.0, 0.1, 2.0, 1.0) == pytest.approx(-0.0082, rel=1e-12)
    # with a bias b0 = 0.05: (0.02 + 0.05 - 0.002 - 0.1) / 10 = -0.0032
    assert nomoto_rate(0.1, 0.2, 10.0, 0.1, 2.0, 1.0, 0.05) == pytest.approx(-0.0032, rel=1e-12)
    # course unstable (n1 = -1): (0.02 - 0.002 + 0.1) / 10 = 0.0118
    assert nomoto_rate(0.1, 0.2, 10.0, 0.1, 2.0, -1.0) == pytest.approx(0.0118, rel=1e-12)
    # arrays, r = (0, 0.1, -0.1): (0.02, 0.02 - 0.102, 0.02 + 0.102) / 10
    r_dot = nomoto_rate(np.array([0.0, 0.1, -0.1]), 0.2, 10.0, 0.1, 2.0)
    assert r_dot == pytest.approx([0.002, -0.0082, 0.0122], rel=1e-12)
    # NomotoParams.rate_derivative is the same equation with its own fields
    p = NomotoParams(T_s=10.0, K_per_s=0.1, n3_s2_per_rad2=2.0, n1=1.0, b0_rad_s=0.05)
    assert p.rate_derivative(0.1, 0.2) == pytest.approx(-0.0032, rel=1e-12)


def test_nomoto_eq7_paper_parameters_and_units():
    p = PAPER_NOMOTO
    # n3 = 0.0669 s^2/deg^2 = 0.0669 (180/pi)^2 s^2/rad^2 = 219.62
    assert p.n3_s2_per_rad2 == pytest.approx(219.6197, rel=1e-6)
    assert PAPER_NOMOTO_RAD_READING.n3_s2_per_rad2 == 0.0669
    # r = 0.02 rad/s, delta = 10 deg = 0.1745329 rad: K delta = 0.0197048, n3 r^3 = 219.62 * 8e-6
    # = 0.0017570, so r_dot = (0.0197048 - 0.0017570 - 0.02) / 7.7515 = -2.64748e-4
    r, delta = 0.02, math.radians(10.0)
    assert p.rate_derivative(r, delta) == pytest.approx(-2.64748e-4, rel=1e-5)
    plant = NomotoPlant()
    x = plant.initial_state(0.0, 0.0, 0.0, 0.5, yaw_rate_rad_s=r)
    x[5] = delta
    xdot = plant.derivatives(0.0, x, [delta, x[6]])
    assert xdot[4] == pytest.approx(-2.64748e-4, rel=1e-5)
    assert xdot[:3] == pytest.approx([0.5, 0.0, r])  # heading north at 0.5 m/s, eq. (5)
    # steady rate solves the cubic
    rs = p.steady_rate(delta)
    assert p.rate_derivative(rs, delta) == pytest.approx(0.0, abs=1e-12)


def _casadi_value(fun, *args):
    """Evaluate ``fun`` of symbolic scalars at ``args`` through a CasADi Function."""
    xs = [ca.SX.sym(f"a{i}") for i in range(len(args))]
    out = fun(*xs)
    out = out if isinstance(out, tuple) else (out,)
    return [float(v) for v in ca.Function("f", xs, list(out)).call(list(args))]


def test_numpy_and_casadi_backends_agree():
    args = (0.13, -0.21, 7.7515, 0.1129, 219.6, 1.0, 0.003)
    expected = nomoto_rate(*args)
    assert _casadi_value(nomoto_rate, *args) == pytest.approx([expected], rel=1e-14)
    mx = [ca.MX.sym(f"m{i}") for i in range(2)]
    f_mx = ca.Function("f", mx, [nomoto_rate(mx[0], mx[1], *args[2:])])
    assert float(f_mx(*args[:2])) == pytest.approx(expected, rel=1e-14)
    kin = (1.1, 0.6, -0.05, 0.02)
    floats = kinematics(*kin, (0.1, -0.2))
    arrays = kinematics(*(np.full(3, v) for v in kin), (0.1, -0.2), lib=np)
    symbolic = _casadi_value(lambda *a: kinematics(*a, (0.1, -0.2), lib=ca), *kin)
    assert symbolic == pytest.approx(list(floats), rel=1e-14)
    for a, f in zip(arrays, floats):
        assert np.asarray(a) == pytest.approx(np.full(3, f), rel=1e-14)


def test_rk4_one_step_is_the_fourth_order_taylor_polynomial():
    # x' = -a x: one RK4 step gives 1 - ah + (ah)^2/2 - (ah)^3/6 + (ah)^4/24; ah = 0.5:
    # 1 - 0.5 + 0.125 - 0.0208333 + 0.0026042 = 0.6067708
    a = 0.5
    f = lambda x, u: -a * x  # noqa: E731
    assert rk4(f, 1.0, None, 1.0) == pytest.approx(0.6067708333, rel=1e-10)
    xs = ca.SX.sym("x")
    F = ca.Function("F", [xs], [rk4(f, xs, None, 1.0)])
    assert float(F(1.0)) == pytest.approx(0.6067708333, rel=1e-10)
    # zero-order hold: x' = u with u held gives x = u h exactly; columns with their own steps
    x = rk4(lambda x, u: np.broadcast_to(u, x.shape), np.zeros((2, 3)), 2.0, np.array([1.0, 2.0, 3.0]), 4)
    assert x == pytest.approx(np.array([[2.0, 4.0, 6.0]] * 2))


def test_rk4_is_fourth_order_on_a_linear_ode():
    # x' = -a x over 2 s: global error against exp(-2a) drops ~2^4 = 16 times when h halves
    a = 1.3
    f = lambda x, u: -a * x  # noqa: E731
    exact = math.exp(-a * 2.0)
    errors = [abs(rk4(f, 1.0, None, 2.0, n) - exact) for n in (32, 64, 128)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert ratios == pytest.approx([16.0, 16.0], rel=0.05), ratios  # 16.55, 16.27: tending to 16
    # the CasADi backend takes the same steps
    xs = ca.SX.sym("x")
    F = ca.Function("F", [xs], [rk4(f, xs, None, 2.0, 16)])
    assert float(F(1.0)) == pytest.approx(rk4(f, 1.0, None, 2.0, 16), rel=1e-14)


#: source patterns of each equation (what a re-coding of it looks like)
DEFINITION_PATTERNS = {
    "eq. (7)": (r"n3\w*\s*\*\s*[\w\[\]\.]+\s*\*\*\s*[23]\b",                          # n3 * r ** 3, its slope
                r"[\w\]\)]\s*\*\s*[\w\[\]\.]+\s*\*\*\s*3\s*-\s*[\w\[\]\.]+\s*\*\s*\w+",  # c * r ** 3 - d * r
                r"K\w*\s*\*\s*d(elta)?\w*\s*\+\s*b"),                                  # K * delta + b0
    "eq. (5)": (r"cos\([^()]*\)\s*-\s*[\w\.\[\]]+\s*\*\s*(\w+\.)?sin\(",              # u cos(psi) - v sin(psi)
                r"\b[\w\.]+\s*\*\s*c\s*-\s*[\w\.]+\s*\*\s*s\b",                        # u * c - v * s
                r"\*\s*(\w+\.)?cos\(psi\w*\)\s*\+"),                                   # u * cos(psi) + V_cx
    "RK4": (r"\bk[1-4]\s*=", r"k1\s*\+\s*2"),                                          # k1 = f(x); (k1 + 2 k2 ..)
}
SOURCE_FOLDERS = ("models", "controllers", "research", "experiments", "benchmarks", "shipgnc")


def definition_sites() -> dict:
    """{equation: set of (path, line) whose source matches one of its patterns}."""
    sites = {eq: set() for eq in DEFINITION_PATTERNS}
    for folder in SOURCE_FOLDERS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                for eq, patterns in DEFINITION_PATTERNS.items():
                    if any(re.search(p, line) for p in patterns):
                        sites[eq].add((rel, number))
    return sites


def test_each_equation_is_defined_once_in_models_equations():
    sites = definition_sites()
    for eq, found in sites.items():
        # the patterns find the one definition (so they are alive) and nothing else
        assert {path for path, _ in found} == {"models/equations.py"}, f"{eq} re-coded at {sorted(found)}"
    # one definition each: eq. (7) and eq. (5) one line, RK4 its four stages and the update
    assert [len(sites[eq]) for eq in ("eq. (7)", "eq. (5)", "RK4")] == [1, 1, 5], sites


@pytest.mark.parametrize("copy", ["rdot = (K * d + b0 + b - n3 * r ** 3 - n1 * r) / T",
                                  "f = lambda r_, u_: a * u_ + b - c * r_ ** 3 - d * r_",
                                  "damp = (3.0 * m.n3_s2_per_rad2 * rb ** 2 + m.n1) / m.T_s",
                                  "gx = U * ca.cos(z[2]) - V * ca.sin(z[2]) + vcx",
                                  "gx = su * c - sv * s + cx",
                                  "gx = surge * math.cos(psi) + cx",
                                  "k1 = f(x)"])
def test_definition_patterns_catch_the_old_copies(copy):
    # lines that were copies of the equations before they moved to models/equations.py
    assert any(re.search(p, copy) for patterns in DEFINITION_PATTERNS.values() for p in patterns)


def test_vector_field_eq11_hand_values():
    # y_e = 2, Delta = 4, theta = 0.4*2 + 1 = 1.8: atan(0.5**1.8)
    theta = theta_paper(2.0)
    assert theta == pytest.approx(1.8)
    expected = math.atan(0.5 ** 1.8)
    assert vector_field_angle(2.0, 4.0, theta) == pytest.approx(expected)
    gamma = math.radians(10)
    assert vector_field_course(gamma, 2.0, 4.0, theta) == pytest.approx(gamma - expected)
    assert vector_field_course(gamma, -2.0, 4.0, theta) == pytest.approx(gamma + expected)
    assert vector_field_angle(0.0, 4.0, 1.0) == 0.0
    # far away: saturates at pi/2 without overflow
    assert vector_field_angle(5000.0, 4.0, theta_paper(5000.0)) == pytest.approx(math.pi / 2)
    # so close that |y_e| / Delta underflows to 0 (a kvlcc2 run hit 'math domain error' there):
    # the limit 0, as the batched twin's log(0) = -inf gives; just above, a tiny positive angle
    for tiny in (5e-324, -5e-324, 1e-323):
        assert vector_field_angle(tiny, 12.0, 1.0) == 0.0
        assert vector_field_course(gamma, tiny, 12.0, 1.0) == gamma
    assert 0.0 < vector_field_angle(1e-300, 12.0, 1.0) < 1e-300


@pytest.mark.parametrize("ye", [-30.0, -3.0, -0.4, 0.01, 0.7, 2.0, 9.0, 40.0])
@pytest.mark.parametrize("delta_m", [2.0, 8.0])
def test_closed_form_eq13_equals_eq12(ye, delta_m):
    U, theta = 0.5, theta_paper(ye)
    eq12 = -math.copysign(1.0, ye) * U * math.sin(math.atan((abs(ye) / delta_m) ** theta))
    eq13_direct = -math.copysign(1.0, ye) * U * abs(ye) ** theta / math.sqrt(delta_m ** (2 * theta) + abs(ye) ** (2 * theta))
    assert cross_track_rate(ye, U, delta_m, theta) == pytest.approx(eq12, rel=1e-12, abs=1e-15)
    assert cross_track_rate(ye, U, delta_m, theta) == pytest.approx(eq13_direct, rel=1e-12, abs=1e-15)


def test_closed_form_eq13_hand_values():
    # |y_e| = Delta: (|y_e|/Delta)^theta = 1 whatever theta, so y_e_dot = -sgn(y_e) U / sqrt 2
    assert cross_track_rate(4.0, 0.5, 4.0, theta_paper(4.0)) == pytest.approx(-0.5 / math.sqrt(2.0), rel=1e-12)
    assert cross_track_rate(-4.0, 0.5, 4.0, theta_paper(4.0)) == pytest.approx(0.5 / math.sqrt(2.0), rel=1e-12)
    # y_e = 2, Delta = 4, theta = 1.8: 0.5^1.8 = 0.287175, 0.5^3.6 = 0.082469,
    # y_e_dot = -0.5 * 0.287175 / sqrt(1.082469) = -0.143587 / 1.040418 = -0.138009
    assert cross_track_rate(2.0, 0.5, 4.0, 1.8) == pytest.approx(-0.138009, rel=1e-5)
    assert cross_track_rate(0.0, 0.5, 4.0, 1.0) == 0.0


def test_phi_lower_bound_of_the_coded_field_matches_paper():
    # with Delta = 1 m the field's (|y|/Delta)^theta(y) = |y| Phi(y), Phi(y) = |y|^(0.4 |y|); the
    # paper's bound: Phi >= exp(-2/(5e)) = exp(-0.147152) = 0.863163, the minimum at |y| = 1/e
    y = np.linspace(1e-3, 3.0, 30001)
    phi = np.array([math.tan(vector_field_angle(v, 1.0, theta_paper(v))) / v for v in y])
    assert phi.min() >= 0.863162 and phi.min() == pytest.approx(0.863163, abs=2e-6)
    assert y[np.argmin(phi)] == pytest.approx(0.367879, abs=2e-4)
    # Phi(2) = 2^0.8 = 1.741101
    assert math.tan(vector_field_angle(2.0, 1.0, theta_paper(2.0))) / 2.0 == pytest.approx(1.741101, rel=1e-6)
