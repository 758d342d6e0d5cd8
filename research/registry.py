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
}

CONTROLLER_DOCS: dict[str, str] = {
    "vf-smc": "paper: vector-field guidance (eq. 11) + repelling field/VO (eq. 24) + integral SMC (eq. 10)",
}


def plant_names() -> tuple[str, ...]:
    return tuple(PLANTS)


def controller_names() -> tuple[str, ...]:
    return tuple(CONTROLLERS)


def make_plant(name: str, **kwargs):
    if name not in PLANTS:
        raise ValueError(f"plant {name!r} unknown; allowed: {', '.join(PLANTS)}")
    return PLANTS[name](**kwargs)


def controller_factory(name: str) -> Callable[..., Any]:
    if name not in CONTROLLERS:
        raise ValueError(f"controller {name!r} unknown; allowed: {', '.join(CONTROLLERS)}")
    module, func = CONTROLLERS[name].split(":")
    return getattr(importlib.import_module(module), func)


def make_controller(name: str, scenario=None, **overrides):
    """A fresh controller; parameters from ``scenario.controller_params[name]`` then ``overrides``."""
    params = dict(scenario.controller_params.get(name, {})) if scenario is not None else {}
    params.update(overrides)
    return controller_factory(name)(**params)
