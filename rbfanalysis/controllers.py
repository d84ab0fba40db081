"""The three controllers of the paper: kinematic (7), inverse dynamics (14)-(17), RBF (19)-(26).

Each controller is a small object whose ``step`` sees only what a real controller sees at step k:
the measured state at k and the reference up to ``r_ref(k+2)``. The arithmetic lives in the
backend-generic kernels below (``_kinematic_law``, ``_inverse_dynamics``, ``_rbf_*``,
``_controller_step``), which :mod:`rbfanalysis.simulate` also traces into a ``casadi.Function``:
the per-step objects and the compiled simulation run the same code.

Kinematic controller, eq. (7)
    With ``r~(k) = r_ref(k) - r(k)`` and
    ``L(r~) = [l_x tanh(k_x r~_x/l_x), l_y tanh(k_y r~_y/l_y)]``::

        v_c(k) = (1/T0) Jinv(psi(k)) [r_ref(k+1) + s L(r~(k)) - r(k)],
        Jinv = [[cos psi, sin psi], [-sin psi / a, cos psi / a]].

    ``tanh_sign`` s = +1 (default) is the printed (7); under perfect velocity tracking it gives the
    closed loop (8) ``r~(k+1) = -L(r~(k))`` (and (49) with a velocity error). s = -1 gives
    ``r~(k+1) = +L(r~(k))``, the printed (9). Beware: s = +1 puts the linearised pole at ``-k``
    and the effective correction per sample at ``(1 + k) r~``; one whole sample of command delay
    makes that loop unstable (characteristic polynomial ``z^2 - z + 1 + k``).

Prediction of v_c(k+1) (causal)
    Eqs. (15) and (19) need ``v_c(k+1)``, which depends on the pose at k+1. It is *predicted* at k
    from the measured state with the nominal discrete kinematics (4) without slip,
    ``r^(k+1) = r(k) + T0 J(psi(k)) [v(k), w(k)]``, ``psi^(k+1) = psi(k) + T0 w(k)``, and the law
    (7) is evaluated there with ``r_ref(k+1), r_ref(k+2)``. For the nominal Euler plant without
    disturbances the prediction is exact.

Inverse dynamics, eqs. (14)-(17), on the nominal Omega
    ``sigma = v_c(k+1) + K (v_c(k) - v(k))``, ``K = diag(k_v, k_w)``, and::

        v_d = Omega1 sigma1 - Omega3 w^2 - Omega4 v
        w_d = Omega2 sigma2 + Omega5 v w - Omega6 w

    (the consistent signs of the Omega4, Omega6 terms; the printed (10) has them wrong). On the
    nominal plant ``e(k+1) = -K e(k)``, ``e = v_c - v``: the recursion (36) with a zero NN error.

RBF compensator, eqs. (19)-(26)
    Pattern ``S(k) = [v_N(k-1) .. v_N(k-t_a+1), v(k) .. v(k-t_b+1), v_c(k+1)]`` (2-vectors,
    flattened, length ``gains.pattern_size``); activation ``xi_i = exp(-||S - c_i||^2/(2 Gamma^2))``
    (the printed (20) lacks the minus); output ``v_N = w^T xi``, ``w`` of shape (M, 2).
    Adaptation by the gradient (23)-(25) of ``J = e^T e / 2``: since ``de/dv = -1``,
    ``dw_i = +eta e(k+1) * sign(dv/dv_N) xi_i(S(k))`` (elementwise over the two channels), applied
    at step k+1 when e(k+1) is measured, before v_N(k+1) is computed, with the stored xi(S(k)).
    ``sign(dv/dv_N)`` is +1 per channel from the model (``dv(k+1)/dv_N(k) = 1/Omega_i > 0``).
    ``update_sign="printed"`` uses the opposite sign of the printed (26).
    Centres: the gradient ``dv_N/dc_i = w_i xi_i (S - c_i)/Gamma^2`` (the printed (26) has a
    scalar norm ``||S - c_i||`` there), with its own rate ``centre_rate`` (default
    ``0.1 eta``: the centres move ten times slower than the weights, so that the weights, whose
    rate eq. (46) ties to the velocity loop, dominate the adaptation). Dead zone: no update while
    ``||e|| < epsilon``. Before the switch-on time ``v_N = 0`` and nothing adapts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import Gains, RobotParams
from .plant import NUMPY_OPS

__all__ = [
    "CONTROLLER_KINDS",
    "UPDATE_SIGNS",
    "KinematicController",
    "InverseDynamicsController",
    "RBFCompensator",
    "ControllerStack",
    "init_rbf",
]

CONTROLLER_KINDS = ("kinematic", "inverse_dynamics", "rbf")
"""Controller stacks: kinematic alone (v_ref = v_c), nominal inverse dynamics, full with RBF."""

UPDATE_SIGNS = ("derived", "printed")
"""Sign of the weight update: the gradient's (``"derived"``) or the printed eq. (26)'s."""


# --- backend-generic kernels -------------------------------------------------------------------

def _kinematic_law(xp, r, psi, ref_k, ref_k1, kx, ky, lx, ly, a, T0, s):
    """Eq. (7): ``[v_c, w_c]`` from the pose and ``r_ref(k), r_ref(k+1)``."""
    Lx = lx * xp.tanh(kx * (ref_k[0] - r[0]) / lx)
    Ly = ly * xp.tanh(ky * (ref_k[1] - r[1]) / ly)
    qx = ref_k1[0] + s * Lx - r[0]
    qy = ref_k1[1] + s * Ly - r[1]
    c, sn = xp.cos(psi), xp.sin(psi)
    return [(c * qx + sn * qy) / T0, (-sn * qx + c * qy) / (a * T0)]


def _predict_pose(xp, r, psi, v, w, a, T0):
    """Nominal discrete kinematics (4) without slip: ``(r^(k+1), psi^(k+1))``."""
    c, sn = xp.cos(psi), xp.sin(psi)
    return [r[0] + T0 * (v * c - a * w * sn), r[1] + T0 * (v * sn + a * w * c)], psi + T0 * w


def _inverse_dynamics(vc_next, e, v, w, Om, kv, kw):
    """Eqs. (14)-(17) on the nominal Omega: ``[v_d, w_d]``."""
    s1 = vc_next[0] + kv * e[0]
    s2 = vc_next[1] + kw * e[1]
    return [Om[0] * s1 - Om[2] * w * w - Om[3] * v,
            Om[1] * s2 + Om[4] * v * w - Om[5] * w]


def _rbf_activation(xp, S, C, Gamma):
    """Eq. (20) with the minus sign: ``xi_i = exp(-||S - c_i||^2 / (2 Gamma^2))``."""
    out = []
    for ci in C:
        d2 = 0
        for sj, cj in zip(S, ci):
            d2 = d2 + (sj - cj) * (sj - cj)
        out.append(xp.exp(-d2 / (2 * Gamma * Gamma)))
    return out


def _rbf_output(W, xi):
    """Eq. (21): ``v_N = w^T xi`` for the two channels."""
    out = []
    for ch in range(2):
        acc = 0
        for wi, xii in zip(W, xi):
            acc = acc + wi[ch] * xii
        out.append(acc)
    return out


def _rbf_update(W, C, xi, S, e, sgn, eta, eta_c, Gamma, factor):
    """Gradient step (23)-(26) (see the module docstring); ``factor`` is +-1 times the gate."""
    g = [factor * e[ch] * sgn[ch] for ch in range(2)]
    W_new = [[wi[ch] + eta * g[ch] * xii for ch in range(2)] for wi, xii in zip(W, xi)]
    C_new = []
    for wi, ci, xii in zip(W, C, xi):
        coef = eta_c * (g[0] * wi[0] + g[1] * wi[1]) * xii / (Gamma * Gamma)
        C_new.append([cj + coef * (sj - cj) for sj, cj in zip(S, ci)])
    return W_new, C_new


def _controller_step(xp, cs, y, ref0, ref1, ref2, on, p):
    """One sample of the whole controller stack.

    ``cs`` is the controller state (dict of lists), ``y`` the measured ``[r_x, r_y, psi, v, w]``,
    ``on`` 1 after the switch-on time, ``p`` a dict of scalar parameters. Returns the new state
    and a dict of the signals at k.
    """
    a, T0 = p["a"], p["T0"]
    kin = (p["k_x"], p["k_y"], p["l_x"], p["l_y"], a, T0, p["tanh_sign"])
    r, psi, v, w = [y[0], y[1]], y[2], y[3], y[4]
    vc = _kinematic_law(xp, r, psi, ref0, ref1, *kin)
    r_hat, psi_hat = _predict_pose(xp, r, psi, v, w, a, T0)
    vc_next = _kinematic_law(xp, r_hat, psi_hat, ref1, ref2, *kin)
    e = [vc[0] - v, vc[1] - w]
    vd = _inverse_dynamics(vc_next, e, v, w, p["Omega"], p["k_v"], p["k_w"])

    # RBF: adapt with e(k) and the stored xi(S(k-1)), then evaluate at S(k)
    e_norm = xp.sqrt(e[0] * e[0] + e[1] * e[1])
    outside = xp.if_else(xp.ge(e_norm, p["epsilon"]), 1.0, 0.0)
    gate = cs["prev_on"] * outside * p["use_nn"]
    W, C = _rbf_update(cs["W"], cs["C"], cs["xi"], cs["S"], e, p["sign_dv"], p["eta"],
                       p["eta_c"], p["Gamma"], p["update_sign"] * gate)
    S = [c for pair in cs["vN_hist"] for c in pair] + [v, w] \
        + [c for pair in cs["v_hist"] for c in pair] + vc_next
    xi = _rbf_activation(xp, S, C, p["Gamma"])
    nn_gain = on * p["use_nn"]
    vN = [nn_gain * o for o in _rbf_output(W, xi)]

    dyn = p["use_dyn"]
    cmd = [dyn * (vd[i] + vN[i]) + (1 - dyn) * vc[i] for i in range(2)]
    new = {
        "W": W, "C": C, "xi": xi, "S": S, "prev_on": nn_gain,
        "vN_hist": ([vN] + cs["vN_hist"])[:len(cs["vN_hist"])],
        "v_hist": ([[v, w]] + cs["v_hist"])[:len(cs["v_hist"])],
    }
    sig = {"vc": vc, "vc_next": vc_next, "e": e, "vd": vd, "vN": vN, "cmd": cmd, "gate": gate}
    return new, sig


# --- numpy objects -------------------------------------------------------------------------------

def _check_sign(name, value):
    if value not in (1, -1):
        raise ValueError(f"{name} must be +1 or -1; got {value!r}")
    return int(value)


def init_rbf(gains: Gains, seed: int = 0, weight_scale: float = 1e-3,
             centre_spread=(0.2, 0.5)):
    """Initial weights (M, 2) and centres (M, P) of the RBF compensator, step (a).

    Weights are normal with standard deviation ``weight_scale``; centres are uniform in
    ``[-spread, spread]`` per pattern component, with the linear-velocity spread (m/s) for the
    v-type entries and the angular one (rad/s) for the w-type entries of S(k).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> W, C = rbf.init_rbf(rbf.PAPER_GAINS, seed=1)
    >>> W.shape, C.shape
    ((10, 2), (10, 8))
    """
    if not (math.isfinite(weight_scale) and weight_scale >= 0):
        raise ValueError(f"weight_scale must be finite and >= 0; got {weight_scale!r}")
    spread = np.asarray(centre_spread, dtype=float)
    if spread.shape != (2,) or not np.all(np.isfinite(spread)) or np.any(spread < 0):
        raise ValueError(f"centre_spread must be 2 finite numbers >= 0; got {centre_spread!r}")
    rng = np.random.default_rng(seed)
    P = gains.pattern_size
    W = weight_scale * rng.standard_normal((gains.M, 2))
    scale = np.tile(spread, P // 2)
    C = scale * rng.uniform(-1.0, 1.0, (gains.M, P))
    return W, C


def _params(robot: RobotParams, gains: Gains, kind: str, tanh_sign: int, update_sign: str,
            centre_rate: float | None, sign_dv) -> dict:
    if kind not in CONTROLLER_KINDS:
        raise ValueError(f"controller must be one of {CONTROLLER_KINDS}; got {kind!r}")
    if update_sign not in UPDATE_SIGNS:
        raise ValueError(f"update_sign must be one of {UPDATE_SIGNS}; got {update_sign!r}")
    eta_c = 0.1 * gains.eta if centre_rate is None else float(centre_rate)
    if not (math.isfinite(eta_c) and eta_c >= 0):
        raise ValueError(f"centre_rate must be finite and >= 0; got {centre_rate!r}")
    sgn = tuple(float(s) for s in sign_dv)
    if len(sgn) != 2 or any(s not in (1.0, -1.0) for s in sgn):
        raise ValueError(f"sign_dv must be two entries of +1 or -1; got {sign_dv!r}")
    return {
        "a": robot.a, "T0": robot.T0, "Omega": tuple(float(o) for o in robot.Omega),
        "k_x": gains.k_x, "k_y": gains.k_y, "l_x": gains.l_x, "l_y": gains.l_y,
        "k_v": gains.k_v, "k_w": gains.k_w, "eta": gains.eta, "eta_c": eta_c,
        "Gamma": gains.Gamma, "epsilon": gains.epsilon,
        "tanh_sign": float(_check_sign("tanh_sign", tanh_sign)),
        "update_sign": 1.0 if update_sign == "derived" else -1.0,
        "sign_dv": sgn,
        "use_dyn": 0.0 if kind == "kinematic" else 1.0,
        "use_nn": 1.0 if kind == "rbf" else 0.0,
    }


@dataclass(frozen=True)
class KinematicController:
    """The kinematic controller (7) with its causal prediction of v_c(k+1).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> kc = rbf.KinematicController(rbf.PIONEER_2DX, rbf.PAPER_GAINS)
    >>> kc.step([0.0, 0.0, 0.0], [0.0, 0.0], [0.01, 0.0]).round(6).tolist()
    [0.1, 0.0]
    """

    robot: RobotParams
    gains: Gains
    tanh_sign: int = 1

    def __post_init__(self):
        _check_sign("tanh_sign", self.tanh_sign)

    def _args(self):
        g, r = self.gains, self.robot
        return (g.k_x, g.k_y, g.l_x, g.l_y, r.a, r.T0, float(self.tanh_sign))

    def step(self, pose, ref_k, ref_k1) -> np.ndarray:
        """``[v_c(k), w_c(k)]`` from the pose ``[r_x, r_y, psi]`` and ``r_ref(k), r_ref(k+1)``."""
        pose = np.asarray(pose, dtype=float)
        return np.array(_kinematic_law(NUMPY_OPS, pose[:2], pose[2], np.asarray(ref_k, float),
                                       np.asarray(ref_k1, float), *self._args()), dtype=float)

    def predict_next(self, state, ref_k1, ref_k2) -> np.ndarray:
        """Predicted ``v_c(k+1)`` from the measured state at k (nominal kinematics (4))."""
        x = np.asarray(state, dtype=float)
        r_hat, psi_hat = _predict_pose(NUMPY_OPS, x[:2], x[2], x[3], x[4], self.robot.a,
                                       self.robot.T0)
        return np.array(_kinematic_law(NUMPY_OPS, r_hat, psi_hat, np.asarray(ref_k1, float),
                                       np.asarray(ref_k2, float), *self._args()), dtype=float)


@dataclass(frozen=True)
class InverseDynamicsController:
    """The inverse-dynamics law (14)-(17) on the nominal Omega of ``robot``.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> idc = rbf.InverseDynamicsController(rbf.PIONEER_2DX, rbf.PAPER_GAINS)
    >>> idc.step([0.1, 0.0], [0.1, 0.0], [0.1, 0.0]).round(5).tolist()
    [0.09835, 0.0]
    """

    robot: RobotParams
    gains: Gains

    def step(self, velocity, vc_k, vc_next) -> np.ndarray:
        """``[v_d, w_d]`` from the measured ``[v, w]``, ``v_c(k)`` and the predicted
        ``v_c(k+1)``."""
        v, w = (float(c) for c in np.asarray(velocity, dtype=float))
        vc_k = np.asarray(vc_k, dtype=float)
        e = [vc_k[0] - v, vc_k[1] - w]
        return np.array(_inverse_dynamics(np.asarray(vc_next, float), e, v, w, self.robot.Omega,
                                          self.gains.k_v, self.gains.k_w), dtype=float)


class ControllerStack:
    """Kinematic (7) + inverse dynamics (14)-(17) + RBF compensator (19)-(26), causal, per step.

    Parameters
    ----------
    robot : RobotParams
        The nominal robot (the controller's model).
    gains : Gains
        Controller gains.
    kind : str
        ``"kinematic"`` (v_ref = v_c), ``"inverse_dynamics"`` (v_ref = v_d) or ``"rbf"``
        (v_ref = v_d + v_N).
    tanh_sign : int
        Sign s of the tanh term of (7); +1 the printed (7) and the default.
    update_sign : str
        ``"derived"`` (default) or ``"printed"``.
    centre_rate : float, optional
        Learning rate of the centres; default ``0.1 * gains.eta``.
    sign_dv : tuple of 2 float
        ``sign(dv/dv_N)`` per channel; +1 from the model.
    t_on : float
        Switch-on time of the compensator, s.
    seed, weight_scale, centre_spread
        Initialisation of the network, see :func:`init_rbf`.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> ctrl = rbf.ControllerStack(rbf.PIONEER_2DX, rbf.PAPER_GAINS, kind="inverse_dynamics")
    >>> out = ctrl.step(0, [0.0, 0.75, 0.0, 0.0, 0.0], [[0, 0.75], [0.0071, 0.75], [0.0141, 0.75]])
    >>> out["v_c"].round(3).tolist()
    [0.071, 0.0]
    """

    def __init__(self, robot: RobotParams, gains: Gains, kind: str = "rbf", tanh_sign: int = 1,
                 update_sign: str = "derived", centre_rate: float | None = None,
                 sign_dv=(1.0, 1.0), t_on: float = 0.0, seed: int = 0,
                 weight_scale: float = 1e-3, centre_spread=(0.2, 0.5)):
        self.robot, self.gains, self.kind = robot, gains, kind
        self.params = _params(robot, gains, kind, tanh_sign, update_sign, centre_rate, sign_dv)
        t_on = float(t_on)
        if not math.isfinite(t_on) or t_on < 0:
            raise ValueError(f"t_on must be finite and >= 0; got {t_on!r}")
        self.t_on = t_on
        self.W0, self.C0 = init_rbf(gains, seed, weight_scale, centre_spread)
        self.reset()

    def reset(self) -> None:
        """Back to the initial network and empty histories."""
        g = self.gains
        self.state = {
            "W": self.W0.tolist(), "C": self.C0.tolist(), "xi": [0.0] * g.M,
            "S": [0.0] * g.pattern_size, "prev_on": 0.0,
            "vN_hist": [[0.0, 0.0] for _ in range(g.t_a - 1)],
            "v_hist": [[0.0, 0.0] for _ in range(g.t_b - 1)],
        }

    @property
    def weights(self) -> np.ndarray:
        """Current weights w, shape (M, 2)."""
        return np.array(self.state["W"], dtype=float)

    @property
    def centres(self) -> np.ndarray:
        """Current centres c_i, shape (M, P)."""
        return np.array(self.state["C"], dtype=float)

    def step(self, k: int, measurement, refs) -> dict:
        """Commands at step k.

        Parameters
        ----------
        k : int
            Step index (for the switch-on time).
        measurement : array_like, shape (5,)
            Measured ``[r_x, r_y, psi, v, w]`` at k.
        refs : array_like, shape (3, 2)
            ``r_ref(k), r_ref(k+1), r_ref(k+2)``.

        Returns
        -------
        dict
            ``v_c``, ``v_c_next`` (predicted), ``e``, ``v_d``, ``v_N``, ``command`` (each shape
            (2,)) and ``adapted`` (bool).
        """
        y = [float(c) for c in np.asarray(measurement, dtype=float).ravel()]
        refs = np.asarray(refs, dtype=float)
        on = 1.0 if k * self.robot.T0 >= self.t_on - 1e-9 else 0.0
        new, sig = _controller_step(NUMPY_OPS, self.state, y, list(refs[0]), list(refs[1]),
                                    list(refs[2]), on, self.params)
        self.state = {key: (np.asarray(val, dtype=float).tolist()
                            if key != "prev_on" else float(val)) for key, val in new.items()}
        out = {name: np.asarray(sig[key], dtype=float) for name, key in
               (("v_c", "vc"), ("v_c_next", "vc_next"), ("e", "e"), ("v_d", "vd"),
                ("v_N", "vN"), ("command", "cmd"))}
        out["adapted"] = bool(float(sig["gate"]) > 0)
        return out


def RBFCompensator(robot: RobotParams, gains: Gains, **kwargs) -> ControllerStack:
    """The full stack with the RBF compensator (``ControllerStack(kind="rbf")``).

    The compensator's state (weights, centres, histories) is in the returned object's ``state``.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> rbf.RBFCompensator(rbf.PIONEER_2DX, rbf.PAPER_GAINS).weights.shape
    (10, 2)
    """
    return ControllerStack(robot, gains, kind="rbf", **kwargs)
