"""The C kernel of the batched vf-smc step (controllers/batched_kernel.py): the NumPy step's bits."""
import math

import numpy as np
import pytest

from shipgnc.controllers import batched_kernel
from shipgnc.controllers.batched import batched_controller
from shipgnc.core.compiled_step import c_compiler
from shipgnc.core.registry import make_controller, make_plant
from shipgnc.research.campaigns import run_task

from test_batched import scenario

needs_cc = pytest.mark.skipif(c_compiler() is None, reason="no C compiler")

#: paths with a hairpin, a segment shorter than a step's travel and a single long leg; parameter
#: mixes that switch each branch per ship (drift compensation, anti-windup, reference model)
PATHS = [((0.0, 0.0), (40.0, 0.0), (70.0, 25.0)), ((0.0, 0.0), (30.0, 0.0), (0.3, 2.0), (30.0, 4.0)),
         ((0.0, 0.0), (0.02, 0.0), (50.0, 10.0)), ((0.0, 0.0), (400.0, 0.0))]
PARAMS = [{}, {"drift_compensation": False}, {"anti_windup": False, "eta": 0.5}, {"reference_model": True},
          {"reference_model": True, "reference_rate_fraction": 0.2, "boundary_layer": 1e-4}, {"delta_m": 2.0, "lam": 0.3},
          {"reference_model": True, "drift_compensation": False, "anti_windup": False}]


@pytest.fixture(scope="module")
def kernel_lib():
    if c_compiler() is None:
        pytest.skip("no C compiler")
    lib = batched_kernel.kernel(build=True)
    assert lib is not None, "the kernel did not build"
    return lib


def _controllers(scenarios, params):
    return [make_controller("vf-smc", sc, **p) for sc, p in zip(scenarios, params)]


def _pair(n, plant, kernel_lib, monkeypatch, current=(0.0, 0.0)):
    """Two stacks of the same runs: one with the kernel, one NumPy only."""
    scs = [scenario(f"k{i}", waypoints=PATHS[i % len(PATHS)], heading_deg=10.0 * (i % 5) - 20.0, y0=-3.0 + i % 7,
                    plant=plant.name, current=current) for i in range(n)]
    params = [PARAMS[i % len(PARAMS)] for i in range(n)]
    seeds = list(range(n))
    monkeypatch.setattr(batched_kernel, "_STATE", batched_kernel._State(kernel_lib, True))
    fast = batched_controller(_controllers(scs, params), scs, plant, seeds)
    fast.reset(scs, plant, seeds)
    monkeypatch.setattr(batched_kernel, "_STATE", batched_kernel._State(None, True))
    slow = batched_controller(_controllers(scs, params), scs, plant, seeds)
    slow.reset(scs, plant, seeds)
    monkeypatch.setattr(batched_kernel, "_STATE", batched_kernel._State(kernel_lib, True))
    assert fast._kernel is not None and slow._kernel is None
    return fast, slow, scs


def _bits(a):
    """The bits of ``a`` with every NaN made the one NaN (its sign and payload carry nothing)."""
    a = np.where(np.isnan(a), np.nan, np.ascontiguousarray(a, dtype=float))
    return a.view(np.int64)


def _drawn_states(rng, plant, scs, k):
    """States of every ship at step k: near the path, exactly on a segment's line (y_e = 0), 1e5 m
    off it (eq. 11's exponent past 700), at a segment's end (the tracker switches), headings near
    +-pi and wound up by turns, yaw rates that saturate the rudder, and one ship of NaN."""
    n = len(scs)
    x = np.array([plant.initial_state(*sc.initial_position_m, sc.initial_heading_rad, sc.initial_speed_mps,
                                      sc.initial_yaw_rate_rad_s) for sc in scs], dtype=float).reshape(n, -1)
    x[:, 0] += 0.4 * k + rng.normal(0.0, 3.0, n)
    x[:, 1] += rng.normal(0.0, 3.0, n)
    x[:, 2] += rng.normal(0.0, 0.5, n) + np.where(rng.random(n) < 0.2, 2 * math.pi * rng.integers(-3, 4, n), 0.0)
    x[:, 5] = rng.normal(0.0, 0.05, n) * np.where(rng.random(n) < 0.2, 20.0, 1.0)
    x[0::9, 1] = 0.0                         # on the first leg's line
    x[1::9, 1] = 1e5                         # far off it
    x[2::9, 2] = math.pi * (1 - 1e-15)       # heading at the wrap
    if k % 10 == 5:
        x[3::9, 0] = 40.0 + 0.01 * k         # at the end of the first leg
    if k == 7:
        x[4, :] = np.nan
    return x


@needs_cc
@pytest.mark.parametrize("plant_name,current", [("tanker-model", (0.0, 0.0)), ("nomoto", (0.05, -0.1))])
def test_kernel_step_is_the_numpy_step_bit_for_bit(kernel_lib, monkeypatch, plant_name, current):
    plant = make_plant(plant_name, current_ned_mps=current)
    fast, slow, scs = _pair(36, plant, kernel_lib, monkeypatch, current)
    rng = np.random.default_rng(7)
    saw_nan = switched = False
    for k in range(40):
        obs = plant.observe_array(_drawn_states(rng, plant, scs, k))
        with np.errstate(all="ignore"):
            d1, n1, i1 = fast.step(0.1 * k, obs)
            d0, n0, i0 = slow.step(0.1 * k, obs)
        assert fast._kernel is not None, f"the kernel was dropped at step {k}"
        assert set(i1) == set(i0)
        for key, a, b in [("delta_c", d1, d0), ("n_c", n1, n0)] + [(key, i1[key], i0[key]) for key in i0]:
            np.testing.assert_array_equal(_bits(a), _bits(b), err_msg=f"step {k}: {key}")
        saw_nan |= bool(np.isnan(i1["y_e"]).any())
        switched |= bool((np.asarray(slow.k) > 0).any())
    assert saw_nan and switched   # the NaN ship was seen, ships switched segments
    states = fast._kernel.states()
    for key in ("z", "zs", "r_ref", "psi_ref"):
        np.testing.assert_array_equal(_bits(states[key]), _bits(getattr(slow, key)), err_msg=key)


@needs_cc
def test_a_kernel_that_differs_is_dropped_on_the_first_step(kernel_lib, monkeypatch):
    """A kernel whose numbers differ (here K off by 1e-12 in its own copy) fails the first-step
    comparison: the stack steps with NumPy, with NumPy's numbers."""
    plant = make_plant("tanker-model")
    fast, slow, scs = _pair(8, plant, kernel_lib, monkeypatch)
    fast._kernel.params["K"] *= 1 + 1e-12
    obs = plant.observe_array(_drawn_states(np.random.default_rng(1), plant, scs, 0))
    d1, _, _ = fast.step(0.0, obs)
    d0, _, _ = slow.step(0.0, obs)
    assert fast._kernel is None
    np.testing.assert_array_equal(_bits(d1), _bits(d0))


@needs_cc
def test_an_observation_the_kernel_cannot_read_falls_back_to_numpy(kernel_lib, monkeypatch):
    plant = make_plant("tanker-model")
    fast, slow, scs = _pair(8, plant, kernel_lib, monkeypatch)
    rng = np.random.default_rng(2)
    for k in range(3):
        obs = plant.observe_array(_drawn_states(rng, plant, scs, k))
        if k == 2:
            obs = dict(obs, u=obs["u"].astype(np.float32))     # not float64: the kernel cannot read it
        d1, n1, _ = fast.step(0.1 * k, obs)
        d0, n0, _ = slow.step(0.1 * k, obs)
        np.testing.assert_array_equal(_bits(d1), _bits(d0))
        np.testing.assert_array_equal(_bits(n1), _bits(n0))
    assert fast._kernel is None


@needs_cc
def test_campaign_rows_are_the_same_with_and_without_the_kernel(kernel_lib, monkeypatch):
    """Whole campaign tasks (designed controllers, reference model, arrivals, a current): every
    row the same bits whether the kernel is built or not."""
    from shipgnc.research.campaigns import distribution, monte_carlo_cases, scenario_mapping
    draws = {"scenario.initial.heading_deg": distribution({"uniform": [-30.0, 30.0]}),
             "scenario.initial.position_m.1": distribution({"uniform": [-12.0, 12.0]})}
    cases = monte_carlo_cases(scenario_mapping("offset-start"), "vf-smc", 24, draws, root_seed=11)
    monkeypatch.setattr(batched_kernel, "_STATE", batched_kernel._State(kernel_lib, True))
    with_kernel = run_task(cases)
    monkeypatch.setattr(batched_kernel, "_STATE", batched_kernel._State(None, True))
    without = run_task(cases)
    assert [r["status"] for r in with_kernel] == [r["status"] for r in without]
    for a, b in zip(with_kernel, without):
        assert set(a) == set(b)
        for key in a:
            va, vb = a[key], b[key]
            if isinstance(va, float) and math.isnan(va):
                assert isinstance(vb, float) and math.isnan(vb), key
            else:
                assert va == vb, (key, va, vb)


def test_the_kernel_is_built_once_it_pays(tmp_path, monkeypatch):
    """Not cached: nothing is built until KERNEL_AFTER_STEPS ship-steps of the NumPy twin; a
    library already in the cache is taken at once."""
    if c_compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("SHIPGNC_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(batched_kernel, "_STATE", batched_kernel._State())
    monkeypatch.setattr(batched_kernel, "KERNEL_AFTER_STEPS", 1_000)
    assert batched_kernel.kernel() is None
    assert not list((tmp_path / "cache").rglob("batched_vf_smc*.so"))
    batched_kernel.count_steps(1_000)
    assert batched_kernel.kernel() is not None
    monkeypatch.setattr(batched_kernel, "_STATE", batched_kernel._State())   # another process, the same cache
    assert batched_kernel.kernel() is not None
