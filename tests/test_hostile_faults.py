"""Faults: kills during a write and a compile, damaged cache entries, hostile cache paths, and
each example of issue 12 with its outcome."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import shipgnc.controllers.casadi_cache as cc
from tests.hostile import check_out, invoke, tiny_problem, toml_dumps
from tests.test_hostile_inputs import BASE

needs_cc = pytest.mark.skipif(cc.c_compiler() is None, reason="no C compiler")
ROOT = Path(__file__).resolve().parents[1]


def _scenario(tmp_path: Path, **changes) -> Path:
    data = json.loads(json.dumps(BASE))
    for dotted, value in changes.items():
        *parents, last = dotted.split("__")
        node = data
        for k in parents:
            node = node.setdefault(k, {})
        node[last] = value
    p = tmp_path / "s.toml"
    p.write_text(toml_dumps(data))
    return p


EXAMPLES = {  # the issue's examples: each exits 2 naming the field
    "sigma tiny": ({"obstacles": [{**BASE["obstacles"][0], "sigma_m": [1e-300, 1.0]}]}, "sigma_m"),
    "sigma huge": ({"obstacles": [{**BASE["obstacles"][0], "sigma_m": [1e308, 1e308]}]}, "sigma_m"),
    "far start": ({"initial__position_m": [1e308, -5.0]}, "position_m"),
    "50 m/s current": ({"ship__current_ned_mps": [50.0, 0.0]}, "current_ned_mps"),
    "delta_m string": ({"controller__vf-smc__delta_m": "8"}, "controller.vf-smc.delta_m"),
    "los has no delta_m": ({"controller__los-smc__delta_m": 2.0}, "controller.los-smc"),
}


@pytest.mark.parametrize("case", sorted(EXAMPLES))
def test_issue_examples_exit_2_naming_the_field(case, tmp_path):
    changes, field = EXAMPLES[case]
    spec = _scenario(tmp_path, **changes)
    code, out, err = invoke(["run", str(spec), "--out", str(tmp_path / "out"), "--json"])
    assert code == 2 and out == "" and field in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def test_name_cannot_escape_out_and_out_is_checked_before_computing(tmp_path):
    victim = tmp_path / "some" / "dir"
    victim.mkdir(parents=True)
    (victim / "notes_vf-smc.csv").write_text("precious\n")
    out = tmp_path / "out"
    for name in (str(victim / "notes"), "../../escape", "..", "a/../../b"):
        spec = _scenario(tmp_path, name=name)
        code, _, err = invoke(["run", str(spec), "--out", str(out), "--json"])
        assert code == 0, err
        assert all(p.parent == out for p in check_out(out))
    assert (victim / "notes_vf-smc.csv").read_text() == "precious\n"
    assert not (tmp_path / "escape_vf-smc.csv").exists() and not (tmp_path.parent / "escape_vf-smc.csv").exists()
    spec = _scenario(tmp_path)
    for bad in (str(victim / "notes_vf-smc.csv"), "/dev/null", "/proc/self/x"):
        for argv in (["run", str(spec)], ["compare", str(spec), "--controllers", "vf-smc"],
                     ["manoeuvre", "zigzag", "--plant", "nomoto"], ["analyze", "--no-simulation"],
                     ["paper", "--only", "fig06"], ["identify", "nomoto", str(spec)]):
            t0 = time.process_time()   # CPU time of this process: not inflated by a loaded machine
            code, _, err = invoke(argv + ["--out", bad])
            assert code == 2 and "--out" in err and len(err.strip().splitlines()) == 1, (argv, err)
            assert time.process_time() - t0 < 2.0  # refused before the computing
    assert (victim / "notes_vf-smc.csv").read_text() == "precious\n"


def test_deep_nesting_duration_and_paper_filter(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    code, _, err = invoke(["run", str(deep)])
    assert code == 2 and "nested deeper" in err
    code, _, err = invoke(["manoeuvre", "zigzag", "--duration", "1e308"])
    assert code == 2 and "--duration" in err
    code, _, err = invoke(["paper", "--only", "nomatch", "--out", str(tmp_path / "p")])
    assert code == 2 and "--only" in err and not (tmp_path / "p").exists()


class _NaNAfter:
    """Steers straight, then returns a non-finite rudder: a numerical failure the simulator reports."""

    name = "nan-after"

    def reset(self, scenario, plant, seed=None):
        self.k = 0

    def __call__(self, t, obs):
        self.k += 1
        return ((0.0 if self.k < 5 else float("nan")), 10.0), {}


def test_a_failed_run_is_reported_and_never_drawn(tmp_path):
    from shipgnc.core.registry import register_controller, unregister
    register_controller("nan-after", lambda **kw: _NaNAfter(), replace=True)
    try:
        spec = _scenario(tmp_path)
        code, out, err = invoke(["run", str(spec), "--controller", "nan-after", "--plot", "--out",
                                 str(tmp_path / "out"), "--json"])
    finally:
        unregister("controller", "nan-after")
    assert code == 1 and "not plotted" in err and len(err.strip().splitlines()) == 1, err
    assert json.loads(out)["success"] is False
    files = check_out(tmp_path / "out")
    assert sorted(p.suffix for p in files) == [".csv", ".json"]  # the data, for diagnosis; no figure


def test_reruns_are_byte_identical_pdf_included(tmp_path):
    spec = _scenario(tmp_path)
    digests = []
    for k in range(2):
        out = tmp_path / f"out{k}"
        assert invoke(["run", str(spec), "--plot", "--out", str(out), "--json"])[0] == 0
        files = {p.name: p.read_bytes() for p in check_out(out)}
        assert {Path(n).suffix for n in files} == {".csv", ".json", ".pdf", ".png"}
        assert b"CreationDate" not in files["hostile_vf-smc.pdf"]
        meta = json.loads(files.pop("hostile_vf-smc.json"))
        meta["metadata"].pop("wall_time_s", None)
        meta["metrics"].pop("wall_time_s", None)  # the documented wall-clock fields
        digests.append((files, json.dumps(meta, sort_keys=True)))
    assert digests[0] == digests[1]


def _child_pids(pid: int) -> set[int]:
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            child = int(stat.parent.name)
            out |= {child} | _child_pids(child)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("delay_s", [0.9, 1.3, 1.7, 2.2])
def test_kill_during_a_write_leaves_nothing_partial_and_the_next_run_recovers(tmp_path, delay_s):
    spec = _scenario(tmp_path, duration_s=60.0)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "shipgnc.research.cli", "run", str(spec), "--plot", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(delay_s)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    for p in out.rglob("*") if out.exists() else []:
        if p.is_file() and ".tmp-" not in str(p.relative_to(out)):
            from tests.hostile import check_complete
            check_complete(p)  # whatever has a final name is complete
    assert subprocess.run(cmd, cwd=tmp_path, capture_output=True, timeout=300).returncode == 0
    files = check_out(out)  # the next run removed the dead run's staging folder
    assert sorted(p.suffix for p in files) == [".csv", ".json", ".pdf", ".png"]


def test_sigterm_during_the_write_removes_the_staging_folder(tmp_path):
    spec = _scenario(tmp_path, duration_s=600.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "shipgnc.research.cli", "run", str(spec), "--plot", "--out", str(out)],
                            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    staged = False
    while proc.poll() is None and not staged:
        staged = out.is_dir() and any(out.glob(".tmp-run-*"))
        time.sleep(0.005)
    if staged:
        proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == (143 if staged else 0), err
    assert not list(out.glob(".tmp-*"))
    if staged:
        assert "terminated" in err


def _problem():
    nlp, opts, args = tiny_problem()
    return {"nlp": nlp}, opts, args


@needs_cc
def test_kill_during_a_compile_leaves_no_process_no_scratch_and_the_next_run_compiles(tmp_path):
    cache = tmp_path / "cache"
    work = tmp_path / "work"
    work.mkdir()
    code = ("import sys; sys.path.insert(0, {root!r})\n"
            "from tests.hostile import tiny_problem\n"
            "import shipgnc.controllers.casadi_cache as cc\n"
            "nlp, opts, _ = tiny_problem()\n"
            "print(cc.cached_nlpsol('k', 'ipopt', nlp, opts, jit=True)[1])\n").format(root=str(ROOT))
    env = {**os.environ, "SHIPGNC_CACHE_DIR": str(cache)}
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, cwd=work, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    children: set[int] = set()
    deadline = time.time() + 120
    while time.time() < deadline and not any("cc1" in _cmdline(c) or "gcc" in _cmdline(c) for c in children):
        children |= _child_pids(proc.pid)
        time.sleep(0.05)
    assert children, "the compile did not start"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(1.0)
    assert not [c for c in children if _alive(c)], "a builder or compiler outlived its parent"
    assert not list(work.iterdir())  # no scratch source in the working directory
    entries = list((cache / "nlpsol").glob("k-*/"))
    assert all(cc.entry_status(e)[0] != "ok" for e in entries)  # nothing half-built looks complete
    again = subprocess.run([sys.executable, "-c", code], env=env, cwd=work, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and again.stdout.strip().splitlines()[-1] == "compiled", again.stderr[-500:]


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@needs_cc
@pytest.mark.parametrize("damage", ["truncate", "patch"])
def test_a_damaged_entry_is_reported_and_rebuilt_without_a_crash(tmp_path, monkeypatch, damage):
    monkeypatch.setenv("SHIPGNC_CACHE_DIR", str(tmp_path))
    built, opts, args = _problem()
    cc.cached_nlpsol("t", "ipopt", built["nlp"], opts, jit=True)
    lib = next((tmp_path / "nlpsol").glob("t-*/nlp.so"))
    data = bytearray(lib.read_bytes())
    if damage == "truncate":
        lib.write_bytes(bytes(data[: len(data) // 3]))
    else:
        for i in range(len(data) // 2, len(data) // 2 + 64):
            data[i] ^= 0xFF  # patched code: SIGILL/SIGSEGV if it ever ran
        lib.write_bytes(bytes(data))
    code, out, _ = invoke(["cache", "--json"])
    assert code == 0 and json.loads(out)["entries"][0]["status"] == "damaged"
    # in a child, so that a crash would show as a signal instead of ending the test run
    script = ("import sys, warnings; sys.path.insert(0, {root!r})\n"
              "from tests.hostile import tiny_problem\n"
              "import shipgnc.controllers.casadi_cache as cc\n"
              "nlp, opts, args = tiny_problem()\n"
              "with warnings.catch_warnings(record=True) as w:\n"
              "    warnings.simplefilter('always')\n"
              "    s, src = cc.cached_nlpsol('t', 'ipopt', nlp, opts, jit=True)\n"
              "s(**args); assert s.stats()['success']\n"
              "print(src, any('damaged' in str(x.message) for x in w))\n").format(root=str(ROOT))
    res = subprocess.run([sys.executable, "-c", script], env={**os.environ, "SHIPGNC_CACHE_DIR": str(tmp_path)},
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-800:]
    assert res.stdout.split() == ["compiled", "True"]
    assert cc.entry_status(lib.parent)[0] == "ok"


@needs_cc
def test_cache_paths_with_spaces_and_shell_metacharacters_compile_and_run_nothing(tmp_path, monkeypatch):
    sentinel = tmp_path / "SENTINEL"
    weird = tmp_path / f"a b;touch {sentinel};$(touch {sentinel}2)`touch {sentinel}3`"
    monkeypatch.setenv("SHIPGNC_CACHE_DIR", str(weird))
    monkeypatch.chdir(tmp_path)
    built, opts, args = _problem()
    solver, source = cc.cached_nlpsol("t", "ipopt", built["nlp"], opts, jit=True)
    assert source == "compiled"
    solver(**args)
    assert solver.stats()["success"]
    assert cc.cached_nlpsol("t", "ipopt", built["nlp"], opts, jit=True)[1] == "cache"
    assert not list(tmp_path.glob("SENTINEL*")) and not list(tmp_path.glob("*.c"))


def test_an_unwritable_cache_falls_back_to_the_virtual_machine_with_a_warning(tmp_path, monkeypatch):
    blocker = tmp_path / "cache-is-a-file"
    blocker.write_text("")
    monkeypatch.setenv("SHIPGNC_CACHE_DIR", str(blocker))
    monkeypatch.setattr(cc, "_WARNED", set())
    built, opts, args = _problem()
    if cc.c_compiler() is None:
        pytest.skip("no C compiler: nothing to fall back from")
    with pytest.warns(RuntimeWarning, match="cannot be written"):
        solver, source = cc.cached_nlpsol("t", "ipopt", built["nlp"], opts, jit="auto")
    assert source == "vm"
    solver(**args)
    assert solver.stats()["success"]
    with pytest.raises(RuntimeError, match="cannot be written"):
        cc.cached_nlpsol("t", "ipopt", built["nlp"], opts, jit=True)


@needs_cc
def test_a_binary_that_crashes_its_probe_is_remembered_and_never_loaded(tmp_path, monkeypatch):
    """A 'compiler' whose output crashes when called: the builder child dies, the caller gets the
    virtual machine with a warning, and the verdict is kept (no second compile)."""
    crash_c = tmp_path / "crash.c"
    crash_c.write_text("int nlp(const double** a, double** r, long long* i, double* w, int m)"
                       "{ volatile int* p = 0; return *p; }\n")
    fake = tmp_path / "fakecc"
    calls = tmp_path / "calls.log"
    fake.write_text(f"#!/bin/sh\necho called >> {calls}\nfor a; do out=$a; done\n"
                    f"exec {cc.c_compiler()} -shared -fPIC {crash_c} -o \"$out\"\n")
    fake.chmod(0o755)
    monkeypatch.setenv("SHIPGNC_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(cc, "c_compiler", lambda: str(fake))
    monkeypatch.setattr(cc, "_WARNED", set())
    built, opts, args = _problem()
    with pytest.warns(RuntimeWarning, match="crashed"):
        solver, source = cc.cached_nlpsol("t", "ipopt", built["nlp"], opts, jit="auto")
    assert source == "vm"
    solver(**args)
    assert solver.stats()["success"]
    compiles = calls.read_text().count("called")
    assert compiles >= 1
    monkeypatch.setattr(cc, "_WARNED", set())
    with pytest.warns(RuntimeWarning, match="crashed when probed"):
        assert cc.cached_nlpsol("t", "ipopt", built["nlp"], opts, jit="auto")[1] == "vm"
    assert calls.read_text().count("called") == compiles  # remembered: no second compile
    assert [e["status"] for e in cc.cache_entries()] == ["damaged"]


@needs_cc
def test_a_damaged_compiled_rk4_step_is_rebuilt_not_loaded(tmp_path):
    """The plant-step cache (shipgnc.core.compiled_step) checks the recorded hash too."""
    script = ("import sys, warnings, casadi as ca\n"
              "from shipgnc.core.compiled_step import cache_dir, compiled_function\n"
              "x = ca.SX.sym('x', 2); fn = ca.Function('hostile_step', [x], [ca.sin(x) * 2])\n"
              "if sys.argv[1] == 'damage':\n"
              "    lib = next((cache_dir() / 'compiled').glob('*.so')); b = bytearray(lib.read_bytes())\n"
              "    lib.write_bytes(bytes(b[: len(b) // 2])); sys.exit()\n"
              "with warnings.catch_warnings(record=True) as w:\n"
              "    warnings.simplefilter('always')\n"
              "    f = compiled_function(fn)\n"
              "print(float(f(ca.DM([1, 2]))[0]), any('damaged' in str(m.message) for m in w))\n")
    env = {**os.environ, "SHIPGNC_CACHE_DIR": str(tmp_path / "c a;che")}
    run = lambda arg: subprocess.run([sys.executable, "-c", script, arg], env=env, capture_output=True,  # noqa: E731
                                     text=True, timeout=300, cwd=tmp_path)
    first, _, again = run("load"), run("damage"), run("load")
    assert first.returncode == 0 and again.returncode == 0, again.stderr[-500:]
    assert first.stdout.split()[1] == "False" and again.stdout.split()[1] == "True"
    assert abs(float(again.stdout.split()[0]) - 2 * math.sin(1.0)) < 1e-12


def test_a_run_that_diverges_beside_a_polygon_is_reported_not_raised(tmp_path):
    """Fuzz find: the full-scale MSS Esso Osaka started at rest while turning at 5.7 deg/s (its
    prime-system yaw terms divide by the speed) diverges at the first step; with a polygon
    obstacle in the scenario the clearance of the diverged row raised a GEOS error (exit 70)
    instead of the run being reported as a numerical failure (exit 1)."""
    spec = tmp_path / "spin.toml"
    spec.write_text('name = "spin"\nduration_s = 20.0\n[ship]\nmodel = "esso-osaka-mss"\n'
                    '[initial]\nposition_m = [0.0, 0.0]\nheading_deg = 0.0\nspeed_mps = 0.0\nyaw_rate_deg_s = 5.66\n'
                    '[path]\nwaypoints_m = [[0.0, 0.0], [3000.0, 0.0]]\nspeed_mps = 5.0\n'
                    '[[obstacles]]\nshape = "polygon"\nvertices_m = [[1000.0, 400.0], [1100.0, 400.0], [1050.0, 500.0]]\n')
    code, out, err = invoke(["run", str(spec), "--controller", "los-smc-vo", "--json"])
    assert code == 1 and "numerical failure" in err, err
    assert json.loads(out)["status"] == "diverged"
