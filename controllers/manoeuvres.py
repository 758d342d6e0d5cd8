"""Standard free-running manoeuvres (ITTC 7.5-04-02-01) as open-loop controllers.

Each test is a controller -- a rudder logic with the shaft held at the straight-line value of
the approach speed (constant-rpm test, as ITTC prescribes) -- run by the one simulation loop,
:func:`shipgnc.core.simulator.simulate`, so the rudder servo, its rate limit and saturation are
those of the plant's actuator model, and the outcome is an ordinary
:class:`~shipgnc.core.result.Result`. Its ``metadata["manoeuvre"]`` holds ``kind``, ``plant``,
``settings`` (SI, radians) and the ITTC ``figures`` of :mod:`shipgnc.core.manoeuvre_metrics`.

* **zigzag a/b** (:class:`ZigzagController`) -- rudder to +a (starboard); whenever the heading
  change passes +b the rudder is reversed to -a, and when it passes -b back to +a.
* **turning circle** (:class:`RudderStep`) -- rudder to a and held.
* **pull-out** (:class:`RudderStep` with a release time) -- rudder a, then midship.

A controller ends the run by setting ``terminated`` (the simulator's "completed" status); the
zigzag does so after ``n_reversals`` reversals plus a third of the time to the first.
"""
from __future__ import annotations

import math

from shipgnc.core.manoeuvre_metrics import pull_out_figures, turning_figures, zigzag_figures
from shipgnc.core.path import WaypointPath
from shipgnc.core.scenario import Scenario, SimulationSettings
from shipgnc.core.simulator import simulate

#: longest record a manoeuvre function simulates (samples), against runaway durations
MAX_SAMPLES = 200_000
#: default cap on an automatic record length (s, at the plant's own time scale: see _time_scale)
AUTO_DURATION_CAP_S = 2000.0


def _time_scale(plant, speed_mps: float) -> float:
    """How many times longer than a model's the automatic records of ``plant`` at ``speed_mps``
    may run: 1 up to 6 s a ship length (the 2.58 m models at 0.43 m/s and faster), else
    (L/U) / 6 s. A zigzag or turn takes a number of ship lengths, so a large or slow ship needs
    the time: the 325 m esso-osaka-mss at 1.2 m/s (L/U = 271 s) did not finish its 20/20 zigzag
    within 2 000 s, and its design failed inside the speed range the CLI offers."""
    return max(1.0, 10.0 * plant.hull_length_m / speed_mps / 60.0)


class ZigzagController:
    """Open-loop zigzag: rudder ``trim + side a``, reversed when the heading change passes ``side b``.

    Parameters
    ----------
    rudder_rad : float
        Rudder amplitude a (rad), > 0.
    heading_rad : float
        Heading change b (rad) at which the rudder is reversed, > 0.
    propeller_rps : float
        Shaft command held through the test (rev/s).
    first_side : {1, -1}
        +1: first rudder to starboard (positive), -1: to port.
    trim_rad : float
        Rudder about which the zigzag is made (rad); 0 for the ITTC test.
    n_reversals : int or None
        End the run (``terminated``) after this many reversals plus a third of the time to the
        first; None: run for the scenario's duration.
    """

    name = "zigzag"

    def __init__(self, rudder_rad: float, heading_rad: float, propeller_rps: float, *,
                 first_side: int = 1, trim_rad: float = 0.0, n_reversals: int | None = None):
        if not (math.isfinite(rudder_rad) and rudder_rad > 0):
            raise ValueError(f"rudder_rad must be finite and > 0, got {rudder_rad!r}")
        if not (math.isfinite(heading_rad) and heading_rad > 0):
            raise ValueError(f"heading_rad must be finite and > 0, got {heading_rad!r}")
        if first_side not in (1, -1):
            raise ValueError(f"first_side must be 1 or -1, got {first_side!r}")
        if n_reversals is not None and int(n_reversals) < 2:
            raise ValueError(f"n_reversals must be >= 2, got {n_reversals!r}")
        self.params = {"rudder_rad": float(rudder_rad), "heading_rad": float(heading_rad),
                       "propeller_rps": float(propeller_rps), "first_side": int(first_side),
                       "trim_rad": float(trim_rad), "n_reversals": n_reversals}
        self.reset()

    def reset(self, scenario=None, plant=None, seed=None) -> None:
        """Back to the first side, no reversal yet."""
        self.side = float(self.params["first_side"])
        self.switch_steps: list[int] = []
        self.psi0: float | None = None
        self.k = 0
        self.terminated = False

    def __call__(self, t, obs):
        p = self.params
        if self.psi0 is None:
            self.psi0 = obs.psi
        if self.side * (obs.psi - self.psi0) >= p["heading_rad"]:
            self.side = -self.side
            self.switch_steps.append(self.k)
        n_rev = p["n_reversals"]
        if n_rev is not None and len(self.switch_steps) >= n_rev:
            sw = self.switch_steps
            self.terminated = self.k >= sw[n_rev - 1] + max(sw[0] // 3, 1)
        self.k += 1
        return (p["trim_rad"] + self.side * p["rudder_rad"], p["propeller_rps"]), {}

    def describe(self) -> dict:
        """Parameters for the result metadata."""
        return {"name": self.name, **self.params}


class RudderStep:
    """Rudder ``rudder_rad`` from t = 0, back to midship at ``release_s`` (None: held).

    Parameters
    ----------
    rudder_rad : float
        Rudder angle (rad, positive to starboard).
    propeller_rps : float
        Shaft command held through the test (rev/s).
    release_s : float or None
        Time (s) from which the rudder is midship (pull-out test).
    """

    name = "rudder-step"

    def __init__(self, rudder_rad: float, propeller_rps: float, release_s: float | None = None):
        self.params = {"rudder_rad": float(rudder_rad), "propeller_rps": float(propeller_rps),
                       "release_s": release_s}

    def reset(self, scenario=None, plant=None, seed=None) -> None:
        """Stateless."""

    def __call__(self, t, obs):
        p = self.params
        release = p["release_s"]
        # half a sample of tolerance so that the release falls on the intended sample
        held = release is None or t < release - 1e-9
        return (p["rudder_rad"] if held else 0.0, p["propeller_rps"]), {}

    def describe(self) -> dict:
        """Parameters for the result metadata."""
        return {"name": self.name, **self.params}


def manoeuvre_scenario(plant, kind: str, speed_mps: float, duration_s: float, dt_s: float,
                       substeps: int) -> Scenario:
    """The scenario of a manoeuvre: start at the origin heading north, no obstacles, no arrival."""
    _positive(speed_mps, "speed_mps")
    _positive(dt_s, "dt_s")
    _positive(duration_s, "duration_s")
    if int(substeps) < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps!r}")
    if duration_s / dt_s > MAX_SAMPLES:
        raise ValueError(f"duration_s / dt_s = {duration_s / dt_s:.0f} samples exceeds {MAX_SAMPLES}")
    # a straight reference line along the approach course: cross-track error = drift off it
    path = WaypointPath(((0.0, 0.0), (max(1.0, 2.0 * speed_mps * duration_s), 0.0)), speed_mps)
    return Scenario(name=f"{kind}-{plant.name}", duration_s=float(duration_s), plant=plant.name,
                    initial_position_m=(0.0, 0.0), initial_heading_rad=0.0,
                    initial_speed_mps=float(speed_mps), path=path,
                    simulation=SimulationSettings(control_period_s=float(dt_s), substeps=int(substeps),
                                                  stop_on_arrival=False),
                    current_ned_mps=tuple(getattr(plant, "current_ned_mps", (0.0, 0.0))),
                    description=f"ITTC {kind} test on {plant.name}")


class ManoeuvreFailed(RuntimeError):
    """A manoeuvre whose simulation failed numerically (diverged, non-finite): not bad input."""


def _run(plant, kind, controller, settings, speed_mps, duration_s, dt_s, substeps):
    scenario = manoeuvre_scenario(plant, kind, speed_mps, duration_s, dt_s, substeps)
    result = simulate(scenario, controller, plant, seed=None)
    if not result.success:
        raise ManoeuvreFailed(f"the {kind} test failed: {result.message}")
    result.metadata["manoeuvre"] = {"kind": kind, "plant": plant.name, "settings": settings}
    return result


def _check_rudder(plant, rudder_deg: float, name: str = "rudder_deg", *, allow_negative: bool) -> float:
    a = math.radians(float(rudder_deg))
    limit = plant.actuators.rudder_max_rad
    if not (math.isfinite(a) and a != 0.0 and (allow_negative or a > 0) and abs(a) <= limit + 1e-12):
        sign = "non-zero" if allow_negative else "> 0"
        raise ValueError(f"{name} must be {sign} and within the plant's rudder limit "
                         f"{math.degrees(limit):g} deg, got {rudder_deg!r}")
    return a


def zigzag(plant, rudder_deg: float = 20.0, heading_deg: float | None = None, *,
           speed_mps: float = 0.5, duration_s: float | None = None, dt_s: float = 0.1,
           substeps: int = 2, first_side: int = 1, n_reversals: int = 4):
    """Zigzag a/b test (``rudder_deg``/``heading_deg``; b defaults to a); returns a Result.

    Parameters
    ----------
    plant : SymbolicPlant
        Any registered plant.
    rudder_deg, heading_deg : float
        Rudder amplitude a and heading switch b (deg), both > 0, a <= the rudder limit.
    speed_mps : float
        Approach speed (m/s); the shaft is held at the straight-line value.
    duration_s : float or None
        Record length (s). Default: until ``n_reversals`` reversals plus a third of the time to
        the first, capped at 2000 s (times (L/U) / 6 s for a ship slower than 6 s a length).
    dt_s, substeps : float, int
        Sampling period (s) of the rudder logic and the log; RK4 steps per sample.
    first_side : {1, -1}
        +1: first rudder to starboard (positive), -1: to port.
    n_reversals : int
        Rudder reversals to run for when ``duration_s`` is None (>= 2).
    """
    _positive(speed_mps, "speed_mps")
    a = _check_rudder(plant, rudder_deg, allow_negative=False)
    b = math.radians(_positive(rudder_deg if heading_deg is None else heading_deg, "heading_deg"))
    n_c = plant.propeller_for_speed(speed_mps)
    auto = duration_s is None
    ctrl = ZigzagController(a, b, n_c, first_side=first_side, n_reversals=int(n_reversals) if auto else None)
    # automatic: the plant's time scale, within MAX_SAMPLES samples of dt_s
    limit_s = (min(AUTO_DURATION_CAP_S * _time_scale(plant, speed_mps), MAX_SAMPLES * dt_s) if auto
               else float(duration_s))
    settings = {"rudder_rad": a, "heading_rad": b, "speed_mps": speed_mps, "dt_s": dt_s,
                "substeps": substeps, "first_side": first_side, "propeller_rps": n_c}
    result = _run(plant, "zigzag", ctrl, settings, speed_mps, limit_s, dt_s, substeps)
    if auto and len(ctrl.switch_steps) < int(n_reversals):
        why = (f"the record's limit of {MAX_SAMPLES} samples of dt_s = {dt_s:g} s; a larger dt_s allows a longer one"
               if limit_s == MAX_SAMPLES * dt_s else "heading_deg too large for this rudder?")
        raise ValueError(f"zigzag did not reach {n_reversals} rudder reversals within {limit_s:g} s "
                         f"at {speed_mps:g} m/s ({why})")
    psi = result.series("psi")
    result.metadata["manoeuvre"]["figures"] = zigzag_figures(
        result.time, psi - psi[0], result.series("delta_c"), b, first_side)
    return result


def turning_circle(plant, rudder_deg: float = 35.0, *, speed_mps: float = 0.5,
                   duration_s: float | None = None, dt_s: float = 0.1, substeps: int = 2):
    """Turning circle with the rudder at ``rudder_deg`` (positive: starboard) from t = 0.

    ``duration_s`` defaults to the time for about 540 deg of heading change (estimated from
    the yaw rate after a probe of 60 s or 10 ship lengths, whichever is longer), capped at
    2000 s; returns a Result.
    """
    _positive(speed_mps, "speed_mps")
    a = _check_rudder(plant, rudder_deg, allow_negative=True)
    n_c = plant.propeller_for_speed(speed_mps)
    if duration_s is None:
        probe_s = max(60.0, 10.0 * plant.hull_length_m / speed_mps)
        probe = _run(plant, "turning", RudderStep(a, n_c), {}, speed_mps, probe_s, dt_s, substeps)
        rate = abs(probe.series("r")[-1])
        duration_s = min(AUTO_DURATION_CAP_S * _time_scale(plant, speed_mps), MAX_SAMPLES * dt_s,
                         max(probe_s, 1.4 * 3 * math.pi / max(rate, 1e-4)))
    settings = {"rudder_rad": a, "speed_mps": speed_mps, "dt_s": dt_s, "substeps": substeps,
                "propeller_rps": n_c}
    result = _run(plant, "turning", RudderStep(a, n_c), settings, speed_mps, duration_s, dt_s, substeps)
    result.metadata["manoeuvre"]["figures"] = turning_figures(result.time, result.observed,
                                                              math.copysign(1.0, a))
    return result


def pull_out(plant, rudder_deg: float = 20.0, *, speed_mps: float = 0.5, turn_s: float = 120.0,
             release_s: float = 120.0, dt_s: float = 0.1, substeps: int = 2):
    """Pull-out test: ``rudder_deg`` for ``turn_s`` seconds, then midship for ``release_s``."""
    _positive(speed_mps, "speed_mps")
    a = _check_rudder(plant, rudder_deg, allow_negative=True)
    _positive(turn_s, "turn_s")
    _positive(release_s, "release_s")
    n_c = plant.propeller_for_speed(speed_mps)
    settings = {"rudder_rad": a, "speed_mps": speed_mps, "dt_s": dt_s, "substeps": substeps,
                "turn_s": turn_s, "release_s": release_s, "propeller_rps": n_c}
    result = _run(plant, "pullout", RudderStep(a, n_c, release_s=turn_s), settings, speed_mps,
                  turn_s + release_s, dt_s, substeps)
    result.metadata["manoeuvre"]["figures"] = pull_out_figures(result.time, result.series("r"), turn_s)
    return result


def figures(result) -> dict:
    """The ITTC figures of merit of a manoeuvre Result (SI units, radians)."""
    try:
        return result.metadata["manoeuvre"]["figures"]
    except KeyError:
        raise ValueError("not a manoeuvre result (no metadata['manoeuvre']['figures'])") from None


def figures_in_degrees(figs: dict) -> dict:
    """Figures with angles in degrees and rates in deg/s (for tables and JSON)."""
    out = {}
    for key, value in figs.items():
        if key.endswith("_rad"):
            out[key[:-4] + "_deg"] = math.degrees(value)
        elif key.endswith("_rad_s"):
            out[key[:-6] + "_deg_s"] = math.degrees(value)
        else:
            out[key] = value
    return out


def _positive(value, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value
