"""``shipgnc identify nomoto TRAIN.csv [--validate OTHER.csv] [--method NAME] [--free-n1] [--json] [--out DIR]``
and ``shipgnc identify abkowitz LOG [LOG ...] [--free A,B,...] [--json]``.

Estimates K, T, n3 (n1) and b0 of eq. (7) from a test log in the CSV format of
:mod:`shipgnc.models.testlog` (:class:`shipgnc.models.identification.nomoto.NomotoFit`). ``--json`` prints one
object whose keys carry their units (:data:`SI_KEYS`: ``K_per_s``, ``T_s``, ``n3_s2_per_rad2``,
``b0_rad_s``, their standard errors ``*_std_*``; ``n1`` is dimensionless), the method and,
with ``--validate``, ``validation_heading_rms_deg`` (free-run simulation of the validation test
with its initial state fitted to the first 10 s), ``validation_10s_ahead_rms_deg`` (10 s ahead
from every measured state) and ``validation_one_step_rms_deg`` (the paper's one-step-ahead).
``--out DIR`` writes the estimate (JSON) and a training/validation figure (PDF + PNG + CSV). A
bad log exits with status 2 and writes nothing. ``identify abkowitz`` prints the estimates of
:class:`shipgnc.models.identification.abkowitz.AbkowitzFit` with standard errors, 95 % intervals and the
per-test identifiability report (at the residual noise of the fit).
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from shipgnc.research.commands import emit, out_arg
from shipgnc.research.output import OutputDir

#: the fit's short names -> JSON keys with units (what ``--json`` and nomoto_fit.json carry)
SI_KEYS = {"K": "K_per_s", "T": "T_s", "n3": "n3_s2_per_rad2", "b0": "b0_rad_s",
           "K_std": "K_std_per_s", "T_std": "T_std_s", "n3_std": "n3_std_s2_per_rad2",
           "b0_std": "b0_std_rad_s", "n3_per_deg2": "n3_s2_per_deg2",
           "residual_std": "residual_std_rad"}


def with_units(summary: dict) -> dict:
    """The fit summary with every dimensional key renamed to carry its unit (:data:`SI_KEYS`)."""
    return {SI_KEYS.get(k, k): v for k, v in summary.items()}


def register(sub) -> None:
    p = sub.add_parser("identify", help="identify a ship model from manoeuvring-test logs")
    which = p.add_subparsers(dest="model", required=True)
    q = which.add_parser("nomoto", help="first-order nonlinear Nomoto model, eq. (7)")
    q.add_argument("train", help="training log (CSV: time_s, rudder_deg, heading_deg, ...)")
    q.add_argument("--validate", default=None, help="validation log (another test)")
    q.add_argument("--method", default="shooting", help="shooting (default) or ls")
    q.add_argument("--free-n1", action="store_true", help="let the sign of n1 follow the data")
    q.add_argument("--json", action="store_true", help="print exactly one JSON object")
    q.add_argument("--out", default=None, type=out_arg, help="write the estimate (JSON) and a figure here")
    q.set_defaults(func=run_nomoto)
    a = which.add_parser("abkowitz", help="coefficients of eqs. (26)-(27) from several tests")
    a.add_argument("logs", nargs="+", help="test logs with u_mps, v_mps, yaw_rate_deg_s, propeller_rps")
    a.add_argument("--free", default=None,
                   help="comma-separated coefficients to estimate (default: the 17 force/moment terms)")
    a.add_argument("--json", action="store_true", help="print exactly one JSON object")
    a.set_defaults(func=run_abkowitz)


def _failed(message: str, hint: str = "") -> int:
    """Report a fit that failed numerically (one line with the unit hint, exit status 1)."""
    print(f"shipgnc identify: failed: {message}" + (f" ({hint})" if hint else ""), file=sys.stderr)
    return 1


#: a log whose largest rudder angle is below this (deg) was most likely written in radians: no
#: manoeuvring test steers with less (ITTC zigzags use 10 or 20 deg; ours, a hint, not a refusal)
RADIANS_HINT_RUDDER_DEG = 1.0


def unit_hints(pairs) -> str:
    """The hint for the (path, log) ``pairs`` whose angles look like radians written into the
    degree columns ('' for none): one sentence a log, joined."""
    hints = []
    for path, log in pairs:
        if log is None or not log.n:
            continue
        largest = math.degrees(float(np.max(np.abs(log.rudder_rad))))
        if 0.0 < largest < RADIANS_HINT_RUDDER_DEG:
            hints.append(f"{path}: the largest rudder angle is {largest:.3g} deg; rudder_deg and heading_deg "
                         "are degrees: were they written in radians?")
    return "; ".join(hints)


def _report(hint: str) -> None:
    """A fit that succeeded despite a unit hint: the hint as one warning line."""
    if hint:
        import warnings
        warnings.warn(hint, UserWarning, stacklevel=2)


#: fewest samples a log needs for the Abkowitz fit (ours; the Nomoto fit asks for 20 too)
MIN_ABKOWITZ_SAMPLES = 20


def run_abkowitz(args) -> int:
    """Estimates, standard errors, 95 % intervals and the per-test identifiability report."""
    from shipgnc.models.identification.abkowitz import DEFAULT_FREE, AbkowitzFit
    from shipgnc.models.testlog import read_log
    from shipgnc.core.result import jsonable
    free = DEFAULT_FREE if args.free is None else tuple(f.strip() for f in args.free.split(",") if f.strip())
    logs = [read_log(p) for p in args.logs]
    hint = unit_hints(zip(args.logs, logs))
    for path, log in zip(args.logs, logs):
        if log.n < MIN_ABKOWITZ_SAMPLES:
            raise ValueError(f"{path}: {log.n} samples; at least {MIN_ABKOWITZ_SAMPLES} are needed "
                             "(a test of a few ship lengths)")
        AbkowitzFit.check_under_way(log, str(path))   # before the fit: no LAPACK noise on NaN
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        fit = AbkowitzFit(free=free).fit(logs)
    if fit.rank_ < len(fit.free_):   # some coefficients are not in the data: their std would read 0
        return _failed(f"the logs identify only {fit.rank_} of the {len(fit.free_)} free coefficients (Fisher "
                       "rank); add tests that excite them (zigzags, turning circles) or fewer --free", hint)
    _report(hint)
    summary = fit.summary()
    summary["identifiability"] = fit.identifiability(logs, labels=[str(p) for p in args.logs])
    if args.json:
        print(json.dumps(jsonable(summary), allow_nan=False))
        return 0
    print(f"{'coefficient':>12} {'estimate':>12} {'std':>10} {'rel. std':>9}")
    for k, v in fit.estimates_.items():
        rel = fit.std_[k] / abs(v) if v else math.inf
        print(f"{k:>12} {v:12.5g} {fit.std_[k]:10.3g} {rel:9.1%}")
    for rep in summary["identifiability"]:
        print(f"{rep['test']}: rank {rep['rank']}/{rep['n_free']}, condition {rep['condition']:.3g}, "
              f"not identifiable: {', '.join(rep['not_identifiable']) or '-'}")
    return 0


def run_nomoto(args) -> int:
    """Handler of ``shipgnc identify nomoto``."""
    from shipgnc.models.identification.nomoto import METHODS, FitFailed, NomotoFit
    from shipgnc.models.testlog import read_log
    if args.method not in METHODS:
        raise ValueError(f"--method: {args.method!r} unknown; allowed: {', '.join(METHODS)}")
    out = OutputDir(args.out, command="identify").check() if args.out else None
    train = read_log(args.train)
    valid = read_log(args.validate) if args.validate else None
    hint = unit_hints(((args.train, train), (args.validate, valid)))
    # a numerical failure is found below and reported (exit 1), without NumPy's warnings before it
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        try:
            fit = NomotoFit(method=args.method, free_n1=args.free_n1).fit(train)
            summary = with_units(fit.summary())
            summary["train_log"] = str(args.train)
            if valid is not None:
                summary["validate_log"] = str(args.validate)
                summary["validation_heading_rms_deg"] = math.degrees(fit.heading_rms(valid))
                summary["validation_10s_ahead_rms_deg"] = math.degrees(fit.heading_rms(valid, horizon_s=10.0))
                summary["validation_one_step_rms_deg"] = math.degrees(fit.heading_rms(valid, one_step=True))
        except (FitFailed, np.linalg.LinAlgError) as exc:
            return _failed(str(exc), hint)
    bad = sorted(k for k, v in summary.items() if isinstance(v, float) and not math.isfinite(v))
    if bad:
        return _failed(f"the fit gives non-finite {', '.join(bad)} (check the logs' units: time_s in s, "
                       "angles in deg)", hint)
    _report(hint)
    if out is not None:
        write_outputs(fit, train, valid, summary, out)
    emit(summary, args.json, width=30)
    return 0


def write_outputs(fit, train, valid, summary: dict, out: OutputDir) -> list[Path]:
    """``nomoto_fit.json`` and ``nomoto_fit.{pdf,png,csv}`` via a staging folder."""
    from shipgnc.core.result import atomic_write_text, jsonable
    with out.staging() as stage:
        atomic_write_text(stage.path("nomoto_fit", suffix=".json"),
                          json.dumps(jsonable(summary), indent=2, allow_nan=False))
        plot_fit(fit, train, valid, stage.path("nomoto_fit"))
    return stage.written


def plot_fit(fit, train, valid, stem: Path) -> list[Path]:
    """Measured vs predicted heading (free run and one-step) on the training and validation logs."""
    import numpy as np
    from shipgnc.research.plotting import figure, save
    from shipgnc.core.result import atomic_write_text
    logs = [("training", train)] + ([("validation", valid)] if valid is not None else [])
    fig, axes = figure(1, len(logs), size=(3.6 * len(logs), 3.0), squeeze=False)
    rows = []
    for ax, (label, log) in zip(axes[0], logs):
        free = fit.predict(log)
        one = fit.predict(log, one_step=True)
        ax.plot(log.time_s, np.degrees(log.heading_rad), "k-", lw=0.8, label="measured")
        ax.plot(log.time_s, np.degrees(free), "b--", label="simulated")
        ax.plot(log.time_s, np.degrees(one), "r:", label="one-step")
        ax.plot(log.time_s, np.degrees(log.rudder_rad), color="0.6", lw=0.7, label=r"$\delta$")
        rms = math.degrees(float(np.sqrt(np.mean((free - log.heading_rad) ** 2))))
        ax.set_title(f"{label}: RMS {rms:.2f} deg", fontsize=9)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("heading, rudder (deg)")
        ax.legend(fontsize=7)
        for k in range(log.n):
            rows.append(f"{label},{log.time_s[k]:.6g},{math.degrees(log.rudder_rad[k]):.8g},"
                        f"{math.degrees(log.heading_rad[k]):.8g},{math.degrees(free[k]):.8g},"
                        f"{math.degrees(one[k]):.8g}")
    stem = Path(stem)
    csv = stem.with_name(stem.name + ".csv")
    atomic_write_text(csv, "record,time_s,rudder_deg,heading_deg,simulated_heading_deg,"
                           "one_step_heading_deg\n" + "\n".join(rows) + "\n")
    return save(fig, stem) + [csv]
