"""The linear-analysis report of ``shipgnc analyze`` and ``experiments/linear_analysis.py``.

:func:`analyze` linearises a registered plant at straight-ahead motion, linearises the heading SMC
of a registered controller (any cascade whose autopilot holds a
:class:`shipgnc.controllers.smc.HeadingSMC`), forms the heading loop and the guidance cascade, and
returns an :class:`AnalysisReport`; :func:`to_json`, :func:`to_markdown` and :func:`write_plots`
render it. Radians and SI inside; degrees and dB only in the rendered report.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


def heading_smc_of(controller, name: str):
    """The :class:`HeadingSMC` inside a controller, or ValueError naming ``--controller``."""
    from shipgnc.controllers.smc import HeadingSMC
    heading = getattr(getattr(controller, "autopilot", None), "heading", None)
    if not isinstance(heading, HeadingSMC):
        raise ValueError(f"--controller: {name!r} has no heading SMC to linearise "
                         "(expected a cascade whose autopilot.heading is a HeadingSMC)")
    return heading


@dataclass
class AnalysisReport:
    """Everything :func:`analyze` computed (see the module docstring)."""

    plant_name: str
    controller_name: str
    lin: object
    loop: object
    margins: object
    poles: np.ndarray
    rudder_rate_max_rad_s: float
    rudder_max_rad: float
    rudder_time_constant_s: float
    rate_limit_onset_rad: float
    rate_limit_df: tuple[float, float]
    delta_m: float | None
    guidance: list = field(default_factory=list)
    guidance_cascade_rate: float = math.nan
    guidance_kinematic_rate: float = math.nan
    zigzag: object = None


def analyze(plant_name: str = "tanker-model", controller_name: str = "vf-smc", speed_mps: float = 0.5,
            control_period_s: float = 0.1, simulate: bool = True) -> AnalysisReport:
    """Linear analysis of ``controller_name`` on ``plant_name`` at ``speed_mps`` (m/s).

    With ``simulate`` the nonlinear checks run too: the guidance decay rate from a 0.2 m offset
    and the least-squares Nomoto fit of a 0.5 deg zigzag (:mod:`shipgnc.research.analysis.zigzag_fit`).
    """
    from shipgnc.research.analysis.guidance import cascade, guidance_checks, kinematic_rate, predicted_rate
    from shipgnc.research.analysis.heading_loop import closed_loop_poles, heading_loop, margins, rate_limit_describing_function
    from shipgnc.research.analysis.linearise import linearise
    from shipgnc.core.registry import controller_names, make_controller, make_plant, plant_names
    if plant_name not in plant_names():
        raise ValueError(f"--plant: {plant_name!r} unknown; allowed: {', '.join(plant_names())}")
    if controller_name not in controller_names():
        raise ValueError(f"--controller: {controller_name!r} unknown; allowed: {', '.join(controller_names())}")
    plant = make_plant(plant_name)
    controller = make_controller(controller_name)
    smc = heading_smc_of(controller, controller_name)
    lin = linearise(plant, speed_mps)
    loop = heading_loop(lin.ss, smc, control_period_s)
    m = margins(loop)
    act = plant.actuators
    onset = act.rudder_rate_max_rad_s / m.crossover_rad_s if math.isfinite(m.crossover_rad_s) else math.nan
    df = (rate_limit_describing_function(act.rudder_max_rad, m.crossover_rad_s, act.rudder_time_constant_s,
                                         act.rudder_rate_max_rad_s)
          if math.isfinite(m.crossover_rad_s) else (math.nan, math.nan))
    guidance = getattr(controller, "guidance", None)
    delta_m = getattr(guidance, "delta_m", None)
    if delta_m is None and hasattr(guidance, "lookahead_at"):
        delta_m = float(guidance.lookahead_at(0.0))  # LOS: the look-ahead at y_e = 0
    report = AnalysisReport(plant_name, controller_name, lin, loop, m, closed_loop_poles(loop.open_loop),
                            act.rudder_rate_max_rad_s, act.rudder_max_rad, act.rudder_time_constant_s, onset, df,
                            delta_m)
    if delta_m is not None:
        report.guidance_kinematic_rate = kinematic_rate(speed_mps, delta_m)
        report.guidance_cascade_rate = predicted_rate(cascade(lin, smc, delta_m, speed_mps, control_period_s))
        if simulate:
            report.guidance = guidance_checks(plant, smc, deltas_m=(delta_m, 10.0 * delta_m))
    if simulate:
        from shipgnc.research.analysis.zigzag_fit import zigzag_fit
        report.zigzag = zigzag_fit(plant_name, speed_mps)
    return report


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def to_json(r: AnalysisReport) -> dict:
    """JSON-ready dict (infinite or undefined values become null)."""
    m, lin = r.margins, r.lin
    return {
        "plant": r.plant_name, "controller": r.controller_name, "speed_mps": lin.op.speed_mps,
        "rudder_trim_deg": math.degrees(lin.op.rudder_trim_rad),
        "nomoto_K_per_s": lin.nomoto1.K_per_s, "nomoto_T_s": lin.nomoto1.T_s,
        "nomoto_T1_s": _num(lin.nomoto2.T1_s), "nomoto_T2_s": _num(lin.nomoto2.T2_s), "nomoto_T3_s": lin.nomoto2.T3_s,
        "smc_gains": {"k_p": r.loop.gains.k_p, "k_d_s": r.loop.gains.k_d, "k_i_per_s": r.loop.gains.k_i},
        "closed_loop_poles_rad_s": [[float(p.real), float(p.imag)] for p in r.poles],
        "gain_margin_db": _num(m.gain_margin_db), "lower_gain_margin_db": _num(m.lower_gain_margin_db),
        "phase_crossover_rad_s": _num(m.phase_crossover_rad_s),
        "phase_margin_deg": _num(m.phase_margin_deg), "crossover_rad_s": _num(m.crossover_rad_s),
        "delay_margin_s": _num(m.delay_margin_s), "sensitivity_peak": _num(m.sensitivity_peak),
        "bandwidth_rad_s": _num(m.bandwidth_rad_s), "control_period_s": r.loop.control_period_s,
        "rate_limit_onset_deg": _num(math.degrees(r.rate_limit_onset_rad)),
        "rate_limit_df_gain_at_max_rudder": _num(r.rate_limit_df[0]),
        "rate_limit_df_phase_deg_at_max_rudder": _num(math.degrees(r.rate_limit_df[1])),
        "guidance_delta_m": r.delta_m,
        "guidance_rate_kinematic_per_s": _num(r.guidance_kinematic_rate),
        "guidance_rate_cascade_per_s": _num(r.guidance_cascade_rate),
        "zigzag_fit": None if r.zigzag is None else {
            "K_per_s": r.zigzag.first.K_per_s, "T_s": r.zigzag.first.T_s, "T1_s": _num(r.zigzag.second.T1_s),
            "T2_s": _num(r.zigzag.second.T2_s), "T3_s": r.zigzag.second.T3_s,
            "first_order_direct_K_per_s": r.zigzag.first_direct.K_per_s,
            "first_order_direct_T_s": r.zigzag.first_direct.T_s},
        "guidance_checks": [{"law": g.law, "delta_m": g.delta_m, "kinematic_rate_per_s": g.kinematic_rate,
                             "cascade_rate_per_s": g.cascade_rate, "simulated_rate_per_s": g.simulated_rate}
                            for g in r.guidance],
    }


def _fmt(x, spec=".3g", unit=""):
    """A number with its unit; +inf reads "infinite", -inf "none" (no lower limit), NaN "n/a"."""
    if x is None or math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "infinite" if x > 0 else "none"
    return f"{x:{spec}}{unit}"


def to_markdown(r: AnalysisReport) -> str:
    """The Markdown report."""
    j = to_json(r)
    from shipgnc.research.analysis.guidance import linear_range_m
    lin, m = r.lin, r.margins
    lines = [f"# Linear analysis: `{r.controller_name}` on `{r.plant_name}`", "",
             f"Operating point: straight ahead at U = {lin.op.speed_mps:g} m/s, shaft {lin.op.propeller_rps:.3f} rev/s, "
             f"rudder trim {j['rudder_trim_deg']:.3f} deg (residual {lin.op.residual:.1e}). "
             f"Steering states {', '.join(lin.states)}; largest neglected coupling {lin.neglected_coupling:.2e}.", "",
             "## Plant: Nomoto approximations of delta -> r", "",
             "| form | K (1/s) | T (s) | T1 (s) | T2 (s) | T3 (s) |", "|---|---|---|---|---|---|",
             f"| linear, first order | {lin.nomoto1.K_per_s:.4g} | {lin.nomoto1.T_s:.4g} | | | |",
             f"| linear, second order | {lin.nomoto2.K_per_s:.4g} | | {_fmt(lin.nomoto2.T1_s, '.4g')} | "
             f"{_fmt(lin.nomoto2.T2_s, '.4g')} | {lin.nomoto2.T3_s:.4g} |", ""]
    if r.zigzag is not None:
        z = r.zigzag
        lines.pop()  # same table
        lines += [f"| LS fit of a 0.5 deg zigzag (2nd-order ODE) | {z.first.K_per_s:.4g} | {z.first.T_s:.4g} | "
                  f"{_fmt(z.second.T1_s, '.4g')} | {_fmt(z.second.T2_s, '.4g')} | {z.second.T3_s:.4g} |",
                  f"| LS fit, first-order ODE | {z.first_direct.K_per_s:.4g} | {z.first_direct.T_s:.4g} | | | |", "",
                  f"Zigzag: nonlinear plant, |r| <= {z.max_rate_rad_s:.2g} rad/s; rudder effectiveness K/T: "
                  f"linear {lin.nomoto1.K_per_s / lin.nomoto1.T_s:.4g}, fitted {z.rudder_effectiveness_direct:.4g} 1/s^2.", ""]
    complex_poles = math.isnan(lin.nomoto2.T1_s)
    if complex_poles:
        lines += ["T1, T2 n/a: the linear sway-yaw poles are complex (an oscillatory mode, no real time "
                  "constants); the first-order form is the expansion at s = 0.", ""]
    if lin.nomoto1.T_s < 0:
        pole = "" if complex_poles else f" (pole at {-1.0 / lin.nomoto2.T1_s:+.4f} 1/s)"
        lines += [f"T < 0: course-unstable hull{pole}; "
                  f"as eq. (7) with n1 = -1: K' = {-lin.nomoto1.K_per_s:.4g} 1/s, T' = {-lin.nomoto1.T_s:.4g} s.", ""]
    g = r.loop.gains
    lines += ["## Heading loop (SMC inside its boundary layer)", "",
              f"delta_c = -(k_p e + k_d r + k_i int e) with k_p = {g.k_p:.4g}, k_d = {g.k_d:.4g} s, "
              f"k_i = {g.k_i:.4g} 1/s; rudder servo 1/(1 + {r.rudder_time_constant_s:.3g} s); "
              f"ZOH delay h/2 = {r.loop.control_period_s / 2:g} s (Pade 2).", "",
              "| quantity | value |", "|---|---|",
              f"| gain margin | {_fmt(m.gain_margin_db, '.2f', ' dB')} (phase crossover {_fmt(m.phase_crossover_rad_s, '.3g', ' rad/s')}) |",
              f"| lower gain margin | {_fmt(m.lower_gain_margin_db, '.2f', ' dB')} |",
              f"| phase margin | {_fmt(m.phase_margin_deg, '.1f', ' deg')} at crossover {_fmt(m.crossover_rad_s, '.3g', ' rad/s')} |",
              f"| delay margin (beyond h/2) | {_fmt(m.delay_margin_s, '.3g', ' s')} |",
              f"| sensitivity peak Ms | {_fmt(m.sensitivity_peak, '.3f')} at {_fmt(m.sensitivity_peak_rad_s, '.3g', ' rad/s')} |",
              f"| bandwidth psi_d -> psi (-3 dB) | {_fmt(m.bandwidth_rad_s, '.3g', ' rad/s')} |", "",
              "Closed-loop poles (1/s): " + ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in r.poles), "",
              f"Rudder rate limit {math.degrees(r.rudder_rate_max_rad_s):.1f} deg/s (describing-function remark): at the "
              f"crossover a sinusoidal rudder is rate-limited above A* = R/w_c = {_fmt(j['rate_limit_onset_deg'], '.1f', ' deg')}"
              f"; at the {math.degrees(r.rudder_max_rad):.0f} deg saturation the rate-limited servo's describing function "
              f"has gain {_fmt(j['rate_limit_df_gain_at_max_rudder'], '.3f')} and phase "
              f"{_fmt(j['rate_limit_df_phase_deg_at_max_rudder'], '.1f', ' deg')} (against a phase margin of "
              f"{_fmt(m.phase_margin_deg, '.1f', ' deg')}).", ""]
    if r.delta_m is not None:
        lines += ["## Guidance loop (eq. 13 near y_e = 0)", "",
                  f"Delta = {r.delta_m:g} m: kinematic rate U/Delta = {r.guidance_kinematic_rate:.4g} 1/s; "
                  f"slowest pole of the guidance + heading cascade {r.guidance_cascade_rate:.4g} 1/s. "
                  f"The vector field's local rate (U/Delta)(|y_e|/Delta)^(0.4|y_e|) is within 10 % of U/Delta only for "
                  f"|y_e| < {linear_range_m(r.delta_m):.3g} m (LOS: {linear_range_m(r.delta_m, 0.0):.3g} m).", ""]
        if r.guidance:
            lines += ["| law | Delta (m) | U/Delta (1/s) | cascade (1/s) | simulated (1/s) | sim/(U/Delta) - 1 | sim/cascade - 1 |",
                      "|---|---|---|---|---|---|---|"]
            lines += [f"| {c.law} | {c.delta_m:g} | {c.kinematic_rate:.4g} | {c.cascade_rate:.4g} | {c.simulated_rate:.4g} | "
                      f"{100 * c.kinematic_error:+.1f} % | {100 * c.cascade_error:+.1f} % |" for c in r.guidance]
            lines += ["", "Simulated: nonlinear plant and controller from a 0.2 m offset, decay rate of |y_e| fitted "
                      "over the last 40 % of 400 s."]
    return "\n".join(lines) + "\n"


def write_plots(r: AnalysisReport, out_dir) -> list[Path]:
    """Bode and Nyquist diagrams (PDF + PNG + CSV) into ``out_dir``."""
    from shipgnc.research.analysis.heading_loop import plot_bode, plot_nyquist
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{r.plant_name}_{r.controller_name}"
    what = f"heading loop L of {r.controller_name} on plant {r.plant_name}"
    return (plot_bode(r.loop, r.margins, out / f"bode_{stem}", title=f"Bode: {what}")
            + plot_nyquist(r.loop, r.margins, out / f"nyquist_{stem}", title=f"Nyquist: {what}"))
