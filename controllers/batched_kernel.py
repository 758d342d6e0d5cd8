"""The batched ``vf-smc`` step without obstacles as two C loops: the NumPy twin's numbers, bit for bit.

:class:`~shipgnc.controllers.batched.BatchedSMCStack` evaluates the vector-field guidance, the
integral SMC and the surge PI with some 110 NumPy calls a control step; on a batch of 1 024
ships each call costs more in its overhead than in its arithmetic (about 170 us a step in all).
Here the same expressions, in the same order, are two C loops over the ships, and the three
transcendental functions in between stay NumPy's (``np.log``, ``np.exp``, ``np.arctan``: NumPy's
own vectorised versions round differently from libm's, so C does not call those):

1. :data:`SOURCE` ``vf_track``: the along-track test of the path tracker (a ship at the end of
   its segment is handed back to the NumPy tracker), eq. (3)'s cross-track error, eq. (11)'s
   theta and the ratio whose logarithm it takes;
2. NumPy: log, the exponent, exp of it clipped at 700, arctan;
3. ``vf_smc``: the rest of eq. (11) with drift compensation, the heading reference model, the SMC
   of eq. (10) with its clamping anti-windup, the surge PI, and every info value.

Every operation is IEEE arithmetic, a comparison, a select, ``fabs``, ``copysign`` or ``rint``
(round half to even, as ``np.rint``), compiled without contraction (``-ffp-contract=off``), so
each value is the one NumPy computes; ``np.maximum``/``np.minimum``/``np.clip`` propagate NaN and
are written so. A batch uses the kernel only after its first step has matched the NumPy step bit
for bit (commands, every info value and the controller's states); otherwise, for LOS and ILOS,
with an obstacle field, or without a C compiler the NumPy step runs, with the same numbers.

The library is small and depends on no plant; it is cached like the compiled steps
(:func:`shipgnc.core.compiled_step.cached_library`). A new one (about 0.5 s) is built when asked
(:func:`kernel`, ``build=True``) or once this process has stepped :data:`KERNEL_AFTER_STEPS`
ship-steps through the NumPy twin; a cached one is used at once.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np

from shipgnc.controllers.batched_field import HALF_PI

#: ship-steps of the NumPy vf-smc twin in this process after which the kernel is built (a
#: campaign of about 8 000 runs of 120 s; the build, ~0.5 s, then pays for itself)
KERNEL_AFTER_STEPS = 10_000_000
FLAGS = ("-O3", "-ffp-contract=off", "-fno-math-errno")

#: the pointer tables of ``vf_track`` and ``vf_smc``: (array, the C loop's name for it, written
#: by the loop), in table order; the C declarations are generated from them (:func:`_pointers`)
TRACK_TABLE = (("x", "x", 0), ("y", "y", 0), ("x0", "x0", 0), ("y0", "y0", 0), ("c", "c", 0), ("s", "s", 0),
               ("end", "end", 0), ("can", "can", 0), ("k_theta", "kt", 0), ("theta0", "t0", 0),
               ("delta_m", "dm", 0), ("ye", "ye", 1), ("theta", "theta", 1), ("ratio", "ratio", 1))
SMC_TABLE = (("ye", "ye", 0), ("exponent", "ex", 0), ("arctan", "at", 0), ("gamma", "gamma", 0),
             ("psi", "psi", 0), ("r", "r", 0), ("u", "u", 0), ("beta", "beta", 0), ("drift", "drift", 0),
             ("speed", "speed", 0), ("use_ref", "use_ref", 0), ("omega_ref", "w", 0), ("r_ref_max", "rmax", 0),
             ("psi_ref", "psi_ref", 1), ("r_ref", "r_ref", 1), ("lam", "lam", 0), ("T", "T", 0), ("K", "K", 0),
             ("n3", "n3", 0), ("n1", "n1", 0), ("K_d", "K_d", 0), ("eta", "eta", 0), ("phi", "phi", 0),
             ("rudder_max", "rudder_max", 0), ("anti_windup", "aw", 0), ("dt", "dt", 0), ("z", "z", 1),
             ("kp", "kp", 0), ("ki", "ki", 0), ("ff_fast", "ff", 0), ("n_lo", "lo", 0), ("n_hi", "hi", 0),
             ("dt_s", "dt_s", 0), ("zs", "zs", 1), ("delta", "delta_o", 1), ("n_c", "nc_o", 1),
             ("chi_v", "chi_o", 1), ("err", "err_o", 1), ("s_smc", "s_o", 1), ("psi_c", "psic_o", 1),
             ("psi_t", "psit_o", 1), ("r_d", "rd_o", 1), ("U_d", "ud_o", 1))
TRACK_SLOTS = tuple(key for key, _, _ in TRACK_TABLE)
SMC_SLOTS = tuple(key for key, _, _ in SMC_TABLE)


def _pointers(table) -> str:
    """The C declarations of a pointer table's arrays, ``p[j]`` the j-th."""
    return "\n".join(f"  {'double' if out else 'const double'} *{name} = p[{j}];"
                      for j, (_, name, out) in enumerate(table))


SOURCE = r"""
/* shipgnc: the batched vf-smc step without obstacles (controllers/batched_kernel.py) */
#include <math.h>
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define CLONES
#endif
/* np.maximum / np.minimum: NaN propagates (either operand) */
static inline double npmax(double a, double b) { return (a >= b || a != a) ? a : b; }
static inline double npmin(double a, double b) { return (a <= b || a != a) ? a : b; }
static inline double wrap(double a, double tau) { return a - tau * rint(a / tau); }

/* the tracker's along-track test, eq. (3)'s cross-track error, theta and the log's argument;
   returns the number of ships at the end of their segment (then nothing else is written) */
CLONES long vf_track(long n, const long* st, double** p) {
/*TRACK_POINTERS*/
  long adv = 0;
  for (long i = 0; i < n; i++) {
    double dx = x[i * st[0]] - x0[i], dy = y[i * st[1]] - y0[i];
    double along = dx * c[i] + dy * s[i];
    adv += (can[i] != 0.0) & !(along < end[i]);
  }
  if (adv) return adv;
  for (long i = 0; i < n; i++) {
    double dx = x[i * st[0]] - x0[i], dy = y[i * st[1]] - y0[i];
    double e = -dx * s[i] + dy * c[i];
    double a = fabs(e);
    ye[i] = e;
    theta[i] = kt[i] * fabs(e) + t0[i];
    ratio[i] = (a > 0.0 ? a : 1.0) / dm[i];
  }
  return 0;
}

/* eq. (11) after its transcendental functions, the reference model, eq. (10), the surge PI */
CLONES void vf_smc(long n, const long* st, double** p, long first, long any_ref, double half_pi, double tau) {
/*SMC_POINTERS*/
  for (long i = 0; i < n; i++) {
    double e = ye[i];
    double angle = (e == 0.0) ? 0.0 : ((ex[i] > 700.0) ? half_pi : at[i]);
    double chi_v = gamma[i] - copysign(angle, e);
    double b = (drift[i] != 0.0) ? beta[i * st[5]] : 0.0;
    double psi_d = wrap(chi_v - b, tau);
    double U_d = speed[i];
    double psi_i = psi[i * st[2]], r_i = r[i * st[3]];
    double psi_c = psi_d, r_d = 0.0, r_d_dot = 0.0;
    if (any_ref) {
      if (first) { psi_ref[i] = psi_i; r_ref[i] = r_i; }
      double wi = w[i], dti = dt[i];
      double acc = wi * wi * wrap(psi_d - psi_ref[i], tau) - 2.0 * wi * r_ref[i];
      double r_new = npmin(npmax(r_ref[i] + acc * dti, -rmax[i]), rmax[i]);
      acc = (r_new - r_ref[i]) / dti;
      r_ref[i] = r_new;
      psi_ref[i] = wrap(psi_ref[i] + r_new * dti, tau);
      int use = use_ref[i] != 0.0;
      r_d = use ? r_new : 0.0;
      r_d_dot = use ? acc : 0.0;
      psi_d = use ? psi_ref[i] : psi_d;
    }
    double err = wrap(psi_i - psi_d, tau);
    double l = lam[i];
    double sigma = r_d - 2.0 * l * err - l * l * z[i];
    double sigma_dot = r_d_dot - 2.0 * l * (r_i - r_d) - l * l * err;
    double s = r_i - sigma;
    double q = npmin(npmax(s / phi[i], -1.0), 1.0);
    double delta = (T[i] * sigma_dot + (n3[i] * r_i * r_i + n1[i]) * sigma - K_d[i] * s - eta[i] * q) / K[i];
    int saturated = fabs(delta) >= rudder_max[i];
    int freeze = (aw[i] != 0.0) & saturated & ((delta > 0) == (err < 0));
    z[i] = freeze ? z[i] : z[i] + err * dt[i];
    double e_u = U_d - u[i * st[4]];
    double n_c = ff[i] + kp[i] * e_u + ki[i] * zs[i];
    int grow = ((lo[i] < n_c) & (n_c < hi[i])) | ((n_c >= hi[i]) & (e_u < 0)) | ((n_c <= lo[i]) & (e_u > 0));
    zs[i] = grow ? zs[i] + e_u * dt_s[i] : zs[i];
    delta_o[i] = delta; nc_o[i] = n_c; chi_o[i] = chi_v; err_o[i] = err; s_o[i] = s;
    psic_o[i] = psi_c; psit_o[i] = psi_d; rd_o[i] = r_d; ud_o[i] = U_d;
  }
}
"""
SOURCE = (SOURCE.replace("/*TRACK_POINTERS*/\n", _pointers(TRACK_TABLE) + "\n")
          .replace("/*SMC_POINTERS*/\n", _pointers(SMC_TABLE) + "\n"))

_PROBE = ("import sys, ctypes\n"
          "lib = ctypes.CDLL(sys.argv[2])\n"
          "a = (ctypes.c_double * 8)()\n"
          "st = (ctypes.c_long * 6)(1, 1, 1, 1, 1, 1)\n"
          "p = (ctypes.c_void_p * 64)(*([ctypes.addressof(a)] * 64))\n"
          "lib.vf_track(ctypes.c_long(1), st, p)\n"
          "lib.vf_smc(ctypes.c_long(1), st, p, ctypes.c_long(1), ctypes.c_long(1),"
          " ctypes.c_double(1.0), ctypes.c_double(6.0))\n")

class _State:
    """This process's kernel: the library once found or built, whether the cache was looked up,
    whether a build failed (it is not tried again), the NumPy twin's ship-steps so far."""

    def __init__(self, lib=None, looked_up: bool = False):
        self.lib, self.looked_up, self.failed, self.steps = lib, looked_up, False, 0


_STATE = _State()


def _load(path):
    lib = ctypes.CDLL(str(path))
    lib.vf_track.restype = ctypes.c_long
    lib.vf_track.argtypes = [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]
    lib.vf_smc.restype = None
    lib.vf_smc.argtypes = [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_long,
                           ctypes.c_double, ctypes.c_double]
    return lib


def _write(tmp: str) -> str:
    path = f"{tmp}/batched_vf_smc.c"
    with open(path, "w") as fh:
        fh.write(SOURCE)
    return path


def kernel(build: bool = False):
    """The compiled kernel library (ctypes), or None: the cached one, built when ``build`` is
    True or after :data:`KERNEL_AFTER_STEPS` ship-steps of the NumPy twin in this process."""
    state = _STATE
    if state.lib is not None or state.failed:
        return state.lib
    build = build or state.steps >= KERNEL_AFTER_STEPS
    if state.looked_up and not build:
        return None
    from shipgnc.core.compiled_step import cached_library, probe_in_child
    lib = cached_library("batched_vf_smc", SOURCE, _write, _load,
                         lambda path: probe_in_child(_PROBE, "batched_vf_smc", path), FLAGS, build=build,
                         what="the batched vf-smc step", fallback="batches keep the NumPy step (the same numbers)")
    state.lib, state.looked_up, state.failed = lib, True, build and lib is None
    return lib


def count_steps(ships: int) -> None:
    """Record a NumPy step of ``ships`` ships of a batch the kernel could have taken."""
    _STATE.steps += int(ships)


class VectorFieldKernel:
    """The kernel bound to one :class:`~shipgnc.controllers.batched.BatchedSMCStack` (after its
    reset): its parameter arrays, states and outputs in contiguous arrays, their pointers in two
    tables; :meth:`step` is the stack's step, :meth:`adopt` takes the stack's states after a
    NumPy step."""

    def __init__(self, lib, stack):
        self.lib, self.stack = lib, stack
        n = len(stack.controllers)
        self.n = n
        f = lambda a: np.array(a, dtype=float)   # noqa: E731  (its own copies)
        self.params = {
            "k_theta": f(stack.k_theta), "theta0": f(stack.theta0), "delta_m": f(stack.delta_m),
            "drift": f(stack.drift), "speed": f(stack.speed), "use_ref": f(stack.use_ref),
            "omega_ref": f(stack.omega_ref), "r_ref_max": f(stack.r_ref_max), "lam": f(stack.lam),
            "T": f(stack.T), "K": f(stack.K), "n3": f(stack.n3), "n1": f(stack.n1), "K_d": f(stack.K_d),
            "eta": f(stack.eta), "phi": f(stack.phi), "rudder_max": f(stack.rudder_max),
            "anti_windup": f(stack.anti_windup), "dt": f(stack.dt), "kp": f(stack.kp), "ki": f(stack.ki),
            "ff_fast": f(stack.ff_fast), "n_lo": f(stack.n_lo), "n_hi": f(stack.n_hi), "dt_s": f(stack.dt_s)}
        self.state = {key: np.zeros(n) for key in ("psi_ref", "r_ref", "z", "zs")}
        self.out = {key: np.zeros(n) for key in ("ye", "theta", "ratio", "exponent", "arctan", "delta", "n_c",
                                                  "chi_v", "err", "s_smc", "psi_c", "psi_t", "r_d", "U_d")}
        self.log = np.empty(n)
        self.first = True
        self._track = (ctypes.c_void_p * len(TRACK_SLOTS))()
        self._smc = (ctypes.c_void_p * len(SMC_SLOTS))()
        self._segments()
        for table, slots in ((self._track, TRACK_SLOTS), (self._smc, SMC_SLOTS)):
            for j, key in enumerate(slots):
                arr = self.params.get(key, self.state.get(key, self.out.get(key)))
                if arr is not None:
                    table[j] = arr.ctypes.data
        self._strides = (ctypes.c_long * 6)()
        self._obs_slots = [SMC_SLOTS.index(key) for key in ("psi", "r", "u", "beta")]

    def _segments(self) -> None:
        """The present segments' (x0, y0, c, s, end, gamma) and whether each can still advance."""
        st = self.stack
        x0, y0, c, s, end, gamma = st.cur
        self.seg = [np.ascontiguousarray(a, dtype=float) for a in (x0, y0, c, s, end, gamma)]
        self.can = np.ascontiguousarray(st.k < st.last_seg, dtype=float)
        self._k = st.k
        for j, key in enumerate(("x0", "y0", "c", "s", "end")):
            self._track[TRACK_SLOTS.index(key)] = self.seg[j].ctypes.data
        self._track[TRACK_SLOTS.index("can")] = self.can.ctypes.data
        self._smc[SMC_SLOTS.index("gamma")] = self.seg[5].ctypes.data

    def adopt(self) -> None:
        """Take the stack's states (after its NumPy step) into the kernel's arrays."""
        st = self.stack
        for key in ("z", "zs", "r_ref"):
            np.copyto(self.state[key], getattr(st, key))
        if st.psi_ref is not None:
            np.copyto(self.state["psi_ref"], st.psi_ref)
            self.first = False

    def step(self, t, obs) -> tuple | None:
        """The stack's step on ``obs``: ``(delta_c, n_c, info)`` as its NumPy step returns them
        (views of the kernel's arrays, valid until the next step), or None when an observed
        field is not a float64 vector (the caller then takes the NumPy step)."""
        st = self.stack
        lib, n, tr, sm, strides = self.lib, self.n, self._track, self._smc, self._strides
        fields = [obs["x"], obs["y"], obs["psi"], obs["r"], obs["u"], obs["beta"]]
        for j, a in enumerate(fields):
            if a.dtype != np.float64 or a.ndim != 1 or a.shape[0] != n or a.strides[0] <= 0 or a.strides[0] % 8:
                return None
            strides[j] = a.strides[0] // 8
        if st.k is not self._k:
            self._segments()
        tr[0], tr[1] = fields[0].ctypes.data, fields[1].ctypes.data
        if lib.vf_track(n, strides, tr):
            st._track(obs["x"], obs["y"])   # a ship at the end of its segment: the NumPy tracker
            self._segments()
            lib.vf_track(n, strides, tr)
        o = self.out
        np.log(o["ratio"], out=self.log)
        np.multiply(o["theta"], self.log, out=o["exponent"])
        np.exp(np.minimum(o["exponent"], 700.0), out=o["arctan"])
        np.arctan(o["arctan"], out=o["arctan"])
        for slot, a in zip(self._obs_slots, fields[2:]):
            sm[slot] = a.ctypes.data
        lib.vf_smc(n, strides, sm, 1 if self.first else 0, 1 if st.any_ref else 0, HALF_PI, math.tau)
        self.first = False
        info = {"y_e": o["ye"], "gamma_p": self.seg[5], "segment": st.k.astype(float), "theta": o["theta"],
                "chi_v": o["chi_v"], "psi_err": o["err"], "s": o["s_smc"], "int_psi_err": self.state["z"],
                "delta_smc": o["delta"], "psi_ref": o["psi_t"], "r_ref": o["r_d"], "psi_d": o["psi_c"],
                "U_d": o["U_d"]}
        return o["delta"], o["n_c"], info

    def states(self) -> dict:
        """The controller's states as the stack keeps them (psi_ref None before the first step)."""
        s = self.state
        return {"z": s["z"], "zs": s["zs"], "r_ref": s["r_ref"], "psi_ref": None if self.first else s["psi_ref"]}


