"""Campaign summaries: outcome rates with Wilson intervals, metric distributions, one figure.

Outcomes are kept apart (a collision is never a success):

* ``failed``: the run did not finish (numerical failure, controller error, a case that could not
  be built: ``success`` is False in the row);
* ``collided``: the hull touched an obstacle;
* ``arrived``: the ship reached the final waypoint (without collision, since a collision ends a
  run);
* ``success`` = arrived; a run that reaches the scenario duration without arriving or colliding
  is neither a success nor a collision (``timeout``).

Metric values are summarised over the runs where they are defined and physical: NaN (undefined,
e.g. the clearance of a scenario without obstacles) is left out, and so is a value beyond
:data:`PHYSICAL_LIMIT` in magnitude or infinite (no run of a valid scenario reaches it: a damaged
or foreign results file, or a run that diverged), which is counted (:func:`out_of_range`) and
reported by ``shipgnc summarize``, never averaged into an overflow.

Rates carry the Wilson score interval (95 %, z = 1.96; Wilson 1927, JASA 22:209), which stays
inside [0, 1] and is not degenerate at 0 or n successes, unlike the normal approximation.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

Z95 = 1.959963984540054
#: the metric columns whose distributions the summaries report
DISTRIBUTIONS = (("min_clearance_m", "minimum clearance (m)"), ("path_length_m", "path length (m)"),
                 ("rms_cross_track_m", "RMS cross-track error (m)"),
                 ("max_abs_cross_track_m", "max |cross-track error| (m)"))


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` (NaN, NaN for n = 0).

    Parameters
    ----------
    k, n : int
        Successes and trials, 0 <= k <= n.
    z : float
        Standard-normal quantile (1.96 for 95 %).
    """
    if n <= 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"wilson_interval: need 0 <= k <= n, got k={k}, n={n}")
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def _flag(frame, column: str) -> np.ndarray:
    if column not in frame:
        return np.zeros(len(frame), dtype=bool)
    return frame[column].fillna(False).astype(bool).to_numpy()


def outcomes(frame) -> dict[str, np.ndarray]:
    """Boolean arrays ``failed``, ``collided``, ``arrived``, ``timeout`` of a campaign frame."""
    failed = ~_flag(frame, "success")
    collided = _flag(frame, "collided") & ~failed
    arrived = _flag(frame, "arrived") & ~failed & ~collided
    return {"failed": failed, "collided": collided, "arrived": arrived, "timeout": ~(failed | collided | arrived)}


#: largest magnitude of a metric in metres or seconds that a run can reach (ours): a valid scenario
#: keeps coordinates within 1 000 km and runs at most 500 000 control steps of at most 10 s at
#: below 50 m/s, so no distance exceeds 2.5e8 m and no time 5e6 s. Beyond it a value is not
#: physical, and within it sums and differences of a few thousand values cannot overflow.
PHYSICAL_LIMIT = 1e9


def _physical(values) -> np.ndarray:
    """Which values lie in [-PHYSICAL_LIMIT, PHYSICAL_LIMIT] (False for NaN and +-inf)."""
    return np.abs(np.asarray(values, dtype=float)) <= PHYSICAL_LIMIT


def _in_range(values) -> np.ndarray:
    """The values in [-PHYSICAL_LIMIT, PHYSICAL_LIMIT] (NaN, +-inf and unphysical ones left out)."""
    v = np.asarray(values, dtype=float)
    return v[_physical(v)]


def out_of_range(frame, columns: Sequence[str] | None = None) -> dict[str, int]:
    """Per metric column (default :data:`DISTRIBUTIONS`) present in ``frame``: how many values are
    infinite or beyond :data:`PHYSICAL_LIMIT` in magnitude (only columns with at least one)."""
    out = {}
    for col in columns if columns is not None else [c for c, _ in DISTRIBUTIONS]:
        if col in frame:
            v = np.asarray(frame[col], dtype=float)
            k = int(np.count_nonzero(~np.isnan(v) & ~_physical(v)))
            if k:
                out[col] = k
    return out


def summarize_campaign(frame, by: Sequence[str] = ()):
    """One row a group (label columns ``by``; default all runs together) of outcome rates and metrics.

    Columns: runs, failed, success_rate (= arrival) with its Wilson interval, collision_rate with
    its interval, converged_rate, mean_convergence_time_s, max_abs_cross_track_m,
    mean_final_abs_cross_track_m.
    """
    import pandas as pd
    keys = list(by)
    groups = frame.groupby(keys, sort=True, dropna=False) if keys else [((), frame)]
    out = []
    for key, g in groups:
        n = len(g)
        oc = outcomes(g)
        s, c = int(oc["arrived"].sum()), int(oc["collided"].sum())
        s_lo, s_hi = wilson_interval(s, n)
        c_lo, c_hi = wilson_interval(c, n)
        conv = g["convergence_time_s"].astype(float) if "convergence_time_s" in g else pd.Series(np.nan, g.index)
        row = dict(zip(keys, key if isinstance(key, tuple) else (key,)))
        row.update({"runs": n, "failed": int(oc["failed"].sum()),
                    "success_rate": s / n if n else math.nan, "success_lo": s_lo, "success_hi": s_hi,
                    "collision_rate": c / n if n else math.nan, "collision_lo": c_lo, "collision_hi": c_hi,
                    "converged_rate": float(_physical(conv).mean()) if n else math.nan,
                    "mean_convergence_time_s": float(_in_range(conv).mean()) if _in_range(conv).size else math.nan,
                    "max_abs_cross_track_m": float(np.max(_in_range(g["max_abs_cross_track_m"])))
                    if "max_abs_cross_track_m" in g and _in_range(g["max_abs_cross_track_m"]).size else math.nan,
                    "mean_final_abs_cross_track_m": float(_in_range(g.get("final_abs_cross_track_m", [])).mean())
                    if _in_range(g.get("final_abs_cross_track_m", [])).size else math.nan})
        out.append(row)
    return pd.DataFrame(out)


def distribution_table(frame, by: str = "controller"):
    """Per ``by`` value: outcome rates with Wilson intervals and median / 5th / 95th percentiles of
    the :data:`DISTRIBUTIONS` metrics over the runs where each is defined and physical (see the
    module docstring; clearance only where there are obstacles), and ``<metric>_runs``, the number
    of those runs (0: the percentiles are NaN)."""
    import pandas as pd
    rows = []
    # dropna=False: runs whose ``by`` value is missing are a group of their own, not left out
    for name, g in frame.groupby(by, sort=True, dropna=False) if by in frame else [("all", frame)]:
        n = len(g)
        oc = outcomes(g)
        row = {by: name, "runs": n, "failed": int(oc["failed"].sum())}
        for label, key in (("success", "arrived"), ("collision", "collided")):
            k = int(oc[key].sum())
            lo, hi = wilson_interval(k, n)
            row[f"{label}_rate"], row[f"{label}_lo"], row[f"{label}_hi"] = k / n, lo, hi
        for col, _ in DISTRIBUTIONS:
            v = _in_range(g[col]) if col in g else np.zeros(0)
            row[f"{col}_median"] = float(np.median(v)) if v.size else math.nan
            row[f"{col}_p05"] = float(np.percentile(v, 5)) if v.size else math.nan
            row[f"{col}_p95"] = float(np.percentile(v, 95)) if v.size else math.nan
            row[f"{col}_runs"] = int(v.size)
        rows.append(row)
    return pd.DataFrame(rows)


def summary_figure(frame, by: str = "controller", title: str | None = None):
    """Figure: outcome rates with Wilson bars, and box plots of the distribution metrics (whiskers
    at 1.5 IQR, outliers not drawn), per ``by`` (the x axes' label)."""
    from shipgnc.research.plotting import figure, figure_text
    names = sorted(frame[by].dropna().unique()) if by in frame else ["all"]
    shown = [figure_text(n) for n in names]
    cols = [(c, label) for c, label in DISTRIBUTIONS if c in frame and _in_range(frame[c]).size]
    excluded = sum(out_of_range(frame).values())
    if excluded:   # the box plots leave them out: the figure says so
        title = f"{title or ''} ({excluded} metric values infinite or beyond +-{PHYSICAL_LIMIT:g} left out)".strip()
    fig, axes = figure(1, 1 + len(cols), size=(3.2 * (1 + len(cols)), 3.4))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    x = np.arange(len(names))
    for off, (label, key, colour) in zip((-0.2, 0.2), (("success (arrived)", "arrived", "tab:green"),
                                                        ("collision", "collided", "tab:red"))):
        rates, los, his = [], [], []
        for name in names:
            g = frame[frame[by] == name] if by in frame else frame
            k, n = int(outcomes(g)[key].sum()), len(g)
            lo, hi = wilson_interval(k, n)
            rates.append(k / n if n else math.nan)
            los.append(max(0.0, rates[-1] - lo))
            his.append(max(0.0, hi - rates[-1]))
        ax.bar(x + off, rates, width=0.4, color=colour, label=label, yerr=[los, his], capsize=3)
    ax.set_xticks(x, shown, rotation=30, ha="right")
    # headroom above a rate of 1 for the legend, which then never covers a bar
    ax.set_ylim(0, 1.3)
    ax.set_yticks(np.linspace(0.0, 1.0, 6))
    ax.set_ylabel("rate (-), 95 % Wilson interval")
    ax.legend(fontsize=7, loc="upper center", ncol=2)
    group_label = figure_text(by) if by in frame else ""
    ax.set_xlabel(group_label)
    for ax, (col, label) in zip(axes[1:], cols):
        data = [_in_range(frame[frame[by] == name][col]) if by in frame else _in_range(frame[col]) for name in names]
        keep = [i for i, d in enumerate(data) if d.size]
        ax.boxplot([data[i] for i in keep], showfliers=False)
        ax.set_xticks(np.arange(1, len(keep) + 1), [shown[i] for i in keep], rotation=30, ha="right")
        ax.set_ylabel(label)
        ax.set_xlabel(group_label)
    if title:
        fig.suptitle(figure_text(title, 120))
    return fig
