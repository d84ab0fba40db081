"""A log on the sample grid of model (5): commands held and averaged over each sample, the
measured motion interpolated (the heading unwrapped), gaps found and the usable samples cut into
segments; body velocities ``v, w`` of eq. (1) from Savitzky-Golay derivatives of the pose.

The grid is ``tau_k = t_start + k T0``. Each sample carries two averages of the held command
``u(t)`` (exact integrals of the piecewise-constant signal):

* centred, over ``[tau_k - T0/2, tau_k + T0/2)``: the command that a measurement at ``tau_k``
  answers (the regression pairs it with ``v(tau_k)``; a midpoint rule, no half-sample shift);
* forward, over ``[tau_k, tau_k + T0)``: the command held over the step from ``k`` to ``k + 1``
  (the free-run simulation's input).

A record interval longer than the gap threshold leaves the stream unknown inside it: a sample
whose command window or measurement interpolation touches a gap is unusable, and so is every
sample within ``max_delay`` samples after a command gap (so that every delay of the scan sees
the same samples). Runs of usable samples long enough for the filters are the segments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .log import RobotLog
from .settings import IdentificationSettings

__all__ = ["LogGrid", "resample"]


def smooth(z: np.ndarray, window: int, polyorder: int) -> np.ndarray:
    """Savitzky-Golay smoothing of a segment (the local polynomial's value at the centre; at
    the ends, the polynomial fitted to the first or last window)."""
    from scipy.signal import savgol_filter  # scipy.signal costs ~1 s of import: only here
    return savgol_filter(z, window, polyorder, mode="interp")


def derivative(z: np.ndarray, window: int, polyorder: int, T0: float,
               edges: bool = True) -> np.ndarray:
    """Savitzky-Golay derivative of a segment per second (the local polynomial's slope; at the
    ends, that of the polynomial fitted to the first or last window, or, with ``edges=False``,
    values to be discarded: the first and last half-window then repeat the end samples, which
    is much faster)."""
    from scipy.signal import savgol_filter
    return savgol_filter(z, window, polyorder, deriv=1, delta=T0,
                         mode="interp" if edges else "nearest")


def cumulative(z: np.ndarray, dz: np.ndarray, T0: float) -> np.ndarray:
    """The running integral of a segment's samples ``z`` from its first sample: the trapezoid
    rule with its Euler-Maclaurin end correction ``-T0^2/12 (z'(t) - z'(t_0))`` (``dz``: the
    derivative of ``z``), exact for cubics."""
    trap = np.concatenate([[0.0], np.cumsum(T0 * (z[1:] + z[:-1]) / 2)])
    return trap - T0 ** 2 / 12 * (dz - dz[0])


def body_motion(pose: np.ndarray, window: int, polyorder: int, T0: float) -> np.ndarray:
    """``(s, psi, lateral)`` of a segment of poses ``(x, y, psi)`` (psi unwrapped): the distance
    travelled along the heading, the heading, and the lateral velocity.

    ``s`` sums the displacements projected on the heading at mid-step (``v`` of eq. 1 is its
    derivative); ``lateral = -x' sin psi + y' cos psi`` from the Savitzky-Golay derivatives (a
    unicycle cannot move sideways: it is the noise floor of the derivatives).
    """
    x, y, psi = pose[:, 0], pose[:, 1], pose[:, 2]
    mid = (psi[1:] + psi[:-1]) / 2
    s = np.concatenate([[0.0], np.cumsum(np.diff(x) * np.cos(mid) + np.diff(y) * np.sin(mid))])
    xd = derivative(x, window, polyorder, T0)
    yd = derivative(y, window, polyorder, T0)
    ps = smooth(psi, window, polyorder)
    return np.column_stack([s, psi - psi[0], -xd * np.sin(ps) + yd * np.cos(ps)])


@dataclass(frozen=True, eq=False)
class LogGrid:
    """A :class:`rbfanalysis.RobotLog` on the grid of model (5) (:func:`resample`).

    Parameters
    ----------
    tau : ndarray, shape (n,)
        The grid, s from the start of the log's overlap.
    command : ndarray, shape (n, 2)
        The held command averaged over ``[tau_k - T0/2, tau_k + T0/2)``.
    command_forward : ndarray, shape (n, 2)
        The held command averaged over ``[tau_k, tau_k + T0)``.
    command_integral2 : ndarray, shape (n, 2)
        The held command integrated twice from the first command, at ``tau_k`` (exact).
    motion : ndarray, shape (n, 3)
        Per segment: the distance travelled along the heading ``s`` (m), the heading ``psi``
        (rad), both from the segment's start, and the lateral velocity (m/s; NaN for a velocity
        log); NaN outside the segments.
    velocity : ndarray, shape (n, 2)
        ``(v, w)`` at ``tau_k``: the Savitzky-Golay derivatives of ``s`` and ``psi`` (NaN
        outside the segments).
    segments : tuple of (int, int)
        Half-open index ranges of the usable runs (cut at ``train_end``).
    train_end : int
        First index of the held-out part (``n`` when the log is not split).
    settings : IdentificationSettings
        What made the grid.
    gaps : dict
        Gap counts and the seconds they cover, per stream.
    """

    tau: np.ndarray
    command: np.ndarray
    command_forward: np.ndarray
    command_integral2: np.ndarray
    motion: np.ndarray
    velocity: np.ndarray
    segments: tuple
    train_end: int
    settings: IdentificationSettings
    gaps: dict

    @property
    def usable(self) -> int:
        """Samples in the segments."""
        return int(sum(b - a for a, b in self.segments))

    def part(self, which: str) -> tuple:
        """The segments of ``"train"``, ``"test"`` or ``"all"``.

        Parameters
        ----------
        which : str
            ``"train"`` (before ``train_end``), ``"test"`` (from it) or ``"all"``.

        Returns
        -------
        tuple of (int, int)
        """
        if which == "all":
            return self.segments
        if which not in ("train", "test"):
            raise ValueError(f"which must be 'train', 'test' or 'all'; got {which!r}")
        return tuple(seg for seg in self.segments
                     if (seg[0] < self.train_end) == (which == "train"))


def held_integrals(t: np.ndarray, values: np.ndarray):
    """The piecewise-constant signal ``values`` (each held from its time to the next, and after
    the last) integrated once and twice from ``t[0]``, exactly: two functions of time."""
    dt = np.diff(t)[:, None]
    one = np.vstack([np.zeros((1, values.shape[1])), np.cumsum(dt * values[:-1], axis=0)])
    two = np.vstack([np.zeros((1, values.shape[1])),
                     np.cumsum(dt * one[:-1] + dt ** 2 / 2 * values[:-1], axis=0)])

    def index(at):
        return np.clip(np.searchsorted(t, at, side="right") - 1, 0, t.size - 1)

    def once(at):
        i = index(at)
        return one[i] + (at - t[i])[:, None] * values[i]

    def twice(at):
        i = index(at)
        h = (at - t[i])[:, None]
        return two[i] + h * one[i] + h ** 2 / 2 * values[i]
    return once, twice


def _gap_free(t: np.ndarray, gap: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether ``[lo, hi]`` lies within the records' span and overlaps no gap (an interval
    between consecutive records longer than ``gap``)."""
    big = np.flatnonzero(np.diff(t) > gap)
    ok = (lo >= t[0]) & (hi <= t[-1])
    if big.size:
        starts, ends = t[big], t[big + 1]
        # the first gap ending after lo must start at or after hi
        j = np.searchsorted(ends, lo, side="right")
        inside = j < big.size
        ok &= ~inside | (starts[np.minimum(j, big.size - 1)] >= hi)
    return ok


def _runs(mask: np.ndarray, minimum: int) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]) if b - a >= minimum]


def resample(log: RobotLog, settings: IdentificationSettings | None = None,
             split: bool = True) -> LogGrid:
    """The log on the grid of model (5), with its gaps skipped (see the module docstring).

    Parameters
    ----------
    log : RobotLog
        Commands and measured motion.
    settings : IdentificationSettings, optional
        Sample time, gap threshold, delay range and filters (default: the defaults).
    split : bool
        Cut the segments where the held-out part starts (``settings.train_fraction`` of the
        grid's time), so that no filter mixes the two parts.

    Returns
    -------
    LogGrid

    Raises
    ------
    ValueError
        If the log's overlap holds no segment long enough for the filters.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> log = rbf.synthetic_log(rbf.PIONEER_2DX, duration=30.0, gaps=0, seed=1)
    >>> grid = rbf.identification.resample(log)
    >>> grid.tau.size, len(grid.part("train")), len(grid.part("test"))
    (298, 1, 1)
    """
    s = settings if settings is not None else IdentificationSettings()
    if not isinstance(log, RobotLog):
        raise ValueError(f"log must be a RobotLog; got {type(log).__name__}")
    T0, gap, W = s.T0, s.gap, s.window
    start, end = log.span
    n = int(np.floor((end - start - T0) / T0))
    minimum = 3 * W + 2 * (W // 2)  # what survives the edges of the filters
    if n < minimum:
        raise ValueError(f"the log's commands and measurements overlap for {end - start:.3g} s:"
                         f" at least {minimum * T0 + T0:.3g} s are needed at T0 = {T0:g} s")
    tau = T0 / 2 + T0 * np.arange(n)  # from the overlap's start (Unix times lose digits)
    tc = log.t_command - start
    once, twice = held_integrals(tc, log.command)
    centred = (once(tau + T0 / 2) - once(tau - T0 / 2)) / T0
    forward = (once(tau + T0) - once(tau)) / T0
    cmd_ok = _gap_free(tc, gap, tau - T0 / 2, tau + T0)
    tm = log.t_measured - start
    meas_ok = _gap_free(tm, gap, tau, tau)
    usable = meas_ok.copy()
    for j in range(s.max_delay + 1):  # the command of every delay of the scan must be known
        usable[j:] &= cmd_ok[:n - j]
    usable[:s.max_delay] = False
    train_end = int(round(s.train_fraction * n)) if split else n
    if split:
        usable[train_end - 1] = False  # the cut: one sample between the parts
    segments = _runs(usable, minimum)
    if not segments:
        raise ValueError(f"no stretch of the log is free of gaps for {minimum} samples "
                         f"({minimum * T0:.3g} s at T0 = {T0:g} s, gaps: record intervals over "
                         f"{gap:g} s); raise max_gap or lower max_delay")
    motion = np.full((n, 3), np.nan)
    velocity = np.full((n, 2), np.nan)
    if log.kind == "pose":
        pose = np.column_stack([np.interp(tau, tm, log.pose[:, 0]),
                                np.interp(tau, tm, log.pose[:, 1]),
                                np.interp(tau, tm, np.unwrap(log.pose[:, 2]))])
        for a, b in segments:
            motion[a:b] = body_motion(pose[a:b], W, s.polyorder, T0)
    else:
        vel = np.column_stack([np.interp(tau, tm, log.velocity[:, i]) for i in range(2)])
        for a, b in segments:
            for i in range(2):
                z = vel[a:b, i]
                motion[a:b, i] = cumulative(z, derivative(z, W, s.polyorder, T0), T0)
    for a, b in segments:
        for i in range(2):
            velocity[a:b, i] = derivative(motion[a:b, i], W, s.polyorder, T0)

    def count(t):
        d = np.diff(t)
        return {"count": int(np.sum(d > gap)), "seconds": float(np.sum(d[d > gap]))}
    return LogGrid(tau=tau, command=centred, command_forward=forward,
                   command_integral2=twice(tau), motion=motion, velocity=velocity,
                   segments=tuple(segments), train_end=train_end, settings=s,
                   gaps={"commands": count(tc), "measurements": count(tm)})
