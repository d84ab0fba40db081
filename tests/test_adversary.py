"""The worst-case search (`rbfanalysis.validation.adversary`): its step is the maximiser of the
linearization over the covered set, its runs are runs of the loop (the numpy loop reproduces
them), they stay in the covered set, they beat random bang-bang noise, and a bound below them is
reported broken."""

import dataclasses

import numpy as np
import pytest

import rbfanalysis as rbf
from rbfanalysis.simulation.layout import INPUTS, carry_layout
from rbfanalysis.simulation.metrics import MetricsResult
from rbfanalysis.simulation.simulate import NUMPY
from rbfanalysis.simulation.step import loop_step
from rbfanalysis.validation import adversary as ad

HORIZON = 80


@pytest.fixture(scope="module")
def design():
    return rbf.synthesize()


@pytest.fixture(scope="module")
def found(design):
    return ad.worst_case_search(design, runs=6, horizon=HORIZON, iterations=2)


def _bounds(design):
    spec = design.spec
    return (spec.noise_max, (spec.slip.bound * spec.slip.std_longitudinal,
                             spec.slip.bound * spec.slip.std_lateral),
            design.settings.weight_bound)


def test_ascend_is_the_maximiser_of_the_linearization():
    """The step's value of the linear function is the dual norms' closed form (l1 for the
    boxes, the Euclidean norm for the balls), and no random point of the sets does better."""
    rng = np.random.default_rng(5)
    B, N, M = 3, 7, 4
    nb, sb, Wb = 0.003, (6e-4, 2e-4), (0.01, 0.02)
    st_slice = slice(2, 2 + 2 * M)
    U = rng.normal(size=(B, INPUTS.size, N))
    C0 = rng.normal(size=(2 + 2 * M + 3, B))
    gU = rng.normal(size=U.shape)
    gC = rng.normal(size=C0.shape)
    U1, C1 = ad.ascend(U, C0, gU, gC, nb, sb, Wb, st_slice)
    noise, slip = INPUTS.slices["noise"], INPUTS.slices["slip_body"]
    n2 = slice(noise.start, noise.start + 2)

    def value(U_, C_):
        w = sum(float(np.sum(gC[slice(2 + ch, 2 + 2 * M, 2)] * C_[slice(2 + ch, 2 + 2 * M, 2)]))
                for ch in range(2))
        return float(np.sum(gU[:, n2] * U_[:, n2]) + np.sum(gU[:, slip] * U_[:, slip])) + w

    closed = (nb * np.abs(gU[:, n2]).sum() + sb[0] * np.abs(gU[:, slip.start]).sum()
              + sb[1] * np.abs(gU[:, slip.start + 1]).sum()
              + sum(Wb[ch] * np.linalg.norm(gC[slice(2 + ch, 2 + 2 * M, 2)], axis=0).sum()
                    for ch in range(2)))
    assert value(U1, C1) == pytest.approx(closed, rel=1e-12)
    for _ in range(200):
        Ur, Cr = U.copy(), C0.copy()
        Ur[:, n2] = rng.uniform(-nb, nb, size=Ur[:, n2].shape)
        Ur[:, slip] = rng.uniform(-1, 1, size=Ur[:, slip].shape) * np.array(sb)[None, :, None]
        for ch in range(2):
            sl = slice(2 + ch, 2 + 2 * M, 2)
            d = rng.normal(size=Cr[sl].shape)
            Cr[sl] = Wb[ch] * d / np.linalg.norm(d, axis=0) * rng.uniform(0, 1, size=B)
        assert value(Ur, Cr) <= closed
    # the other inputs and the rest of the carry are left alone; a zero gradient keeps weights
    rest = [i for i in range(INPUTS.size) if i not in (noise.start, noise.start + 1,
                                                       slip.start, slip.start + 1)]
    assert np.array_equal(U1[:, rest], U[:, rest])
    assert np.array_equal(np.delete(C1, np.r_[st_slice], axis=0),
                          np.delete(C0, np.r_[st_slice], axis=0))
    _, C2 = ad.ascend(U, C0, gU, np.zeros_like(gC), nb, sb, Wb, st_slice)
    assert np.array_equal(C2, C0)


def test_a_found_run_is_reproduced_by_the_numpy_loop(found):
    """Each target's best run, re-run step by step by the numpy loop (the second implementation
    of the step) from its inputs and initial carry: the same largest error, to 1e-9."""
    for target, best in found.best.items():
        sc = best.scenario
        st = sc.structure
        carry, p = list(best.initial_carry()), list(sc.parameters())
        for u in best.inputs():
            carry, y = loop_step(NUMPY, carry, list(u), p, st, "full")
            carry = [float(c) for c in carry]
        m = MetricsResult.from_carries(np.array(carry)[:, None], st, sc.robot.T0, 0.0, 0)
        d_max, e_max = float(m.distance_max[0]), m.e_max[0]
        reached = d_max if target == "position" else e_max[0 if "e_v" in target else 1]
        assert reached == pytest.approx(best.value, rel=1e-9, abs=1e-15), target


def test_the_found_runs_lie_in_the_covered_set(found, design):
    nb, sb, Wb = _bounds(design)
    for best in found.best.values():
        assert best.noise.shape == (HORIZON, 2) and np.all(np.abs(best.noise) == nb)
        assert np.all(np.abs(best.slip) <= np.array(sb) * (1 + 1e-15))
        norms = np.linalg.norm(best.weights, axis=0)
        assert np.all(norms <= np.array(Wb) * (1 + 1e-12))
        # the carry holds these weights where the controller reads them
        c0 = best.initial_carry()
        w = c0[carry_layout(best.scenario.structure).slices["W"]].reshape(-1, 2)
        assert np.array_equal(w, best.weights)


def test_the_search_beats_random_bang_bang_noise(design, found):
    """The same base runs with their own random noise at its bound (the extreme runs of the
    Monte Carlo), over the same horizon: the search's worst position error is larger."""
    base = rbf.validation.extreme_scenarios(design, range(6))
    base = [s.replace(duration=HORIZON * s.robot.T0) for s in base]
    m = rbf.simulate_metrics(base, metrics_from=0.0)
    assert found.best["position"].value > 1.05 * float(np.max(m.distance_max))
    assert found.worst["position"] == pytest.approx(found.best["position"].value, rel=1e-12)


def test_a_bound_below_the_worst_run_is_reported_broken(design, found):
    """The counts go through the Monte Carlo's own checks: a position bound just under the
    search's worst position error is broken by at least that run; just above, by none."""
    worst = found.worst["position"]

    def at(bound):
        cert = dataclasses.replace(design.certificate, position_bound=bound)
        return ad.worst_case_search(dataclasses.replace(design, certificate=cert), runs=6,
                                    horizon=HORIZON, iterations=2)
    below, above = at(worst * (1 - 1e-6)), at(worst * (1 + 1e-6))
    assert below.per_check["position"] >= 1 and below.violations >= 1 and not below.holds
    assert above.per_check["position"] == 0 and above.holds
    assert found.runs == 6 * len(ad.TARGETS) and found.holds


@pytest.mark.parametrize("kwargs,match", [(dict(runs=0), "^runs must"),
                                          (dict(horizon=1), "^horizon must"),
                                          (dict(horizon=10 ** 7), "^horizon must"),
                                          (dict(iterations=0), "^iterations must"),
                                          (dict(n_threads=0), "^n_threads must")])
def test_worst_case_search_rejects_bad_input(design, kwargs, match):
    with pytest.raises(ValueError, match=match):
        ad.worst_case_search(design, **kwargs)
