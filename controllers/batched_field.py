"""The risk-gated repelling field of eqs. (16)-(25) for a batch of ships (:mod:`shipgnc.controllers.batched`).

:class:`BatchedObstacleField` gathers, from the scalar :class:`~shipgnc.controllers.obstacle_field.ObstacleField`
of every run after its reset, the Gaussian coefficients (eq. 18) and the ConfP ellipses, padded to
the largest number of obstacles, and evaluates the field for all ships at once with the same
expressions as the scalar code: the VO test of eq. (21) on the exact cone edges
(:func:`~shipgnc.controllers.velocity_obstacle.cone_edges`), the gate f_i, side latching, the cone-edge
or radial bound and the slow-down "near" test. Fields of the paper's correction alone
(``variant = "literal"``) with static ellipse ConfPs are vectorised; any other field (the "reach"
rule, ours) is called as it is, ship by ship, on its own state.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from shipgnc.controllers.obstacle_field import HEAD_ON_TOLERANCE_M, LATCH_THRESHOLD_RAD, ObstacleField
from shipgnc.controllers.velocity_obstacle import ConflictDomain
from shipgnc.models.equations import remainder_2pi

HALF_PI = 0.5 * math.pi


def _col(values, dtype=float) -> np.ndarray:
    return np.array(list(values), dtype=dtype)


#: IEEE remainder of an array of angles by 2 pi (rad), the scalar laws' ``math.remainder``
wrap = remainder_2pi


#: AvoidanceSettings fields whose every value the batched field reproduces
_KNOWN_SETTINGS = frozenset({"enabled", "risk_gate", "amplitude_rad", "max_correction_rad", "domain_margin_m",
                             "slow_speed_ratio", "awareness_m", "gate_velocity", "bound", "escape_margin_rad",
                             "variant", "horizon_lengths", "vo_velocity", "sweep_static"})


def field_support(field) -> str | None:
    """Why ``field`` (a reset guidance's obstacle field, or None) cannot be batched, or None."""
    if field is None:
        return None
    if type(field) is not ObstacleField:
        return f"obstacle field {type(field).__name__}"
    for f in dataclasses.fields(field.settings):
        if f.name not in _KNOWN_SETTINGS and getattr(field.settings, f.name) != f.default:
            return f"avoidance.{f.name} is set"
    return None


def vectorised_field(field) -> bool:
    """Whether the NumPy field below reproduces ``field``: the literal variant, static ellipse ConfPs."""
    return (field.settings.variant == "literal" and not any(getattr(o, "is_moving", False) for o in field.obstacles)
            and all(type(p[0]) is ConflictDomain for p in field.at(0.0)))


class BatchedObstacleField:
    """Eq. (24)'s correction and the "near" flag for N ships (see the module docstring).

    Parameters
    ----------
    guidances : sequence
        The reset scalar guidance laws of the runs (each with ``field`` and ``settings``).
    """

    def __init__(self, guidances):
        g = list(guidances)
        self.guidances = g
        fields = [x.field for x in g]
        n = len(g)
        self.has_field = _col((f is not None for f in fields), bool)
        self.vector_field = _col((f is not None and vectorised_field(f) for f in fields), bool)
        # the other fields (the "reach" variant, ours, still evolving) run as they are, ship by ship
        self.scalar_rows = [i for i, f in enumerate(fields) if f is not None and not self.vector_field[i]]
        self.keys: list[set] = [set() for _ in fields]
        placed = [f.at(0.0) if self.vector_field[i] else [] for i, f in enumerate(fields)]
        j_max = max([len(p) for p in placed] or [0])
        self.n_obstacles = j_max
        shape = (n, j_max)
        self.valid = np.zeros(shape, dtype=bool)
        names = ("ox", "oy", "ga", "gb", "gc", "dcx", "dcy", "semi_a", "semi_b", "dcos", "dsin")
        arrs = {k: np.zeros(shape) for k in names}
        arrs["semi_a"][:] = arrs["semi_b"][:] = 1.0
        st = {k: np.zeros(n) for k in ("amp", "maxc", "slow", "aware", "margin")}
        flags = {k: np.zeros(n, dtype=bool) for k in ("gate", "use_des", "use_act", "cone")}
        for i, f in enumerate(fields):
            s = getattr(g[i], "settings", None)
            st["slow"][i] = s.slow_speed_ratio if s is not None else 1.0
            if f is None:
                continue
            s = f.settings
            if not self.vector_field[i]:
                continue
            st["amp"][i], st["maxc"][i], st["aware"][i] = s.amplitude_rad, s.max_correction_rad, s.awareness_m
            st["margin"][i] = s.escape_margin_rad
            flags["gate"][i] = s.risk_gate
            flags["use_des"][i] = s.gate_velocity in ("desired", "either")
            flags["use_act"][i] = s.gate_velocity in ("actual", "either")
            flags["cone"][i] = s.risk_gate and s.bound == "cone-edge"
            self.keys[i] = {f"{p}_{j}" for j in range(len(placed[i])) for p in ("risk", "G", "psi_r")}
            self.keys[i] |= {"reach", "psi_r"}
            for j, (dom, abc, centre, _) in enumerate(placed[i]):
                self.valid[i, j] = True
                arrs["ox"][i, j], arrs["oy"][i, j] = centre
                arrs["ga"][i, j], arrs["gb"][i, j], arrs["gc"][i, j] = abc
                arrs["dcx"][i, j], arrs["dcy"][i, j] = dom.center_m
                arrs["semi_a"][i, j], arrs["semi_b"][i, j] = dom.semi_major_m, dom.semi_minor_m
                arrs["dcos"][i, j], arrs["dsin"][i, j] = math.cos(dom.orientation_rad), math.sin(dom.orientation_rad)
        for k, v in arrs.items():
            setattr(self, k, v)
        self.amp, self.maxc, self.aware, self.margin = st["amp"], st["maxc"], st["aware"], st["margin"]
        self.gate, self.use_des, self.use_act = flags["gate"], flags["use_des"], flags["use_act"]
        self.cone_mode = flags["cone"]
        self.slow_ratio = st["slow"]
        self.sides = np.full(shape, np.nan)

    def cone_edges(self, j, x, y):
        """cone_edges of velocity_obstacle for obstacle column j: (base, alpha_left, alpha_right)."""
        cx, cy, c, s = self.dcx[:, j], self.dcy[:, j], self.dcos[:, j], self.dsin[:, j]
        A, B = self.semi_a[:, j], self.semi_b[:, j]
        base = np.arctan2(cy - y, cx - x)
        wx, wy = x - cx, y - cy
        px, py = (c * wx + s * wy) / A, (-s * wx + c * wy) / B
        rho = np.hypot(px, py)
        inside = rho <= 1.0
        theta0, spread = np.arctan2(py, px), np.arccos(1.0 / np.maximum(rho, 1.0))
        halves = []
        for t in (theta0 + spread, theta0 - spread):
            qa, qb = A * np.cos(t), B * np.sin(t)
            qx, qy = cx + c * qa - s * qb, cy + s * qa + c * qb
            halves.append(wrap(np.arctan2(qy - y, qx - x) - base))
        lo, hi = np.minimum(*halves), np.maximum(*halves)
        return base, np.where(inside, HALF_PI, -lo), np.where(inside, HALF_PI, hi)

    @staticmethod
    def in_vo(base, a_left, a_right, vx, vy):
        """Eq. (21) on the cone of :func:`cone_edges` (velocity_obstacle.in_velocity_obstacle)."""
        ux, uy = np.cos(base), np.sin(base)
        tl, tr = -a_left + HALF_PI, a_right - HALF_PI
        cl, sl, cr, sr = np.cos(tl), np.sin(tl), np.cos(tr), np.sin(tr)
        lx, ly = cl * ux - sl * uy, sl * ux + cl * uy
        rx, ry = cr * ux - sr * uy, sr * ux + cr * uy
        return ~((vx == 0.0) & (vy == 0.0)) & (vx * lx + vy * ly >= 0.0) & (vx * rx + vy * ry >= 0.0)

    @staticmethod
    def side(chi_v, dx, dy):
        """obstacle_field.repelling_side: +1 starboard, -1 port."""
        c, s = np.cos(chi_v), np.sin(chi_v)
        lateral = dx * s - dy * c
        ahead = -(dx * c + dy * s)
        return np.where((np.abs(lateral) <= HEAD_ON_TOLERANCE_M) & (ahead >= 0.0), 1.0,
                        np.where(lateral > 0.0, -1.0, 1.0))

    def __call__(self, x, y, chi_v, U, chi, info, t):
        """ObstacleField.__call__ for every ship: (psi_r total, near)."""
        total = np.zeros_like(x)
        near = np.zeros(x.shape, dtype=bool)
        dvx, dvy = U * np.cos(chi_v), U * np.sin(chi_v)
        vx, vy = U * np.cos(chi), U * np.sin(chi)
        A = self.amp
        for j in range(self.n_obstacles):
            valid = self.valid[:, j]
            dx, dy = x - self.ox[:, j], y - self.oy[:, j]
            a, b, c = self.ga[:, j], self.gb[:, j], self.gc[:, j]
            g = np.exp(-(a * dx * dx + 2 * b * dx * dy + c * dy * dy))
            base, a_left, a_right = self.cone_edges(j, x, y)
            f = np.where(~self.gate | (self.use_des & self.in_vo(base, a_left, a_right, dvx, dvy))
                         | (self.use_act & self.in_vo(base, a_left, a_right, vx, vy)), 1.0, 0.0)
            side = self.sides[:, j]
            latch = (f != 0.0) & np.isnan(side) & (A * g > LATCH_THRESHOLD_RAD)
            side = np.where(f == 0.0, np.nan, np.where(latch, self.side(chi_v, dx, dy), side))
            self.sides[:, j] = side = np.where(valid, side, np.nan)
            # cone-edge bound (obstacle_field.cone_edge_correction)
            off = wrap(chi_v - base)
            s_cone = np.where(np.isnan(side), np.where(off >= -1e-12, 1.0, -1.0), side)
            edge = np.where(s_cone > 0, a_right, a_left)
            escape = (edge - s_cone * off) + self.margin
            cone = np.where(escape <= 0.0, 0.0, s_cone * np.minimum(np.minimum(A * g, escape), math.pi))
            # radial bound (obstacle_field.repelling_correction)
            s_rad = np.where(np.isnan(side), self.side(chi_v, dx, dy), side)
            diff = wrap(np.arctan2(dy, dx) - chi_v)
            angle = np.where(s_rad * diff >= 0.0, np.abs(diff), 2 * math.pi - np.abs(diff))
            capped = np.minimum(A * g, self.maxc)
            radial = np.where(g <= 0.0, 0.0, np.where((dx == 0.0) & (dy == 0.0), s_rad * capped,
                                                      s_rad * np.minimum(capped, angle)))
            psi_r = np.where(valid, f * np.where(self.cone_mode, cone, radial), 0.0)
            total = total + f * psi_r
            dist = np.hypot(dx, dy)
            near |= valid & (dist < self.semi_a[:, j] + self.aware) & ((dx * dvx + dy * dvy) < 0.0)
            info[f"risk_{j}"], info[f"G_{j}"], info[f"psi_r_{j}"] = f, g, f * psi_r
        info["reach"] = np.zeros_like(x)
        if self.scalar_rows:
            total, near = total.copy(), near.copy()
            extra: dict[str, dict[int, float]] = {}
            for i in self.scalar_rows:
                row: dict = {}
                total[i], near[i] = self.guidances[i].field(
                    float(x[i]), float(y[i]), float(chi_v[i]), float(U[i]), float(chi[i]), row, t)
                self.keys[i].update(row)
                for key, value in row.items():
                    extra.setdefault(key, {})[i] = value
            for key, values in extra.items():
                arr = info[key].copy() if key in info else np.full(x.shape, np.nan)
                arr[list(values)] = list(values.values())
                info[key] = arr
        info["psi_r"] = total
        return total, near

