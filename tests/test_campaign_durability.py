"""Durable campaigns: rows survive SIGKILL, --resume completes them exactly once, no worker outlives
its campaign; bad specs and options are refused before anything runs; failures are rows."""
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from shipgnc.core.registry import register_controller, unregister
from shipgnc.research.campaigns import (ResultStore, build_plant, expand_spec, make_case, read_results, run_campaign,
                                        run_to_directory, validate_cases)
from shipgnc.research.cli import main
from tests.hostile import check_invariant

SHIPGNC = [sys.executable, "-m", "shipgnc.research.cli"]

SPEC = """
name = "kill-test"
controller = "vf-smc"
seed = 11
[scenario]
name = "short"
duration_s = 30.0
[scenario.ship]
model = "nomoto"
[scenario.initial]
position_m = [0.0, -3.0]
heading_deg = 0.0
speed_mps = 0.5
[scenario.path]
waypoints_m = [[0.0, 0.0], [60.0, 0.0]]
speed_mps = 0.5
[sweep]
"controller.delta_m" = [5.0, 8.0]
[monte_carlo]
runs = 120
"scenario.initial.heading_deg" = {uniform = [-20.0, 20.0]}
"scenario.initial.position_m.1" = {uniform = [-6.0, 6.0]}
"""


def session_members(sid: int) -> list[int]:
    """Pids of live processes in session ``sid`` (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if fields[0] != "Z" and int(fields[3]) == sid:
            out.append(int(entry.name))
    return out


def wait_gone(sid: int, timeout_s: float = 15.0) -> list[int]:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        left = session_members(sid)
        if not left:
            return []
        time.sleep(0.2)
    return session_members(sid)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc (Linux)")
def test_sigkill_at_random_moments_then_resume_gives_every_run_once(tmp_path):
    # long enough to be killed twice: 400 s runs along 220 m (a batched task of 60 runs takes
    # a few tenths of a second, the --no-batch campaign a few seconds)
    text = SPEC.replace("duration_s = 30.0", "duration_s = 400.0").replace("[60.0, 0.0]", "[220.0, 0.0]")
    assert text.count("400.0") == 1 and text.count("220.0") == 1
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    out = tmp_path / "camp"
    rng = random.Random(2026)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    kills = attempt = 0
    # The kill is timed by progress, not by the clock: the campaign is killed a random 0-0.1 s
    # after its first part lands, so every kill falls mid-campaign on a fast or a loaded machine
    # (a clock-timed kill missed a campaign that had already finished; so did a 0-0.3 s delay
    # once batched tasks got faster). Odd attempts run one simulate() a run (--no-batch), even
    # ones the batched simulator: a resume may mix them.
    while kills < 2 and attempt < 10:
        cmd = SHIPGNC + ["campaign", str(spec), "--out", str(out), "--workers", "2", "--no-progress",
                         "--flush-rows", "7"] + (["--resume"] if attempt else []) + (
                             ["--no-batch"] if attempt % 2 else [])
        before = len(list((out / "results.parquet").glob("part-*.parquet")))
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                                start_new_session=True)
        deadline = time.monotonic() + 120.0
        while proc.poll() is None and time.monotonic() < deadline and \
                len(list((out / "results.parquet").glob("part-*.parquet"))) <= before:
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 0.1))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)   # the parent only: its workers must go by themselves
            kills += 1
        proc.wait(timeout=60)
        attempt += 1
        left = wait_gone(proc.pid)
        assert not left, f"processes left after SIGKILL of the campaign: {left}"
        for part in (out / "results.parquet").glob("part-*.parquet"):
            pd.read_parquet(part)   # every visible part is complete
    assert kills >= 2, f"the campaign finished before it could be killed twice ({attempt} attempts)"
    final = subprocess.run(SHIPGNC + ["campaign", str(spec), "--out", str(out), "--resume", "--workers", "2",
                                      "--no-progress", "--json"], capture_output=True, text=True, env=env,
                           timeout=600)
    assert final.returncode == 0, final.stderr
    frame = pd.concat([pd.read_parquet(p) for p in (out / "results.parquet").glob("part-*.parquet")])
    expected = validate_cases(expand_spec(text))
    assert len(frame) == len(expected) == 240
    assert sorted(frame["run_id"]) == sorted(expected)      # every run, exactly once
    assert not list((out / "results.parquet").glob(".*"))     # no partial file left
    assert frame["success"].all()


def _spec(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return str(p)


BASE = 'scenario = "offset-start"\ncontroller = "vf-smc"\n'


@pytest.mark.parametrize("text, field", [
    (BASE + "sweep = 5\n", "sweep"),
    (BASE + '[monte_carlo]\nruns = 2\n"scenario.initial.heading_deg" = {uniform = [nan, nan]}\n',
     "monte_carlo.scenario.initial.heading_deg"),
    (BASE + '[monte_carlo]\nruns = 2\n"scenario.initial.heading_deg" = {uniform = [5.0, -5.0]}\n', "uniform"),
    (BASE + '[monte_carlo]\nruns = 0\n"scenario.initial.heading_deg" = {uniform = [-5.0, 5.0]}\n',
     "monte_carlo.runs"),
    (BASE + '[monte_carlo]\nruns = 100000000\n"scenario.initial.heading_deg" = {uniform = [-5.0, 5.0]}\n',
     "monte_carlo.runs"),
    (BASE + '[sweep]\n"controller.delta_m" = [5.0, 8.0, -1.0]\n', "delta_m"),
    (BASE + '[sweep]\n"scenario.initial.speed_mps" = [0.5, 0.5, 99.0]\n', "speed_mps"),
    (BASE + '[sweep]\n"scenario.initial.position_m.7" = [1.0]\n', "position_m.7"),
    (BASE + '[sweep]\n"controller.delta_m" = [5.0, nan]\n', "sweep.controller.delta_m"),
])
def test_bad_specs_exit_2_naming_the_field_before_any_run(tmp_path, capsys, text, field):
    out = tmp_path / "never"
    assert main(["campaign", _spec(tmp_path, text), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert field in err and len(err.splitlines()) == 1, err
    assert not out.exists()   # nothing written


def test_bad_options_exit_2(tmp_path, capsys):
    spec = _spec(tmp_path, BASE)
    assert main(["campaign", spec, "--threads"]) == 2
    assert "--threads" in capsys.readouterr().err
    assert main(["campaign", spec, "--resume"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["campaign", spec, "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err


def test_unreachable_dask_scheduler_is_refused_quickly(tmp_path, capsys):
    pytest.importorskip("distributed")
    t0 = time.monotonic()
    assert main(["campaign", _spec(tmp_path, BASE), "--dask", "tcp://127.0.0.1:9", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--dask" in err and "127.0.0.1:9" in err and len(err.splitlines()) == 1, err
    assert time.monotonic() - t0 < 30.0


def test_a_directory_in_use_is_refused(tmp_path, capsys):
    spec = _spec(tmp_path, BASE)
    out = tmp_path / "busy"
    with ResultStore(out, Path(spec).read_text()):
        assert main(["campaign", spec, "--out", str(out), "--no-progress"]) == 2
        assert "in use" in capsys.readouterr().err
    assert main(["campaign", spec, "--out", str(out), "--no-progress", "--resume"]) == 0   # free again
    capsys.readouterr()
    assert main(["campaign", spec, "--out", str(out), "--no-progress"]) == 2     # holds a campaign: --resume
    assert "--resume" in capsys.readouterr().err
    other = _spec(tmp_path, BASE.replace("vf-smc", "los-smc"))
    assert main(["campaign", other, "--out", str(out), "--resume"]) == 2          # another spec
    assert "another spec" in capsys.readouterr().err


class _Bomb:
    name = "bomb"

    def reset(self, scenario, plant, seed=None):
        raise RuntimeError("boom in reset")

    def __call__(self, t, obs):
        return (0.0, 0.0), {}


def test_a_failing_run_is_a_row_and_the_campaign_goes_on(tmp_path):
    register_controller("bomb", lambda **kw: _Bomb(), replace=True)
    try:
        cases = [make_case("offset-start", "vf-smc", {"scenario.duration_s": 10.0}, 1),
                 make_case("offset-start", "bomb", {"scenario.duration_s": 10.0}, 2),
                 make_case("offset-start", "los-smc", {"scenario.duration_s": 10.0}, 3)]
        frame = run_campaign(cases, progress=False)
        assert list(frame["status"]) == ["timeout", "error", "timeout"]
        assert "boom in reset" in frame["message"][1] and not frame["success"][1]
        counts = run_to_directory(cases, tmp_path / "d", "spec text", progress=False)
        assert counts["ran"] == 3 and counts["failed"] == 1
        stored = read_results(tmp_path / "d")
        assert sorted(stored["status"]) == ["error", "timeout", "timeout"]
        assert json.loads((tmp_path / "d" / "manifest.json").read_text())["runs"] == 3
    finally:
        unregister("controller", "bomb")


def test_dask_local_processes_give_the_sequential_rows(tmp_path, capsys):
    """Worker processes load the registry's entry points themselves (a bug made every run an
    error there); the rows equal the sequential ones."""
    pytest.importorskip("distributed")
    spec = _spec(tmp_path, SPEC.replace("runs = 120", "runs = 3"))
    assert main(["campaign", spec, "--out", str(tmp_path / "seq"), "--no-progress"]) == 0
    assert main(["campaign", spec, "--out", str(tmp_path / "dask"), "--dask", "local", "--workers", "2",
                 "--no-progress"]) == 0
    capsys.readouterr()
    a = read_results(tmp_path / "seq").sort_values("run_id").reset_index(drop=True)
    b = read_results(tmp_path / "dask").sort_values("run_id").reset_index(drop=True)
    assert (a["status"] == "timeout").all() and len(a) == 6
    pd.testing.assert_frame_equal(a, b)


PLUGIN = '''
import os


class Crash:
    """Sails straight; kills its own process at reset when crash=True (a stand-in for a crash
    in compiled code)."""
    name = "crash-test"

    def __init__(self, crash=False):
        self.crash = bool(crash)

    def reset(self, scenario, plant, seed=None):
        if self.crash:
            os._exit(9)

    def __call__(self, t, obs):
        return (0.0, 10.0), {}

    def describe(self):
        return {"name": self.name, "crash": self.crash}


def make_crash(scenario=None, crash=False):
    """A controller that kills its worker process when crash=True (tests only)."""
    return Crash(crash)
'''

# the kill test's spec with another controller, a 5 s run and one crashing parameter value
CRASH_SPEC = (SPEC.replace('name = "kill-test"\ncontroller = "vf-smc"\nseed = 11',
                           'name = "crash"\ncontroller = "crash-test"\nseed = 1')
              .replace("duration_s = 30.0", "duration_s = 5.0")
              .split("[sweep]")[0]
              + '[sweep]\n"controller.crash" = [false, false, false, true, false, false, false]\n'
              + '"scenario.initial.heading_deg" = [0.0, 5.0]\n')


def test_a_case_that_kills_its_worker_is_a_failure_row_and_the_campaign_goes_on(tmp_path):
    """A worker that dies breaks the whole process pool: the lost cases are rerun alone, the one
    that kills its worker becomes a failure row, every other run keeps its result."""
    plug = tmp_path / "plug"
    (plug / "crashplug").mkdir(parents=True)
    (plug / "crashplug" / "__init__.py").write_text(PLUGIN)
    info = plug / "crashplug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: crashplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[shipgnc.controllers]\ncrash-test = crashplug:make_crash\n")
    spec = tmp_path / "crash.toml"
    spec.write_text(CRASH_SPEC)
    env = {**os.environ, "MPLBACKEND": "Agg",
           "PYTHONPATH": os.pathsep.join([str(plug)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    out = tmp_path / "camp"
    proc = subprocess.run(SHIPGNC + ["campaign", str(spec), "--out", str(out), "--workers", "2", "--no-progress",
                                     "--json"], capture_output=True, text=True, env=env, timeout=600,
                          start_new_session=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    frame = read_results(out)
    assert len(frame) == 14 and frame["run_id"].is_unique
    dead = frame[frame["status"] == "error"]
    assert len(dead) == 2 and dead["message"].str.contains("worker process died").all(), frame[["status", "message"]]
    assert (frame.loc[frame["status"] != "error", "status"] == "timeout").all()


# --- plant parameters of a spec (fuzz report F1) ------------------------------------------------
NOMOTO = BASE + '[overrides]\n"scenario.ship.model" = "nomoto"\n'


@pytest.mark.parametrize("text, field", [
    (NOMOTO + "[plant_params]\ncurrent_ned_mps = [1e9, 0.0]\n", "plant_params.current_ned_mps: not a plant parameter"),
    (BASE + '[sweep]\n"plant.current_ned_mps" = [[0.0, 0.0]]\n', "plant_params.current_ned_mps"),
    (BASE + '[plant_params]\noutline_length_m = "x"\n', "plant_params.outline_length_m: expected a number in (0, "),
    (BASE + "[plant_params]\noutline_length_m = -2.0\n", "plant_params.outline_length_m: -2.0 out of range"),
    (BASE + "[plant_params]\noutline_length_m = 1e308\n", "plant_params.outline_length_m"),
    (BASE + "[plant_params]\nhull = {length_m = 0.0}\n", "plant_params.hull.length_m"),
    (BASE + "[plant_params]\ncoefficients = {m = 0.0}\n", "plant_params.coefficients.m"),
    (BASE + '[plant_params]\nactuators = {rudder_max_rad = "big"}\n', "plant_params.actuators.rudder_max_rad"),
    (NOMOTO + '[plant_params]\nlength_m = "2.58"\n', "plant_params.length_m: expected a number in (0, "),
    (NOMOTO + "[plant_params]\nlength_m = [2.58]\n", "plant_params.length_m"),
    (NOMOTO + "[plant_params]\nparams = 5.0\n", "plant_params.params: expected a table of NomotoParams"),
    (NOMOTO + '[plant_params]\nparams = {K_per_s = "0.1"}\n', "plant_params.params.K_per_s: expected a number in [-100"),
    (NOMOTO + "[plant_params]\nparams = {T_s = 1e308}\n", "plant_params.params.T_s"),
    (BASE + '[overrides]\n"scenario.ship.model" = "kvlcc2"\n[plant_params]\nlength_m = -1.0\n',
     "plant_params.length_m: -1.0 out of range"),
    (BASE + '[overrides]\n"scenario.ship.model" = "esso-osaka-mss"\n[plant_params]\nc0_rps = "x"\n',
     "plant_params.c0_rps: expected a number"),
    # a bad third sweep case is refused before the first run, with the case and the field
    (BASE + '[sweep]\n"plant.hull.length_m" = [2.58, 3.0, 0.0]\n', "case 2"),
    (BASE + '[sweep]\n"plant.outline_length_m" = [2.58, 2.58, -100.0]\n', "plant_params.outline_length_m"),
    # a longer hull from plant_params that starts inside an obstacle
    ('scenario = "paper-a"\n[plant_params]\noutline_length_m = 500.0\n', "starts inside"),
    # nested coefficient tables of the MSS Esso Osaka and the KVLCC2 (fuzz: math domain error rows)
    (BASE + '[overrides]\n"scenario.ship.model" = "kvlcc2"\n[plant_params]\ncoefficients = {L = -3.0}\n',
     "plant_params.coefficients.L: -3.0 out of range in (0, 1000]"),
    (BASE + '[overrides]\n"scenario.ship.model" = "esso-osaka-mss"\n[plant_params]\nparticulars_full = {D = 0.0}\n',
     "plant_params.particulars_full.D: 0.0 out of range"),
    # each value in range, together no self-propulsion point: refused before the first run
    (BASE + '[overrides]\n"scenario.ship.model" = "kvlcc2"\n[sweep]\n"plant.coefficients.k2" = [-0.1385, 5.0]\n',
     "case 1 ({\"plant.coefficients.k2\":5.0}): initial.speed_mps: plant kvlcc2 (of these plant_params) has no steady start"),
    # a second case at rest on a plant singular there (tanker-model)
    (BASE + '[sweep]\n"scenario.initial.speed_mps" = [0.5, 0.0]\n', "initial.speed_mps: 0 m/s out of range"),
])
def test_bad_plant_params_exit_2_naming_the_field_before_any_run(tmp_path, text, field):
    out = tmp_path / "never"
    code, _, err = check_invariant(["campaign", _spec(tmp_path, text), "--out", str(out), "--no-progress"],
                                   tmp_path, out, {})
    assert code == 2 and field in err, err
    assert not out.exists()   # nothing written, no run made


def test_good_plant_params_keep_the_other_fields_of_the_default():
    plant = build_plant("tanker-model", {"hull": {"beam_m": 0.5}, "outline_length_m": 3})
    default = build_plant("tanker-model", {})
    assert plant.hull.beam_m == 0.5 and plant.hull.length_m == default.hull.length_m
    assert plant.outline_length_m == 3


@pytest.mark.parametrize("text, field", [
    # a path both swept and drawn: the draws would replace the swept values unchecked (F2)
    (BASE + '[sweep]\n"scenario.initial.heading_deg" = [0.0, 1000.0]\n[monte_carlo]\nruns = 4\n'
     '"scenario.initial.heading_deg" = {uniform = [-10, 10]}\n',
     "sweep.scenario.initial.heading_deg: also in [monte_carlo]"),
    # the file named on deep nesting, through the project's TOML parse (F9)
    (BASE + "x = " + "[" * 5000 + "]" * 5000 + "\n", "s.toml: nested deeper than"),
    # a name that is not a string (F10)
    ("name = 5\n" + BASE, "name: expected a string, got 5"),
])
def test_spec_shape_errors_exit_2_naming_the_field(tmp_path, text, field):
    out = tmp_path / "never"
    code, _, err = check_invariant(["campaign", _spec(tmp_path, text), "--out", str(out), "--no-progress"],
                                   tmp_path, out, {})
    assert code == 2 and field in err, err
    assert not out.exists()


def test_an_empty_out_is_refused_not_read_as_no_out(tmp_path):
    code, out, err = check_invariant(["campaign", _spec(tmp_path, BASE), "--out", "", "--no-progress"],
                                     tmp_path, None, {})
    assert code == 2 and "--out" in err and out == "", err


# --- --resume on a directory that cannot be continued (fuzz report F5, F6, F7) -------------------
def _stored_campaign(tmp_path, text=BASE):
    """A campaign directory as `shipgnc campaign` leaves it (manifest, one part with the spec's
    runs), without running anything; returns (spec path, directory, one row)."""
    spec = _spec(tmp_path, text)
    ids = validate_cases(expand_spec(text))
    d = tmp_path / "camp"
    row = {"run_id": ids[0], "status": "arrived", "controller": "vf-smc", "success": True, "arrived": True,
           "collided": False}
    with ResultStore(d, text, n_runs=len(ids)) as store:
        store.append([row])
    return spec, d, row


def _tamper(kind, d, row):
    parts = d / "results.parquet"
    first = next(parts.glob("part-*.parquet"))
    if kind in ("odd name", "no pid"):
        (parts / ("part-abc.parquet" if kind == "odd name" else "part-000002.parquet")).write_bytes(first.read_bytes())
        return "part-abc.parquet" if kind == "odd name" else "part-000002.parquet"
    if kind == "corrupt":
        (parts / "part-000002-1.parquet").write_bytes(b"PAR1 not really" * 10)
        return "part-000002-1.parquet: not a readable Parquet part"
    if kind == "truncated":
        (parts / "part-000002-1.parquet").write_bytes(first.read_bytes()[:40])
        return "part-000002-1.parquet: not a readable Parquet part"
    if kind == "wrong columns":
        pd.DataFrame({"a": [1, 2]}).to_parquet(parts / "part-000002-1.parquet")
        return "part-000002-1.parquet: not a campaign results part (no column run_id, status)"
    if kind == "part is a folder":
        (parts / "part-000002-1.parquet").mkdir()
        return "part-000002-1.parquet: not a file"
    if kind == "foreign part":
        pd.DataFrame([{**row, "run_id": f"other{i}"} for i in range(4)]).to_parquet(parts / "part-000002-1.parquet")
        return "part-000002-1.parquet: holds 4 run_id not of this spec"
    manifest = json.loads((d / "manifest.json").read_text())
    if kind == "runs negative":
        manifest["runs"] = -3
        (d / "manifest.json").write_text(json.dumps(manifest))
        return "manifest.json: runs: expected the number of runs"
    if kind == "no sha256":
        manifest.pop("spec_sha256")
        (d / "manifest.json").write_text(json.dumps(manifest))
        return "manifest.json: spec_sha256: missing"
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["odd name", "no pid", "corrupt", "truncated", "wrong columns", "part is a folder",
                                  "foreign part", "runs negative", "no sha256"])
def test_resume_refuses_parts_and_manifests_summarize_refuses_naming_the_file(tmp_path, kind):
    spec, d, row = _stored_campaign(tmp_path)
    (d / ".lock").unlink()   # as after the campaign's process ended: a new one would be a leftover
    needle = _tamper(kind, d, row)
    code, _, err = check_invariant(["campaign", spec, "--out", str(d), "--resume", "--no-progress"],
                                   tmp_path, None, {})   # nothing may change anywhere: no .lock left
    assert code == 2 and needle in err and "--resume" in err, err
    assert not (d / ".lock").exists()


@pytest.mark.parametrize("content", [None, "readme.txt"])
def test_resume_without_a_manifest_is_nothing_to_resume(tmp_path, content):
    spec = _spec(tmp_path, BASE)
    d = tmp_path / "notcamp"
    d.mkdir()
    if content:
        (d / content).write_text("the user's file\n")
    code, _, err = check_invariant(["campaign", spec, "--out", str(d), "--resume", "--no-progress"],
                                   tmp_path, None, {})
    assert code == 2 and "nothing to resume" in err, err
    assert sorted(p.name for p in d.iterdir()) == ([content] if content else [])
    missing = tmp_path / "missing"
    code, _, err = check_invariant(["campaign", spec, "--out", str(missing), "--resume", "--no-progress"],
                                   tmp_path, None, {})
    assert code == 2 and "nothing to resume" in err and not missing.exists(), err
