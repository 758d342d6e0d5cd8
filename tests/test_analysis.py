"""Linear analysis: linearisation, the linearised SMC, margins checked in the time domain,
guidance decay rate against the nonlinear simulation, Nomoto K/T against least squares, CLI."""
import json
import math

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla

from shipgnc.controllers.smc import HeadingSMC
from shipgnc.models.nomoto import PAPER_NOMOTO
from shipgnc.research.analysis.guidance import (cascade, fitted_decay_rate, kinematic_rate, linear_range_m,
                                        predicted_rate, simulate_offset)
from shipgnc.research.analysis.heading_loop import (closed_loop_poles, gain_margins, heading_loop, linear_smc_gains,
                                            margins)
from shipgnc.research.analysis.linearise import linearise, nomoto_from_transfer_function, operating_point
from shipgnc.research.analysis.zigzag_fit import zigzag_fit
from shipgnc.research.cli import main
from shipgnc.core.registry import make_plant


@pytest.fixture(scope="module")
def nomoto_lin():
    return linearise(make_plant("nomoto"))


@pytest.fixture(scope="module")
def tanker_lin():
    return linearise(make_plant("tanker-model"))


def nomoto_ss(K, T):
    """K / (s (1 + T s)) from the rudder angle to psi (no servo): states (r, psi)."""
    return ct.ss([[-1.0 / T, 0.0], [1.0, 0.0]], [[K / T], [0.0]], [[0.0, 1.0], [1.0, 0.0]], [[0.0], [0.0]])


# --- the linear SMC ------------------------------------------------------------------------------

def test_linear_gains_reproduce_heading_smc_inside_boundary_layer():
    smc = HeadingSMC()
    smc.reset(0.1, math.radians(35))
    g = linear_smc_gains(smc)
    psi, r, psi_d = 0.02, -0.003, 0.0
    d0, info = smc(psi, r, psi_d)
    assert abs(info["s"]) < smc.phi  # inside the boundary layer
    # the cubic term adds n3 r^2 sigma / K, second order in r: the only departure from linear
    n3_term = PAPER_NOMOTO.n3_s2_per_rad2 * r * r * (-2 * smc.lam * psi) / PAPER_NOMOTO.K_per_s
    assert d0 == pytest.approx(-(g.k_p * psi + g.k_d * r) + n3_term, rel=1e-9)
    assert abs(n3_term) < 0.01 * abs(d0)
    # second call carries the integral z = psi * dt; r = 0 removes the n3 r^2 term exactly
    d1, _ = smc(psi, 0.0, psi_d)
    assert d1 == pytest.approx(-(g.k_p * psi + g.k_i * psi * 0.1), rel=1e-9)


@pytest.mark.parametrize("k_plant_scale, t_plant_scale", [(1.0, 1.0), (0.6, 1.4)])
def test_closed_loop_poles_equal_hand_characteristic_polynomial(k_plant_scale, t_plant_scale):
    smc = HeadingSMC()
    K0, T0, lam = PAPER_NOMOTO.K_per_s, PAPER_NOMOTO.T_s, 0.1
    kg = 0.4 + 1.0 / 0.5  # K_d + eta / phi
    # delta = -(kp psi + kd r + ki z), by hand from eq. (10) with r_d = 0
    kp = (lam ** 2 * T0 + 2 * lam * (1 + kg)) / K0
    kd = (2 * lam * T0 + kg) / K0
    ki = lam ** 2 * (1 + kg) / K0
    K, T = K0 * k_plant_scale, T0 * t_plant_scale
    # s^2 (1 + T s) + K (kd s^2 + kp s + ki) = 0
    hand = np.roots([T, 1 + K * kd, K * kp, K * ki])
    loop = heading_loop(nomoto_ss(K, T), smc, control_period_s=0.0)
    ours = closed_loop_poles(loop.open_loop)
    pc = ct.feedback(loop.open_loop, 1).poles()
    key = lambda p: (round(p.real, 9), round(p.imag, 9))  # noqa: E731
    for poles in (ours, pc):
        assert np.allclose(sorted(poles, key=key), sorted(hand, key=key), atol=1e-9)
    if k_plant_scale == 1.0 and t_plant_scale == 1.0:
        # design plant: (s + lam)^2 (T s + 1 + K_g) -- the double pole of eq. (8)
        assert np.allclose(sorted(hand.real), sorted([-lam, -lam, -(1 + kg) / T0]), atol=1e-6)


# --- margins: frequency domain against time domain ---------------------------------------------------

def simulate_loop(lin, smc, gain=1.0, delay_s=0.05, dt=0.01, duration_s=100.0):
    """Exact-delay, exact-ZOH fixed-step simulation of the linear loop (independent of the
    frequency-domain code): plant + integrator discretised with expm, command delayed by a FIFO."""
    g = linear_smc_gains(smc)
    a, b, c = (np.asarray(m, dtype=float) for m in (lin.ss.A, lin.ss.B, lin.ss.C))
    n = a.shape[0]
    aa = np.zeros((n + 1, n + 1))
    aa[:n, :n] = a
    aa[n, :n] = c[0]  # z_dot = psi
    ba = np.vstack([b, [[0.0]]])
    big = sla.expm(np.block([[aa, ba], [np.zeros((1, n + 2))]]) * dt)
    ad, bd = big[:n + 1, :n + 1], big[:n + 1, n + 1]
    k = np.hstack([g.k_p * c[0] + g.k_d * c[1], [g.k_i]])
    nd = int(round(delay_s / dt))
    fifo = np.zeros(nd + 1)
    x = np.zeros(n + 1)
    x[lin.states.index("psi")] = 0.01
    steps = int(duration_s / dt)
    psi = np.empty(steps)
    for j in range(steps):
        fifo[j % (nd + 1)] = -gain * float(k @ x)
        u = fifo[(j - nd) % (nd + 1)] if j >= nd else 0.0
        x = ad @ x + bd * u
        psi[j] = x[lin.states.index("psi")]
    return psi


def growth(psi):
    """Peak |psi| over the last fifth of the run over the peak in the fifth before it."""
    n = psi.size
    return np.max(np.abs(psi[int(0.8 * n):])) / np.max(np.abs(psi[int(0.6 * n):int(0.8 * n)]))


@pytest.mark.parametrize("plant_name", ["nomoto", "tanker-model"])
def test_gain_and_delay_margins_agree_with_time_domain(plant_name, nomoto_lin, tanker_lin):
    lin = nomoto_lin if plant_name == "nomoto" else tanker_lin
    smc = HeadingSMC()
    m = margins(heading_loop(lin.ss, smc, control_period_s=0.1))
    assert m.gain_margin_db > 0 and m.phase_margin_deg > 0 and m.delay_margin_s > 0
    k_gm = 10 ** (m.gain_margin_db / 20)
    h2 = 0.05  # the ZOH delay h/2 that the loop carries as a Pade approximation
    assert growth(simulate_loop(lin, smc, 0.9 * k_gm, h2, dt=0.002, duration_s=80)) < 1.0
    assert growth(simulate_loop(lin, smc, 1.1 * k_gm, h2, dt=0.002, duration_s=80)) > 2.0
    assert growth(simulate_loop(lin, smc, 1.0, h2 + 0.9 * m.delay_margin_s, duration_s=400)) < 1.0
    assert growth(simulate_loop(lin, smc, 1.0, h2 + 1.1 * m.delay_margin_s, duration_s=400)) > 2.0


def test_course_unstable_tanker_has_a_lower_gain_margin(tanker_lin):
    smc = HeadingSMC()
    loop = heading_loop(tanker_lin.ss, smc, 0.1)
    lower, upper = gain_margins(loop.open_loop)
    assert 0.0 < lower < 1.0 < upper
    assert growth(simulate_loop(tanker_lin, smc, 1.25 * lower, duration_s=1500)) < 1.0
    assert growth(simulate_loop(tanker_lin, smc, 0.8 * lower, duration_s=1500)) > 1.0


def test_margins_match_python_control_and_sensitivity(nomoto_lin):
    loop = heading_loop(nomoto_lin.ss, HeadingSMC(), 0.1)
    m = margins(loop)
    gm, pm, sm, wpc, wgc, _ = ct.stability_margins(loop.open_loop)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(gm), rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert m.crossover_rad_s == pytest.approx(wgc, rel=1e-6)
    assert m.sensitivity_peak == pytest.approx(1 / sm, rel=1e-3)
    assert m.delay_margin_s == pytest.approx(math.radians(pm) / wgc, rel=1e-6)
    # reference bandwidth below the crossover: psi_d enters through k_p, k_i only
    assert 0 < m.bandwidth_rad_s < m.crossover_rad_s


# --- linearisation and Nomoto forms ---------------------------------------------------------------------

def test_nomoto_plant_linearises_to_its_parameters(nomoto_lin):
    assert nomoto_lin.nomoto1.K_per_s == pytest.approx(PAPER_NOMOTO.K_per_s, rel=1e-9)
    assert nomoto_lin.nomoto1.T_s == pytest.approx(PAPER_NOMOTO.T_s, rel=1e-9)
    # the servo pole 1/T_delta sits in the state-space model
    assert np.any(np.isclose(np.linalg.eigvals(nomoto_lin.ss.A), -10.0))


@pytest.mark.parametrize("plant_name", ["nomoto", "tanker-model"])
def test_jacobians_match_finite_differences(plant_name):
    plant = make_plant(plant_name)
    op = operating_point(plant, 0.5)
    a, b = plant.jacobians(op.x, op.u)
    eps = 1e-6
    for j in range(plant.nx):
        dx = np.zeros(plant.nx)
        dx[j] = eps
        fd = (plant.derivatives(0, op.x + dx, op.u) - plant.derivatives(0, op.x - dx, op.u)) / (2 * eps)
        assert np.allclose(a[:, j], fd, rtol=1e-5, atol=1e-8)
    du = np.array([eps, 0.0])
    fd = (plant.derivatives(0, op.x, op.u + du) - plant.derivatives(0, op.x, op.u - du)) / (2 * eps)
    assert np.allclose(b[:, 0], fd, rtol=1e-5, atol=1e-8)


def test_second_order_nomoto_round_trip():
    K, T1, T2, T3 = -2.0, -100.0, 1.5, 4.0
    tf = ct.tf([K * T3, K], np.polymul([T1, 1.0], [T2, 1.0]))
    first, second = nomoto_from_transfer_function(tf)
    assert (second.K_per_s, second.T1_s, second.T2_s, second.T3_s) == pytest.approx((K, T1, T2, T3), rel=1e-9)
    assert first.T_s == pytest.approx(T1 + T2 - T3, rel=1e-9)


def test_complex_poles_keep_the_first_order_form():
    """r/delta = K (1 + T3 s) / (1 + 2 s + 5 s^2): poles -0.2 +- 0.4j, no real T1, T2. The
    first-order form is the expansion at s = 0: T = 2 - T3 (by hand). Before, this raised, and
    `analyze` on esso-osaka-mss below about 2.5 m/s exited 2 (found by fuzzing the CLI)."""
    K, T3 = 0.5, 0.75
    first, second = nomoto_from_transfer_function(ct.tf([K * T3, K], [5.0, 2.0, 1.0]))
    assert first.K_per_s == pytest.approx(K, rel=1e-12) and first.T_s == pytest.approx(1.25, rel=1e-12)
    assert math.isnan(second.T1_s) and math.isnan(second.T2_s)
    assert (second.K_per_s, second.T3_s) == pytest.approx((K, T3), rel=1e-12)


def test_analyze_a_full_scale_ship_with_an_oscillatory_sway_yaw_mode(capsys):
    import json

    from shipgnc.research.cli import main
    assert main(["analyze", "--plant", "esso-osaka-mss", "--controller", "vf-smc", "--speed", "2.0", "--json",
                 "--no-simulation"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["nomoto_T1_s"] is None and out["nomoto_T2_s"] is None and out["nomoto_T_s"] > 0


def test_tanker_trim_is_an_equilibrium(tanker_lin):
    op = tanker_lin.op
    assert op.residual < 1e-10 and abs(op.rudder_trim_rad) < math.radians(5)
    plant = make_plant("tanker-model")
    again = operating_point(plant, 0.5)
    assert np.allclose(again.x, op.x)


def test_tanker_linear_nomoto_consistent_with_least_squares(tanker_lin):
    fit = zigzag_fit("tanker-model", 0.5, math.radians(0.5), 150.0)
    assert fit.max_rate_rad_s < 0.01  # small-signal record
    lin1, lin2 = tanker_lin.nomoto1, tanker_lin.nomoto2
    assert lin1.K_per_s < 0 and lin1.T_s < 0  # course unstable
    first, second = fit.first, fit.second
    assert np.sign(first.K_per_s) == np.sign(lin1.K_per_s) and np.sign(first.T_s) == np.sign(lin1.T_s)
    assert 0.5 < first.K_per_s / lin1.K_per_s < 2.0 and 0.5 < first.T_s / lin1.T_s < 2.0
    assert second.T2_s == pytest.approx(lin2.T2_s, rel=0.3) and second.T3_s == pytest.approx(lin2.T3_s, rel=0.3)
    # a first-order fit of the same record: its rudder effectiveness K/T agrees
    assert fit.rudder_effectiveness_direct == pytest.approx(lin1.K_per_s / lin1.T_s, rel=0.25)


def test_least_squares_recovers_the_nomoto_plant(nomoto_lin):
    fit = zigzag_fit("nomoto", 0.5, math.radians(0.5), 150.0)
    assert fit.first_direct.K_per_s == pytest.approx(nomoto_lin.nomoto1.K_per_s, rel=0.02)
    assert fit.first_direct.T_s == pytest.approx(nomoto_lin.nomoto1.T_s, rel=0.02)


# --- guidance ---------------------------------------------------------------------------------------

def test_guidance_rate_matches_simulated_decay(nomoto_lin):
    smc = HeadingSMC()
    # default Delta: the cascade's slowest pole, for LOS and for the paper's vector field
    delta_m = 8.0
    pred = predicted_rate(cascade(nomoto_lin, smc, delta_m))
    assert pred < 0.9 * kinematic_rate(0.5, delta_m)  # the heading loop is not infinitely fast
    for law in ("LOS", "vector field"):
        res = simulate_offset("nomoto", 0.2, delta_m, law, duration_s=300.0)
        assert res.success
        sim = fitted_decay_rate(res.time, res.cross_track_m, (180.0, 300.0))
        assert sim == pytest.approx(pred, rel=0.10)
    # large Delta (guidance 10x slower than the heading loop): U/Delta itself, LOS
    delta_m = 60.0
    res = simulate_offset("nomoto", 0.2, delta_m, "LOS", duration_s=300.0)
    sim = fitted_decay_rate(res.time, res.cross_track_m, (100.0, 300.0))
    assert sim == pytest.approx(kinematic_rate(0.5, delta_m), rel=0.10)


def test_vector_field_linear_range_is_narrow():
    # LOS stays near U/Delta for offsets of the order of Delta; the vector field only very near 0
    assert linear_range_m(8.0, 0.0) > 1.0
    assert linear_range_m(8.0, 0.4) < 0.1


# --- CLI ---------------------------------------------------------------------------------------------

def test_analyze_json_cli(tmp_path, capsys):
    assert main(["analyze", "--plant", "nomoto", "--json", "--no-simulation", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    data = json.loads(out)
    poles = np.array(data["closed_loop_poles_rad_s"])
    assert poles.shape[1] == 2 and np.all(poles[:, 0] < 0)
    assert data["phase_margin_deg"] > 30 and data["sensitivity_peak"] < 2
    # the margins are mutually consistent: a delay tau turns the phase at crossover by tau w_c,
    # and |1 + L| >= 1/Ms everywhere bounds the phase margin below by 2 asin(1 / (2 Ms))
    pm_rad = math.radians(data["phase_margin_deg"])
    assert data["delay_margin_s"] == pytest.approx(pm_rad / data["crossover_rad_s"], rel=1e-6)
    assert pm_rad >= 2 * math.asin(1 / (2 * data["sensitivity_peak"])) - 1e-9
    assert (tmp_path / "bode_nomoto_vf-smc.png").is_file() and (tmp_path / "nyquist_nomoto_vf-smc.csv").is_file()


def test_analyze_markdown_and_bad_input(tmp_path, capsys):
    assert main(["analyze", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# Linear analysis") and "course-unstable" in out and "delay margin" in out
    assert "LS fit of a 0.5 deg zigzag" in out and "| LOS |" in out
    assert main(["analyze", "--plant", "nope", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--plant" in err and "tanker-model" in err
    assert main(["analyze", "--speed", "-1", "--out", str(tmp_path / "x")]) == 2
    assert "--speed" in capsys.readouterr().err
