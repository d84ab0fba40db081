"""Closed-loop simulation: one run or a batch of scenarios, with metrics.

The loop per sample is :func:`rbfanalysis._loop.loop_step` (Fig. 2 of the paper: measure, the
controller stack of :mod:`rbfanalysis.controllers`, saturation, command delay, the plant of
:mod:`rbfanalysis.plant` with the disturbances of :mod:`rbfanalysis.disturbances`). It is traced
once into a ``casadi.Function``; a run is its ``fold`` over the samples (in windows of
:data:`TIME_CHUNK`), a batch a ``map`` of that over scenarios in CasADi's virtual machine, or the
batch kernel compiled from the step's instruction list (:mod:`rbfanalysis._soa`), in-process or
on a Dask cluster in chunks (:mod:`rbfanalysis._batch`).
``backend="numpy"`` runs the same step in a Python loop on floats (the reference for the tests).
The scenario and its TOML form are in :mod:`rbfanalysis.scenario`.

Three kinds of result: :class:`SimulationResult` (every signal of one run), :class:`BatchSummary`
(three series per scenario) and :class:`BatchMetrics` (metrics accumulated during the run: no
series at all, so memory does not grow with the number of samples).

A run that diverges (a non-finite value, or a state beyond :data:`STATE_BOUND`) raises
:class:`DivergenceError` naming the step and the reason; it never returns numbers. In
:class:`BatchMetrics` a diverged run is flagged (``first_bad``) and its metrics are not used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _batch, _compiled
from ._compiled import CompileWarning
from ._kernels import NUMPY
from ._layout import ACCUMULATORS, OUTPUTS, carry_layout, controller_state_layout
from ._loop import STATE_BOUND, loop_step, unpack_controller
from .scenario import Scenario

__all__ = [
    "STATE_BOUND",
    "DivergenceError",
    "CompileWarning",
    "SimulationResult",
    "BatchSummary",
    "BatchMetrics",
    "simulate",
    "simulate_batch",
    "simulate_metrics",
]

TIME_CHUNK = 2500
"""Samples per CasADi call of a single run (:func:`simulate`): memory per window, not per run."""

WINDOW_TOL = 1e-9
"""Tolerance, s, of a statistics window's ends against the sample times."""


class DivergenceError(RuntimeError):
    """A simulation left the sane range; the message names the step and the reason."""


@dataclass(frozen=True)
class SimulationResult:
    """Time series and metrics of one run (arrays have one row per sample k = 0..N-1).

    Attributes
    ----------
    scenario : Scenario
        The inputs that made the result.
    t : ndarray (N,)
        Time k T0, s.
    state : ndarray (N, 5)
        True ``[r_x, r_y, psi, v, w]`` at k.
    r_ref : ndarray (N, 2)
        Reference at k, m.
    v_c, v_c_next, v_d, v_N : ndarray (N, 2)
        Kinematic command (7), its prediction at k+1, inverse-dynamics command (17), compensator
        output (21).
    v_ref : ndarray (N, 2)
        Controller output before saturation; ``command`` after it (what the robot receives,
        before any delay).
    e : ndarray (N, 2)
        Velocity error ``v_c - v`` (measured), eq. (32).
    r_tilde : ndarray (N, 2)
        Position error ``r_ref - r`` (true), m; ``distance`` its norm.
    weights_norm : ndarray (N,)
        Frobenius norm of the weights after the update at k.
    adapted, saturated : ndarray (N,)
        1 where the network adapted; the number of saturated channels.
    final_state : ndarray (5,)
        State at k = N.
    weights, centres : ndarray
        The network at the end.
    """

    scenario: Scenario
    t: np.ndarray
    state: np.ndarray
    r_ref: np.ndarray
    v_c: np.ndarray
    v_c_next: np.ndarray
    e: np.ndarray
    v_d: np.ndarray
    v_N: np.ndarray
    v_ref: np.ndarray
    command: np.ndarray
    adapted: np.ndarray
    saturated: np.ndarray
    weights_norm: np.ndarray
    r_tilde: np.ndarray
    distance: np.ndarray
    final_state: np.ndarray
    weights: np.ndarray
    centres: np.ndarray

    def _mask(self, window):
        if window is None:
            return np.ones(self.t.shape, dtype=bool)
        t0, t1 = (float(w) for w in window)
        mask = (self.t >= t0 - WINDOW_TOL) & (self.t < t1 - WINDOW_TOL)
        if not mask.any():
            raise ValueError(f"window {window!r} contains no samples of a run of "
                             f"{self.scenario.duration} s")
        return mask

    def distance_stats(self, window=None) -> dict:
        """Distance error ``||r_ref - r||`` over ``window = (t_start, t_end)`` s: mean, rms and
        max (m).

        Examples
        --------
        >>> import rbfanalysis as rbf
        >>> res = rbf.simulate(rbf.Scenario(controller="inverse_dynamics", duration=5.0,
        ...                    initial_state=(0.0, 0.75, 0.0, 0.0, 0.0)))
        >>> res.distance_stats((1.0, 5.0))["max"] < 0.01
        True
        """
        d = self.distance[self._mask(window)]
        return {"mean": float(d.mean()), "rms": float(np.sqrt(np.mean(d * d))),
                "max": float(d.max())}

    def metrics(self, window=None) -> dict:
        """Distance statistics, IAE (m s), control effort (sum of ||command||^2 T0), saturation
        count (samples with a saturated channel) and the largest weight norm, over ``window``."""
        m = self._mask(window)
        T0 = self.scenario.robot.T0
        out = {"distance": self.distance_stats(window)}
        out["iae"] = float(np.sum(self.distance[m]) * T0)
        out["control_effort"] = float(np.sum(self.command[m] ** 2) * T0)
        out["saturation_count"] = int(np.count_nonzero(self.saturated[m]))
        out["weights_norm_max"] = float(np.max(self.weights_norm[m]))
        return out

    def columns(self) -> dict:
        """The time series as named 1-D columns (for CSV)."""
        cols = {"t": self.t}
        for i, n in enumerate(("r_x", "r_y", "psi", "v", "w")):
            cols[n] = self.state[:, i]
        for name in ("r_ref", "v_c", "v_c_next", "v_d", "v_N", "v_ref", "command", "e",
                     "r_tilde"):
            arr = getattr(self, name)
            sfx = ("x", "y") if name in ("r_ref", "r_tilde") else ("v", "w")
            for i in range(2):
                cols[f"{name}_{sfx[i]}"] = arr[:, i]
        for name in ("distance", "weights_norm", "adapted", "saturated"):
            cols[name] = getattr(self, name)
        return cols

    def to_csv(self) -> str:
        """The time series as CSV text with a header row."""
        cols = self.columns()
        data = np.column_stack(list(cols.values()))
        lines = [",".join(cols)]
        lines += [",".join(f"{v:.10g}" for v in row) for row in data]
        return "\n".join(lines) + "\n"


def _check_divergence(scenario, Y):
    """Raise DivergenceError at the first bad sample of a full result."""
    sl = OUTPUTS.slices
    x = Y[:, sl["state"]]
    checks = [
        ("a non-finite value", ~np.all(np.isfinite(Y), axis=1)),
        (f"the position beyond {STATE_BOUND['position']:g} m",
         np.any(np.abs(x[:, :2]) > STATE_BOUND["position"], axis=1)),
        (f"|v| beyond {STATE_BOUND['v']:g} m/s", np.abs(x[:, 3]) > STATE_BOUND["v"]),
        (f"|w| beyond {STATE_BOUND['w']:g} rad/s", np.abs(x[:, 4]) > STATE_BOUND["w"]),
        (f"a command beyond {STATE_BOUND['command']:g}",
         np.any(np.abs(Y[:, sl["v_ref"]]) > STATE_BOUND["command"], axis=1)),
        (f"the weight norm beyond {STATE_BOUND['weights']:g}",
         Y[:, sl["weights_norm"]][:, 0] > STATE_BOUND["weights"]),
    ]
    first = None
    for reason, bad in checks:
        idx = np.flatnonzero(bad)
        if idx.size and (first is None or idx[0] < first[0]):
            first = (int(idx[0]), reason)
    if first is not None:
        k, reason = first
        raise DivergenceError(
            f"simulation diverged at step {k} (t = {k * scenario.robot.T0:.1f} s): {reason} "
            f"(controller={scenario.controller!r}, update_law={scenario.update_law!r})")


def _network(scenario, carry_final):
    """Final weights and centres from the final carry."""
    st = scenario.structure
    parts = carry_layout(st).unpack(list(carry_final))
    cs = unpack_controller({n: parts[n] for n in controller_state_layout(st).names}, st)
    return np.array(cs["W"], dtype=float), np.array(cs["C"], dtype=float)


def _result(scenario, Y, carry_final):
    _check_divergence(scenario, Y)
    sl = OUTPUTS.slices
    N = scenario.n_steps
    series = {name: Y[:, sl[name]].copy() for name in OUTPUTS.names}
    for name in ("adapted", "saturated", "weights_norm", "distance"):
        series[name] = series[name][:, 0]
    W, C = _network(scenario, carry_final)
    return SimulationResult(
        scenario=scenario, t=np.arange(N) * scenario.robot.T0,
        r_ref=scenario.trajectory.samples(N, scenario.robot.T0)[:N],
        final_state=np.array(carry_final[:5], dtype=float), weights=W, centres=C, **series)


def simulate(scenario: Scenario, backend: str = "casadi") -> SimulationResult:
    """Run one scenario.

    Parameters
    ----------
    scenario : Scenario
        What to run.
    backend : str
        ``"casadi"`` (default: the ``fold`` in CasADi's virtual machine) or ``"numpy"`` (the
        same step in a Python loop on floats; slow, for checks).

    Returns
    -------
    SimulationResult

    Raises
    ------
    DivergenceError
        If the run diverges (the message names the step and why).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> sc = rbf.Scenario(controller="inverse_dynamics", duration=10.0,
    ...                   initial_state=(0.0, 0.75, 0.0, 0.0, 0.0))
    >>> res = rbf.simulate(sc)
    >>> res.state.shape
    (100, 5)
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario; got {type(scenario).__name__}")
    if backend not in ("casadi", "numpy"):
        raise ValueError(f"backend must be 'casadi' or 'numpy'; got {backend!r}")
    st = scenario.structure
    U, p, c0 = scenario.inputs(), scenario.parameters(), scenario.initial_carry()
    if backend == "casadi":
        # in windows of TIME_CHUNK samples: the fold's work memory grows with its length (it
        # keeps every carry), the window's does not; the same steps in the same order
        N = scenario.n_steps
        Y = np.empty((N, OUTPUTS.size))
        carry = c0
        for k0 in range(0, N, TIME_CHUNK):
            k1 = min(N, k0 + TIME_CHUNK)
            F = _compiled.run_function(st, k1 - k0, "full")
            C, Yk = F(carry, U[k0:k1].T, p)
            carry = np.asarray(C)[:, 0]
            Y[k0:k1] = np.asarray(Yk).T
        return _result(scenario, Y, carry)
    carry, p_list, rows = list(c0), list(p), []
    with np.errstate(all="ignore"):
        for u in U:
            carry, y = loop_step(NUMPY, carry, list(u), p_list, st, "full")
            carry = [float(c) for c in carry]
            rows.append([float(v) for v in y])
    return _result(scenario, np.array(rows), np.array(carry))


@dataclass(frozen=True)
class BatchSummary:
    """The lean result of :func:`simulate_batch` with ``lean=True``: a few series per scenario.

    Attributes
    ----------
    scenarios : tuple of Scenario
    t : ndarray (N,)
        Time, s.
    distance : ndarray (B, N)
        Distance error ``||r_ref - r||``, m.
    weights_norm : ndarray (B, N)
        Norm of the compensator weights.
    saturated : ndarray (B, N)
        Number of saturated command channels.
    final_state : ndarray (B, 5)
    """

    scenarios: tuple
    t: np.ndarray
    distance: np.ndarray
    weights_norm: np.ndarray
    saturated: np.ndarray
    final_state: np.ndarray

    def distance_stats(self, window=None) -> dict:
        """Per-scenario mean, rms, max of the distance error over ``window`` (arrays of B)."""
        if window is None:
            mask = np.ones(self.t.shape, dtype=bool)
        else:
            mask = (self.t >= window[0] - WINDOW_TOL) & (self.t < window[1] - WINDOW_TOL)
            if not mask.any():
                raise ValueError(f"window {window!r} contains no samples")
        d = self.distance[:, mask]
        return {"mean": d.mean(axis=1), "rms": np.sqrt(np.mean(d * d, axis=1)),
                "max": d.max(axis=1)}


def _lean_check(scenario, Y):
    bad = ~np.all(np.isfinite(Y), axis=1) | (Y[:, 0] > STATE_BOUND["position"]) \
        | (Y[:, 1] > STATE_BOUND["weights"])
    idx = np.flatnonzero(bad)
    if idx.size:
        k = int(idx[0])
        raise DivergenceError(f"simulation diverged at step {k} (t = {k * scenario.robot.T0:.1f} "
                              f"s): a non-finite value, the distance error beyond "
                              f"{STATE_BOUND['position']:g} m or the weight norm beyond "
                              f"{STATE_BOUND['weights']:g} (seed={scenario.seed})")


def simulate_batch(scenarios, n_threads: int = 2, lean: bool = False, compile: bool = False,
                   cache_dir=None, client=None, chunk: int = 1000):
    """Run many scenarios at once.

    All scenarios must share the structure (number of neurons M, t_a, t_b, delay, fidelity,
    substeps) and the number of samples; numeric settings (gains, disturbances, controller kind,
    learning law, seed, ...) may differ. Gives the same numbers as :func:`simulate` one by one.

    Parameters
    ----------
    scenarios : iterable of Scenario
        The runs.
    n_threads : int
        Threads of the run (of the CasADi ``map`` in the VM, of the batch kernel compiled).
    lean : bool
        Return a :class:`BatchSummary` (distance, weight norm, saturation only) instead of full
        results.
    compile : bool
        Run the batch kernel (:mod:`rbfanalysis._soa`): C written from the instruction list of
        the traced step, scenarios side by side in SIMD vectors, compiled once by the system
        ``gcc`` (a few seconds; ``-ffp-contract=off``, no fast-math) and kept in ``cache_dir``
        under the hash of its source. Its sin, cos, exp and tanh come from glibc's vector math
        library, so its numbers differ from the VM's by round-off (below 1e-9 on the paper's
        experiment; see ``tests/test_soa.py``). Without gcc, or when the build fails, the batch
        runs in the VM with a :class:`CompileWarning`.
    cache_dir : path, optional
        Where compiled libraries are kept (default ``$RBFANALYSIS_CACHE``, else
        ``$XDG_CACHE_HOME/rbfanalysis``, else ``~/.cache/rbfanalysis``).
    client : distributed.Client or str, optional
        Run on a Dask cluster (a client, or a scheduler address) in chunks of ``chunk``
        scenarios, each worker with its own kernel (built once per worker); the numbers are the
        same as in-process. None (default): in-process.
    chunk : int
        Scenarios per task on a cluster (>= 1).

    Returns
    -------
    list of SimulationResult, or BatchSummary when ``lean``

    Raises
    ------
    DivergenceError
        If a run diverges.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> base = rbf.Scenario(controller="inverse_dynamics", duration=5.0)
    >>> runs = rbf.simulate_batch([base, base.replace(seed=1)])
    >>> len(runs)
    2
    """
    scenarios, st, N = _batch.check_batch(scenarios)
    outputs = "lean" if lean else "full"
    C, Y = _batch.run_distributed(scenarios, outputs, max(1, int(n_threads)), compile, cache_dir, 0,
                            client, chunk)
    if lean:
        for j, s in enumerate(scenarios):
            _lean_check(s, Y[:, j, :].T)
        return BatchSummary(scenarios=tuple(scenarios), t=np.arange(N) * scenarios[0].robot.T0,
                            distance=Y[0], weights_norm=Y[1], saturated=Y[2],
                            final_state=C[:5].T.copy())
    return [_result(s, Y[:, j, :].T, C[:, j]) for j, s in enumerate(scenarios)]


@dataclass(frozen=True, eq=False)
class BatchMetrics:
    """Metrics of a batch accumulated during the runs, from ``metrics_from`` on (one row per
    scenario; no time series is kept).

    Attributes
    ----------
    n_runs : int
    metrics_from : float
        Start of the accumulation, s.
    n_samples : int
        Samples accumulated per run.
    T0 : float
        Sample time, s.
    distance_max : ndarray (B,)
        Largest distance error ``||r_ref - r||``, m.
    iae, itae, ise, itse : ndarray (B,)
        Integral indices of the distance error (``sum d T0``, ``sum t d T0``, ``sum d^2 T0``,
        ``sum t d^2 T0``, t from ``metrics_from``): m s, m s^2, m^2 s, m^2 s^2.
    e_max : ndarray (B, 2)
        Largest true velocity error ``|v_c - v|`` per channel (m/s, rad/s).
    nu_max : ndarray (B, 2)
        Largest model error seen by the velocity loop, ``|v(k+1) - sigma_eff(k)|`` (see
        :mod:`rbfanalysis._loop`), per channel.
    accel_max : ndarray (B, 2)
        Largest velocity change per sample asked of the nominal model, ``|sigma_eff - v|``.
    v_range, w_range : ndarray (B, 2)
        Smallest and largest body velocities, m/s and rad/s.
    weights_max : ndarray (B, 2)
        Largest weight norm per channel.
    saturated_fraction : ndarray (B,)
        Share of the samples with a saturated command.
    energy : ndarray (B,)
        Control energy ``sum ||command||^2 T0``.
    command_peak : ndarray (B, 2)
        Largest |command| after saturation.
    v_ref_std : ndarray (B, 2)
        Standard deviation of the controller's output v_ref (before saturation).
    first_bad : ndarray (B,) of int
        First sample at which the run left the sane range (:data:`STATE_BOUND`), -1 if none.
    final_state : ndarray (B, 5)
    """

    n_runs: int
    metrics_from: float
    n_samples: int
    T0: float
    distance_max: np.ndarray
    iae: np.ndarray
    itae: np.ndarray
    ise: np.ndarray
    itse: np.ndarray
    e_max: np.ndarray
    nu_max: np.ndarray
    accel_max: np.ndarray
    v_range: np.ndarray
    w_range: np.ndarray
    weights_max: np.ndarray
    saturated_fraction: np.ndarray
    energy: np.ndarray
    command_peak: np.ndarray
    v_ref_std: np.ndarray
    first_bad: np.ndarray
    final_state: np.ndarray

    @property
    def diverged(self) -> np.ndarray:
        """True for the runs that left the sane range."""
        return self.first_bad >= 0

    @classmethod
    def from_carries(cls, C: np.ndarray, st, T0: float, metrics_from: float,
                     acc_start: int) -> BatchMetrics:
        """The metrics from the final carries ``C`` (nc, B) of a batch."""
        sl = carry_layout(st).slices
        acc = {name: C[sl[f"acc_{name}"]] for name in ACCUMULATORS.names}
        n = np.maximum(acc["count"][0], 1.0)

        def std(i):
            mean = acc["v_ref_sum"][i] / n
            return np.sqrt(np.maximum(acc["v_ref_sumsq"][i] / n - mean * mean, 0.0))
        return cls(
            n_runs=C.shape[1], metrics_from=float(metrics_from),
            n_samples=int(acc["count"][0].max(initial=0)), T0=float(T0),
            distance_max=acc["distance_max"][0], iae=acc["iae"][0] * T0,
            itae=acc["itae"][0] * T0, ise=acc["ise"][0] * T0, itse=acc["itse"][0] * T0,
            e_max=acc["e_max"].T, nu_max=acc["nu_max"].T, accel_max=acc["accel_max"].T,
            v_range=acc["v_range"].T, w_range=acc["w_range"].T,
            weights_max=acc["weights_max"].T, saturated_fraction=acc["saturated_count"][0] / n,
            energy=acc["energy"][0] * T0, command_peak=acc["command_peak"].T,
            v_ref_std=np.column_stack([std(0), std(1)]),
            first_bad=acc["first_bad"][0].astype(int), final_state=C[sl["x"]].T.copy())


def simulate_metrics(scenarios, metrics_from: float = 0.0, n_threads: int = 2,
                     compile: bool = True, cache_dir=None, client=None,
                     chunk: int = 1000) -> BatchMetrics:
    """Run a batch and keep only the metrics accumulated during the runs (bounded memory).

    Parameters
    ----------
    scenarios : iterable of Scenario
        The runs (they share the structure and the number of samples, as in
        :func:`simulate_batch`).
    metrics_from : float
        Time from which the metrics accumulate, s (>= 0, before the end of the runs).
    n_threads : int
        Threads of the ``map``.
    compile : bool
        Run compiled C (default; see :func:`simulate_batch`).
    cache_dir : path, optional
        Where compiled libraries are kept.
    client : distributed.Client or str, optional
        Run on a Dask cluster in chunks of ``chunk`` scenarios (see :func:`simulate_batch`).
    chunk : int
        Scenarios per task on a cluster (>= 1).

    Returns
    -------
    BatchMetrics
        Diverged runs are flagged in ``first_bad``, not raised.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> base = rbf.Scenario(controller="inverse_dynamics", duration=5.0)
    >>> m = rbf.simulate_metrics([base, base.replace(seed=1)], metrics_from=2.0, compile=False)
    >>> m.n_runs, m.n_samples, bool(m.diverged.any())
    (2, 30, False)
    """
    scenarios, st, N = _batch.check_batch(scenarios)
    T0 = scenarios[0].robot.T0
    acc_start = int(np.ceil(float(metrics_from) / T0 - WINDOW_TOL)) if metrics_from > 0 else 0
    if not 0 <= acc_start < N:
        raise ValueError(f"metrics_from must be in [0, {N * T0:g}) s (the run's length); "
                         f"got {metrics_from!r}")
    C, _ = _batch.run_distributed(scenarios, "metrics", max(1, int(n_threads)), compile, cache_dir,
                            acc_start, client, chunk)
    return BatchMetrics.from_carries(C, st, T0, metrics_from, acc_start)
