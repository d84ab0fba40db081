"""The package's own worst-case search: runs of the covered set whose free signals are chosen
against the certificate, by gradient ascent through the nonlinear closed loop.

A certificate covers every sequence of position noise within ``noise_max`` per axis, every
random slip velocity within its bound (``bound`` standard deviations per body axis) and a
compensator whose weights stay in the projection's balls ``||w_ch|| <= W_ch`` whatever they start
from. Random draws (:mod:`.montecarlo`) seldom meet the sequences that push the loop hardest;
this search builds them. For each base run (:func:`~.montecarlo.extreme_scenarios`: a vertex of
the parameter box at a payload end, friction at 0 or at its maximum, a delay, a reference of the
class) and each target of :data:`TARGETS` (the position error ``||r_ref - r||``, or ``+e_v``,
``-e_v``, ``+e_w``, ``-e_w``, at the last sample of a horizon of ``horizon`` samples), it takes
the exact gradient of the target with respect to every noise and slip sample and to the initial
weights (CasADi's reverse mode through the compiled loop of
:func:`rbfanalysis.simulation.compiled.run_function`: the same steps as every run), moves each
signal to the maximiser of that linearization over its set (the noise and slip at their bounds
with the gradient's sign: the l1-worst sequence of the loop linearized about the run; the
weights on their balls along the gradient) and repeats from the new run ``iterations`` times.
Every run is then evaluated like a Monte Carlo run (its accumulated metrics from t = 0, held to
every certified bound by :func:`~.montecarlo.violations`).

What it shows: the largest errors a local search found, a lower bound on the worst case (the
tightness of a certificate is measured against it); it proves nothing, but a violation it finds
is a counterexample to the certificate. The runs start as the Monte Carlo's do
(:func:`rbfanalysis.simulation.coverage.start_on`), with the switch-on times of the extreme runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import integer
from ..simulation import compiled
from ..simulation.layout import INPUTS, OUTPUTS, carry_layout
from ..simulation.metrics import MetricsResult
from .montecarlo import CHECKS, any_violation, extreme_scenarios, merge_worst, violations, worst_of

__all__ = ["TARGETS", "WorstRun", "WorstCaseResult", "ascend", "worst_case_search"]

TARGETS = ("position", "e_v+", "e_v-", "e_w+", "e_w-")
"""What the search pushes up at the horizon's last sample: ``||r_ref - r||``, ``+-e_v``,
``+-e_w`` (``e = v_c - v``)."""

_NOISE = INPUTS.slices["noise"]
_SLIP = INPUTS.slices["slip_body"]


@dataclass(frozen=True, eq=False)
class WorstRun:
    """The run that reached the largest value of one target.

    Attributes
    ----------
    target : str
        One of :data:`TARGETS`.
    value : float
        The largest ``||r_ref - r||`` (m) or ``|e|`` (m/s or rad/s) of the run, the quantity
        its target pushes up.
    scenario : Scenario
        The base run (parameters, friction, delay, reference, switch-on time).
    noise : ndarray (N, 2)
        The position noise of every sample, m.
    slip : ndarray (N, 2)
        The random body-frame slip of every sample, m/s.
    weights : ndarray (M, 2)
        The initial weights, one column per channel.
    """

    target: str
    value: float
    scenario: object
    noise: np.ndarray
    slip: np.ndarray
    weights: np.ndarray

    def inputs(self) -> np.ndarray:
        """The run's inputs: the base scenario's, with this noise and slip.

        Returns
        -------
        ndarray (N, 14)
            One row per sample (:data:`rbfanalysis.simulation.layout.INPUTS`).
        """
        U = np.array(self.scenario.inputs()[:len(self.noise)], dtype=float)
        U[:, _NOISE.start:_NOISE.start + 2] = self.noise
        U[:, _SLIP] = self.slip
        return U

    def initial_carry(self) -> np.ndarray:
        """The run's carried state at k = 0: the base scenario's, with these weights.

        Returns
        -------
        ndarray
            The flat carry (:func:`rbfanalysis.simulation.layout.carry_layout`).
        """
        c0 = np.array(self.scenario.initial_carry(), dtype=float)
        c0[carry_layout(self.scenario.structure).slices["W"]] = self.weights.ravel()
        return c0


@dataclass(frozen=True, eq=False)
class WorstCaseResult:
    """The worst-case search of a design.

    Attributes
    ----------
    runs : int
        Runs evaluated (base runs times targets).
    horizon : int
        Samples of each run.
    iterations : int
        Linearizations per run.
    per_check : dict
        Runs violating each check of :data:`rbfanalysis.validation.CHECKS`.
    violations : int
        Runs violating any.
    worst : dict
        The largest value of each bounded quantity over the runs
        (:func:`rbfanalysis.validation.montecarlo.worst_of`).
    best : dict of str to WorstRun
        Per target, the run that reached it.
    """

    runs: int
    horizon: int
    iterations: int
    per_check: dict
    violations: int
    worst: dict
    best: dict

    @property
    def holds(self) -> bool:
        """True when no run of the search violates the certificate."""
        return self.violations == 0

    def to_dict(self) -> dict:
        """JSON-ready.

        Returns
        -------
        dict
            ``runs``, ``horizon``, ``iterations``, ``per_check``, ``violations``, ``worst``,
            ``holds`` and ``targets`` (each target's largest value).
        """
        return {"runs": self.runs, "horizon": self.horizon, "iterations": self.iterations,
                "per_check": dict(self.per_check), "violations": self.violations,
                "worst": dict(self.worst), "holds": self.holds,
                "targets": {k: b.value for k, b in self.best.items()}}


def _objective(target: str, Y, n: int):
    """The target's value at the last sample of the full outputs ``Y`` (casadi)."""
    if target == "position":
        return Y[OUTPUTS.slices["distance"].start, n - 1]
    ch = 0 if target.startswith("e_v") else 1
    sign = 1.0 if target.endswith("+") else -1.0
    return sign * Y[OUTPUTS.slices["e"].start + ch, n - 1]


def _gradient_function(st, n: int, target: str, batch: int, n_threads: int):
    """``(carry0, U, p) -> (value, d value / dU, d value / d carry0)`` mapped over a batch."""
    import casadi as ca
    F = compiled.run_function(st, n, "full")
    c0 = ca.MX.sym("carry0", carry_layout(st).size)
    U = ca.MX.sym("u", INPUTS.size, n)
    p = ca.MX.sym("p", F.size1_in(2))
    _, Y = F(c0, U, p)
    f = _objective(target, Y, n)
    G = ca.Function("worst_case_gradient", [c0, U, p],
                    [f, ca.gradient(f, U), ca.gradient(f, c0)])
    return G.map(batch, "thread", n_threads) if batch > 1 else G


def ascend(U, C0, gU, gC, noise_max: float, slip_max, weight_bound, w_slice: slice):
    """The maximiser over the covered set of the linearization ``<gU, U> + <gC, C0>``.

    Parameters
    ----------
    U : ndarray (B, 14, N)
        Inputs of each run (only the position noise and the slip are changed).
    C0 : ndarray (nc, B)
        Initial carries (only the weights are changed).
    gU, gC : ndarray
        The gradients, shaped as ``U`` and ``C0``.
    noise_max : float
        Position noise bound per axis, m.
    slip_max : pair of float
        Random slip bound per body axis, m/s.
    weight_bound : pair of float
        ``W_ch`` per channel.
    w_slice : slice
        The weights in the carry (row-major ``(M, 2)``).

    Returns
    -------
    (U, C0)
        New arrays: the noise and slip at their bounds with the gradient's sign (a zero
        gradient keeps the sign +), each channel's weights on its ball along the gradient (a
        zero gradient keeps them).
    """
    U, C0 = U.copy(), C0.copy()
    sign = lambda g: np.where(g < 0, -1.0, 1.0)
    U[:, _NOISE.start:_NOISE.start + 2, :] = noise_max * sign(gU[:, _NOISE.start:_NOISE.start + 2])
    U[:, _SLIP, :] = np.asarray(slip_max, dtype=float)[None, :, None] * sign(gU[:, _SLIP])
    for ch in range(2):
        sl = slice(w_slice.start + ch, w_slice.stop, 2)
        g = gC[sl]
        norm = np.linalg.norm(g, axis=0)
        C0[sl] = np.where(norm > 0, weight_bound[ch] * g / np.where(norm > 0, norm, 1.0),
                          C0[sl])
    return U, C0


def _search_group(design, scenarios, horizon: int, iterations: int, n_threads: int):
    """The search for runs of one structure: per target, the final inputs and carries."""
    spec = design.spec
    st = scenarios[0].structure
    B = len(scenarios)
    slip_max = (spec.slip.bound * spec.slip.std_longitudinal,
                spec.slip.bound * spec.slip.std_lateral)
    w_slice = carry_layout(st).slices["W"]
    P = np.column_stack([s.parameters() for s in scenarios])
    C_base = np.column_stack([s.initial_carry() for s in scenarios])
    U_base = np.stack([np.asarray(s.inputs()[:horizon], dtype=float).T for s in scenarios])
    U_base[:, _NOISE.start:_NOISE.start + 2, :] = 0.0  # the search starts noise-free
    out = {}
    for target in TARGETS:
        G = _gradient_function(st, horizon, target, B, n_threads)
        U, C0 = U_base, C_base
        for _ in range(iterations):
            _, gU, gC = G(C0, np.hstack(list(U)), P)
            gU = np.asarray(gU).reshape(INPUTS.size, B, horizon).transpose(1, 0, 2)
            U, C0 = ascend(U, C0, gU, np.asarray(gC), spec.noise_max, slip_max,
                           design.settings.weight_bound, w_slice)
        out[target] = (U, C0)
    return st, P, out


def _reached(target: str, m: MetricsResult) -> np.ndarray:
    """Per run, the largest value over the run of what the target pushes up."""
    if target == "position":
        return m.distance_max
    return m.e_max[:, 0 if target.startswith("e_v") else 1]


def worst_case_search(design, runs: int = 256, horizon: int = 200, iterations: int = 2,
                      seed: int = 0, n_threads: int = 2) -> WorstCaseResult:
    """The search of the module docstring.

    Parameters
    ----------
    design : GainDesign
    runs : int
        Base runs (>= 1): :func:`~.montecarlo.extreme_scenarios` ``0 .. runs - 1`` (every
        parameter vertex at both friction ends is ``2 V`` of them, ``V`` the vertices).
    horizon : int
        Samples of each run, in [2, the extreme runs' samples].
    iterations : int
        Linearizations per run and target (>= 1).
    seed : int
        Seed of the extreme runs' switch-on times.
    n_threads : int
        Threads of the batched gradients (>= 1).

    Returns
    -------
    WorstCaseResult

    Raises
    ------
    ValueError
        If an argument is outside its range.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> from rbfanalysis.validation.adversary import worst_case_search
    >>> design = rbf.synthesize()
    >>> found = worst_case_search(design, runs=4, horizon=50, iterations=1)
    >>> found.runs, found.holds, found.worst["position"] <= design.certificate.position_bound
    (20, True, True)
    """
    runs = integer("runs", runs, 1)
    iterations = integer("iterations", iterations, 1)
    n_threads = integer("n_threads", n_threads, 1)
    horizon = integer("horizon", horizon, 2)
    scenarios = extreme_scenarios(design, range(runs), seed)
    if horizon > scenarios[0].n_steps:
        raise ValueError(f"horizon must be in [2, {scenarios[0].n_steps}] (the extreme runs' "
                         f"samples); got {horizon}")
    groups = {}
    for s in scenarios:
        groups.setdefault(s.structure, []).append(s)
    per_check = {name: 0 for name in CHECKS}
    total, worst, best = 0, {}, {}
    for group in groups.values():
        st, P, found = _search_group(design, group, horizon, iterations, n_threads)
        B = len(group)
        run = compiled.run_function(st, horizon, "metrics")
        run = run.map(B, "thread", n_threads) if B > 1 else run
        w = carry_layout(st).slices["W"]
        for target, (U, C0) in found.items():
            C = np.asarray(run(C0, np.hstack(list(U)), P), dtype=float).reshape(-1, B)
            m = MetricsResult.from_carries(C, st, design.spec.robot.T0, 0.0, 0)
            v = violations(design, m)
            for name in CHECKS:
                per_check[name] += int(np.count_nonzero(v[name]))
            total += int(np.count_nonzero(any_violation(design, m)))
            worst = merge_worst(worst, worst_of(m))
            value = _reached(target, m)
            i = int(np.nanargmax(value))
            if target not in best or value[i] > best[target].value:
                best[target] = WorstRun(target, float(value[i]), group[i],
                                        U[i, _NOISE.start:_NOISE.start + 2].T.copy(),
                                        U[i, _SLIP].T.copy(), C0[w, i].reshape(-1, 2).copy())
    return WorstCaseResult(runs * len(TARGETS), horizon, iterations, per_check, total, worst,
                           best)
