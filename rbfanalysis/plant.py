"""The unicycle plant with a point of interest, eqs. (1)-(2) and their Euler form (4)-(5).

State ``x = [r_x, r_y, psi, v, w]`` (m, m, rad, m/s, rad/s), input ``u = [v_ref, w_ref]``.

Three fidelities:

``"euler"``
    The discrete model (4)-(5), with the disturbances entering as in the continuous model scaled
    by T0::

        r_x+ = r_x + T0 (v cos psi - a w sin psi + d_rx)
        r_y+ = r_y + T0 (v sin psi + a w cos psi + d_ry)
        psi+ = psi + T0 w
        v+   = v + T0 (theta3/theta1 w^2 - theta4/theta1 v + v_ref/theta1 + d_v)
        w+   = w + T0 (-theta5/theta2 v w - theta6/theta2 w + w_ref/theta2 + d_w)

    In the Omega of :func:`rbfanalysis.omega_from_theta` this is eq. (5) with the sign of
    Omega_5 corrected.
``"continuous"``
    Eqs. (1)-(2) integrated between samples with the command held (zero-order hold) by a
    fixed-step classical Runge-Kutta 4 with ``substeps`` steps per sample (checked against
    :func:`scipy.integrate.solve_ivp` in the tests).
``"kinematic"``
    Perfect velocity tracking: the pose follows (4) driven directly by the command and the
    velocity state is set to the command, ``v(k+1) = u(k)``. The assumption under which the
    closed loop (8) is derived.

The disturbances are the slip velocities ``d_rx, d_ry`` of eq. (1) (m/s, an input per sample)
and the friction accelerations ``d_v, d_w`` of eq. (2) (m/s^2, rad/s^2), Coulomb plus viscous,
``d_v = -(c_v sign(v) + b_v v)`` and ``d_w = -(c_w sign(w) + b_w w)``.

The functions with a leading underscore are written once over a small math namespace
(:data:`NUMPY_OPS` for numbers and numpy arrays, :data:`CASADI_OPS` for ``casadi.SX``) so that
the per-step numpy objects and the compiled CasADi simulation run the same code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import integer, nonnegative
from .params import RobotParams

__all__ = [
    "FIDELITIES",
    "Friction",
    "Plant",
    "euler_step",
    "continuous_rhs",
    "rk4_step",
]

FIDELITIES = ("euler", "continuous", "kinematic")
"""Plant fidelities accepted by :class:`Plant` and the scenarios."""


class _NumpyOps:
    """Math namespace for floats and numpy arrays (elementwise)."""

    name = "numpy"
    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    tanh = staticmethod(np.tanh)
    exp = staticmethod(np.exp)
    sqrt = staticmethod(np.sqrt)
    sign = staticmethod(np.sign)
    fmin = staticmethod(np.minimum)
    fmax = staticmethod(np.maximum)

    @staticmethod
    def if_else(cond, a, b):
        return np.where(cond, a, b)

    @staticmethod
    def ge(a, b):
        return np.asarray(a) >= b


class _CasadiOps:
    """Math namespace for ``casadi.SX`` scalars (imported lazily)."""

    name = "casadi"

    def __getattr__(self, item):
        import casadi as ca
        table = {"cos": ca.cos, "sin": ca.sin, "tanh": ca.tanh, "exp": ca.exp, "sqrt": ca.sqrt,
                 "sign": ca.sign, "fmin": ca.fmin, "fmax": ca.fmax,
                 "if_else": lambda c, a, b: ca.if_else(c, a, b),
                 "ge": lambda a, b: a >= b}
        if item not in table:
            raise AttributeError(item)
        return table[item]


NUMPY_OPS = _NumpyOps()
CASADI_OPS = _CasadiOps()


@dataclass(frozen=True)
class Friction:
    """Coulomb plus viscous friction, the delta_v, delta_w of eq. (2).

    ``d_v = -(coulomb_v sign(v) + viscous_v v)``, ``d_w = -(coulomb_w sign(w) + viscous_w w)``.

    Parameters
    ----------
    coulomb_v : float
        Coulomb (dry) friction of the linear motion as an acceleration, m/s^2 (>= 0).
    viscous_v : float
        Viscous friction of the linear motion, 1/s (>= 0).
    coulomb_w : float
        Coulomb friction of the rotation, rad/s^2 (>= 0).
    viscous_w : float
        Viscous friction of the rotation, 1/s (>= 0).
    """

    coulomb_v: float = 0.0
    viscous_v: float = 0.0
    coulomb_w: float = 0.0
    viscous_w: float = 0.0

    def __post_init__(self):
        for name in ("coulomb_v", "viscous_v", "coulomb_w", "viscous_w"):
            object.__setattr__(self, name, nonnegative(name, getattr(self, name)))

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(coulomb_v, viscous_v, coulomb_w, viscous_w)``."""
        return (self.coulomb_v, self.viscous_v, self.coulomb_w, self.viscous_w)


# --- backend-generic kernels (lists of scalars) ------------------------------------------------

def _rhs(xp, x, u, th, a, slip, fric):
    """Right-hand side of eqs. (1)-(2) with slip ``(d_rx, d_ry)`` and friction coefficients."""
    _, _, psi, v, w = x
    t1, t2, t3, t4, t5, t6 = th
    cv, bv, cw, bw = fric
    c, s = xp.cos(psi), xp.sin(psi)
    d_v = -(cv * xp.sign(v) + bv * v)
    d_w = -(cw * xp.sign(w) + bw * w)
    return [v * c - a * w * s + slip[0],
            v * s + a * w * c + slip[1],
            w,
            t3 / t1 * w * w - t4 / t1 * v + u[0] / t1 + d_v,
            -t5 / t2 * v * w - t6 / t2 * w + u[1] / t2 + d_w]


def _euler(xp, x, u, th, a, T0, slip, fric):
    f = _rhs(xp, x, u, th, a, slip, fric)
    return [xi + T0 * fi for xi, fi in zip(x, f)]


def _rk4(xp, x, u, th, a, T0, slip, fric, substeps):
    h = T0 / substeps
    for _ in range(substeps):
        k1 = _rhs(xp, x, u, th, a, slip, fric)
        k2 = _rhs(xp, [xi + h / 2 * ki for xi, ki in zip(x, k1)], u, th, a, slip, fric)
        k3 = _rhs(xp, [xi + h / 2 * ki for xi, ki in zip(x, k2)], u, th, a, slip, fric)
        k4 = _rhs(xp, [xi + h * ki for xi, ki in zip(x, k3)], u, th, a, slip, fric)
        x = [xi + h / 6 * (p + 2 * q + 2 * r + s) for xi, p, q, r, s in zip(x, k1, k2, k3, k4)]
    return x


def _kinematic(xp, x, u, a, T0, slip):
    rx, ry, psi, _, _ = x
    c, s = xp.cos(psi), xp.sin(psi)
    return [rx + T0 * (u[0] * c - a * u[1] * s + slip[0]),
            ry + T0 * (u[0] * s + a * u[1] * c + slip[1]),
            psi + T0 * u[1], u[0], u[1]]


def _plant_step(xp, fidelity, substeps, x, u, th, a, T0, slip, fric):
    if fidelity == "euler":
        return _euler(xp, x, u, th, a, T0, slip, fric)
    if fidelity == "continuous":
        return _rk4(xp, x, u, th, a, T0, slip, fric, substeps)
    if fidelity == "kinematic":
        return _kinematic(xp, x, u, a, T0, slip)
    raise ValueError(f"fidelity must be one of {FIDELITIES}; got {fidelity!r}")


# --- public numpy functions --------------------------------------------------------------------

def _vec(name, value, n):
    arr = np.asarray(value, dtype=float).ravel()
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} entries; got shape {np.shape(value)}")
    return arr


def continuous_rhs(x, u, theta, a, slip=(0.0, 0.0), friction: Friction | None = None):
    """Time derivative of the state, eqs. (1)-(2).

    Parameters
    ----------
    x : array_like, shape (5,)
        State ``[r_x, r_y, psi, v, w]`` (m, m, rad, m/s, rad/s).
    u : array_like, shape (2,)
        Commands ``[v_ref, w_ref]`` (m/s, rad/s).
    theta : array_like, shape (6,)
        Dynamic parameters of eq. (3).
    a : float
        Point-of-interest offset in m.
    slip : array_like, shape (2,)
        ``(d_rx, d_ry)`` of eq. (1), m/s.
    friction : Friction, optional
        The ``d_v, d_w`` of eq. (2).

    Returns
    -------
    ndarray, shape (5,)

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> dx = rbf.continuous_rhs([0, 0, 0, 0, 0], [0.9835, 0], rbf.PIONEER_2DX.theta, 0.2)
    >>> round(float(dx[3]), 4)
    3.2384
    """
    fric = (friction or Friction()).as_tuple()
    return np.array(_rhs(NUMPY_OPS, list(_vec("x", x, 5)), list(_vec("u", u, 2)),
                         tuple(_vec("theta", theta, 6)), float(a),
                         list(_vec("slip", slip, 2)), fric), dtype=float)


def euler_step(x, u, theta, a, T0, slip=(0.0, 0.0), friction: Friction | None = None):
    """One step of the Euler-discretized plant (4)-(5) (see the module docstring).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> x1 = rbf.euler_step([0, 0, 0, 0.1, 0], [0.1, 0], rbf.PIONEER_2DX.theta, 0.2, 0.1)
    >>> x1.round(5).tolist()
    [0.01, 0.0, 0.0, 0.10054, 0.0]
    """
    return np.asarray(x, dtype=float) + float(T0) * continuous_rhs(x, u, theta, a, slip, friction)


def rk4_step(x, u, theta, a, T0, substeps: int = 10, slip=(0.0, 0.0),
             friction: Friction | None = None):
    """One sample of the continuous plant (1)-(2): RK4 with the command held over ``T0``.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> x1 = rbf.rk4_step([0, 0, 0, 0.1, 0], [0.1, 0], rbf.PIONEER_2DX.theta, 0.2, 0.1)
    >>> round(float(x1[3]), 5)
    0.10046
    """
    fric = (friction or Friction()).as_tuple()
    return np.array(_rk4(NUMPY_OPS, list(_vec("x", x, 5)), list(_vec("u", u, 2)),
                         tuple(_vec("theta", theta, 6)), float(a), float(T0),
                         list(_vec("slip", slip, 2)), fric, int(substeps)), dtype=float)


@dataclass(frozen=True)
class Plant:
    """The robot as simulated: true parameters, fidelity and friction.

    Parameters
    ----------
    robot : RobotParams
        The true robot (its ``theta`` may differ from the controller's nominal one).
    fidelity : str
        ``"euler"``, ``"continuous"`` or ``"kinematic"`` (see the module docstring).
    substeps : int
        RK4 steps per sample for the continuous fidelity (>= 1).
    friction : Friction
        Coulomb and viscous friction, eq. (2).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> plant = rbf.Plant(rbf.PIONEER_2DX)
    >>> plant.step([0, 0, 0, 0.1, 0], [0.1, 0]).round(4).tolist()
    [0.01, 0.0, 0.0, 0.1005, 0.0]
    """

    robot: RobotParams
    fidelity: str = "euler"
    substeps: int = 10
    friction: Friction = Friction()

    def __post_init__(self):
        if self.fidelity not in FIDELITIES:
            raise ValueError(f"fidelity must be one of {FIDELITIES}; got {self.fidelity!r}")
        object.__setattr__(self, "substeps", integer("substeps", self.substeps, 1))

    def step(self, x, u, slip=(0.0, 0.0)) -> np.ndarray:
        """State at k+1 from the state and the (held) command at k."""
        r = self.robot
        return np.array(_plant_step(NUMPY_OPS, self.fidelity, self.substeps,
                                    list(_vec("x", x, 5)), list(_vec("u", u, 2)), r.theta,
                                    r.a, r.T0, list(_vec("slip", slip, 2)),
                                    self.friction.as_tuple()), dtype=float)
