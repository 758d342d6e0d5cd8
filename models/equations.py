"""The paper's equations, each defined once, for floats, NumPy arrays and CasADi SX/MX alike.

    x_dot = u cos(psi) - v sin(psi) + V_cx                                      eq. (5)
    y_dot = u sin(psi) + v cos(psi) + V_cy
    psi_dot = r
    T r_dot + n3 r^3 + n1 r = K delta + b0                                      eq. (7)

and the fixed-step RK4 integrator every discrete model here uses (zero-order-hold input).

Frames: x north, y east, psi clockwise from north (rad); u, v are surge and sway relative to the
water (m/s, body frame), so a constant, irrotational current (V_cx, V_cy) enters the kinematics
only (Fossen's relative-velocity formulation).

Every user calls these functions: the plants (:mod:`shipgnc.models.nomoto`,
:mod:`shipgnc.models.abkowitz`) and their compiled step (:mod:`shipgnc.models.base`), the NMPC's
prediction model and the LTV-MPC's linearisation (CasADi Jacobians of the same expressions),
identification (:mod:`shipgnc.models.identification`) and the benchmarks. A test
(``tests/test_equations.py``) fails if a second definition appears in the source tree.
"""
from __future__ import annotations

import math

import numpy as np


def nomoto_rate(r, delta, T_s, K_per_s, n3_s2_per_rad2=0.0, n1=1.0, b0_rad_s=0.0):
    """Yaw acceleration r_dot of the first-order nonlinear Nomoto model.

    Arithmetic only, so it works on floats, NumPy arrays and CasADi expressions (any argument
    may be symbolic).

    Parameters
    ----------
    r : float, array or CasADi expression
        Yaw rate (rad/s), positive turning to starboard.
    delta : float, array or CasADi expression
        Rudder angle (rad); positive rudder gives positive yaw rate for K > 0.
    T_s : float or expression
        Time constant T (s). The rate form ``r_dot = a delta + b - c r^3 - d r`` used by
        identification is this equation with T = 1 and (K, b0, n3, n1) = (a, b, c, d).
    K_per_s : float or expression
        Rudder gain K (1/s).
    n3_s2_per_rad2 : float or expression
        Cubic coefficient n3 (s^2/rad^2).
    n1 : float or expression
        Linear coefficient (1 course stable, -1 course unstable).
    b0_rad_s : float or expression
        Constant bias b0 (rad/s), e.g. a propeller-induced yaw moment or an observer's estimate.

    Returns
    -------
    float, array or CasADi expression
        r_dot (rad/s^2).
    """
    # eq. (7): T r_dot + n3 r^3 + n1 r = K delta + b0
    return (K_per_s * delta + b0_rad_s - n3_s2_per_rad2 * r ** 3 - n1 * r) / T_s


def kinematics(psi, u, v, r, current_ned_mps=(0.0, 0.0), lib=math):
    """Planar kinematics: velocity over ground and heading rate.

    Parameters
    ----------
    psi : float, array or CasADi expression
        Heading (rad, clockwise from north).
    u, v : float, array or CasADi expression
        Surge and sway velocity relative to the water (m/s, body frame).
    r : float, array or CasADi expression
        Yaw rate (rad/s).
    current_ned_mps : pair
        Constant current (north, east) in m/s; numbers or expressions. In a path frame rotated
        by gamma_p pass (along-path, cross-path) components and psi - gamma_p.
    lib : module
        Where ``cos`` and ``sin`` come from: ``math`` (floats, the default), ``numpy`` (arrays)
        or ``casadi`` (symbolic).

    Returns
    -------
    tuple
        (x_dot north (m/s), y_dot east (m/s), psi_dot (rad/s)).
    """
    c, s = lib.cos(psi), lib.sin(psi)
    # eq. (5), with the current added to the water-relative velocity
    return (u * c - v * s + current_ned_mps[0], u * s + v * c + current_ned_mps[1], r)


def remainder_2pi(a):
    """``math.remainder(a, 2 pi)`` elementwise for NumPy arrays (rad): wrapped to [-pi, pi],
    round half to even; exact for |a| <= 3 pi (then a - 2 pi n is exact), within an ulp of |a|
    beyond."""
    return a - math.tau * np.rint(a / math.tau)


def ground_speed_and_drift(psi, u, v, current_ned_mps=(0.0, 0.0)):
    """Speed over ground and drift (crab) angle from the kinematics, floats or arrays (NumPy).

    Parameters
    ----------
    psi : float or array
        Heading (rad, clockwise from north).
    u, v : float or array
        Surge and sway velocity relative to the water (m/s).
    current_ned_mps : pair of float
        Constant current (north, east) in m/s.

    Returns
    -------
    speed : ndarray
        Speed over ground U (m/s).
    beta : ndarray
        beta = chi - psi (rad, wrapped to [-pi, pi] as ``math.remainder`` wraps), chi the course over ground; 0 at rest.
        Without current beta = atan2(v, u), the paper's drift angle; with a current it is what
        drift compensation has to cancel.
    """
    psi = np.asarray(psi, dtype=float)
    vx, vy, _ = kinematics(psi, u, v, 0.0, current_ned_mps, lib=np)
    speed = np.hypot(vx, vy)
    chi = np.arctan2(vy, vx)
    # wrapped as math.remainder wraps the scalar observation's drift angle
    beta = np.where(speed > 1e-9, remainder_2pi(chi - psi), 0.0)
    return speed, beta


def rk4(f, x, u, h_s, substeps=1):
    """Classical fixed-step Runge-Kutta 4 over ``h_s`` seconds with the input held (ZOH).

    Parameters
    ----------
    f : callable
        ``f(x, u) -> x_dot``, of the same type and shape as ``x``.
    x : ndarray or CasADi expression
        State at the start of the step. NumPy arrays may carry extra trailing axes (one column a
        sample) when ``h_s`` broadcasts against them.
    u : any
        Input, held constant over the whole step (passed to ``f`` unchanged).
    h_s : float, array or CasADi expression
        Step length (s); an array gives one step length per trailing-axis sample.
    substeps : int
        Number of RK4 sub-steps of ``h_s / substeps`` each.

    Returns
    -------
    ndarray or CasADi expression
        The state after ``h_s`` seconds; local error O(dt^5), global O(dt^4).
    """
    dt = h_s / substeps
    for _ in range(int(substeps)):
        k1 = f(x, u)
        k2 = f(x + 0.5 * dt * k1, u)
        k3 = f(x + 0.5 * dt * k2, u)
        k4 = f(x + dt * k3, u)
        x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
