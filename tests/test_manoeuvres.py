"""Manoeuvres on any plant: the rudder logic, the ITTC figures and their physics."""
import math

import numpy as np
import pytest

from shipgnc.models.abkowitz import AbkowitzPlant
from shipgnc.controllers.manoeuvres import figures, pull_out, turning_circle, zigzag
from shipgnc.models.nomoto import NomotoParams, NomotoPlant
from shipgnc.models.testlog import log_from_result, parse_log


@pytest.fixture(scope="module")
def nomoto_zz():
    return zigzag(NomotoPlant(), 20.0)


def test_zigzag_reverses_the_rudder_when_the_heading_passes_b(nomoto_zz):
    z = nomoto_zz
    dpsi = z.observed["psi"] - z.observed["psi"][0]
    dc = z.commands[:-1, 0]
    switches = np.flatnonzero(np.diff(np.sign(dc)) != 0) + 1
    assert switches.size == 4
    b = math.radians(20.0)
    for j, k in enumerate(switches):
        side = 1.0 if j % 2 == 0 else -1.0  # starboard first: +b first
        assert side * dpsi[k] >= b > side * dpsi[k - 1]
    # first overshoot = excursion beyond b between the first and second reversal
    seg = dpsi[switches[0]:switches[1] + 1]
    assert figures(z)["first_overshoot_rad"] == pytest.approx(seg.max() - b)
    assert figures(z)["second_overshoot_rad"] == pytest.approx(-dpsi[switches[1]:switches[2] + 1].min() - b)
    assert figures(z)["period_s"] == pytest.approx(z.time[switches[2]] - z.time[switches[0]])


def test_rudder_rate_limit_and_mirror_symmetry(nomoto_zz):
    plant = NomotoPlant()
    rate = np.abs(np.diff(nomoto_zz.observed["delta"])) / 0.1
    assert rate.max() <= plant.actuators.rudder_rate_max_rad_s * (1 + 1e-6)
    assert rate.max() > 0.9 * plant.actuators.rudder_rate_max_rad_s  # the limit is active
    port = zigzag(plant, 20.0, first_side=-1)
    for key in ("first_overshoot_rad", "second_overshoot_rad", "period_s"):
        assert figures(port)[key] == pytest.approx(figures(nomoto_zz)[key], rel=1e-6)


def test_larger_time_constant_overshoots_more():
    slow = zigzag(NomotoPlant(params=NomotoParams(T_s=20.0, K_per_s=0.1129)), 10.0)
    fast = zigzag(NomotoPlant(params=NomotoParams(T_s=5.0, K_per_s=0.1129)), 10.0)
    assert figures(slow)["first_overshoot_rad"] > 1.5 * figures(fast)["first_overshoot_rad"] > 0


def test_turning_circle_of_nomoto_matches_the_steady_rate():
    params = NomotoParams(T_s=7.7515, K_per_s=0.1129, n3_s2_per_rad2=219.6)
    tc = turning_circle(NomotoPlant(params=params), 20.0)
    r_ss = params.steady_rate(math.radians(20.0))
    f = figures(tc)
    assert f["steady_turning_rate_rad_s"] == pytest.approx(r_ss, rel=1e-3)
    assert f["steady_turning_diameter_m"] == pytest.approx(2 * 0.5 / r_ss, rel=1e-3)
    # no sway: after 180 deg the ship is one steady diameter across (within the transient)
    assert f["tactical_diameter_m"] == pytest.approx(f["steady_turning_diameter_m"], rel=0.1)
    assert 0 < f["transfer_m"] < f["tactical_diameter_m"] and f["advance_m"] > f["transfer_m"]


def test_any_plant_tanker_model_turns_and_pulls_out():
    plant = AbkowitzPlant()
    stbd, port = turning_circle(plant, 35.0, duration_s=80.0), turning_circle(plant, -35.0, duration_s=80.0)
    assert figures(stbd)["steady_turning_rate_rad_s"] > 0 > figures(port)["steady_turning_rate_rad_s"]
    assert figures(stbd)["steady_speed_mps"] < 0.5  # speed loss in the turn
    assert np.all(np.isfinite([figures(stbd)[k] for k in ("advance_m", "transfer_m", "tactical_diameter_m")]))
    po = pull_out(plant, 20.0, turn_s=60.0, release_s=60.0)
    stable = pull_out(NomotoPlant(), 20.0, turn_s=60.0, release_s=60.0)
    assert abs(figures(stable)["residual_rate_rad_s"]) < 1e-3 * abs(figures(stable)["steady_turning_rate_rad_s"])
    # the course-unstable tanker keeps turning after the rudder is centred
    assert abs(figures(po)["residual_rate_rad_s"]) > 100 * abs(figures(stable)["residual_rate_rad_s"])
    assert figures(po)["decay_time_s"] > figures(stable)["decay_time_s"]


def test_a_slow_full_scale_zigzag_runs_to_its_reversals():
    """The 325 m esso-osaka-mss at 0.6 m/s (L/U = 542 s) needs about 3 100 s for its 20/20
    zigzag: the automatic record scales with L/U (it stopped at 2 000 s). Within the sample
    limit it says which limit it met."""
    from shipgnc.controllers.manoeuvres import MAX_SAMPLES
    from shipgnc.core.registry import make_plant
    plant = make_plant("esso-osaka-mss")
    res = zigzag(plant, 20.0, speed_mps=0.6, dt_s=1.0)
    assert 2000.0 < res.time[-1] < MAX_SAMPLES * 1.0
    assert res.metadata["manoeuvre"]["figures"]["n_reversals"] == 4
    with pytest.raises(ValueError, match=f"{MAX_SAMPLES} samples of dt_s = 0.01 s"):
        zigzag(plant, 20.0, speed_mps=0.6, dt_s=0.01)


def test_bad_settings_raise_value_error_naming_the_field():
    plant = NomotoPlant()
    with pytest.raises(ValueError, match="rudder_deg"):
        zigzag(plant, 40.0)
    with pytest.raises(ValueError, match="heading_deg"):
        zigzag(plant, 20.0, -5.0)
    with pytest.raises(ValueError, match="speed_mps"):
        turning_circle(plant, 20.0, speed_mps=0.0)
    with pytest.raises(ValueError, match="rudder_deg"):
        turning_circle(plant, 0.0)


def test_log_of_a_manoeuvre_reads_back(nomoto_zz):
    log = log_from_result(nomoto_zz)
    back = parse_log(log.to_csv_text())
    np.testing.assert_allclose(back.heading_rad, nomoto_zz.observed["psi"], atol=1e-9)
    # rudder row k = mean over [t_k, t_k+1]: its ZOH integral is the true rudder integral
    true = np.trapezoid(nomoto_zz.observed["delta"], nomoto_zz.time)
    assert np.sum(back.rudder_rad[:-1] * np.diff(back.time_s)) == pytest.approx(true, rel=1e-9)


@pytest.mark.parametrize("argv, message", [
    (["zigzag", "--heading-angle=-1"], "--heading-angle: expected a value in (0, 90] deg, got -1.0"),
    (["zigzag", "--heading-angle=0"], "--heading-angle: expected a value in (0, 90] deg, got 0.0"),
    (["zigzag", "--heading-angle=nan"], "--heading-angle: expected a value in (0, 90] deg, got nan"),
    (["zigzag", "--angle", "0"], "--angle: expected a value in (0, 35] deg for a zigzag"),
    (["zigzag", "--angle", "-10"], "--angle: expected a value in (0, 35] deg for a zigzag"),
    (["turning", "--angle", "0"], "--angle: expected a non-zero value in [-35, 35] deg"),
    (["pullout", "--angle", "50"], "--angle: expected a non-zero value in [-35, 35] deg"),
])
def test_cli_angles_refused_by_option_with_the_range_the_tests_accept(tmp_path, argv, message):
    """The advertised range and the check agree, and the option is named (fuzz report F9)."""
    from tests.hostile import check_invariant
    out = tmp_path / "out"
    code, stdout, err = check_invariant(["manoeuvre", *argv, "--out", str(out), "--json"], tmp_path, out, {})
    assert code == 2 and message in err and stdout == "", err
    assert not out.exists()
