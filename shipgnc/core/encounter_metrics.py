"""Per-run COLREG encounter metrics: pure functions of a :class:`shipgnc.core.result.Result`.

For every target ship of the run's scenario (``shape = "ship"``; its track is rebuilt from the
scenario stored in the result's metadata at the result's sample times):

* ``min_distance_L``: smallest centre-to-centre distance over the run, in L = max(own length,
  target length); ``min_clearance_L``: smallest hull-outline clearance (the simulator's), in L;
* ``cpa_time_s``, ``cpa_distance_L``: the actual (sampled) closest point of approach;
* ``situation`` and ``rule``: the COLREG situation (:mod:`shipgnc.core.encounters`), fixed at the
  first sample where a risk of collision exists within the classification range (19 L) or, if
  the own ship manoeuvred earlier, at that risk with the own ship's pre-manoeuvre velocity; if
  the risk was resolved before the range, at the first sample with a risk;
* ``manoeuvre_time_s``, ``tcpa_at_manoeuvre_s``, ``range_at_manoeuvre_L``, ``turn_side``: when
  the own ship first changed its course over ground by 10 deg or its speed by 25 %, the
  constant-velocity TCPA and the range then, and which way it turned;
* ``passing_side``: where the target was at the CPA, seen from the own heading ("port" means
  port-to-port in a head-on encounter); ``crossed_ahead``: the own ship crossed the target's
  track less than ``classify_range_L`` ahead of it;
* ``violations``: the rule checks of docs/ENCOUNTERS.md (Rule 8/16 distance, 13, 14, 15, 16,
  17(a), 17(c)); a stand-on ship's manoeuvre breaks Rule 17(a) unless it comes inside 7 L or,
  in a crossing on a collision course, after the last moment of independent action
  (:func:`shipgnc.core.encounters.stand_on_may_act`, with the default 90 deg turn time
  ``turn_time_LU`` L / U: the metrics do not simulate the plant).

Rule 17 yields to a give-way duty: a stand-on pair's early manoeuvre is not counted while the own
ship gives way to another target classified before that manoeuvre.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from shipgnc.core.encounters import (DEFAULT_THRESHOLDS, GIVE_WAY, GIVE_WAY_SITUATIONS, HEAD_ON, OVERTAKING,
                                     RULES, SAFE, STAND_ON, STAND_ON_SITUATIONS, ColregThresholds,
                                     bearings_deg, classify_geometry, cpa, last_moment_s, stand_on_may_act)
from shipgnc.core.obstacles import parse_obstacle


def target_ships(result) -> list[tuple[int, Any]]:
    """(obstacle index, Obstacle) of every target ship in the result's scenario."""
    raw = result.metadata.get("scenario", {}).get("obstacles", [])
    out = []
    for j, o in enumerate(raw):
        if isinstance(o, dict) and o.get("shape") == "ship":
            out.append((j, parse_obstacle(o, f"obstacles[{j}]")))
    return out


def manoeuvre_start(course_rad: np.ndarray, speed: np.ndarray, th: ColregThresholds = DEFAULT_THRESHOLDS):
    """(index or None, +1 starboard / -1 port): first course change >= threshold or speed drop.

    Parameters
    ----------
    course_rad, speed : ndarray
        Own course over ground (rad) and speed over ground (m/s) per sample.
    th : ColregThresholds
        ``manoeuvre_course_deg`` and ``manoeuvre_speed_ratio``.
    """
    dev = np.degrees(np.angle(np.exp(1j * (course_rad - course_rad[0]))))
    slow = speed < (1.0 - th.manoeuvre_speed_ratio) * speed[0]
    hit = (np.abs(dev) >= th.manoeuvre_course_deg) | slow
    if not hit.any():
        return None, 0.0
    k = int(np.argmax(hit))
    return k, (1.0 if dev[k] > 0 else -1.0 if dev[k] < 0 else 0.0)


def _pair(result, j: int, ship, th: ColregThresholds, k_m, turn_side) -> dict:
    t = result.time
    ox, oy, psi = result.series("x"), result.series("y"), result.series("psi")
    chi, U = psi + result.series("beta"), result.series("U")
    tx, ty, _ = ship.pose(t)
    tvx, tvy = ship.velocity(t)
    tcourse, tspeed = np.arctan2(tvy, tvx), np.hypot(tvx, tvy)
    L = max(_own_length(result), ship.size_m[0])
    d = np.hypot(tx - ox, ty - oy)
    k_cpa = int(np.argmin(d))
    # nominal own velocity: the pre-manoeuvre one after the manoeuvre began
    k_freeze = len(t) if k_m is None else max(k_m - 1, 0)
    chi_n, U_n = chi.copy(), U.copy()
    chi_n[k_freeze:], U_n[k_freeze:] = chi[min(k_freeze, len(t) - 1)], U[min(k_freeze, len(t) - 1)]
    tcpa_n, dcpa_n = cpa((ox, oy), (U_n * np.cos(chi_n), U_n * np.sin(chi_n)), (tx, ty), (tvx, tvy))
    horizon_s = th.risk_horizon_L * L / np.maximum(U_n, 1e-6)
    risk = (tcpa_n > 0.0) & (tcpa_n <= horizon_s) & (dcpa_n < th.preferred_distance_L * L)
    in_range = d < th.classify_range_L * L
    if k_m is not None:
        in_range[k_m:] = True
    cand = np.nonzero(risk & in_range)[0]
    if not cand.size:   # resolved before the classification range: the situation when the risk began
        cand = np.nonzero(risk)[0]
    situation, k_c = SAFE, None
    if cand.size:
        k_c = int(cand[0])
        beta, alpha, dchi = bearings_deg((ox[k_c], oy[k_c]), chi_n[k_c], (tx[k_c], ty[k_c]), tcourse[k_c])
        situation = classify_geometry(float(beta), float(alpha), float(dchi), float(U_n[k_c]),
                                      float(tspeed[k_c]), th)
    tcpa_a, dcpa_a = cpa((ox, oy), (U * np.cos(chi), U * np.sin(chi)), (tx, ty), (tvx, tvy))
    beta_cpa, _, _ = bearings_deg((ox[k_cpa], oy[k_cpa]), psi[k_cpa], (tx[k_cpa], ty[k_cpa]), tcourse[k_cpa])
    # own position in the target's frame: crossing its track ahead of it
    c, s = np.cos(tcourse), np.sin(tcourse)
    along = (ox - tx) * c + (oy - ty) * s
    lateral = -(ox - tx) * s + (oy - ty) * c
    flips = np.nonzero(np.sign(lateral[:-1]) * np.sign(lateral[1:]) < 0)[0]
    ahead = [float(along[k]) / L for k in flips if 0.0 < along[k] <= th.classify_range_L * L]
    clear = result.clearance_m[:, j] if result.clearance_m.shape[1] > j else np.full(len(t), np.nan)
    maneuvred_before_cpa = k_m is not None and k_m <= k_cpa
    # Rule 17(a)(ii)/(b), for a stand-on ship that manoeuvred: had its moment to act come by then?
    # Inside 7 L; in a crossing also once the last moment of independent action had come (on the
    # velocities of the samples up to the manoeuvre, before it shows as a 10 deg change)
    may_act = None
    if maneuvred_before_cpa and situation == STAND_ON:
        may_act = bool(np.any(stand_on_may_act(d[:k_m + 1], tcpa_a[:k_m + 1], dcpa_a[:k_m + 1], L,
                                               last_moment_s(_own_length(result), U[:k_m + 1], th), th)))
    elif maneuvred_before_cpa and situation in STAND_ON_SITUATIONS:
        may_act = float(d[k_m] / L) <= th.stand_on_action_range_L
    return {
        "target": j, "situation": situation, "rule": RULES[situation],
        "classified_at_s": None if k_c is None else float(t[k_c]),
        "length_L_m": L,
        "min_distance_L": float(d.min() / L),
        "min_clearance_L": float(np.nanmin(clear) / L) if np.isfinite(clear).any() else None,
        "cpa_time_s": float(t[k_cpa]), "cpa_distance_L": float(d[k_cpa] / L),
        "manoeuvre_time_s": float(t[k_m]) if maneuvred_before_cpa else None,
        "tcpa_at_manoeuvre_s": float(tcpa_a[k_m]) if maneuvred_before_cpa else None,
        "range_at_manoeuvre_L": float(d[k_m] / L) if maneuvred_before_cpa else None,
        "turn_side": ({1.0: "starboard", -1.0: "port"}.get(turn_side, "none") if maneuvred_before_cpa
                      else "none"),
        "passing_side": "port" if float(beta_cpa) < 0.0 else "starboard",
        "crossed_ahead": bool(ahead), "crossed_ahead_at_L": ahead[0] if ahead else None,
        "_k_c": k_c, "_k_m": k_m if maneuvred_before_cpa else None, "_may_act": may_act,
    }


def _own_length(result) -> float:
    """Own hull length (m): the simulator's ``own_length_m``, else the plant's length parameter."""
    v = result.metadata.get("own_length_m")
    if isinstance(v, (int, float)) and v > 0:
        return float(v)
    plant = result.metadata.get("plant", {})
    for key in ("outline_length_m", "length_m"):
        v = plant.get(key)
        if isinstance(v, (int, float)) and v > 0:
            return float(v)
    raise ValueError("encounter metrics: the result's metadata names no own-ship length (own_length_m)")


def _violations(p: dict, others: list[dict], th: ColregThresholds, collided: bool) -> list[str]:
    sit = p["situation"]
    if sit == SAFE:
        return []
    out = []
    if collided and p["min_clearance_L"] is not None and p["min_clearance_L"] <= 0.0:
        out.append("collision")
    if p["min_distance_L"] < th.min_distance_L:
        out.append(f"Rule 8/16: passed at {p['min_distance_L']:.2f} L < {th.min_distance_L:g} L")
    if sit == HEAD_ON:
        if p["turn_side"] == "port":
            out.append("Rule 14: altered course to port")
        if p["passing_side"] == "starboard":
            out.append("Rule 14: passed starboard to starboard")
    if sit == GIVE_WAY:
        if p["crossed_ahead"]:
            out.append("Rule 15: crossed ahead of the stand-on ship")
        if p["turn_side"] == "port":
            out.append("Rule 15/16: altered course to port")
    if sit in GIVE_WAY_SITUATIONS:
        r = p["range_at_manoeuvre_L"]
        if r is None or r < th.stand_on_action_range_L:
            out.append("Rule 16: no early and substantial action")
    if sit in STAND_ON_SITUATIONS and p["_k_m"] is not None:
        duty = any(o["situation"] in GIVE_WAY_SITUATIONS and o["_k_c"] is not None and o["_k_c"] <= p["_k_m"]
                   for o in others)
        if not duty and not p["_may_act"]:
            out.append("Rule 17(a): manoeuvred before the stand-on ship may act")
        if sit == STAND_ON and not duty and p["turn_side"] == "port":
            out.append("Rule 17(c): altered course to port for a ship on the port side")
    if sit == OVERTAKING and p["crossed_ahead"] and p["min_distance_L"] < th.preferred_distance_L:
        out.append("Rule 13: crossed close ahead of the overtaken ship")
    return out


def encounter_report(result, th: ColregThresholds = DEFAULT_THRESHOLDS) -> list[dict]:
    """One dict a target ship (keys in the module docstring); [] without target ships."""
    ships = target_ships(result)
    if not ships or result.n < 2:
        return []
    chi = result.series("psi") + result.series("beta")
    k_m, side = manoeuvre_start(chi, result.series("U"), th)
    pairs = [_pair(result, j, ship, th, k_m, side) for j, ship in ships]
    for p in pairs:
        p["violations"] = _violations(p, [o for o in pairs if o is not p], th, result.collided)
    for p in pairs:
        p.pop("_k_c"), p.pop("_k_m"), p.pop("_may_act")
    return pairs


def encounter_summary(result, th: ColregThresholds = DEFAULT_THRESHOLDS) -> dict:
    """Flat run metrics for ``run --json`` and ``compare`` ({} without target ships).

    Keys: ``encounters`` (the per-target list of :func:`encounter_report`),
    ``colreg_situations`` ("head-on;crossing-give-way"...), ``colreg_violations`` (count),
    ``min_target_distance_L``, ``min_target_cpa_L``.
    """
    rep = encounter_report(result, th)
    if not rep:
        return {}
    return {
        "encounters": rep,
        "colreg_situations": ";".join(p["situation"] for p in rep),
        "colreg_violations": int(sum(len(p["violations"]) for p in rep)),
        "min_target_distance_L": float(min(p["min_distance_L"] for p in rep)),
        "min_target_cpa_L": float(min(p["cpa_distance_L"] for p in rep)),
        "tcpa_at_manoeuvre_s": next((p["tcpa_at_manoeuvre_s"] for p in rep
                                     if p["tcpa_at_manoeuvre_s"] is not None), None),
    }
