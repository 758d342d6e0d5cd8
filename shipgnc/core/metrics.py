"""Metrics: pure functions of a :class:`shipgnc.core.result.Result` (nothing computed in the plant).

Degrees appear only in names ending ``_deg``; everything else is SI.
"""
from __future__ import annotations

import contextlib
import math
import threading

import numpy as np

from shipgnc.core.encounter_metrics import encounter_summary
from shipgnc.models.equations import remainder_2pi

CONVERGENCE_BAND_M = 0.05


def path_length_m(result) -> float:
    """Distance sailed (m): sum of the straight steps between samples."""
    x, y = result.series("x"), result.series("y")
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


def rudder_rate_rad_s(result) -> np.ndarray:
    """Rudder rate between samples (rad/s), from the rudder state."""
    delta = result.series("delta")
    return np.diff(delta) / np.diff(result.time) if delta.size > 1 else np.zeros(0)


def rudder_total_variation_rad(result) -> float:
    """Sum of absolute rudder changes between samples (rad)."""
    return float(np.sum(np.abs(np.diff(result.series("delta")))))


def convergence_time_s(result, band_m: float = CONVERGENCE_BAND_M) -> float:
    """First time after which |y_e| stays below ``band_m``; NaN if it never settles."""
    ye = np.abs(result.cross_track_m)
    outside = np.nonzero(ye >= band_m)[0]
    if outside.size == 0:
        return float(result.time[0])
    last = outside[-1]
    return float(result.time[last + 1]) if last + 1 < ye.size else float("nan")


def overshoot_m(result) -> float:
    """Largest cross-track excursion (m) on the far side of the path from the start side."""
    ye = result.cross_track_m
    if ye.size == 0 or ye[0] == 0.0:
        return float(np.max(np.abs(ye))) if ye.size else 0.0
    far = -np.sign(ye[0]) * ye
    return float(max(0.0, far.max()))


def heading_rms_error_rad(result, after_s: float | None = None) -> float:
    """RMS of wrap(psi - psi_d) after ``after_s`` (default: the convergence time)."""
    if "psi_d" not in result.info:
        return float("nan")
    start = convergence_time_s(result) if after_s is None else after_s
    if not math.isfinite(start):
        return float("nan")
    mask = result.time >= start
    # wrapped as the lag's exact means are (math.remainder's rule: exact for |a| <= 3 pi; until
    # 2026-12-25 angle(exp(1j a)), within an ulp of it and 3x dearer: float64 cos and sin)
    err = remainder_2pi(result.series("psi") - result.info["psi_d"])[mask]
    err = err[np.isfinite(err)]
    return float(np.sqrt(np.mean(err ** 2))) if err.size else float("nan")


def solve_time_stats(result) -> dict:
    """Median / p95 / max of ``info['solve_time_s']`` (ms) and the count of failed solves."""
    if "solve_time_s" not in result.info:
        return {}
    st = result.info["solve_time_s"]
    st = st[np.isfinite(st)] * 1e3
    fails = result.info.get("solve_failed")
    return {"solve_time_median_ms": float(np.median(st)) if st.size else float("nan"),
            "solve_time_p95_ms": float(np.percentile(st, 95)) if st.size else float("nan"),
            "solve_time_max_ms": float(np.max(st)) if st.size else float("nan"),
            "solve_failures": int(np.nansum(fails[:-1])) if fails is not None and fails.size > 1 else 0}


def rudder_saturation_fraction(result, rudder_max_rad: float | None = None) -> float:
    """Fraction of control periods in which the rudder command is at its limit (0..1).

    The command is the one the simulator held (already clipped to the plant's bounds), so a
    period counts when |delta_c| >= (1 - 1e-6) rudder_max_rad. ``rudder_max_rad`` defaults to
    the plant's limit recorded in the metadata (``plant.actuators.rudder_max_rad``), else 35 deg.
    The last row repeats the previous command and is not counted.
    """
    if rudder_max_rad is None:
        act = result.metadata.get("plant", {}).get("actuators") or {}
        rudder_max_rad = float(act.get("rudder_max_rad", math.radians(35.0)))
    if not (math.isfinite(rudder_max_rad) and rudder_max_rad > 0):
        raise ValueError(f"rudder_max_rad must be finite and > 0, got {rudder_max_rad!r}")
    dc = np.asarray(result.commands)[:, 0]
    dc = dc[:-1] if dc.size > 1 else dc
    if dc.size == 0:
        return 0.0
    return float(np.mean(np.abs(dc) >= (1.0 - 1e-6) * rudder_max_rad))


def _transform_length(minimum: int) -> int:
    """The shortest length >= ``minimum`` of the form {1, 3, 5, 15} x 2^k: pocketfft's fastest
    (at 1 801 samples, 1 920 takes two thirds of the time of next_fast_len's 1 815 = 3 5 11^2)."""
    best = None
    for odd in (1, 3, 5, 15):
        length = odd
        while length < minimum:
            length *= 2
        best = length if best is None else min(best, length)
    return best


#: runs whose heading lag is searched together (bounds the transient arrays: 16 runs of 1 201
#: samples take about 2 MB of spectra, which stay in cache)
LAG_CHUNK_RUNS = 16
#: most candidate shifts evaluated exactly per run and round (the rounds double up to it)
LAG_BLOCK_MAX = 32
#: largest |angle| (rad, after the turn by psi_d's middle sample) whose phases the lag bound
#: takes from float32 cosines and sines (beyond it float64: the float32 slack would grow)
LAG_FLOAT32_MAX_RAD = 1e4
_LAG_WORK = threading.local()


def _lag_inputs(result, max_lag_s: float):
    """(h, psi, psi_d, max_shift) of ``result`` for the heading lag, or None when it is NaN."""
    if "psi_d" not in result.info or result.n < 2:
        return None
    if not (math.isfinite(max_lag_s) and max_lag_s >= 0):
        raise ValueError(f"max_lag_s must be finite and >= 0, got {max_lag_s!r}")
    t = np.asarray(result.time, dtype=float)
    h = float(t[1] - t[0])
    psi, psi_d = result.series("psi"), np.asarray(result.info["psi_d"], dtype=float)
    return h, psi, psi_d, min(int(round(max_lag_s / h)), psi.size // 2)


def _lag_by_bound(psi: np.ndarray, psi_d: np.ndarray, max_shift: int, work: dict) -> np.ndarray:
    """The best shift (samples) of every row of the finite (g, n) ``psi`` and ``psi_d``: the m in
    [0, max_shift] that minimises mean(wrap(psi[i + m] - psi_d[i])^2), ties to the smaller m.

    A lower bound of every shift's mean at once. With c = 2 (1 - cos x) = 4 sin^2(x/2),
    wrap(x)^2 = 4 arcsin^2(sqrt(c)/2) = c + c^2/12 + c^3/90 + ... (all terms >= 0), so
    wrap(x)^2 >= c + c^2/12 on [-pi, pi], and c^2 = 6 - 8 cos x + 2 cos 2x. The sums of cos x and
    cos 2x over x = psi[i + m] - psi_d[i] are cross-correlations (FFT, every shift at once). The
    exact mean is then evaluated only for shifts whose bound beats the best so far, most promising
    first, in rounds of 1, 2, 4, ... candidates a row (all rows of a round together): the same
    result as trying every shift, in O(n log n).

    ``work`` (a dict, kept between calls) holds the transform arrays of each shape, so that a
    later call writes into memory already touched (fresh pages cost as much as the arithmetic on
    them here).
    """
    g, n = psi.shape
    # numpy.fft (pocketfft, like scipy.fft): scipy.fft's first import takes about 0.45 s, paid
    # by every new campaign worker; numpy.fft is also a little faster here (53 vs 62 us a run)
    size = _transform_length(n + max_shift)   # no circular wrap for shifts <= max_shift
    # rows exp(i psi), exp(2i psi), exp(i psi_d), exp(2i psi_d), zero-padded in place (fft's own
    # padding copies): cos/sin once, then squared (a complex exp costs 3x as much). Both series
    # are turned by the same angle (psi_d's middle sample), which leaves every difference, so the
    # bound, as it is and keeps the arguments small, where cos and sin are about twice as fast.
    # The bound's rounding stays far inside its 1e-9 slack.
    arrays = work.get((g, size))
    if arrays is None:
        if len(work) >= 4:
            work.clear()
        arrays = work[(g, size)] = [np.zeros((4, g, size), dtype=complex), np.empty((4, g, size), dtype=complex),
                                    np.empty((2, g, size), dtype=complex), 0]
    phases, spectra, cross, written = arrays
    # phases[..., n:] must be the zero padding: runs of other lengths share a transform size, and
    # a longer one left its samples there (until 2026-12-25 they stayed, and a shorter run's bound
    # was that of other data: a lag missed when runs of two durations met in one process)
    if written > n:
        phases[..., n:written] = 0.0
    arrays[3] = n
    angles = np.stack([psi, psi_d]) - psi_d[:, n // 2][None, :, None]
    # cos and sin in float32 (NumPy vectorises them; in float64 it calls libm, 20x slower here).
    # Each phase is then off by at most eps = (max|angle| + 4) 2^-24 in each part (the angle's
    # rounding to float32, |x| 2^-24, and the float32 result's, under 2 ulp of 2^-24), so each
    # correlated term is off by at most 2 sqrt(2) eps (first harmonic) and 4 sqrt(2) eps (the
    # squared phases), and the bound below by at most (8/3) 2 sqrt(2) eps + (1/6) 4 sqrt(2) eps
    # < 8.5 eps: the pruning's slack is widened by 12 eps, so the bound stays a lower bound and
    # the search exact. Large angles (a heading wound up past 1e4 rad) keep float64.
    largest = float(np.max(np.abs(angles)))
    if largest <= LAG_FLOAT32_MAX_RAD:
        angles32 = angles.astype(np.float32)
        phases[0::2, :, :n].real = np.cos(angles32)
        phases[0::2, :, :n].imag = np.sin(angles32)
        slack = 1e-9 + 12.0 * (largest + 4.0) * 2.0 ** -24
    else:
        phases[0::2, :, :n].real = np.cos(angles)
        phases[0::2, :, :n].imag = np.sin(angles)
        slack = 1e-9
    np.multiply(phases[0::2, :, :n], phases[0::2, :, :n], out=phases[1::2, :, :n])
    np.fft.fft(phases, out=spectra)
    np.multiply(spectra[:2], np.conjugate(spectra[2:], out=spectra[2:]), out=cross)
    # the bound (2 - 2 cos1) + (6 - 8 cos1 + 2 cos2) / 12 = 5/2 - (8/3) cos1 + (1/6) cos2 is linear
    # in the two correlations, so one inverse transform of their weighted sum gives it
    weighted = np.multiply(cross[0], -8.0 / 3.0, out=cross[0])
    weighted += np.multiply(cross[1], 1.0 / 6.0, out=cross[1])
    corr = np.fft.ifft(weighted, out=weighted)[..., :max_shift + 1].real
    count = n - np.arange(max_shift + 1)
    bound = 2.5 + corr / count     # (g, shifts)
    order = np.argsort(bound, axis=1, kind="stable")
    best, best_m = np.full(g, np.inf), np.zeros(g, dtype=int)
    # a lone run takes a first block of 4 (one call is dearer than a few more rows); a chunk, 1
    rows, pos, block = np.arange(g), 0, (4 if g == 1 else 1)
    # psi[i + m] for every i < n as row m of a window view of psi padded with max_shift zeros
    # (those samples are masked out of the mean)
    windows = np.lib.stride_tricks.sliding_window_view(
        np.concatenate([psi, np.zeros((g, max_shift))], axis=1), n, axis=1)   # (g, shifts, n)
    idx = np.arange(n)
    while rows.size and pos <= max_shift:
        cand = order[rows, pos:pos + block]                                   # (r, b)
        # only shifts whose bound can still beat the row's best (others cannot win a tie)
        live = bound[rows[:, None], cand] <= best[rows, None] + slack
        keep = live[:, 0]   # a row whose most promising remaining shift cannot win is done
        rows, cand, live = rows[keep], cand[keep], live[keep]
        if not rows.size:
            break
        r_idx, c_idx = np.nonzero(live)
        run, m = rows[r_idx], cand[r_idx, c_idx]
        valid = idx[None, :] < (n - m)[:, None]
        e = remainder_2pi(windows[run, m] - psi_d[run])          # wrap to [-pi, pi]
        rms = np.where(valid, e * e, 0.0).sum(axis=1) / valid.sum(axis=1)
        # the smallest mean of each row's block, ties to the smaller shift, against its best
        table = np.full(cand.shape, np.inf)
        table[r_idx, c_idx] = rms
        low = table.min(axis=1)
        low_m = np.where(table == low[:, None], cand, max_shift + 1).min(axis=1)
        better = (low < best[rows]) | ((low == best[rows]) & (low_m < best_m[rows]))
        best[rows[better]], best_m[rows[better]] = low[better], low_m[better]
        pos += block
        block = min(2 * block, LAG_BLOCK_MAX)
    return best_m


def _lag_by_every_shift(psi: np.ndarray, psi_d: np.ndarray, max_shift: int) -> float:
    """The best shift (samples) of one run by trying every shift, skipping non-finite samples;
    NaN when no shift has a finite sample."""
    best, best_m, n = float("inf"), 0, psi.size
    for m in range(max_shift + 1):
        e = np.angle(np.exp(1j * (psi[m:] - psi_d[:n - m])))
        e = e[np.isfinite(e)]
        if e.size == 0:
            continue
        rms = float(np.mean(e * e))
        if rms < best or (rms == best and m < best_m):
            best, best_m = rms, m
    return float(best_m) if math.isfinite(best) else float("nan")


def heading_lags_s(results, max_lag_s: float = 60.0) -> list[float]:
    """:func:`heading_lag_s` of every result, runs of equal length and period searched together
    (one FFT a chunk of runs rather than one a run: what a campaign's batch computes)."""
    results = list(results)
    out = [float("nan")] * len(results)
    groups: dict[tuple, list] = {}
    for i, result in enumerate(results):
        inputs = _lag_inputs(result, max_lag_s)
        if inputs is None:
            continue
        h, psi, psi_d, max_shift = inputs
        if max_shift >= 8 and np.all(np.isfinite(psi)) and np.all(np.isfinite(psi_d)):
            groups.setdefault((psi.size, h, max_shift), []).append((i, psi, psi_d))
        else:
            out[i] = _lag_by_every_shift(psi, psi_d, max_shift) * h
    work = _LAG_WORK.__dict__.setdefault("arrays", {})   # this thread's transform arrays
    for (_, h, max_shift), members in groups.items():
        for start in range(0, len(members), LAG_CHUNK_RUNS):
            chunk = members[start:start + LAG_CHUNK_RUNS]
            shifts = _lag_by_bound(np.array([c[1] for c in chunk]), np.array([c[2] for c in chunk]), max_shift, work)
            for (i, _, _), m in zip(chunk, shifts.tolist()):
                out[i] = m * h
    return out


def heading_lag_s(result, max_lag_s: float = 60.0) -> float:
    """Time by which the heading follows its reference (s): the shift tau in [0, max_lag_s]
    (one control period resolution) that minimises the RMS of wrap(psi(t + tau) - psi_d(t)).

    0 when the heading tracks without delay; NaN without ``info['psi_d']`` or with fewer than
    two samples. A pure function of the recorded series (:func:`heading_lags_s` of one run).
    """
    return heading_lags_s([result], max_lag_s)[0]


def metric_notes(result, row: dict) -> dict[str, str]:
    """Why each undefined (NaN or None) metric of ``row`` is undefined, one sentence a key.

    Parameters
    ----------
    result : Result
        The run the row was computed from.
    row : dict
        The metrics of :func:`summarize` (without the notes).

    Returns
    -------
    dict
        Metric name -> reason, only for the metrics that are NaN or None.
    """
    no_psi_d = "psi_d" not in result.info
    converged = math.isfinite(row.get("convergence_time_s", math.nan))
    band = f"|y_e| never stays below {CONVERGENCE_BAND_M:g} m up to the end of the run " \
           f"(t = {row.get('sim_time_s', 0.0):g} s, final |y_e| = {row.get('final_abs_cross_track_m', math.nan):.3g} m)"
    reasons = {
        "convergence_time_s": band,
        "heading_rms_error_deg": ("the controller reports no desired heading (info['psi_d'])" if no_psi_d
                                  else "it is measured after the convergence time, which is undefined: " + band
                                  if not converged else "no finite psi_d sample after the convergence time"),
        "heading_lag_s": ("the controller reports no desired heading (info['psi_d'])" if no_psi_d
                          else "the run has fewer than two samples"),
        "min_clearance_m": "the scenario has no obstacles",
        "tcpa_at_manoeuvre_s": ("the own ship did not manoeuvre (course change >= 10 deg or speed drop >= 25 %) "
                                "before the closest approach"),
    }
    notes = {}
    for key, value in row.items():
        if key in ("message", "scenario", "controller", "plant"):
            continue
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            notes[key] = reasons.get(key, "no samples to compute it from (e.g. no solve times recorded)"
                                     if key.startswith("solve_time") else "not defined for this run")
    return notes


def summarize(result) -> dict:
    """The metrics table row of one run (the keys of ``shipgnc run --json``).

    ``metric_notes`` maps every metric that is NaN (None in JSON) or None to the reason it is
    undefined (:func:`metric_notes`); outcomes are kept apart: ``success`` (no numerical or
    controller failure), ``arrived`` and ``collided``.
    """
    with _quiet((result,)):
        return _summary(result, heading_lag_s(result))


def summarize_many(results) -> list[dict]:
    """:func:`summarize` of every result, the heading lags searched together
    (:func:`heading_lags_s`): the rows of a campaign's batch."""
    results = list(results)
    with _quiet(results):
        return [_summary(r, lag) for r, lag in zip(results, heading_lags_s(results))]


def _quiet(results):
    """No floating-point warnings while a diverged run is summarised: its trajectory keeps the
    first bad row (inf or NaN; the status and message say so), whose metrics are inf or NaN."""
    if any(r.status == "diverged" for r in results):
        return np.errstate(all="ignore")
    return contextlib.nullcontext()


def _summary(result, heading_lag: float) -> dict:
    """:func:`summarize` with the run's heading lag (s) already computed."""
    ye = result.cross_track_m
    rate = rudder_rate_rad_s(result)
    meta = result.metadata
    min_clear = float(np.min(result.clearance_m)) if result.clearance_m.size else None
    out = {
        "scenario": meta.get("scenario", {}).get("name"),
        "controller": meta.get("controller"),
        "plant": meta.get("plant", {}).get("name"),
        "success": bool(result.success),
        "status": result.status,
        "message": result.message,
        "sim_time_s": float(result.time[-1]) if result.n else 0.0,
        "wall_time_s": float(result.wall_time_s),
        "steps": int(result.n - 1),
        "path_length_m": path_length_m(result),
        "max_abs_cross_track_m": float(np.max(np.abs(ye))),
        "final_abs_cross_track_m": float(abs(ye[-1])),
        "rms_cross_track_m": float(np.sqrt(np.mean(ye ** 2))),
        "convergence_time_s": convergence_time_s(result),
        "overshoot_m": overshoot_m(result),
        "min_clearance_m": min_clear,
        "collided": bool(result.collided),
        "arrived": bool(result.arrived),
        "max_abs_rudder_deg": math.degrees(float(np.max(np.abs(result.series("delta"))))),
        "max_abs_rudder_rate_deg_s": math.degrees(float(np.max(np.abs(rate)))) if rate.size else 0.0,
        "rudder_total_variation_deg": math.degrees(rudder_total_variation_rad(result)),
        "heading_rms_error_deg": math.degrees(heading_rms_error_rad(result)),
        "rudder_saturation_fraction": rudder_saturation_fraction(result),
        "heading_lag_s": heading_lag,
    }
    out.update(solve_time_stats(result))
    # COLREG encounter metrics when the scenario has target ships (shipgnc.core.encounter_metrics)
    out.update(encounter_summary(result))
    out["metric_notes"] = metric_notes(result, out)
    return out
