"""Simulation: batched == single, numpy backend == CasADi, golden run, divergence, scenarios."""

import importlib.util
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import rbfanalysis as rbf
from rbfanalysis import CompileWarning

DATA = Path(__file__).parent / "data"


def _load_golden_generator():
    """tests/data/make_golden.py as a module, loaded from its path (sys.path stays as it is)."""
    spec = importlib.util.spec_from_file_location("make_golden", DATA / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


golden_scenario = _load_golden_generator().golden_scenario

SHORT = rbf.paper_scenario(duration=40.0).replace(t_on=10.0)


def test_batched_equals_single():
    scs = [SHORT, SHORT.replace(seed=3), SHORT.replace(controller="inverse_dynamics"),
           SHORT.replace(controller="kinematic"), SHORT.replace(update_law="printed")]
    batch = rbf.simulate_batch(scs)
    for sc, b in zip(scs, batch):
        s = rbf.simulate(sc)
        for name in ("state", "v_c", "v_d", "v_N", "command", "e", "weights_norm"):
            np.testing.assert_allclose(getattr(b, name), getattr(s, name), rtol=0, atol=1e-9)
    lean = rbf.simulate_batch(scs, lean=True)
    np.testing.assert_allclose(lean.distance, np.array([b.distance for b in batch]), atol=1e-9)
    np.testing.assert_allclose(lean.final_state, np.array([b.final_state for b in batch]),
                               atol=1e-9)


def test_numpy_backend_equals_casadi():
    sc = SHORT.replace(duration=15.0, t_on=5.0)
    a = rbf.simulate(sc)
    b = rbf.simulate(sc, backend="numpy")
    # the same kernels evaluated by numpy and by the CasADi virtual machine: round-off only
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.v_N, b.v_N, rtol=0, atol=1e-9)


def test_golden_run():
    ref = np.load(DATA / "golden_run.npz")
    res = rbf.simulate(golden_scenario())
    # a change in any block shows; 1e-10 leaves room for libm differences between machines
    for name in ref.files:
        np.testing.assert_allclose(getattr(res, name), ref[name], rtol=0, atol=1e-10,
                                   err_msg=name)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_compiled_batch_equals_single(tmp_path):
    scs = [SHORT, SHORT.replace(seed=4), SHORT.replace(controller="kinematic")]
    comp = rbf.simulate_batch(scs, compile=True, cache_dir=tmp_path, lean=True)
    full = rbf.simulate_batch(scs, compile=True, cache_dir=tmp_path)
    for j, sc in enumerate(scs):
        single = rbf.simulate(sc)
        np.testing.assert_allclose(comp.distance[j], single.distance, rtol=0, atol=1e-9)
        np.testing.assert_allclose(comp.final_state[j], single.final_state, rtol=0, atol=1e-9)
        for name in ("state", "v_N", "command", "weights_norm"):
            np.testing.assert_allclose(getattr(full[j], name), getattr(single, name), rtol=0,
                                       atol=1e-9, err_msg=name)
    # one batch kernel per output mode (lean and full), named by the hash of the source; no
    # leftovers
    libs = sorted(tmp_path.iterdir())
    assert len(libs) == 2 and all(p.name.startswith("rbf_soa_") for p in libs)
    assert all(p.suffix == ".so" for p in libs)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_compiled_batch_reuses_the_cached_library(tmp_path):
    sc = SHORT.replace(duration=5.0)
    rbf.simulate_batch([sc], compile=True, cache_dir=tmp_path, lean=True)
    (lib,) = tmp_path.iterdir()
    built = lib.stat().st_mtime_ns
    rbf.simulate_batch([sc.replace(seed=1)], compile=True, cache_dir=tmp_path, lean=True)
    assert [p.name for p in tmp_path.iterdir()] == [lib.name]
    assert lib.stat().st_mtime_ns == built


def test_compile_failure_falls_back_to_the_vm(tmp_path):
    # a cache "directory" that is a file: the library cannot be built or kept
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("")
    scs = [SHORT.replace(duration=5.0), SHORT.replace(duration=5.0, seed=2)]
    with pytest.warns(CompileWarning, match="virtual machine"):
        comp = rbf.simulate_batch(scs, compile=True, cache_dir=blocker / "cache", lean=True)
    vm = rbf.simulate_batch(scs, lean=True)
    np.testing.assert_array_equal(comp.distance, vm.distance)


def test_divergence_is_reported_with_the_step():
    # tanh sign +1 with one sample of command delay is unstable (|z| = sqrt(1 + k) > 1)
    sc = rbf.Scenario(controller="kinematic", fidelity="kinematic", duration=60.0,
                      disturbances=rbf.Disturbances(delay=1, saturation=False),
                      initial_state=(0.0, 0.7, 0.0, 0.0, 0.0))
    with pytest.raises(rbf.DivergenceError, match=r"diverged at step \d+") as full:
        rbf.simulate(sc)
    with pytest.raises(rbf.DivergenceError, match="step") as lean:
        rbf.simulate_batch([sc], lean=True)
    # the error carries what its message says: the step, its time and the reason
    for exc in (full.value, lean.value):
        assert f"at step {exc.step} (t = {exc.time:.1f} s): {exc.reason}" in str(exc)
        assert exc.time == exc.step * sc.robot.T0 and "beyond" in exc.reason
    # the other sign tolerates the delay (roots of z^2 - z + 1 - k inside the unit circle)
    res = rbf.simulate(sc.replace(tanh_sign=-1))
    assert res.distance[-1] < 1e-3


def test_metrics():
    res = rbf.simulate(SHORT)
    m = res.metrics((20.0, 40.0))
    sel = (res.t >= 20.0 - 1e-9) & (res.t < 40.0 - 1e-9)
    assert m["iae"] == pytest.approx(np.sum(res.distance[sel]) * 0.1, rel=1e-12)
    assert m["distance"]["max"] == pytest.approx(res.distance[sel].max())
    assert m["distance"]["rms"] >= m["distance"]["mean"]
    assert m["saturation_count"] == 0      # saturation happens only at the start
    assert res.metrics()["saturation_count"] > 0
    assert len(res.to_csv().splitlines()) == res.t.size + 1
    with pytest.raises(ValueError, match="window"):
        res.distance_stats((100.0, 200.0))


def test_scenario_validation():
    with pytest.raises(ValueError, match="duration"):
        rbf.Scenario(duration=-1.0)
    with pytest.raises(ValueError, match="duration"):
        rbf.Scenario(duration=float("nan"))
    with pytest.raises(ValueError, match="t_on"):
        rbf.Scenario(t_on=-1.0)
    with pytest.raises(ValueError, match="fidelity"):
        rbf.Scenario(fidelity="exact")
    with pytest.raises(ValueError, match="seed"):
        rbf.Scenario(seed=-2)
    with pytest.raises(ValueError, match="initial_state"):
        rbf.Scenario(initial_state=(0.0, math.nan, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="controller"):
        rbf.Scenario(controller="pid")
    with pytest.raises(ValueError, match="delay"):
        rbf.simulate_batch([SHORT, SHORT.replace(disturbances=rbf.Disturbances(delay=2))])
    with pytest.raises(ValueError, match="samples"):
        rbf.simulate_batch([SHORT, SHORT.replace(duration=20.0)])
    with pytest.raises(ValueError, match="backend"):
        rbf.simulate(SHORT, backend="julia")


def test_scenario_from_toml(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("""
duration = 20.0
controller = "rbf"
t_on = 5.0
seed = 2
[trajectory]
kind = "figure_eight"
radius = 0.5
[gains]
k_x = 0.4
[disturbances]
delay = 0
[disturbances.payload]
mass = 3.0
[disturbances.friction]
coulomb_v = 0.02
""")
    sc = rbf.load_scenario(path)
    assert sc.trajectory.kind == "figure_eight" and sc.gains.k_x == 0.4
    assert sc.gains.k_v == rbf.PAPER_GAINS.k_v
    assert sc.disturbances.payload.mass == 3.0
    assert rbf.simulate(sc).state.shape == (200, 5)


@pytest.mark.parametrize("data, field", [
    ({"duration": 10.0, "trajectory": {"kind": "spiral"}}, "kind"),
    ({"duration": -1.0, "trajectory": {"kind": "circle"}}, "duration"),
    ({"trajectory": {"kind": "circle"}}, "duration"),
    ({"duration": 10.0}, "trajectory"),
    ({"duration": 10.0, "trajectory": {}}, "trajectory.kind"),
    ({"duration": math.nan, "trajectory": {"kind": "circle"}}, "duration"),
    ({"duration": 10.0, "trajectory": {"kind": "circle"}, "durration": 1}, "durration"),
    ({"duration": 10.0, "trajectory": {"kind": "circle"}, "gains": {"k_x": 2.0}}, "k_x"),
    ({"duration": 10.0, "trajectory": {"kind": "circle"}, "gains": {"kx": 0.1}}, "gains.kx"),
    ({"duration": 10.0, "trajectory": {"kind": "circle"}, "robot": "roomba"}, "robot"),
    ({"duration": 10.0, "trajectory": {"kind": "circle"},
      "disturbances": {"payload": {"mass": math.nan}}}, "mass"),
    ({"duration": 10.0, "trajectory": {"kind": "circle"}, "update_law": "x"}, "update_law"),
    ({"duration": 10.0, "trajectory": {"kind": "circle"}, "update_sign": "printed"},
     "renamed update_law"),
])
def test_bad_scenarios_name_the_field(data, field):
    with pytest.raises(ValueError, match=field):
        rbf.scenario_from_dict(data)
