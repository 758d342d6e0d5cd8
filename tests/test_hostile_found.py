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


# --- a second round: identify, summarize, compare, --animate ---------------------------------
def _zigzag_log(tmp_path: Path, time_factor: float = 1.0, angle_factor: float = 1.0) -> Path:
    """A 20/20 zigzag log of tanker-model (the CSV `shipgnc manoeuvre --out` writes), with its time
    column scaled (a units mistake: ms for s) or its angle columns scaled (rad for deg)."""
    from shipgnc.controllers.manoeuvres import zigzag
    from shipgnc.core.registry import make_plant
    from shipgnc.models.testlog import log_from_result, write_log
    path = write_log(tmp_path / "zz.csv", log_from_result(zigzag(make_plant("tanker-model"), 20.0)))
    lines = path.read_text().splitlines()
    head = [i for i, ln in enumerate(lines) if ln.startswith("time_s")][0]
    cols = lines[head].split(",")
    out = lines[:head + 1]
    for ln in lines[head + 1:]:
        vals = [float(v) for v in ln.split(",")]
        vals = [v * (time_factor if c == "time_s" else angle_factor if c.endswith("_deg") or c.endswith("_deg_s")
                     else 1.0) for c, v in zip(cols, vals)]
        out.append(",".join(repr(v) for v in vals))
    path.write_text("\n".join(out) + "\n")
    return path


@pytest.mark.parametrize("time_factor, angle_factor", [(1000.0, 1.0), (1.0, 3.14159 / 180.0)])
def test_a_log_in_the_wrong_units_is_a_reported_failure_with_nothing_written(tmp_path, time_factor, angle_factor):
    log = _zigzag_log(tmp_path, time_factor, angle_factor)
    out = tmp_path / "fit"
    code, stdout, err = check_invariant(["identify", "nomoto", str(log), "--json", "--out", str(out)],
                                        tmp_path, out, STATS)
    assert code == 1 and not out.exists()
    assert stdout.strip() == ""   # no half answer, no LAPACK text, under --json
    _one_line(err, "failed", "units")   # no CasADi "NaN detected" warnings before it


@pytest.mark.parametrize("time_factor, angle_factor", [(1000.0, 1.0), (1.0, 3.14159 / 180.0)])
def test_a_failed_identify_prints_its_one_line_and_no_casadi_warnings(tmp_path, time_factor, angle_factor):
    """As a user sees it, in a process of its own: CasADi's C++ warnings (nlp_grad_f "NaN detected",
    three of them before the failed line with the angles in rad) are gone, whatever reaches fd 2."""
    import subprocess
    import sys
    log = _zigzag_log(tmp_path, time_factor, angle_factor)
    proc = subprocess.run([sys.executable, "-m", "shipgnc.research.cli", "identify", "nomoto", str(log), "--json"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and proc.stdout == "", proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("shipgnc identify: failed:") and "units" in lines[0], proc.stderr


def test_a_log_longer_than_the_limit_is_refused_by_line(tmp_path):
    from shipgnc.models.testlog import MAX_LOG_ROWS
    log = tmp_path / "long.csv"
    rows = ["time_s,rudder_deg,heading_deg"] + [f"{i * 0.1:.1f},{20 if (i // 300) % 2 else -20},0" for i in
                                                  range(MAX_LOG_ROWS + 5)]
    log.write_text("\n".join(rows) + "\n")
    code, _, err = check_invariant(["identify", "nomoto", str(log), "--json"], tmp_path, None, STATS)
    assert code == 2
    _one_line(err, f"line {MAX_LOG_ROWS + 2}", str(MAX_LOG_ROWS), "decimate")


def test_a_dollar_in_a_scenario_name_is_drawn_not_parsed(tmp_path):
    scenario = tmp_path / "dollar.toml"
    scenario.write_text((Path(__file__).parents[1] / "shipgnc/core/scenarios/offset-start.toml").read_text()
                        .replace('name = "offset-start"', 'name = "$\\\\bogus$ run"'))
    from shipgnc.core.scenario import load_scenario
    assert load_scenario(str(scenario)).name == "$\\bogus$ run"   # mathtext would fail on \bogus
    out = tmp_path / "cmp"
    code, _, err = check_invariant(["compare", str(scenario), "--controllers", "los-smc", "--duration", "3",
                                    "--json", "--out", str(out)], tmp_path, out, STATS)
    assert code == 0, err
    assert list(out.glob("*.png")), "the comparison figure is written"


def test_figure_text_escapes_cuts_and_cleans():
    from shipgnc.research.plotting import FIGURE_TEXT_MAX, figure_text
    assert figure_text("$\\bogus$") == "\\$\\bogus\\$"
    assert figure_text("a\x00b\nc") == "abc"
    long = figure_text("x" * 10_000)
    assert len(long) == FIGURE_TEXT_MAX and long.endswith("...")


@pytest.mark.parametrize("kind", ["parent is a file", "parent not writable"])
def test_an_animation_that_cannot_be_written_is_refused_before_the_run(tmp_path, kind):
    if kind == "parent is a file":
        (tmp_path / "f").write_text("x")
        target = tmp_path / "f" / "a.gif"
    else:
        if os.geteuid() == 0:
            pytest.skip("root writes into any directory (the fuzzing run used chattr +i)")
        (tmp_path / "ro").mkdir()
        os.chmod(tmp_path / "ro", 0o500)
        target = tmp_path / "ro" / "a.gif"
    code, _, err = check_invariant(["run", "offset-start", "--animate", str(target), "--json"],
                                   tmp_path, None, STATS)
    assert code == 2
    _one_line(err, "--animate")


def test_abkowitz_refuses_a_short_log_and_reports_coefficients_the_logs_cannot_identify(tmp_path):
    header = "time_s,rudder_deg,heading_deg,yaw_rate_deg_s,u_mps,v_mps,x_m,y_m,propeller_rps"
    short = tmp_path / "short.csv"
    short.write_text(header + "\n" + "\n".join(f"{i * 0.1:.1f},5,0,0,0.5,0,{i * 0.05:.2f},0,10.75"
                                               for i in range(3)) + "\n")
    code, _, err = check_invariant(["identify", "abkowitz", str(short), "--json"], tmp_path, None, STATS)
    assert code == 2
    _one_line(err, "short.csv", "20")
    still = tmp_path / "still.csv"   # straight ahead at constant rudder 0: nothing in the sway/yaw terms
    still.write_text(header + "\n" + "\n".join(f"{i * 0.1:.1f},0,0,0,0.5,0,{i * 0.05:.2f},0,10.75"
                                               for i in range(200)) + "\n")
    code, stdout, err = check_invariant(["identify", "abkowitz", str(still), "--json"], tmp_path, None, STATS)
    assert code == 1 and stdout.strip() == ""   # was exit 0 with std 0 for what the log never excited
    _one_line(err, "failed", "rank")


def test_summarize_refuses_parts_that_no_campaign_wrote(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    from shipgnc.research.campaign_store import RESULTS
    spec = _spec(tmp_path)
    good = tmp_path / "good"
    assert check_invariant(["campaign", spec, "--out", str(good), "--no-progress", "--json"], tmp_path, good,
                           STATS)[0] == 0
    cases = {"no rows": pa.table({"run_id": pa.array([], pa.string()), "status": pa.array([], pa.string())}),
             "foreign schema": pa.table({"a": [1, 2], "b": [3.0, 4.0]}),
             "success as text": pa.table({"run_id": ["x"], "status": ["arrived"], "success": ["yes"]})}
    for label, table in cases.items():
        d = tmp_path / label.replace(" ", "_")
        parts = d / RESULTS
        parts.mkdir(parents=True)
        if label != "no rows":   # beside the good campaign's parts: mixed in, it would change the counts
            for p in (good / RESULTS).glob("part-*.parquet"):
                (parts / p.name).write_bytes(p.read_bytes())
        pq.write_table(table, parts / "part-999999-1.parquet")
        out = tmp_path / f"sum_{d.name}"
        code, _, err = check_invariant(["summarize", str(d), "--out", str(out), "--json"], tmp_path, out, STATS)
        assert code == 2 and not out.exists(), label
        _one_line(err)


@pytest.mark.parametrize("argv", [["plants", "--json"], ["plants"]])
def test_a_reader_that_went_away_is_exit_141_without_a_word(argv):
    """``shipgnc ... | head``: the pipe's reader is gone before the output is written. Found:
    'internal error (BrokenPipeError ...)', exit 70. Now 128 + SIGPIPE, as a shell reports, and
    nothing on stderr (not even Python's 'Exception ignored' at exit)."""
    import subprocess
    import sys
    read_end, write_end = os.pipe()
    os.close(read_end)   # every write to the pipe now fails with EPIPE
    try:
        proc = subprocess.run([sys.executable, "-m", "shipgnc.research.cli", *argv], stdout=write_end,
                              stderr=subprocess.PIPE, timeout=120)
    finally:
        os.close(write_end)
    assert proc.returncode == 141, proc.stderr
    assert proc.stderr == b""


def test_a_log_in_radians_that_still_fits_gets_a_one_line_hint(tmp_path):
    """Found: with --free-n1 a zigzag written in radians fits (exit 0, n3 about 3e5 s^2/rad^2)
    and nothing says the units are wrong. A one-line warning names the log and the largest
    rudder angle; a log in degrees gets none."""
    from shipgnc.research.commands.identify import RADIANS_HINT_RUDDER_DEG
    rad = _zigzag_log(tmp_path, 1.0, 3.14159 / 180.0)
    code, _, err = check_invariant(["identify", "nomoto", str(rad), "--free-n1", "--json"], tmp_path, None, STATS)
    assert code in (0, 1)   # whether the fit converges or not, the hint comes first
    hint = [ln for ln in err.splitlines() if "radians" in ln]
    assert len(hint) == 1 and str(rad) in hint[0] and "0.349" in hint[0], err
    assert RADIANS_HINT_RUDDER_DEG <= 2.0
    deg = tmp_path / "deg"
    deg.mkdir()
    code, _, err = check_invariant(["identify", "nomoto", str(_zigzag_log(deg, 1.0, 1.0)), "--json"],
                                   tmp_path, None, STATS)
    assert code == 0 and "radians" not in err, err
