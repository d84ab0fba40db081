"""The references of a Monte Carlo whose spec has a reference class
(:class:`rbfanalysis.ReferenceClass`): circles, figure-eights (Gerono's curve), lines and smooth
random closed paths (circles with random harmonics) drawn inside it, each checked on its own
samples by the measures the certificate's proof uses (:func:`rbfanalysis.path_measures`)."""

from __future__ import annotations

import math

import numpy as np

from ..model.trajectories import (Trajectory, circle, figure_eight, line, path_measures,
                                  smooth_path)

__all__ = ["REFERENCE_KINDS", "draw_reference", "extreme_references"]


REFERENCE_KINDS = ("circle", "figure_eight", "line", "smooth")
"""The references :func:`draw_reference` draws, each with probability 1/4."""

HARMONICS = 3
"""Harmonics of a smooth path (orders 2 .. HARMONICS + 1)."""
WOBBLE = 0.25
"""Each coefficient of a smooth path's harmonic of order n is uniform within ``WOBBLE R / n^2``
(R its circle's radius): that harmonic changes the speed by about ``sqrt(2) WOBBLE / n`` of the
circle's, the curvature by about ``sqrt(2) WOBBLE`` of its."""


def _inside(spec, traj: Trajectory, n_steps: int) -> bool:
    T0 = spec.robot.T0
    return not spec.references.outside(path_measures(traj.samples(n_steps, T0), T0))


def draw_reference(spec, rng: np.random.Generator, n_steps: int) -> Trajectory:
    """A reference inside the spec's class (``spec.references``) for a run of ``n_steps``.

    A kind of :data:`REFERENCE_KINDS` and a speed ``v`` uniform in the class's range; a line
    along a uniform heading; a circle turning either way at a rate uniform between 0.2 and 1
    times the class's (capped so that its radius is at least twice the point offset ``a``), its
    chord ``v T0``; a figure-eight (Gerono) of half-width 0.5-1.5 times the spec's radius whose
    fastest chord is ``v T0``, its rate scaled down by 0.8 until its samples are inside the class;
    a smooth path: the circle of the draw with :data:`HARMONICS` random harmonics (coefficients
    uniform within ``WOBBLE R / n^2``), its rate scaled down by 0.8 until it is inside.
    Every reference returned is checked inside the class on its own ``n_steps + 3`` samples
    (:func:`rbfanalysis.path_measures`); a figure-eight or a smooth path that cannot be (its
    slowest part below the class's speeds) becomes the circle of the same draw, a circle that
    cannot the line.

    Parameters
    ----------
    spec : DesignSpec
        With ``references``.
    rng : numpy.random.Generator
        The run's ``"reference"`` stream.
    n_steps : int

    Returns
    -------
    Trajectory
    """
    cls = spec.references
    kind = REFERENCE_KINDS[int(rng.integers(0, len(REFERENCE_KINDS)))]
    v = float(rng.uniform(*cls.speed_range))
    heading = float(rng.uniform(-math.pi, math.pi))
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    rate_share, width = float(rng.uniform(0.2, 1.0)), float(rng.uniform(0.5, 1.5))
    straight = line(speed=v, heading=heading)
    if kind == "line" or cls.turn_rate_max == 0:
        return straight
    round_ = _circle(spec, v, rate_share * cls.turn_rate_max, sign)
    if kind == "figure_eight":
        eight = _eight(spec, width * spec.radius, v, sign, n_steps)
        if eight is not None:
            return eight
    if kind == "smooth":
        unit = rng.uniform(-1.0, 1.0, size=(HARMONICS, 4))
        path = _smooth(spec, round_, unit, n_steps)
        if path is not None:
            return path
    return round_ if _inside(spec, round_, n_steps) else straight


def extreme_references(spec, n_steps: int, own: Trajectory) -> list[Trajectory]:
    """The corners of the spec's class a reviewer tries first: the spec's own circle ``own``,
    the fastest line, the fastest circle at the largest turn rate either way (its radius at
    least twice the offset ``a``) and the fastest figure-eight of the spec's radius; each
    checked inside the class on its samples (one that is not is left out).

    Parameters
    ----------
    spec : DesignSpec
        With ``references``.
    n_steps : int
    own : Trajectory
        The design's reference.

    Returns
    -------
    list of Trajectory
    """
    V, W = spec.references.speed_range[1], spec.references.turn_rate_max
    refs = [own, line(speed=V)]
    if W > 0:
        refs += [_circle(spec, V, W, 1.0), _circle(spec, V, W, -1.0)]
        eight = _eight(spec, spec.radius, V, 1.0, n_steps)
        refs += [] if eight is None else [eight]
    return [r for r in refs if _inside(spec, r, n_steps)]


def _circle(spec, v: float, rate: float, sign: float) -> Trajectory:
    """The circle whose chord is ``v T0``, turning by ``rate`` per second (lowered until its
    radius is at least twice the offset ``a``), clockwise for ``sign`` 1."""
    T0, a = spec.robot.T0, abs(spec.robot.a)
    if v * T0 / (2 * math.sin(rate * T0 / 2)) < 2 * a:
        rate = 2 * math.asin(min(1.0, v * T0 / (4 * a))) / T0
    return circle(v * T0 / (2 * math.sin(rate * T0 / 2)), sign * rate)


def _eight(spec, R: float, v: float, sign: float, n_steps: int) -> Trajectory | None:
    """Gerono's figure-eight of half-width ``R`` whose fastest chord is about ``v T0`` (``sqrt 2
    R |rate| T0``), slowed until it is inside the class (:func:`_slowed`)."""
    T0 = spec.robot.T0
    rate8 = 2 * math.asin(min(1.0, v * T0 / (2 * math.sqrt(2) * R))) / T0
    return _slowed(spec, lambda rate: figure_eight(R, sign * rate), rate8, n_steps)


def _smooth(spec, round_: Trajectory, unit, n_steps: int) -> Trajectory | None:
    """The circle ``round_`` with harmonics ``unit[j] WOBBLE R / n^2`` of order ``n = j + 2``,
    slowed until it is inside the class (:func:`_slowed`)."""
    R = round_.radius
    harmonics = [tuple(float(c) * WOBBLE * R / (j + 2) ** 2 for c in row)
                 for j, row in enumerate(unit)]
    return _slowed(spec, lambda rate: smooth_path(R, rate, harmonics), round_.rate, n_steps)


def _slowed(spec, make, rate: float, n_steps: int) -> Trajectory | None:
    """``make(rate)`` with its rate scaled down by 0.8 until its samples are inside the class
    (None after 30 tries)."""
    for _ in range(30):
        path = make(rate)
        if _inside(spec, path, n_steps):
            return path
        rate *= 0.8
    return None
