"""Settings of the repelling field and its risk gate: the scenario's ``[avoidance]`` table.

The settings are data owned by the scenario (validated when a scenario is parsed); the field
itself (eqs. 16-18, 24-25) lives in :mod:`shipgnc.controllers.obstacle_field`. All values are
ours where the paper is silent (see docs/AVOIDANCE.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping


#: allowed range of each number of :class:`AvoidanceSettings` (SI; a ``*_deg`` key is checked
#: against its radian range in degrees)
_RANGES = {"amplitude_rad": (0.0, 100.0), "max_correction_rad": (0.0, math.pi),
           "escape_margin_rad": (0.0, 0.5), "give_way_turn_rad": (0.0, math.pi / 2),
           "domain_margin_m": (0.0, 1e3), "slow_speed_ratio": (0.05, 1.0),
           "awareness_m": (0.0, 1e4), "horizon_lengths": (0.0, 1e3)}
#: equal ``[avoidance]`` tables -> their (class, settings) (see AvoidanceSettings.from_mapping)
_FROM_MAPPING: dict[tuple, tuple[type, Any]] = {}


@dataclass(frozen=True)
class AvoidanceSettings:
    """Repelling field and risk-gate settings (all ours where the paper is silent).

    Parameters
    ----------
    enabled : bool
        Add the repelling field at all (``--no-avoidance`` switches it off).
    risk_gate : bool
        Gate each obstacle's field by the VO test of eq. (25) (``--no-risk`` switches it off;
        then f_i = 1 everywhere, the paper's cases b and d).
    amplitude_rad : float
        A of eq. (17): course correction (rad) per unit Gaussian value. Ours: 4 rad, so the
        correction reaches psi_r_max where G >= 0.39 (about 1.4 sigma from the centre).
    max_correction_rad : float
        psi_r_max, bound of one obstacle's correction (rad). Ours: 90 deg.
    domain_margin_m : float
        Clearance margin added to the conflict-position ellipse beyond the obstacle and the
        hull's half-diagonal (m). Ours: 0.5 m (about one beam).
    slow_speed_ratio : float
        U_d / path speed while an obstacle is near and ahead (the paper's ship slows before
        obstacles). Ours: 0.8 (slower makes the tanker's yaw response slower too: its time
        scale is L/U).
    awareness_m : float
        An obstacle is "near" when the ship is within its ConfP semi-major axis plus this (m).
    gate_velocity : str
        Velocity tested in eq. (21): "desired" (chi_v, default), "actual" (the ship's course
        over ground, the literal reading) or "either".
    bound : str
        With the gate on: "cone-edge" (default) bounds the correction by the turn that leaves the
        VO cone; "radial" uses the ungated radial bound also with the gate.
    escape_margin_rad : float
        Extra turn beyond the cone edge (rad). Ours: 10 deg, for the tanker's heading lag.
    variant : str
        "reach" (default, ours): the paper's gated Gaussian correction, plus a guaranteed reach:
        once the desired velocity would enter an obstacle's ConfP within the horizon, the course
        is at least the nearest one that enters no ConfP within the horizon (the cone edge) plus
        ``escape_margin_rad``, whatever sigma is. "literal": the paper's correction alone (its
        reach is set by sigma) with the earlier ConfP rule for rectangles; for reproduction.
    horizon_lengths : float
        The reach horizon as a distance in own-ship lengths sailed at the current speed
        (time horizon = horizon_lengths L / U). Ours: 10 L, more than the advance of every
        built-in plant at 35 deg rudder (largest: paper-tanker, 15.2 m = 5.9 L; docs/AVOIDANCE.md).
    vo_velocity : str
        "relative" (default): eq. (21) tests the own velocity minus the obstacle's (the VO
        literature's reading for moving obstacles); "absolute": the obstacle's velocity is
        ignored (the static-obstacle VO, kept to show what the relative form buys).
    give_way_turn_rad : float
        Give-way turn (ours, COLREG rules 8(b), 14): while the own ship meets a target ship
        head-on (as classified and latched by the rules, up to 19 L away) and the vector-field
        course would run into a risk of collision with it, the course the field corrects is at
        least this much to starboard of the path's, until the ship is 3 L to starboard of its
        path (the MPCs' offset), then parallel to it, until the rules release the target: an
        early action "large enough to be readily apparent", rather than only the turn the reach
        rule needs once the target is within its horizon. Not for give-way crossings (measured
        worse on kvlcc2, docs/ENCOUNTERS.md). Ours: 30 deg; 0 switches it off. Only with the
        COLREG rules (variant "reach").
    sweep_static : bool
        The turn sweep covers the static obstacles too, not only target ships (ours, variant
        "reach" with the gate; moving circles, rectangles and polygons stay outside it): the
        course the field corrects is the first course on the ship's turn from its
        own course to the vector-field course that leads into a ConfP within the horizon, so a
        sluggish ship turning back to its path after one obstacle does not sail into the next
        one while the desired course still misses it (docs/AVOIDANCE.md, "The turn sweep over
        static obstacles"). Default on; false: the sweep covers target ships only, as before.
    """

    enabled: bool = True
    risk_gate: bool = True
    amplitude_rad: float = 4.0
    max_correction_rad: float = math.pi / 2
    domain_margin_m: float = 0.5
    slow_speed_ratio: float = 0.8
    awareness_m: float = 8.0
    gate_velocity: str = "desired"
    bound: str = "cone-edge"
    escape_margin_rad: float = math.radians(10.0)
    variant: str = "reach"
    horizon_lengths: float = 10.0
    vo_velocity: str = "relative"
    give_way_turn_rad: float = math.radians(30.0)
    sweep_static: bool = True

    _DEG_KEYS = {"amplitude_deg": "amplitude_rad", "max_correction_deg": "max_correction_rad",
                 "escape_margin_deg": "escape_margin_rad", "give_way_turn_deg": "give_way_turn_rad"}

    def __post_init__(self) -> None:
        if self.bound not in ("cone-edge", "radial"):
            raise ValueError(f"avoidance.bound: {self.bound!r} not allowed; allowed: 'cone-edge', 'radial'")
        if self.gate_velocity not in ("desired", "actual", "either"):
            raise ValueError(f"avoidance.gate_velocity: {self.gate_velocity!r} not allowed; "
                             "allowed: 'desired', 'actual', 'either'")
        if self.variant not in ("reach", "literal"):
            raise ValueError(f"avoidance.variant: {self.variant!r} not allowed; allowed: 'reach', 'literal'")
        if self.vo_velocity not in ("relative", "absolute"):
            raise ValueError(f"avoidance.vo_velocity: {self.vo_velocity!r} not allowed; allowed: 'relative', 'absolute'")
        for key in ("enabled", "risk_gate", "sweep_static"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"avoidance.{key}: expected true or false")
        for key, (lo, hi) in _RANGES.items():
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ValueError(f"avoidance.{key}: {v!r} out of range [{lo}, {hi}]")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "AvoidanceSettings":
        """From a scenario ``[avoidance]`` table (degrees accepted as ``*_deg``).

        The settings are frozen, so equal tables share one instance: a table of scalars seen
        before (same keys, values and value types; ``1`` is not ``True``) is not validated again
        (every controller reset reads its scenario's table, about 5 us each).
        """
        try:
            key = tuple(sorted((k, type(v), v) for k, v in data.items()))
            hash(key)
        except TypeError:   # unhashable values (a list): built and checked as below
            key = None
        if key is not None:
            cached = _FROM_MAPPING.get(key)
            if cached is not None and cached[0] is cls:
                return cached[1]
        made = cls._from_mapping(data)
        if key is not None:
            if len(_FROM_MAPPING) >= 256:
                _FROM_MAPPING.clear()
            _FROM_MAPPING[key] = (cls, made)
        return made

    @classmethod
    def _from_mapping(cls, data: Mapping[str, Any]) -> "AvoidanceSettings":
        allowed = {f.name for f in fields(cls)} | set(cls._DEG_KEYS)
        unknown = set(data) - allowed
        if unknown:
            raise ValueError(f"avoidance: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
        kwargs = {}
        for key, value in data.items():
            if key in cls._DEG_KEYS:
                rad_key = cls._DEG_KEYS[key]
                if rad_key in data:
                    raise ValueError(f"avoidance: {key} and {rad_key} both given; give one of them")
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ValueError(f"avoidance.{key}: expected a number of degrees, got {value!r}")
                lo, hi = _RANGES[rad_key]   # checked here, under the name and in the unit the file uses
                if not (math.isfinite(value) and lo <= math.radians(value) <= hi):
                    raise ValueError(f"avoidance.{key}: {value!r} out of range "
                                     f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg")
                kwargs[rad_key] = math.radians(value)
            else:
                kwargs[key] = value
        return cls(**kwargs)
