"""Per-plant controller design: every controller's parameters derived from the plant it steers.

One design step a plant and speed (:func:`plant_design`), then one rule a controller
(:func:`controller_parameters`):

1. **Identification.** A 20/20 zigzag (starboard first) of the plant at the design speed
   (:func:`shipgnc.controllers.manoeuvres.zigzag`, 10 Hz), fitted by the project's Nomoto fit
   (:class:`shipgnc.models.identification.nomoto.NomotoFit`, shooting, n1 = 1; ``free_n1`` if
   the ship is course-unstable) gives the design model (K, T, n3, b0) of eq. (7).
2. **Turning.** A 35 deg starboard turning circle at the design speed gives the steady turning
   radius R = D_steady / 2 (m) and the steady full-rudder turning rate r_max (rad/s).
3. **Rules** (ours; on the paper's ship they return the paper's values within the
   identification error, see docs/MODELS.md):

   * SMC (eq. 10): lambda = 0.1 rad/s x (T_paper / T) and K_d = 0.4 (the paper's lambda T and
     K_d, kept per unit of the ship's own time constant); eta = K x (1 deg/s / K_paper), i.e.
     the switching term always uses eta/K = 8.86 deg of rudder, the paper's eta = 1 read in
     deg/s like its n3 (in rad/s it would ask for 507 deg of rudder); eta is raised to
     1.5 |b0| if the bias would otherwise defeat the reaching condition |b0| < eta (eq. 9);
     boundary layer phi = eta / 2 (the inside-layer gain eta/phi = 2 of the previous default,
     phi = 0.5 with eta = 1 rad/s), narrow enough that |s| leaves the layer in transients and
     slides back, which the previous 0.5 rad/s never did (max |s|/phi < 1);
     reference model on, omega 0.3 rad/s x min(1, max(T_paper / T, r_max / r_max,paper)),
     its rate limited to 0.8 r_max / r_design (80 % of the *plant's* full-rudder turning rate;
     the design model over-predicts it because it knows no speed loss in the turn). The
     reference is scaled by the faster of the two ratios because a long T can come with a large
     K: tanker-model identifies with T = 34 s but turns at full rudder 3 times faster than the
     paper's design model, and the reference scaled by T alone (0.067 rad/s) delayed every
     avoidance correction by some 30 s (24 of 120 random fields collided with the reach rule,
     4 with this rule; issue 11's Monte Carlo study found it). r_max,paper is the steady rate
     of the paper's design model at the same full rudder.
   * Vector field (eq. 11): Delta = R; LOS: look-ahead R (min R/2, max 2R).
   * Waypoint switching (every SMC stack): switch_radius_m = the advance A of the 35 deg
     turning circle, the wheel-over point of a 90 deg turn: the guidance takes up the next leg
     one advance before the waypoint. The reach rule of the avoidance looks along the desired
     velocity, which turns to the next leg only when the tracker switches; switching at the
     waypoint itself let an obstacle across the next leg first be seen closer than the advance.
     A stress run over multi-leg paths (2-3 turns of 20-120 deg, an obstacle across a leg with
     its ConfP 0.5 L to 10 L after the waypoint, 33 layouts a plant on paper-tanker,
     tanker-model, kvlcc2 and nomoto) collided in 9 of 132 designed runs with the switch at the
     waypoint and in 1 of 132 with it at A (the factory controller given the same switch
     radius: 5 and 0).
   * NMPC and LTV-MPC: the identified model as their internal prediction model.

Designs are cached in-process, and on disk under ``cache_dir()/design`` keyed by a hash of the
plant's parameters (``plant.describe()``), the speed, :data:`DESIGN_VERSION` and the source of
the modules the design runs (this one, the manoeuvres, the fit, the simulator, the plant's), so
a code change never serves a stale design.
"""
from __future__ import annotations

import functools
import hashlib
import importlib
import json
import math
import os
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

from shipgnc.controllers.casadi_cache import cache_dir
from shipgnc.controllers.manoeuvres import turning_circle, zigzag
from shipgnc.core.registry import make_controller, make_plant
from shipgnc.core.result import jsonable
from shipgnc.models.equations import nomoto_rate
from shipgnc.models.identification.nomoto import NomotoFit
from shipgnc.models.nomoto import PAPER_NOMOTO, NomotoParams
from shipgnc.models.testlog import log_from_result

#: bump when a rule changes: invalidates the on-disk cache
DESIGN_VERSION = 3
PAPER_LAMBDA_RAD_S, PAPER_KD, PAPER_ETA_DEG_S = 0.1, 0.4, 1.0
REFERENCE_OMEGA_PAPER_RAD_S = 0.3
RATE_FRACTION = 0.8
SMC_CONTROLLERS = ("vf-smc", "los-smc", "ilos-smc", "los-smc-vo")
MPC_CONTROLLERS = ("nmpc", "ltv-mpc")

_MEMORY: dict[str, "PlantDesign"] = {}
#: design records by plant object (identity), controller and speed: a campaign builds thousands of
#: controllers on one memoised plant, and the content key of plant_design (the plant's describe()
#: hashed) costs more than the controller itself. The plant is kept with its entry, so an id is
#: never reused for another object while the entry lives.
_BY_PLANT: dict[tuple, tuple] = {}
_BY_PLANT_MAX = 256


@dataclass(frozen=True)
class PlantDesign:
    """What the design step measured on one plant at one speed (SI, radians).

    Parameters
    ----------
    plant : str
        Registry name.
    speed_mps : float
        Design speed (m/s).
    model : NomotoParams
        Identified eq. (7) model.
    fit : dict
        Standard errors and heading RMS of the fit.
    turning_radius_m, full_rudder_rate_rad_s, tactical_diameter_m, advance_m : float
        From the 35 deg turning circle.
    key : str
        Cache key (hash of plant parameters, speed, rule version).
    """

    plant: str
    speed_mps: float
    model: NomotoParams
    fit: dict
    turning_radius_m: float
    full_rudder_rate_rad_s: float
    tactical_diameter_m: float
    advance_m: float
    key: str

    def to_dict(self) -> dict:
        """JSON-ready record."""
        d = asdict(self)
        d["model"] = asdict(self.model)
        return jsonable(d)


def design_speed(plant) -> float:
    """The plant's design speed (m/s): ``plant.design_speed_mps`` if it has one, else 0.5."""
    return float(getattr(plant, "design_speed_mps", 0.5))


@functools.lru_cache(maxsize=None)
def _source_digest(module_names: tuple[str, ...]) -> str:
    """Hash of the source of the modules a design depends on: a code change invalidates the cache."""
    h = hashlib.sha256()
    for name in module_names:
        path = getattr(sys.modules.get(name) or importlib.import_module(name), "__file__", None)
        if path:
            h.update(Path(path).read_bytes())
    return h.hexdigest()[:16]


def _key(plant, speed_mps: float) -> str:
    modules = (__name__, zigzag.__module__, NomotoFit.__module__, "shipgnc.models.identification.rate_model",
               "shipgnc.core.simulator", "shipgnc.models.base", type(plant).__module__)
    blob = json.dumps({"plant": jsonable(plant.describe()), "speed": round(float(speed_mps), 9),
                       "version": DESIGN_VERSION, "source": _source_digest(modules)},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def plant_design(plant, speed_mps: float | None = None, *, use_disk: bool = True) -> PlantDesign:
    """Identify and measure ``plant`` (a plant object or a registry name) at ``speed_mps``."""
    if isinstance(plant, str):
        plant = make_plant(plant)
    speed = design_speed(plant) if speed_mps is None else float(speed_mps)
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed_mps must be finite and > 0, got {speed_mps!r}")
    key = _key(plant, speed)
    if key in _MEMORY:
        return _MEMORY[key]
    path = cache_dir() / "design" / f"{key}.json"
    if use_disk and path.is_file():
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
            found = PlantDesign(**{**d, "model": NomotoParams(**d["model"])})
            _MEMORY[key] = found
            return found
        except (ValueError, TypeError, KeyError):
            pass  # a stale or damaged entry is recomputed and overwritten
    found = _measure(plant, speed, key)
    _MEMORY[key] = found
    if use_disk:
        _write_atomic(path, json.dumps(found.to_dict(), allow_nan=False))
    return found


def _write_atomic(path, text: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs the recomputation


def _dt_for(plant, speed: float) -> float:
    """Sampling period: 10 Hz on a model, Froude-scaled (about L/U / 50) on a large ship."""
    return float(min(1.0, max(0.1, round(plant.hull_length_m / speed / 50.0, 1))))


def _measure(plant, speed: float, key: str) -> PlantDesign:
    dt = _dt_for(plant, speed)
    record = log_from_result(zigzag(plant, 20.0, speed_mps=speed, dt_s=dt))
    try:
        fit = NomotoFit().fit(record)
    except ValueError:  # course-unstable: let n1 follow the data
        fit = NomotoFit(free_n1=True).fit(record)
    model = fit.to_params()
    turn = turning_circle(plant, 35.0, speed_mps=speed, dt_s=dt).metadata["manoeuvre"]["figures"]
    return PlantDesign(plant=plant.name, speed_mps=speed, model=model,
                       fit={"K_std_per_s": fit.K_std_, "T_std_s": fit.T_std_, "n3_std": fit.n3_std_,
                            "heading_rms_rad": fit.train_rms_rad_, "dt_s": dt},
                       turning_radius_m=0.5 * float(turn["steady_turning_diameter_m"]),
                       full_rudder_rate_rad_s=abs(float(turn["steady_turning_rate_rad_s"])),
                       tactical_diameter_m=abs(float(turn["tactical_diameter_m"])),
                       advance_m=abs(float(turn["advance_m"])), key=key)


def _model_rate(model: NomotoParams, rudder_rad: float) -> float:
    """Steady |r| of eq. (7) at ``rudder_rad``: the root of n3 r^3 + n1 r = K delta (bisection)."""
    target = abs(model.K_per_s * rudder_rad)
    lo, hi = 0.0, max(target, 1e-6) * 4 + 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        # r_dot of eq. (7) with T = 1 at |delta|: positive below the steady rate
        if nomoto_rate(mid, target, 1.0, 1.0, model.n3_s2_per_rad2, abs(model.n1)) > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def smc_parameters(d: PlantDesign, rudder_max_rad: float) -> dict:
    """The SMC rule of the module docstring: (lam, K_d, eta, boundary_layer, reference model)."""
    m = d.model
    time_ratio = PAPER_NOMOTO.T_s / m.T_s
    paper_rate = _model_rate(PAPER_NOMOTO, rudder_max_rad)
    rate_ratio = d.full_rudder_rate_rad_s / paper_rate if paper_rate > 0 else time_ratio
    omega_ratio = min(1.0, max(time_ratio, rate_ratio))
    eta = abs(m.K_per_s) * math.radians(PAPER_ETA_DEG_S) / PAPER_NOMOTO.K_per_s
    eta = max(eta, 1.5 * abs(m.b0_rad_s))
    design_rate = _model_rate(m, rudder_max_rad)
    fraction = min(1.0, RATE_FRACTION * d.full_rudder_rate_rad_s / design_rate) if design_rate > 0 else RATE_FRACTION
    return {"model": asdict(m), "lam": PAPER_LAMBDA_RAD_S * time_ratio, "K_d": PAPER_KD, "eta": eta,
            "boundary_layer": 0.5 * eta, "reference_model": True,
            "reference_omega_rad_s": REFERENCE_OMEGA_PAPER_RAD_S * omega_ratio,
            "reference_rate_fraction": fraction}


def controller_parameters(d: PlantDesign, controller: str, rudder_max_rad: float = math.radians(35.0)) -> dict:
    """Designed keyword parameters of ``controller`` ({} for a controller without a rule)."""
    R = d.turning_radius_m
    if controller in SMC_CONTROLLERS:
        out = smc_parameters(d, rudder_max_rad)
        out["switch_radius_m"] = d.advance_m   # the wheel-over point (module docstring)
        if controller == "vf-smc":
            out["delta_m"] = R
        else:
            out.update(lookahead_m=R, lookahead_min_m=0.5 * R, lookahead_max_m=2.0 * R)
        return out
    if controller in MPC_CONTROLLERS:
        return {"model": asdict(d.model)}
    return {}


def design(plant, controller: str, speed_mps: float | None = None) -> dict:
    """The design record of ``controller`` on ``plant``: parameters, measurements and rules."""
    if isinstance(plant, str):
        plant = make_plant(plant)
    ident = (id(plant), controller, None if speed_mps is None else float(speed_mps))
    hit = _BY_PLANT.get(ident)
    if hit is None or hit[0] is not plant:
        # kept as JSON text: the record is JSON-ready, and loading a fresh copy costs half a deepcopy
        hit = (plant, json.dumps(_design(plant, controller, speed_mps)))
        if len(_BY_PLANT) >= _BY_PLANT_MAX:
            _BY_PLANT.clear()
        _BY_PLANT[ident] = hit
    return json.loads(hit[1])


def _design(plant, controller: str, speed_mps: float | None) -> dict:
    if controller not in SMC_CONTROLLERS + MPC_CONTROLLERS:  # nothing to measure for it
        return {"plant": plant.name, "controller": controller, "speed_mps": speed_mps, "parameters": {},
                "measured": None, "rule": "none (no rule for this controller)"}
    d = plant_design(plant, speed_mps)
    params = controller_parameters(d, controller, plant.actuators.rudder_max_rad)
    return jsonable({"plant": plant.name, "controller": controller, "speed_mps": d.speed_mps,
                     "parameters": params, "measured": d.to_dict(), "rule": "controllers/design.py"})


def make_designed_controller(name: str, scenario, plant=None, **overrides):
    """A controller with the per-plant design, then ``[controller.NAME]`` of the scenario, then ``overrides``.

    The record of what came from where is attached as ``controller.design`` (the callers copy
    it into ``Result.metadata["design"]``). A plant whose zigzag or turning circle fails gets the
    factory defaults, and the record says why.
    """
    if plant is None:
        plant = make_plant(scenario.plant)
    try:
        record = design(plant, name, scenario.path.speed_mps)
    except (ValueError, RuntimeError, ArithmeticError) as exc:  # a plant the manoeuvres cannot test
        record = {"plant": plant.name, "controller": name, "speed_mps": scenario.path.speed_mps,
                  "parameters": {}, "measured": None,
                  "rule": f"none (design failed, factory defaults used: {type(exc).__name__}: {exc})"}
    params = dict(record["parameters"])
    origin = {k: "design" for k in params}
    for source, table in (("scenario", dict(scenario.controller_params.get(name, {}))), ("override", overrides)):
        for k, v in table.items():
            params[k] = v
            origin[k] = source
    controller = make_controller(name, None, **params)
    record["origin"] = origin
    controller.design = record
    return controller
