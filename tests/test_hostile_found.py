"""Bad input a fuzzing run of the CLI found (2026-12-15), each once an exit 70, a hang, a message of
several lines or files left in ``--out``; now each obeys the invariant of tests/hostile.py (exit 0,
1 with a "failed" line, or 2 with one line naming the field; nothing written where it is refused).
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from shipgnc.research.commands.campaign import local_worker_limit
from tests.hostile import check_invariant

STATS: dict = {}
SPEC = 'scenario = "offset-start"\n[sweep]\n"scenario.duration_s" = [1.0, 2.0]\n'
HUGE = "9" * 400   # an integer no double holds: float() raises OverflowError


def _spec(tmp_path: Path, text: str = SPEC) -> str:
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return str(path)


def _one_line(err: str, *words: str) -> None:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], err


def test_an_integer_too_large_for_a_double_is_refused_by_name(tmp_path):
    scenario = tmp_path / "huge.toml"
    scenario.write_text((Path(__file__).parents[1] / "shipgnc/core/scenarios/offset-start.toml").read_text()
                        .replace("duration_s = 120.0", f"duration_s = {HUGE}"))
    assert HUGE in scenario.read_text()
    code, _, err = check_invariant(["run", str(scenario), "--json"], tmp_path, None, STATS)
    assert code == 2
    _one_line(err, "duration_s", "finite")
    assert len(err) < 400   # the 400 digits are cut


@pytest.mark.parametrize("entry, field", [
    (f'"controller.delta_m" = [5.0, 8.0, {HUGE}]', "delta_m"),
    (f'"scenario.duration_s" = [1.0, {HUGE}]', "duration_s"),
])
def test_a_huge_sweep_value_is_refused_before_any_run(tmp_path, entry, field):
    spec = _spec(tmp_path, f'scenario = "offset-start"\n[sweep]\n{entry}\n')
    out = tmp_path / "out"
    code, _, err = check_invariant(["campaign", spec, "--out", str(out), "--no-progress"], tmp_path, out, STATS)
    assert code == 2 and not out.exists()
    _one_line(err, field)


def test_a_uniform_span_beyond_the_largest_double_is_refused(tmp_path):
    spec = _spec(tmp_path, 'scenario = "offset-start"\n[monte_carlo]\nruns = 2\n'
                           '"scenario.initial.heading_deg" = {uniform = [-1e308, 1e308]}\n')
    code, _, err = check_invariant(["campaign", spec, "--json", "--no-progress"], tmp_path, None, STATS)
    assert code == 2
    _one_line(err, "heading_deg", "span")


def _prepare(kind: str, root: Path) -> Path:
    """An --out that cannot hold a campaign, of the given kind."""
    if kind == "under a file":
        (root / "afile").write_text("x")
        return root / "afile" / "sub"
    if kind == "dangling link":
        os.symlink(root / "nowhere" / "zz", root / "dang")
        return root / "dang"
    if kind == "manifest not an object":
        (root / "o").mkdir()
        (root / "o" / "manifest.json").write_text("[]")
        return root / "o"
    if kind == "results is a file":
        (root / "o").mkdir()
        (root / "o" / "results.parquet").write_text("x")
        return root / "o"
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["under a file", "dangling link", "manifest not an object", "results is a file"])
def test_an_out_that_cannot_hold_a_campaign_is_refused_and_left_as_it_was(tmp_path, kind):
    spec = _spec(tmp_path)
    out = _prepare(kind, tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    argv = ["campaign", spec, "--out", str(out), "--no-progress"] + (["--resume"] if "manifest" in kind else [])
    code, _, err = check_invariant(argv, tmp_path, None, STATS)   # nothing may change anywhere, --out included
    assert code == 2
    _one_line(err, "--out")
    assert sorted(p.name for p in tmp_path.rglob("*")) == before   # no .lock, no directory left behind


def test_an_unreachable_dask_scheduler_writes_nothing(tmp_path):
    spec = _spec(tmp_path)
    out = tmp_path / "o"
    code, _, err = check_invariant(["campaign", spec, "--out", str(out), "--dask", "tcp://127.0.0.1:1",
                                    "--no-progress"], tmp_path, None, STATS)
    assert code == 2 and not out.exists()
    _one_line(err, "--dask")


def test_more_local_workers_than_the_machine_can_use_are_refused(tmp_path):
    spec = _spec(tmp_path)
    too_many = local_worker_limit() + 1
    for extra in ([], ["--dask", "local"]):
        code, _, err = check_invariant(["campaign", spec, "--workers", str(too_many), "--no-progress", *extra],
                                       tmp_path, None, STATS)
        assert code == 2
        _one_line(err, "--workers", str(local_worker_limit()))


def test_a_manoeuvre_that_diverges_is_a_reported_failure_not_bad_input(tmp_path):
    code, _, err = check_invariant(["manoeuvre", "zigzag", "--plant", "nomoto", "--dt", "10", "--json"],
                                   tmp_path, None, STATS)
    assert code == 1
    _one_line(err, "failed", "--dt")   # one line: no NumPy warnings before it


@pytest.mark.parametrize("argv, field", [
    (["analyze", "--plant", "nomoto", "--no-simulation", "--json", "--speed", "5e-324"], "--speed"),
    (["analyze", "--plant", "esso-osaka-mss", "--no-simulation", "--json", "--speed", "0.001"], "--speed"),
    (["design", "--plant", "kvlcc2", "--controller", "vf-smc", "--speed", "0.01"], "--speed"),
])
def test_a_speed_below_froude_0_01_is_refused(tmp_path, argv, field):
    code, _, err = check_invariant(argv, tmp_path, None, STATS)
    assert code == 2
    _one_line(err, field, "Froude")


def test_a_bad_waypoint_is_named_as_the_file_names_it(tmp_path):
    scenario = tmp_path / "wp.toml"
    scenario.write_text((Path(__file__).parents[1] / "shipgnc/core/scenarios/offset-start.toml").read_text())
    text = scenario.read_text()
    start = text.index("waypoints_m")
    end = text.index("\n", start)
    scenario.write_text(text[:start] + "waypoints_m = [[0.0, 0.0], [1e9, 0.0]]" + text[end:])
    code, _, err = check_invariant(["run", str(scenario), "--json"], tmp_path, None, STATS)
    assert code == 2
    _one_line(err, "path.waypoints_m[1]:")
