"""Free-run prediction of the measured velocities from the commands alone, its R^2 per channel,
and the two baselines on the same samples.

* The model: eqs. (2) of the paper with the identified theta, integrated by RK4 with the
  command held over each sample (ZOH, the ``"continuous"`` fidelity of
  :mod:`rbfanalysis.model.plant`), delayed by ``d`` samples; each segment starts from the measured
  velocities at its first sample (the commands before a gap are unknown) and then sees only the
  commands.
* The kinematic baseline: perfect velocity tracking, ``v = v_ref`` and ``w = w_ref`` delayed by
  ``d`` samples (the robot the kinematic controller (7) assumes).
* The first-order baseline: per channel ``T y' = K u(t - d T0) - y``, its gain ``K`` and time
  constant ``T`` fitted on the training part by least squares on the free-run error (the
  strongest first-order model of the log), simulated exactly (the ZOH discretization).

``R^2 = 1 - sum (y - y_hat)^2 / sum (y - mean y)^2`` over the samples of the part, per channel;
the first and last half-window of each segment are left out (the smoothing's edges).
"""

from __future__ import annotations

import numpy as np

from ..model.kernels import NUMPY, plant_step
from .grid import LogGrid

__all__ = ["free_run", "kinematic_run", "first_order_run", "fit_first_order", "r_squared"]

_NO_SLIP, _NO_FRICTION = (0.0, 0.0), (0.0, 0.0, 0.0, 0.0)


def _padded(grid: LogGrid, delay: int, segments):
    """The forward commands of each segment (delayed), padded to the longest: (m, L, 2)."""
    L = max(b - a for a, b in segments)
    u = np.zeros((len(segments), L, 2))
    for j, (a, b) in enumerate(segments):
        u[j, :b - a] = grid.command_forward[a - delay:b - delay]
        u[j, b - a:] = u[j, b - a - 1]
    return u


def free_run(theta, grid: LogGrid, delay: int, segments, substeps: int | None = None,
             fidelity: str = "continuous") -> np.ndarray:
    """The velocities model (2) predicts from the commands alone, per segment.

    Parameters
    ----------
    theta : array_like, shape (6,)
        theta1..theta6 (theta1, theta2 > 0).
    grid : LogGrid
        The resampled log.
    delay : int
        Command delay, samples.
    segments : sequence of (int, int)
        The segments to predict; each starts from the measured velocities at its first sample.
    substeps : int, optional
        RK4 steps per sample (default ``grid.settings.substeps``); raised, up to 1000, to keep
        the step within the fastest time constant ``min(theta1/|theta4|, theta2/|theta6|)``
        (RK4 is unstable beyond 2.8 of it).
    fidelity : str
        ``"continuous"`` (RK4 of eq. 2) or ``"euler"`` (the discrete model (5) at T0).

    Returns
    -------
    ndarray, shape (n, 2)
        ``(v, w)`` on the grid; NaN outside ``segments``.
    """
    th = [float(t) for t in theta]
    if not (th[0] > 0 and th[1] > 0):
        raise ValueError(f"theta1 and theta2 must be > 0 to simulate model (2); got "
                         f"{th[0]!r}, {th[1]!r}")
    out = np.full((grid.tau.size, 2), np.nan)
    if not segments:
        return out
    T0 = grid.settings.T0
    n_sub = grid.settings.substeps if substeps is None else int(substeps)
    fastest = min(th[0] / max(abs(th[3]), 1e-12), th[1] / max(abs(th[5]), 1e-12))
    if fidelity == "continuous":
        n_sub = int(min(1000, max(n_sub, np.ceil(T0 / fastest))))
    u = _padded(grid, delay, segments)
    m, L = u.shape[:2]
    zeros = np.zeros(m)
    start = np.array([grid.velocity[a] for a, _ in segments])
    x = [zeros, zeros, zeros, start[:, 0], start[:, 1]]
    y = np.empty((m, L, 2))
    y[:, 0] = start
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(L - 1):
            x = plant_step(NUMPY, fidelity, n_sub, x, [u[:, k, 0], u[:, k, 1]], th, 0.0, T0,
                           _NO_SLIP, _NO_FRICTION)
            x[:3] = [zeros, zeros, zeros]  # the pose plays no part in (2)
            y[:, k + 1, 0], y[:, k + 1, 1] = x[3], x[4]
    for j, (a, b) in enumerate(segments):
        out[a:b] = y[j, :b - a]
    return out


def kinematic_run(grid: LogGrid, delay: int, segments) -> np.ndarray:
    """The kinematic baseline: ``(v, w) = (v_ref, w_ref)`` delayed by ``delay`` samples.

    Parameters
    ----------
    grid : LogGrid
        The resampled log.
    delay : int
        Command delay, samples.
    segments : sequence of (int, int)
        Where to predict.

    Returns
    -------
    ndarray, shape (n, 2)
        NaN outside ``segments``.
    """
    out = np.full((grid.tau.size, 2), np.nan)
    for a, b in segments:
        out[a:b] = grid.command[a - delay:b - delay]
    return out


def first_order_run(gain, time_constant, grid: LogGrid, delay: int, segments) -> np.ndarray:
    """The first-order baseline ``T y' = K u(t - d T0) - y`` per channel, simulated exactly with
    the command held over each sample, each segment from its measured start.

    Parameters
    ----------
    gain, time_constant : array_like, shape (2,)
        ``K`` (dimensionless) and ``T`` (s, > 0) of the v and w channels.
    grid : LogGrid
        The resampled log.
    delay : int
        Command delay, samples.
    segments : sequence of (int, int)
        Where to predict.

    Returns
    -------
    ndarray, shape (n, 2)
        NaN outside ``segments``.
    """
    from scipy.signal import lfilter
    K, T = np.asarray(gain, dtype=float), np.asarray(time_constant, dtype=float)
    pole = np.exp(-grid.settings.T0 / T)
    out = np.full((grid.tau.size, 2), np.nan)
    for a, b in segments:
        u = grid.command_forward[a - delay:b - delay - 1]
        for i in range(2):
            y0 = grid.velocity[a, i]
            # y(k+1) = pole y(k) + K (1 - pole) u(k), from y(a) = y0
            rest = lfilter([K[i] * (1 - pole[i])], [1.0, -pole[i]], u[:, i],
                           zi=[pole[i] * y0])[0]
            out[a, i] = y0
            out[a + 1:b, i] = rest[:b - a - 1] if b - a > 1 else rest[:0]
    return out


def scored_samples(grid: LogGrid, segments) -> np.ndarray:
    """Indices of the samples an R^2 counts: each segment without its first and last
    half-window (the smoothing's edges).

    Parameters
    ----------
    grid : LogGrid
        The resampled log.
    segments : sequence of (int, int)
        The part.

    Returns
    -------
    ndarray of int
    """
    h = grid.settings.window // 2
    idx = [np.arange(a + h, b - h) for a, b in segments if b - a > 2 * h]
    return np.concatenate(idx) if idx else np.zeros(0, dtype=int)


def r_squared(measured: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """``1 - SS_res / SS_tot`` per column (NaN for a constant measurement).

    Parameters
    ----------
    measured, predicted : ndarray, shape (n, c)
        The samples compared.

    Returns
    -------
    ndarray, shape (c,)

    Examples
    --------
    >>> import numpy as np, rbfanalysis as rbf
    >>> y = np.array([[0.0], [1.0], [2.0]])
    >>> rbf.identification.r_squared(y, y + [[0.1], [-0.1], [0.0]]).round(3).tolist()
    [0.99]
    """
    y, p = np.asarray(measured, dtype=float), np.asarray(predicted, dtype=float)
    with np.errstate(all="ignore"):  # a diverged prediction scores -inf or NaN
        tot = np.sum((y - y.mean(axis=0)) ** 2, axis=0)
        res = np.sum((y - p) ** 2, axis=0)
        return np.where(tot > 0, 1 - res / tot, np.nan)


def fit_first_order(grid: LogGrid, delay: int, segments) -> tuple[np.ndarray, np.ndarray]:
    """Gain and time constant of the first-order baseline per channel, by least squares on the
    free-run error over ``segments`` (:func:`scipy.optimize.least_squares`, ``T`` between
    ``T0/100`` and 100 s).

    Parameters
    ----------
    grid : LogGrid
        The resampled log.
    delay : int
        Command delay, samples.
    segments : sequence of (int, int)
        The training part.

    Returns
    -------
    gain, time_constant : ndarray, shape (2,)
    """
    from scipy.optimize import least_squares  # ~0.5 s of import: only where it fits
    idx = scored_samples(grid, segments)
    T0 = grid.settings.T0
    K, T = np.ones(2), np.full(2, 3 * T0)
    for i in range(2):
        def residual(q, i=i):
            k2, t2 = np.ones(2), np.ones(2)
            k2[i], t2[i] = q[0], np.exp(q[1])
            return (first_order_run(k2, t2, grid, delay, segments)[idx, i]
                    - grid.velocity[idx, i])
        sol = least_squares(residual, [1.0, np.log(3 * T0)],
                            bounds=([-np.inf, np.log(T0 / 100)], [np.inf, np.log(100.0)]))
        K[i], T[i] = sol.x[0], np.exp(sol.x[1])
    return K, T
