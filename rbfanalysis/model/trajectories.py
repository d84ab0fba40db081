"""Reference trajectories r_ref(k) for the kinematic controller (7).

The law (7) at step k needs ``r_ref(k+1)``, and the prediction of ``v_ref^c(k+1)`` (eqs. 15, 19)
needs ``r_ref(k+2)``: :meth:`Trajectory.samples` returns ``r_ref(k)`` for ``k = 0 .. N+2``.

Kinds:

``"circle"``
    Eq. (59): ``r_x = c_x + R sin(Omega k T0)``, ``r_y = c_y + R cos(Omega k T0)`` with the paper's
    ``R = 0.75`` m and ``Omega = 0.03 pi`` rad/s (a lap of 66.7 s).
``"figure_eight"``
    A lemniscate of Gerono: ``r_x = c_x + R sin(Omega t)``, ``r_y = c_y + R sin(2 Omega t) / 2``.
``"line"``
    A straight line from ``center`` with ``speed`` (m/s) along ``heading`` (rad).
``"smooth"``
    A smooth closed path: the circle of ``radius`` and ``rate`` with the harmonics
    ``harmonics[j] = (a_x, b_x, a_y, b_y)`` (m) of order ``n = j + 2`` added,
    ``r_x += a_x sin(n Omega t) + b_x cos(n Omega t)``, ``r_y += a_y sin(n Omega t) + b_y cos(n
    Omega t)``; the Monte Carlo of a reference class draws them at random.
``"setpoint"``
    A fixed point ``center``.

A :class:`ReferenceClass` is a set of sampled references by what the certificate's proof uses of
them (:mod:`rbfanalysis.design.premise`): the displacement per sample ``|r_ref(k+1) - r_ref(k)|
<= T0 V_r``, its turn per sample at most ``T0 W_r`` and the change of its length per sample at
most ``T0^2 A_r``; :func:`path_measures` measures a sampled reference in those terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import finite, in_range, integer, nonnegative, numbers, positive

__all__ = ["TRAJECTORY_KINDS", "Trajectory", "circle", "figure_eight", "line", "smooth_path",
           "setpoint", "ReferenceClass", "PathMeasures", "path_measures"]

TRAJECTORY_KINDS = ("circle", "figure_eight", "line", "smooth", "setpoint")


@dataclass(frozen=True)
class Trajectory:
    """A reference for the point of interest h.

    Parameters
    ----------
    kind : str
        One of :data:`TRAJECTORY_KINDS`.
    radius : float
        Radius of the circle, half-width of the figure-eight, in m (> 0).
    rate : float
        Angular rate ``Omega`` of the circle and figure-eight parameter, in rad/s (finite).
    center : tuple of 2 float
        Centre of the circle or figure-eight, start of the line, the set-point, in m.
    speed : float
        Speed along the line, m/s (finite).
    heading : float
        Direction of the line, rad (finite).
    harmonics : tuple of (4 float) tuples
        The ``"smooth"`` path's harmonics of order 2, 3, ...: ``(a_x, b_x, a_y, b_y)`` each, m
        (finite; empty for the other kinds).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> ref = rbf.circle().samples(2, 0.1)
    >>> ref.shape
    (5, 2)
    >>> ref[0].tolist()
    [0.0, 0.75]
    """

    kind: str = "circle"
    radius: float = 0.75
    rate: float = 0.03 * math.pi
    center: tuple[float, float] = (0.0, 0.0)
    speed: float = 0.1
    heading: float = 0.0
    harmonics: tuple[tuple[float, float, float, float], ...] = ()

    def __post_init__(self):
        if self.kind not in TRAJECTORY_KINDS:
            raise ValueError(f"trajectory kind must be one of {TRAJECTORY_KINDS}; "
                             f"got {self.kind!r}")
        for name in ("rate", "speed", "heading"):
            object.__setattr__(self, name, finite(f"trajectory {name}", getattr(self, name)))
        object.__setattr__(self, "radius", positive("trajectory radius", self.radius))
        center = numbers("trajectory center", self.center, 2, lambda name, v: v)
        if not all(math.isfinite(c) for c in center):
            raise ValueError(f"trajectory center must be 2 finite numbers; got {self.center!r}")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "harmonics", _harmonics(self.kind, self.harmonics))

    def at(self, t) -> np.ndarray:
        """Reference position at times ``t`` (s), shape ``t.shape + (2,)``.

        Parameters
        ----------
        t : float or array_like
            Times, s.

        Returns
        -------
        ndarray, shape ``t.shape + (2,)``
            ``(r_x, r_y)`` of the reference, m.
        """
        t = np.asarray(t, dtype=float)
        cx, cy = self.center
        if self.kind in ("circle", "smooth"):  # a circle's harmonics are none
            x = cx + self.radius * np.sin(self.rate * t)
            y = cy + self.radius * np.cos(self.rate * t)
            for j, (ax, bx, ay, by) in enumerate(self.harmonics):
                s_, c_ = np.sin((j + 2) * self.rate * t), np.cos((j + 2) * self.rate * t)
                x = x + ax * s_ + bx * c_
                y = y + ay * s_ + by * c_
        elif self.kind == "figure_eight":
            x = cx + self.radius * np.sin(self.rate * t)
            y = cy + 0.5 * self.radius * np.sin(2.0 * self.rate * t)
        elif self.kind == "line":
            x = cx + self.speed * math.cos(self.heading) * t
            y = cy + self.speed * math.sin(self.heading) * t
        else:
            x = np.full_like(t, cx)
            y = np.full_like(t, cy)
        return np.stack([x, y], axis=-1)

    def samples(self, n_steps: int, T0: float) -> np.ndarray:
        """``r_ref(k)`` for ``k = 0 .. n_steps + 2``, shape ``(n_steps + 3, 2)``, in m.

        Parameters
        ----------
        n_steps : int
            Number of samples N of the run (>= 0).
        T0 : float
            Sample time, s.

        Returns
        -------
        ndarray (n_steps + 3, 2)
            The reference positions, m.
        """
        n_steps = integer("n_steps", n_steps, 0)
        return self.at(np.arange(n_steps + 3) * float(T0))


def _harmonics(kind: str, harmonics) -> tuple:
    """The ``harmonics`` field checked: a tuple of 4-tuples of finite floats, empty unless the
    kind is ``"smooth"``."""
    try:
        rows = [tuple(row) for row in harmonics]
    except TypeError:
        raise ValueError("harmonics must be a sequence of rows of 4 numbers; got "
                         f"{harmonics!r}") from None
    out = [numbers(f"harmonics[{i}]", row, 4) for i, row in enumerate(rows)]
    if out and kind != "smooth":
        raise ValueError(f"harmonics are for the 'smooth' kind only; got kind {kind!r}")
    return tuple(out)


def circle(radius: float = 0.75, rate: float = 0.03 * math.pi, center=(0.0, 0.0)) -> Trajectory:
    """The circle of eq. (59) (defaults: the paper's 0.75 m at 0.03 pi rad/s).

    Parameters
    ----------
    radius : float
        Radius, m (> 0).
    rate : float
        Angular rate Omega, rad/s.
    center : tuple of 2 float
        The centre, m.

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> round(2 * 3.141592653589793 / rbf.circle().rate, 1)
    66.7
    """
    return Trajectory("circle", radius=radius, rate=rate, center=center)


def figure_eight(radius: float = 0.75, rate: float = 0.03 * math.pi,
                 center=(0.0, 0.0)) -> Trajectory:
    """A figure-eight (lemniscate of Gerono) of half-width ``radius``.

    Parameters
    ----------
    radius : float
        Half-width, m (> 0).
    rate : float
        Angular rate Omega, rad/s.
    center : tuple of 2 float
        The centre, m.

    Returns
    -------
    Trajectory
    """
    return Trajectory("figure_eight", radius=radius, rate=rate, center=center)


def smooth_path(radius: float, rate: float, harmonics, center=(0.0, 0.0)) -> Trajectory:
    """A smooth closed path: the circle of ``radius`` and ``rate`` with ``harmonics`` added
    (see the module docstring).

    Parameters
    ----------
    radius : float
        Radius of the circle, m (> 0).
    rate : float
        Angular rate Omega, rad/s.
    harmonics : sequence of (4 float)
        ``(a_x, b_x, a_y, b_y)`` of the harmonics of order 2, 3, ..., m.
    center : tuple of 2 float
        The centre, m.

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> path = rbf.model.smooth_path(0.5, 0.1, [(0.02, 0.0, 0.0, -0.01)])
    >>> path.at(0.0).tolist()   # (0, 0.5) on the circle, plus b_x = 0 and b_y = -0.01
    [0.0, 0.49]
    """
    return Trajectory("smooth", radius=radius, rate=rate, center=center, harmonics=harmonics)


def line(speed: float = 0.1, heading: float = 0.0, start=(0.0, 0.0)) -> Trajectory:
    """A straight line from ``start`` at ``speed`` m/s along ``heading`` rad.

    Parameters
    ----------
    speed : float
        Speed along the line, m/s.
    heading : float
        Direction of the line, rad.
    start : tuple of 2 float
        The reference at t = 0, m.

    Returns
    -------
    Trajectory
    """
    return Trajectory("line", speed=speed, heading=heading, center=start)


def setpoint(point=(0.0, 0.0)) -> Trajectory:
    """A fixed point.

    Parameters
    ----------
    point : tuple of 2 float
        The set-point, m.

    Returns
    -------
    Trajectory
    """
    return Trajectory("setpoint", center=point)


@dataclass(frozen=True)
class PathMeasures:
    """What the certificate's proof uses of a sampled reference (see the module docstring).

    Attributes
    ----------
    speed_min, speed_max : float
        Smallest and largest ``|r_ref(k+1) - r_ref(k)| / T0``, m/s.
    turn_rate_max : float
        Largest angle between consecutive displacements over T0, rad/s (displacements shorter
        than 1e-12 m have no direction and are skipped).
    acceleration_max : float
        Largest change of the displacement's length per sample over T0^2, m/s^2.
    """

    speed_min: float
    speed_max: float
    turn_rate_max: float
    acceleration_max: float


def path_measures(r, T0: float) -> PathMeasures:
    """The :class:`PathMeasures` of the sampled reference ``r``.

    Parameters
    ----------
    r : array_like (n, 2)
        ``r_ref(k)``, m (n >= 3).
    T0 : float
        Sample time, s (> 0).

    Returns
    -------
    PathMeasures

    Examples
    --------
    >>> m = path_measures(line(speed=0.1).samples(10, 0.1), 0.1)
    >>> round(m.speed_max, 12), m.turn_rate_max, round(m.acceleration_max, 9)
    (0.1, 0.0, 0.0)
    """
    T0 = positive("T0", T0)
    r = np.asarray(r, dtype=float)
    if r.ndim != 2 or r.shape[1] != 2 or r.shape[0] < 3:
        raise ValueError(f"r must be an array (n, 2) with n >= 3; got shape {r.shape}")
    dr = np.diff(r, axis=0)
    length = np.hypot(dr[:, 0], dr[:, 1])
    a, b = dr[:-1], dr[1:]
    moving = (length[:-1] > 1e-12) & (length[1:] > 1e-12)
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = (a * b).sum(axis=1)
    turn = np.abs(np.arctan2(cross, dot))[moving]
    return PathMeasures(float(length.min() / T0), float(length.max() / T0),
                        float(turn.max() / T0) if turn.size else 0.0,
                        float(np.abs(np.diff(length)).max() / T0 ** 2))


@dataclass(frozen=True)
class ReferenceClass:
    """The references a design covers, by the measures of :func:`path_measures`.

    Parameters
    ----------
    speed_range : tuple of 2 float
        ``(V_min, V_max)``: every displacement per sample over T0 within it, m/s
        (``0 <= V_min <= V_max``, ``V_max > 0``). The certificate's proof uses ``V_max``; the
        model error f_bar of the comparison chain is taken over body speeds from ``V_min``.
    turn_rate_max : float
        ``W_r``: the largest turn of the displacement per sample over T0, rad/s (>= 0), either
        way.
    acceleration_max : float
        ``A_r``: the largest change of the displacement's length per sample over T0^2, m/s^2
        (>= 0; 0: constant speed, as on a circle or a line).

    Examples
    --------
    >>> cls = ReferenceClass((0.05, 0.1), 0.2, 0.01)
    >>> cls.outside(path_measures(circle(0.75, 0.1).samples(100, 0.1), 0.1))
    ()
    >>> cls.outside(path_measures(line(speed=0.2).samples(10, 0.1), 0.1))
    ('the reference moves at up to 0.2 m/s > V_max = 0.1',)
    """

    speed_range: tuple[float, float]
    turn_rate_max: float
    acceleration_max: float = 0.0

    def __post_init__(self):
        lo, hi = numbers("speed_range", self.speed_range, 2, nonnegative)
        in_range("speed_range[1]", hi, max(lo, 0.0), low_open=lo == 0.0)
        object.__setattr__(self, "speed_range", (lo, hi))
        object.__setattr__(self, "turn_rate_max", nonnegative("turn_rate_max",
                                                              self.turn_rate_max))
        object.__setattr__(self, "acceleration_max", nonnegative("acceleration_max",
                                                                 self.acceleration_max))

    def outside(self, m: PathMeasures, rtol: float = 1e-9) -> tuple[str, ...]:
        """Why a reference with measures ``m`` is outside the class (empty when inside), to
        ``rtol`` relative (rounding of the samples).

        Parameters
        ----------
        m : PathMeasures
        rtol : float

        Returns
        -------
        tuple of str
        """
        lo, hi = self.speed_range
        out = []
        if m.speed_max > hi * (1 + rtol):
            out.append(f"the reference moves at up to {m.speed_max:.4g} m/s > V_max = {hi:g}")
        if m.speed_min < lo * (1 - rtol):
            out.append(f"the reference moves at {m.speed_min:.4g} m/s < V_min = {lo:g}")
        if m.turn_rate_max > self.turn_rate_max * (1 + rtol) + 1e-12:
            out.append(f"the reference turns at up to {m.turn_rate_max:.4g} rad/s > W_r = "
                       f"{self.turn_rate_max:g}")
        if m.acceleration_max > self.acceleration_max * (1 + rtol) + 1e-9:
            out.append(f"the reference accelerates at up to {m.acceleration_max:.4g} m/s^2 > "
                       f"A_r = {self.acceleration_max:g}")
        return tuple(out)
