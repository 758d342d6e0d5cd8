"""The plant contract and its single symbolic definition.

A plant is a frozen dataclass of parameters (SI units, radians) that defines its dynamics once,
as a CasADi expression ``xdot = f(x, u)`` (:meth:`SymbolicPlant.symbolic_derivatives`). From that
one definition it derives

* :meth:`derivatives` -- numeric ``f(t, x, u)`` (time-invariant plants ignore ``t``);
* :meth:`step_function` -- a compiled fixed-step RK4 map ``x_{k+1} = F(x_k, u_k)`` over one
  control period with zero-order-hold input (:func:`shipgnc.models.equations.rk4`), used by
  the simulator through a CasADi ``FunctionBuffer`` (about a microsecond a call);
* :meth:`jacobians` -- exact ``A = df/dx`` and ``B = df/du`` for linear analysis and MPC.

State layout is plant-specific (``state_names``); the inputs are always
``("delta_c", "n_c")``: rudder command (rad, positive turns the ship to starboard, i.e. gives
positive yaw rate) and propeller shaft-speed command (rev/s). What a controller may see is the
:class:`Observation` returned by :meth:`observe`.
"""
from __future__ import annotations

import math
import pickle
from abc import ABC, abstractmethod
from typing import NamedTuple

import casadi as ca
import numpy as np

from shipgnc.models.equations import ground_speed_and_drift, kinematics, rk4

INPUT_NAMES = ("delta_c", "n_c")


class Observation(NamedTuple):
    """What a controller sees at a sampling instant (North-East-Down, SI units, radians).

    x, y : position north and east of the origin (m); psi : heading (rad, clockwise from north);
    u, v : surge and sway velocity (m/s, body frame); r : yaw rate (rad/s); U : speed over
    ground sqrt(u^2+v^2) (m/s); beta : drift angle atan2(v, u) (rad); delta : rudder angle (rad);
    n : propeller rate (rev/s).
    """

    x: float
    y: float
    psi: float
    u: float
    v: float
    r: float
    U: float
    beta: float
    delta: float
    n: float


OBSERVATION_FIELDS = Observation._fields
#: ``_new_observation(Observation, values)`` builds one from a tuple of the ten fields in order,
#: without the keyword handling of ``Observation(...)`` (a third of its cost; a plant's observe
#: runs every control step)
_new_observation = tuple.__new__
_FLOAT = np.dtype(float)


def observation(px, py, psi, u, v, r, delta, n, current_ned_mps) -> Observation:
    """The :class:`Observation` of one state given as floats: speed over ground and drift angle
    from the kinematics, eq. (5), in ``math`` (the scalar twin of ``ground_speed_and_drift``)."""
    gx, gy, _ = kinematics(psi, u, v, r, current_ned_mps)
    speed = math.hypot(gx, gy)
    beta = math.remainder(math.atan2(gy, gx) - psi, math.tau) if speed > 1e-9 else 0.0
    return _new_observation(Observation, (px, py, psi, u, v, r, speed, beta, delta, n))


class SymbolicPlant(ABC):
    """Mixin for frozen plant dataclasses; see the module docstring."""

    #: registry name, e.g. ``"tanker-model"``
    name: str = "plant"
    #: False for a model that is singular at rest (speed 0 m/s and no propeller race): a
    #: scenario starting it at ``initial.speed_mps = 0`` is refused (scenario.check_start_clear)
    starts_at_rest: bool = True
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = INPUT_NAMES

    # --- to be provided by each plant -------------------------------------------------------
    @abstractmethod
    def symbolic_derivatives(self, x, u):
        """CasADi expression of xdot for state ``x`` (nx,) and input ``u`` (2,)."""

    @abstractmethod
    def observe(self, x: np.ndarray) -> Observation:
        """The :class:`Observation` of state ``x``."""

    @abstractmethod
    def observe_array(self, states: np.ndarray) -> dict[str, np.ndarray]:
        """Vectorised :meth:`observe` over time-major ``states`` (n, nx): one array a field."""

    @abstractmethod
    def initial_state(self, x_m: float, y_m: float, psi_rad: float, speed_mps: float,
                      yaw_rate_rad_s: float = 0.0) -> np.ndarray:
        """State at a pose, moving straight ahead at ``speed_mps`` with the shaft in equilibrium."""

    @abstractmethod
    def propeller_for_speed(self, speed_mps: float) -> float:
        """Steady straight-line shaft speed (rev/s) for a surge speed (m/s)."""

    @property
    @abstractmethod
    def hull_length_m(self) -> float: ...

    @property
    @abstractmethod
    def hull_beam_m(self) -> float: ...

    # --- derived from the single definition -------------------------------------------------
    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def nu(self) -> int:
        return len(self.input_names)

    def _cache(self) -> dict:
        # frozen dataclasses forbid setattr, not writes to __dict__; dropped when pickled
        return self.__dict__.setdefault("_casadi_cache", {})

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_casadi_cache", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)

    def casadi_function(self) -> ca.Function:
        """``f(x, u) -> xdot`` as a CasADi Function (SX graph)."""
        cache = self._cache()
        if "f" not in cache:
            x = ca.SX.sym("x", self.nx)
            u = ca.SX.sym("u", self.nu)
            cache["f"] = ca.Function("f", [x, u], [self.symbolic_derivatives(x, u)],
                                     ["x", "u"], ["xdot"])
        return cache["f"]

    def derivatives(self, t: float, x, u) -> np.ndarray:
        """Numeric xdot at (t, x, u); the plants here are time-invariant."""
        del t
        return np.asarray(self.casadi_function()(x, u), dtype=float).ravel()

    def step_function(self, h_s: float, substeps: int = 1) -> ca.Function:
        """Compiled RK4 step ``F(x, u) -> x_next`` over ``h_s`` seconds, ``u`` held (ZOH)."""
        if not (h_s > 0.0 and math.isfinite(h_s)):
            raise ValueError(f"step h_s must be finite and > 0, got {h_s!r}")
        if int(substeps) < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps!r}")
        key = ("step", float(h_s), int(substeps))
        cache = self._cache()
        if key not in cache:
            f = self.casadi_function()
            x = ca.SX.sym("x", self.nx)
            u = ca.SX.sym("u", self.nu)
            xn = rk4(f, x, u, float(h_s), int(substeps))
            cache[key] = ca.Function("step", [x, u], [xn], ["x", "u"], ["x_next"])
        return cache[key]

    def jacobians(self, x, u) -> tuple[np.ndarray, np.ndarray]:
        """Exact (A, B) = (df/dx, df/du) at (x, u) from the symbolic definition."""
        cache = self._cache()
        if "jac" not in cache:
            xs = ca.SX.sym("x", self.nx)
            us = ca.SX.sym("u", self.nu)
            fx = self.symbolic_derivatives(xs, us)
            cache["jac"] = ca.Function("jacobians", [xs, us],
                                       [ca.jacobian(fx, xs), ca.jacobian(fx, us)])
        a, b = cache["jac"](x, u)
        return np.asarray(a, dtype=float), np.asarray(b, dtype=float)

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the command vector ``(delta_c rad, n_c rev/s)``."""
        act = self.actuators  # type: ignore[attr-defined]
        return (np.array([-act.rudder_max_rad, act.propeller_min_rps]),
                np.array([act.rudder_max_rad, act.propeller_max_rps]))

    def describe(self) -> dict:
        """JSON-ready parameters for result metadata (a fresh copy on every call)."""
        cache = self._cache()
        blob = cache.get("describe")
        if blob is None:
            from dataclasses import asdict, is_dataclass
            out = {"name": self.name, "states": list(self.state_names), "inputs": list(self.input_names)}
            if is_dataclass(self):
                for k, v in asdict(self).items():
                    out[k] = v
            # every run's metadata carries this: built once (asdict walks every coefficient), then
            # copied from its pickle, a deep copy at a seventh of asdict's cost
            blob = cache["describe"] = pickle.dumps(out, protocol=pickle.HIGHEST_PROTOCOL)
        return pickle.loads(blob)


class SurgeSwayYawObservation:
    """``observe`` / ``observe_array`` for plants whose state is (x, y, psi, u, v, r, delta, n).

    Mixed into 3-DOF plants (before :class:`SymbolicPlant`); needs ``current_ned_mps``. The
    ground speed and drift angle come from :func:`shipgnc.models.equations.ground_speed_and_drift`.
    """

    def observe(self, x) -> Observation:
        """The :class:`Observation` of state ``x`` (the scalar twin of :meth:`observe_array`:
        the same kinematics, eq. (5), in ``math``; called every control step)."""
        # a float state vector (what simulate() passes) converts directly; anything else via NumPy
        px, py, psi, su, sv, r, delta, n = (x.tolist() if type(x) is np.ndarray and x.dtype is _FLOAT and x.ndim == 1
                                            else np.asarray(x, dtype=float).ravel().tolist())
        return observation(px, py, psi, su, sv, r, delta, n, self.current_ned_mps)

    def observe_array(self, states) -> dict[str, np.ndarray]:
        """Vectorised :meth:`observe` over time-major ``states`` (n, 8): one array a field."""
        s = np.asarray(states, dtype=float)
        psi, su, sv = s[:, 2], s[:, 3], s[:, 4]
        speed, beta = ground_speed_and_drift(psi, su, sv, self.current_ned_mps)
        return {"x": s[:, 0], "y": s[:, 1], "psi": psi, "u": su, "v": sv, "r": s[:, 5],
                "U": speed, "beta": beta, "delta": s[:, 6], "n": s[:, 7]}
