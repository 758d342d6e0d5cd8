"""The batched simulator against simulate(): every state, info series and metric to 1e-9, on varied
scenarios with obstacles; and what it does not support falls back instead of differing."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shipgnc.controllers.batched import batched_controller, wrap
from shipgnc.core.batch_simulator import batch_unsupported, simulate_batch
from shipgnc.core.metrics import summarize
from shipgnc.core.registry import make_controller, make_plant
from shipgnc.core.scenario import parse_scenario
from shipgnc.core.simulator import simulate
from shipgnc.research.campaigns import make_case, run_case, run_task

TOL = 1e-9


def scenario(name, obstacles=(), heading_deg=0.0, y0=-4.0, duration_s=60.0, avoidance=None, plant="tanker-model",
             waypoints=((0.0, 0.0), (40.0, 0.0), (70.0, 25.0)), current=(0.0, 0.0), speed=0.5):
    data = {"name": name, "duration_s": duration_s,
            "ship": {"model": plant, "current_ned_mps": list(current)},
            "initial": {"position_m": [0.0, y0], "heading_deg": heading_deg, "speed_mps": speed},
            "path": {"waypoints_m": [list(w) for w in waypoints], "speed_mps": speed},
            "obstacles": [dict(o) for o in obstacles], "avoidance": dict(avoidance or {})}
    return parse_scenario(data)


def circle(x, y, r, sigma=(2.0, 2.0)):
    return {"shape": "circle", "center_m": [x, y], "radius_m": r, "sigma_m": list(sigma)}


def rect(x, y, length, width, deg, sigma=(3.0, 1.5)):
    return {"shape": "rectangle", "center_m": [x, y], "size_m": [length, width], "orientation_deg": deg,
            "sigma_m": list(sigma)}


def assert_same(a, b, label):
    assert (a.status, a.n, a.success) == (b.status, b.n, b.success), (label, a.message, b.message)
    np.testing.assert_allclose(b.states, a.states, rtol=TOL, atol=TOL, err_msg=label)
    np.testing.assert_allclose(b.commands, a.commands, rtol=TOL, atol=TOL, err_msg=label)
    assert set(a.info) == set(b.info), (label, set(a.info) ^ set(b.info))
    for key in a.info:
        np.testing.assert_allclose(b.info[key], a.info[key], rtol=TOL, atol=TOL, err_msg=f"{label} info {key}")
    np.testing.assert_allclose(b.clearance_m, a.clearance_m, rtol=TOL, atol=TOL, err_msg=label)
    # the batched observation (state columns as views, U and beta kept from its loop) is the
    # observation simulate() computes from its own states
    assert set(a.observed) == set(b.observed), (label, set(a.observed) ^ set(b.observed))
    for key in a.observed:
        np.testing.assert_allclose(b.observed[key], a.observed[key], rtol=TOL, atol=TOL, err_msg=f"{label} observed {key}")
    np.testing.assert_allclose(b.cross_track_m, a.cross_track_m, rtol=TOL, atol=TOL, err_msg=label)
    ma, mb = summarize(a), summarize(b)
    for key, va in ma.items():
        if key == "wall_time_s":
            continue
        vb = mb[key]
        if isinstance(va, float) and isinstance(vb, float):
            assert (math.isnan(va) and math.isnan(vb)) or abs(va - vb) <= TOL * max(1.0, abs(va)), (label, key, va, vb)
        else:
            assert va == vb, (label, key, va, vb)


def check_batch(scenarios, controller, params_list=None, plant=None):
    plant = plant or make_plant(scenarios[0].plant, current_ned_mps=scenarios[0].current_ned_mps)
    params_list = params_list or [{}] * len(scenarios)
    seeds = list(range(len(scenarios)))
    ctrls = [make_controller(controller, sc, **p) for sc, p in zip(scenarios, params_list)]
    stack = batched_controller(ctrls, scenarios, plant, seeds)
    assert stack is not None, controller
    results = simulate_batch(scenarios, stack, plant, seeds=seeds)
    for sc, p, seed, rb in zip(scenarios, params_list, seeds, results):
        ra = simulate(sc, make_controller(controller, sc, **p), plant, seed=seed)
        assert_same(ra, rb, f"{controller} {sc.name} {p}")
    return results


VARIED = [
    scenario("free", heading_deg=20.0),
    scenario("circle-ahead", [circle(18.0, -1.0, 2.0)], avoidance={"variant": "literal"}),
    scenario("rect-skew", [rect(20.0, 1.0, 6.0, 2.0, 35.0), circle(45.0, 6.0, 1.5)],
             avoidance={"variant": "literal"}, y0=2.0, duration_s=90.0),
    scenario("dead-ahead", [circle(15.0, 0.0, 1.5)], y0=0.0, avoidance={"variant": "literal"}),
    scenario("no-gate", [rect(16.0, -2.0, 4.0, 3.0, -60.0)], avoidance={"variant": "literal", "risk_gate": False}),
    scenario("radial-either", [circle(17.0, -3.0, 2.0)],
             avoidance={"variant": "literal", "bound": "radial", "gate_velocity": "either"}),
    scenario("reach", [circle(18.0, -2.0, 2.0), rect(30.0, 2.0, 5.0, 1.0, 80.0)], duration_s=70.0),
    scenario("arrives", waypoints=((0.0, 0.0), (20.0, 0.0)), duration_s=80.0),
]


@pytest.mark.parametrize("controller", ["vf-smc", "los-smc", "ilos-smc", "los-smc-vo"])
def test_batched_equals_simulate_on_varied_scenarios(controller):
    results = check_batch(VARIED, controller)
    assert {r.status for r in results} >= {"timeout", "arrived"}


def test_batched_equals_simulate_with_per_run_parameters_and_a_current():
    scs = [scenario(f"c{i}", [circle(16.0 + 3 * i, -1.0, 1.5)], plant="nomoto", current=(0.05, -0.1),
                    avoidance={"variant": "literal"}) for i in range(3)]
    params = [{"delta_m": 5.0}, {"delta_m": 8.0, "lam": 0.15}, {"drift_compensation": False, "eta": 0.5}]
    check_batch(scs, "vf-smc", params)
    check_batch(scs, "los-smc", [{"lookahead": "cross-track"}, {"lookahead_m": 3.0}, {"integral_gain": 0.2}])


@pytest.mark.parametrize("plant", ["tanker-model", "nomoto"])
def test_batch_that_ends_before_its_horizon_observes_every_row(plant):
    """Every ship arrives long before its duration, at different steps: the loop stops early, and
    each run's observation (kept from the loop, the last row observed after it) is simulate()'s."""
    scs = [scenario(f"short{i}", waypoints=((0.0, 0.0), (12.0 + 4.0 * i, 0.0)), duration_s=200.0, plant=plant,
                    y0=-1.0 - i) for i in range(3)]
    results = check_batch(scs, "vf-smc")
    assert [r.status for r in results] == ["arrived"] * 3
    assert len({r.n for r in results}) == 3 and max(r.n for r in results) < 2000


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(10.0, 35.0), st.floats(-6.0, 6.0), st.floats(0.5, 3.0),
                          st.floats(-90.0, 90.0), st.booleans()), min_size=1, max_size=4),
       st.floats(-30.0, 30.0), st.sampled_from(["literal", "reach"]))
def test_batched_equals_simulate_on_drawn_obstacle_fields(obstacles, heading, variant):
    obs = [circle(x, y, r) if is_circle else rect(x, y, 2.0 * r, r, deg) for x, y, r, deg, is_circle in obstacles]
    sc = scenario("drawn", obs, heading_deg=heading, duration_s=50.0, avoidance={"variant": variant})
    check_batch([sc, scenario("plain", heading_deg=-heading, duration_s=50.0)], "vf-smc")


def test_batched_equals_simulate_with_the_heading_reference_model():
    """The SMC's rate-limited reference model (on in the plant-designed controllers), mixed with
    runs without it in one batch, with obstacles and a turn."""
    scs = [VARIED[0], VARIED[2], VARIED[6], VARIED[7]]
    params = [{"reference_model": True}, {"reference_model": True, "reference_omega_rad_s": 0.5},
              {"reference_model": False}, {"reference_model": True, "reference_rate_fraction": 0.5}]
    check_batch(scs, "vf-smc", params)
    check_batch(scs, "los-smc", params)


def test_campaign_batches_the_plant_designed_controllers(monkeypatch):
    """A campaign's controllers are designed for their plant (make_designed_controller); every
    batchable case must go through the batched simulator, not fall back one run at a time
    (a silent fallback once made the batched path a no-op)."""
    import shipgnc.research.campaign_runner as runner

    def no_single(case):
        raise AssertionError(f"{case.controller} fell back to one simulate() a run")
    cases = [make_case(sc.to_dict(), ctl, {}, seed=i) for i, sc in enumerate(VARIED[:3])
             for ctl in ("vf-smc", "los-smc", "ilos-smc", "los-smc-vo")]
    single = [run_case(c) for c in cases]
    monkeypatch.setattr(runner, "run_case", no_single)
    batched = run_task(cases)
    assert len(batched) == len(single)
    for a, b in zip(single, batched):
        assert_same_row(a, b)


def assert_same_row(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for key, va in a.items():
        vb = b[key]
        if isinstance(va, float):
            assert (math.isnan(va) and math.isnan(vb)) or abs(va - vb) <= TOL * max(1.0, abs(va)), key
        elif key != "metric_notes":
            assert va == vb, key


def test_compiled_chunked_step_pads_the_batch_and_equals_simulate():
    """compile_step=True: the compiled map of BATCH_CHUNK ships over a batch that is not a whole
    number of chunks (19 ships: padded rows are stepped and never read)."""
    from shipgnc.core.compiled_step import BATCH_CHUNK, c_compiler, step_for
    if c_compiler() is None:
        pytest.skip("no C compiler")
    plant = make_plant("tanker-model")
    n = BATCH_CHUNK + 3
    scs = [scenario(f"p{i}", heading_deg=-25.0 + 2.5 * i, y0=-6.0 + 0.5 * i, duration_s=30.0 + i) for i in range(n)]
    fn, rows = step_for(plant, scs[0].simulation.control_period_s, scs[0].simulation.substeps).batch_function(
        n, 10 ** 7, True)
    assert rows == 2 * BATCH_CHUNK
    ctrls = [make_controller("vf-smc", sc) for sc in scs]
    stack = batched_controller(ctrls, scs, plant, list(range(n)))
    results = simulate_batch(scs, stack, plant, seeds=list(range(n)), compile_step=True)
    for i, (sc, rb) in enumerate(zip(scs, results)):
        ra = simulate(sc, make_controller("vf-smc", sc), plant, seed=i, compile_step=False)
        assert_same(ra, rb, sc.name)


def test_wrap_is_ieee_remainder():
    x = np.concatenate([np.linspace(-20, 20, 4001), [math.pi, -math.pi, 3 * math.pi, 0.0, -0.0]])
    expected = np.array([math.remainder(v, 2 * math.pi) for v in x])
    np.testing.assert_allclose(wrap(x), expected, rtol=0, atol=1e-14)


def test_unsupported_scenarios_are_detected():
    plain = scenario("plain")
    assert batch_unsupported(plain) is None
    moving = parse_scenario({**plain.to_dict(), "obstacles": [
        {"shape": "circle", "center_m": [20.0, 0.0], "radius_m": 1.0, "velocity_mps": [0.0, -0.3]}]})
    assert "moving" in batch_unsupported(moving) or "velocity" in batch_unsupported(moving)
    polygon = parse_scenario({**plain.to_dict(), "obstacles": [
        {"shape": "polygon", "vertices_m": [[15.0, -1.0], [18.0, -2.0], [17.0, 2.0]]}]})
    assert "polygon" in batch_unsupported(polygon)
    windy = parse_scenario({**plain.to_dict(), "environment": {"wind": {"speed_mps": 2.0, "from_deg": 90.0}}})
    assert "wind" in batch_unsupported(windy) or "environment" in batch_unsupported(windy)
    with pytest.raises(ValueError, match="not supported"):
        plant = make_plant("tanker-model")
        simulate_batch([moving], None, plant, seeds=[0])


def test_unsupported_controllers_have_no_batched_twin():
    sc = scenario("plain")
    plant = make_plant("tanker-model")
    assert batched_controller([make_controller("nmpc", sc)], [sc], plant, [0]) is None
    assert batched_controller([make_controller("vf-smc", sc), make_controller("los-smc", sc)], [sc, sc],
                              plant, [0, 1]) is None


def test_campaign_task_batches_and_falls_back_with_the_same_rows():
    """A task mixing batchable cases, an unsupported scenario and an LTV-MPC case: the rows equal
    one simulate() a run (to 1e-9), in order."""
    moving = VARIED[1].to_dict()
    moving["obstacles"][0]["velocity_mps"] = [0.0, -0.2]
    cases = [make_case(sc.to_dict(), "vf-smc", {}, seed=i) for i, sc in enumerate(VARIED[:4])]
    cases += [make_case(moving, "vf-smc", {}, seed=7), make_case(VARIED[0].to_dict(), "los-smc-vo", {}, seed=8)]
    batched = run_task(cases)
    single = [run_case(c) for c in cases]
    assert [r["run_id"] for r in batched] == [r["run_id"] for r in single]
    for a, b in zip(single, batched):
        assert_same_row(a, b)


def test_batches_shrink_with_the_memory_bound_and_rows_stay_the_same(monkeypatch):
    """The memory bound cuts a task into smaller batches, sized by the longest run of the group,
    and the rows equal those of one batch of five."""
    import shipgnc.research.campaign_runner as runner
    from shipgnc.core.batch_simulator import batch_bytes_per_ship
    scs = [scenario(f"m{i}", heading_deg=-10.0 + 5.0 * i, y0=-3.0 + i, duration_s=20.0) for i in range(4)]
    scs.append(scenario("long", heading_deg=12.0, duration_s=80.0))
    cases = [make_case(sc.to_dict(), "vf-smc", {}, seed=i) for i, sc in enumerate(scs)]
    whole = run_task(cases)
    plant = make_plant("tanker-model")
    per_ship = batch_bytes_per_ship(scs[0], plant, len(runner.METRIC_INFO))
    assert batch_bytes_per_ship(scs[-1], plant, len(runner.METRIC_INFO)) > 3 * per_ship   # 4x the steps
    sizes = []
    real = runner._run_batch

    def spy(chunk):
        sizes.append(len(chunk))
        return real(chunk)
    monkeypatch.setattr(runner, "BATCH_MEMORY_BYTES", 2 * per_ship)
    monkeypatch.setattr(runner, "_run_batch", spy)
    cut = run_task(cases)
    assert sizes == [1, 1, 1, 1, 1]   # the long run in the group bounds every batch of the group
    monkeypatch.setattr(runner, "BATCH_MEMORY_BYTES", 8 * per_ship)
    sizes.clear()
    cut2 = run_task(cases)
    assert sizes == [2, 2, 1]   # 8 short ships' bytes hold two ships of the 4x longer run
    for rows in (cut, cut2):
        for a, b in zip(whole, rows):
            assert_same_row(a, b)


class _Intermittent:
    """A batched controller (the protocol of simulate_batch) whose info key "sometimes" is reported
    only at some steps (every fifth, and steps 30-40 across the first block boundary)."""

    def reset(self, scenarios, plant, seeds):
        self.n = len(scenarios)

    def step(self, t, obs):
        k = int(round(t / 0.1))
        info = {"always": np.full(self.n, float(k))}
        if k % 5 == 0 or 30 <= k <= 40:
            info["sometimes"] = np.arange(self.n) + 1000.0 * k
        return -0.5 * obs["psi"] - 2.0 * obs["r"], np.full(self.n, 1.0), info

    def info_keys(self, i):
        return ["always", "sometimes"]

    def name(self, i):
        return "intermittent"

    def describe(self, i):
        return {"name": "intermittent"}


def test_batched_info_keys_reported_at_some_steps_leave_nan_elsewhere():
    """The loop gathers rows in blocks of STORE_BLOCK steps: a step that does not report a key
    must leave NaN in every block, as simulate() does, and every reported value lands on its row."""
    from shipgnc.core.batch_simulator import STORE_BLOCK
    scs = [scenario(f"i{i}", plant="nomoto", duration_s=12.0 + 3.0 * i, heading_deg=10.0 * i) for i in range(3)]
    plant = make_plant("nomoto")
    results = simulate_batch(scs, _Intermittent(), plant, seeds=[0, 1, 2])
    assert max(r.n for r in results) > 3 * STORE_BLOCK   # several blocks, the last one partial
    for i, r in enumerate(results):
        steps = np.arange(r.n - 1)   # the last row repeats the one before it (finish_run)
        np.testing.assert_array_equal(r.info["always"][:-1], steps.astype(float))
        reported = (steps % 5 == 0) | ((steps >= 30) & (steps <= 40))
        some = r.info["sometimes"][:-1]
        np.testing.assert_array_equal(some[reported], i + 1000.0 * steps[reported])
        assert np.isnan(some[~reported]).all()
        assert r.commands.shape == (r.n, 2) and np.isfinite(r.states).all()
