"""Per-plant design (controllers/design.py) and the metrics it is judged by."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from shipgnc.controllers import design as design_mod
from shipgnc.controllers.design import controller_parameters, design, make_designed_controller, plant_design
from shipgnc.core.metrics import heading_lag_s, rudder_saturation_fraction
from shipgnc.core.scenario import load_scenario
from shipgnc.core.simulator import simulate


@pytest.fixture(scope="module")
def paper():
    return plant_design("paper-tanker", 0.5)


def test_on_the_papers_ship_the_rules_give_the_papers_gains(paper):
    p = controller_parameters(paper, "vf-smc")
    assert p["lam"] == pytest.approx(0.1, rel=0.05)
    assert p["K_d"] == 0.4
    assert p["eta"] == pytest.approx(math.radians(1.0), rel=0.05)     # 1 deg/s
    assert p["boundary_layer"] == pytest.approx(0.5 * p["eta"])
    assert p["model"]["K_per_s"] == pytest.approx(0.1129, rel=0.05)
    assert p["model"]["T_s"] == pytest.approx(7.7515, rel=0.05)


def test_lookahead_is_the_turning_radius(paper):
    assert controller_parameters(paper, "vf-smc")["delta_m"] == paper.turning_radius_m
    los = controller_parameters(paper, "los-smc")
    assert los["lookahead_m"] == paper.turning_radius_m
    assert los["lookahead_min_m"] < los["lookahead_m"] < los["lookahead_max_m"]
    # the radius is the steady turn's U / r
    assert paper.turning_radius_m == pytest.approx(0.39 / paper.full_rudder_rate_rad_s, rel=0.05)


def test_mpc_internal_model_is_the_identified_model(paper):
    assert controller_parameters(paper, "nmpc")["model"]["T_s"] == paper.model.T_s
    assert controller_parameters(paper, "ltv-mpc")["model"]["K_per_s"] == paper.model.K_per_s
    assert controller_parameters(paper, "no-such-controller") == {}


def test_gains_follow_the_plant():
    slow = plant_design("tanker-model", 0.5)
    p = controller_parameters(slow, "vf-smc")
    assert slow.model.T_s > 3 * 7.75
    assert p["lam"] < 0.05                          # lambda T kept: a slower ship, a slower loop
    assert p["eta"] / slow.model.K_per_s == pytest.approx(math.radians(1.0) / 0.1129, rel=1e-9)
    assert p["eta"] > abs(slow.model.b0_rad_s)      # reaching condition of eq. (9)


def test_scenario_table_and_overrides_win_over_the_design():
    sc = load_scenario("paper-a")
    sc = sc.replace(controller_params={"vf-smc": {"lam": 0.2}})
    c = make_designed_controller("vf-smc", sc, K_d=0.7)
    assert c.design["origin"]["lam"] == "scenario" and c.design["origin"]["K_d"] == "override"
    assert c.design["origin"]["eta"] == "design"
    heading = c.autopilot.heading
    assert (heading.lam, heading.K_d) == (0.2, 0.7)


def test_design_is_cached_in_process_and_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIPGNC_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(design_mod, "_MEMORY", {})
    first = plant_design("nomoto", 0.5)
    assert plant_design("nomoto", 0.5) is first
    assert list((tmp_path / "design").glob("*.json"))
    monkeypatch.setattr(design_mod, "_MEMORY", {})
    again = plant_design("nomoto", 0.5)
    assert again == first
    # the paper's own Nomoto plant identifies as itself
    assert again.model.T_s == pytest.approx(7.7515, rel=0.02)


def test_the_surface_slides_on_paper_a():
    sc = load_scenario("paper-a")
    c = make_designed_controller("vf-smc", sc)
    res = simulate(sc, c)
    s, phi = np.abs(res.info["s"]), c.design["parameters"]["boundary_layer"]
    assert s.max() > phi                 # reaching phases outside the layer exist
    assert np.all(s[-200:] < phi)        # and the surface is back in the layer at the end


def test_design_record_is_json_ready():
    import json
    rec = design("kvlcc2", "los-smc")
    assert json.loads(json.dumps(rec, allow_nan=False))["plant"] == "kvlcc2"
    assert rec["speed_mps"] == pytest.approx(1.179)


def _fake(psi, psi_d, delta_c, h=0.1, rudder_max=math.radians(35.0)):
    n = len(psi)
    return SimpleNamespace(time=np.arange(n) * h, n=n, info={"psi_d": np.asarray(psi_d)},
                           series=lambda k: {"psi": np.asarray(psi)}[k],
                           commands=np.column_stack([delta_c, np.zeros(n)]),
                           metadata={"plant": {"actuators": {"rudder_max_rad": rudder_max}}})


def test_heading_rms_error_wraps_across_pi_by_hand():
    """Errors of -0.2 rad (heading pi - 0.1 against pi + 0.1 written as -pi + 0.1: wrapped, not
    2 pi - 0.2) and +0.1 rad wound up by 4 pi, alternately after a fixed start: RMS sqrt((0.04 +
    0.01) / 2); a NaN sample is skipped."""
    from shipgnc.core.metrics import heading_rms_error_rad
    n = 10
    psi = np.array([np.pi - 0.1, 4 * np.pi + 0.1] * (n // 2))
    psi_d = np.array([-np.pi + 0.1, 0.0] * (n // 2))
    run = _fake(psi, psi_d, np.zeros(n))
    assert heading_rms_error_rad(run, after_s=0.0) == pytest.approx(math.sqrt(0.025), rel=1e-12)
    psi[3] = np.nan
    assert heading_rms_error_rad(_fake(psi, psi_d, np.zeros(n)), after_s=0.0) == pytest.approx(
        math.sqrt((5 * 0.04 + 4 * 0.01) / 9), rel=1e-12)


def test_heading_lag_recovers_a_known_delay():
    t = np.arange(0, 200, 0.1)
    psi_d = 0.5 * np.sin(2 * np.pi * t / 60.0)
    psi = 0.5 * np.sin(2 * np.pi * (t - 4.0) / 60.0)
    assert heading_lag_s(_fake(psi, psi_d, np.zeros_like(t))) == pytest.approx(4.0, abs=0.11)
    assert heading_lag_s(_fake(psi_d, psi_d, np.zeros_like(t))) == 0.0


def test_saturation_fraction_counts_periods_at_the_limit():
    lim = math.radians(35.0)
    dc = np.array([0.0, lim, -lim, 0.3, lim, 0.0])  # the last row repeats and is not counted
    res = _fake(np.zeros(6), np.zeros(6), dc)
    assert rudder_saturation_fraction(res) == pytest.approx(3 / 5)
    assert rudder_saturation_fraction(res, rudder_max_rad=0.2) == pytest.approx(4 / 5)
    with pytest.raises(ValueError, match="rudder_max_rad"):
        rudder_saturation_fraction(res, rudder_max_rad=-1.0)


def test_cli_design_plants_and_port_turn(capsys):
    import json

    from shipgnc.core.registry import plant_names
    from shipgnc.research.cli import main
    assert main(["design", "--plant", "paper-tanker", "--controller", "vf-smc", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["parameters"]["delta_m"] == pytest.approx(rec["measured"]["turning_radius_m"])
    assert main(["design", "--plant", "no-such-plant", "--controller", "vf-smc"]) == 2
    assert "--plant" in capsys.readouterr().err
    assert main(["plants", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert set(rows) == set(plant_names())
    assert rows["esso-osaka-mss"]["length_m"] == 325.0 and rows["kvlcc2"]["scale"] == pytest.approx(45.714)
    assert main(["manoeuvre", "turning", "--plant", "paper-tanker", "--port", "--json"]) == 0
    turn = json.loads(capsys.readouterr().out)
    assert turn["rudder_deg"] == -35.0 and turn["steady_turning_rate_deg_s"] < 0
    assert main(["run", "paper-b", "--json"]) == 0
    row = json.loads(capsys.readouterr().out.splitlines()[0])
    assert 0.0 <= row["rudder_saturation_fraction"] < 0.1 and row["heading_lag_s"] >= 0.0


def test_a_plant_the_manoeuvres_cannot_test_gets_the_factory_defaults():
    from functools import partial

    from shipgnc.core.registry import register_plant, unregister
    from shipgnc.models.nomoto import NomotoParams, NomotoPlant
    # a rudder too weak to reach 20 deg of heading: the 20/20 zigzag never reverses
    register_plant("weak-rudder", partial(NomotoPlant, params=NomotoParams(T_s=7.75, K_per_s=1e-5)))
    try:
        sc = load_scenario("paper-a").replace(plant="weak-rudder")
        c = make_designed_controller("vf-smc", sc)
        assert c.design["parameters"] == {} and "design failed" in c.design["rule"]
        assert c.autopilot.heading.eta == 1.0      # the factory value
    finally:
        unregister("plant", "weak-rudder")


@pytest.mark.parametrize("speed_mps", [0.82, 1.234, 2.058])
def test_a_full_scale_ship_designs_within_the_controllers_ranges(speed_mps):
    """The design of a full-scale hull is neither refused as bad input nor left to the factory
    defaults. A valid scenario on the 325 m esso-osaka-mss at 1.234 and 2.058 m/s exited 2
    naming a field nobody wrote (its identified T = 1.4e4 s and n3 = 1.6e7 s^2 at 1.234 m/s, its
    maximum look-ahead 2 R = 1 133 m at 2.058 m/s, beyond the former bounds 1e4 s, 1e6 s^2 and
    1 000 m); at 0.82 m/s its 20/20 zigzag did not finish within the fixed 2 000 s (now scaled
    with L/U, controllers/manoeuvres.py). Found by fuzzing scenario files and the CLI."""
    from dataclasses import replace

    from shipgnc.controllers.los import LOS_RANGES
    from shipgnc.controllers.vf_smc import VF_RANGES
    from shipgnc.models.nomoto import NomotoParams
    base = load_scenario("offset-start").replace(plant="esso-osaka-mss")
    sc = replace(base, path=replace(base.path, speed_mps=speed_mps))
    for name in ("vf-smc", "los-smc", "ilos-smc", "los-smc-vo", "ltv-mpc", "nmpc"):
        c = make_designed_controller(name, sc)
        params = c.design["parameters"]
        assert params, c.design["rule"]     # designed, not the factory defaults
        for key, value in params["model"].items():
            lo, hi = NomotoParams.PARAM_RANGES[key][:2]
            assert lo <= value <= hi, (name, key, value)
        for key in ("delta_m", "lookahead_m", "lookahead_min_m", "lookahead_max_m", "switch_radius_m"):
            if key in params:
                lo, hi = {**VF_RANGES, **LOS_RANGES}[key][:2]
                assert lo < params[key] <= hi, (name, key, params[key])
    res = simulate(replace(sc, duration_s=60.0), make_designed_controller("los-smc", sc))
    assert res.success, res.message


def test_design_record_cached_by_plant_is_a_fresh_copy():
    """design() on one plant object is memoised (campaigns build thousands of controllers on it);
    each call returns its own copy, so a caller that edits its record cannot change the next."""
    from shipgnc.core.registry import make_plant
    plant = make_plant("nomoto")
    first = design(plant, "vf-smc", 0.5)
    first["parameters"]["lam"] = -1.0
    first["parameters"]["model"]["K_per_s"] = 99.0
    second = design(plant, "vf-smc", 0.5)
    assert second["parameters"]["lam"] > 0 and second["parameters"]["model"]["K_per_s"] != 99.0
    other = design(make_plant("nomoto"), "vf-smc", 0.5)   # another object: same content, same record
    assert other == second


@pytest.mark.parametrize("seed", range(6))
def test_heading_lag_equals_trying_every_shift(seed):
    """The pruned search (FFT bound, exact means in blocks) against the plain definition: every
    shift tried, on wrapped random-walk headings crossing +-pi, with noise and a random delay."""
    rng = np.random.default_rng(seed)
    n, h = int(rng.integers(300, 1500)), 0.1
    t = np.arange(n) * h
    psi_d = np.cumsum(rng.normal(0.0, 0.08, n))
    lag = int(rng.integers(0, 200))
    psi = np.concatenate([np.full(lag, psi_d[0]), psi_d[:n - lag]]) + rng.normal(0.0, 0.3 * rng.random(), n)
    wrap = lambda a: np.angle(np.exp(1j * a))   # noqa: E731
    psi, psi_d = wrap(psi), wrap(psi_d)
    max_shift = min(600, n // 2)
    costs = [np.mean(wrap(psi[m:] - psi_d[:n - m]) ** 2) for m in range(max_shift + 1)]
    expected = int(np.argmin(costs)) * h
    got = heading_lag_s(_fake(psi, psi_d, np.zeros_like(t)))
    assert got == pytest.approx(expected, abs=1e-12) or costs[int(round(got / h))] <= min(costs) * (1 + 1e-12)


@pytest.mark.parametrize("case", ["near-ties", "wound-up", "past-float32"])
def test_heading_lag_bound_from_float32_phases_stays_exact(case):
    """The bound takes its phases from float32 cosines and sines with a slack widened by their
    error: shifts whose exact means differ by far less than that error (a periodic heading, its
    periods' costs 1e-9..1e-6 apart), headings wound up to hundreds of radians (the slack grows
    with the angle) and past LAG_FLOAT32_MAX_RAD (float64 phases) still give the every-shift lag."""
    from shipgnc.core.metrics import LAG_FLOAT32_MAX_RAD
    rng = np.random.default_rng({"near-ties": 1, "wound-up": 2, "past-float32": 3}[case])
    n, h = 1201, 0.1
    k = np.arange(n)
    if case == "near-ties":
        psi_d = 0.5 * np.sin(2 * np.pi * k / 40.0)
        noise = 1e-4
    elif case == "wound-up":
        psi_d = 0.4 * k + 0.3 * np.sin(2 * np.pi * k / 55.0)
        noise = 1e-3
    else:
        psi_d = 2.5 * LAG_FLOAT32_MAX_RAD / n * k + 0.3 * np.sin(2 * np.pi * k / 55.0)
        noise = 1e-3
    for trial in range(4):
        lag = int(rng.integers(0, 120))
        psi = np.concatenate([np.full(lag, psi_d[0]), psi_d[:n - lag]]) + rng.normal(0.0, noise, n)
        costs, expected = _every_shift_lag(psi, psi_d, h)
        got = heading_lag_s(_fake(psi, psi_d, np.zeros_like(psi)))
        m = int(round(got / h))
        assert got == pytest.approx(expected, abs=1e-12) or costs[m] <= min(costs) * (1 + 1e-12) + 1e-15
        if case == "near-ties":   # the periods' costs are close: the test is one of exactness
            second = sorted(costs)[1]
            assert second - min(costs) < 1e-5


def test_heading_lag_of_a_shorter_run_after_a_longer_one_of_the_same_transform_size():
    """Runs of 1 250 and 1 201 samples share a transform length (1 920): the shorter run's zero
    padding must not keep the longer run's samples. Until 2026-12-25 it did: after a 1 250-sample
    run heading opposite to its reference, a 1 201-sample run that tracks a periodic reference
    exactly (lag 0, cost 0; one period later, 6 s, cost 5e-5 as the amplitude grows) got 6 s,
    its small shifts' bound raised by the stale samples by about (8/3 + 1/6) 49 / 1 201."""
    rng = np.random.default_rng(25)
    k_long = np.arange(1250)
    for _ in range(2):
        psi_d = np.cumsum(rng.normal(0.0, 0.1, k_long.size))
        heading_lag_s(_fake(psi_d + np.pi, psi_d, np.zeros(k_long.size)))
        k = np.arange(1201)
        psi_d = (0.5 + 0.2 * k / k.size) * np.sin(2 * np.pi * k / 60.0)
        costs, expected = _every_shift_lag(psi_d, psi_d, 0.1)
        assert expected == 0.0 and costs[60] > 1e-5
        assert heading_lag_s(_fake(psi_d.copy(), psi_d, np.zeros(k.size))) == 0.0


def _every_shift_lag(psi, psi_d, h, max_lag_s=60.0):
    """The plain definition: every shift tried, non-finite samples skipped, ties to the smaller."""
    n = len(psi)
    wrap = lambda a: np.angle(np.exp(1j * a))   # noqa: E731
    costs = []
    for m in range(min(int(round(max_lag_s / h)), n // 2) + 1):
        e = wrap(psi[m:] - psi_d[:n - m])
        e = e[np.isfinite(e)]
        costs.append(np.mean(e * e) if e.size else np.inf)
    return costs, (int(np.argmin(costs)) * h if np.isfinite(min(costs)) else math.nan)


def test_heading_lags_of_a_batch_equal_each_run_searched_alone():
    """heading_lags_s over a campaign-like mix (chunks of equal length searched together): runs of
    three lengths, more runs than a chunk, a heading that never moves (every shift ties), one run
    with a NaN sample, one with 12 samples (below the FFT's range) and one without psi_d; each
    lag equals heading_lag_s of the run alone and the every-shift definition."""
    from shipgnc.core.metrics import LAG_CHUNK_RUNS, heading_lags_s
    rng = np.random.default_rng(11)
    runs = []
    for k in range(2 * LAG_CHUNK_RUNS + 5):
        n = (900, 1201, 640)[k % 3]
        psi_d = np.cumsum(rng.normal(0.0, 0.05, n)) + rng.uniform(-np.pi, np.pi)
        lag = int(rng.integers(0, 150))
        psi = np.concatenate([np.full(lag, psi_d[0]), psi_d[:n - lag]]) + rng.normal(0.0, 0.05, n)
        runs.append((psi, psi_d))
    runs.append((np.full(800, 0.3), np.full(800, 0.3)))        # every shift has the same cost
    runs.append((np.full(800, np.pi - 1e-3), np.full(800, -np.pi + 1e-3)))   # across +-pi, constant
    bad = runs[1][0].copy()
    bad[50] = np.nan
    runs.append((bad, runs[1][1]))
    runs.append((rng.normal(size=12), rng.normal(size=12)))
    results = [_fake(psi, psi_d, np.zeros(len(psi))) for psi, psi_d in runs]
    results.append(SimpleNamespace(time=np.arange(5) * 0.1, n=5, info={}, series=None))
    got = heading_lags_s(results)
    assert math.isnan(got[-1]) and math.isnan(heading_lag_s(results[-1]))
    for (psi, psi_d), result, lag in zip(runs, results, got):
        assert lag == heading_lag_s(result)
        costs, expected = _every_shift_lag(psi, psi_d, 0.1)
        m = int(round(lag / 0.1))
        assert lag == pytest.approx(expected, abs=1e-12) or costs[m] <= min(costs) * (1 + 1e-12) + 1e-15
    assert got[-5] == 0.0   # exact ties (every cost 0) go to the smallest shift
