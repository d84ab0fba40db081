"""Linearized closed-loop analyses of the whole cascade with python-control.

The paper designs the kinematic loop (7)-(8) assuming perfect velocity tracking (poles ``-k_x,
-k_y``) and the velocity loop (14)-(17), (36) apart (poles ``-k_v, -k_w``). Here the cascade
kinematic law (7) -> inverse dynamics (14)-(17) [-> RBF compensator (19)-(21) with frozen weights]
-> Euler plant (4)-(5) is linearized as it is, including the heading ``psi``, the internal dynamics
that the point-of-interest control leaves.

Error coordinates: the one-step map of :func:`rbfanalysis.symbolic.loop.closed_loop_map` is
followed by the rigid motion that maps the reference back onto itself (a rotation by ``Omega T0``
about the centre of the circle (59), a translation for a straight line, nothing for a set-point),
so the loop is time-invariant there and the robot on its reference is a fixed point ``z*`` of the
map. The fixed point is found by Newton's method on ``F(z) - z`` (``direction="forward"``: the
robot faces its direction of travel; ``"backward"``: it drives in reverse). The Jacobians come from
the symbolic derivation, lambdified once (numpy, vectorised) and cached. The disturbances
``d_rx, d_ry, d_v, d_w`` of eqs. (1)-(2) enter the plant as ``T0 d``; the position disturbance and
noise are expressed in the moving frame of the reference.

Independent checks (tests): :func:`closed_loop_nlsys` builds the same loop from the numeric blocks
(:mod:`rbfanalysis.control.controllers`, :mod:`rbfanalysis.model.plant`) as a ``control.nlsys`` for
``control.linearize``; and :func:`rbfanalysis.simulate` is compared with the linear prediction.

The inputs are :class:`rbfanalysis.LoopPoint` (:mod:`rbfanalysis.analysis.operating_point`);
sweeps over many loops (uncertainty sets, stability maps, pole sweeps) are in
:mod:`rbfanalysis.analysis.robustness`, the Floquet multipliers of periodic references in
:mod:`rbfanalysis.analysis.floquet`.

Frequency and time responses of the same loop are in :mod:`rbfanalysis.analysis.responses`. Results
carry python-control's own objects (``StateSpace`` with the signals' names). ``control`` is
imported inside the functions that use it: ``import rbfanalysis`` stays fast without it.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..control.compensator import rbf_activation, rbf_output
from ..control.controllers import InverseDynamicsController, KinematicController
from ..model.params import Gains
from ..model.plant import euler_step
from ..symbolic.loop import INPUT_NAMES, OUTPUT_NAMES
from .cascade import (DIST, POS, evaluate, fixed_point, functions, is_stable, jacobians,
                      loop_params, reference_frame, structure)
from .operating_point import LoopPoint

if TYPE_CHECKING:  # annotations only: control is imported where it is used
    import control as ct

__all__ = [
    "LinearLoop",
    "AnalysisResult",
    "promised_poles",
    "linearize_loop",
    "loop_matrices",
    "h2_norm",
    "closed_loop_nlsys",
    "analyze",
    "disturbance_system",
    "disturbance_norms",
]


# --- the linear loop ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class LinearLoop:
    """The cascade linearized at its fixed point in the moving frame.

    Attributes
    ----------
    op : LoopPoint
        The inputs.
    sys : control.StateSpace
        ``dt = T0``; states ``r_x r_y psi v w`` (deviations from the fixed point, in the moving
        frame; with a compensator also the delayed samples), inputs :data:`INPUT_NAMES`, outputs
        :data:`OUTPUT_NAMES` (deviations).
    z_eq : ndarray
        The fixed point (state at phase 0: the world frame at k = 0).
    y_eq : ndarray (6,)
        The outputs there: the steady position error, velocity error and commands.
    """

    op: LoopPoint
    sys: ct.StateSpace
    z_eq: np.ndarray
    y_eq: np.ndarray

    @property
    def A(self) -> np.ndarray:
        """The state matrix."""
        return np.asarray(self.sys.A)

    def __repr__(self) -> str:
        rho = float(np.max(np.abs(np.linalg.eigvals(self.A)))) if self.A.size else 0.0
        return (f"LinearLoop({self.sys.name!r}, nstates={self.sys.nstates}, "
                f"spectral_radius={rho:.4g})")


def linearize_loop(op: LoopPoint) -> LinearLoop:
    """The closed loop as a ``control.StateSpace`` about the reference, from the symbolic map.

    Parameters
    ----------
    op : LoopPoint
        The robot, gains, reference, direction, disturbances and (frozen) compensator.

    Returns
    -------
    LinearLoop
        The state space (``dt = T0``, named signals), the fixed point and its outputs.

    Raises
    ------
    ArithmeticError
        If Newton's method does not find the fixed point.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> lin = rbf.linearize_loop(rbf.LoopPoint())
    >>> lin.sys.nstates, lin.sys.ninputs, lin.sys.noutputs, lin.sys.dt
    (5, 9, 6, 0.1)
    >>> lin.sys.input_labels[:4]
    ['d_rx', 'd_ry', 'd_v', 'd_w']
    """
    import control as ct
    A, B, C, D, z, params = _linearized(op)
    fns = functions(*structure(op))
    y = evaluate(fns, "G", z[None, :], np.zeros((1, len(INPUT_NAMES))), params)[0, :, 0]
    s = fns["symbols"]
    sys = ct.ss(A, B, C, D, dt=op.robot.T0, states=list(s.state_names),
                inputs=list(INPUT_NAMES), outputs=list(OUTPUT_NAMES),
                name=f"cascade_{op.trajectory.kind}_{op.direction}")
    return LinearLoop(op=op, sys=sys, z_eq=z, y_eq=y)


def _linearized(op: LoopPoint):
    """``A, B, C, D`` at the fixed point, the fixed point and the loop's parameters."""
    params = loop_params(op)
    z = fixed_point(op, params)[None, :]
    A, B, C, D = (m[0] for m in jacobians(op, z, params))
    return A, B, C, D, z[0], params


def loop_matrices(op: LoopPoint) -> tuple[np.ndarray, ...]:
    """``A, B, C, D`` of :func:`linearize_loop` as arrays, without python-control (whose import
    costs seconds: the synthesis evaluates these in its inner loop).

    Parameters
    ----------
    op : LoopPoint

    Returns
    -------
    tuple of 4 ndarray
        The state space of :attr:`LinearLoop.sys` (inputs :data:`INPUT_NAMES`, outputs
        :data:`OUTPUT_NAMES`).

    Raises
    ------
    ArithmeticError
        If Newton's method does not find the fixed point.
    """
    return _linearized(op)[:4]


def h2_norm(A, B, C, D=None) -> float:
    """The H2 norm of the stable discrete system ``(A, B, C, D)``: ``sqrt(trace(C P C^T + D
    D^T))`` with the Gramian ``P = A P A^T + B B^T`` (the formula of ``control.norm(sys, 2)``
    for a discrete system; here without importing python-control).

    Parameters
    ----------
    A, B, C : array_like
    D : array_like, optional
        Zero when not given.

    Returns
    -------
    float
        The norm; ``inf`` when the spectral radius of ``A`` is at least 1.

    Examples
    --------
    >>> round(h2_norm([[0.5]], [[1.0]], [[1.0]]), 12)  # sqrt(1 / (1 - 0.25))
    1.154700538379
    """
    from scipy.linalg import solve_discrete_lyapunov

    A, B, C = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C))
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else np.atleast_2d(np.asarray(D, float))
    if A.size and np.max(np.abs(np.linalg.eigvals(A))) >= 1:
        return math.inf
    P = solve_discrete_lyapunov(A, B @ B.T)
    return float(math.sqrt(max(np.trace(C @ P @ C.T + D @ D.T), 0.0)))


def closed_loop_nlsys(op: LoopPoint) -> ct.NonlinearIOSystem:
    """The same loop built from the numeric blocks, as a ``control.nlsys`` (for checks).

    :class:`~rbfanalysis.KinematicController` (7) with its prediction,
    :class:`~rbfanalysis.InverseDynamicsController` (14)-(17), the frozen compensator kernels of
    :mod:`rbfanalysis.control.controllers` and :func:`~rbfanalysis.model.euler_step`, followed by
    the same rigid motion, written in numpy independently of the symbolic map.

    Parameters
    ----------
    op : LoopPoint
        The robot, gains, reference, direction, disturbances and (frozen) compensator.

    Returns
    -------
    control.NonlinearIOSystem
        Discrete (``dt = T0``), with the states, inputs and outputs of :func:`linearize_loop`.

    Examples
    --------
    >>> import control as ct, numpy as np, rbfanalysis as rbf
    >>> op = rbf.LoopPoint()
    >>> nl = rbf.closed_loop_nlsys(op)
    >>> lin = ct.linearize(nl, rbf.linearize_loop(op).z_eq, np.zeros(9), copy_names=True)
    >>> lin.state_labels == rbf.linearize_loop(op).sys.state_labels
    True
    """
    import control as ct
    robot, g, true = op.robot, op.gains, op.true_robot
    kin = KinematicController(robot, g, tanh_sign=op.tanh_sign)
    dyn = InverseDynamicsController(robot, g)
    fr = reference_frame(op.trajectory, robot.T0)
    refs = [np.array([fr[f"r_ref{j}_x"], fr[f"r_ref{j}_y"]], dtype=float) for j in range(3)]
    beta, centre = float(fr["beta"]), np.array([fr["c_x"], fr["c_y"]], dtype=float)
    tau = np.array([fr["tau_x"], fr["tau_y"]], dtype=float)
    rot = np.array([[math.cos(beta), -math.sin(beta)], [math.sin(beta), math.cos(beta)]])
    comp = op.compensator
    n_vn = 2 * (g.t_a - 1) if comp is not None else 0
    names = list(functions(*structure(op))["symbols"].state_names)
    T0 = robot.T0

    n_hist = len(names) - 5 - 2 * op.disturbances.delay  # compensator histories
    line = slice(5 + n_hist, len(names))                # the command delay line, oldest first

    def controller(x, u):
        y = x[:5] + u[4:9]
        vc = kin.step(y[:3], refs[0], refs[1])
        vc_next = kin.predict_next(y[:5], refs[1], refs[2])
        cmd = dyn.step(y[3:5], vc, vc_next)
        vN = np.zeros(2)
        if comp is not None:
            S = list(x[5:5 + n_vn]) + [y[3], y[4]] + list(x[5 + n_vn:5 + n_hist]) \
                + list(vc_next)
            xi = rbf_activation(np, S, comp.centres, g.Gamma)
            vN = np.array(rbf_output(comp.weights, xi), dtype=float)
        return y, vc, cmd + vN, vN

    def update(t, x, u, params):
        y, _, cmd, vN = controller(x, u)
        pending = x[line]
        applied = pending[:2] if pending.size else cmd
        xn = euler_step(x[:5], applied, true.theta, robot.a, T0, slip=u[0:2])
        xn[3:5] += T0 * u[2:4]
        pos = rot @ (xn[:2] - centre) + centre + tau
        hist = []
        if comp is not None:
            hist = (list(vN) + list(x[5:5 + n_vn]))[:n_vn] \
                + ([y[3], y[4]] + list(x[5 + n_vn:5 + n_hist]))[:n_hist - n_vn]
        return np.concatenate([pos, [xn[2] + beta, xn[3], xn[4]], hist, pending[2:],
                               cmd if pending.size else []])

    def output(t, x, u, params):
        y, vc, cmd, _ = controller(x, u)
        return np.array([refs[0][0] - x[0], refs[0][1] - x[1], vc[0] - y[3], vc[1] - y[4],
                         cmd[0], cmd[1]])

    return ct.nlsys(update, output, states=names, inputs=list(INPUT_NAMES),
                    outputs=list(OUTPUT_NAMES), dt=T0, name="cascade_numeric")


# --- analyses -----------------------------------------------------------------------------------

def promised_poles(gains: Gains, tanh_sign: int = 1) -> np.ndarray:
    """The poles of the paper's separate design: ``-s k_x, -s k_y`` of (8) and ``-k_v, -k_w``
    of (36) with a zero NN error.

    Parameters
    ----------
    gains : Gains
        ``k_x``, ``k_y``, ``k_v``, ``k_w``.
    tanh_sign : int
        The sign ``s`` of the tanh term of (7) (+1 as printed).

    Returns
    -------
    ndarray (4,)
        The promised poles (real).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> rbf.analysis.promised_poles(rbf.Gains(k_x=0.3, k_y=0.4, k_v=0.5, k_w=0.6)).tolist()
    [-0.3, -0.4, -0.5, -0.6]
    """
    return np.array([-tanh_sign * gains.k_x, -tanh_sign * gains.k_y, -gains.k_v, -gains.k_w])


def disturbance_system(loop: LinearLoop, position: bool = False) -> ct.StateSpace:
    """The linearized loop from the disturbances ``d_rx d_ry d_v d_w`` of (1)-(2) to all its
    outputs, or (``position``) to the position error ``rt_x rt_y`` only; named, dt = T0.

    Parameters
    ----------
    loop : LinearLoop
        The linearized cascade (:func:`linearize_loop`).
    position : bool
        Keep only the position-error outputs.

    Returns
    -------
    control.StateSpace
        Inputs ``d_rx d_ry d_v d_w``; the outputs of ``loop`` (or ``rt_x rt_y``).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> sub = rbf.analysis.disturbance_system(rbf.linearize_loop(rbf.LoopPoint()), position=True)
    >>> sub.input_labels, sub.output_labels
    (['d_rx', 'd_ry', 'd_v', 'd_w'], ['rt_x', 'rt_y'])
    """
    import control as ct
    sys = loop.sys
    out = POS if position else slice(None)
    return ct.ss(sys.A, sys.B[:, DIST], sys.C[out, :], sys.D[out, DIST], dt=sys.dt,
                 states=sys.state_labels, inputs=sys.input_labels[DIST],
                 outputs=sys.output_labels[out], name=f"{sys.name}_disturbances")


def disturbance_norms(loop: LinearLoop) -> tuple[float, float]:
    """H2 and H-infinity norms from the disturbances to the position error (both infinite when
    the loop is unstable).

    Parameters
    ----------
    loop : LinearLoop
        The linearized cascade (:func:`linearize_loop`).

    Returns
    -------
    h2 : float
        The H2 norm (inf when unstable).
    hinf : float
        The H-infinity norm (inf when unstable).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> h2, hinf = rbf.analysis.disturbance_norms(rbf.linearize_loop(rbf.LoopPoint()))
    >>> bool(0 < h2 < hinf)
    True
    """
    import control as ct
    if not is_stable(float(np.max(np.abs(np.linalg.eigvals(loop.A))))):
        return math.inf, math.inf
    sub = disturbance_system(loop, position=True)
    with warnings.catch_warnings():
        # near the stability boundary python-control warns that the value "may be uncertain"
        warnings.filterwarnings("ignore", message="Poles close to, or on, the complex unit circle")
        return float(ct.norm(sub, 2)), float(ct.norm(sub, "inf"))


@dataclass(frozen=True, eq=False)
class AnalysisResult:
    """Poles of the linearized cascade and what the separate design promised.

    Attributes
    ----------
    loop : LinearLoop
        The linearization (carries the operating point).
    poles : ndarray (complex)
        Eigenvalues of A, sorted by decreasing modulus.
    natural_frequency, damping : ndarray
        From ``control.damp``: continuous-equivalent values ``log(p) / T0`` (rad/s, 1).
    spectral_radius : float
    stable : bool
        ``spectral_radius < 1``.
    promised : ndarray
        :func:`promised_poles`.
    h2_norm, hinf_norm : float
        From the disturbances ``d_rx, d_ry, d_v, d_w`` to the position error (inf if unstable).
    """

    loop: LinearLoop
    poles: np.ndarray
    natural_frequency: np.ndarray
    damping: np.ndarray
    spectral_radius: float
    stable: bool
    promised: np.ndarray
    h2_norm: float
    hinf_norm: float

    @property
    def heading_pole(self) -> complex:
        """The pole whose eigenvector is mostly the heading (the internal dynamics)."""
        w, V = np.linalg.eig(self.loop.A)
        return complex(w[int(np.argmax(np.abs(V[2, :]) / np.linalg.norm(V, axis=0)))])

    def to_dict(self) -> dict:
        """JSON-ready: poles as [re, im], damping, norms.

        Returns
        -------
        dict
            ``poles``, ``natural_frequency``, ``damping``, ``spectral_radius``, ``stable``,
            ``promised_poles``, ``heading_pole``, ``h2_norm``, ``hinf_norm``,
            ``fixed_point``, ``steady_output``.
        """
        return {"poles": [[float(p.real), float(p.imag)] for p in self.poles],
                "natural_frequency": self.natural_frequency.tolist(),
                "damping": self.damping.tolist(),
                "spectral_radius": self.spectral_radius, "stable": self.stable,
                "promised_poles": [[float(p), 0.0] for p in self.promised],
                "heading_pole": [self.heading_pole.real, self.heading_pole.imag],
                "h2_norm": self.h2_norm, "hinf_norm": self.hinf_norm,
                "fixed_point": self.loop.z_eq.tolist(),
                "steady_output": dict(zip(OUTPUT_NAMES, self.loop.y_eq.tolist()))}

    def __repr__(self) -> str:
        return (f"AnalysisResult(spectral_radius={self.spectral_radius:.4g}, "
                f"stable={self.stable}, h2_norm={self.h2_norm:.4g}, "
                f"hinf_norm={self.hinf_norm:.4g})")


def analyze(op: LoopPoint) -> AnalysisResult:
    """Poles, damping, spectral radius, verdict and norms of the cascade at ``op``.

    Parameters
    ----------
    op : LoopPoint
        The robot, gains, reference, direction, disturbances and (frozen) compensator.

    Returns
    -------
    AnalysisResult
        The poles sorted by decreasing modulus, their damping, the verdict and the norms.

    Raises
    ------
    ArithmeticError
        If the loop has no fixed point there (:func:`linearize_loop`).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> res = rbf.analyze(rbf.LoopPoint())
    >>> res.stable, round(res.spectral_radius, 4)
    (True, 0.9659)
    >>> [round(float(p.real), 4) for p in sorted(res.poles, key=lambda p: p.real)]
    [-0.5, -0.5, -0.5, -0.4557, 0.9659]
    >>> res.promised.round(4).tolist()
    [-0.5, -0.5, -0.5, -0.4557]
    """
    import control as ct
    loop = linearize_loop(op)
    with np.errstate(divide="ignore", invalid="ignore"):  # a pole at z = 1 has wn = 0
        wn, zeta, poles = ct.damp(loop.sys, doprint=False)
    order = np.argsort(-np.abs(poles), kind="stable")
    poles = np.asarray(poles)[order]
    radius = float(np.max(np.abs(poles)))
    stable = is_stable(radius)
    h2, hinf = disturbance_norms(loop)
    return AnalysisResult(loop=loop, poles=poles, natural_frequency=np.asarray(wn)[order],
                          damping=np.asarray(zeta)[order], spectral_radius=radius, stable=stable,
                          promised=promised_poles(op.gains, op.tanh_sign), h2_norm=h2,
                          hinf_norm=hinf)
