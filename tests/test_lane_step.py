"""The lane step (shipgnc.core.lane_step): bit for bit the step simulate() runs, or not used."""
import casadi as ca
import numpy as np
import pytest

from shipgnc.core import lane_step
from shipgnc.core.compiled_step import c_compiler, compiled_function, step_for
from shipgnc.core.registry import make_plant, plant_names

needs_cc = pytest.mark.skipif(c_compiler() is None, reason="no C compiler")


def _bits(a):
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


def _every_operation():
    """An SX function (x[4], u[2]) -> out[...] using every operation the lane code translates."""
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    a, b, c, d = x[0], x[1], x[2], x[3]
    p, q = u[0], u[1]
    terms = [a + b, a - b, a * b, a / b, ca.fmin(a, b), ca.fmax(c, d), ca.fabs(a) ** b, c ** 3,
             ca.atan2(a, b), a < b, a <= c, a == b, a != d, ca.logic_and(a < b, c < d),
             ca.logic_or(a > b, c > d), ca.if_else(a < c, b * d, 0), ca.fmod(a, b), -a, ca.sqrt(ca.fabs(b)),
             ca.sin(a), ca.cos(b), ca.tan(c), ca.exp(d), ca.log(ca.fabs(a) + 1), ca.tanh(b), ca.atan(c),
             ca.floor(a), ca.ceil(b), ca.logic_not(a < b), ca.sign(c - 0.25), 2 * a, 1 / b, a * a,
             ca.copysign(a, c - 0.25), ca.fabs(d) ** 2.5, p * ca.sin(q) + 0.1, q / (1 + p * p),
             # the sine and cosine of one value (one sincos call), taken again as new nodes
             ca.sin(a) * ca.cos(a), ca.cos(a) - ca.sin(a), ca.cos(c + d) / (2 + ca.cos(c + d)),
             ca.fmin(ca.fmax(p, c), q)]
    return ca.Function("every_op", [x, u], [ca.vertcat(*terms)])


def test_every_operation_is_translated():
    fn = _every_operation()
    used = {lane_step._OP[fn.instruction_id(k)] for k in range(fn.n_instructions())}
    # every translated operation appears (ASSIGN aside: CasADi emits it for no expression built
    # here; its C is the operand itself)
    assert (set(lane_step._BINARY) | set(lane_step._UNARY)) - used == {"ASSIGN"}
    src = lane_step.lane_source(fn)
    assert src is not None and "step_lanes" in src
    # sin(a), taken twice as separate nodes, and cos(a) are one sincos call
    assert src.count("SINCOS(w") == 1 and "fmin(" not in src and "fmax(" not in src


def test_the_lane_group_is_inlined_into_each_target_clone():
    """Each target clone of step_lanes vectorises the lane group for its own instruction set
    only if the group is inlined into it (a separate group() is compiled once, for SSE2)."""
    src = lane_step.lane_source(_every_operation())
    assert "always_inline" in src.split("void group(")[0].splitlines()[-1]


@needs_cc
def test_every_operation_equals_casadi_generated_code_bit_for_bit():
    fn = _every_operation()
    rng = np.random.default_rng(7)
    m = 4 * 64
    x = rng.uniform(-3.0, 3.0, (m, 4))
    x[::5, 1] = x[::5, 0]            # ties for ==, <=, fmin/fmax
    x[::7, 2] = 0.25                 # sign(0)
    x[::11, 1] = -0.0
    x[3::13, 2], x[5::17, 0] = np.nan, -0.0   # fmin/fmax of NaN and of signed zeros, as glibc's
    u = rng.uniform(-2.0, 2.0, (m, 2))
    reference = compiled_function(fn)
    got = lane_step.lane_function(fn, reference, x, u)
    assert got is not None, "the lane step differs from CasADi's C somewhere (see lane_function)"
    out = np.empty((m, fn.nnz_out(0)))
    got(x.ctypes.data, u.ctypes.data, out.ctypes.data, m)
    want = np.array(reference.map(m)(x.T, u.T)).T
    np.testing.assert_array_equal(_bits(out), _bits(want))


def test_an_operation_it_does_not_translate_keeps_the_casadi_map():
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    fn = ca.Function("erf_step", [x, u], [ca.vertcat(ca.erf(x[0]) + u, x[1])])
    assert lane_step.lane_source(fn) is None


@needs_cc
@pytest.mark.parametrize("name", sorted(plant_names()))
def test_every_plant_lane_step_is_the_compiled_step_bit_for_bit(name):
    """Off the sampled envelope too: states the acceptance check did not see (other seed, wider)."""
    plant = make_plant(name)
    entry = step_for(plant, 0.1, 2)
    fn, rows = entry.batch_function(150, 10 ** 7, True)   # padded to 160 rows
    assert isinstance(fn, lane_step.LaneStep), "the lane step was not accepted for a built-in plant"
    x, u = lane_step.envelope_samples(plant, 4 * 40)
    rng = np.random.default_rng(99)
    x = x * rng.uniform(0.2, 3.0, x.shape)
    assert rows == x.shape[0] == 160
    out = np.empty_like(x)
    buf, evaluate = fn.buffer()
    buf.set_arg(0, memoryview(x.reshape(-1)))
    buf.set_arg(1, memoryview(u.reshape(-1)))
    buf.set_res(0, memoryview(out.reshape(-1)))
    evaluate()
    single = entry.function(0, True)
    want = np.array(single.map(rows)(x.T, u.T)).T
    np.testing.assert_array_equal(_bits(out), _bits(want))


@needs_cc
def test_auto_builds_the_lane_step_once_it_pays(tmp_path, monkeypatch):
    """mode "auto": the CasADi map until the entry has stepped LANES_AFTER_STEPS ship-steps (a
    sweep over plant parameter sets builds no lane library), then the lane step; a library
    already in the cache is taken at once."""
    from shipgnc.core import compiled_step
    monkeypatch.setenv("SHIPGNC_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(compiled_step, "COMPILE_AFTER_STEPS", 1_000)   # the single step compiles at once
    monkeypatch.setattr(compiled_step, "LANES_AFTER_STEPS", 3_000)
    plant = make_plant("nomoto")
    entry = compiled_step.StepEntry(plant, 0.1, 2)
    first, _ = entry.batch_function(8, 1_000, "auto")
    assert entry.compiled is not None and not isinstance(first, lane_step.LaneStep)
    assert not list((tmp_path / "cache" / "compiled").glob("*lanes*.so"))
    entry.batch_function(8, 1_000, "auto")
    later, _ = entry.batch_function(8, 1_000, "auto")   # 3 000 ship-steps reached
    assert isinstance(later, lane_step.LaneStep)
    fresh = compiled_step.StepEntry(plant, 0.1, 2)        # another process, same cache
    assert isinstance(fresh.batch_function(8, 1, "auto")[0], lane_step.LaneStep)
