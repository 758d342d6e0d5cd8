"""The paper's stack (``vf-smc``): vector-field guidance (eq. 11, + eq. 24 with obstacles) feeding
the integral sliding-mode heading autopilot (eq. 10) and a surge-speed controller."""
from __future__ import annotations

from shipgnc.controllers import fused as _fused  # noqa: F401  (registers the compiled twin with the kernel)
from shipgnc.controllers.smc import HeadingSMC, SMCAutopilot, SpeedPI
from shipgnc.controllers.vector_field import VectorFieldGuidance
from shipgnc.core.avoidance import AvoidanceSettings
from shipgnc.core.interfaces import Cascade
from shipgnc.core.params import ParamSchema

#: documented physical ranges of the SMC autopilot's and speed loop's parameters (ours: wide
#: enough for every ship in the registry, narrow enough that nothing overflows)
SMC_RANGES = {"lam": (0.0, 10.0, "open"), "K_d": (0.0, 100.0, "open"), "eta": (0.0, 100.0, "open"),
              "boundary_layer": (0.0, 10.0, "open"), "reference_omega_rad_s": (0.0, 10.0, "open"),
              "reference_rate_fraction": (0.0, 1.0, "open"),
              "kp_rps_per_mps": (0.0, 1000.0), "ki_rps_per_m": (0.0, 1000.0)}
#: lengths up to 1e5 m, as LOS_RANGES (Delta = R and the switch radius come from the turning circle)
VF_RANGES = {"delta_m": (0.0, 1e5, "open"), "theta_gain_per_m": (0.0, 100.0), "theta_offset": (1.0, 100.0),
             "switch_radius_m": (0.0, 1e5)}


def cascade_schema(guidance_cls, ranges: dict) -> ParamSchema:
    """Schema of a guidance class + :class:`HeadingSMC` + :class:`SpeedPI`, flat (signatures' defaults)."""
    return ParamSchema.from_callables(guidance_cls, HeadingSMC, SpeedPI, ranges={**ranges, **SMC_RANGES})


def build_cascade(name: str, schema: ParamSchema, guidance_cls, params: dict, defaults: dict | None = None) -> Cascade:
    """Check ``params`` against ``schema`` (ValueError naming ``controller.NAME.key``) and build the cascade."""
    where = f"controller.{name}"
    checked = schema.check({**(defaults or {}), **params}, where)
    if checked.get("avoidance") is not None:
        try:
            AvoidanceSettings.from_mapping(checked["avoidance"])
        except ValueError as exc:
            raise ValueError(f"{where}.{exc}") from None
    return Cascade(name, guidance_cls(**schema.split(checked, guidance_cls)),
                   SMCAutopilot(HeadingSMC(**schema.split(checked, HeadingSMC)),
                                SpeedPI(**schema.split(checked, SpeedPI))))


SCHEMA = cascade_schema(VectorFieldGuidance, VF_RANGES)


def make_vf_smc(**params) -> Cascade:
    """paper: vector-field guidance (eq. 11) + repelling field/VO (eq. 24) + integral SMC (eq. 10).

    Keyword parameters of the guidance, the SMC and the speed loop, flat (:data:`SCHEMA`).
    """
    return build_cascade("vf-smc", SCHEMA, VectorFieldGuidance, params)


make_vf_smc.schema = SCHEMA
