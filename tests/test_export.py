"""The exported C controller against the Python controller it was generated from.

The reference is the simulation (``rbf.simulate``, the controller stack traced into CasADi's
virtual machine with the design's numbers as parameters); the C program is CasADi's generated
code with the numbers as constants, compiled by gcc and driven through stdin by the measurements
the simulated controller saw (true state plus the run's noise, re-drawn from the scenario's
seed). Tolerance 1e-12 on the commands (m/s, rad/s of order 0.1-1): only rounding may differ.
"""

import json
import os
import shutil
import stat
import subprocess
from dataclasses import replace

import numpy as np
import pytest

import rbfanalysis as rbf
from rbfanalysis.simulation.layout import INPUTS
from rbfanalysis.simulation.streams import scenario_network
from rbfanalysis.cli import main

GCC = shutil.which("gcc")
MAKE = shutil.which("make")
needs_gcc = pytest.mark.skipif(GCC is None, reason="no C compiler: gcc is not on the PATH")
needs_make = pytest.mark.skipif(GCC is None or MAKE is None,
                                reason="gcc or make is not on the PATH")

ISSUE_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror"]
"""The flags the export must compile under (the hand-written files and the generated one)."""


def _paper(**changes):
    gains = changes.pop("gains", rbf.PAPER_GAINS)
    law = changes.pop("update_law", "gradient")
    return rbf.paper_scenario(update_law=law, gains=gains).replace(**changes)


SETTINGS = {
    # the paper's experiment: gradient law, tanh sign +1, compensator on at 83 s
    "paper": _paper(),
    # the bounded law with bounds below the weights the gradient law reaches (0.012, 0.016), so
    # the projection acts, and the other tanh sign
    "projection": _paper(update_law="projection", tanh_sign=-1,
                         gains=replace(rbf.PAPER_GAINS, weight_bound=(0.005, 0.008))),
    # another structure (no v_N history: t_a = 1), a dead zone, the printed (drifting) law
    "printed_M4": _paper(update_law="printed",
                         gains=replace(rbf.PAPER_GAINS, M=4, t_a=1, t_b=3, epsilon=1e-3)),
    # the nominal inverse dynamics alone: the network is compiled in but never acts
    "inverse_dynamics": _paper(controller="inverse_dynamics"),
    # the adaptive dynamic compensation: theta_hat adapts from the switch-on on
    "adaptive": _paper(controller="adaptive"),
}


def _build(folder, out):
    """gcc with the issue's flags on every .c of the export."""
    sources = sorted(str(p) for p in folder.glob("*.c"))
    proc = subprocess.run([GCC, *ISSUE_FLAGS, "-O2", "-o", str(out), *sources, "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def _records(sc, res):
    """The 11 numbers per sample the example reads: measured state, r_ref(k..k+2)."""
    U, sl = sc.inputs(), INPUTS.slices
    y = res.state + U[:, sl["noise"]]
    refs = np.hstack([U[:, sl["ref0"]], U[:, sl["ref1"]], U[:, sl["ref2"]]])
    return np.hstack([y, refs])


def _run(exe, rows):
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in rows) + "\n"
    proc = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return np.array([[float(v) for v in line.split()] for line in proc.stdout.splitlines()])


@needs_gcc
@pytest.mark.parametrize("name", sorted(SETTINGS))
def test_compiled_export_matches_the_python_controller(name, tmp_path):
    sc = SETTINGS[name]
    res = rbf.simulate(sc)
    # the comparison must exercise the compensator: on, adapting, and (projection) bounded
    on = res.t >= sc.t_on
    if sc.controller == "rbf":
        assert np.abs(res.v_N[on]).max() > 1e-4 and res.adapted.sum() > 100
    elif sc.controller == "adaptive":
        assert not res.v_N.any() and res.adapted.sum() > 100
        assert np.abs(res.theta_hat[-1] - res.theta_hat[0]).max() > 1e-2
    else:
        assert not res.v_N.any() and not res.adapted.any()
    assert np.all(res.v_N[~on] == 0.0)
    if sc.update_law == "projection":
        # within the balls, and on a ball's surface at the end (the projection acts)
        w = np.linalg.norm(res.weights, axis=0)
        assert np.all(w <= np.array(sc.gains.weight_bound) * (1 + 1e-9))
        assert np.any(np.isclose(w, sc.gains.weight_bound, rtol=1e-9, atol=0))
    exported = rbf.export_c(sc, tmp_path / "c")
    exe = _build(tmp_path / "c", tmp_path / "rbf_example")
    cmd = _run(exe, _records(sc, res))
    assert cmd.shape == (sc.n_steps, 2) == (2500, 2)
    np.testing.assert_allclose(cmd, res.v_ref, rtol=0, atol=1e-12)
    assert exported.settings["update_law"] == sc.update_law
    assert exported.settings["tanh_sign"] == sc.tanh_sign


@needs_make
def test_plain_make_builds_the_example_with_the_strict_flags(tmp_path):
    rbf.export_c(SETTINGS["paper"], tmp_path)
    proc = subprocess.run([MAKE, "CC=gcc"], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert all(flag in proc.stdout for flag in ISSUE_FLAGS)  # make echoes its commands
    # a malformed record is refused (exit 2), not turned into a command
    bad = subprocess.run([str(tmp_path / "rbf_example")], input="1 2 3\n", capture_output=True,
                         text=True, timeout=10)
    assert bad.returncode == 2 and "expected 11 numbers" in bad.stderr
    # a non-finite measurement is a numerical failure, reported, with no command written
    nan = subprocess.run([str(tmp_path / "rbf_example")], input="nan" + " 0" * 10 + "\n",
                         capture_output=True, text=True, timeout=10)
    assert nan.returncode == 1 and "failed (code 1)" in nan.stderr and nan.stdout == ""


@needs_gcc
def test_logged_signals_match_the_simulation(tmp_path):
    """rbf_signals: v_N and the inverse-dynamics command as the simulation records them."""
    sc = SETTINGS["paper"].replace(duration=100.0)
    res = rbf.simulate(sc)
    rbf.export_c(sc, tmp_path)
    harness = tmp_path / "log.c"
    harness.write_text(
        '#include <stdio.h>\n#include "rbf_controller.h"\n'
        "int main(void) {\n  rbf_state s; rbf_signals g; double in[11], v[2]; int n;\n"
        "  rbf_init(&s);\n  for (;;) {\n"
        '    for (n = 0; n < 11; n++) if (scanf("%lf", &in[n]) != 1) return 0;\n'
        "    if (rbf_step(&s, in, in + 5, v, &g) != RBF_OK) return 1;\n"
        '    printf("%.17g %.17g %.17g %.17g %.17g\\n", g.v_N[0], g.v_N[1], g.v_d[0], '
        "g.v_d[1], g.adapted);\n  }\n}\n", encoding="utf-8")
    sources = [str(harness)] + [str(tmp_path / f) for f in ("rbf_controller.c",
                                                           "rbf_controller_step.c")]
    proc = subprocess.run([GCC, *ISSUE_FLAGS, "-O2", "-o", str(tmp_path / "log"), *sources,
                           "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = _run(tmp_path / "log", _records(sc, res))
    np.testing.assert_allclose(out[:, 0:2], res.v_N, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[:, 2:4], res.v_d, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(out[:, 4], res.adapted)


def test_controller_function_is_the_stack_of_the_numpy_controller():
    """The traced Function against ControllerStack (the per-step numpy object) on one step,
    from the design's initial network."""
    sc = SETTINGS["projection"]
    F = rbf.deploy.controller_function(sc)
    ctrl = rbf.ControllerStack(sc.robot, sc.gains, sc.controller, sc.tanh_sign, sc.update_law,
                               sc.centre_rate, sc.sign_dv, sc.centre_bound, t_on=0.0,
                               network=scenario_network(sc))
    x = rbf.deploy.controller_initial_state(sc)
    rng = np.random.default_rng(3)
    for k in range(5):
        y = [0.7, 0.1, 1.6, 0.05, 0.1] + 0.01 * rng.standard_normal(5)
        refs = np.array([[0.75, 0.0], [0.75, 0.007], [0.749, 0.014]]) + 0.01 * k
        out = ctrl.step(k, y, refs)
        res = F(x.tolist(), list(y), refs.ravel().tolist(), 1.0)
        x = res[0].full().ravel()
        np.testing.assert_allclose(res[1].full().ravel(), out["command"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(x[:2 * sc.gains.M].reshape(-1, 2), ctrl.weights, atol=1e-15)


def test_export_refuses_what_it_cannot_export(tmp_path):
    with pytest.raises(ValueError, match="predictor"):
        rbf.export_c(SETTINGS["paper"], tmp_path / "a", predictor="smith")
    with pytest.raises(ValueError, match="scenario()"):
        rbf.export_c(object(), tmp_path / "b")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="directory"):
        rbf.export_c(SETTINGS["paper"], tmp_path / "file")

    class Design:  # duck-typed: what GainDesign.scenario() will return
        predictor = "delay_line"

        def scenario(self):
            return SETTINGS["paper"]

    with pytest.raises(ValueError, match="predictor must be one of"):
        rbf.export_c(Design(), tmp_path / "c")
    assert not (tmp_path / "c").exists()  # refused before any work


def _cli(argv, capsys):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_cli_export_of_a_scenario_toml_and_a_design_json(tmp_path, capsys):
    toml = tmp_path / "scenario.toml"
    toml.write_text('duration = 10.0\ncontroller = "rbf"\nupdate_law = "projection"\n'
                    "tanh_sign = -1\nt_on = 2.0\n[trajectory]\nkind = \"circle\"\n"
                    "[gains]\nweight_bound = [0.1, 0.2]\n", encoding="utf-8")
    code, out, _ = _cli(["export", str(toml), "--out", str(tmp_path / "c1"), "--json"], capsys)
    assert code == 0
    payload = json.loads(out)
    s = payload["settings"]
    assert (s["update_law"], s["tanh_sign"], s["weight_bound"], s["predictor"], s["t_on"]) \
        == ("projection", -1, [0.1, 0.2], "none", 2.0)
    assert s["delay_steps"] == 0
    for path in payload["files"]:
        assert (tmp_path / "c1").joinpath(path.rsplit("/", 1)[-1]).is_file()
    header = (tmp_path / "c1" / "rbf_controller.h").read_text()
    assert "update_law = projection" in header and "#define RBF_T_ON 2.0" in header

    # the same scenario as design --json carries it
    sc = rbf.load_scenario(toml)
    design = tmp_path / "design.json"
    design.write_text(json.dumps({"controller_scenario": rbf.scenario_to_dict(sc),
                                  "predictor": "none"}), encoding="utf-8")
    code, out, _ = _cli(["export", str(design), "--out", str(tmp_path / "c2"), "--json"], capsys)
    assert code == 0 and json.loads(out)["settings"] == payload["settings"]
    assert (tmp_path / "c2" / "rbf_controller_step.c").read_text() == \
        (tmp_path / "c1" / "rbf_controller_step.c").read_text()


def test_cli_export_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"gains": {}}), encoding="utf-8")
    code, out, err = _cli(["export", str(bad), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "controller_scenario" in err and out == ""
    delayed = tmp_path / "delayed.json"
    delayed.write_text(json.dumps({"controller_scenario": rbf.scenario_to_dict(rbf.Scenario()),
                                   "predictor": "smith"}), encoding="utf-8")
    code, _, err = _cli(["export", str(delayed), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "predictor" in err
    code, _, err = _cli(["export", str(tmp_path / "missing.toml"), "--out", str(tmp_path)],
                        capsys)
    assert code == 2 and "missing.toml" in err
    code, _, err = _cli(["export", str(delayed)], capsys)
    assert code == 2 and "--out" in err


def test_cli_export_of_a_spec(tmp_path, capsys):
    """A spec goes through synthesize, and the design's whole controller is exported."""
    spec = tmp_path / "spec.toml"
    spec.write_text('[robot]\npreset = "pioneer_2dx"\n[design]\ntheta_rel_error = 0.1\n',
                    encoding="utf-8")
    code, out, err = _cli(["export", str(spec), "--out", str(tmp_path / "c"), "--json"], capsys)
    assert code == 0, err
    payload = json.loads(out)
    assert payload["files"] and payload["settings"]["update_law"] == "projection"
    assert payload["settings"]["tanh_sign"] == -1


def test_exported_files_have_the_umask_permissions(tmp_path):
    # written atomically through a temporary name, but with the mode of a plain open() (a
    # mkstemp file would be 0600: unreadable to the robot's other users)
    old = os.umask(0o022)
    try:
        exported = rbf.export_c(SETTINGS["paper"], tmp_path / "c")
    finally:
        os.umask(old)
    for name in exported.files:
        assert stat.S_IMODE((tmp_path / "c" / name).stat().st_mode) == 0o644, name
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == sorted(exported.files)


# --- the covered set in C: rbf_state.coverage ----------------------------------------------

COVERAGE_HARNESS = (
    '#include <stdio.h>\n#include "rbf_controller.h"\n'
    "int main(void) {\n  rbf_state s; double in[11]; rbf_real y[11], v[2]; int n;\n"
    "  rbf_init(&s);\n  for (;;) {\n"
    '    for (n = 0; n < 11; n++) { if (scanf("%lf", &in[n]) != 1) return 0; '
    "y[n] = (rbf_real)in[n]; }\n"
    "    if (rbf_step(&s, y, y + 5, v, NULL) != RBF_OK) return 1;\n"
    '    printf("%u %.17g %.17g\\n", s.coverage, (double)v[0], (double)v[1]);\n  }\n}\n')


def _coverage_run(sc, folder):
    """The exported controller of ``sc`` on the simulation's measurements: per sample
    ``rbf_state.coverage`` after the step, the C commands, the records and the result."""
    res = rbf.simulate(sc)
    rbf.export_c(sc, folder)
    (folder / "cov.c").write_text(COVERAGE_HARNESS, encoding="utf-8")
    sources = [str(folder / f) for f in ("cov.c", "rbf_controller.c", "rbf_controller_step.c")]
    proc = subprocess.run([GCC, *ISSUE_FLAGS, "-O2", "-o", str(folder / "cov"), *sources, "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    records = _records(sc, res)
    out = _run(folder / "cov", records)
    return out[:, 0].astype(int), out[:, 1:], records, res


def _expected_bits(sc, records, v_ref):
    """The bits by hand, per sample and kept once set: 1 a channel at or past the robot's limit
    (the simulation's count: v_ref^2 >= limit^2 (1 + 1e-7)), 2 the measured |v| above the
    premise's V, 4 |w| above its W."""
    V, W = sc.covered.velocity_limits
    lim = np.array([sc.robot.v_max, sc.robot.w_max])
    step = ((v_ref ** 2 >= lim ** 2 * 1.0000001).any(axis=1) * 1
            | (np.abs(records[:, 3]) > V) * 2 | (np.abs(records[:, 4]) > W) * 4)
    return np.bitwise_or.accumulate(step)


@pytest.fixture(scope="module")
def certified():
    return rbf.synthesize()


@needs_gcc
def test_c_coverage_stays_zero_in_a_covered_run(certified, tmp_path):
    sc = certified.scenario(duration=60.0)
    header_pm = certified.certificate.premise
    bits, cmd, records, res = _coverage_run(sc, tmp_path)
    np.testing.assert_allclose(cmd, res.v_ref, rtol=0, atol=1e-12)
    assert not bits.any()
    np.testing.assert_array_equal(bits, _expected_bits(sc, records, res.v_ref))
    header = (tmp_path / "rbf_controller.h").read_text()
    assert "#define RBF_COVERED 1" in header
    assert f"#define RBF_V_PREMISE {header_pm.V!r}" in header
    assert f"#define RBF_W_PREMISE {header_pm.W!r}" in header


@needs_gcc
def test_c_coverage_bits_mark_the_samples_a_run_leaves_the_premise(certified, tmp_path):
    """Started 0.6 m off the circle: the commands saturate and the speed leaves the premise;
    each bit is set from the sample the hand count says, and the Python run warns too."""
    sc = certified.scenario(duration=20.0, initial_state=(0.0, -0.6, 0.0, 0.0, 0.0))
    with pytest.warns(rbf.CoverageWarning, match="saturated"):
        bits, cmd, records, res = _coverage_run(sc, tmp_path)
    expected = _expected_bits(sc, records, res.v_ref)
    np.testing.assert_array_equal(bits, expected)
    assert bits[-1] & 1 and bits[-1] & 2  # both happen (else the test would not test them)
    assert bits[0] == 1  # the first command saturates; the speed is left later
    np.testing.assert_allclose(cmd, res.v_ref, rtol=0, atol=1e-12)  # the commands unchanged


def test_c_coverage_is_off_for_a_scenario_without_a_certificate(tmp_path):
    rbf.export_c(SETTINGS["paper"], tmp_path)
    header = (tmp_path / "rbf_controller.h").read_text()
    assert "#define RBF_COVERED 0" in header and "#define RBF_V_PREMISE INFINITY" in header


@needs_make
def test_cli_export_of_a_design_json_keeps_the_covered_set(certified, tmp_path, capsys):
    """The JSON of ``design --json`` exports with its premise; the example says on stderr when
    a run leaves it, and its commands and exit status stay those of the controller."""
    from rbfanalysis.cli._common import json_text
    path = tmp_path / "design.json"
    path.write_text(json_text(certified.to_dict()), encoding="utf-8")
    code, _, err = _cli(["export", str(path), "--out", str(tmp_path / "c")], capsys)
    assert code == 0, err
    header = (tmp_path / "c" / "rbf_controller.h").read_text()
    V = certified.certificate.premise.V
    assert "#define RBF_COVERED 1" in header and f"#define RBF_V_PREMISE {V!r}" in header
    proc = subprocess.run([MAKE, "CC=gcc"], cwd=tmp_path / "c", capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    refs = "0.75 0 0.75 0.01 0.7499 0.02"
    far = subprocess.run([str(tmp_path / "c" / "rbf_example")], input=f"0 -0.6 0 0 0 {refs}\n",
                         capture_output=True, text=True, timeout=10)
    assert far.returncode == 0 and len(far.stdout.splitlines()) == 1
    assert "record 1: outside the certificate's covered set (coverage 0x1: saturated)" \
        in far.stderr
    near = subprocess.run([str(tmp_path / "c" / "rbf_example")],
                          input=f"0.75 0 1.5707963 0.075 0.1 {refs}\n", capture_output=True,
                          text=True, timeout=10)
    assert near.returncode == 0 and near.stderr == ""
