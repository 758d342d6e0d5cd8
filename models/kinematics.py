"""Planar kinematics of eq. (5), with an optional constant, irrotational current.

    x_dot   = u cos(psi) - v sin(psi) + V_cx
    y_dot   = u sin(psi) + v cos(psi) + V_cy
    psi_dot = r

(x north, y east, psi clockwise from north; u, v are velocities relative to the water, so a
current only enters the kinematics; this is Fossen's relative-velocity formulation.)
"""
from __future__ import annotations

import math

import numpy as np


def symbolic_kinematics(ca, psi, u, v, r, current_ned_mps=(0.0, 0.0)):
    """CasADi (x_dot, y_dot, psi_dot) of eq. (5)."""
    c, s = ca.cos(psi), ca.sin(psi)
    return (u * c - v * s + current_ned_mps[0], u * s + v * c + current_ned_mps[1], r)


def kinematics(psi: float, u: float, v: float, r: float, current_ned_mps=(0.0, 0.0)):
    """Numeric eq. (5): returns (x_dot, y_dot, psi_dot)."""
    c, s = math.cos(psi), math.sin(psi)
    return (u * c - v * s + current_ned_mps[0], u * s + v * c + current_ned_mps[1], r)


def ground_speed_and_drift(psi, u, v, current_ned_mps=(0.0, 0.0)):
    """Speed over ground U (m/s) and drift (crab) angle beta = chi - psi (rad), arrays or floats.

    Without current beta = atan2(v, u), the paper's drift angle; with a current it is the angle
    between course over ground and heading, which is what drift compensation has to cancel.
    """
    psi = np.asarray(psi, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    vx = u * c - v * s + current_ned_mps[0]
    vy = u * s + v * c + current_ned_mps[1]
    speed = np.hypot(vx, vy)
    chi = np.arctan2(vy, vx)
    beta = np.where(speed > 1e-9, np.angle(np.exp(1j * (chi - psi))), 0.0)
    return speed, beta
