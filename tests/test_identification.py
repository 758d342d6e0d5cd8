"""Nomoto and Abkowitz identification: round trips with known parameters, honest uncertainty,
the tanker-model chain and the ``shipgnc identify`` / ``shipgnc manoeuvre`` commands."""
import json
import math

import numpy as np
import pytest

from shipgnc.models.abkowitz import AbkowitzPlant
from shipgnc.models.identification.abkowitz import AbkowitzFit
from shipgnc.models.identification.nomoto import NomotoFit, simulate_rate_model
from shipgnc.controllers.manoeuvres import figures, turning_circle, zigzag
from shipgnc.models.nomoto import PAPER_NOMOTO, NomotoParams, NomotoPlant
from shipgnc.models.testlog import TestLog, log_from_result, write_log
from shipgnc.research.cli import main

NOISE_RAD = math.radians(0.03)
PARAM_SETS = {
    "paper": PAPER_NOMOTO,  # T = 7.7515 s, K = 0.1129 1/s, n3 = 0.0669 s^2/deg^2
    "sluggish": NomotoParams(T_s=20.0, K_per_s=0.05, n3_s2_per_rad2=500.0),
    "quick-biased": NomotoParams(T_s=3.0, K_per_s=0.3, n3_s2_per_rad2=50.0, b0_rad_s=0.002),
}


def nomoto_record(params, seed, rudder_deg=20.0):
    """Heading of eq. (7) under the (held) rudder of a zigzag on that model, with noise."""
    z = zigzag(NomotoPlant(params=params), rudder_deg)
    t = z.time
    delta = log_from_result(z).rudder_rad
    theta = np.array([params.K_per_s, params.b0_rad_s, params.n3_s2_per_rad2, params.n1]) / params.T_s
    psi = simulate_rate_model(theta, t, delta, 0.0, 0.0, substeps=4)[:, 0]
    rng = np.random.default_rng(seed)
    return TestLog(t, delta, psi + NOISE_RAD * rng.standard_normal(t.size))


def _errors(fit, p):
    true = {"K": p.K_per_s, "T": p.T_s, "n3": p.n3_s2_per_rad2}
    est = {"K": fit.K_, "T": fit.T_, "n3": fit.n3_}
    std = {"K": fit.K_std_, "T": fit.T_std_, "n3": fit.n3_std_}
    return {k: (est[k] / true[k] - 1, abs(est[k] - true[k]) / std[k]) for k in true}


@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_round_trip_accuracy_and_coverage(name):
    p = PARAM_SETS[name]
    inside, total = 0, 0
    for seed in range(5):
        log = nomoto_record(p, seed)
        for method in ("shooting", "ls") if seed < 2 else ("shooting",):
            fit = NomotoFit(method=method).fit(log)
            err = _errors(fit, p)
            assert abs(err["K"][0]) < 0.02 and abs(err["T"][0]) < 0.02, (method, seed, err)
            assert abs(err["n3"][0]) < 0.10, (method, seed, err)
            assert fit.n1_ == 1.0
            if method == "shooting":
                assert fit.success_, fit.message_
                inside += sum(e[1] <= 1.96 for e in err.values())
                total += 3
    assert inside >= 0.7 * total  # the reported 95 % intervals hold the truth in most trials


def test_round_trip_from_the_plant_with_rudder_servo():
    z = zigzag(NomotoPlant(), 20.0)
    log = log_from_result(z, heading_noise_rad=NOISE_RAD, seed=7, include_optional=False)
    for method in ("shooting", "ls"):
        err = _errors(NomotoFit(method=method).fit(log), PAPER_NOMOTO)
        assert abs(err["K"][0]) < 0.02 and abs(err["T"][0]) < 0.02 and abs(err["n3"][0]) < 0.1


def test_free_n1_finds_a_course_unstable_ship_and_fixed_n1_refuses_it():
    p = NomotoParams(T_s=10.0, K_per_s=0.15, n3_s2_per_rad2=400.0, n1=-1.0)
    log = nomoto_record(p, 0, rudder_deg=10.0)
    fit = NomotoFit(method="shooting", free_n1=True).fit(log)
    assert fit.n1_ == -1.0
    assert fit.K_ == pytest.approx(p.K_per_s, rel=0.02) and fit.T_ == pytest.approx(p.T_s, rel=0.02)
    with pytest.raises(ValueError, match="free_n1"):
        NomotoFit(method="ls").fit(log)


def test_estimator_api_and_plant():
    log = nomoto_record(PAPER_NOMOTO, 1)
    fit = NomotoFit(method="ls")
    with pytest.raises(ValueError, match="not fitted"):
        fit.predict(log)
    assert fit.fit(log) is fit
    params = fit.to_params()
    assert params.T_s == fit.T_ and params.K_per_s == fit.K_
    plant = fit.to_plant()
    from shipgnc.core.registry import make_controller
    from shipgnc.core.scenario import load_scenario
    from shipgnc.core.simulator import simulate
    sc = load_scenario("offset-start").replace(plant="nomoto")
    run = simulate(sc, make_controller("vf-smc", sc), plant=plant)
    assert run.success and run.metadata["plant"]["params"]["T_s"] == fit.T_
    again = zigzag(plant, 20.0)  # the identified plant runs the same test
    assert figures(again)["period_s"] == pytest.approx(figures(zigzag(NomotoPlant(), 20.0))["period_s"], rel=0.02)
    assert fit.score(log) > 0.999
    one = fit.heading_rms(log, one_step=True)
    assert one < 3 * NOISE_RAD and fit.heading_rms(log) < 3 * NOISE_RAD
    with pytest.raises(ValueError, match="method"):
        NomotoFit(method="svm").fit(log)
    with pytest.raises(ValueError, match="rudder"):
        NomotoFit().fit(TestLog(log.time_s, np.zeros(log.n), log.heading_rad))


@pytest.fixture(scope="module")
def tanker_logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("tanker")
    plant = AbkowitzPlant()
    paths = {}
    for name, kw, seed in (("zz20", dict(rudder_deg=20.0), 1), ("zz10", dict(rudder_deg=10.0), 2)):
        log = log_from_result(zigzag(plant, **kw), heading_noise_rad=NOISE_RAD, seed=seed)
        paths[name] = write_log(d / f"{name}.csv", log)
    return paths


def test_tanker_20_20_predicts_a_10_10_with_a_reported_rms(tanker_logs, capsys):
    assert main(["identify", "nomoto", str(tanker_logs["zz20"]), "--validate", str(tanker_logs["zz10"]),
                 "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    res = json.loads(out[0])
    from shipgnc.models.testlog import read_log
    train, valid = read_log(tanker_logs["zz20"]), read_log(tanker_logs["zz10"])
    fit = NomotoFit().fit(train)
    # every dimensional key carries its unit, and the numbers are the fit's (the old unit-less
    # keys are gone)
    assert not {"K", "T", "n3", "b0", "K_std", "T_std", "n3_std"} & set(res)
    assert res["K_per_s"] == pytest.approx(fit.K_, rel=1e-9) and res["T_s"] == pytest.approx(fit.T_, rel=1e-9)
    assert res["n3_s2_per_rad2"] == pytest.approx(fit.n3_, rel=1e-9, abs=1e-12)
    assert res["n3_s2_per_deg2"] == pytest.approx(fit.n3_ * (math.pi / 180) ** 2, rel=1e-9, abs=1e-15)
    assert res["K_std_per_s"] == pytest.approx(fit.K_std_, rel=1e-9) and res["K_std_per_s"] > 0
    assert res["T_s"] > 0 and res["K_per_s"] > 0  # a course-stable ship that turns to starboard
    assert res["validation_heading_rms_deg"] == pytest.approx(math.degrees(fit.heading_rms(valid)), rel=1e-6)
    # the fit explains the training test far better than a constant heading
    trivial = np.sqrt(np.mean((train.heading_rad - train.heading_rad[0]) ** 2))
    assert fit.train_rms_rad_ < 0.2 * trivial
    assert fit.heading_rms(valid, one_step=True) < 4 * NOISE_RAD


def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, tanker_logs, capsys):
    bad = tmp_path / "bad.csv"
    lines = tanker_logs["zz20"].read_text().splitlines()
    lines[40] = lines[40].replace(lines[40].split(",")[2], "nan", 1)
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    assert main(["identify", "nomoto", str(bad), "--json", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "line 41" in err and not out.exists()
    assert main(["identify", "nomoto", str(tanker_logs["zz20"]), "--method", "svm", "--out", str(out)]) == 2
    assert main(["manoeuvre", "zigzag", "--plant", "no-such-ship", "--out", str(out)]) == 2
    assert main(["manoeuvre", "zigzag", "--angle", "50", "--out", str(out)]) == 2
    assert not out.exists()


def test_cli_manoeuvre_writes_a_log_that_identify_reads(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["manoeuvre", "zigzag", "--plant", "nomoto", "--angle", "20", "--out", str(out),
                 "--noise-deg", "0.03", "--json", "--plot"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["n_reversals"] == 4 and res["first_overshoot_deg"] > 0
    log = out / "zigzag_nomoto_20-20.csv"
    assert {p.name for p in out.iterdir()} == {f"zigzag_nomoto_20-20.{e}" for e in ("csv", "json", "pdf", "png")}
    assert main(["manoeuvre", "turning", "--plant", "tanker-model", "--angle", "-35", "--duration", "60",
                 "--json"]) == 0
    turn = json.loads(capsys.readouterr().out)
    assert turn["steady_turning_rate_deg_s"] < 0 and turn["tactical_diameter_m"] > 0
    assert main(["identify", "nomoto", str(log), "--method", "ls", "--json", "--out", str(tmp_path / "f")]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["K_per_s"] == pytest.approx(PAPER_NOMOTO.K_per_s, rel=0.02)
    assert {p.suffix for p in (tmp_path / "f").iterdir()} == {".json", ".pdf", ".png", ".csv"}


# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def abkowitz_tests():
    plant = AbkowitzPlant()
    return [zigzag(plant, 20.0), zigzag(plant, 10.0), zigzag(plant, 20.0, first_side=-1),
            turning_circle(plant, 35.0, duration_s=100.0), turning_circle(plant, -20.0, duration_s=100.0)]


NOISE = {"u_mps": 1e-3, "v_mps": 1e-3, "r_rad_s": math.radians(0.01)}


def test_abkowitz_round_trip(abkowitz_tests):
    ref = AbkowitzPlant().coefficients
    clean = AbkowitzFit().fit([log_from_result(m) for m in abkowitz_tests])
    noisy_logs = [log_from_result(m, rate_noise_rad_s=NOISE["r_rad_s"], velocity_noise_mps=NOISE["u_mps"], seed=i)
                  for i, m in enumerate(abkowitz_tests)]
    noisy = AbkowitzFit().fit(noisy_logs)
    # identifiable at realistic noise: relative standard error below 20 %
    identifiable = [k for k in noisy.free_ if noisy.std_[k] < 0.2 * abs(getattr(ref, k))]
    assert len(identifiable) >= 8 and {"Nv", "Nr", "Ndelta", "N0"} <= set(identifiable)
    for k in identifiable:
        assert clean.estimates_[k] == pytest.approx(getattr(ref, k), rel=0.01), k
    z = np.array([(noisy.estimates_[k] - getattr(ref, k)) / noisy.std_[k] for k in noisy.free_])
    assert np.mean(np.abs(z) <= 1.96) >= 0.8 and np.all(np.abs(z) < 3.5)
    lo, hi = noisy.interval("Nr")
    assert lo < ref.Nr < hi


def test_abkowitz_identifiability_report(abkowitz_tests):
    logs = [log_from_result(m) for m in abkowitz_tests]
    fit = AbkowitzFit().fit(logs)
    rep = fit.identifiability(logs, labels=["zz20", "zz10", "zz20p", "tc35", "tc20p"], noise=NOISE)
    assert [r["test"] for r in rep] == ["zz20", "zz10", "zz20p", "tc35", "tc20p"]
    for r in rep:
        assert "Y0" in r["not_identifiable"]  # the propeller-race bias is tiny in every test
        assert r["rank"] <= r["n_free"] and r["condition"] > 1
    # a turning circle alone cannot separate the sway derivatives a zigzag determines
    assert "Yv" in rep[3]["not_identifiable"] and "Yv" not in rep[0]["not_identifiable"]
    with pytest.raises(ValueError, match="u_mps"):
        AbkowitzFit().fit([log_from_result(abkowitz_tests[0], include_optional=False)])
    with pytest.raises(ValueError, match="unknown coefficient"):
        AbkowitzFit(free=("Yv", "Yq")).fit(logs)


def test_cli_identify_abkowitz(tmp_path, abkowitz_tests, capsys):
    paths = [write_log(tmp_path / f"t{i}.csv", log_from_result(m, rate_noise_rad_s=NOISE["r_rad_s"],
                                                        velocity_noise_mps=1e-3, seed=i))
             for i, m in enumerate(abkowitz_tests[:2] + abkowitz_tests[3:4])]
    assert main(["identify", "abkowitz", *map(str, paths), "--free", "Nv,Nr,Ndelta,N0", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    ref = AbkowitzPlant().coefficients
    for k in ("Nv", "Nr", "Ndelta", "N0"):
        lo, hi = res["ci95"][k]
        assert hi - lo < 0.2 * abs(getattr(ref, k))
        assert abs(res["estimates"][k] - getattr(ref, k)) < 4 * res["std"][k]
    assert len(res["identifiability"]) == 3
    assert main(["identify", "abkowitz", str(paths[0]), "--free", "Nv,Nq"]) == 2


@pytest.mark.parametrize("speed", [0.0, -0.1])
def test_cli_identify_abkowitz_refuses_a_log_at_rest_naming_file_and_column(tmp_path, speed):
    """A log with u_mps <= 0 is refused up front (fuzz report F8): exit 2, one line naming the file
    and u_mps, no LAPACK noise; the library says the same."""
    from tests.hostile import check_invariant
    n = 40
    t = np.arange(n) * 0.1
    log = TestLog(time_s=t, rudder_rad=np.radians(20.0) * np.sign(np.sin(t)), heading_rad=0.01 * t,
                  yaw_rate_rad_s=np.full(n, 0.01), u_mps=np.full(n, speed), v_mps=np.zeros(n),
                  propeller_rps=np.zeros(n))
    path = write_log(tmp_path / "rest.csv", log)
    code, out, err = check_invariant(["identify", "abkowitz", str(path), "--json"], tmp_path, None, {})
    assert code == 2 and str(path) in err and "u_mps" in err and out == "", err
    with pytest.raises(ValueError, match="u_mps"):
        AbkowitzFit().fit([log])
