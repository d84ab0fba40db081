"""The Monte Carlo of a design's certificate: scenarios drawn from the covered set, the runs held
to every certified bound from the start, and the statistics of the count.

Each run ``i`` of a campaign ``seed`` draws its parameters from its own stream
(:func:`rbfanalysis.simulation.streams.parameter_generator` of ``(seed, i)``), its noise, slip
and network from the streams of its key ``(seed, i)`` (so any chunk of runs is reproducible
alone, and no two runs, campaigns or purposes share a stream): a payload uniform in
``payload_range``, each theta_i off by a uniform relative error within ``theta_rel_error``, each
friction coefficient uniform between 0 and the spec's, a slip ratio uniform between 0 and the
spec's (the random slip at the spec's level, bounded), a command delay uniform in ``0 ..
delay_steps``, the compensator's switch-on time uniform in ``[0, T_ON_MAX]``, a heading within
:data:`START_HEADING` of the reference's direction; the run starts in the proofs' initial set
(:func:`initial_state`: on the reference, at the velocities (7) commands there); position noise
at the spec's level, bounded. A spec with a reference class (``references``) gives each run its
own reference from its ``"reference"`` stream
(:func:`rbfanalysis.validation.references.draw_reference`: a circle, a figure-eight or a line
inside the class); without one every run follows the spec's circle. Beside these
random runs, :func:`extreme_scenarios` makes the runs
a careful reviewer tries first: every vertex of the parameter box at both payload ends, friction
at 0 and at its maximum, the slip ratio at its maximum, and position noise at its bound at every
sample with random signs (bang-bang). The run lasts :data:`DURATION` and from
:data:`SETTLE_TIME` (the start) on it must stay within every certified bound:

``position``
    ``||r_ref - r|| <= R`` (the certified position bound);
``velocity``
    ``|v_c - v| <= E_v``, ``|w_c - w| <= E_w`` (the certified velocity bounds);
``weights``
    ``||w_ch|| <= W_ch`` (the projection: the proofs' hypothesis ``|v_N| <= W sqrt(M)``);
``premise``
    the proofs' premise: ``|v|``, ``|omega|`` within its bounds, and no saturation (which the
    certificate may have had to assume, :attr:`rbfanalysis.Certificate.assumptions`);
``diverged``
    the run left the sane range.

A run violates the certificate if any of them fails; the check holds only with none. With k
violations in N runs the 95 % upper bound on the violation probability is Clopper-Pearson's
(:func:`~rbfanalysis.validation.violation_upper_bound`); for the extreme runs, which are not a
random sample, only the count is stated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import integer
from .._distributed import map_chunks
from ..control.compensator import UPDATE_LAWS
from ..model.disturbances import Noise, Payload, Slip, payload_theta
from ..model.plant import Friction
from ..simulation.coverage import start_on
from ..simulation.metrics import MetricsResult, simulate_metrics
from ..simulation.streams import parameter_generator, stream_key
from .references import draw_reference, extreme_references

__all__ = ["SETTLE_TIME", "DURATION", "T_ON_MAX", "START_HEADING", "CHECKS",
           "extreme_scenarios", "SCENARIO_KINDS", "CONFIDENCE", "MonteCarloResult",
           "monte_carlo_scenarios", "violations", "any_violation",
           "violation_upper_bound", "monte_carlo"]

SETTLE_TIME = 0.0
"""Time from which the runs are held to the certified bounds, s: from the start (the runs start
in the proofs' invariant ellipsoids: on the reference, at the velocity (7) commands there)."""
DURATION = 150.0
"""Length of each run, s."""
T_ON_MAX = 60.0
"""Latest switch-on time of the compensator drawn, s."""
START_HEADING = 0.3
"""Largest start heading error from the reference's direction, rad."""
CHECKS = ("position", "velocity_v", "velocity_w", "weights_v", "weights_w", "premise",
          "diverged")
"""The bounds each run is held to (see the module docstring), per channel where they are."""
CONFIDENCE = 0.95
"""Confidence of the upper bound on the violation probability."""
BOUND_TOL = 1e-9
"""Relative slack on each bound (round-off of the bound's own evaluation): a run, or a worst case
of :func:`rbfanalysis.validate`, at most this far above a bound still meets it."""


def monte_carlo_scenarios(design, indices, seed: int = 0, update_law: str | None = None):
    """The scenarios of runs ``indices`` of the Monte Carlo of ``design`` (see the module
    docstring).

    Parameters
    ----------
    design : GainDesign
    indices : iterable of int
        Run numbers, in [0, 2^32) (run i's streams are keyed by ``(seed, i)``).
    seed : int
        Seed of the campaign, in [0, 2^32).
    update_law : str, optional
        Another learning law for the same draws (``"gradient"`` shows what the bounds need).

    Returns
    -------
    list of Scenario
        One per index, in order; each with ``seed = seed`` and ``run = i`` (the key of its
        noise, slip and network streams).

    Raises
    ------
    ValueError
        If ``seed`` is not an integer in [0, 2^32), or ``update_law`` is not one of
        :data:`rbfanalysis.control.UPDATE_LAWS`.
    """
    seed = stream_key(seed)[0]
    spec = design.spec
    lo, hi = spec.payload_range
    fmax = np.asarray(spec.friction.as_tuple())
    # what every run shares, made once: the design's scenario, the reference's start, the noise
    base = design.scenario(duration=DURATION)
    if update_law:
        base = base.replace(update_law=update_law)
    base = base.replace(covered=None)  # drawn inside by construction; violations are counted
    out = []
    for i in indices:
        rng = parameter_generator(seed, int(i))
        mass = float(rng.uniform(lo, hi))
        dist = spec.disturbances(
            payload=Payload(mass=mass) if mass > 0 else None,
            param_error=tuple(rng.uniform(-spec.theta_rel_error, spec.theta_rel_error, 6)),
            friction=Friction(*(rng.uniform(0.0, 1.0, 4) * fmax)),
            slip=Slip(float(rng.uniform(0.0, spec.slip.ratio)), spec.slip.std_longitudinal,
                      spec.slip.std_lateral),
            delay=int(rng.integers(0, spec.delay_steps + 1)))
        t_on = float(rng.uniform(0.0, T_ON_MAX))
        traj = base.trajectory if spec.references is None else draw_reference(
            spec, parameter_generator(seed, int(i), "reference"), base.n_steps)
        x0 = start_on(traj, base.robot, rng.uniform(-START_HEADING, START_HEADING))
        out.append(base.replace(disturbances=dist, seed=seed, run=int(i), t_on=t_on,
                                initial_state=x0, trajectory=traj))
    return out


def extreme_scenarios(design, indices, seed: int = 0, update_law: str | None = None):
    """The extreme runs of the module docstring, numbered: run ``i`` takes the parameter vertex
    ``i mod V`` (``V`` = :meth:`rbfanalysis.DesignSpec.uncertainty_points`), friction at 0 or
    at its maximum by ``(i // V) mod 2``, the delay ``(i // 2V) mod (delay_steps + 1)``, the
    reference ``(i // 2V (delay_steps + 1)) mod n`` of the spec's circle, or of the ``n``
    corners of its reference class
    (:func:`rbfanalysis.validation.references.extreme_references`), and bang-bang noise and a
    switch-on time from run ``i``'s streams of ``(seed, i)``
    (:mod:`rbfanalysis.simulation.streams`).

    Parameters
    ----------
    design : GainDesign
    indices : iterable of int
        Run numbers (>= 0).
    seed : int
        Seed of the noise signs and switch-on times, in [0, 2^32).
    update_law : str, optional
        Another learning law for the same runs.

    Returns
    -------
    list of Scenario

    Raises
    ------
    ValueError
        If ``seed`` is not an integer in [0, 2^32).
    """
    seed = stream_key(seed)[0]
    spec = design.spec
    base = design.scenario(duration=DURATION)
    if update_law:
        base = base.replace(update_law=update_law)
    base = base.replace(covered=None)
    points = spec.uncertainty_points()
    th0 = np.asarray(spec.robot.theta, dtype=float)
    fmax = spec.friction.as_tuple()
    refs = ([base.trajectory] if spec.references is None
            else extreme_references(spec, base.n_steps, base.trajectory))
    # every sample at the bound: a standard deviation far above it, clipped there
    huge = 1e6
    noise = Noise(position=spec.noise_max * huge, bound=1 / huge) if spec.noise_max > 0 else None
    out = []
    for i in indices:
        i = int(i)
        mass, theta = points[i % len(points)]
        loaded = payload_theta(th0, Payload(mass=mass)) if mass > 0 else th0
        fric = Friction(*fmax) if (i // len(points)) % 2 else Friction(0.0, 0.0, 0.0, 0.0)
        delay = (i // (2 * len(points))) % (spec.delay_steps + 1)
        rng = parameter_generator(seed, i)
        dist = spec.disturbances(
            payload=Payload(mass=mass) if mass > 0 else None,
            param_error=tuple(float(x) for x in theta / loaded - 1), friction=fric,
            slip=Slip(spec.slip.ratio, spec.slip.std_longitudinal, spec.slip.std_lateral),
            delay=delay, noise=noise)
        traj = refs[(i // (2 * len(points) * (spec.delay_steps + 1))) % len(refs)]
        x0 = start_on(traj, base.robot)
        out.append(base.replace(disturbances=dist, seed=seed, run=i, trajectory=traj,
                                t_on=float(rng.uniform(0, T_ON_MAX)), initial_state=x0))
    return out


SCENARIO_KINDS = {"random": monte_carlo_scenarios, "extreme": extreme_scenarios}
"""The Monte Carlo's two families of runs, by name."""


def violations(design, metrics: MetricsResult) -> dict[str, np.ndarray]:
    """Per run and per check of :data:`CHECKS`: True where the run violates it (NaN violates).

    Each bound is allowed a relative slack of ``BOUND_TOL`` (1e-9, the bound's round-off).

    Parameters
    ----------
    design : GainDesign
        The certified bounds (``design.certificate``), the weight bound and the premise
        (``design.spec``).
    metrics : MetricsResult
        The runs' metrics, from :func:`rbfanalysis.simulate_metrics` with ``metrics_from =``
        :data:`SETTLE_TIME`.

    Returns
    -------
    dict of str to ndarray of bool, shape (B,)
        One entry per name of :data:`CHECKS`, one element per run.
    """
    cert = design.certificate
    tol = 1 + BOUND_TOL
    W = np.asarray(design.settings.weight_bound)
    pm = cert.premise
    with np.errstate(invalid="ignore"):
        out = {"position": ~(metrics.distance_max <= cert.position_bound * tol)}
        for name, values, bound in (("velocity", metrics.e_max, cert.velocity_bound),
                                    ("weights", metrics.weights_max, W)):
            for ch, sfx in enumerate(("v", "w")):
                out[f"{name}_{sfx}"] = ~(values[:, ch] <= bound[ch] * tol)
        premise = metrics.saturated_fraction > 0
        if pm is not None:
            premise = premise | (np.max(np.abs(metrics.v_range), axis=1) > pm.V * tol) | (
                np.max(np.abs(metrics.w_range), axis=1) > pm.W * tol)
        out.update({"premise": premise, "diverged": metrics.diverged})
    return out


def any_violation(design, metrics: MetricsResult) -> np.ndarray:
    """Per run: True where the run violates any check of :data:`CHECKS`.

    Parameters
    ----------
    design : GainDesign
    metrics : MetricsResult
        As for :func:`violations`.

    Returns
    -------
    ndarray of bool, shape (B,)
    """
    return _any_check(violations(design, metrics))


def _any_check(checks: dict) -> np.ndarray:
    """Runs that fail any of the checks (a dict of boolean arrays of one length)."""
    return np.any(np.column_stack(list(checks.values())), axis=1)


def violation_upper_bound(violations: int, runs: int, confidence: float = CONFIDENCE) -> float:
    """The one-sided Clopper-Pearson upper bound on a probability after ``violations`` in ``runs``.

    ``1 - (1 - confidence)^(1/runs)`` with no violation, about 3/runs at 95 %; otherwise the
    ``confidence`` quantile of the Beta(violations + 1, runs - violations) distribution.

    Parameters
    ----------
    violations : int
        Violating runs, in [0, runs].
    runs : int
        Independent runs, >= 1.
    confidence : float
        One-sided confidence level, in (0, 1).

    Returns
    -------
    float
        The upper bound, in (0, 1]; 1.0 when every run violates.

    Raises
    ------
    ValueError
        If ``runs`` or ``violations`` is not an integer in its range, or ``confidence`` is not in
        (0, 1).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> bound = rbf.validation.violation_upper_bound(0, 100)
    >>> round(bound, 5), abs(bound - (1 - 0.05 ** (1 / 100))) < 1e-12
    (0.02951, True)
    >>> round(rbf.validation.violation_upper_bound(0, 300_000), 7)   # about 3 / N
    1e-05
    """
    runs = integer("runs", runs, 1)
    k = integer("violations", violations, 0)
    if k > runs:
        raise ValueError(f"violations must be in [0, runs = {runs}]; got {k}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1); got {confidence!r}")
    if k == runs:
        return 1.0
    if k == 0:
        return float(1.0 - (1.0 - confidence) ** (1.0 / runs))
    from scipy import stats  # here: importing it costs half of the package's import time
    return float(stats.beta.ppf(confidence, k + 1, runs - k))


@dataclass(frozen=True, eq=False)
class MonteCarloResult:
    """The Monte Carlo of a design: counts per check, the worst margins, the statistics.

    Attributes
    ----------
    runs : int
        Number of runs.
    violations : int
        Runs that violate any check.
    per_check : dict
        Runs violating each check of :data:`CHECKS`.
    violation_probability_upper : float
        The 95 % Clopper-Pearson upper bound on the probability that a run of the covered set
        violates the certificate.
    worst : dict
        The largest simulated value of each bounded quantity over the runs (per channel where
        the bound is; the velocity ranges' extremes).
    update_law : str
        The learning law of the runs.
    seed : int
        Seed of the campaign's draws.
    """

    runs: int
    violations: int
    per_check: dict
    violation_probability_upper: float
    worst: dict
    update_law: str
    seed: int

    @property
    def holds(self) -> bool:
        """True when no run violates the certificate."""
        return self.violations == 0

    def to_dict(self) -> dict:
        """JSON-ready (``runs``, ``violations``, ``violation_probability_upper``, ...).

        Returns
        -------
        dict
            The fields by name (``runs``, ``violations``, ``violation_probability_upper``,
            ``per_check``, ``worst``, ``update_law``, ``seed``), ``confidence``
            (:data:`CONFIDENCE`) and ``holds``.
        """
        return {"runs": self.runs, "violations": self.violations,
                "violation_probability_upper": self.violation_probability_upper,
                "confidence": CONFIDENCE, "per_check": dict(self.per_check),
                "worst": dict(self.worst), "update_law": self.update_law, "seed": self.seed,
                "holds": self.holds}


def worst_of(m: MetricsResult) -> dict:
    """The largest simulated value of each bounded quantity over the runs that did not diverge
    (per channel where the bound is)."""
    ok = ~m.diverged
    if not ok.any():
        return {}
    per = (lambda a: [float(x) for x in np.max(a[ok], axis=0)])
    return {"position": float(np.max(m.distance_max[ok])), "velocity": per(m.e_max),
            "hypothesis": per(m.nu_max), "weights": per(m.weights_max),
            "target_accel": per(m.target_accel_max), "accel": per(m.accel_max),
            "v_range": [float(np.min(m.v_range[ok, 0])), float(np.max(m.v_range[ok, 1]))],
            "w_range": [float(np.min(m.w_range[ok, 0])), float(np.max(m.w_range[ok, 1]))],
            "saturated_fraction": float(np.max(m.saturated_fraction[ok])),
            "v_ref_std": per(m.v_ref_std)}


def merge_worst(a: dict, b: dict) -> dict:
    """The larger of two worst-value dicts, entry by entry (ranges: the wider)."""
    out = dict(a)
    for key, value in b.items():
        if key not in out:
            out[key] = value
        elif key in ("v_range", "w_range"):
            out[key] = [min(out[key][0], value[0]), max(out[key][1], value[1])]
        elif isinstance(value, list):
            out[key] = [max(x, y) for x, y in zip(out[key], value)]
        else:
            out[key] = max(out[key], value)
    return out


def _chunk_checks(task) -> tuple[dict, int, dict]:
    """Runs ``start .. stop - 1`` of a Monte Carlo (here or on a worker): the violations per
    check, the runs violating any, and the worst values."""
    design, start, stop, seed, update_law, n_threads, compile, kind = task
    # the delays differ between runs: simulate_metrics runs each structure as its own batch
    make = SCENARIO_KINDS[kind]
    m = simulate_metrics(make(design, range(start, stop), seed, update_law),
                         metrics_from=SETTLE_TIME, n_threads=n_threads, compile=compile)
    v = violations(design, m)
    return ({name: int(np.count_nonzero(v[name])) for name in CHECKS},
            int(np.count_nonzero(_any_check(v))), worst_of(m))


def monte_carlo(design, runs: int = 10000, seed: int = 0, update_law: str | None = None,
                chunk: int = 1000, n_threads: int = 2, compile: bool = True,
                progress=None, client=None, kind: str = "random") -> MonteCarloResult:
    """Run the Monte Carlo of ``design`` in chunks (bounded memory; compiled kernel).

    Parameters
    ----------
    design : GainDesign
    runs : int
        Number of runs (>= 1).
    seed : int
        Seed of the draws (>= 0).
    update_law : str, optional
        Run the same draws with another learning law.
    chunk : int
        Runs per batch (>= 1); each delay value is a separate batch inside a chunk.
    n_threads : int
        Threads of the batch.
    compile : bool
        Compiled C (default) or the CasADi VM.
    progress : callable, optional
        Called with the number of runs done after each chunk.
    client : distributed.Client or str, optional
        Run the chunks on a Dask cluster, one task each, the scenarios made on the workers (the
        same numbers as in-process on workers of one instruction set). For campaigns beyond
        memory or time of one call, :func:`rbfanalysis.campaign` (resumable).
    kind : str
        ``"random"`` (draws from the covered set) or ``"extreme"`` (:func:`extreme_scenarios`).

    Returns
    -------
    MonteCarloResult
        The counts per check and in all, the worst values and the upper bound on the violation
        probability (a violating run is counted, not raised).

    Raises
    ------
    ValueError
        If ``runs``, ``chunk`` or ``seed`` is not an integer in its range, ``update_law`` is
        not one of :data:`rbfanalysis.control.UPDATE_LAWS`, or ``kind`` not a family of runs.
    """
    runs = integer("runs", runs, 1)
    chunk = integer("chunk", chunk, 1)
    seed, _ = stream_key(seed, runs - 1)
    if update_law is not None and update_law not in UPDATE_LAWS:
        raise ValueError(f"update_law must be one of {UPDATE_LAWS}; got {update_law!r}")
    if kind not in SCENARIO_KINDS:
        raise ValueError(f"kind must be one of {tuple(SCENARIO_KINDS)}; got {kind!r}")
    tasks = [(design, start, min(runs, start + chunk), seed, update_law, n_threads, compile,
              kind) for start in range(0, runs, chunk)]
    results = map_chunks(_chunk_checks, tasks, client, name="rbf-monte-carlo",
                         on_progress=progress, sizes=[stop - start for _, start, stop, *_ in tasks])
    counts = {name: sum(r[0][name] for r in results) for name in CHECKS}
    worst: dict = {}
    for _, _, w in results:  # merged in the order of the runs, wherever they ran
        worst = merge_worst(worst, w)
    any_count = sum(r[1] for r in results)
    return MonteCarloResult(runs, any_count, counts, violation_upper_bound(any_count, runs),
                            worst, update_law or design.settings.update_law, seed)
