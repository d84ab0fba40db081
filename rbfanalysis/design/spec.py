"""What a design must achieve and the set of conditions its certificate covers
(:class:`DesignSpec`; its TOML form is :mod:`rbfanalysis.design.spec_file`).

The covered set: the nominal robot with a payload in ``payload_range`` and each theta_i off by at
most ``theta_rel_error``; Coulomb and viscous friction up to ``friction``; wheel slip up to
``slip``; position noise of standard deviation ``position_noise``, bounded at ``noise_bound``
standard deviations; a command delay of 0 to ``delay_steps`` samples; the circle (59) of
``radius`` and ``rate``, or the class of references ``references`` that holds it; the Euler model
(4)-(5). The operating premise (where the model error
is bounded, see :mod:`rbfanalysis.design.certificate`): body velocities within ``velocity_margin``
of the reference's steady ones and velocity changes per sample within the robot's
``acceleration_limits``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .._checks import in_range, integer, nonnegative, numbers, positive, shown
from ..analysis.operating_point import LoopPoint
from ..control.compensator import UPDATE_LAWS
from ..model.disturbances import PAYLOAD_MAX, Disturbances, Noise, Payload, Slip, payload_theta
from ..model.params import PIONEER_2DX, RobotParams
from ..model.plant import Friction
from ..model.trajectories import PathMeasures, ReferenceClass, circle
from ..simulation.coverage import CoveredSet

__all__ = ["OBJECTIVES", "CONDITION_FORMS", "PAPER_RATE", "DesignSpec", "DEFAULT_SPEC",
           "RADIUS_MAX"]

OBJECTIVES = ("largest_eta", "smallest_bound", "fastest_decay", "weighted")
"""What the synthesis optimises among the designs that meet the spec."""
CONDITION_FORMS = ("corrected", "printed")
"""The derivation's conditions, or the paper's as printed (for comparison)."""
PAPER_RATE = 0.03 * math.pi
"""The angular rate of the paper's circle (59), rad/s (a lap of 66.7 s)."""
RADIUS_MAX = 1e7
"""Largest radius of the reference circle, m (10,000 km: a reference beyond the robot's limits
is explained by the synthesis; a radius far above this ends in overflows, not in an
explanation)."""


@dataclass(frozen=True)
class DesignSpec:
    """What the gains must achieve, and the set of conditions the certificate covers.

    Parameters
    ----------
    robot : RobotParams
        Nominal robot (its ``v_max``, ``w_max`` are the command limits).
    payload_range : tuple of float
        Payload masses the design must cover, kg (0 <= min <= max).
    theta_rel_error : float
        Half-width of the box of relative errors of each theta_i, in [0, 1).
    radius, rate : float
        Reference circle (59): radius in m (> the point offset ``robot.a``) and angular rate in
        rad/s (> 0).
    max_initial_error : float
        Largest position error for which the kinematic commands must stay within the limits, m
        (> 0).
    M : int
        Number of RBF neurons (>= 1); the bounds use ``||xi||^2 <= M``.
    position_bound_target : float
        Largest acceptable certified ultimate bound on ``||h~||``, m (> 0).
    decay_target : float
        Largest acceptable contraction factor per sample of the position and velocity loops, in
        (0, 1).
    objective : str
        One of :data:`OBJECTIVES`: ``"largest_eta"`` (default: fastest learning that meets the
        targets), ``"smallest_bound"``, ``"fastest_decay"``, ``"weighted"``.
    weights : tuple of 3 float
        Weights of the ``"weighted"`` objective on bound/target, decay and -eta Omega_1 (>= 0).
    conditions : str
        ``"corrected"`` (the derivation's, default) or ``"printed"`` (the paper's as printed).
    margin : float
        Margin the solver keeps on every inequality, relative to its limit (absolute where the
        limit is 0), > 0.
    position_gain_range : tuple of float
        Range allowed for k_x and k_y, within [0, 1].
    update_law : str
        The compensator's learning law, one of :data:`rbfanalysis.control.UPDATE_LAWS`; the
        certified bounds need ``"projection"`` (the default), which proves their hypothesis.
    weight_bound : tuple of 2 float, optional
        Radius W of the projection per channel, command units. Default: the largest model error on
        the steady circle over the uncertainty set, divided by sqrt(M) (what M neurons with
        activations near 1 need to cancel it).
    tanh_sign : int, optional
        Sign of the tanh term of (7); None (default) lets the synthesis choose (+1 is the printed
        (7); it does not survive one sample of delay).
    delay_steps : int
        Largest command delay covered, samples (>= 0). Default 0: the certificate's proof
        (:mod:`rbfanalysis.design.proof`) of a delayed loop was not found for the default robot
        and target with one sample of delay (the comparison system's bounds exceed the target
        and its SDP is not verified): a spec asking for a delay gets the proof attempted and
        an explained failure.
    position_noise : float
        Standard deviation of the position measurement noise, m (>= 0).
    noise_bound : float
        The noise is bounded at this many standard deviations (> 0): a worst-case bound covers
        only bounded noise; the simulations of the design clip their draws there.
    command_noise_limit : tuple of 2 float
        Largest standard deviation of v_ref (m/s) and omega_ref (rad/s) that the position noise
        may cause (linearized loop, H2 norm), > 0.
    friction : Friction
        Largest Coulomb and viscous friction covered (default: the paper experiment's).
    slip : Slip
        Largest wheel slip covered: ratio and random slip velocities, bounded at ``slip.bound``
        standard deviations (default: the paper experiment's, bounded at 3).
    velocity_margin : tuple of 2 float
        The operating premise: body velocities within this of the reference's steady ones, m/s
        and rad/s (> 0).
    acceleration_limits : tuple of 2 float
        The operating premise: velocity changes per sample within ``T0`` times these, m/s^2 and
        rad/s^2 (> 0; default the Pioneer's 0.3 m/s^2 and 100 deg/s^2).
    references : ReferenceClass, optional
        The references covered (:class:`rbfanalysis.ReferenceClass`: speed range, turn rate,
        acceleration, per sample); it must hold the circle ``radius``, ``rate`` (on which the
        gains are synthesized). Default None: the circle alone. The proof bounds its remainders
        by the class; the comparison chain's model error is taken over its speeds and turn
        rates; the Monte Carlo draws circles, figure-eights, lines and smooth random paths
        inside it.
    """

    robot: RobotParams = PIONEER_2DX
    payload_range: tuple[float, float] = (0.0, 6.0)
    theta_rel_error: float = 0.1
    radius: float = 0.75
    rate: float = PAPER_RATE
    max_initial_error: float = 0.01
    M: int = 10
    position_bound_target: float = 0.1
    decay_target: float = 0.95
    objective: str = "largest_eta"
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    conditions: str = "corrected"
    margin: float = 1e-3
    position_gain_range: tuple[float, float] = (0.0, 1.0)
    update_law: str = "projection"
    weight_bound: tuple[float, float] | None = None
    tanh_sign: int | None = None
    delay_steps: int = 0
    position_noise: float = 0.001
    noise_bound: float = 3.0
    command_noise_limit: tuple[float, float] = (0.05, 0.25)
    friction: Friction = field(default_factory=lambda: Friction(0.05, 0.1, 0.1, 0.1))
    slip: Slip = field(default_factory=lambda: Slip(0.02, 2e-4, 2e-4, bound=3.0))
    velocity_margin: tuple[float, float] = (0.1, 0.5)
    acceleration_limits: tuple[float, float] = (0.3, 1.745)
    references: ReferenceClass | None = None

    def __post_init__(self):
        if not isinstance(self.robot, RobotParams):
            raise ValueError(f"robot must be a RobotParams; got {type(self.robot).__name__}")
        lo, hi = numbers("payload_range", self.payload_range, 2,
                         lambda n, v: in_range(n, v, 0.0, PAYLOAD_MAX, low_open=False,
                                               high_open=False))
        if hi < lo:
            raise ValueError(f"payload_range[1] must be >= payload_range[0] = {lo:g}; got {hi!r}")
        object.__setattr__(self, "payload_range", (lo, hi))
        object.__setattr__(self, "theta_rel_error",
                           in_range("theta_rel_error", self.theta_rel_error, 0, 1, low_open=False))
        for name in ("radius", "rate", "max_initial_error", "position_bound_target", "margin"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        if self.radius > RADIUS_MAX:
            raise ValueError(f"radius must be at most {RADIUS_MAX:g} m; got "
                             f"{shown(self.radius)}")
        if self.radius <= abs(self.robot.a):
            raise ValueError(f"radius must exceed the point offset robot.a = {self.robot.a:g} m "
                             f"(the robot cannot follow a smaller circle); got "
                             f"{shown(self.radius)}")
        object.__setattr__(self, "decay_target", in_range("decay_target", self.decay_target, 0, 1))
        object.__setattr__(self, "M", integer("M", self.M, 1))
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}; got {self.objective!r}")
        if self.conditions not in CONDITION_FORMS:
            raise ValueError(f"conditions must be one of {CONDITION_FORMS}; got "
                             f"{self.conditions!r}")
        lo_k, hi_k = numbers("position_gain_range", self.position_gain_range, 2, nonnegative)
        in_range("position_gain_range[0]", lo_k, 0.0, 1.0, low_open=False)
        in_range("position_gain_range[1]", hi_k, lo_k, 1.0, high_open=False)
        object.__setattr__(self, "position_gain_range", (lo_k, hi_k))
        try:
            w = tuple(float(x) for x in self.weights)
        except (TypeError, ValueError):
            w = ()
        if len(w) != 3 or not all(math.isfinite(x) and x >= 0 for x in w):
            raise ValueError(f"weights must be 3 numbers >= 0; got {self.weights!r}")
        object.__setattr__(self, "weights", w)
        if self.update_law not in UPDATE_LAWS:
            raise ValueError(f"update_law must be one of {UPDATE_LAWS}; got {self.update_law!r}")
        if self.weight_bound is not None:
            object.__setattr__(self, "weight_bound",
                               numbers("weight_bound", self.weight_bound, 2, positive))
        if self.tanh_sign not in (None, 1, -1):
            raise ValueError(f"tanh_sign must be +1, -1 or none (the synthesis chooses); got "
                             f"{self.tanh_sign!r}")
        object.__setattr__(self, "delay_steps", integer("delay_steps", self.delay_steps, 0))
        if self.delay_steps > 5:
            raise ValueError(f"delay_steps must be in [0, 5] samples; got "
                             f"{shown(self.delay_steps)}")
        object.__setattr__(self, "position_noise", nonnegative("position_noise",
                                                               self.position_noise))
        object.__setattr__(self, "noise_bound", positive("noise_bound", self.noise_bound))
        for name in ("command_noise_limit", "velocity_margin", "acceleration_limits"):
            object.__setattr__(self, name, numbers(name, getattr(self, name), 2, positive))
        if not isinstance(self.friction, Friction):
            raise ValueError(f"friction must be a Friction; got {type(self.friction).__name__}")
        if not isinstance(self.slip, Slip) or not math.isfinite(self.slip.bound):
            raise ValueError("slip must be a Slip with a finite bound (a worst case covers only "
                             f"bounded slip); got {self.slip!r}")
        if self.references is not None:
            if not isinstance(self.references, ReferenceClass):
                raise ValueError(f"references must be a ReferenceClass; got "
                                 f"{type(self.references).__name__}")
            why = self.references.outside(self._circle_measures)
            if why:
                raise ValueError(f"references must hold the spec's circle (radius {self.radius:g}"
                                 f" m, rate {self.rate:g} rad/s): " + "; ".join(why))

    # --- the covered set ---------------------------------------------------------------------

    @property
    def noise_max(self) -> float:
        """The largest position noise per axis, m (``noise_bound`` standard deviations)."""
        return self.noise_bound * self.position_noise

    @property
    def steady_velocities(self) -> tuple[float, float]:
        """The body velocities ``(v*, w*)`` on the circle (59), m/s and rad/s: the point of
        interest runs at ``radius * rate`` clockwise, the wheel axle on a circle of radius
        ``sqrt(radius^2 - a^2)`` (continuous time; the sampled circle differs by O(T0^2))."""
        return (self.rate * math.sqrt(self.radius ** 2 - self.robot.a ** 2), -self.rate)

    @property
    def velocity_box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The operating premise's velocity ranges ``((v_lo, v_hi), (w_lo, w_hi))``: the steady
        velocities on the circle within ``velocity_margin``, widened by the reference class's
        speeds and turn rates (either way) when there is one."""
        (v, w), (dv, dw) = self.steady_velocities, self.velocity_margin
        v_lo, v_hi, w_lo, w_hi = v, v, w, w
        if self.references is not None:
            lo, hi = self.references.speed_range
            W_r = self.references.turn_rate_max
            v_lo, v_hi, w_lo, w_hi = min(v, lo), max(v, hi), min(w, -W_r), max(w, W_r)
        return (v_lo - dv, v_hi + dv), (w_lo - dw, w_hi + dw)

    @property
    def _circle_measures(self) -> PathMeasures:
        """The circle's :class:`~rbfanalysis.PathMeasures` in closed form (every chord
        :attr:`reference_step`, turning by ``rate T0``)."""
        V = self.reference_step / self.robot.T0
        return PathMeasures(V, V, self.rate, 0.0)

    @property
    def reference_step(self) -> float:
        """``||r_ref(k+1) - r_ref(k)||`` on the circle (59), m: the chord ``2 radius sin(rate T0 /
        2)`` that the reference advances per sample (the first term of the command (7))."""
        return 2 * self.radius * math.sin(self.rate * self.robot.T0 / 2)

    @property
    def reference_speed_max(self) -> float:
        """The reference class's largest displacement per sample over T0, m/s: ``|r_ref(k+1) -
        r_ref(k)| <= T0 V_r`` (``references.speed_range[1]``; without a class, the circle's
        chord over T0)."""
        return self.reference_class.speed_range[1]

    @property
    def reference_rate_max(self) -> float:
        """The reference class's largest turn of its displacement per sample over T0, rad/s
        (``references.turn_rate_max``; without a class, the circle's rate)."""
        return self.reference_class.turn_rate_max

    @property
    def reference_acceleration_max(self) -> float:
        """The reference class's largest change of the displacement's length per sample over
        T0^2, m/s^2 (``references.acceleration_max``; without a class 0: on a circle every
        chord is as long)."""
        return self.reference_class.acceleration_max

    @cached_property
    def reference_class(self) -> ReferenceClass:
        """The references covered: ``references``, or the circle's own class."""
        if self.references is not None:
            return self.references
        m = self._circle_measures
        return ReferenceClass((m.speed_min, m.speed_max), m.turn_rate_max, 0.0)

    @property
    def step_limits(self) -> tuple[float, float]:
        """The operating premise's velocity changes per sample, ``T0 * acceleration_limits``."""
        T0 = self.robot.T0
        return (T0 * self.acceleration_limits[0], T0 * self.acceleration_limits[1])

    def uncertainty_points(self) -> list[tuple[float, np.ndarray]]:
        """The vertices of the uncertainty set: (payload mass, true theta) pairs.

        Returns
        -------
        list of (float, ndarray of shape (6,))
            The rows of :attr:`uncertainty_vertices`: mass in kg and the true theta.

        Examples
        --------
        >>> import rbfanalysis as rbf
        >>> len(rbf.DEFAULT_SPEC.uncertainty_points())  # 2 payload ends x 2^6 corners
        128
        """
        return [(m, th) for m, th in zip(*self.uncertainty_vertices)]

    @property
    def payload_ends(self) -> tuple[float, ...]:
        """The distinct ends of ``payload_range``, ascending, kg."""
        return tuple(sorted(set(self.payload_range)))

    def operating_point(self, gains, tanh_sign: int, delay: int = 0, mass: float = 0.0,
                        param_error=(0.0,) * 6, learning_gain: float | None = None):
        """The linearization point of the spec's circle for ``gains``.

        Parameters
        ----------
        gains : Gains
        tanh_sign : int
            Sign of the tanh term of (7), +1 or -1.
        delay : int
            Command delay, samples.
        mass : float
            Payload, kg (0: none).
        param_error : tuple of 6 float
            Relative errors of the true theta.
        learning_gain : float, optional
            Gain of the quasi-static learning law (None: compensator off).

        Returns
        -------
        LoopPoint
        """
        return LoopPoint(robot=self.robot, gains=gains, tanh_sign=tanh_sign,
                         trajectory=circle(self.radius, self.rate),
                         disturbances=Disturbances(
                             payload=Payload(mass=mass) if mass > 0 else None,
                             param_error=tuple(param_error), delay=delay),
                         learning_gain=learning_gain)

    def covered_set(self, velocity_limits=None) -> CoveredSet:
        """The set of runs a certificate of this spec covers, for the checks of
        :mod:`rbfanalysis.simulation.coverage`.

        Parameters
        ----------
        velocity_limits : pair of float, optional
            The proof's premise ``max |v|``, ``max |omega|`` (m/s, rad/s).

        Returns
        -------
        CoveredSet

        Examples
        --------
        >>> import rbfanalysis as rbf
        >>> rbf.DEFAULT_SPEC.covered_set().delay_steps
        0
        """
        sl = self.slip
        return CoveredSet(tuple(self.robot.theta), self.payload_range, self.theta_rel_error,
                          self.friction.as_tuple(), (sl.ratio, sl.std_longitudinal,
                                                     sl.std_lateral), sl.bound, self.noise_max,
                          self.delay_steps,
                          None if velocity_limits is None else tuple(velocity_limits),
                          self.reference_class)

    def disturbances(self, base: Disturbances | None = None, **changes) -> Disturbances:
        """The disturbances of a run in the covered set: ``base`` with the spec's position noise
        (``position_noise``, clipped at ``noise_bound`` standard deviations), its command delay
        (``delay_steps``) and, on ``base``'s slip or a ``slip`` of ``changes``, its slip bound
        (``slip.bound``); then ``changes``. The one translation of a spec into
        :class:`~rbfanalysis.Disturbances` (the design's scenario, the Monte Carlo draws, the
        paper's experiment with a design).

        Parameters
        ----------
        base : Disturbances, optional
            What the run has besides the covered noise and delay (payload, friction, slip, ...);
            default: nothing else.
        **changes
            Fields of :class:`~rbfanalysis.Disturbances` to set (``delay`` replaces the spec's; a
            ``slip`` gets the spec's bound).

        Returns
        -------
        Disturbances

        Raises
        ------
        ValueError
            If ``base`` is not a Disturbances, or a change is out of its range.
        TypeError
            If a change names no field of :class:`~rbfanalysis.Disturbances`.

        Examples
        --------
        >>> import rbfanalysis as rbf
        >>> d = rbf.DEFAULT_SPEC.disturbances(delay=0)
        >>> d.delay, d.noise.position == rbf.DEFAULT_SPEC.position_noise
        (0, True)
        """
        if base is not None and not isinstance(base, Disturbances):
            raise ValueError(f"base must be a Disturbances; got {type(base).__name__}")
        slip = changes.pop("slip", None if base is None else base.slip)
        covered = {"noise": Noise(position=self.position_noise, bound=self.noise_bound),
                   "delay": self.delay_steps}
        if slip is not None:
            covered["slip"] = replace(slip, bound=self.slip.bound)
        return replace(Disturbances() if base is None else base, **(covered | changes))

    @cached_property
    def uncertainty_vertices(self) -> tuple[np.ndarray, np.ndarray]:
        """Payload masses (n,) and true thetas (n, 6) at the vertices of the uncertainty set:
        both ends of the payload range times the 64 corners of the theta box."""
        th0 = np.asarray(self.robot.theta)
        corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T
        masses, thetas = [], []
        for m in self.payload_ends:
            base = payload_theta(th0, Payload(mass=m)) if m > 0 else th0
            for c in corners:
                masses.append(m)
                thetas.append(base * (1 + self.theta_rel_error * c))
        return np.array(masses), np.array(thetas)

    def replace(self, **changes) -> DesignSpec:
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            New values of fields, by name (validated as on construction).

        Returns
        -------
        DesignSpec

        Raises
        ------
        ValueError
            If a new value is out of its range.
        TypeError
            If a name is not a field of the spec.

        Examples
        --------
        >>> import rbfanalysis as rbf
        >>> rbf.DEFAULT_SPEC.replace(delay_steps=1).delay_steps
        1
        """
        return replace(self, **changes)


DEFAULT_SPEC = DesignSpec()
"""The paper's robot and experiment: Pioneer 2-DX, payload 0-6 kg, theta within 10 %, circle
(59), friction and slip of the simulated experiment, 1 mm position noise, one sample of delay."""
