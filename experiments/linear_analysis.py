"""Linear analysis (issue 6): heading-loop poles and margins, Bode/Nyquist, guidance rate, robustness.

Not a figure of the paper: the linear picture around straight-ahead motion that complements its
GES/USGES proofs. Writes ``linear_analysis.md`` (the ``shipgnc analyze`` report for the
``tanker-model`` and ``nomoto`` plants plus the robustness summary), Bode and Nyquist diagrams of
both heading loops, and ``robustness_KT`` (phase margin over plant K, T of +-50 % around the SMC's
design model with the nonlinear outcome marked, and the n3 sweep), each with its CSV.
Run with ``python -m experiments.linear_analysis [--quick] [--out DIR]``.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

PLANTS = ("tanker-model", "nomoto")


def run(out_dir: Path, quick: bool = False) -> list[Path]:
    """Write the report, Bode/Nyquist diagrams and the robustness figure into ``out_dir``."""
    from research.analysis import robustness
    from research.analysis.report import analyze, to_markdown, write_plots
    from research.result import atomic_write_text
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    sections = []
    for name in PLANTS[:1] if quick else PLANTS:
        report = analyze(name, "vf-smc", simulate_guidance=not quick)
        sections.append(to_markdown(report))
        paths += write_plots(report, out)
    scales = np.linspace(0.5, 1.5, 3 if quick else 9)
    n3_scales = (0.0, 1.0, 4.0) if quick else (0.0, 0.5, 1.0, 2.0, 4.0)
    kt, n3 = robustness.sweep(scales, n3_scales, backend="sequential" if quick else "processes",
                              workers=None if quick else 2)
    stem = out / "robustness_KT"
    paths += robustness.plot(kt, n3, stem)
    for frame, suffix in ((kt, ""), (n3, "_n3")):
        csv = out / f"robustness_KT{suffix}.csv"
        atomic_write_text(csv, frame.to_csv(index=False, float_format="%.6g"))
        paths.append(csv)
    sections.append(robustness_markdown(kt, n3))
    md = out / "linear_analysis.md"
    atomic_write_text(md, "\n".join(sections))
    paths.append(md)
    return paths


def robustness_markdown(kt, n3) -> str:
    """Summary of the robustness sweep."""
    from research.analysis.robustness import positive_margins
    ok = positive_margins(kt)
    conv = kt["converged"].to_numpy(bool)
    lines = ["# Robustness of the fixed SMC design (nomoto plant, K and T scaled)", "",
             f"Grid: K/K_design and T/T_design in [{kt['K_scale'].min():g}, {kt['K_scale'].max():g}], "
             f"{len(kt)} plants. Positive gain, phase and delay margins: {int(ok.sum())}/{len(kt)}; "
             f"nonlinear run (offset-start, 5 m, 200 s) converges to 0.05 m: {int(conv.sum())}/{len(kt)}.", "",
             "| quantity | min | max |", "|---|---|---|"]
    for col, unit in (("gain_margin_db", "dB"), ("phase_margin_deg", "deg"), ("delay_margin_s", "s"),
                      ("convergence_time_s", "s")):
        v = kt[col].to_numpy(float)
        lines.append(f"| {col} ({unit}) | {np.nanmin(v):.3g} | {np.nanmax(v):.3g} |")
    lines += ["", "n3 (does not enter the linear model at r = 0):", "",
              n3.to_markdown(index=False, floatfmt=".4g"), ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.linear_analysis")
    parser.add_argument("--out", default="paper_figs")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    for p in run(Path(args.out), quick=args.quick):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
