"""The linearized cascade (rbfanalysis.analysis.linear) against independent methods.

- (a) ``control.linearize`` of the same loop built from the numeric blocks as ``control.nlsys``
  (finite differences of independent code): Jacobians agree to 1e-5;
- (b) the nonlinear simulator (:func:`rbfanalysis.simulate`, CasADi): the linear prediction of a
  small initial error matches with an error that shrinks quadratically with its size;
- structural facts: nominal poles = promised poles + the heading's 1 -/+ T0 V / a on a line;
  Floquet rates of the circle in the world frame = |poles| of the moving-frame model;
  H2 norm = sum of the squared Markov parameters; the stability map against simulations.
"""

from dataclasses import replace

import control as ct
import numpy as np
import pytest

import rbfanalysis as rbf

PAYLOAD_6KG = rbf.Disturbances(payload=rbf.Payload(mass=6.0), saturation=False)
NOMINAL = rbf.Disturbances(saturation=False)
CASES = [
    pytest.param(rbf.circle(), NOMINAL, id="circle-nominal"),
    pytest.param(rbf.circle(), PAYLOAD_6KG, id="circle-6kg"),
    pytest.param(rbf.line(speed=0.1, heading=0.3), NOMINAL, id="line-nominal"),
    pytest.param(rbf.line(speed=0.1, heading=0.3), PAYLOAD_6KG, id="line-6kg"),
]


@pytest.mark.parametrize("traj, dist", CASES)
def test_linearization_matches_control_linearize_of_numeric_nlsys(traj, dist):
    op = rbf.LoopPoint(trajectory=traj, disturbances=dist)
    lin = rbf.linearize_loop(op)
    nl = rbf.closed_loop_nlsys(op)
    u0 = np.zeros(nl.ninputs)
    # the symbolic fixed point is a fixed point of the numeric loop
    assert np.max(np.abs(nl._rhs(0.0, lin.z_eq, u0) - lin.z_eq)) < 1e-12
    ref = ct.linearize(nl, lin.z_eq, u0, copy_names=True, eps=1e-8)
    assert ref.dt == lin.sys.dt
    assert ref.state_labels == lin.sys.state_labels
    assert ref.input_labels == lin.sys.input_labels
    assert ref.output_labels == lin.sys.output_labels
    for name in "ABCD":
        np.testing.assert_allclose(getattr(lin.sys, name), getattr(ref, name), atol=1e-5,
                                   err_msg=name)


def _moving_frame(states, traj, T0):
    """World-frame states of a run -> the moving frame of the linear model."""
    k = np.arange(states.shape[0])
    z = states.copy()
    if traj.kind == "circle":
        beta = traj.rate * T0 * k
        c = np.asarray(traj.center)
        d = states[:, :2] - c
        z[:, 0] = c[0] + np.cos(beta) * d[:, 0] - np.sin(beta) * d[:, 1]
        z[:, 1] = c[1] + np.sin(beta) * d[:, 0] + np.cos(beta) * d[:, 1]
        z[:, 2] = states[:, 2] + beta
    else:
        z[:, :2] = states[:, :2] - (traj.at(k * T0) - traj.at(0.0))
    return z


@pytest.mark.parametrize("traj, dist", CASES)
def test_linear_prediction_matches_simulation_quadratically(traj, dist):
    op = rbf.LoopPoint(trajectory=traj, disturbances=dist)
    lin = rbf.linearize_loop(op)
    direction = np.array([1.0, -0.6, 0.8, 0.5, -0.4])  # m, m, rad, m/s, rad/s per unit eps
    n = 40
    A = lin.A
    errors = []
    for eps in (1e-3, 5e-4, 2.5e-4):
        x0 = lin.z_eq + eps * direction
        sc = rbf.Scenario(controller="inverse_dynamics", trajectory=traj, disturbances=dist,
                          duration=n * op.robot.T0, initial_state=tuple(x0))
        res = rbf.simulate(sc)
        z_sim = _moving_frame(res.state, traj, op.robot.T0)
        dz, pred = eps * direction, []
        for _ in range(n):
            pred.append(lin.z_eq + dz)
            dz = A @ dz
        pred = np.array(pred)
        err = np.max(np.abs(z_sim - pred))
        errors.append(err)
        # the linear model explains the response (the 1/T0 of (7) amplifies it ~100 times)
        assert err < 0.02 * np.max(np.abs(pred - lin.z_eq))
    # second order: halving the perturbation divides the error by about 4
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), ratios


def test_frozen_compensator_matches_numeric_nlsys():
    gains = replace(rbf.PAPER_GAINS, M=3)
    W, C = rbf.init_rbf(gains, seed=3, weight_scale=0.05)
    comp = rbf.FrozenCompensator(W, C)
    op = rbf.LoopPoint(gains=gains, compensator=comp, disturbances=PAYLOAD_6KG)
    lin = rbf.linearize_loop(op)
    assert lin.sys.nstates == 5 + 2 * (gains.t_a - 1) + 2 * (gains.t_b - 1)
    nl = rbf.closed_loop_nlsys(op)
    u0 = np.zeros(nl.ninputs)
    assert np.max(np.abs(nl._rhs(0.0, lin.z_eq, u0) - lin.z_eq)) < 1e-12
    ref = ct.linearize(nl, lin.z_eq, u0, copy_names=True, eps=1e-8)
    for name in "ABCD":
        np.testing.assert_allclose(getattr(lin.sys, name), getattr(ref, name), atol=1e-5)


@pytest.mark.parametrize("direction, sign", [("forward", -1), ("backward", +1)])
def test_nominal_line_poles_are_promised_plus_heading(direction, sign):
    gains = rbf.Gains(k_x=0.3, k_y=0.4, k_v=0.6, k_w=0.7)
    V, a, T0 = 0.15, 0.2, 0.1
    op = rbf.LoopPoint(gains=gains, trajectory=rbf.line(speed=V), direction=direction)
    res = rbf.analyze(op)
    expected = np.sort(np.r_[rbf.analysis.promised_poles(gains), 1 + sign * T0 * V / a])
    np.testing.assert_allclose(np.sort(res.poles.real), expected, atol=1e-9)
    np.testing.assert_allclose(res.poles.imag, 0, atol=1e-9)
    assert res.heading_pole.real == pytest.approx(1 + sign * T0 * V / a, abs=1e-9)
    assert res.stable is (direction == "forward")


def test_damping_is_continuous_equivalent():
    res = rbf.analyze(rbf.LoopPoint())
    s = np.log(res.poles.astype(complex)) / 0.1
    np.testing.assert_allclose(res.natural_frequency, np.abs(s), rtol=1e-9)
    np.testing.assert_allclose(res.damping, -s.real / np.abs(s), rtol=1e-9)


def test_h2_norm_equals_sum_of_markov_parameters_and_hinf_bounds_grid():
    op = rbf.LoopPoint(disturbances=PAYLOAD_6KG)
    res = rbf.analyze(op)
    sys = res.loop.sys
    A, B, C = sys.A, sys.B[:, :4], sys.C[:2]
    total, Ak = 0.0, np.eye(A.shape[0])
    for _ in range(3000):  # heading pole 0.966: 0.966^6000 is negligible
        total += np.sum((C @ Ak @ B) ** 2)
        Ak = A @ Ak
    assert res.h2_norm == pytest.approx(np.sqrt(total), rel=1e-8)
    fr = rbf.loop_frequency_response(op, omega=np.logspace(-4, np.log10(np.pi / 0.1) - 1e-6, 4000))
    peak = fr.singular_values.max()
    assert peak <= res.hinf_norm * (1 + 1e-6)
    assert peak >= res.hinf_norm * 0.99


def test_floquet_of_circle_in_world_frame_matches_moving_frame_poles():
    robot = rbf.PIONEER_2DX
    gains = rbf.Gains(k_x=0.3, k_y=0.4, k_v=0.6, k_w=0.7)
    fl = rbf.floquet(robot, gains, trajectory=rbf.circle(), disturbances=PAYLOAD_6KG)
    assert fl.closure < 1e-9
    op = rbf.LoopPoint(gains=gains, trajectory=fl.trajectory, disturbances=PAYLOAD_6KG)
    poles = rbf.analyze(op).poles
    # the dominant multiplier is the heading pole to the power N (tight); the QR per-sample
    # rates converge only as O(log(cond) / N) for the non-normal fast poles (loose)
    assert fl.spectral_radius ** (1 / fl.period_steps) == pytest.approx(
        np.max(np.abs(poles)), rel=1e-7)
    np.testing.assert_allclose(fl.exponents, np.sort(np.abs(poles))[::-1], rtol=0.06)


def test_figure_eight_floquet_is_stable_and_periodic():
    fl = rbf.floquet()
    assert fl.period_steps == 667 and fl.closure < 1e-9
    assert fl.stable and np.all(fl.exponents < 1)


def test_pole_sweep_backward_heading_unstable():
    sw = rbf.pole_sweep(rbf.LoopPoint(trajectory=rbf.line(0.1)), "speed", [0.05, 0.1, 0.2])
    np.testing.assert_allclose(sw.spectral_radius["backward"], 1 + 0.1 * sw.values / 0.2,
                               rtol=1e-9)
    assert np.all(sw.spectral_radius["forward"] < 1)


# --- robustness ----------------------------------------------------------------------------------

def test_uncertainty_sweep_worst_case_is_a_maximum():
    op = rbf.LoopPoint()
    res = rbf.uncertainty_sweep(op, masses=(0.0, 6.0), rel_error=0.05, n_random=20, seed=1)
    assert res.spectral_radius[res.worst_index] == pytest.approx(np.nanmax(res.spectral_radius))
    # the worst sample analysed on its own gives the same radius
    w = res.worst
    d = rbf.Disturbances(payload=rbf.Payload(mass=w["payload_mass"]),
                         param_error=tuple(w["param_error"]))
    assert rbf.analyze(op.replace(disturbances=d)).spectral_radius == pytest.approx(
        w["spectral_radius"], rel=1e-9)


MAP_GAINS = rbf.PAPER_GAINS
MAP_DIST = rbf.Disturbances(param_error=(-0.1, -0.1, 0, 0, 0, 0), saturation=False)


def _map_gains(kx, kv):
    g = MAP_GAINS
    return replace(g, k_x=kx, k_y=kx * g.k_y / g.k_x, k_v=kv, k_w=kv * g.k_w / g.k_v)


def test_stability_map_against_nonlinear_simulation():
    op = rbf.LoopPoint(gains=MAP_GAINS, disturbances=MAP_DIST)
    grid = np.linspace(0.05, 0.95, 19)
    m = rbf.stability_map(op, x_values=grid, y_values=grid)
    assert m.stable.any() and (~m.stable).any()  # the boundary lies inside the valid gains
    rho = m.spectral_radius
    stable_pts = np.argwhere(rho < 0.995)
    unstable_pts = np.argwhere(rho > 1.02)
    # the pairs closest to the boundary on each side
    near_s = stable_pts[np.argsort(-rho[tuple(stable_pts.T)])[:3]]
    near_u = unstable_pts[np.argsort(rho[tuple(unstable_pts.T)])[:3]]
    lin = rbf.linearize_loop(op)
    for (i, j), stable in [(p, True) for p in near_s] + [(p, False) for p in near_u]:
        gains = _map_gains(grid[j], grid[i])
        x0 = lin.z_eq + np.array([0.002, -0.002, 0.01, 0.0, 0.0])
        sc = rbf.Scenario(controller="inverse_dynamics", gains=gains, disturbances=MAP_DIST,
                          duration=150.0, initial_state=tuple(x0))
        try:
            res = rbf.simulate(sc)
        except rbf.DivergenceError:
            assert not stable, (grid[j], grid[i])
            continue
        if stable:  # back onto the reference
            assert res.distance[-50:].max() < 1e-3 * res.distance[0], (grid[j], grid[i])
        else:
            # it leaves the reference for good: the tanh of (7) and the spinning heading bound
            # the growth (a limit cycle of tens of cm at many m/s), the linear loop does not
            assert res.distance[-100:].max() > 30 * res.distance[0], (grid[j], grid[i])
            assert np.abs(res.state[:, 3]).max() > rbf.PIONEER_2DX.v_max


def test_certified_regions_are_inside_the_true_region_nominal():
    m = rbf.stability_map(rbf.LoopPoint(), n=30)
    assert np.all(m.stable[m.certified_derived])
    assert np.all(m.stable[m.certified_paper])
    assert m.certified_paper.sum() < m.certified_derived.sum() < m.stable.sum()


# --- figures ---------------------------------------------------------------------------------

def test_pole_plot_and_stability_map_figures(tmp_path):
    op = rbf.LoopPoint(trajectory=rbf.line(0.1))
    sweep = rbf.pole_sweep(op, "a", np.linspace(0.05, 0.4, 8))
    p1 = rbf.save_figure(rbf.plot_poles(rbf.analyze(op), sweep), tmp_path / "poles.png")
    p2 = rbf.save_figure(rbf.plot_stability_map(rbf.stability_map(op, n=12)),
                         tmp_path / "map.png")
    for p in (p1, p2):
        assert p.stat().st_size > 10_000


# --- validation ------------------------------------------------------------------------------

def test_validation_errors_name_the_field():
    with pytest.raises(ValueError, match="figure_eight"):
        rbf.LoopPoint(trajectory=rbf.figure_eight())
    with pytest.raises(ValueError, match="direction"):
        rbf.LoopPoint(direction="sideways")
    with pytest.raises(ValueError, match="tanh_sign"):
        rbf.LoopPoint(tanh_sign=0)
    with pytest.raises(ValueError, match="weights"):
        rbf.FrozenCompensator(np.zeros((3, 3)), np.zeros((3, 8)))
    with pytest.raises(ValueError, match="pattern_size"):
        rbf.LoopPoint(compensator=rbf.FrozenCompensator(np.zeros((3, 2)), np.zeros((3, 4))))
    with pytest.raises(ValueError, match="map gains"):
        rbf.stability_map(rbf.LoopPoint(), x_name="eta")
    with pytest.raises(ValueError, match="rel_error"):
        rbf.uncertainty_sweep(rbf.LoopPoint(), rel_error=1.5)
    with pytest.raises(ValueError, match="masses"):
        rbf.uncertainty_sweep(rbf.LoopPoint(), masses=(-1.0,))
    with pytest.raises(ValueError, match="parameter"):
        rbf.pole_sweep(rbf.LoopPoint(), "k_x", [0.1])
    with pytest.raises(ValueError, match="omega"):
        rbf.loop_frequency_response(rbf.LoopPoint(), omega=[100.0])


@pytest.mark.parametrize("chunk", [0, -3, 2.5, True])
def test_a_chunk_must_be_a_whole_number_of_points(chunk):
    # it was clamped to 1 or truncated before; now refused before any work, as elsewhere
    op = rbf.LoopPoint()
    with pytest.raises(ValueError, match="chunk must be an integer >= 1"):
        rbf.stability_map(op, n=3, chunk=chunk)
    with pytest.raises(ValueError, match="chunk must be an integer >= 1"):
        rbf.uncertainty_sweep(op, n_random=2, chunk=chunk)


def test_h2_norm_is_python_controls_on_the_loop_and_on_random_systems():
    """The synthesis's H2 norm (Gramian, no python-control) against ``control.norm(sys, 2)``
    on the loop's noise channels and on seeded random stable systems: 1e-9 relative (two
    Lyapunov solvers in double precision)."""
    import control as ct
    from rbfanalysis.analysis.linear import h2_norm, loop_matrices
    op = rbf.DEFAULT_SPEC.operating_point(rbf.PAPER_GAINS, 1, delay=0)
    A, B, C, D = loop_matrices(op)
    assert max(abs(np.linalg.eigvals(A))) < 1  # else there is no norm to compare
    sys = rbf.linearize_loop(op).sys
    for M_ours, M_ct in zip((A, B, C, D), (sys.A, sys.B, sys.C, sys.D)):
        np.testing.assert_array_equal(M_ours, M_ct)
    for ch in range(2):
        row = ct.ss(A, B[:, 4:6], C[4 + ch:5 + ch, :], D[4 + ch:5 + ch, 4:6], dt=0.1)
        assert h2_norm(A, B[:, 4:6], C[4 + ch:5 + ch, :], D[4 + ch:5 + ch, 4:6]) \
            == pytest.approx(float(ct.norm(row, 2)), rel=1e-9)
    rng = np.random.default_rng(7)
    for n in (1, 3, 6):
        A = rng.standard_normal((n, n))
        A *= 0.9 / max(abs(np.linalg.eigvals(A)))
        B, C, D = (rng.standard_normal(shape) for shape in ((n, 2), (3, n), (3, 2)))
        assert h2_norm(A, B, C, D) == pytest.approx(float(ct.norm(ct.ss(A, B, C, D, dt=1), 2)),
                                                    rel=1e-9)
    assert h2_norm([[1.0]], [[1.0]], [[1.0]]) == np.inf  # marginally stable: no finite norm
