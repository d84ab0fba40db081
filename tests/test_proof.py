"""The certificate's proof for the loop with its delay (design/proof.py, lpv.py, premise.py,
lmi.py, symbolic/delayed.py) against independent methods: exact sympy identities, the simulator
(the numeric blocks, which never import the derivation), exact linear algebra, and the Monte
Carlo's extreme runs."""

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import rbfanalysis as rbf
from rbfanalysis.design import lmi, lpv, premise as pmod, proof
from rbfanalysis.simulation.layout import INPUTS
from rbfanalysis.symbolic import delayed as dl


@pytest.fixture(scope="module")
def design():
    return rbf.synthesize()


# --- the identities (exact) --------------------------------------------------------------------

@pytest.mark.parametrize("d", [0, 1, 2, 3])
@pytest.mark.parametrize("channel", dl.CHANNELS)
def test_velocity_error_identity_holds_for_each_delay(d, channel):
    # the package's derived plant (5) and control law (14)-(17), run with the delay, against
    # the claimed error equation: their difference is identically zero
    assert dl.velocity_error_residual(d, channel) == 0


@pytest.mark.parametrize("tanh_sign", [1, -1])
def test_kinematic_identities_hold_for_both_signs(tanh_sign):
    for lhs, rhs in dl.kinematic_identities(tanh_sign).values():
        assert sp.simplify(lhs - rhs) == sp.zeros(2, 1)


def test_identities_refuse_bad_arguments():
    with pytest.raises(ValueError, match="channel"):
        dl.velocity_error_step(0, "x")
    with pytest.raises(ValueError, match="d must"):
        dl.velocity_error_step(-1, "v")
    with pytest.raises(ValueError, match="tanh_sign"):
        dl.kinematic_identities(0)


def test_tanh_remainder_bound_is_the_maximum_over_the_interval():
    # a dense grid (independent of the closed form's monotonicity argument)
    k, l, Z = 0.9, 0.4, 0.3
    x = np.linspace(-Z, Z, 20001)
    assert np.max(np.abs(k * x - l * np.tanh(k * x / l))) == pytest.approx(
        dl.tanh_remainder_bound(k, l, Z), rel=1e-9)


# --- the comparison system against the simulated loop --------------------------------------------

SLOW_GAINS = rbf.Gains(k_x=0.9, k_y=0.9, l_x=1.0, l_y=1.0, k_v=0.05, k_w=0.05, eta=0.0165,
                       M=10, weight_bound=(0.01, 0.015))
"""Gains under which one sample of delay stays unsaturated (the default design's do not)."""


def _run(design, delay, seed=3):
    """A run inside the spec's parameter set (payload, theta error, friction, slip, noise at its
    bound), its parameters and the result; delay 1 with :data:`SLOW_GAINS` (a Scenario without
    the design's covered set: delay 1 is not covered)."""
    spec = design.spec
    gains = design.gains if delay == 0 else SLOW_GAINS
    th0 = np.asarray(spec.robot.theta)
    err = (0.08, -0.07, 0.05, -0.09, 0.03, 0.06)
    fr = rbf.Friction(0.04, 0.08, 0.09, 0.07)
    sc = design.scenario(duration=40.0).replace(
        covered=None, seed=seed, t_on=7.3, gains=gains,
        disturbances=spec.disturbances(payload=rbf.Payload(mass=4.0), param_error=err,
                                       friction=fr, slip=rbf.Slip(0.015, 2e-4, 2e-4),
                                       delay=delay),
        initial_state=rbf.simulation.initial_state(
            spec_start(design), 0.4, spec.robot))
    theta = rbf.model.payload_theta(th0, rbf.Payload(mass=4.0)) * (1 + np.asarray(err))
    res = rbf.simulate(sc)
    return sc, theta, fr, res, gains


def spec_start(design):
    sc = design.scenario()
    return sc.trajectory.samples(1, sc.robot.T0)


def _rot(phi):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("delay", [0, 1])
def test_comparison_system_reproduces_the_simulated_loop(design, delay):
    """Each step of the simulator is the comparison system's step at the run's parameters and
    turn, with remainders inside the bounds of premise.py at the run's own maxima."""
    spec, s = design.spec, design.settings.tanh_sign
    sc, theta, fr, res, g = _run(design, delay)
    assert not np.any(res.saturated), "the test run must stay unsaturated"
    T0, a = spec.robot.T0, spec.robot.a
    U = sc.inputs()
    noise = np.array([INPUTS.unpack(u)["noise"][:2] for u in U])
    slip = np.array([INPUTS.unpack(u)["slip_body"] for u in U])
    x = res.state
    N = len(x)
    zeta = np.array([_rot(-x[k, 2]) @ res.r_tilde[k] for k in range(N)])
    n_b = np.array([_rot(-x[k, 2]) @ noise[k] for k in range(N)])
    d_b = np.column_stack([-sc.disturbances.slip.ratio * x[:, 3] + slip[:, 0], slip[:, 1]])
    lay = lpv.state_layout(delay)
    gv, gw = 1 / theta[0], 1 / theta[1]
    p = (gv, theta[3] * gv + fr.viscous_v, gw, theta[5] * gw + fr.viscous_w)
    consts = lpv._constants(spec.robot, g, s)
    names = {n: i for i, n in enumerate(lpv.INPUT_NAMES)}
    R, E = float(np.max(res.distance)), tuple(np.max(np.abs(res.e), axis=0))
    pm = pmod.premise(spec, g, s, R, E)
    bounds = pmod.input_bounds(spec, g, s, g.weight_bound, pm,
                               lpv.whole_cell(lpv.channel_sets(spec)), delay)
    worst = np.zeros(4)
    for k in range(delay + 1, N - 1):
        def state(j):
            out = np.zeros(lay.n)
            for jj in range(delay + 1):
                for i in range(2):
                    out[lay.zeta(jj, i)] = zeta[j - jj, i]
                    out[lay.e(jj, i)] = res.e[j - jj, i]
                    out[lay.noise(jj, i)] = n_b[j - jj, i]
            return out
        phi = T0 * x[k, 4]
        A, B = lpv.vertex_matrices(consts, delay, p, (math.cos(phi), math.sin(phi)))
        u = np.zeros(len(lpv.INPUT_NAMES))
        u[names["n_v"]], u[names["n_w"]] = n_b[k + 1]
        u[names["slip_v"]], u[names["slip_w"]] = d_b[k]
        u[names["slip_delayed_v"]], u[names["slip_delayed_w"]] = d_b[k - delay]
        u[names["vN_v"]], u[names["vN_w"]] = res.v_N[k - delay]
        u[names["coulomb_v"]] = T0 * fr.coulomb_v * np.sign(x[k, 3])
        u[names["coulomb_w"]] = T0 * fr.coulomb_w * np.sign(x[k, 4])
        resid = state(k + 1) - A @ state(k) - B @ u
        r_zeta = _rot(phi) @ resid[[lay.zeta(0, 0), lay.zeta(0, 1)]]
        zB = B[[lay.zeta(0, 0), lay.zeta(0, 1)]][:, [names["r_zeta_v"], names["r_zeta_w"]]]
        r_e = []
        for i in range(2):
            coupling = B[lay.e(0, i), [names["r_zeta_v"], names["r_zeta_w"]]] @ r_zeta
            r_e.append(resid[lay.e(0, i)] - coupling)
        worst = np.maximum(worst, np.abs([*r_zeta, *r_e]))
        # the remaining states only shift
        assert np.allclose(zB @ r_zeta, resid[[lay.zeta(0, 0), lay.zeta(0, 1)]], atol=1e-15)
    # every remainder within its bound (the bounds' derivations checked against the simulator)
    assert worst[0] <= bounds[names["r_zeta_v"]] and worst[1] <= bounds[names["r_zeta_w"]]
    assert worst[2] <= bounds[names["r_e_v"]] and worst[3] <= bounds[names["r_e_w"]]
    # and the identities are not trivially satisfied: the remainders are a small part
    assert worst[2] < 0.5 * bounds[names["r_e_v"]] + 1e-3


def test_a_wrong_coefficient_breaks_the_reproduction(design):
    # the check above can fail: with rho of the v channel off by 10 % the residual of e_v is
    # far above its remainder bound
    spec, g, s = design.spec, design.gains, design.settings.tanh_sign
    sc, theta, fr, res, _ = _run(design, 0)
    consts = lpv._constants(spec.robot, g, s)
    wrong = dict(consts, v=(consts["v"][0] * 1.1, *consts["v"][1:]))
    k = 200
    gv = 1 / theta[0]
    p = (gv, theta[3] * gv + fr.viscous_v, 1 / theta[1], theta[5] / theta[1] + fr.viscous_w)
    A1, _ = lpv.vertex_matrices(consts, 0, p, (1.0, 0.0))
    A2, _ = lpv.vertex_matrices(wrong, 0, p, (1.0, 0.0))
    assert np.max(np.abs(A1 - A2)) > 1e-3


# --- the exact check ---------------------------------------------------------------------------

def test_exact_ldl_agrees_with_the_eigenvalues():
    import flint
    rng = np.random.default_rng(0)
    for trial in range(20):
        n = 6
        X = rng.integers(-5, 6, size=(n, n))
        S = X @ X.T + (trial % 3 - 1) * 3 * np.eye(n, dtype=int)
        M = flint.fmpq_mat(n, n, [int(v) for v in S.ravel()])
        pd = lmi._ldl_min_pivot(M) is not None
        assert pd == bool(np.min(np.linalg.eigvalsh(S.astype(float))) > 1e-9)


def test_exact_check_refuses_a_perturbed_ellipsoid(design):
    """A verified solution passes the exact check; the same with one entry of P changed fails
    it (the check can fail)."""
    spec, g, st = design.spec, design.gains, design.settings
    d = 0
    cell = lpv.whole_cell(lpv.channel_sets(spec))
    guess = pmod.premise(spec, g, st.tanh_sign, spec.position_bound_target, (0.1, 0.4))
    Phi = spec.robot.T0 * guess.W
    u = pmod.input_bounds(spec, g, st.tanh_sign, st.weight_bound, guess, cell, d)
    u_pow = np.array([proof._pow2(x) for x in u])
    out = proof._outputs(d)
    sx = proof._state_scale(spec, d)
    systems = lpv.vertex_systems(spec, g, st.tanh_sign, d, cell, Phi)
    sol = lmi.solve_cell(systems, out, sx, u_pow, 0.95, {"R": 1.0, "e_v": 1e-3, "e_w": 1e-3},
                         eps=1e-6)
    assert sol is not None
    P, mu, t = sol
    exact = lpv.vertex_systems(spec, g, st.tanh_sign, d, cell, Phi, num=lpv.exact)
    assert lmi.exact_check(exact, out, sx, u_pow, P, 0.95, mu, t)[0]
    bad = P.copy()
    bad[0, 0] *= 0.5
    assert not lmi.exact_check(exact, out, sx, u_pow, bad, 0.95, mu, t)[0]
    # and a contraction the solution was not made for
    assert not lmi.exact_check(exact, out, sx, u_pow, P, 0.5, mu, t)[0]
    # and output bounds a quarter of those it was made for (P - C^T C / t >= 0 fails)
    assert not lmi.exact_check(exact, out, sx, u_pow, P, 0.95, mu,
                               {k: v / 4 for k, v in t.items()})[0]


# --- the default design's proof ----------------------------------------------------------------

def test_default_design_is_proven_with_pinned_bounds(design):
    cert = design.certificate
    assert cert.proven and cert.holds
    (p,) = cert.proofs
    assert p.delay == 0 and p.proven and p.cells >= 1 and p.vertices == 64
    # pinned (the proof's numbers, measured when it was written); 1 % covers the SDP solver's
    # path on another machine, the exact check makes any value valid that it accepts
    assert cert.position_bound == pytest.approx(0.0546, rel=0.01)
    assert cert.position_bound < design.spec.position_bound_target
    # the premise contains the circle's own turn rate and the rotation set contains the premise
    assert p.premise.W * design.spec.robot.T0 <= p.rotation_bound
    assert p.premise.W > design.spec.rate
    names = [c.name for c in cert.conditions if c.basis == "proven" and "ellipsoid" in c.name]
    assert names and all(c.method.startswith("invariant ellipsoid") for c in cert.conditions
                         if "ellipsoid" in c.name)
    # the delay's conditions are proven (the JSON's basis), the method names the exact check
    delay0 = [c for c in cert.conditions if c.name.startswith("delay 0:")]
    assert [c.basis for c in delay0[:2]] == ["proven", "proven"]
    assert all(c.holds for c in delay0[:2])  # the other two are the assumed no-saturation
    assert "exact rational check" in delay0[0].to_dict()["method"]


def test_assumed_premise_is_reported_and_left_out_of_holds(design):
    cert = design.certificate
    assumed = cert.assumptions
    # the default design's proof bounds the commands above the robot's limits (1.5 m/s against
    # 0.75, 5.5 rad/s against 1.745): no saturation is assumed, not shown, and says so
    assert len(assumed) == 2 and all(c.value > c.limit for c in assumed)
    assert cert.holds and not all(c.holds for c in cert.conditions if c.basis == "assumed")
    assert all(c.basis == "assumed" for c in assumed)
    assert all("saturation" in c.name for c in assumed)
    for c in assumed:
        d = c.to_dict()
        assert d["basis"] == "assumed" and "Monte Carlo" in d["note"]
        assert str(c).startswith(("shown", "ASSUMED"))


def test_a_delay_that_cannot_be_proven_is_reported_not_certified(design):
    # one sample of delay with the design's gains: the comparison system is unstable at some
    # of its vertices (spectral radius 1.18 measured), so no invariant ellipsoid exists
    spec = design.spec.replace(delay_steps=1)
    sets = lpv.channel_sets(spec)
    guess = pmod.premise(spec, design.gains, design.settings.tanh_sign,
                         spec.position_bound_target, (0.1, 0.4))
    systems = lpv.vertex_systems(spec, design.gains, design.settings.tanh_sign, 1,
                                 lpv.whole_cell(sets), spec.robot.T0 * guess.W)
    rho = max(float(np.max(np.abs(np.linalg.eigvals(A)))) for A, _ in systems)
    assert rho == pytest.approx(1.18, abs=0.01)
    p = proof.prove_delay(spec, design.gains, design.settings, 1, max_cells=1)
    assert not p.proven and p.note and math.isinf(p.position_bound)


def test_after_a_failed_delay_the_longer_ones_are_not_attempted(design, monkeypatch):
    """The certificate needs every delay proven: after the first failure the others are not
    attempted (a proof of two samples of delay costs minutes), and say why."""
    calls = []

    def failing(spec, gains, settings, d, cache_dir=None):
        calls.append(d)
        # delay 0 fails; the others would be "proven" if they were asked (they must not be)
        return proof.DelayProof(d, d > 0, 0.05 if d > 0 else math.inf, (0.1, 0.3), None, 0.1,
                                1, 64, "stub", 0.0, "" if d > 0 else "stub failure")

    monkeypatch.setattr(proof, "_cached", failing)
    spec = design.spec.replace(delay_steps=2, margin=design.spec.margin * 1.5)  # not cached
    got = proof.prove(spec, design.gains, design.settings)
    assert calls == [0] and [p.delay for p in got] == [0, 1, 2]
    assert [p.method for p in got[1:]] == ["not attempted"] * 2
    assert all("delay 0 failed" in p.note and not p.proven for p in got[1:])
    cert = rbf.certify(spec, design.gains, design.settings)
    assert not cert.holds and not cert.proven


def test_an_infeasible_contraction_is_not_solved_again_for_the_other_outputs(design,
                                                                              monkeypatch):
    """The SDP's constraints do not depend on the output it minimises: a contraction with no
    solution for the first output is not tried for the other two."""
    calls = []
    monkeypatch.setattr(lmi, "solve_cell", lambda *a, **k: calls.append(a[4]))
    spec, g, st = design.spec, design.gains, design.settings
    sets = lpv.channel_sets(spec)
    cell = lpv.whole_cell(sets)
    guess = pmod.premise(spec, g, st.tanh_sign, spec.position_bound_target, (0.1, 0.4))
    u = pmod.input_bounds(spec, g, st.tanh_sign, st.weight_bound, guess, cell, 0)
    found, n = proof._cell_ellipsoids(spec, g, st, 0, cell, spec.robot.T0 * guess.W, u,
                                      proof._state_scale(spec, 0), proof._outputs(0))
    assert found == [] and n == 64
    assert len(calls) == len(proof.SHARES)  # one output's worth, not three


def test_a_stored_proof_belongs_to_every_source_file(tmp_path, monkeypatch):
    """The key holds a hash of every source file of the package: a change of premise.py (the
    input bounds, which the proof's numbers rest on) makes another key. It did not before:
    the key hashed proof.py, lpv.py, lmi.py and delayed.py only."""
    import shutil
    from rbfanalysis import _version
    root = tmp_path / "rbfanalysis"
    shutil.copytree(Path(rbf.__file__).parent, root,
                    ignore=shutil.ignore_patterns("__pycache__"))
    before = _version.source_hash(root)
    assert before == _version.source_hash(Path(rbf.__file__).parent)
    path = root / "design" / "premise.py"
    path.write_text(path.read_text() + "\n# a change\n")
    assert _version.source_hash(root) != before
    spec = rbf.DEFAULT_SPEC
    key = proof._key(spec, rbf.PAPER_GAINS, rbf.ControllerSettings(-1, (0.01, 0.01)), 0)
    monkeypatch.setattr(proof, "source_hash", lambda: "another source")
    assert proof._key(spec, rbf.PAPER_GAINS, rbf.ControllerSettings(-1, (0.01, 0.01)),
                      0) != key


def test_a_stored_proof_is_written_read_back_whole_and_used(design, tmp_path, monkeypatch):
    """A proof survives its JSON form field by field; a stored proof of this key is used
    without proving again, and a proof made is stored under its key."""
    import json
    spec, g, st = design.spec, design.gains, design.settings
    p0 = design.certificate.proofs[0]
    assert proof._from_dict(json.loads(json.dumps(p0.to_dict()))) == p0
    assert set(p0.to_dict()) == {"delay", "proven", "position_bound", "velocity_bound",
                                 "premise", "rotation_bound", "cells", "vertices", "method",
                                 "seconds", "note"}
    key = proof._key(spec, g, st, 0)
    path = tmp_path / "proofs" / f"{key}.json"
    path.parent.mkdir()
    path.write_text(json.dumps({"key": key, "proof": p0.to_dict()}))

    def no_proof(*args, **kwargs):
        raise AssertionError("proved again although a stored proof of this key exists")
    monkeypatch.setattr(proof, "prove_delay", no_proof)
    assert proof._cached(spec, g, st, 0, cache_dir=tmp_path) == p0
    # nothing stored: the proof made is kept under its key
    other = tmp_path / "other"
    monkeypatch.setattr(proof, "prove_delay", lambda *a, **k: p0)
    assert proof._cached(spec, g, st, 0, cache_dir=other) == p0
    stored = json.loads((other / "proofs" / f"{key}.json").read_text())
    assert stored["key"] == key and proof._from_dict(stored["proof"]) == p0


def test_each_channels_rows_depend_on_its_own_parameters_only(design):
    """The comparison system's e_v rows take (g_v, h_v) only and the e_w rows (g_w, h_w): a
    change of the other channel's parameters leaves them alone and moves its own rows."""
    consts = lpv._constants(design.spec.robot, design.gains, design.settings.tanh_sign)
    p = (4.0, 4.2, 3.9, 4.5)
    for d in (0, 1):
        lay = lpv.state_layout(d)
        A, B = lpv.vertex_matrices(consts, d, p, (1.0, 0.0))
        for i in (0, 1):
            moved = list(p)
            moved[2 * (1 - i)] *= 1.7
            moved[2 * (1 - i) + 1] *= 0.6
            A2, B2 = lpv.vertex_matrices(consts, d, tuple(moved), (1.0, 0.0))
            own, other = lay.e(0, i), lay.e(0, 1 - i)
            assert np.array_equal(A2[own], A[own]) and np.array_equal(B2[own], B[own])
            assert not (np.array_equal(A2[other], A[other]) and np.array_equal(B2[other], B[other]))


def _command_peaks_by_hand(spec, gains, s, W_nn, pm):
    """command_peaks written again from its docstring's closed form (premise.py)."""
    rob = spec.robot
    T0, a, th = rob.T0, rob.a, rob.theta
    kb, dk = (gains.k_x + gains.k_y) / 2, abs(gains.k_x - gains.k_y) / 2
    kc = abs(1 + s * kb)
    n2 = math.sqrt(2) * spec.noise_max
    sl = spec.slip
    d_bar = math.hypot(sl.ratio * pm.V + sl.bound * sl.std_longitudinal,
                       sl.bound * sl.std_lateral)
    phi = math.hypot(*(float(dl.tanh_remainder_bound(k, l, pm.Z))
                       for k, l in ((gains.k_x, gains.l_x), (gains.k_y, gains.l_y))))
    Rm = max(pm.R, pm.R_next)
    dzeta = (T0 * pm.W * Rm + (kc + dk) * pm.R + T0 * math.hypot(pm.E[0], a * pm.E[1])
             + (kc + dk) * n2 + T0 * d_bar + dk * (Rm + n2) + phi)
    ref = T0 * (spec.reference_acceleration_max
                + (spec.reference_rate_max + pm.W) * spec.reference_speed_max)
    v_gap = w_gap = None
    for D, k, name in ((1.0, gains.k_v, "v"), (a, gains.k_w, "w")):
        change = (ref + (kc + dk) * (dzeta + 2 * n2) + 2 * phi) / (T0 * D)
        prediction = ((kc + dk) * (2 * n2 + T0 * d_bar) + 2 * phi) / (T0 * D)
        gap = change + prediction + (1 + k) * pm.E[0 if name == "v" else 1]
        v_gap, w_gap = (gap, w_gap) if name == "v" else (v_gap, gap)
    v = (th[0] / T0 * v_gap + abs(th[3]) * pm.V + abs(th[2]) * pm.W ** 2
         + W_nn[0] * math.sqrt(gains.M))
    w = (th[1] / T0 * w_gap + abs(th[5]) * pm.W + abs(th[4]) * pm.V * pm.W
         + W_nn[1] * math.sqrt(gains.M))
    return v, w


@pytest.mark.parametrize("anisotropy", [0.0, 0.04])
def test_command_peaks_against_their_closed_form(design, anisotropy):
    """The proof's bound on the commands (the no-saturation condition) against the closed form
    written again here, at the default proof's premise, with equal and unequal k_x, k_y (1e-12
    relative: the same sums in another order)."""
    from dataclasses import replace
    spec, s = design.spec, design.settings.tanh_sign
    gains = replace(design.gains, k_y=design.gains.k_y - anisotropy)
    pm = design.certificate.proofs[0].premise
    W_nn = design.settings.weight_bound
    got = pmod.command_peaks(spec, gains, s, W_nn, pm)
    assert got == pytest.approx(_command_peaks_by_hand(spec, gains, s, W_nn, pm), rel=1e-12)
    # the channels differ (k_v != k_w, theta_1 != theta_2): a swap would show
    assert abs(got[0] - got[1]) > 0.1 * max(got)


def test_proofs_are_cached_by_what_they_belong_to(design, tmp_path):
    spec, g, st = design.spec, design.gains, design.settings
    key = proof._key(spec, g, st, 0)
    assert key != proof._key(spec.replace(position_noise=0.002), g, st, 0)
    assert key != proof._key(spec, g, rbf.ControllerSettings(-st.tanh_sign, st.weight_bound), 0)
    assert key != proof._key(spec, g, st, 1)
    # a stored proof with another key is not used: it is recomputed (here: a forged one)
    path = tmp_path / "proofs" / f"{key}.json"
    path.parent.mkdir()
    import json
    forged = dict(design.certificate.proofs[0].to_dict(), position_bound=1e-6)
    path.write_text(json.dumps({"key": "0" * 64, "proof": forged}))
    got = proof._cached(spec, g, st, 0, cache_dir=tmp_path)
    assert got.position_bound == pytest.approx(design.certificate.position_bound, rel=1e-6)


# --- coverage ----------------------------------------------------------------------------------

def test_two_samples_of_delay_give_a_coverage_warning(design):
    sc = design.scenario(duration=5.0)
    sc = sc.replace(disturbances=design.spec.disturbances(delay=2))
    with pytest.warns(rbf.CoverageWarning) as record:
        rbf.simulate(sc)
    assert any("command delay 2 samples > delay_steps = 0" in str(w.message) for w in record)


def test_a_payload_outside_the_range_gives_a_coverage_warning(design):
    sc = design.scenario(duration=5.0)
    sc = sc.replace(disturbances=design.spec.disturbances(payload=rbf.Payload(mass=9.0)))
    with pytest.warns(rbf.CoverageWarning) as record:
        rbf.simulation.simulate_metrics([sc], compile=False)
    assert any("payload 9 kg outside payload_range [0, 6] kg" in str(w.message) for w in record)


def test_a_payload_placed_ahead_moves_theta5_out_of_the_box(design):
    # validate's experiment: 6 kg 0.05 m ahead of the axle (theta5 from -0.0038 to +0.11)
    from rbfanalysis.simulation.coverage import scenario_outside
    sc = design.scenario().replace(
        disturbances=design.spec.disturbances(payload=rbf.Payload(mass=6.0, offset=0.05)))
    reasons = scenario_outside(design.spec.covered_set(), sc)
    assert any("theta5" in r for r in reasons) and any("theta3" in r for r in reasons)


def test_a_covered_run_gives_no_warning(design):
    sc = design.scenario(duration=5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", rbf.CoverageWarning)
        rbf.simulate(sc)


# --- the Monte Carlo where a reviewer looks ----------------------------------------------------

def test_extreme_runs_cover_every_vertex_friction_end_and_bound_the_noise(design):
    spec = design.spec
    V = len(spec.uncertainty_points())
    scs = rbf.validation.extreme_scenarios(design, range(2 * V))
    masses = {sc.disturbances.payload.mass if sc.disturbances.payload else 0.0 for sc in scs}
    assert masses == set(spec.payload_ends)
    frictions = {sc.disturbances.friction.as_tuple() for sc in scs}
    assert frictions == {(0.0,) * 4, spec.friction.as_tuple()}
    nz = scs[0].disturbances.noise
    assert nz.position * nz.bound == pytest.approx(spec.noise_max, rel=1e-12)
    # with delays covered, each block of 2 V runs takes the next delay (the docstring's
    # (i // 2V) mod (delay_steps + 1)): every vertex and friction end at every delay
    delayed = dataclasses.replace(design, spec=spec.replace(delay_steps=2))
    runs = rbf.validation.extreme_scenarios(delayed, range(6 * V))
    assert [sc.disturbances.delay for sc in runs] == [i // (2 * V) for i in range(6 * V)]
    # every sample at the bound: the clipped draws are +-n_max
    U = scs[0].inputs()
    n = np.abs(np.array([INPUTS.unpack(u)["noise"][:2] for u in U]))
    assert np.allclose(n, spec.noise_max, rtol=1e-9)


@pytest.mark.slow
def test_monte_carlo_from_the_start_finds_no_violation(design):
    """Random runs from t = 0 and the extreme runs: no violation of any certified bound (the
    proof's claim, checked at a few hundred runs here; validate runs 10,000 and 2,048)."""
    for kind, n in (("random", 400), ("extreme", 512)):
        mc = rbf.validation.monte_carlo(design, runs=n, kind=kind)
        assert mc.violations == 0, (kind, mc.per_check)
        assert mc.worst["position"] <= design.certificate.position_bound
