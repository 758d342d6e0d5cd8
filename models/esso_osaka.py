"""Published parameter set: the Esso Osaka tanker (modified Abkowitz model), Froude-scalable.

Source (see ``shared/reference/esso-osaka-abkowitz.md``): Abkowitz (1980), Trans. SNAME 88,
283-318, as transcribed by L. Moreira (2004) for the MSS toolbox (``EssoOsaka.m``) and used by
Moreira, Fossen & Guedes Soares (2007), Ocean Eng. 34. These coefficients are OUR documented
stand-in for the paper's reference [55], whose coefficients are not printed in the paper.

Coefficients are non-dimensional in the prime system I (forces by rho/2 L^2 U^2, moments by
rho/2 L^3 U^2, masses by rho/2 L^3, inertia by rho/2 L^5), so the hull can be Froude-scaled:
lengths by lambda, speeds by sqrt(lambda), shaft rate by 1/sqrt(lambda), time by sqrt(lambda).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace


@dataclass(frozen=True)
class EssoOsakaCoefficients:
    """Non-dimensional hydrodynamic coefficients (prime system I) of eqs. (26)-(27)."""

    m: float = 0.0181
    m_minus_Xudot: float = 0.0188
    m_minus_Yvdot: float = 0.0352
    Iz_minus_Nrdot: float = 0.00222
    Xvr_plus_m: float = 0.0266
    Yv: float = -0.0261
    Yr: float = 0.00365
    Nv: float = -0.0105
    Nr: float = -0.00480
    Ydelta: float = 0.00508
    Ndelta: float = -0.00283
    Y0: float = 1.90e-6
    N0: float = -0.00028
    Yrrv: float = -0.0450
    Nrrv: float = 0.00611
    Yeee: float = -0.00185
    Neee: float = 0.00116
    Xvv: float = -0.006
    Xrr: float = 0.00515
    Xee: float = -0.00224
    Xvvrr: float = -0.00715
    eta1: float = -0.962e-5
    eta2: float = -0.446e-5
    eta3: float = 0.0309e-5
    CR: float = 0.00226

    #: documented ranges (checked where a table of these fields is read: campaign plant_params):
    #: prime-system coefficients are O(1e-2); the four mass terms divide eqs. (26)-(27)
    PARAM_RANGES = {**{name: (-10.0, 10.0) for name in (
        "Xvr_plus_m", "Yv", "Yr", "Nv", "Nr", "Ydelta", "Ndelta", "Y0", "N0", "Yrrv", "Nrrv", "Yeee", "Neee",
        "Xvv", "Xrr", "Xee", "Xvvrr", "eta1", "eta2", "eta3", "CR")},
        **{name: (0.0, 10.0, "open") for name in ("m", "m_minus_Xudot", "m_minus_Yvdot", "Iz_minus_Nrdot")}}

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    def with_values(self, **values) -> "EssoOsakaCoefficients":
        """A copy with some coefficients replaced (values may be CasADi symbols)."""
        unknown = set(values) - set(self.names())
        if unknown:
            raise ValueError(f"unknown Abkowitz coefficient(s): {sorted(unknown)}; "
                             f"allowed: {', '.join(self.names())}")
        return replace(self, **values)


@dataclass(frozen=True)
class HullParticulars:
    """Dimensional particulars (SI) of one hull at one scale.

    Parameters
    ----------
    length_m, beam_m, draft_m : float
        Length between perpendiculars, breadth, draft (m).
    xG_m : float
        Longitudinal centre of gravity, forward of midship (m).
    rudder_area_m2, propeller_diameter_m : float
        Rudder area (m^2), propeller diameter (m).
    wake_fraction, thrust_coefficient_KT, rudder_flow_factor_k : float
        w, K_T and k of the rudder inflow model.
    rho_kg_m3 : float
        Water density.
    scale : float
        lambda, full-scale length / this length.
    """

    length_m: float = 325.0
    beam_m: float = 53.0
    draft_m: float = 21.73
    xG_m: float = 10.30
    rudder_area_m2: float = 119.817
    propeller_diameter_m: float = 9.10
    wake_fraction: float = 0.2
    thrust_coefficient_KT: float = 0.59
    rudder_flow_factor_k: float = 0.95
    rho_kg_m3: float = 1025.0
    scale: float = 1.0

    #: documented ranges (checked by :meth:`check` and where a table of these fields is read)
    PARAM_RANGES = {"length_m": (0.0, 1000.0, "open"), "beam_m": (0.0, 200.0, "open"),
                    "draft_m": (0.0, 100.0, "open"), "xG_m": (-500.0, 500.0),
                    "rudder_area_m2": (0.0, 1e4, "open"), "propeller_diameter_m": (0.0, 50.0, "open"),
                    "wake_fraction": (0.0, 0.95), "thrust_coefficient_KT": (0.0, 5.0, "open"),
                    "rudder_flow_factor_k": (0.0, 5.0), "rho_kg_m3": (0.0, 2000.0, "open"),
                    "scale": (0.0, 1e6, "open")}

    def check(self, where: str = "hull") -> None:
        """ValueError naming ``where.FIELD`` unless every particular is a finite number in its
        :attr:`PARAM_RANGES` (the plant divides by length, draft, rudder area, diameter)."""
        for name, rng in self.PARAM_RANGES.items():
            value = getattr(self, name)
            lo, hi = rng[0], rng[1]
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
                and lo <= value <= hi and not (len(rng) > 2 and value == lo)
            if not ok:
                left = "(" if len(rng) > 2 else "["
                raise ValueError(f"{where}.{name}: expected a finite number in {left}{lo:g}, {hi:g}], got {value!r}")

    @property
    def xG_nd(self) -> float:
        return self.xG_m / self.length_m


ESSO_OSAKA = EssoOsakaCoefficients()
ESSO_OSAKA_FULL_SCALE = HullParticulars()


def froude_scaled_particulars(length_m: float = 2.58,
                              full: HullParticulars = ESSO_OSAKA_FULL_SCALE) -> HullParticulars:
    """Particulars Froude-scaled to a hull of ``length_m`` (default: the paper's 2.58 m model).

    lambda = 325 / 2.58 = 125.97; beam 0.421 m (the paper's hull: 0.43 m).
    """
    if not (math.isfinite(length_m) and length_m > 0):
        raise ValueError(f"length_m must be finite and > 0, got {length_m!r}")
    lam = full.length_m / length_m
    return replace(full, length_m=full.length_m / lam, beam_m=full.beam_m / lam,
                   draft_m=full.draft_m / lam, xG_m=full.xG_m / lam,
                   rudder_area_m2=full.rudder_area_m2 / lam ** 2,
                   propeller_diameter_m=full.propeller_diameter_m / lam, scale=lam * full.scale)
