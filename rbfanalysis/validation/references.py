"""The references of a Monte Carlo whose spec has a reference class
(:class:`rbfanalysis.ReferenceClass`): circles, figure-eights (Gerono's curve) and lines drawn
inside it, each checked on its own samples by the measures the certificate's proof uses
(:func:`rbfanalysis.path_measures`)."""

from __future__ import annotations

import math

import numpy as np

from ..model.trajectories import Trajectory, circle, figure_eight, line, path_measures

__all__ = ["REFERENCE_KINDS", "draw_reference"]


REFERENCE_KINDS = ("circle", "figure_eight", "line")
"""The references :func:`draw_reference` draws, each with probability 1/3."""


def _inside(spec, traj: Trajectory, n_steps: int) -> bool:
    T0 = spec.robot.T0
    return not spec.references.outside(path_measures(traj.samples(n_steps, T0), T0))


def draw_reference(spec, rng: np.random.Generator, n_steps: int) -> Trajectory:
    """A reference inside the spec's class (``spec.references``) for a run of ``n_steps``.

    A kind of :data:`REFERENCE_KINDS` and a speed ``v`` uniform in the class's range; a line
    along a uniform heading; a circle turning either way at a rate uniform between 0.2 and 1
    times the class's (capped so that its radius is at least twice the point offset ``a``), its
    chord ``v T0``; a figure-eight (Gerono) of half-width 0.5-1.5 times the spec's radius whose
    fastest chord is ``v T0``, its rate scaled down by 0.8 until its samples are inside the class.
    Every reference returned is checked inside the class on its own ``n_steps + 3`` samples
    (:func:`rbfanalysis.path_measures`); a figure-eight that cannot be (its slowest part below
    the class's speeds) becomes the circle of the same draw, a circle that cannot the line.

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
    T0, a = spec.robot.T0, abs(spec.robot.a)
    kind = REFERENCE_KINDS[int(rng.integers(0, len(REFERENCE_KINDS)))]
    v = float(rng.uniform(*cls.speed_range))
    heading = float(rng.uniform(-math.pi, math.pi))
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    rate_share, width = float(rng.uniform(0.2, 1.0)), float(rng.uniform(0.5, 1.5))
    straight = line(speed=v, heading=heading)
    if kind == "line" or cls.turn_rate_max == 0:
        return straight
    # the circle: chord v T0 at the drawn rate, radius >= 2 a
    rate = rate_share * cls.turn_rate_max
    if v * T0 / (2 * math.sin(rate * T0 / 2)) < 2 * a:
        rate = 2 * math.asin(min(1.0, v * T0 / (4 * a))) / T0
    radius = v * T0 / (2 * math.sin(rate * T0 / 2))
    round_ = circle(radius, sign * rate)
    if kind == "figure_eight":
        R = width * spec.radius
        # the fastest chord of Gerono's curve is about sqrt(2) R |rate| T0: start there
        rate8 = 2 * math.asin(min(1.0, v * T0 / (2 * math.sqrt(2) * R))) / T0
        for _ in range(30):
            eight = figure_eight(R, sign * rate8)
            if _inside(spec, eight, n_steps):
                return eight
            rate8 *= 0.8
    return round_ if _inside(spec, round_, n_steps) else straight
