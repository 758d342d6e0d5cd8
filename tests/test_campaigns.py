"""Campaigns: deterministic seeds and draws, identical frames on every backend, specs, CLI."""
import json
import pickle

import numpy as np
import pandas as pd
import pytest

from shipgnc.research.campaigns import (Case, build_plant, distribution, load_spec, make_case, monte_carlo_cases,
                                run_campaign, scenario_mapping, spawn_seeds, summarize_campaign, sweep_cases)
from shipgnc.research.cli import main


def short_scenario(duration_s=25.0):
    data = scenario_mapping("offset-start")
    data["ship"]["model"] = "nomoto"
    data["duration_s"] = duration_s
    return data


@pytest.fixture(scope="module")
def cases():
    grid = {"plant.params.K_per_s": [0.08, 0.1129], "controller.delta_m": [5.0, 8.0]}
    return sweep_cases(short_scenario(), "vf-smc", grid, root_seed=3)


@pytest.fixture(scope="module")
def sequential(cases):
    return run_campaign(cases, "sequential", progress=False)


def test_seeds_are_deterministic_and_distinct():
    a, b = spawn_seeds(5, 11), spawn_seeds(5, 11)
    assert a == b and len(set(a)) == 5
    assert spawn_seeds(5, 12) != a
    # a prefix does not depend on how many are spawned
    assert spawn_seeds(3, 11) == a[:3]


def test_cases_pickle_and_carry_labels(cases):
    assert len(cases) == 4
    assert pickle.loads(pickle.dumps(cases)) == cases
    assert cases[1].labels == {"plant.params.K_per_s": 0.08, "controller.delta_m": 8.0}
    assert cases[1].plant_params == {"params": {"K_per_s": 0.08}} and cases[1].params == {"delta_m": 8.0}


def test_frame_rows_follow_the_cases(cases, sequential):
    assert list(sequential.index) == [0, 1, 2, 3]
    assert list(sequential["seed"]) == [c.seed for c in cases]
    assert "wall_time_s" not in sequential.columns
    # the swept plant gain changes the run: the frame is not four copies of one result
    assert sequential["rms_cross_track_m"].nunique() == 4
    assert sequential["plant"].eq("nomoto").all() and sequential["success"].all()


def test_process_pool_gives_the_identical_frame(cases, sequential):
    pooled = run_campaign(cases, "processes", workers=2, progress=False)
    pd.testing.assert_frame_equal(sequential, pooled)


def test_dask_local_cluster_gives_the_identical_frame(cases, sequential):
    pytest.importorskip("distributed")
    frame = run_campaign(cases, "dask", workers=2, dask_processes=False, progress=False)
    pd.testing.assert_frame_equal(sequential, frame)


def test_dask_scheduler_address_gives_the_identical_frame(cases, sequential):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        frame = run_campaign(cases[:2], "dask", dask_address=cluster.scheduler_address, progress=False)
    pd.testing.assert_frame_equal(sequential.iloc[:2], frame)


def test_monte_carlo_draws_are_reproducible():
    draws = {"scenario.initial.heading_deg": distribution({"uniform": [-10.0, 10.0]}),
             "scenario.initial.position_m.1": distribution({"normal": [-5.0, 0.5]})}
    a = monte_carlo_cases("offset-start", "vf-smc", 6, draws, root_seed=5)
    b = monte_carlo_cases("offset-start", "vf-smc", 6, draws, root_seed=5)
    c = monte_carlo_cases("offset-start", "vf-smc", 6, draws, root_seed=6)
    assert a == b and a != c
    headings = [k.scenario["initial"]["heading_deg"] for k in a]
    assert all(-10 <= h <= 10 for h in headings) and len(set(headings)) == 6
    assert [k.scenario["initial"]["position_m"][1] for k in a] == [k.labels["scenario.initial.position_m.1"] for k in a]


def test_build_plant_nested_parameters_and_errors():
    plant = build_plant("nomoto", {"params": {"K_per_s": 0.05, "T_s": 4.0}})
    assert plant.params.K_per_s == 0.05 and plant.params.T_s == 4.0
    assert plant.params.n3_s2_per_rad2 > 0  # other fields keep their defaults
    with pytest.raises(ValueError, match="plant_params.wings"):
        build_plant("nomoto", {"wings": 2})
    with pytest.raises(ValueError, match="plant_params.params"):
        build_plant("nomoto", {"params": {"nope": 1.0}})
    with pytest.raises(ValueError, match="parameter path"):
        make_case("offset-start", "vf-smc", {"ship.model": "nomoto"}, 0)
    with pytest.raises(ValueError, match="backend"):
        run_campaign([], "mpi")


def test_summarize_groups_by_label(sequential):
    table = summarize_campaign(sequential, ["controller.delta_m"])
    assert list(table["controller.delta_m"]) == [5.0, 8.0] and list(table["runs"]) == [2, 2]
    overall = summarize_campaign(sequential).iloc[0]
    # 25 s on the obstacle-free offset-start: no run fails numerically, none touches an obstacle,
    # none covers the 80 m path (12.5 m at 0.5 m/s), so none succeeds (success = arrival)
    assert overall["runs"] == 4 and overall["failed"] == 0
    assert overall["success_rate"] == 0.0 and overall["collision_rate"] == 0.0
    assert list(sequential["status"]) == ["timeout"] * 4


SPEC = """
name = "demo"
scenario = "offset-start"
controller = "vf-smc"
seed = 4
[params]
theta_gain_per_m = 0.4
[plant_params]
[sweep]
"controller.delta_m" = [5.0, 8.0]
[monte_carlo]
runs = 2
"scenario.initial.heading_deg" = {uniform = [-5.0, 5.0]}
"""


def test_load_spec_product_of_sweep_and_runs():
    cases = load_spec(SPEC)
    assert len(cases) == 4
    assert [c.params["delta_m"] for c in cases] == [5.0, 5.0, 8.0, 8.0]
    assert all(c.params["theta_gain_per_m"] == 0.4 for c in cases)
    assert load_spec(SPEC) == cases
    with pytest.raises(ValueError, match="unknown key"):
        load_spec("bogus = 1\n" + SPEC)
    with pytest.raises(ValueError, match="monte_carlo.runs"):
        load_spec(SPEC.replace("runs = 2", "runs = -1"))
    with pytest.raises(ValueError, match="controller"):
        load_spec(SPEC.replace('controller = "vf-smc"', 'controller = "nope"'))


def test_spec_overrides_fix_values_for_every_run_without_labels():
    """[overrides]: dotted paths with one value each, applied to every case (scenario, controller
    and plant), no label column; a path also swept or drawn, a bad path or a non-finite value is
    refused with its name."""
    spec = SPEC.replace("[sweep]", '[overrides]\n"scenario.duration_s" = 33.0\n"scenario.initial.position_m.1" = -4.0\n'
                        '"controller.theta_offset" = 1.5\n"plant.params.T_s" = 25.0\n[sweep]')
    base, cases = load_spec(SPEC), load_spec(spec)
    assert len(cases) == len(base) == 4
    for c, b in zip(cases, base):
        assert c.scenario["duration_s"] == 33.0 and c.scenario["initial"]["position_m"][1] == -4.0
        assert c.params["theta_offset"] == 1.5 and c.params["delta_m"] == b.params["delta_m"]
        assert c.plant_params == {"params": {"T_s": 25.0}}
        assert set(c.labels) == set(b.labels) == {"controller.delta_m", "scenario.initial.heading_deg"}
        assert c.seed == b.seed and c.labels == b.labels   # the draws do not move
    assert b.scenario["duration_s"] != 33.0
    # nothing else moves: the scenario is the base one with the two fields written in
    for c, b in zip(cases, base):
        scen = json.loads(json.dumps(b.scenario))
        scen["duration_s"], scen["initial"]["position_m"][1] = 33.0, -4.0
        assert c.scenario == scen
    with pytest.raises(ValueError, match=r"overrides.controller.delta_m: also in \[sweep\]"):
        load_spec(SPEC.replace("[sweep]", '[overrides]\n"controller.delta_m" = 3.0\n[sweep]'))
    with pytest.raises(ValueError, match=r"overrides.scenario.initial.heading_deg: also in \[monte_carlo\]"):
        load_spec(SPEC.replace("[sweep]", '[overrides]\n"scenario.initial.heading_deg" = 3.0\n[sweep]'))
    with pytest.raises(ValueError, match=r"overrides.scenario.initial.position_m.7: .*out of range"):
        load_spec(SPEC.replace("[sweep]", '[overrides]\n"scenario.initial.position_m.7" = 3.0\n[sweep]'))
    with pytest.raises(ValueError, match="overrides.scenario.duration_s: nan is not a finite number"):
        load_spec(SPEC.replace("[sweep]", '[overrides]\n"scenario.duration_s" = nan\n[sweep]'))
    with pytest.raises(ValueError, match="parameter paths start with"):
        load_spec(SPEC.replace("[sweep]", '[overrides]\n"duration_s" = 3.0\n[sweep]'))
    with pytest.raises(ValueError, match="overrides: expected a table"):
        load_spec('overrides = 3\n' + SPEC)


def test_campaign_cli_json_and_parquet(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace('scenario = "offset-start"', "") .replace(
        "[params]", '[scenario]\nname = "s"\nduration_s = 20.0\n[scenario.ship]\nmodel = "nomoto"\n'
        '[scenario.initial]\nposition_m = [0.0, -2.0]\nheading_deg = 0.0\nspeed_mps = 0.5\n'
        '[scenario.path]\nwaypoints_m = [[0.0, 0.0], [80.0, 0.0]]\nspeed_mps = 0.5\n[params]'))
    out = tmp_path / "camp"
    assert main(["campaign", str(spec), "--json", "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["runs"] == 4 and data["backend"] == "sequential" and data["ran"] == 4
    assert [row["controller.delta_m"] for row in data["summary"]] == [5.0, 8.0]
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) == 4 and np.all(np.abs(frame["scenario.initial.heading_deg"]) <= 5.0)
    assert frame["run_id"].nunique() == 4
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec"] == spec.read_text() and manifest["runs"] == 4 and "numpy" in manifest["versions"]


def test_campaign_cli_bad_spec_exits_2(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text('scenario = "offset-start"\n[sweep]\n"wing.span" = [1, 2]\n')
    assert main(["campaign", str(spec)]) == 2
    assert "wing.span" in capsys.readouterr().err
    assert main(["campaign", str(tmp_path / "missing.toml")]) == 2


def test_case_is_plain_data():
    case = Case(short_scenario(), "vf-smc")
    assert case.params == {} and case.seed == 0


def test_example_spec_runs_and_summarizes(tmp_path, capsys):
    """experiments/campaigns/example.toml as shipped (300 runs), in quick form: 2 draws a sweep point."""
    from pathlib import Path
    example = Path(__file__).resolve().parents[1] / "experiments" / "campaigns" / "example.toml"
    text = example.read_text()
    assert len(load_spec(text)) == 300
    quick = tmp_path / "example.toml"
    quick.write_text(text.replace("runs = 100", "runs = 2").replace('"scenario" = "offset-start"', ""))
    out = tmp_path / "runs"
    assert main(["campaign", str(quick), "--out", str(out), "--no-progress", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["runs"] == 6 and data["failed"] == 0
    assert [r["controller.delta_m"] for r in data["summary"]] == [5.16, 8.0, 12.0]
    assert main(["summarize", str(out), "--by", "controller.delta_m", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["runs"] == 6 and len(summary["summary"]) == 3
    for row in summary["summary"]:
        # a run of up to 240 s from 0-10 m and +-30 deg off an 80 m path at 0.5 m/s arrives, and
        # there is nothing to collide with
        assert row["success_rate"] == 1.0 and row["collision_rate"] == 0.0 and row["failed"] == 0
        assert 0.0 < row["success_lo"] < 1.0 == row["success_hi"]
        assert 0.0 == row["collision_lo"] < row["collision_hi"] < 1.0
    assert (out / "summary.png").is_file() and (out / "summary.csv").is_file()


def test_wilson_interval_against_published_values():
    """Wilson score intervals (95 %) against Newcombe (1998), Stat. Med. 17:857, Table I:
    81/263 -> 0.2553-0.3662, 15/148 -> 0.0624-0.1605, 0/20 -> 0-0.1611, 1/29 -> 0.0061-0.1718
    (0/n has the closed form upper bound z^2 / (n + z^2))."""
    from shipgnc.research.campaigns import wilson_interval
    for k, n, lo, hi in ((81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611),
                         (1, 29, 0.0061, 0.1718)):
        a, b = wilson_interval(k, n)
        assert abs(a - lo) < 6e-5 and abs(b - hi) < 6e-5, (k, n, a, b)
    assert wilson_interval(10, 10)[1] == 1.0
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def test_summarize_bad_input_exits_2(tmp_path, capsys):
    assert main(["summarize", str(tmp_path / "nowhere")]) == 2
    assert "nowhere" in capsys.readouterr().err
    assert main(["summarize", str(tmp_path)]) == 2          # a directory without results
    assert "results" in capsys.readouterr().err


def test_cases_own_their_mappings():
    """Each case holds its own copy of the scenario, controller and plant mappings (nested
    tables, lists, a tuple holding a list, a value of another type): changing one case, or the
    base, changes no other."""
    class Tag:
        def __init__(self, v):
            self.v = v
    base = {"name": "own", "duration_s": 10.0, "path": {"waypoints_m": [[0.0, 0.0], [50.0, 0.0]]},
            "extra": ([1, 2], "x"), "tag": Tag([3])}
    params = {"gains": {"lam": [0.1, 0.2]}}
    draws = {"scenario.duration_s": distribution({"uniform": [5.0, 20.0]})}
    a, b = monte_carlo_cases(base, "vf-smc", 2, draws, params=params)
    a.scenario["path"]["waypoints_m"][1][0] = -1.0
    a.scenario["extra"][0].append(9)
    a.scenario["tag"].v.append(4)
    a.params["gains"]["lam"][0] = 7.0
    assert b.scenario["path"]["waypoints_m"][1][0] == 50.0 == base["path"]["waypoints_m"][1][0]
    assert b.scenario["extra"][0] == [1, 2] == base["extra"][0]
    assert b.scenario["tag"].v == [3] == base["tag"].v
    assert b.params["gains"]["lam"][0] == 0.1 == params["gains"]["lam"][0]
    assert a.scenario["duration_s"] != b.scenario["duration_s"] and base["duration_s"] == 10.0
