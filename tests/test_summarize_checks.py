"""``shipgnc summarize DIR`` against results it cannot take at face value: metric values of +-1e308,
+-inf and NaN in a part, and a manifest that is missing, unreadable, of another format or whose
spec hash does not match (docs/CAMPAIGNS.md, "shipgnc summarize DIR: what it checks"). Each case
obeys the invariant of tests/hostile.py; the results directories are built by hand.
"""
from __future__ import annotations

import json
import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from shipgnc.research.campaign_store import MANIFEST, RESULTS, ResultStore, StoreError, read_results, spec_hash
from shipgnc.research.campaign_summary import PHYSICAL_LIMIT, distribution_table, out_of_range, summary_figure
from tests.hostile import check_invariant

STATS: dict = {}
SPEC_TEXT = 'scenario = "offset-start"\n'
#: path lengths of 10 runs, controllers a and b alternating: 2 physical values each, 5 values infinite
#: or beyond PHYSICAL_LIMIT, one NaN (undefined)
PATHS = [101.0, 102.0, 1e308, -1e308, 103.0, 104.0, math.inf, -math.inf, math.nan, 1.5e9]
#: max |y_e| where a's only values are -1e308 and 1e308: their percentiles overflowed (p05 = -inf,
#: median inf, "overflow encountered in subtract"); b's are all 2 m
WIDE = [1e308, 2.0, -1e308, 2.0, math.nan, 2.0, math.nan, 2.0, math.nan, 2.0]
GOOD = {"a": [101.0, 103.0], "b": [102.0, 104.0]}


def _results(d: Path, path_length=PATHS, manifest: dict | None = None, runs: int | None = None,
             rms: float = 1e308) -> Path:
    """A campaign directory written by hand: one part, and a manifest unless ``manifest == {}``."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    n = len(path_length)
    (d / RESULTS).mkdir(parents=True)
    pq.write_table(pa.table({
        "run_id": [f"run{i:03d}" for i in range(n)], "status": ["timeout"] * n,
        "controller": ["a", "b"] * (n // 2) + ["a"] * (n % 2), "success": [True] * n,
        "arrived": [i % 3 == 0 for i in range(n)], "collided": [False] * n,
        "path_length_m": [float(v) for v in path_length], "rms_cross_track_m": [rms] * n,
        "max_abs_cross_track_m": WIDE if path_length is PATHS else [2.0] * n, "min_clearance_m": [math.nan] * n,
        "convergence_time_s": [rms] * n, "final_abs_cross_track_m": [rms] * n}),
        d / RESULTS / "part-000001-1.parquet")
    if manifest != {}:
        data = {"format": 1, "spec": SPEC_TEXT, "spec_sha256": spec_hash(SPEC_TEXT),
                "runs": n if runs is None else runs, "results": RESULTS}
        data.update(manifest or {})
        (d / MANIFEST).write_text(json.dumps(data))
    return d


def _clean(d: Path, **kw) -> Path:
    """A hand-made campaign directory of 10 runs whose metrics are all physical."""
    return _results(d, path_length=[100.0 + i for i in range(10)], rms=3.0, **kw)


def _lines(err: str) -> list[str]:
    return [ln for ln in err.strip().splitlines() if ln.strip()]


def test_huge_and_non_finite_metric_values_are_left_out_counted_and_reported(tmp_path):
    d = _results(tmp_path / "camp")
    out = tmp_path / "sum"
    code, stdout, err = check_invariant(["summarize", str(d), "--out", str(out), "--json"], tmp_path, out, STATS)
    assert code == 0, err
    lines = _lines(err)   # one warning of ours, no NumPy RuntimeWarning (overflow, invalid value)
    assert len(lines) == 1 and lines[0].startswith("shipgnc summarize: warning:"), err
    for words in ("5 of path_length_m", "10 of rms_cross_track_m", "1e+09"):
        assert words in lines[0], err
    data = json.loads(stdout)
    assert data["out_of_range"] == {"path_length_m": 5, "rms_cross_track_m": 10, "max_abs_cross_track_m": 2}   # NaN is undefined, not counted
    rows = {r["controller"]: r for r in data["summary"]}
    for name, good in GOOD.items():   # the percentiles of the physical values only, each finite
        r = rows[name]
        assert r["path_length_m_runs"] == 2 and r["runs"] == 5
        assert r["path_length_m_median"] == pytest.approx(np.median(good))
        assert r["path_length_m_p05"] == pytest.approx(np.percentile(good, 5))
        assert r["path_length_m_p95"] == pytest.approx(np.percentile(good, 95))
        assert r["rms_cross_track_m_runs"] == 0 and r["rms_cross_track_m_median"] is None
    assert rows["a"]["max_abs_cross_track_m_runs"] == 0 and rows["a"]["max_abs_cross_track_m_p05"] is None
    assert rows["b"]["max_abs_cross_track_m_runs"] == 5 and rows["b"]["max_abs_cross_track_m_p05"] == 2.0
    md = (out / "summary.md").read_text()
    csv = (out / "summary.csv").read_text()
    table_lines = [ln for ln in md.splitlines() if ln.startswith("|")] + csv.splitlines()
    assert len(table_lines) == 4 + 3
    for ln in table_lines:
        assert "inf" not in ln.lower() and "nan" not in ln.lower(), ln
    assert "5 of path_length_m" in md and "| -" in md   # the note, and "-" where no run is in range
    assert (out / "summary.png").is_file()


def test_the_summary_functions_never_overflow():
    """distribution_table, summarize_campaign and the figure on +-1e308, with every NumPy floating
    point error and every warning raised: nothing overflows (np.percentile on [-1e308, 1e308]
    used to give p05 = -inf with 'overflow encountered in subtract')."""
    import pandas as pd
    from shipgnc.research.campaign_summary import summarize_campaign
    n = len(PATHS)
    frame = pd.DataFrame({"controller": ["a", "b"] * (n // 2), "success": [True] * n,
                          "arrived": [False] * n, "collided": [False] * n, "path_length_m": PATHS,
                          "max_abs_cross_track_m": WIDE,
                          "final_abs_cross_track_m": [1e308] * n, "convergence_time_s": [1e308] * n})
    with np.errstate(all="raise"), warnings.catch_warnings():
        warnings.simplefilter("error")
        table = distribution_table(frame)
        overall = summarize_campaign(frame).iloc[0]
        fig = summary_figure(frame, title="t")
    assert list(table["path_length_m_p05"]) == pytest.approx([np.percentile(GOOD["a"], 5),
                                                              np.percentile(GOOD["b"], 5)])
    values = table.select_dtypes("number").to_numpy(dtype=float)
    assert not np.isinf(values).any()
    assert overall["max_abs_cross_track_m"] == 2.0 and math.isnan(overall["mean_final_abs_cross_track_m"])
    assert overall["converged_rate"] == 0.0   # a convergence time of 1e308 s is no convergence
    assert out_of_range(frame) == {"path_length_m": 5, "max_abs_cross_track_m": 2}
    assert f"{5 + 2} metric values infinite or beyond +-{PHYSICAL_LIMIT:g}" in fig._suptitle.get_text()


def _tamper(kind: str, d: Path) -> str:
    """Damage the manifest of ``d`` in one way; returns the words the error line must hold."""
    m = d / MANIFEST
    data = json.loads(m.read_text())
    if kind == "not JSON":
        m.write_text('{"spec": ')
        return "invalid JSON"
    if kind == "not an object":
        m.write_text("[1, 2]")
        return "JSON object"
    if kind == "a folder":
        m.unlink()
        m.mkdir()
        return "not a regular file"
    if kind == "dangling link":
        m.unlink()
        os.symlink(d / "nowhere.json", m)
        return "not a regular file"
    if kind == "unreadable":
        os.chmod(m, 0)
        return "cannot read"
    if kind == "another format":
        data["format"] = 2
    elif kind == "format true":
        data["format"] = True
    elif kind == "spec edited":
        data["spec"] += "# edited\n"
        m.write_text(json.dumps(data))
        return "spec_sha256"
    elif kind == "runs not a count":
        data["runs"] = "ten"
        m.write_text(json.dumps(data))
        return "runs"
    elif kind == "another results folder":
        data["results"] = "other.parquet"
        m.write_text(json.dumps(data))
        return "results"
    elif kind == "more runs than the manifest":
        data["runs"] = 4
        m.write_text(json.dumps(data))
        return "runs: the campaign has 4 runs but results.parquet holds 10"
    m.write_text(json.dumps(data))
    return "format"


@pytest.mark.parametrize("kind", ["not JSON", "not an object", "a folder", "dangling link", "unreadable",
                                  "another format", "format true", "spec edited", "runs not a count",
                                  "another results folder", "more runs than the manifest"])
def test_a_manifest_that_cannot_be_trusted_is_refused_by_file_and_field(tmp_path, kind):
    if kind == "unreadable" and os.geteuid() == 0:
        pytest.skip("root reads a file of mode 000")
    d = _clean(tmp_path / "camp")
    words = _tamper(kind, d)
    out = tmp_path / "sum"
    for argv in (["summarize", str(d), "--out", str(out), "--json"],
                 ["summarize", str(d / RESULTS), "--out", str(out)]):   # the results folder itself
        code, stdout, err = check_invariant(argv, tmp_path, out, STATS)
        assert code == 2 and not out.exists() and stdout == "", (kind, err)
        lines = _lines(err)
        assert len(lines) == 1 and "manifest.json" in lines[0] and words in lines[0], (kind, err)
    assert not list(d.glob("summary.*"))


def test_a_missing_manifest_and_an_unfinished_campaign_are_one_line_warnings(tmp_path):
    copied = _clean(tmp_path / "copied", manifest={})
    unfinished = _clean(tmp_path / "unfinished", runs=25)
    for d, words in ((copied, ["manifest.json is missing"]), (unfinished, ["10 of the campaign's 25 runs",
                                                                           "--resume"])):
        out = tmp_path / f"sum_{d.name}"
        code, stdout, err = check_invariant(["summarize", str(d), "--out", str(out), "--json"], tmp_path, out, STATS)
        assert code == 0, err
        lines = _lines(err)
        assert len(lines) == 1 and lines[0].startswith("shipgnc summarize: warning:"), err
        assert all(w in lines[0] for w in words), err
        data = json.loads(stdout)
        assert data["runs"] == 10 and data["warnings"] and words[0] in data["warnings"][0]
        assert words[0] in (out / "summary.md").read_text()


def test_a_store_written_manifest_summarises_without_a_word_and_refuses_a_foreign_format_on_resume(tmp_path):
    d = tmp_path / "camp"
    rows = [{"run_id": f"r{i}", "status": "arrived", "controller": "vf-smc", "success": True, "arrived": True,
             "collided": False, "path_length_m": 80.0 + i, "min_clearance_m": 5.0 + i} for i in range(3)]
    with ResultStore(d, SPEC_TEXT, n_runs=3) as store:
        store.append(rows)
    manifest = json.loads((d / MANIFEST).read_text())
    assert manifest["format"] == 1 and manifest["spec_sha256"] == spec_hash(SPEC_TEXT)
    out = tmp_path / "sum"
    code, stdout, err = check_invariant(["summarize", str(d), "--out", str(out), "--json"], tmp_path, out, STATS)
    assert code == 0 and err == "", err
    assert json.loads(stdout)["warnings"] == [] and len(read_results(d)) == 3
    manifest.pop("format")   # a manifest from before the key is format 1
    (d / MANIFEST).write_text(json.dumps(manifest))
    assert check_invariant(["summarize", str(d), "--out", str(out), "--json"], tmp_path, out, STATS)[0] == 0
    manifest["format"] = 7
    (d / MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(StoreError, match="format 7"):
        ResultStore(d, SPEC_TEXT, resume=True, n_runs=3).open()


@pytest.mark.parametrize("text", ["{not json", "\xff\xfe", "[" * 100000])
def test_resume_on_a_manifest_that_is_not_json_says_so_not_another_spec(tmp_path, text):
    """Found: --resume on a damaged manifest said 'holds a campaign of another spec'."""
    d = tmp_path / "camp"
    with ResultStore(d, SPEC_TEXT, n_runs=3) as store:
        store.append([{"run_id": "r0", "status": "arrived", "controller": "vf-smc", "success": True,
                       "arrived": True, "collided": False}])
    (d / MANIFEST).write_bytes(text.encode("latin-1") if text == "\xff\xfe" else text.encode())
    for resume in (True, False):
        with pytest.raises(StoreError, match="not a readable campaign manifest") as info:
            ResultStore(d, SPEC_TEXT, resume=resume, n_runs=3).open()
        assert "another spec" not in str(info.value) and "--resume" not in str(info.value)


def test_runs_without_a_by_value_are_a_group_of_their_own():
    """Found: distribution_table dropped the runs whose --by value is missing (pandas' default)."""
    import pandas as pd
    frame = pd.DataFrame({"controller": ["a", "a", None, None, None], "status": ["arrived"] * 5,
                          "success": [True] * 5, "arrived": [True] * 5, "collided": [False] * 5,
                          "path_length_m": [1.0, 2.0, 3.0, 4.0, 5.0]})
    table = distribution_table(frame, by="controller")
    assert int(table["runs"].sum()) == 5 and sorted(table["runs"].tolist()) == [2, 3]
