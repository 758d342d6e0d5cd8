"""The batched twin of the look-ahead switch (docs/AVOIDANCE.md, "Paths with turns") against
simulate(): multi-leg paths with obstacles near their waypoints, drawn with a seeded Generator,
every state, info series and metric to 1e-9 (tests/test_batched.py's check)."""
import math

import numpy as np
import pytest

from shipgnc.controllers.design import design
from test_batched import check_batch, circle, rect, scenario


def drawn_turns(seed, n, plant="tanker-model", L=2.58):
    """n scenarios: three legs with turns of 40-120 deg, a circle or a rectangle across the second
    or third leg 0.5-6 L after its waypoint, sometimes a second obstacle near the other waypoint."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        wps, chi = [(0.0, 0.0), (30.0 + rng.uniform(0, 10), 0.0)], 0.0
        for _ in range(2):
            chi += math.radians(rng.uniform(40, 120) * rng.choice([-1, 1]))
            ln = rng.uniform(35, 50)
            wps.append((wps[-1][0] + ln * math.cos(chi), wps[-1][1] + ln * math.sin(chi)))
        obstacles = []
        for j in rng.permutation([1, 2])[:int(rng.integers(1, 3))]:
            a, b = np.array(wps[j]), np.array(wps[j + 1])
            u = (b - a) / np.linalg.norm(b - a)
            c = a + u * rng.uniform(0.5 * L, 6 * L) + np.array([-u[1], u[0]]) * rng.uniform(-1.0, 1.0)
            if rng.random() < 0.5:
                obstacles.append(circle(float(c[0]), float(c[1]), rng.uniform(0.5, 2.0)))
            else:
                across = math.degrees(math.atan2(u[1], u[0])) + 90.0 + rng.uniform(-30, 30)
                obstacles.append(rect(float(c[0]), float(c[1]), rng.uniform(2.0, 8.0), rng.uniform(0.5, 2.0), across))
        out.append(scenario(f"turns-{seed}-{i}", obstacles, y0=0.0, duration_s=250.0, plant=plant,
                            waypoints=tuple(wps)))
    return out


def test_batched_look_ahead_switch_equals_simulate_on_drawn_multi_leg_paths():
    scs = drawn_turns(11, 6)
    designed = design("tanker-model", "vf-smc")["parameters"]
    params = [{}, {"path_lookahead": False}, designed, {**designed, "path_lookahead": False},
              {"switch_radius_m": 3.0}, {"delta_m": 5.0}]
    results = check_batch(scs, "vf-smc", params)
    # the rule acts in the drawn cases: some run leaves a segment earlier than its switch point
    early = 0
    for sc, p, res in zip(scs, params, results):
        if not p.get("path_lookahead", True):
            continue
        seg = res.info["segment"]
        for j in np.flatnonzero(np.diff(seg)) + 1:
            k = int(seg[j]) - 1
            x, y = res.states[j - 1, 0], res.states[j - 1, 1]
            _, s, _ = sc.path.cross_track(x, y, k)
            if s < sc.path.segment(k)[3] - p.get("switch_radius_m", 0.0) - 1.0:
                early += 1
    assert early >= 1


def test_batched_look_ahead_on_mixed_batches_with_single_leg_runs():
    """Runs with and without a turn, on nomoto, in one batch."""
    scs = drawn_turns(23, 3, plant="nomoto") + [
        scenario("straight", [circle(25.0, 0.5, 1.5)], y0=0.0, duration_s=90.0, plant="nomoto",
                 waypoints=((0.0, 0.0), (60.0, 0.0)))]
    check_batch(scs, "vf-smc")


def test_batched_look_ahead_switch_of_los_smc_vo_equals_simulate():
    """los-smc-vo shares the switch (controllers/path_lookahead.py): its batched twin calls the
    scalar method with the run's LOS integral state, and resets that state when the switch moves
    to the next leg. Constant and cross-track look-ahead, an integral gain (ILOS with the field),
    the designed parameters, and the switch off."""
    scs = drawn_turns(11, 6)
    designed = design("tanker-model", "los-smc-vo")["parameters"]
    params = [{}, {"path_lookahead": False}, designed, {"integral_gain": 0.1},
              {"lookahead": "cross-track", "switch_radius_m": 3.0}, {**designed, "integral_gain": 0.05}]
    results = check_batch(scs, "los-smc-vo", params)
    switched_early = 0
    for sc, p, res in zip(scs, params, results):
        seg = res.info["segment"]
        for j in np.flatnonzero(np.diff(seg)) + 1:
            k = int(seg[j]) - 1
            _, s, _ = sc.path.cross_track(res.states[j - 1, 0], res.states[j - 1, 1], k)
            early = s < sc.path.segment(k)[3] - p.get("switch_radius_m", 0.0) - 1.0
            switched_early += early
            if early:
                assert p.get("path_lookahead", True)
            if p.get("integral_gain", 0.0) > 0.0:
                # a new leg starts its integral state afresh, also after an early switch: the
                # recorded state is one Euler step from 0 (Borhaug et al. 2008, y_int(0) = 0)
                ye, dl = res.info["y_e"][j], res.info["lookahead_m"][j]
                dt = sc.simulation.control_period_s
                assert res.info["y_int"][j] == pytest.approx(dt * dl * ye / (ye * ye + dl * dl), abs=1e-12)
        if p.get("path_lookahead", True) is False:
            assert not any(
                sc.path.cross_track(res.states[j - 1, 0], res.states[j - 1, 1], int(seg[j]) - 1)[1]
                < sc.path.segment(int(seg[j]) - 1)[3] - p.get("switch_radius_m", 0.0) - 1.0
                for j in np.flatnonzero(np.diff(seg)) + 1)
    assert switched_early >= 1
