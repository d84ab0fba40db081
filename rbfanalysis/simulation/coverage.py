"""What a certificate covers, checked where runs happen: a scenario that leaves the covered set
(a longer delay, a payload or theta outside the box, more noise or slip than bounded, more
friction, a reference faster, sharper or accelerating more than its class), or a run that leaves the premise its proof rests on, gives a :class:`CoverageWarning`
(and the reasons in the JSON of ``simulate``).

The covered set itself is the spec's (:meth:`rbfanalysis.DesignSpec.covered_set`), carried by
the scenarios a design makes (:meth:`rbfanalysis.GainDesign.scenario`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..model.disturbances import Payload, payload_theta
from ..model.trajectories import ReferenceClass, path_measures

__all__ = ["CoverageWarning", "CoveredSet", "initial_state", "start_on", "scenario_outside",
           "run_outside", "warn_outside"]


class CoverageWarning(UserWarning):
    """A run outside what its design's certificate covers: its bounds do not apply."""


@dataclass(frozen=True)
class CoveredSet:
    """The set of runs a certificate covers (a spec's, see the module docstring).

    Attributes
    ----------
    theta : tuple of 6 float
        The nominal robot's theta.
    payload_range : tuple of 2 float
        Payload masses covered, kg.
    theta_rel_error : float
        Relative error of each theta_i covered (about the loaded robot's).
    friction : tuple of 4 float
        Largest ``(coulomb_v, viscous_v, coulomb_w, viscous_w)``.
    slip : tuple of 3 float
        Largest slip ratio and the random slip's standard deviations (longitudinal, lateral),
        bounded at ``slip_bound`` standard deviations.
    slip_bound : float
        The random slip's bound, standard deviations.
    noise_max : float
        Largest position noise per axis, m (its standard deviation times its bound).
    delay_steps : int
        Largest constant command delay, samples.
    velocity_limits : tuple of 2 float or None
        The premise's ``max |v|``, ``max |omega|`` (m/s, rad/s), or None when no proof gives one.
    references : ReferenceClass or None
        The references covered (the proof uses their largest speed, turn rate and
        acceleration); None: any.
    """

    theta: tuple
    payload_range: tuple
    theta_rel_error: float
    friction: tuple
    slip: tuple
    slip_bound: float
    noise_max: float
    delay_steps: int
    velocity_limits: tuple | None = None
    references: ReferenceClass | None = None


def initial_state(r0, psi: float, robot) -> tuple[float, ...]:
    """A start in the proofs' initial set: the point of interest on the reference's first point,
    heading ``psi``, at the velocities that (7) commands there without error or noise (the state
    of a run whose past tracked the reference exactly: the error state 0).

    Parameters
    ----------
    r0 : array (2, 2)
        ``r_ref(0)``, ``r_ref(1)``, m.
    psi : float
        Heading, rad.
    robot : RobotParams
        Its ``a`` and ``T0``.

    Returns
    -------
    tuple of 5 float
        ``(r_x, r_y, psi, v, w)``.
    """
    dx, dy = (np.asarray(r0[1]) - np.asarray(r0[0])) / robot.T0
    c, s = math.cos(psi), math.sin(psi)
    return (float(r0[0][0]), float(r0[0][1]), float(psi), c * dx + s * dy,
            (-s * dx + c * dy) / robot.a)


def start_on(trajectory, robot, heading_error: float = 0.0) -> tuple[float, ...]:
    """:func:`initial_state` on ``trajectory``: its first two samples, the heading along its
    first step plus ``heading_error`` (rad).

    Parameters
    ----------
    trajectory : Trajectory
    robot : RobotParams
    heading_error : float

    Returns
    -------
    tuple of 5 float

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> x0 = start_on(rbf.line(speed=0.1), rbf.PIONEER_2DX)
    >>> [round(float(v), 12) for v in x0]
    [0.0, 0.0, 0.0, 0.1, 0.0]
    """
    r0 = trajectory.samples(1, robot.T0)
    return initial_state(r0, math.atan2(*(r0[1] - r0[0])[::-1]) + heading_error, robot)


def scenario_outside(covered: CoveredSet, scenario) -> tuple[str, ...]:
    """Why ``scenario`` is outside ``covered`` (empty when it is inside).

    Parameters
    ----------
    covered : CoveredSet
    scenario : Scenario

    Returns
    -------
    tuple of str
        One reason per way out, in words with the numbers.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> from rbfanalysis.simulation.coverage import CoveredSet, scenario_outside
    >>> cov = CoveredSet(rbf.PIONEER_2DX.theta, (0.0, 6.0), 0.1, (0.05, 0.1, 0.1, 0.1),
    ...                  (0.02, 2e-4, 2e-4), 3.0, 0.003, 0)
    >>> sc = rbf.Scenario(disturbances=rbf.Disturbances(delay=2))
    >>> scenario_outside(cov, sc)
    ('command delay 2 samples > delay_steps = 0',)
    """
    dist = scenario.disturbances
    out = []
    if dist.delay > covered.delay_steps:
        out.append(f"command delay {dist.delay} samples > delay_steps = {covered.delay_steps}")
    lo, hi = covered.payload_range
    mass = dist.payload.mass if dist.payload is not None else 0.0
    if not lo - 1e-12 <= mass <= hi + 1e-12:
        out.append(f"payload {mass:g} kg outside payload_range [{lo:g}, {hi:g}] kg")
    th0 = np.asarray(covered.theta, dtype=float)
    if not np.array_equal(np.asarray(scenario.robot.theta, dtype=float), th0):
        out.append("the controller's nominal theta is not the design's")
    # the true theta against the box about the spec's loaded robot (its payload model: a payload
    # placed otherwise moves theta3 and theta5 out of it)
    base = payload_theta(th0, Payload(mass=mass)) if mass > 0 else th0
    th_true = np.asarray(scenario.robot.theta, dtype=float)
    if dist.payload is not None:
        th_true = payload_theta(th_true, dist.payload)
    th_true = th_true * (1 + np.asarray(dist.param_error, dtype=float))
    rel = np.abs(th_true - base) / np.maximum(np.abs(base), 1e-300)
    bad = [i for i in range(6) if rel[i] > covered.theta_rel_error + 1e-9]
    if bad:
        names = ", ".join(f"theta{i + 1} {th_true[i]:.4g} ({rel[i]:.1%} off)" for i in bad)
        out.append(f"{names} outside the +-{covered.theta_rel_error:.0%} box")
    if dist.friction is not None:
        got = dist.friction.as_tuple()
        if any(g > c * (1 + 1e-9) + 1e-15 for g, c in zip(got, covered.friction)):
            out.append(f"friction {got} above the covered {covered.friction}")
    if dist.slip is not None:
        sl = dist.slip
        r, sl_long, sl_lat = covered.slip
        if (sl.ratio > r * (1 + 1e-9) or sl.std_longitudinal * sl.bound
                > sl_long * covered.slip_bound * (1 + 1e-9)
                or sl.std_lateral * sl.bound > sl_lat * covered.slip_bound * (1 + 1e-9)):
            out.append("slip above the covered (ratio or bounded random slip)")
    if dist.noise is not None:
        nz = dist.noise
        if nz.heading > 0 or nz.linear > 0 or nz.angular > 0:
            out.append("noise on the heading or the velocities (only position noise is covered)")
        if nz.position > 0 and nz.position * nz.bound > covered.noise_max * (1 + 1e-9):
            bound = nz.position * nz.bound
            out.append(f"position noise up to {bound:.3g} m above the covered "
                       f"{covered.noise_max:.3g} m" if math.isfinite(bound)
                       else "unbounded (Gaussian) position noise")
    if scenario.fidelity != "euler":
        out.append(f"plant fidelity {scenario.fidelity!r} (the proof is of the Euler model)")
    if covered.references is not None and scenario.trajectory.kind != "setpoint":
        # the proof uses the class's largest speed, turn and acceleration (not its V_min)
        cls = covered.references
        upper = ReferenceClass((0.0, cls.speed_range[1]), cls.turn_rate_max,
                               cls.acceleration_max)
        T0 = scenario.robot.T0
        out.extend(upper.outside(path_measures(scenario.trajectory.samples(scenario.n_steps, T0),
                                               T0)))
    return tuple(out)


def run_outside(covered: CoveredSet, v_range, w_range, saturated_fraction) -> tuple[str, ...]:
    """Why a finished run left the premise of the proof (empty when it did not).

    Parameters
    ----------
    covered : CoveredSet
    v_range, w_range : pair of float
        The run's smallest and largest v (m/s) and omega (rad/s).
    saturated_fraction : float
        Share of the samples with a saturated command.

    Returns
    -------
    tuple of str
    """
    out = []
    if saturated_fraction > 0:
        out.append(f"the command saturated in {saturated_fraction:.1%} of the samples")
    if covered.velocity_limits is not None:
        V, W = covered.velocity_limits
        if max(abs(v_range[0]), abs(v_range[1])) > V:
            out.append(f"|v| reached {max(map(abs, v_range)):.3g} m/s > the premise's {V:.3g}")
        if max(abs(w_range[0]), abs(w_range[1])) > W:
            out.append(f"|w| reached {max(map(abs, w_range)):.3g} rad/s > the premise's "
                       f"{W:.3g}")
    return tuple(out)


def warn_outside(reasons, what: str = "the scenario") -> None:
    """A :class:`CoverageWarning` listing ``reasons`` (nothing when there are none).

    Parameters
    ----------
    reasons : sequence of str
    what : str
        What is outside (for the message).
    """
    if reasons:
        warnings.warn(f"{what} is outside what its design's certificate covers: "
                      + "; ".join(reasons), CoverageWarning, stacklevel=3)
