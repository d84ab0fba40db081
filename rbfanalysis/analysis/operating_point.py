"""Where a loop is linearized: :class:`LoopPoint` (the robot, gains, reference, direction of
travel, disturbances and a frozen compensator) and :class:`FrozenCompensator` (the RBF network
(19)-(21) with fixed weights and centres). The input of every linear analysis
(:mod:`rbfanalysis.analysis.linear`, :mod:`rbfanalysis.analysis.responses`,
:mod:`rbfanalysis.analysis.robustness`, :mod:`rbfanalysis.analysis.floquet`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..model.disturbances import Disturbances
from ..model.params import PAPER_GAINS, PIONEER_2DX, Gains, RobotParams
from ..model.trajectories import Trajectory, circle

__all__ = ["DIRECTIONS", "FrozenCompensator", "LoopPoint"]


DIRECTIONS = ("forward", "backward")
"""Direction of travel at the fixed point: facing the reference's velocity, or reversing."""



@dataclass(frozen=True)
class FrozenCompensator:
    """RBF weights and centres held constant (eqs. 19-21 with no adaptation).

    Parameters
    ----------
    weights : tuple of tuple of float
        ``w``, shape (M, 2).
    centres : tuple of tuple of float
        ``c``, shape (M, P) with ``P = gains.pattern_size``.
    """

    weights: tuple
    centres: tuple

    def __post_init__(self):
        W = np.asarray(self.weights, dtype=float)
        C = np.asarray(self.centres, dtype=float)
        if W.ndim != 2 or W.shape[1] != 2 or W.shape[0] < 1:
            raise ValueError(f"weights must have shape (M, 2); got {W.shape}")
        if C.ndim != 2 or C.shape[0] != W.shape[0]:
            raise ValueError(f"centres must have shape (M, P) with M = {W.shape[0]}; got {C.shape}")
        if not (np.all(np.isfinite(W)) and np.all(np.isfinite(C))):
            raise ValueError("weights and centres must be finite")
        object.__setattr__(self, "weights", tuple(map(tuple, W.tolist())))
        object.__setattr__(self, "centres", tuple(map(tuple, C.tolist())))

    @property
    def M(self) -> int:
        """Number of neurons."""
        return len(self.weights)


@dataclass(frozen=True)
class LoopPoint:
    """What a linearization needs: the nominal robot, gains, reference and the true plant.

    Parameters
    ----------
    robot : RobotParams
        The nominal robot (the controller's model), with ``a`` and ``T0``.
    gains : Gains
        Controller gains (only ``k_x k_y l_x l_y k_v k_w`` and, with a compensator, ``t_a t_b
        Gamma`` matter).
    trajectory : Trajectory
        ``"circle"``, ``"line"`` or ``"setpoint"`` (the figure-eight: use :func:`floquet`).
    disturbances : Disturbances
        Only ``payload`` and ``param_error`` (the true theta) are used.
    direction : str
        ``"forward"`` or ``"backward"`` (see :data:`DIRECTIONS`).
    tanh_sign : int
        Sign s of the tanh term of (7) (+1, the printed (7)).
    compensator : FrozenCompensator, optional
        RBF compensator on with frozen weights; None: off.
    heading : float
        Heading at a set-point, rad (the set-point leaves it free).
    learning_gain : float, optional
        With the quasi-static model of the learning law (see
        :func:`rbfanalysis.symbolic.loop.closed_loop_map`): the integral gain
        ``G = eta ||xi||^2`` (>= 0; at most ``eta M``); None: no learning.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> op = rbf.LoopPoint(trajectory=rbf.line(speed=0.1))
    >>> op.true_robot.theta == op.robot.theta
    True
    """

    robot: RobotParams = PIONEER_2DX
    gains: Gains = PAPER_GAINS
    trajectory: Trajectory = field(default_factory=circle)
    disturbances: Disturbances = field(default_factory=Disturbances)
    direction: str = "forward"
    tanh_sign: int = 1
    compensator: FrozenCompensator | None = None
    heading: float = 0.0
    learning_gain: float | None = None

    def __post_init__(self):
        for name, cls in (("robot", RobotParams), ("gains", Gains), ("trajectory", Trajectory),
                          ("disturbances", Disturbances)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} must be a {cls.__name__}")
        if self.trajectory.kind in ("figure_eight", "smooth"):
            raise ValueError(f"trajectory kind {self.trajectory.kind!r} has no fixed point in a "
                             "moving frame; use rbfanalysis.floquet for periodic references")
        if self.direction not in DIRECTIONS:
            raise ValueError(f"direction must be one of {DIRECTIONS}; got {self.direction!r}")
        if self.tanh_sign not in (1, -1):
            raise ValueError(f"tanh_sign must be +1 or -1; got {self.tanh_sign!r}")
        if self.compensator is not None:
            if not isinstance(self.compensator, FrozenCompensator):
                raise ValueError("compensator must be a FrozenCompensator or None")
            P = len(self.compensator.centres[0])
            if P != self.gains.pattern_size:
                raise ValueError(f"compensator centres must have gains.pattern_size = "
                                 f"{self.gains.pattern_size} columns; got {P}")
        if not math.isfinite(float(self.heading)):
            raise ValueError(f"heading must be finite; got {self.heading!r}")
        if self.learning_gain is not None and not (math.isfinite(float(self.learning_gain))
                                                   and self.learning_gain >= 0):
            raise ValueError(f"learning_gain must be a finite number >= 0 or None; got "
                             f"{self.learning_gain!r}")

    @property
    def true_robot(self) -> RobotParams:
        """The plant: nominal theta with the payload and the relative error."""
        return self.robot.with_theta(self.disturbances.true_theta(self.robot.theta))

    def replace(self, **changes) -> LoopPoint:
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            New values of fields, by name (validated as on construction).

        Returns
        -------
        LoopPoint
        """
        return replace(self, **changes)
