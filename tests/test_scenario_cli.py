"""Scenario files and the run CLI: valid files run; malformed ones exit 2 with no output."""
import dataclasses
import json
import math

import pytest

from shipgnc.research.cli import main
from shipgnc.core.scenario import ScenarioError, builtin_scenarios, load_scenario, parse_scenario

GOOD = """
name = "offset-start-test"
duration_s = 30.0
[ship]
model = "tanker-model"
[initial]
position_m = [0.0, -5.0]
heading_deg = 0.0
speed_mps = 0.5
[path]
waypoints_m = [[0.0, 0.0], [80.0, 0.0]]
speed_mps = 0.5
[[obstacles]]
shape = "circle"
center_m = [30.0, 0.5]
radius_m = 1.0
sigma_m = [1.0, 1.0]
"""

REQUIRED_KEYS = {"scenario", "controller", "success", "message", "sim_time_s", "wall_time_s", "steps",
                 "path_length_m", "max_abs_cross_track_m", "final_abs_cross_track_m", "rms_cross_track_m",
                 "min_clearance_m", "collided", "arrived", "max_abs_rudder_deg", "max_abs_rudder_rate_deg_s",
                 "rudder_total_variation_deg"}


def test_load_good_file_in_si(tmp_path):
    p = tmp_path / "good.toml"
    p.write_text(GOOD)
    sc = load_scenario(p)
    assert sc.initial_heading_rad == 0.0 and sc.initial_position_m == (0.0, -5.0)
    assert sc.obstacles[0].radius_m == 1.0 and sc.path.length_m == 80.0
    # a value object: loading twice gives equal scenarios, and none of its fields can be
    # rebound (nor those of its path, obstacles and simulation settings)
    assert load_scenario(p) == sc
    for obj, name in ((sc, "duration_s"), (sc, "obstacles"), (sc.path, "speed_mps"),
                      (sc.obstacles[0], "radius_m"), (sc.simulation, "control_period_s")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, getattr(obj, name))
    assert isinstance(sc.obstacles, tuple) and isinstance(sc.path.waypoints_m, tuple)
    assert hash(sc.path) == hash(load_scenario(p).path)


def test_run_json_prints_one_object_with_required_keys(tmp_path, capsys):
    p = tmp_path / "good.toml"
    p.write_text(GOOD)
    assert main(["run", str(p), "--json"]) == 0
    out = capsys.readouterr().out
    data = json.loads(out)  # exactly one object
    assert REQUIRED_KEYS <= set(data)
    assert data["steps"] == 300 and data["sim_time_s"] == pytest.approx(30.0)
    assert data["min_clearance_m"] is not None


def test_run_out_writes_csv_and_json(tmp_path, capsys):
    p = tmp_path / "good.toml"
    p.write_text(GOOD)
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--plot"]) == 0
    names = sorted(f.name for f in out.iterdir())
    assert names == sorted(["offset-start-test_vf-smc.csv", "offset-start-test_vf-smc.json",
                            "offset-start-test_vf-smc.pdf", "offset-start-test_vf-smc.png"])
    meta = json.loads((out / "offset-start-test_vf-smc.json").read_text())
    assert meta["metadata"]["seed"] == 0 and "casadi" in meta["metadata"]["versions"]
    header = (out / "offset-start-test_vf-smc.csv").read_text().splitlines()[0]
    for col in ("time_s", "x", "y", "psi", "u", "v", "r", "U", "beta", "delta", "n", "psi_d", "U_d", "y_e"):
        assert col in header.split(","), col


BAD = {
    "missing key": (GOOD.replace('duration_s = 30.0\n', ''), "duration_s"),
    "wrong type": (GOOD.replace('duration_s = 30.0', 'duration_s = "long"'), "duration_s"),
    "negative size": (GOOD.replace('radius_m = 1.0', 'radius_m = -1.0'), "radius_m"),
    "nan": (GOOD.replace('speed_mps = 0.5\n[path]', 'speed_mps = nan\n[path]'), "speed_mps"),
    "unknown plant": (GOOD.replace('"tanker-model"', '"submarine"'), "ship.model"),
    "unknown shape": (GOOD.replace('shape = "circle"', 'shape = "blob"'), "shape"),
    "start inside obstacle": (GOOD.replace('center_m = [30.0, 0.5]', 'center_m = [0.5, -5.0]'), "inside"),
    "sigma zero": (GOOD.replace('sigma_m = [1.0, 1.0]', 'sigma_m = [0.0, 1.0]'), "sigma_m"),
    "bad toml": (GOOD + "\n[[[", "invalid TOML"),
    "typo key": (GOOD.replace('heading_deg', 'heading_degs'), "heading_deg"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_file_exit_2_no_output(case, tmp_path, capsys):
    text, needle = BAD[case]
    p = tmp_path / "bad.toml"
    p.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--json"]) == 2
    captured = capsys.readouterr()
    assert needle in captured.err and captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1
    assert not out.exists()


def test_unknown_controller_and_scenario_exit_2(capsys):
    assert main(["run", "offset-start", "--controller", "nope"]) == 2
    assert "allowed" in capsys.readouterr().err
    assert main(["run", "no-such-scenario"]) == 2
    assert "built-ins" in capsys.readouterr().err


def test_builtin_scenarios_all_load_and_list(capsys):
    names = builtin_scenarios()
    assert "offset-start" in names
    for name in names:
        load_scenario(name)
    assert main(["scenarios"]) == 0
    listed = capsys.readouterr().out
    assert all(name in listed for name in names)
    assert main(["controllers", "--json"]) == 0
    assert "vf-smc" in json.loads(capsys.readouterr().out)


def test_degrees_only_at_the_edge():
    sc = parse_scenario({"name": "d", "duration_s": 1.0, "ship": {"model": "nomoto"},
                         "initial": {"position_m": [0, 0], "heading_deg": 90.0, "speed_mps": 0.4},
                         "path": {"waypoints_m": [[0, 0], [0, 10]], "speed_mps": 0.4},
                         "obstacles": [{"shape": "rectangle", "center_m": [5, 5], "size_m": [2, 1],
                                        "orientation_deg": 30.0}]})
    assert sc.initial_heading_rad == pytest.approx(math.pi / 2)
    assert sc.obstacles[0].orientation_rad == pytest.approx(math.radians(30))
    assert sc.to_dict()["initial"]["heading_deg"] == pytest.approx(90.0)
    with pytest.raises(ScenarioError, match="waypoints_m"):
        parse_scenario({**sc.to_dict(), "path": {"waypoints_m": [[0, 0]], "speed_mps": 0.4}})


def test_run_plant_override_checks_the_start_against_the_new_hull(tmp_path):
    """The 6 m gap ahead of a 2.58 m hull is valid; a 325 m hull (--plant esso-osaka-mss) starts
    inside the obstacle and is refused naming --plant, writing nothing (fuzz report F3)."""
    from tests.hostile import check_invariant
    p = tmp_path / "near.toml"
    p.write_text(GOOD.replace("center_m = [30.0, 0.5]", "center_m = [6.0, -5.0]"))
    out = tmp_path / "out"
    code, _, err = check_invariant(["run", str(p), "--plant", "esso-osaka-mss", "--json", "--out", str(out)],
                                   tmp_path, out, {})
    assert code == 2 and "initial.position_m" in err and "--plant esso-osaka-mss" in err, err
    assert not out.exists()


@pytest.mark.parametrize("argv", [["run", "offset-start"], ["compare", "offset-start", "--controllers", "vf-smc"],
                                  ["manoeuvre", "zigzag"]])
def test_an_empty_out_is_refused_not_read_as_no_out(tmp_path, argv, monkeypatch):
    from tests.hostile import check_invariant
    monkeypatch.chdir(tmp_path)
    code, out, err = check_invariant(argv + ["--out", "", "--json"], tmp_path, None, {})
    assert code == 2 and "--out" in err and out == "", err


@pytest.mark.parametrize("plant, refused", [("tanker-model", True), ("paper-tanker", True), ("nomoto", False),
                                            ("esso-osaka-mss", False), ("kvlcc2", False)])
def test_a_start_at_rest_is_refused_on_a_plant_singular_there_and_runs_elsewhere(plant, refused, tmp_path, capsys):
    """initial.speed_mps = 0: the Abkowitz plants (tanker-model, paper-tanker) are singular at
    rest (rudder inflow 0 with the shaft stopped; their first step was NaN) and refuse it, exit
    2, naming the field and the range, writing nothing; so does --plant onto one of them. The
    others run from rest with a finite trajectory."""
    import numpy as np
    from shipgnc.core.registry import make_plant
    from shipgnc.core.scenario import check_start_clear
    text = GOOD[:GOOD.index("[[obstacles]]")].replace('model = "tanker-model"', f'model = "{plant}"').replace(
        "speed_mps = 0.5\n[path]", "speed_mps = 0.0\n[path]")   # no obstacle: a 325 m hull fits
    p = tmp_path / "rest.toml"
    p.write_text(text)
    out = tmp_path / "out"
    code = main(["run", str(p), "--out", str(out), "--json"])
    err = capsys.readouterr().err
    assert make_plant(plant).starts_at_rest is not refused
    if refused:
        assert code == 2 and "initial.speed_mps: 0 m/s out of range" in err and f"for plant {plant}" in err, err
        assert "(0, " in err and not out.exists()
    else:
        assert code == 0, err
        stem = out / "offset-start-test_vf-smc"
        result = json.loads(stem.with_suffix(".json").read_text())["metrics"]
        assert result["success"], result["message"]
        states = np.genfromtxt(stem.with_suffix(".csv"), delimiter=",", names=True)
        assert np.all(np.isfinite(states["u"])) and np.all(np.isfinite(states["x"]))
        with pytest.raises(ScenarioError, match=r"initial\.speed_mps.*\(of --plant tanker-model\)"):
            check_start_clear(parse_scenario({**_toml(text), "ship": {"model": plant}}),
                              make_plant("tanker-model"), " of --plant tanker-model")


def _toml(text):
    import tomllib
    return tomllib.loads(text)
