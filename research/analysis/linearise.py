"""Linear steering model of any plant at a straight-ahead operating point, and its Nomoto forms.

Operating point. ``plant.initial_state`` and ``plant.propeller_for_speed`` give straight-ahead
motion at a surge speed U. A hull with a propeller-induced bias (the tanker-model's Y_0, N_0
terms) is not in equilibrium there with zero rudder, so :func:`operating_point` trims it:
with r = 0 it solves (v_dot, r_dot) = 0 for the rudder delta_0 (and the sway v_0 if the plant
has a sway state) by Newton's method on the exact Jacobians. The linear model is taken about
that trim; delta and delta_c below are deviations from delta_0.

Steering subsystem. Of the plant states, the steering ones are kept (in this order, those that
exist): ``v`` (m/s), ``r`` (rad/s), ``psi`` (rad), ``delta`` (rad). Surge, shaft and position
are dropped: at straight-ahead symmetric motion they couple into sway/yaw only through the
bias terms, whose size :attr:`LinearSteering.neglected_coupling` reports. The rudder servo
(first-order, ``1/(1 + T_delta s)``) is part of the plant's Jacobian, so the state-space model
has input ``delta_c`` (rad) and outputs ``psi`` (rad), ``r`` (rad/s).

Nomoto approximations of the transfer function delta -> r (servo excluded):

    second order   r/delta = K (1 + T3 s) / ((1 + T1 s)(1 + T2 s))
    first order    r/delta = K / (1 + T s),  T = T1 + T2 - T3

with K = G(0) and T = -G'(0)/G(0) (the low-frequency match; for the second-order form this is
exactly T1 + T2 - T3). A course-unstable hull has one pole in the right half plane, hence T1 < 0
and, here, K < 0 and T < 0: the same model as ``T' r_dot - r = K' delta`` with n1 = -1,
T' = -T, K' = -K (eq. 7 with n1 = -1).

Jacobians are exact, from the plant's single CasADi definition (``plant.jacobians``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

STEERING_STATES = ("v", "r", "psi", "delta")


def plant_jacobians(plant, x, u) -> tuple[np.ndarray, np.ndarray]:
    """Exact (A, B) = (df/dx, df/du) at (x, u).

    Parameters
    ----------
    plant : shipgnc.models.base.SymbolicPlant
        Any plant of the framework.
    x : array_like, shape (nx,)
        State (SI, rad).
    u : array_like, shape (2,)
        Input (delta_c rad, n_c rev/s).
    """
    a, b = plant.jacobians(x, u)
    return np.asarray(a, dtype=float), np.asarray(b, dtype=float)


@dataclass(frozen=True)
class OperatingPoint:
    """Trimmed straight-ahead operating point.

    Attributes
    ----------
    speed_mps : float
        Surge speed U (m/s).
    propeller_rps : float
        Shaft speed (rev/s).
    x : np.ndarray
        Full plant state at the trim (SI, rad).
    u : np.ndarray
        Input (delta_c = delta_0 rad, n_c rev/s).
    rudder_trim_rad : float
        delta_0 (rad) that holds r = 0.
    residual : float
        max |(v_dot, r_dot)| left after trimming (m/s^2, rad/s^2).
    """

    speed_mps: float
    propeller_rps: float
    x: np.ndarray
    u: np.ndarray
    rudder_trim_rad: float
    residual: float


def operating_point(plant, speed_mps: float = 0.5, propeller_rps: float | None = None,
                    trim: bool = True) -> OperatingPoint:
    """Straight-ahead operating point at ``speed_mps`` (m/s), shaft ``propeller_rps`` (rev/s).

    Without ``propeller_rps`` the plant's steady straight-line shaft speed is used. With
    ``trim`` the rudder (and sway) are solved for r_dot = v_dot = 0 at r = 0.
    """
    if not (math.isfinite(speed_mps) and speed_mps > 0.0):
        raise ValueError(f"speed_mps must be finite and > 0, got {speed_mps!r}")
    names = plant.state_names
    x = np.asarray(plant.initial_state(0.0, 0.0, 0.0, speed_mps), dtype=float)
    n = plant.propeller_for_speed(speed_mps) if propeller_rps is None else float(propeller_rps)
    if not (math.isfinite(n) and n >= 0.0):
        raise ValueError(f"propeller_rps must be finite and >= 0, got {propeller_rps!r}")
    x[names.index("n")] = n
    u = np.array([0.0, n])
    i_r, i_d = names.index("r"), names.index("delta")
    eqs = [i for i in (names.index("v") if "v" in names else None, i_r) if i is not None]
    unknowns = [i for i in (names.index("v") if "v" in names else None, i_d) if i is not None]

    def residual_of(xx, uu):
        return np.asarray(plant.derivatives(0.0, xx, uu), dtype=float)[eqs]

    if trim:
        for _ in range(20):
            res = residual_of(x, u)
            if np.max(np.abs(res)) < 1e-12:
                break
            a, b = plant_jacobians(plant, x, u)
            # delta is held by the servo at delta_c, so both move together
            jac = a[np.ix_(eqs, unknowns)].copy()
            jac[:, unknowns.index(i_d)] += b[eqs, 0]
            step = np.linalg.solve(jac, -res)
            for j, i in enumerate(unknowns):
                x[i] += step[j]
            u[0] = x[i_d]
    res = float(np.max(np.abs(residual_of(x, u))))
    return OperatingPoint(speed_mps=float(speed_mps), propeller_rps=float(n), x=x, u=u,
                          rudder_trim_rad=float(x[i_d]), residual=res)


@dataclass(frozen=True)
class NomotoFirstOrder:
    """r/delta = K / (1 + T s). K_per_s (1/s), T_s (s); both < 0 for a course-unstable hull."""

    K_per_s: float
    T_s: float


@dataclass(frozen=True)
class NomotoSecondOrder:
    """r/delta = K (1 + T3 s) / ((1 + T1 s)(1 + T2 s)); K (1/s), T1, T2, T3 (s).

    T1 is the time constant of the slow (possibly unstable, then negative) pole. T1 and T2 are
    NaN when the two poles are complex (an oscillatory sway-yaw mode has no real time constants:
    the 325 m esso-osaka-mss below about 2.5 m/s); K, T3 and the first-order form stay defined.
    """

    K_per_s: float
    T1_s: float
    T2_s: float
    T3_s: float

    def first_order(self) -> NomotoFirstOrder:
        return NomotoFirstOrder(self.K_per_s, self.T1_s + self.T2_s - self.T3_s)


def nomoto_from_transfer_function(tf) -> tuple[NomotoFirstOrder, NomotoSecondOrder]:
    """First- and second-order Nomoto forms of a SISO delta -> r transfer function.

    Parameters
    ----------
    tf : control.TransferFunction
        r (rad/s) over delta (rad), with a non-zero, finite DC gain and at most two poles.
    """
    import control as ct
    tf = ct.minreal(ct.tf(tf), verbose=False)
    num = np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float)
    if den.size - 1 > 2 or den.size - 1 < 1:
        raise ValueError(f"tf: expected 1 or 2 poles for a Nomoto form, got {den.size - 1}")
    b0, a0 = num[-1], den[-1]
    if a0 == 0.0 or b0 == 0.0:
        raise ValueError("tf: DC gain must be finite and non-zero for a Nomoto form")
    gain = b0 / a0
    b1 = num[-2] if num.size >= 2 else 0.0
    a1 = den[-2]
    t_first = a1 / a0 - b1 / b0
    poles = np.sort_complex(np.roots(den))
    t3 = b1 / b0
    if np.any(np.abs(poles.imag) > 1e-12):
        # complex poles: no real T1, T2 (NomotoSecondOrder); the first-order form (the Taylor
        # expansion at s = 0, T = a1/a0 - b1/b0) does not need them
        return (NomotoFirstOrder(float(gain), float(t_first)),
                NomotoSecondOrder(float(gain), math.nan, math.nan, float(t3)))
    t_poles = sorted((-1.0 / p.real for p in poles), key=lambda t: -abs(t))
    t1 = t_poles[0]
    t2 = t_poles[1] if len(t_poles) > 1 else 0.0
    return NomotoFirstOrder(float(gain), float(t_first)), NomotoSecondOrder(float(gain), float(t1), float(t2), float(t3))


@dataclass(frozen=True)
class LinearSteering:
    """Linear steering model of a plant about an :class:`OperatingPoint`.

    Attributes
    ----------
    plant_name : str
    op : OperatingPoint
    states : tuple of str
        Names of the kept states (a subset of :data:`STEERING_STATES`).
    ss : control.StateSpace
        delta_c (rad) -> (psi rad, r rad/s), rudder servo included.
    rudder_to_rate : control.TransferFunction
        delta (rad) -> r (rad/s), servo excluded.
    nomoto1 : NomotoFirstOrder
    nomoto2 : NomotoSecondOrder
    neglected_coupling : float
        Largest |entry| of A coupling the dropped states into the steering ones (SI units).
    """

    plant_name: str
    op: OperatingPoint
    states: tuple[str, ...]
    ss: object
    rudder_to_rate: object
    nomoto1: NomotoFirstOrder
    nomoto2: NomotoSecondOrder
    neglected_coupling: float


def linearise(plant, speed_mps: float = 0.5, propeller_rps: float | None = None) -> LinearSteering:
    """The :class:`LinearSteering` model of ``plant`` at ``speed_mps`` (m/s)."""
    import control as ct
    op = operating_point(plant, speed_mps, propeller_rps)
    a, b = plant_jacobians(plant, op.x, op.u)
    names = plant.state_names
    kept = tuple(s for s in STEERING_STATES if s in names)
    idx = [names.index(s) for s in kept]
    dropped = [i for i in range(len(names)) if i not in idx]
    coupling = float(np.max(np.abs(a[np.ix_(idx, dropped)]))) if dropped else 0.0
    a_s, b_s = a[np.ix_(idx, idx)], b[idx, :1]
    c_s = np.zeros((2, len(kept)))
    c_s[0, kept.index("psi")] = 1.0
    c_s[1, kept.index("r")] = 1.0
    ss = ct.ss(a_s, b_s, c_s, np.zeros((2, 1)), inputs=["delta_c"], outputs=["psi", "r"],
               states=list(kept), name=f"{plant.name}-steering")
    # delta -> r: the sway/yaw block driven by the rudder-angle column (servo and psi removed)
    body = [k for k, s in enumerate(kept) if s in ("v", "r")]
    i_delta = kept.index("delta")
    c_r = np.zeros((1, len(body)))
    c_r[0, [kept[k] for k in body].index("r")] = 1.0
    rate_ss = ct.ss(a_s[np.ix_(body, body)], a_s[np.ix_(body, [i_delta])], c_r, [[0.0]])
    rudder_to_rate = ct.minreal(ct.tf(rate_ss), verbose=False)
    first, second = nomoto_from_transfer_function(rudder_to_rate)
    return LinearSteering(plant_name=plant.name, op=op, states=kept, ss=ss,
                          rudder_to_rate=rudder_to_rate, nomoto1=first, nomoto2=second,
                          neglected_coupling=coupling)
