"""Gain synthesis: certificate, infeasibility, falsification, Pareto front, spec loading, CLI."""

import json
import math

import numpy as np
import pytest

import rbfanalysis as rbf
from rbfanalysis.cli import main
from rbfanalysis.synthesis import EQUALITY_TOL


@pytest.fixture(scope="module")
def design():
    return rbf.synthesize()


@pytest.fixture(scope="module")
def printed_design():
    return rbf.synthesize(rbf.DesignSpec(conditions="printed"))


def _ball_by_hand(u, k, Om, eta, M):
    """The corrected velocity ball (48), solved by hand from
    (1 - k^2 - eta^2 M) r^2 - 2 (k/Om + eta) r u - u^2/Om^2 = 0."""
    c = k / Om + eta
    q = 1 - k**2 - eta**2 * M
    return u * (c + math.sqrt(c**2 + q / Om**2)) / q


def test_default_design_certificate_holds_with_positive_margins(design):
    assert isinstance(design, rbf.GainDesign)
    assert design.solver.success
    for c in design.certificate.conditions:
        assert c.holds and c.margin > 0, c
    g, Om = design.gains, rbf.PIONEER_2DX.Omega
    # eq. (46) for both channels, to the certificate's tolerance
    assert abs(g.eta * Om[0] - g.k_v) < EQUALITY_TOL * Om[0]
    assert abs(g.eta * Om[1] - g.k_w) < EQUALITY_TOL * Om[1]


def test_certificate_matches_a_hand_evaluation(design):
    """The certificate's balls and bound, recomputed from the closed forms derived by hand."""
    g, spec = design.gains, design.spec
    Om = spec.robot.Omega
    r_v = _ball_by_hand(design.u_bar, g.k_v, Om[0], g.eta, spec.M)
    r_w = _ball_by_hand(design.u_bar, g.k_w, Om[1], g.eta, spec.M)
    assert design.certificate.velocity_ball == pytest.approx((r_v, r_w), rel=1e-12)
    # (54) derived: ||H|| ||e|| / (1 - max k), ||H|| = T0 for a < 1
    bound = spec.robot.T0 * math.hypot(r_v, r_w) / (1 - max(g.k_x, g.k_y))
    assert design.certificate.position_bound == pytest.approx(bound, rel=1e-12)


def test_velocity_ball_contains_the_worst_case_sequence(design):
    """e(k+1) = -k e + u/Omega with u alternating at the assumed bound (the worst case) stays
    inside the certified ball of (48), corrected."""
    g, Om = design.gains, design.spec.robot.Omega
    for k, O, r in ((g.k_v, Om[0], design.certificate.velocity_ball[0]),
                    (g.k_w, Om[1], design.certificate.velocity_ball[1])):
        e, peak = 0.0, 0.0
        for step in range(500):
            e = -k * e + design.u_bar * (-1) ** step / O
            peak = max(peak, abs(e))
        assert peak <= r


def test_model_error_bound_is_the_worst_vertex():
    """Independent evaluation at one vertex: on the steady circle the ideal compensation is
    -G Omega_tilde with sigma = v, i.e. theta4~ v - theta3~ w^2 (and the omega analogue)."""
    spec = rbf.DEFAULT_SPEC
    vel = np.array([spec.radius * spec.rate, spec.rate])
    th0 = np.array(spec.robot.theta)
    worst = 0.0
    for _, th in spec.uncertainty_points():
        dt = th0 - th  # nominal - true
        u_v = -(dt[3] * vel[0] - dt[2] * vel[1] ** 2)
        u_w = -(dt[4] * vel[0] * vel[1] * -1 + dt[5] * vel[1])
        worst = max(worst, abs(u_v), abs(u_w))
    assert rbf.model_error_bound(spec) == pytest.approx(worst, rel=1e-9)


def test_impossible_spec_is_infeasible_with_relaxations(capsys):
    spec = rbf.DesignSpec(position_bound_target=0.0005)
    result = rbf.synthesize(spec)
    assert isinstance(result, rbf.InfeasibleDesign)
    names = [name for name, _, _ in result.relaxations]
    assert any(n.startswith("position ultimate bound") for n in names)
    advice = " ".join(a for _, _, a in result.relaxations)
    assert "approximation-error bound" in advice
    # the advice is right: with the suggested u_bar the spec becomes feasible
    (_, by, _), = [r for r in result.relaxations if r[0].startswith("position")]
    u_ok = result.u_bar * 0.0005 / (0.0005 + by) * 0.95
    assert isinstance(rbf.synthesize(rbf.DesignSpec(position_bound_target=0.0005,
                                                    approx_error_bound=u_ok)), rbf.GainDesign)


def test_falsification_finds_printed_and_not_corrected(design, printed_design):
    fal = rbf.falsify(design, starts=4)
    assert not fal.found and fal.starts == 4
    # the searches ended on points that re-check as feasible, with Delta V <= 0 there
    assert fal.best["velocity"] is not None and fal.best["velocity"] <= 0
    assert fal.best["position"] is not None and fal.best["position"] <= 1e-12
    fal_p = rbf.falsify(printed_design, starts=4)
    assert fal_p.found
    # check each counterexample with a direct numeric step (not the sympy form)
    g, Om = printed_design.gains, printed_design.spec.robot.Omega
    for c in fal_p.counterexamples:
        if c.loop == "velocity":
            e, xi, wt = c.state["e"], np.array(c.state["xi"]), np.array(c.state["w_tilde"])
            u = wt @ xi
            e1 = -g.k_v * e + u / Om[0]
            wt1 = wt - g.eta * e * xi
            dV = e1**2 + wt1 @ wt1 - e**2 - wt @ wt
            assert abs(e) > c.ball and dV > 0
        else:
            h, ev, ps = np.array(c.state["h"]), np.array(c.state["e"]), c.state["psi"]
            a, T0 = printed_design.spec.robot.a, printed_design.spec.robot.T0
            H = T0 * np.array([[np.cos(ps), -a * np.sin(ps)], [np.sin(ps), a * np.cos(ps)]])
            L = np.array([g.l_x * np.tanh(g.k_x * h[0] / g.l_x),
                          g.l_y * np.tanh(g.k_y * h[1] / g.l_y)])
            h1 = -L + H @ ev
            assert np.linalg.norm(h) > c.ball and (h1 @ h1 - h @ h) / 2 > 0


def test_pareto_front_trades_learning_rate_for_bound():
    front = rbf.pareto_front(n_points=8)
    assert front.feasible.all()
    # more learning (eta = k_v / Omega_1) costs a larger certified bound
    assert np.all(np.diff(front.eta) > 0)
    assert np.all(np.diff(front.position_bound) > 0)
    assert front.position_bound[-1] <= front.spec.position_bound_target
    fig = rbf.pareto_figure(front)
    assert fig.axes[0].get_xlabel().startswith("learning rate")


@pytest.mark.parametrize("kwargs,match", [
    (dict(payload_range=(3.0, 1.0)), "payload_range"),
    (dict(theta_rel_error=1.0), "theta_rel_error"),
    (dict(max_initial_error=0.0), "max_initial_error"),
    (dict(decay_target=1.0), "decay_target"),
    (dict(M=0), "M must be"),
    (dict(approx_error_bound=math.nan), "approx_error_bound"),
    (dict(objective="best"), "objective"),
    (dict(conditions="mine"), "conditions"),
    (dict(position_bound_target=-1.0), "position_bound_target"),
    (dict(position_gain_range=(0.5, 0.2)), "position_gain_range"),
    (dict(position_gain_range=(0.0, 1.5)), "position_gain_range"),
])
def test_spec_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rbf.DesignSpec(**kwargs)


def test_spec_from_toml(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text('[robot]\npreset = "pioneer_3dx"\n\n[design]\nM = 5\n'
                    'payload_range = [0.0, 3.0]\nobjective = "smallest_bound"\n')
    spec = rbf.load_spec(path)
    assert spec.robot.theta == rbf.PIONEER_3DX.theta and spec.M == 5
    assert spec.payload_range == (0.0, 3.0)


@pytest.mark.parametrize("text,match", [
    ('[design]\nfoo = 1\n', "unknown design key"),
    ('[robot]\npreset = "nope"\n', "robot.preset"),
    ('[extra]\n', "unknown table"),
    ('[design\n', "not valid TOML"),
    ('[design]\nM = -3\n', "M must be"),
])
def test_bad_spec_files(tmp_path, text, match):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        rbf.load_spec(path)


def test_cli_design_json(capsys):
    assert main(["design", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["gains"]) == {"k_x", "k_y", "l_x", "l_y", "k_v", "k_w"}
    assert out["eta"] > 0 and out["solver"]["success"]
    for c in out["certificate"]:
        assert {"name", "value", "margin", "holds"} <= set(c)


def test_cli_design_infeasible_exits_1(tmp_path, capsys):
    spec = tmp_path / "hard.toml"
    spec.write_text("[design]\nposition_bound_target = 0.0001\n")
    assert main(["design", str(spec), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] is False and out["gains"] is None and out["relax"]


def test_cli_design_bad_spec_exits_2(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text("[design]\ndecay_target = 2.0\n")
    assert main(["design", str(spec)]) == 2
    assert "decay_target" in capsys.readouterr().err


def test_default_design_in_the_paper_experiment(design):
    """The designed gains in the simulated experiment (6 kg, friction, slip, noise; compensator on
    at 83 s): once the distance error has entered the certified ball it stays there, and the
    commands stay within the robot's limits without saturating."""
    res = rbf.simulate(rbf.paper_scenario(gains=design.gains))
    bound = design.certificate.position_bound
    inside = np.flatnonzero(res.distance <= bound)
    assert inside.size and res.t[inside[0]] < 83.0  # the transient from (0, 0) ends before
    k0 = inside[0]
    assert np.all(res.distance[k0:] <= bound)
    robot = design.spec.robot
    assert np.all(np.abs(res.v_ref[k0:, 0]) <= robot.v_max)
    assert np.all(np.abs(res.v_ref[k0:, 1]) <= robot.w_max)
    assert res.saturated[k0:].sum() == 0


def test_uncertainty_points_become_constraints(design):
    """Without the robust step the program's optimum is unstable somewhere in the uncertainty set
    (checked by the eigenvalues of the linearized cascade); the robust synthesis added those
    points as constraints and its design is stable over the whole set."""
    plain = rbf.synthesize(robust=False)
    rho_plain = rbf.robust_stability(plain.spec, plain.gains).spectral_radius
    assert np.nanmax(rho_plain) > 1
    assert design.uncertainty_checked[0] > 0 and design.uncertainty_checked[-1] == 0
    rho = rbf.robust_stability(design.spec, design.gains).spectral_radius
    assert np.all(rho < 1)


def test_position_gain_range_is_respected():
    design = rbf.synthesize(rbf.DesignSpec(position_gain_range=(0.3, 0.7)))
    assert isinstance(design, rbf.GainDesign) and design.certificate.holds
    for k in (design.gains.k_x, design.gains.k_y):
        assert 0.3 < k < 0.7
