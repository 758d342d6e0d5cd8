"""The contracts every plant, guidance law, autopilot and controller follows.

* A **plant** is a :class:`shipgnc.models.base.SymbolicPlant`: a frozen dataclass of parameters with
  ``symbolic_derivatives``, ``observe``, ``state_names``, ``input_names`` and actuator limits.
* A **controller** is reset once per run and then called at every sampling instant:

  ``reset(scenario, plant, seed)`` creates all internal state (integrators, warm starts, the
  path tracker); ``__call__(t, obs) -> (command, info)`` returns the command
  ``(delta_c rad, n_c rev/s)`` and a dict of floats worth plotting (psi_d, U_d, y_e, s, ...).
* A **guidance** law maps an observation to references ``(psi_d rad, U_d m/s, info)``; an
  **autopilot** maps references and the observation to the command. :class:`Cascade` composes
  them into a controller.
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from shipgnc.models.base import Observation

Info = dict[str, float]


@runtime_checkable
class Controller(Protocol):
    """A complete controller: observation -> (rudder, propeller) command and info."""
    name: str

    def reset(self, scenario, plant, seed: int | None = None) -> None: ...

    def __call__(self, t: float, obs: Observation) -> tuple[tuple[float, float], Info]: ...


@runtime_checkable
class Guidance(Protocol):
    """A guidance law: observation -> (psi_d rad, U_d m/s, info)."""
    def reset(self, scenario, plant, seed: int | None = None) -> None: ...

    def __call__(self, t: float, obs: Observation) -> tuple[float, float, Info]: ...


@runtime_checkable
class Autopilot(Protocol):
    """An autopilot: observation and references -> (command, info)."""
    def reset(self, scenario, plant, seed: int | None = None) -> None: ...

    def __call__(self, t: float, obs: Observation, psi_d: float, U_d: float) -> tuple[tuple[float, float], Info]: ...


class Cascade:
    """Guidance followed by an autopilot: the controller of Figure 1 of the paper."""

    def __init__(self, name: str, guidance: Guidance, autopilot: Autopilot, params: dict[str, Any] | None = None):
        self.name = name
        self.guidance = guidance
        self.autopilot = autopilot
        self.params = dict(params or {})

    def reset(self, scenario, plant, seed: int | None = None) -> None:
        self.guidance.reset(scenario, plant, seed)
        self.autopilot.reset(scenario, plant, seed)

    def __call__(self, t: float, obs: Observation):
        psi_d, U_d, info = self.guidance(t, obs)
        command, ainfo = self.autopilot(t, obs, psi_d, U_d)
        info.update(ainfo)
        info["psi_d"] = psi_d
        info["U_d"] = U_d
        return command, info

    def describe(self) -> dict[str, Any]:
        out = {"name": self.name}
        for part in ("guidance", "autopilot"):
            obj = getattr(self, part)
            out[part] = {"type": type(obj).__name__, **getattr(obj, "params", {})}
        return out
