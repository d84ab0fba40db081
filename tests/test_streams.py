"""The runs' random streams (rbfanalysis.simulation.streams, .philox): Philox4x32-10 against
Random123's known answers, its normals against numpy's own functions and the normal law, one
stream per (seed, run, purpose), and the same numbers whatever runs them (backend, chunk, lane,
thread, Dask worker)."""

import shutil

import numpy as np
import pytest
from scipy import stats

import rbfanalysis as rbf
from rbfanalysis.simulation import chunks, simd
from rbfanalysis.simulation.philox import normal_pair, philox4x32, uniform_pair
from rbfanalysis.simulation.streams import (PURPOSES, network_draws, parameter_generator,
                                            random_inputs, stream_key)

# Random123's tests/kat_vectors, the three "philox4x32 10" lines: counter, key, expected
KAT = [((0, 0, 0, 0), (0, 0), (0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8)),
       ((0xffffffff,) * 4, (0xffffffff,) * 2, (0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd)),
       ((0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344), (0xa4093822, 0x299f31d0),
        (0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1))]

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")


@pytest.mark.parametrize("counter,key,expected", KAT)
def test_philox_known_answers(counter, key, expected):
    assert tuple(int(w) for w in philox4x32(counter, key)) == expected


def test_normals_are_box_muller_of_the_uniforms():
    # the second method: numpy's log, cos and sin (within an ulp or so of the correctly rounded
    # values) on the same 52-bit uniforms; the transform's own functions are within 1 ulp (measured
    # 1 ulp on 2e6 points), so the normals agree to a few ulp of |z| <= 8.5: 1e-14
    x = philox4x32((np.arange(200_000), 7, 1, 2), (3, 4))
    z0, z1 = normal_pair(x)
    u0, u1 = uniform_pair(x)
    r = np.sqrt(-2.0 * np.log(1.0 - u0))
    np.testing.assert_allclose(z0, r * np.cos(2 * np.pi * u1), rtol=0, atol=1e-14)
    np.testing.assert_allclose(z1, r * np.sin(2 * np.pi * u1), rtol=0, atol=1e-14)


def test_normals_follow_the_normal_law():
    # 4e5 draws: the KS statistic of N(0, 1) is below 1.36 / sqrt(n) = 0.0022 at 95 %; a wrong
    # quadrant or scale gives 0.1 or more. Mean, variance and the correlation of the pair within
    # 5 standard errors (1 / sqrt(n) = 0.0022; 0.0032 for the variance)
    z0, z1 = normal_pair(philox4x32((np.arange(200_000), 0, 0, 1), (11, 12)))
    z = np.concatenate([z0, z1])
    assert stats.kstest(z, "norm").statistic < 0.0022 * 1.5
    assert abs(z.mean()) < 5 * 0.0016 and abs(z.var() - 1) < 5 * 0.0032
    assert abs(np.corrcoef(z0, z1)[0, 1]) < 5 * 0.0023


def test_two_campaign_seeds_give_different_noise_for_the_same_run():
    # the bug of issue 25: run 3's noise was the same under campaign seeds 0 and 1
    design = rbf.synthesize()
    a, = rbf.validation.monte_carlo_scenarios(design, [3], seed=0)
    b, = rbf.validation.monte_carlo_scenarios(design, [3], seed=1)
    assert (a.seed, a.run, b.seed, b.run) == (0, 3, 1, 3)
    noise = slice(6, 13)
    ua, ub = a.inputs()[:, noise], b.inputs()[:, noise]
    active = np.std(ua, axis=0) > 0
    assert active.any() and not np.any(ua[:, active] == ub[:, active])
    assert not np.array_equal(a.initial_carry(), b.initial_carry())


def test_no_two_runs_or_purposes_share_a_stream():
    # the first 64 draws of each stream of (seed, run) in 0..3 x 0..3 and each purpose: all
    # distinct (a shared stream would repeat a whole block)
    seen = {}
    for seed in range(4):
        for run in range(4):
            g = parameter_generator(seed, run).random(4)
            ref = parameter_generator(seed, run, "reference").random(4)
            U = random_inputs([(seed, run)], np.full((1, 7), 1.0), np.full((1, 7), np.inf), 8)
            W, C = network_draws([(seed, run)], 8, 8)
            for name, block in (("parameters", g), ("reference", ref), ("noise", U[:5].ravel()),
                                ("slip", U[5:].ravel()), ("network", W.ravel()),
                                ("centres", C.ravel())):
                seen[seed, run, name] = block[:4].tobytes()
    assert len(set(seen.values())) == len(seen)
    # and the parameters of run 0 under seed S are not the noise of run S under seed 0 (the
    # old scheme's [S, 0] served both)
    assert parameter_generator(5, 0).standard_normal() != random_inputs(
        [(0, 5)], np.ones((1, 7)), np.full((1, 7), np.inf), 1)[0, 0, 0]
    assert set(PURPOSES.values()) == {0, 1, 2, 3, 4}


def test_a_channel_does_not_depend_on_the_others():
    # channel 2 (heading noise) is the same whether the others are drawn or switched off, and
    # a channel whose deviation is 0 is exactly 0
    on, off = np.ones((1, 7)), np.zeros((1, 7))
    off[0, 2] = 1.0
    inf = np.full((1, 7), np.inf)
    a = random_inputs([(1, 2)], on, inf, 50)
    b = random_inputs([(1, 2)], off, inf, 50)
    np.testing.assert_array_equal(a[2], b[2])
    assert np.all(b[[0, 1, 3, 4, 5, 6]] == 0.0)
    # a window later in the run is the same stream from its sample on
    np.testing.assert_array_equal(random_inputs([(1, 2)], on, inf, 20, first_step=30),
                                  a[:, :, 30:50])


@pytest.mark.parametrize("kw,name", [({"seed": -1}, "seed"), ({"seed": 2 ** 32}, "seed"),
                                     ({"run": 2 ** 32}, "run"), ({"run": 1.5}, "run")])
def test_keys_out_of_range_are_refused(kw, name):
    with pytest.raises(ValueError, match=name):
        rbf.Scenario(duration=1.0, **kw)
    with pytest.raises(ValueError, match=name):
        stream_key(kw.get("seed", 0), kw.get("run", 0))


def test_a_campaign_seed_out_of_range_is_refused_before_any_work():
    with pytest.raises(ValueError, match="seed"):
        rbf.campaign(rbf.synthesize(), runs=2, seed=2 ** 32)


SHORT = rbf.paper_scenario(duration=20.0).replace(t_on=5.0)
BATCH = [SHORT.replace(seed=s, run=r) for s in (0, 9) for r in range(9)] \
    + [SHORT.replace(controller="kinematic", run=3)]


@needs_gcc
def test_the_same_numbers_whatever_the_chunk_and_the_threads():
    # a lane's numbers are its own: any chunk size, any thread count, any order, bit for bit
    k = simd.soa_kernel(SHORT.structure, "metrics")
    C, _ = chunks.run_batch(k, BATCH)
    for chunk, threads in ((k.lanes, 2), (3 * k.lanes, 1), (1000, 2)):
        Cx, _ = chunks.run_batch(k, BATCH, chunk=chunk, n_threads=threads)
        np.testing.assert_array_equal(Cx, C)
    Cr, _ = chunks.run_batch(k, BATCH[::-1], chunk=k.lanes, n_threads=2)
    np.testing.assert_array_equal(Cr[:, ::-1], C)


@needs_gcc
def test_the_same_numbers_on_every_backend():
    # the SIMD kernel, the CasADi VM and the numpy backend on the same scenarios: the kernel's
    # libmvec rounds sin/cos/exp/tanh within 4 ulp (the VM and numpy: glibc's, within 1), which
    # the closed loop carries to 1e-13 m over 200 samples (measured); 1e-10 m leaves margin and
    # is far below what a metric resolves. The VM and the numpy backend read the same inputs
    scs = BATCH[:3] + BATCH[-1:]
    fast = rbf.simulate_batch(scs, compile=True)
    vm = rbf.simulate_batch(scs, compile=False)
    for j, sc in enumerate(scs):
        ref = rbf.simulate(sc, backend="numpy")
        np.testing.assert_allclose(vm[j].state, ref.state, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast[j].state, ref.state, rtol=0, atol=1e-10)


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed", reason="the [distributed] extra is not "
                                                            "installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cl, \
            distributed.Client(cl, set_as_default=False) as c:
        yield c


@needs_gcc
def test_the_same_numbers_on_dask_workers(client):
    # chunks of 2 and of 7 scenarios on two worker processes: the in-process numbers, bit for bit
    here = rbf.simulate_metrics(BATCH, metrics_from=2.0)
    for chunk in (2, 7):
        there = rbf.simulate_metrics(BATCH, metrics_from=2.0, client=client, chunk=chunk)
        np.testing.assert_array_equal(there.distance_max, here.distance_max)
        np.testing.assert_array_equal(there.final_state, here.final_state)
