"""The certificate's numbers against a second computation (issue 26, item 1).

``tests/independent_chain.py`` recomputes the chain in plain numpy from the true plant's
one-step inverse (the model error) and the closed forms of ``symbolic/bounded.py``, without
calling ``design/bounds.py``, ``design/model_error.py`` or ``design/certificate.py``; here it
is compared with :func:`rbfanalysis.design.certify` on the default design and on specs with
other gains, tanh signs, delays, uncertainty sets, friction, slip and noise. The sampled
conditions (spectral radius, command noise) are recomputed from the linearized loop at the
uncertainty set's vertices, with scipy's discrete Lyapunov solver for the H2 norms.

Tolerances, relative:

- ``CLOSED = 1e-12`` for the closed forms (``u_bar``, ``nu_bar``, the model error, the command
  bounds, the Lyapunov ball): some 50 floating-point operations, each within 1.1e-16, in
  another order here (~1e-14), with a margin of 100;
- ``FIXED = 1e-11`` for what depends on the least fixed point (``R``, ``E``, ``p``, ``c_n``):
  the package stops iterating at a relative step of 1e-12; with the iteration's slope ``s``
  (about 0.02 for the default design, measured here and asserted below 0.5) the distance to
  the fixed point is at most ``1e-12 s / (1 - s) <= 1e-12``; Brent's method here is at 1e-15;
- ``SPECTRAL = 1e-9`` for spectral radii and H2 norms: the eigenvalues of a non-normal
  matrix move by up to its condition number times the round-off (the learning loop's are
  close to a double root).
"""

import itertools
import math

import numpy as np
import pytest
import scipy.linalg

import rbfanalysis as rbf
from rbfanalysis.analysis.linear import linearize_loop
from rbfanalysis.design import ControllerSettings, certify
from rbfanalysis.model.disturbances import Slip
from rbfanalysis.model.plant import Friction
from tests import independent_chain as ic

CLOSED, FIXED, SPECTRAL = 1e-12, 1e-11, 1e-9

SPEC = rbf.DEFAULT_SPEC.replace(delay_steps=1)
"""The spec the pins were computed for: the built-in one with one sample of command delay
(its default until the proof certificate, which is not found for delay 1). These tests hold the
comparison chain and the sampled conditions, ``certify(..., prove=False)``: the synthesis's
surrogate and what the proofs are compared with; the proofs have their own second computation
in ``tests/test_proof.py`` (the exact LMI check, the delayed identities, the simulator)."""

FIXED_GAINS = rbf.Gains(k_x=0.9447889816767094, k_y=0.9447889481155288, l_x=1.6718666445646613,
                        l_y=1.6718743779089147, k_v=0.0914668882617746, k_w=0.08336527715133094,
                        eta=0.030117513421723606, M=10,
                        weight_bound=(0.010121320934701436, 0.014611194375769184))
"""The default design's gains as synthesized when this was written (fixed here, so that the
pinned numbers do not move with the synthesis)."""
FIXED_SETTINGS = ControllerSettings(-1, FIXED_GAINS.weight_bound, "projection")

PINNED = {  # the certificate of FIXED_GAINS on DEFAULT_SPEC (from tests/independent_chain.py)
    "position_bound": 0.09672507709936108,
    "velocity_bound": (0.04057006903786564, 0.11774140097317515),
    "prediction_error": (0.005207318640788577, 0.026036593203942884),
    "noise_factor": 0.0586010463025195,
    "u_bar": (0.12083395270885311, 0.25514073413416727),
    "nu_bar": (0.031651932425618125, 0.08188926324491753),
    "lyapunov_ball": (0.04475062068102645, 0.10362665448200266),
    "f_bar": (0.08882752562565221, 0.20893608057129454),
    "nu_bar0": (0.019942121177968435, 0.06334211586097696),
    "omega_min": (2.7333, 2.4912),
    "command": (0.28861044950092507, 1.1669328483462877),
}
PINNED_TOL = {"position_bound": FIXED, "velocity_bound": FIXED, "prediction_error": FIXED,
              "noise_factor": FIXED}


def _cond(cert, start):
    (c,) = [c for c in cert.conditions if c.name.startswith(start)]
    return c


@pytest.fixture(scope="module")
def fixed_certificate():
    return certify(SPEC, FIXED_GAINS, FIXED_SETTINGS, prove=False)


def test_the_second_computation_reproduces_the_pinned_numbers():
    """The pins are the second computation's numbers (a change of it shows here)."""
    spec = SPEC
    me = ic.model_error(spec)
    ch = ic.chain(spec, FIXED_GAINS, -1, FIXED_GAINS.weight_bound, me)
    assert 0 < ch.slope < 0.5  # the iteration contracts: FIXED holds (module docstring)
    got = {"position_bound": ch.R, "velocity_bound": ch.E, "prediction_error": ch.p,
           "noise_factor": ch.c_n, "u_bar": ch.u_bar, "nu_bar": ch.nu_bar,
           "lyapunov_ball": ic.lyapunov_ball(spec, FIXED_GAINS, ch.u_bar), "f_bar": me.f_bar,
           "nu_bar0": me.nu_bar0, "omega_min": me.omega_min,
           "command": ic.command_bounds(spec, FIXED_GAINS.weight_bound)}
    for key, value in PINNED.items():
        assert got[key] == pytest.approx(value, rel=PINNED_TOL.get(key, CLOSED)), key


@pytest.fixture(scope="module")
def chain_certificate():
    """The certificate without its sampled conditions: the comparison chain's numbers."""
    return certify(SPEC, FIXED_GAINS, FIXED_SETTINGS, robust=False, prove=False)


def test_every_certified_number_of_the_default_design_is_pinned(chain_certificate):
    cert = chain_certificate
    assert cert.holds
    b = cert.bounds_dict()
    me = b["model_error"]
    got = {**{k: b[k] for k in ("position_bound", "velocity_bound", "prediction_error",
                                "noise_factor", "u_bar", "nu_bar", "lyapunov_ball")},
           "f_bar": me["f_bar"], "nu_bar0": me["nu_bar0"], "omega_min": me["omega_min"],
           "command": (_cond(cert, "command |v_ref|").value, _cond(cert, "command |w_ref|").value)}
    for key, value in PINNED.items():
        assert got[key] == pytest.approx(value, rel=PINNED_TOL.get(key, CLOSED)), key
    # the JSON's names (the design --json contract): the chain under "comparison_chain"
    assert set(b) == {"position_bound", "velocity_bound", "lyapunov_ball", "u_bar", "nu_bar",
                      "prediction_error", "noise_factor", "model_error", "proven", "proofs",
                      "comparison_chain"}
    assert b["comparison_chain"] is cert.chain
    # the CasADi search confirms the vertex maximum from below, to IPOPT's tolerance
    for c, f in zip(me["casadi"], me["f_bar"]):
        assert f * (1 - 1e-6) <= c <= f * (1 + 1e-7)
    # conditions whose value is a closed form of the gains
    g = FIXED_GAINS
    assert _cond(cert, "lyapunov_v").value == pytest.approx(
        1 - g.k_v ** 2 * (1 + g.eta ** 2 * 10), rel=CLOSED)
    assert _cond(cert, "lyapunov_w").value == pytest.approx(
        1 - g.k_w ** 2 * (1 + g.eta ** 2 * 10), rel=CLOSED)
    assert _cond(cert, "position ultimate bound").value == pytest.approx(
        PINNED["position_bound"], rel=FIXED)
    assert _cond(cert, "position decay").value == max(g.k_x, g.k_y)


def _vertex_radius(spec, gains, sign, delay, learning_gain=None):
    """The largest spectral radius of the linearized loop over the uncertainty set's vertices
    and centre, each linearized here (not through the certificate's sweep)."""
    worst = 0.0
    for m in sorted(set(spec.payload_range)):
        for corner in [*itertools.product((-1.0, 1.0), repeat=6), (0.0,) * 6]:
            op = spec.operating_point(gains, sign, delay=delay, mass=m,
                                      param_error=tuple(spec.theta_rel_error * np.array(corner)),
                                      learning_gain=learning_gain)
            A = linearize_loop(op).sys.A
            worst = max(worst, float(np.max(np.abs(np.linalg.eigvals(A)))))
    return worst


def _h2_std(spec, gains, sign, delay):
    """The command noise by the stationary covariance P = A P A^T + B B^T (scipy), at the
    payload ends, nominal theta: the standard deviations of v_ref and w_ref."""
    worst = np.zeros(2)
    for m in sorted(set(spec.payload_range)):
        sys = linearize_loop(spec.operating_point(gains, sign, delay=delay, mass=m)).sys
        B = sys.B[:, 4:6]
        P = scipy.linalg.solve_discrete_lyapunov(sys.A, B @ B.T)
        for ch in range(2):
            C, D = sys.C[4 + ch], sys.D[4 + ch, 4:6]
            worst[ch] = max(worst[ch], spec.position_noise * math.sqrt(C @ P @ C + D @ D))
    return worst


@pytest.mark.slow
def test_sampled_conditions_against_the_linearized_loop_at_the_vertices(fixed_certificate):
    """Each delay 0 .. delay_steps: the certified worst spectral radius is at least the
    largest at the vertices (the sampled set contains them; here the worst is at a vertex, so
    they are equal), with the learning loop at G = eta M and eta M / 4; the command noise is
    the H2 norm of the linearized loop."""
    spec, g, cert = SPEC, FIXED_GAINS, fixed_certificate
    for d in range(spec.delay_steps + 1):
        plain = _vertex_radius(spec, g, -1, d)
        learn = max(_vertex_radius(spec, g, -1, d, share * g.eta * spec.M)
                    for share in (1.0, 0.25))
        for start, expected in ((f"linearized loop stable over the uncertainty set, delay {d}",
                                 plain), (f"learning loop (quasi-static, G = eta M and eta M/4) "
                                          f"stable over the uncertainty set, delay {d}", learn)):
            c = _cond(cert, start)
            assert c.value >= expected * (1 - SPECTRAL), (c, expected)
            assert c.value == pytest.approx(expected, rel=SPECTRAL), (c, expected)
            assert c.limit == 1.0 and c.holds
        noise = _h2_std(spec, g, -1, d)
        for ch, name in enumerate(("v_ref", "w_ref")):
            c = _cond(cert, f"std of {name} from the position noise (H2), delay {d}")
            assert c.value == pytest.approx(noise[ch], rel=SPECTRAL)
            assert c.limit == spec.command_noise_limit[ch]


OTHER = rbf.Gains(k_x=0.5, k_y=0.6, l_x=0.2, l_y=0.3, k_v=0.2, k_w=0.3, eta=0.05, M=10,
                  weight_bound=(0.02, 0.03))
WIDE = SPEC.replace(
    payload_range=(1.0, 3.0), theta_rel_error=0.2, delay_steps=2, radius=1.0, rate=0.2,
    friction=Friction(0.1, 0.2, 0.05, 0.3), slip=Slip(0.05, 1e-3, 5e-4, bound=2.0),
    position_noise=0.002, noise_bound=2.5, velocity_margin=(0.2, 0.3),
    acceleration_limits=(0.5, 1.0), M=6)

CASES = {
    "default, the design's gains": (SPEC, FIXED_GAINS, -1),
    "default, other gains": (SPEC, OTHER, -1),
    "default, other gains, printed tanh sign": (SPEC, OTHER, 1),
    "wider set, delay 2, M 6": (WIDE, OTHER, -1),
    "wider set, printed sign": (WIDE, OTHER, 1),
    "no fixed point (k_x = 0.999)": (SPEC, rbf.Gains(
        k_x=0.999, k_y=0.999, l_x=1.0, l_y=1.0, k_v=0.9, k_w=0.9, eta=0.05,
        weight_bound=(0.2, 0.3)), -1),
}


@pytest.mark.parametrize("case", list(CASES))
def test_certify_agrees_with_the_second_computation(case):
    spec, gains, sign = CASES[case]
    settings = ControllerSettings(sign, gains.weight_bound, "projection")
    cert = certify(spec, gains, settings, robust=False, prove=False)
    me = ic.model_error(spec)
    ch = ic.chain(spec, gains, sign, gains.weight_bound, me)
    assert cert.model_error.f_bar == pytest.approx(me.f_bar, rel=CLOSED)
    assert cert.model_error.nu_bar0 == pytest.approx(me.nu_bar0, rel=CLOSED)
    assert cert.model_error.omega_min == pytest.approx(me.omega_min, rel=CLOSED)
    assert cert.u_bar == pytest.approx(ch.u_bar, rel=CLOSED)
    assert cert.nu_bar == pytest.approx(ch.nu_bar, rel=CLOSED)
    assert rbf.design.slip_bound(spec) == pytest.approx(ch.d_bar, rel=CLOSED)
    if math.isinf(ch.R):
        assert math.isinf(cert.position_bound)
        assert math.isnan(cert.noise_factor) and all(map(math.isnan, cert.velocity_bound))
        assert not _cond(cert, "position ultimate bound").holds
    else:
        assert ch.slope < 0.5
        assert cert.position_bound == pytest.approx(ch.R, rel=FIXED)
        assert cert.velocity_bound == pytest.approx(ch.E, rel=FIXED)
        assert cert.prediction_error == pytest.approx(ch.p, rel=FIXED)
        assert cert.noise_factor == pytest.approx(ch.c_n, rel=FIXED)
        assert _cond(cert, "position ultimate bound").holds == (
            ch.R <= spec.position_bound_target)
    assert cert.lyapunov_ball == pytest.approx(ic.lyapunov_ball(spec, gains, ch.u_bar),
                                               rel=CLOSED)
    cmd = ic.command_bounds(spec, gains.weight_bound)
    assert _cond(cert, "command |v_ref|").value == pytest.approx(cmd[0], rel=CLOSED)
    assert _cond(cert, "command |w_ref|").value == pytest.approx(cmd[1], rel=CLOSED)


def test_the_printed_sign_has_the_noise_factor_one_plus_k_max():
    cert = certify(SPEC, OTHER, ControllerSettings(1, OTHER.weight_bound), False,
                   prove=False)
    assert cert.noise_factor == pytest.approx(1 + max(OTHER.k_x, OTHER.k_y), rel=CLOSED)


def test_the_robust_conditions_cover_every_delay_up_to_delay_steps():
    """One set of four sampled conditions per delay 0 .. delay_steps, each at its delay."""
    for steps in (0, 2):
        spec = SPEC.replace(delay_steps=steps)
        cert = certify(spec, FIXED_GAINS, FIXED_SETTINGS, prove=False)
        sampled = [c.name for c in cert.conditions if c.basis == "sampled"]
        assert len(sampled) == 4 * (steps + 1)
        for d in range(steps + 1):
            assert sum(n.endswith(f"delay {d}: max spectral radius < 1")
                       or f"(H2), delay {d}," in n for n in sampled) == 4


def test_the_json_of_a_certificate_is_its_conditions_and_bounds(chain_certificate):
    """The DESIGN contract's ``certificate`` (one dict per condition) and ``bounds``: these
    keys and values at least (keys may be added, never dropped), and the repr naming the
    failing conditions."""
    cert = chain_certificate
    rows = cert.to_dict()
    assert len(rows) == len(cert.conditions)
    for row, c in zip(rows, cert.conditions):
        expected = {"name": c.name, "value": c.value, "sense": c.sense, "limit": c.limit,
                    "margin": c.margin, "holds": c.holds, "basis": c.basis}
        assert {k: row.get(k) for k in expected} == expected
    b = cert.bounds_dict()
    assert set(b) >= {"position_bound", "velocity_bound", "lyapunov_ball", "u_bar", "nu_bar",
                      "prediction_error", "noise_factor", "model_error"}
    assert b["velocity_bound"] == pytest.approx(list(PINNED["velocity_bound"]), rel=FIXED)
    assert isinstance(b["u_bar"], list) and isinstance(b["model_error"]["f_bar"], list)
    assert set(b["model_error"]) >= {"f_bar", "nu_bar0", "omega_min", "casadi", "sampled",
                                     "n_vertices", "n_samples"}
    # 2 x 2 sign regions (both velocity ranges cross 0) x 2^4 velocity and change ends x 2^4
    # friction ends x 128 thetas
    assert b["model_error"]["n_vertices"] == 4 * 2 ** 4 * 2 ** 4 * 128
    text = repr(cert)
    assert text.startswith("Certificate(holds=True, position_bound=0.09673 m") and \
        "failing=[]" in text
    bad = certify(SPEC.replace(position_bound_target=0.05), FIXED_GAINS,
                  FIXED_SETTINGS, robust=False, prove=False)
    assert "holds=False" in repr(bad) and "position ultimate bound" in repr(bad)


@pytest.mark.parametrize("sense, value, shown", [
    ("<=", 0.5, "holds [rule] x: 0.5 < 0.95 (margin 0.45)"),
    (">=", 0.5, "FAILS [rule] x: 0.5 > 0.95 (margin -0.45)"),
    ("==", 0.95, "holds [rule] x: 0.95 == 0.95 (within 1e-09) (margin 1e-09)")])
def test_a_condition_prints_its_relation(sense, value, shown):
    assert str(rbf.Condition.check("x", value, sense, 0.95)) == shown
