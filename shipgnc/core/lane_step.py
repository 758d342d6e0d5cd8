"""The batch step as C that advances :data:`LANES` ships with each instruction (SIMD across ships).

CasADi's generated C evaluates one ship's RK4 step as straight-line scalar code; mapped over a
batch it repeats that code ship by ship, so the CPU's vector units idle. Here the step's SX
algorithm (the same instructions, in the same order) is written out again with every work
variable an array of :data:`LANES` ships; each run of instructions between libm calls is one
loop over the ships, which the C compiler turns into vector instructions (AVX-512, AVX2 or
SSE2: ``target_clones`` on GCC picks the widest the CPU has when the library is loaded; the lane
group is forced inline into each clone, or it would be compiled once, for SSE2 only, as it was
until 2026-12-25). Sines, cosines and the other libm calls stay scalar, each in a loop of its
own, so every value is the one the scalar code computes:

* ``-ffp-contract=off``: no fused multiply-add (it would round differently);
* ``-fno-math-errno``: ``sqrt`` becomes the vector instruction (correctly rounded either way);
* no ``-ffast-math``, and libm's scalar ``sin``/``cos``, not a vector math library;
* the sine and the cosine of one value are one ``sincos`` call (glibc computes the same bits as
  ``sin`` and ``cos``: checked on 7.5 million arguments from 1e-300 to 1e300, and by the
  acceptance check below), and a repeated one is computed once;
* ``fmin``/``fmax`` are written as the selects glibc computes (``a < b || b != b ? a : b``:
  NaN and signed zeros as glibc's), which vectorise.

Before a lane step is used, it is evaluated beside the step ``simulate()`` runs on states and
inputs spread over the plant's envelope and must agree **bit for bit**; otherwise, or for a
CasADi operation not translated here, the batched simulator keeps the compiled CasADi map
(:meth:`shipgnc.core.compiled_step.StepEntry.batch_function`). Measured on this project's
2-core Xeon: 1.5-2.3x the compiled map on the five built-in plants (``make bench``), before the
lane group was inlined into its target clones; on the AMD EPYC of 2026-12-25, tanker-model's
step went from 0.30 to 0.17-0.19 us a ship-step with the inlining, ``sincos``, the fmin/fmax
selects and 16 lanes.

The library is cached, locked, hash-checked and probed like the compiled step
(:func:`shipgnc.core.compiled_step.cached_library`). It takes 1-3 s to build, so in
``mode="auto"`` :class:`~shipgnc.core.compiled_step.StepEntry` builds it only after
:data:`~shipgnc.core.compiled_step.LANES_AFTER_STEPS` ship-steps of a plant (a cached one is
used at once).
"""
from __future__ import annotations

import ctypes
import math
import warnings

import casadi as ca
import numpy as np

from shipgnc.core.compiled_step import BATCH_CHUNK, cached_library, probe_in_child

#: ships a lane group advances together (a multiple of the vector width: 16 doubles are two
#: AVX-512 or four AVX2 registers). Measured on the five built-in plants (AMD EPYC with AVX-512,
#: 1 024 ships): 16 lanes 0-20 % faster a ship-step than 8 and 4. It divides
#: :data:`~shipgnc.core.compiled_step.BATCH_CHUNK`, the multiple the batch is padded to
LANES = 16
assert BATCH_CHUNK % LANES == 0, "BATCH_CHUNK must be a whole number of lane groups"
LANE_FLAGS = ("-O3", "-ffp-contract=off", "-fno-math-errno")

_OP = {getattr(ca, n): n[3:] for n in dir(ca) if n.startswith("OP_")}
# CasADi's own C for each operation (casadi_math<T>::print), on the lanes' operands a and b;
# fmin and fmax as the selects glibc's fmin and fmax compute (which vectorise)
_BINARY = {"ADD": "{a}+{b}", "SUB": "{a}-{b}", "MUL": "{a}*{b}", "DIV": "{a}/{b}", "FMIN": "(({a}<{b}||{b}!={b})?{a}:{b})",
           "FMAX": "(({a}>{b}||{b}!={b})?{a}:{b})", "POW": "pow({a},{b})", "CONSTPOW": "pow({a},{b})",
           "ATAN2": "atan2({a},{b})", "LT": "({a}<{b})", "LE": "({a}<={b})", "EQ": "({a}=={b})",
           "NE": "({a}!={b})", "AND": "({a}&&{b})", "OR": "({a}||{b})", "IF_ELSE_ZERO": "({a}?{b}:0)",
           "FMOD": "fmod({a},{b})", "COPYSIGN": "copysign({a},{b})"}
_UNARY = {"ASSIGN": "{a}", "NEG": "(-{a})", "SQ": "{a}*{a}", "TWICE": "2.*{a}", "INV": "1./{a}",
          "SQRT": "sqrt({a})", "SIN": "sin({a})", "COS": "cos({a})", "TAN": "tan({a})", "EXP": "exp({a})",
          "LOG": "log({a})", "TANH": "tanh({a})", "ATAN": "atan({a})", "FABS": "fabs({a})",
          "FLOOR": "floor({a})", "CEIL": "ceil({a})", "NOT": "(!{a})",
          "SIGN": "({a}<0?-1.:({a}>0?1.:{a}))"}

#: operations whose libm call GCC does not vectorise without a vector math library (sqrt, fabs,
#: floor and ceil it turns into exact vector instructions; fmin and fmax are written out as the
#: selects glibc computes, which it vectorises too)
_SCALAR_CALLS = frozenset({"SIN", "COS", "TAN", "EXP", "LOG", "TANH", "ATAN", "ATAN2", "POW", "CONSTPOW",
                           "FMOD", "COPYSIGN"})

_PROBE = ("import sys, ctypes\n"
          "f = ctypes.CDLL(sys.argv[2]).step_lanes\n"
          f"a = (ctypes.c_double * {1000 * LANES})()\n"
          f"f(a, a, a, ctypes.c_long({LANES}))\n")


def lane_source(fn: ca.Function, lanes: int = LANES) -> str | None:
    """C source of ``step_lanes(x, u, out, rows)`` for the SX function ``fn(x, u) -> x_next``.

    ``x`` and ``out`` are (rows, nx) and ``u`` (rows, nu), row-major, ``rows`` a multiple of
    ``lanes``. None when ``fn`` is not an SXFunction of that shape or uses an operation not
    translated here.
    """
    if not fn.is_a("SXFunction") or fn.n_in() != 2 or fn.n_out() != 1 or max(fn.nnz_in(0), fn.nnz_out(0)) > 1000:
        return None   # (the probe's buffer holds LANES rows of up to 1000 values)
    nx, nu, nout = fn.nnz_in(0), fn.nnz_in(1), fn.nnz_out(0)
    trig = _trig_values(fn)
    body, used, temps, done = [], set(), [], {}   # body: (C statement for lane j, is it a libm call)
    for k in range(fn.n_instructions()):
        op, out, arg = _OP.get(fn.instruction_id(k)), fn.instruction_output(k), fn.instruction_input(k)
        if op == "INPUT":
            src, stride = ("x", nx) if arg[0] == 0 else ("u", nu)
            body.append((f"w{out[0]}[j] = {src}[j * {stride} + {arg[1]}];", False))
        elif op == "OUTPUT":
            body.append((f"out[j * {nout} + {out[1]}] = w{arg[0]}[j];", False))
            continue
        elif op == "CONST":
            body.append((f"w{out[0]}[j] = {float(fn.instruction_constant(k)).hex()};", False))
        elif k in trig:
            # the sine and cosine of one value: one sincos call (the same bits as sin and cos
            # in glibc) into temporaries at its first use, copied wherever either is used
            key, ops = trig[k]
            if key not in done:
                done[key] = n = len(done)
                temps += [f"s{n}", f"c{n}"]
                a = f"w{key[0]}[j]"
                call = (f"SINCOS({a}, &s{n}[j], &c{n}[j]);" if ops == {"SIN", "COS"} else
                        f"s{n}[j] = sin({a});" if op == "SIN" else f"c{n}[j] = cos({a});")
                body.append((call, True))
            body.append((f"w{out[0]}[j] = {'s' if op == 'SIN' else 'c'}{done[key]}[j];", False))
        elif op in _BINARY:
            expr = _BINARY[op].format(a=f"w{arg[0]}[j]", b=f"w{arg[1]}[j]")
            body.append((f"w{out[0]}[j] = {expr};", op in _SCALAR_CALLS))
        elif op in _UNARY:
            expr = _UNARY[op].format(a=f"w{arg[0]}[j]")
            body.append((f"w{out[0]}[j] = {expr};", op in _SCALAR_CALLS))
        else:
            return None
        used.add(out[0])
    if not used:
        return None
    # consecutive instructions share one loop over the lanes, which the compiler vectorises;
    # a libm call it cannot vectorise (sin, cos, atan2, ...) gets a loop of its own
    groups, current = [], []
    for stmt, scalar_call in body:
        if scalar_call:
            if current:
                groups.append(current)
            groups.append([stmt])
            current = []
        else:
            current.append(stmt)
    if current:
        groups.append(current)
    body = ["for (j = 0; j < L; j++) {\n    " + "\n    ".join(g) + "\n  }" for g in groups]
    decl = "double " + ", ".join([f"w{i}[L]" for i in sorted(used)] + [f"{t}[L]" for t in temps]) + ";"
    clones = ('#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)\n'
              '__attribute__((target_clones("avx512f", "avx2", "default")))\n#endif\n')
    return (f"/* {fn.name()}: {fn.n_instructions()} instructions, {lanes} ships a lane group */\n"
            "#define _GNU_SOURCE\n#include <math.h>\n"
            "#ifdef __GLIBC__\n#define SINCOS(x, s, c) sincos(x, s, c)\n"
            "#else\n#define SINCOS(x, s, c) (*(s) = sin(x), *(c) = cos(x))\n#endif\n"
            f"#define L {lanes}\n"
            # inlined into each clone below, so that each is vectorised for its own target (a
            # separate group() is compiled once, for the baseline SSE2)
            "static inline __attribute__((always_inline)) void group(const double* restrict x, const double* restrict u, double* restrict out) {\n"
            f"  int j;\n  {decl}\n  " + "\n  ".join(body) + "\n}\n" + clones +
            "void step_lanes(const double* x, const double* u, double* out, long rows) {\n"
            f"  for (long c = 0; c < rows; c += L) group(x + c * {nx}, u + c * {nu}, out + c * {nout});\n}}\n")


def _trig_values(fn: ca.Function) -> dict[int, tuple[tuple[int, int], frozenset]]:
    """The sines and cosines of ``fn``: instruction -> ((work slot, its version), {"SIN", "COS"}
    taken of that value anywhere). CasADi reuses work slots, so a value is its slot and the
    number of writes to it before the instruction; the sine and cosine of one value (the
    kinematics take both of each heading, sometimes twice) share one call."""
    version: dict[int, int] = {}
    keys: dict[int, tuple[int, int]] = {}
    ops: dict[tuple[int, int], set] = {}
    for k in range(fn.n_instructions()):
        op = _OP.get(fn.instruction_id(k))
        if op in ("SIN", "COS"):
            a = fn.instruction_input(k)[0]
            keys[k] = key = (a, version.get(a, 0))
            ops.setdefault(key, set()).add(op)
        if op != "OUTPUT":
            slot = fn.instruction_output(k)[0]
            version[slot] = version.get(slot, 0) + 1
    return {k: (key, frozenset(ops[key])) for k, key in keys.items()}


class LaneStep:
    """A compiled lane step for ``rows`` rows, with the buffer interface of a CasADi Function.

    ``buffer()`` returns ``(buf, evaluate)``: ``buf.set_arg(0 | 1, memoryview)`` binds the state
    and input arrays, ``buf.set_res(0, memoryview)`` the output; ``evaluate()`` steps every row.
    """

    def __init__(self, c_function, rows: int):
        self._fn, self.rows = c_function, int(rows)

    def buffer(self):
        buf = _LaneBuffer(self._fn, self.rows)
        return buf, buf.evaluate


class _LaneBuffer:
    def __init__(self, fn, rows):
        self._fn, self._rows = fn, ctypes.c_long(rows)
        self._arrays = [None, None, None]
        self._ptr = [None, None, None]

    def _bind(self, slot: int, view) -> None:
        arr = np.frombuffer(view, dtype=np.float64)
        self._arrays[slot], self._ptr[slot] = arr, ctypes.c_void_p(arr.ctypes.data)

    def set_arg(self, i: int, view) -> None:
        self._bind(int(i), view)

    def set_res(self, i: int, view) -> None:
        self._bind(2 + int(i), view)

    def evaluate(self) -> None:
        x, u, out = self._ptr
        self._fn(x, u, out, self._rows)


def _load(lib) -> ctypes._CFuncPtr:
    fn = ctypes.CDLL(str(lib)).step_lanes
    fn.restype = None
    fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long]
    return fn


def lane_function(vm: ca.Function, reference: ca.Function, samples: np.ndarray, inputs: np.ndarray,
                  *, build: bool = True):
    """The compiled ``step_lanes`` of ``vm`` if it equals ``reference`` bit for bit, else None.

    Parameters
    ----------
    vm : casadi.Function
        The plant's SX step ``(x, u) -> x_next``.
    reference : casadi.Function
        The step ``simulate()`` evaluates (the compiled twin of ``vm``, or ``vm`` itself).
    samples, inputs : ndarray
        (m, nx) states and (m, nu) inputs (m a multiple of :data:`LANES`) on which both must agree.
    build : bool
        Compile when not cached (False: only a cached library is used).
    """
    source = lane_source(vm)
    if source is None:
        return None
    name = f"{vm.name()}_lanes"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # a failed build keeps the CasADi map, which is exact too
        fn = cached_library(name, source, lambda tmp: _write(tmp, name, source), _load,
                            lambda lib: probe_in_child(_PROBE, name, lib), LANE_FLAGS, build=build,
                            what="the lane-parallel batch step", fallback="the batch keeps the CasADi map")
    if fn is None:
        return None
    x = np.ascontiguousarray(samples, dtype=float)
    u = np.ascontiguousarray(inputs, dtype=float)
    if x.shape != (x.shape[0], vm.nnz_in(0)) or u.shape != (x.shape[0], vm.nnz_in(1)) or x.shape[0] % LANES:
        raise ValueError(f"samples: expected ({LANES}k, {vm.nnz_in(0)}) states and ({LANES}k, {vm.nnz_in(1)}) "
                         f"inputs, got {x.shape} and {u.shape}")
    got = np.empty((x.shape[0], vm.nnz_out(0)))
    fn(x.ctypes.data, u.ctypes.data, got.ctypes.data, x.shape[0])
    want = np.array(reference.map(x.shape[0], "serial")(x.T, u.T)).T
    same = got.shape == want.shape and np.array_equal(got.view(np.int64), want.view(np.int64))
    return fn if same else None


def _write(tmp: str, name: str, source: str) -> str:
    path = f"{tmp}/{name}.c"
    with open(path, "w") as fh:
        fh.write(source)
    return path


def envelope_samples(plant, rows: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """States and inputs spread over ``plant``'s envelope (seeded): where a lane step must equal
    the step it replaces. Speeds at Froude numbers 0.02-0.25, any heading, turning, every
    state perturbed, inputs anywhere within the actuator limits."""
    rng = np.random.default_rng(20261215)
    length = float(plant.hull_length_m)
    speeds = rng.uniform(0.02, 0.25, rows) * math.sqrt(9.81 * length)
    x = np.array([plant.initial_state(0.0, 0.0, float(psi), float(u), float(r)) for psi, u, r in
                  zip(rng.uniform(-math.pi, math.pi, rows), speeds, rng.uniform(-0.3, 0.3, rows) * speeds / length)],
                 dtype=float).reshape(rows, -1)
    x = x + rng.normal(0.0, 0.05, x.shape) * (np.abs(x) + 0.01)
    lo, hi = plant.input_bounds()
    u = rng.uniform(np.asarray(lo, float), np.asarray(hi, float), (rows, len(lo)))
    return x, u
