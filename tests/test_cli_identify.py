"""The `identify` subcommand: JSON keys on the shipped MRCLAM excerpt, the robot TOML of `--out`
read back by the spec readers, `--model`, the CSV format, and bad input (exit 2 naming the option
or the file and line)."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

import rbfanalysis as rbf
from rbfanalysis.cli import main

DATA = Path(__file__).parent / "data" / "mrclam"
PAIR = [str(DATA / "ds6_robot1_odometry.dat"), str(DATA / "ds6_robot1_groundtruth.dat")]


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """``identify --json --out DIR`` on the excerpt, run once: (exit code, JSON, folder)."""
    out = tmp_path_factory.mktemp("identify")
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["identify", *PAIR, "--format", "mrclam", "--json", "--out", str(out)])
    return code, json.loads(buf.getvalue()), out


def test_identify_json_keys(identified):
    code, payload, _ = identified
    assert code == 0
    assert len(payload["theta"]) == 6 and len(payload["theta_std"]) == 6
    assert isinstance(payload["delay_steps"], int)
    assert set(payload["free_run_r2"]) == {"v", "w"}
    assert {"kinematic", "first_order"} <= set(payload["baselines"])
    for base in payload["baselines"].values():
        assert {"v", "w"} <= set(base)
    # the must-show of issue 21, on the shipped excerpt
    for ch in ("v", "w"):
        assert payload["free_run_r2"][ch] > payload["baselines"]["kinematic"][ch]
        assert payload["free_run_r2"][ch] >= payload["baselines"]["first_order"][ch] - 0.05


def test_identify_out_writes_a_robot_the_spec_readers_load(identified, tmp_path, capsys):
    _, payload, out = identified
    for name in ("robot.toml", "identify.json", "identification.png", "delay_scan.png"):
        assert (out / name).exists()
    data = tomllib.loads((out / "robot.toml").read_text())
    assert data["robot"]["theta"] == pytest.approx(payload["theta"], rel=1e-15)
    spec = rbf.load_spec(out / "robot.toml")  # what `design ROBOT.toml` reads
    assert spec.robot.theta == pytest.approx(payload["theta"], rel=1e-15)
    assert spec.delay_steps == payload["delay_steps"] and spec.robot.T0 == 0.1
    # the robot in a spec of its own, with delay_steps = 2, as `design SPEC.toml` reads it
    text = (out / "robot.toml").read_text().replace(
        f"delay_steps = {payload['delay_steps']}", "delay_steps = 2")
    (tmp_path / "spec.toml").write_text(text)
    assert rbf.load_spec(tmp_path / "spec.toml").delay_steps == 2


def test_design_of_the_identified_robot_with_two_samples_of_delay_is_explained(identified,
                                                                               tmp_path,
                                                                               capsys):
    """The must-show of issue 21: ``design SPEC.toml`` on the identified robot with
    ``delay_steps = 2`` gives an explained infeasibility (exit 1, what to relax): with the log's
    command limits before any solve (the circle's speed with its margins is beyond them), and
    ``validate`` and ``campaign`` of the same file say the same before running anything. With
    the Create's own limits (0.5 m/s, 4.2 rad/s) the answer is also infeasible, after the
    solves and the delay-0 proof (207 s measured: too long for the suite; docs/identification.md
    has its message)."""
    _, payload, out = identified
    text = (out / "robot.toml").read_text().replace(
        f"delay_steps = {payload['delay_steps']}", "delay_steps = 2")
    (tmp_path / "spec.toml").write_text(text)
    assert rbf.load_spec(tmp_path / "spec.toml").delay_steps == 2
    capsys.readouterr()
    assert main(["design", str(tmp_path / "spec.toml"), "--json"]) == 1
    answer = json.loads(capsys.readouterr().out)
    assert answer["feasible"] is False
    advice = " ".join(r["advice"] for r in answer["relax"])
    assert "v_max" in advice
    # validate and campaign run on the same file: the same answer, nothing run
    assert main(["validate", str(tmp_path / "spec.toml"), "--json"]) == 1
    checked = json.loads(capsys.readouterr().out)
    assert checked["checks"] == [] and "v_max" in json.dumps(checked["infeasible"])
    assert main(["campaign", str(tmp_path / "spec.toml"), "--runs", "4", "--json"]) == 1
    captured = capsys.readouterr()
    ran = json.loads(captured.out)
    assert ran["feasible"] is False and "v_max" in ran["error"] and "v_max" in captured.err


def test_identify_model_scores_a_given_robot(identified, capsys):
    _, payload, out = identified
    code = main(["identify", *PAIR, "--format", "mrclam", "--model", str(out / "robot.toml"),
                 "--json"])
    scored = json.loads(capsys.readouterr().out)
    assert code == 0
    assert set(scored["free_run_r2"]) == {"v", "w"}
    assert scored["delay_steps"] == payload["delay_steps"]
    assert scored["delay_from"] == "the file's [design] delay_steps"
    assert scored["theta"] == pytest.approx(payload["theta"], rel=1e-15)
    # a preset's file without [design]: delay 0 unless --delay-steps
    code = main(["identify", *PAIR, "--format", "mrclam", "--model", str(out / "robot.toml"),
                 "--delay-steps", "3", "--json"])
    assert json.loads(capsys.readouterr().out)["delay_steps"] == 3 and code == 0


def _csv(tmp_path, log, form):
    lines = ["t,v_ref,w_ref," + ("x,y,psi" if form == "pose" else "v,w")]
    rows = {}
    for t, c in zip(log.t_command, log.command):
        rows.setdefault(float(t), [None, None])[0] = c
    if form == "pose":
        meas = log.pose
    else:  # velocities from the pose (a velocity log of the same robot)
        meas = np.column_stack([np.gradient(log.pose[:, 0], log.t_measured) * np.cos(
            log.pose[:, 2]) + np.gradient(log.pose[:, 1], log.t_measured) * np.sin(
            log.pose[:, 2]), np.gradient(log.pose[:, 2], log.t_measured)])
    for t, m in zip(log.t_measured, meas):
        rows.setdefault(float(t), [None, None])[1] = m
    for t in sorted(rows):
        c, m = rows[t]
        lines.append(",".join([repr(t)] + (["", ""] if c is None else [repr(float(x)) for x in c])
                              + ([""] * meas.shape[1] if m is None else
                                 [repr(float(x)) for x in m])))
    path = tmp_path / f"{form}.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("form", ["pose", "velocity"])
def test_identify_csv(tmp_path, capsys, form):
    log = rbf.synthetic_log(rbf.PIONEER_2DX, duration=90.0, delay_steps=1, seed=12,
                            position_noise=2e-4, heading_noise=4e-4)
    path = _csv(tmp_path, log, form)
    code = main(["identify", str(path), "--format", "csv", "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 0 and payload["delay_steps"] == 1
    assert payload["theta"][0] == pytest.approx(0.3037, rel=0.1)
    assert payload["theta"][3] == pytest.approx(0.9835, rel=0.05)


@pytest.mark.parametrize("argv, text", [
    (["identify", PAIR[0], "--format", "mrclam"], "POSES"),
    (["identify", *PAIR, "--format", "csv"], "--format csv reads one file"),
    (["identify", *PAIR], "--format"),
    (["identify", *PAIR, "--format", "mrclam", "--a", "0"], "--a must be non-zero"),
    (["identify", *PAIR, "--format", "mrclam", "--T0", "-1"], "--T0"),
    (["identify", *PAIR, "--format", "mrclam", "--delay-steps", "2"], "--delay-steps"),
    (["identify", *PAIR, "--format", "mrclam", "--max-delay", "99"], "--max-delay"),
])
def test_identify_bad_options_exit_2(capsys, argv, text):
    assert main(argv) == 2
    assert text in capsys.readouterr().err


def test_identify_malformed_file_names_file_and_line(tmp_path, capsys):
    bad = tmp_path / "odometry.dat"
    bad.write_text("# header\n1.0 0.1 0.0\n1.1 0.1\n")
    assert main(["identify", str(bad), PAIR[1], "--format", "mrclam"]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "line 3" in err
    model = tmp_path / "model.toml"
    model.write_text("[design]\ndelay_steps = 1\n")
    assert main(["identify", *PAIR, "--format", "mrclam", "--model", str(model)]) == 2
    assert "--model" in (err := capsys.readouterr().err) and "[robot]" in err
    model.write_text("[robot]\ntheta = [0.1, 0.1, 0, 1, 0, -1.0, 3]\n")
    assert main(["identify", *PAIR, "--format", "mrclam", "--model", str(model)]) == 2
    assert "theta" in capsys.readouterr().err
