"""Names of the built-in plants and controllers, and their factories.

Controllers are registered as ``"module:function"`` strings so that importing the registry does
not import CasADi-heavy controllers (NMPC) until one is asked for.
"""
from __future__ import annotations

import importlib
from typing import Any, Callable

from models.abkowitz import AbkowitzPlant
from models.nomoto import NomotoPlant

PLANTS: dict[str, Callable[..., Any]] = {
    "tanker-model": AbkowitzPlant,
    "nomoto": NomotoPlant,
}

CONTROLLERS: dict[str, str] = {
    "vf-smc": "controllers.vf_smc:make_vf_smc",
    "los-smc": "controllers.los:make_los_smc",
    "ilos-smc": "controllers.los:make_ilos_smc",
    "los-smc-vo": "controllers.los:make_los_smc_vo",
    "nmpc": "controllers.nmpc:make_nmpc",
    "ltv-mpc": "controllers.ltv_mpc:make_ltv_mpc",
}

CONTROLLER_DOCS: dict[str, str] = {
    "vf-smc": "paper: vector-field guidance (eq. 11) + repelling field/VO (eq. 24) + integral SMC (eq. 10)",
    "los-smc": "baseline: LOS guidance psi_d = gamma_p - atan(y_e/Delta) + the same SMC autopilot",
    "ilos-smc": "baseline: integral LOS (Borhaug, Pavlov, Pettersen 2008) + the same SMC autopilot",
    "los-smc-vo": "baseline: LOS + the paper's repelling field/VO gate (eq. 24) + the same SMC autopilot",
    "nmpc": "baseline: CasADi NMPC, Nomoto+kinematics, multiple shooting, soft keep-out ellipses (fatrop/ipopt)",
    "ltv-mpc": "baseline: LTV-MPC on the linearised heading/cross-track model + soft keep-out, cvxpy DPP QP + OSQP",
}


def plant_names() -> tuple[str, ...]:
    """Names of the registered plants."""
    return tuple(PLANTS)


def controller_names() -> tuple[str, ...]:
    """Names of the registered controllers."""
    return tuple(CONTROLLERS)


def make_plant(name: str, **kwargs):
    """A plant by registry name; keyword arguments go to its dataclass."""
    if name not in PLANTS:
        raise ValueError(f"plant {name!r} unknown; allowed: {', '.join(PLANTS)}")
    return PLANTS[name](**kwargs)


def controller_factory(name: str) -> Callable[..., Any]:
    """The factory function of a registered controller (imported on demand)."""
    if name not in CONTROLLERS:
        raise ValueError(f"controller {name!r} unknown; allowed: {', '.join(CONTROLLERS)}")
    module, func = CONTROLLERS[name].split(":")
    return getattr(importlib.import_module(module), func)


def make_controller(name: str, scenario=None, **overrides):
    """A fresh controller; parameters from ``scenario.controller_params[name]`` then ``overrides``."""
    params = dict(scenario.controller_params.get(name, {})) if scenario is not None else {}
    params.update(overrides)
    return controller_factory(name)(**params)
