"""Gain and learning-rate synthesis with CasADi: a certificate, infeasibility explained, and the
Pareto front between learning rate and ultimate bound (the falsification search is in
:mod:`rbfanalysis.falsification`).

The program (``casadi.Opti`` with IPOPT) chooses ``k_x, k_y, l_x, l_y, k_v, k_w, eta`` under

- eq. (46) as an equality for both channels (``eta = k_v/Omega_1 = k_w/Omega_2``),
- the gain ranges (``0 < k < 1``, conditions after (9) and (42)),
- the Lyapunov condition that makes the velocity ball (48) exist: the coefficient of ``e^2`` in
  the derived (47), ``1 - k^2 - eta^2 M > 0`` (printed: ``1 - k^2 - eta^2 > 0`` and ``k/l < 1``),
- the ultimate bound on the position error, derived (54) fed by the derived ball (48), below its
  target (printed: (54) fed by (48) as printed),
- the decay per step (largest contraction factor) below its target,
- the kinematic commands (7) within the robot's limits for the largest initial position error.

Every constraint expression is a sympy expression from :mod:`rbfanalysis.symbolic` (or, for the
printed form, from :mod:`rbfanalysis.paper`), converted once to CasADi for the solver and once to
numpy for the certificate, which re-evaluates every condition after the solve.

Note on eq. (46): the corrected derivation shows that it does not cancel the cross terms of (44)
(see :func:`rbfanalysis.audit`); it is kept as the paper's rule for eta, and the corrected bound
accounts for the cross terms it leaves.
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from ._checks import in_range, integer
from .disturbances import Payload, payload_theta
from .params import PIONEER_2DX, Gains, RobotParams, robot_from_table
from .paper import printed_equations
from .symbolic import dynamics as dyn
from .symbolic import kinematics as kin
from .symbolic import lyapunov as lyap
from .symbolic.convert import to_casadi, to_numpy
from .symbolic.symbols import (
    T0, a, eta, k_v, k_w, k_x, k_y, l_x, l_y, omega, omega_c, omega_c_next, v, v_c, v_c_next,
    Omega, Omega_tilde,
)

__all__ = [
    "EQUALITY_TOL", "OBJECTIVES", "CONDITION_FORMS", "DesignSpec", "DEFAULT_SPEC", "load_spec",
    "spec_from_dict",
    "Condition", "Certificate", "SolverInfo", "GainDesign", "InfeasibleDesign",
    "model_error_bound", "synthesize", "certify", "robust_stability", "STABILITY_POWER",
    "STABILITY_RADIUS", "ParetoFront", "pareto_front",
]

#: Tolerance within which the certificate accepts an equality (eq. 46) as holding.
EQUALITY_TOL = 1e-9
OBJECTIVES = ("largest_eta", "smallest_bound", "fastest_decay", "weighted")
CONDITION_FORMS = ("corrected", "printed")

_DECISION = (k_x, k_y, l_x, l_y, k_v, k_w, eta)
_NAMES = ("k_x", "k_y", "l_x", "l_y", "k_v", "k_w", "eta")


# --- the specification -------------------------------------------------------------------------

@dataclass(frozen=True)
class DesignSpec:
    """What the gains must achieve (built-in default: the paper's robot and experiment).

    Parameters
    ----------
    robot : RobotParams
        Nominal robot (its ``v_max``, ``w_max`` are the command limits).
    payload_range : tuple of float
        Payload masses the design must cover, kg (0 <= min <= max).
    theta_rel_error : float
        Half-width of the box of relative errors of each theta_i, in [0, 1).
    radius, rate : float
        Reference circle (59): radius in m (> 0) and angular rate in rad/s (> 0); the speeds the
        design needs follow from them.
    max_initial_error : float
        Largest position error for which the kinematic commands must stay within the limits, m
        (> 0).
    M : int
        Number of RBF neurons (>= 1); the bound uses ``||xi||^2 <= M``.
    approx_error_bound : float or None
        Assumed bound u_bar on the NN approximation error ``|w_tilde^T xi|`` per channel, in the
        units of the commands (m/s, rad/s). ``None``: twice the largest model error over the
        uncertainty set along the reference (:func:`model_error_bound`), the error the nominal
        inverse dynamics leaves with the compensator off.
    position_bound_target : float
        Largest acceptable ultimate bound on ||h~||, m (> 0).
    decay_target : float
        Largest acceptable contraction factor per sample of the position and velocity loops, in
        (0, 1).
    objective : str
        One of :data:`OBJECTIVES`: ``"largest_eta"`` (default: fastest learning that meets the
        targets; ties broken toward fast decay), ``"smallest_bound"``, ``"fastest_decay"``,
        ``"weighted"`` (``weights`` on bound/target, decay and -eta*Omega_1).
    weights : tuple of 3 float
        Weights of the ``"weighted"`` objective (>= 0).
    conditions : str
        ``"corrected"`` (the derivation's, default) or ``"printed"`` (the paper's as printed).
    margin : float
        Margin the solver keeps on every inequality, relative to its limit (absolute where the
        limit is 0), > 0.
    position_gain_range : tuple of float
        Range allowed for k_x and k_y, within [0, 1]. With the printed tanh sign of (7) every
        certified quantity improves as k_x, k_y -> 0, so the objectives drive them to the lower
        end (a deadbeat position loop, commands ``(r_ref(k+1) - r(k)) / T0``); raise the lower end
        to keep a softer loop.
    """

    robot: RobotParams = PIONEER_2DX
    payload_range: tuple[float, float] = (0.0, 6.0)
    theta_rel_error: float = 0.1
    radius: float = 0.75
    rate: float = 0.03 * math.pi
    max_initial_error: float = 0.01
    M: int = 10
    approx_error_bound: float | None = None
    position_bound_target: float = 0.05
    decay_target: float = 0.9
    objective: str = "largest_eta"
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    conditions: str = "corrected"
    margin: float = 1e-3
    position_gain_range: tuple[float, float] = (0.0, 1.0)

    def __post_init__(self):
        if not isinstance(self.robot, RobotParams):
            raise ValueError(f"robot must be a RobotParams; got {type(self.robot).__name__}")
        lo, hi = (float(x) for x in self.payload_range)
        in_range("payload_range[0]", lo, 0, math.inf, low_open=False)
        if not (math.isfinite(hi) and hi >= lo):
            raise ValueError(f"payload_range[1] must be >= payload_range[0] = {lo:g}; got {hi!r}")
        object.__setattr__(self, "payload_range", (lo, hi))
        object.__setattr__(self, "theta_rel_error",
                           in_range("theta_rel_error", self.theta_rel_error, 0, 1, low_open=False))
        for name in ("radius", "rate", "max_initial_error", "position_bound_target", "margin"):
            object.__setattr__(self, name, in_range(name, getattr(self, name), 0))
        object.__setattr__(self, "decay_target", in_range("decay_target", self.decay_target, 0, 1))
        object.__setattr__(self, "M", integer("M", self.M, 1))
        if self.approx_error_bound is not None:
            object.__setattr__(self, "approx_error_bound",
                               in_range("approx_error_bound", self.approx_error_bound, 0))
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}; got {self.objective!r}")
        if self.conditions not in CONDITION_FORMS:
            raise ValueError(f"conditions must be one of {CONDITION_FORMS}; got "
                             f"{self.conditions!r}")
        lo_k, hi_k = (float(x) for x in self.position_gain_range)
        in_range("position_gain_range[0]", lo_k, 0.0, 1.0, low_open=False)
        in_range("position_gain_range[1]", hi_k, lo_k, 1.0, high_open=False)
        object.__setattr__(self, "position_gain_range", (lo_k, hi_k))
        w = tuple(float(x) for x in self.weights)
        if len(w) != 3 or not all(math.isfinite(x) and x >= 0 for x in w):
            raise ValueError(f"weights must be 3 numbers >= 0; got {self.weights!r}")
        object.__setattr__(self, "weights", w)

    @property
    def u_bar(self) -> float:
        """The approximation-error bound used (see ``approx_error_bound``)."""
        if self.approx_error_bound is not None:
            return self.approx_error_bound
        return 2.0 * model_error_bound(self)

    def uncertainty_points(self) -> list[tuple[float, np.ndarray]]:
        """The vertices of the uncertainty set: (payload mass, true theta) pairs."""
        th0 = np.asarray(self.robot.theta)
        masses = sorted(set(self.payload_range))
        corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T
        points = []
        for m in masses:
            base = payload_theta(th0, Payload(mass=m)) if m > 0 else th0
            for c in corners:
                points.append((m, base * (1 + self.theta_rel_error * c)))
        return points


DEFAULT_SPEC = DesignSpec()
"""The paper's robot and experiment: Pioneer 2-DX, payload 0-6 kg, theta within 10 %, circle
(59)."""

_SPEC_KEYS = {f for f in DesignSpec.__dataclass_fields__ if f != "robot"}


def spec_from_dict(data: dict) -> DesignSpec:
    """A :class:`DesignSpec` from a plain dict (the TOML layout: a ``[robot]`` table with
    ``preset`` or ``theta`` and optional ``a, T0, v_max, w_max``; a ``[design]`` table with the
    other fields). Unknown keys are errors."""
    unknown = set(data) - {"robot", "design"}
    if unknown:
        raise ValueError(f"unknown table(s) {sorted(unknown)}; expected 'robot' and 'design'")
    robot = robot_from_table(data.get("robot", "pioneer_2dx"))
    design = dict(data.get("design", {}))
    bad = set(design) - _SPEC_KEYS
    if bad:
        raise ValueError(f"unknown design key(s) {sorted(bad)}; accepted: {sorted(_SPEC_KEYS)}")
    for key in ("payload_range", "weights", "position_gain_range"):
        if key in design:
            design[key] = tuple(design[key])
    return DesignSpec(robot=robot, **design)


def load_spec(path) -> DesignSpec:
    """Read a design spec from a TOML file (see :func:`spec_from_dict`)."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise ValueError(f"spec file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"spec file {path} is not valid TOML: {exc}") from None
    return spec_from_dict(data)


# --- the model error that the compensator must learn -------------------------------------------

@lru_cache(maxsize=None)
def _ideal_compensation_fn():
    args = [v, omega, v_c, omega_c, v_c_next, omega_c_next, *Omega, *Omega_tilde, k_v, k_w]
    expr = dyn.ideal_compensation().subs({sp.Symbol("delta_v", real=True): 0,
                                          sp.Symbol("delta_omega", real=True): 0})
    return to_numpy(expr, args)


@lru_cache(maxsize=32)
def model_error_bound(spec: DesignSpec) -> float:
    """Largest ideal compensation (35), derived, over the uncertainty set on the steady circle.

    With the compensator off this is the NN approximation error ``w_tilde^T xi`` (w = 0), per
    channel, in the units of the commands; the larger of the two channels is returned.
    """
    vel = np.array([spec.radius * spec.rate, spec.rate])
    f = _ideal_compensation_fn()
    Om_nom = spec.robot.Omega
    worst = 0.0
    for _, th in spec.uncertainty_points():
        Om_true = RobotParams(theta=tuple(th), a=spec.robot.a, T0=spec.robot.T0).Omega
        u = np.ravel(f(*vel, *vel, *vel, *Om_true, *(Om_nom - Om_true), 0.5, 0.5))
        worst = max(worst, float(np.max(np.abs(u))))
    return worst


# --- conditions as sympy expressions --------------------------------------------------------------

@dataclass(frozen=True)
class _ConditionForm:
    name: str
    expr: sp.Expr  # the quantity, a function of the decision variables
    sense: str  # "<=", ">=" or "=="
    limit: float
    relaxable: bool = False  # a target of the spec (may be relaxed to explain infeasibility)


#: The solver's stand-in for max(k_x, k_y): an extra decision variable with k_max >= k_x, k_y.
#: Every condition increases with it, so any feasible k_max >= max(k_x, k_y) is conservative.
K_MAX = sp.Symbol("k_max", positive=True)


def _kmax(for_solver: bool):
    return K_MAX if for_solver else sp.Max(k_x, k_y)


def _smooth(expr: sp.Expr) -> sp.Expr:
    """The solver form of a condition: Max/Min of gains replaced by K_MAX (conservative, since
    the conditions increase with each), ``min(K h0, ||L||)`` of (7) by ``K h0``."""
    def repl(e):
        if isinstance(e, (sp.Max, sp.Min)) and set(e.args) == {k_x, k_y}:
            return K_MAX
        if isinstance(e, sp.Min):
            return [arg for arg in e.args if not arg.has(l_x)][0]
        return e
    return expr.replace(lambda e: isinstance(e, (sp.Max, sp.Min)), repl)


def _ball(spec: DesignSpec, channel: int) -> sp.Expr:
    """The velocity ball radius (48) of one channel as a function of the decision variables."""
    ch = lyap.channel_symbols(spec.M)
    k = (k_v, k_w)[channel]
    Om = float(spec.robot.Omega[channel])
    if spec.conditions == "corrected":
        r = lyap.velocity_ball_radius(spec.M).subs(lyap.norm_xi_sq, spec.M)
    else:
        r = printed_equations()["48"]
    return r.subs({ch.k: k, ch.Omega: Om, lyap.u_bar: spec.u_bar})


def _lyapunov_coefficient(spec: DesignSpec, channel: int) -> sp.Expr:
    """The coefficient of e^2 in the sufficient condition (47): must be positive."""
    ch = lyap.channel_symbols(spec.M)
    k = (k_v, k_w)[channel]
    if spec.conditions == "corrected":
        f = sp.expand(lyap.velocity_sufficient_condition(spec.M))
        coeff = f.coeff(lyap._abs_e, 2).subs(lyap.norm_xi_sq, spec.M)
    else:
        coeff = 1 - ch.k**2 - eta**2  # the denominator of the printed (48)
    return coeff.subs(ch.k, k)


def _position_bound(spec: DesignSpec) -> sp.Expr:
    e_norm = sp.sqrt(_ball(spec, 0) ** 2 + _ball(spec, 1) ** 2)
    if spec.conditions == "corrected":
        facts = kin.norm_facts()
        b = kin.ultimate_bound_small().subs({kin.norm_H: facts[kin.norm_H],
                                             kin.norm_K: _kmax(False),
                                             kin.lambda_min: 1 - _kmax(False) ** 2})
    else:
        b = printed_equations()["54"]
    return b.subs({kin.norm_e: e_norm, T0: spec.robot.T0, a: spec.robot.a})


def _command_bounds(spec: DesignSpec) -> tuple[sp.Expr, sp.Expr]:
    chord = 2 * spec.radius * math.sin(spec.rate * spec.robot.T0 / 2)
    subs = {kin.norm_dref: chord, kin.norm_h0: spec.max_initial_error, kin.norm_K: _kmax(False),
            kin.norm_L: sp.sqrt(l_x**2 + l_y**2), T0: spec.robot.T0, a: spec.robot.a}
    vb, wb = kin.command_bound()
    return vb.subs(subs), wb.subs(subs)


def _conditions(spec: DesignSpec) -> list[_ConditionForm]:
    Om = spec.robot.Omega
    eq46 = printed_equations()["46"]  # eta = k/Omega_i
    ch = lyap.channel_symbols(spec.M)
    vb, wb = _command_bounds(spec)
    conds = [
        _ConditionForm("eq46_v: eta = k_v/Omega_1", eta - eq46.subs({ch.k: k_v, ch.Omega: Om[0]}),
                       "==", 0.0),
        _ConditionForm("eq46_w: eta = k_w/Omega_2", eta - eq46.subs({ch.k: k_w, ch.Omega: Om[1]}),
                       "==", 0.0),
    ]
    lo, hi = spec.position_gain_range
    for name, k, low, high in (("k_x", k_x, lo, hi), ("k_y", k_y, lo, hi),
                               ("k_v", k_v, 0.0, 1.0), ("k_w", k_w, 0.0, 1.0)):
        conds.append(_ConditionForm(f"{name} > {low:g}", k, ">=", low))
        conds.append(_ConditionForm(f"{name} < {high:g}", k, "<=", high))
    conds += [
        _ConditionForm("lyapunov_v (47): 1 - k_v^2 - eta^2 M > 0" if spec.conditions ==
                       "corrected" else "lyapunov_v (48): q_v - eta^2 > 0",
                       _lyapunov_coefficient(spec, 0), ">=", 0.0),
        _ConditionForm("lyapunov_w (47): 1 - k_w^2 - eta^2 M > 0" if spec.conditions ==
                       "corrected" else "lyapunov_w (48): q_w - eta^2 > 0",
                       _lyapunov_coefficient(spec, 1), ">=", 0.0),
        _ConditionForm("position ultimate bound (54) <= target", _position_bound(spec), "<=",
                       spec.position_bound_target, True),
        _ConditionForm("position decay max(k_x, k_y) <= target", _kmax(False), "<=",
                       spec.decay_target, True),
        _ConditionForm("velocity decay k_v <= target", k_v, "<=", spec.decay_target, True),
        _ConditionForm("velocity decay k_w <= target", k_w, "<=", spec.decay_target, True),
        _ConditionForm("command |v_c| <= v_max (7)", vb, "<=", spec.robot.v_max, True),
        _ConditionForm("command |w_c| <= w_max (7)", wb, "<=", spec.robot.w_max, True),
        _ConditionForm("l_x > 0", l_x, ">=", 0.0),
        _ConditionForm("l_y > 0", l_y, ">=", 0.0),
    ]
    if spec.conditions == "printed":
        conds += [_ConditionForm("k_x/l_x < 1 (after (9))", k_x / l_x, "<=", 1.0),
                  _ConditionForm("k_y/l_y < 1 (after (9))", k_y / l_y, "<=", 1.0)]
    return conds


# --- results -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Condition:
    """One condition of the certificate: ``value sense limit`` holds with ``margin`` to spare."""

    name: str
    value: float
    sense: str
    limit: float
    margin: float
    holds: bool

    def to_dict(self) -> dict:
        return {"name": self.name, "value": self.value, "sense": self.sense,
                "limit": self.limit, "margin": self.margin, "holds": self.holds}


@dataclass(frozen=True)
class Certificate:
    """Every condition re-evaluated in numpy after the solve."""

    conditions: tuple[Condition, ...]
    velocity_ball: tuple[float, float]
    position_bound: float

    @property
    def holds(self) -> bool:
        return all(c.holds for c in self.conditions)

    def to_dict(self) -> list[dict]:
        return [c.to_dict() for c in self.conditions]


@dataclass(frozen=True)
class SolverInfo:
    """What the solver reported."""

    status: str
    success: bool
    iterations: int
    time: float
    solves: int = 1

    def to_dict(self) -> dict:
        return {"status": self.status, "success": self.success, "iterations": self.iterations,
                "time": self.time, "solves": self.solves}


@dataclass(frozen=True)
class GainDesign:
    """A synthesized design: the gains, its certificate and how it was obtained."""

    spec: DesignSpec
    gains: Gains
    certificate: Certificate
    solver: SolverInfo
    u_bar: float
    uncertainty_checked: tuple = ()

    def to_dict(self) -> dict:
        g = self.gains
        return {"gains": {n: getattr(g, n) for n in _NAMES if n != "eta"},
                "eta": g.eta, "certificate": self.certificate.to_dict(),
                "certificate_holds": self.certificate.holds,
                "velocity_ball": list(self.certificate.velocity_ball),
                "position_bound": self.certificate.position_bound,
                "approx_error_bound": self.u_bar, "conditions_form": self.spec.conditions,
                "solver": self.solver.to_dict(), "feasible": True}


@dataclass(frozen=True)
class InfeasibleDesign:
    """No gains meet the spec: what must be relaxed, and by how much."""

    spec: DesignSpec
    relaxations: tuple[tuple[str, float, str], ...]
    solver: SolverInfo
    u_bar: float

    def to_dict(self) -> dict:
        return {"feasible": False, "gains": None, "eta": None, "certificate": [],
                "relax": [{"condition": n, "by": by, "advice": adv}
                          for n, by, adv in self.relaxations],
                "approx_error_bound": self.u_bar, "solver": self.solver.to_dict()}


# --- the program -------------------------------------------------------------------------------

@lru_cache(maxsize=32)
def _compiled(spec: DesignSpec):
    """CasADi and numpy forms of every condition and of the objective terms of ``spec``."""
    conds = _conditions(spec)
    z = ca.SX.sym("z", len(_DECISION) + 1)  # the gains, eta, and K_MAX
    zs = [z[i] for i in range(len(_DECISION) + 1)]
    args = (*_DECISION, K_MAX)
    g_ca = [to_casadi(_smooth(c.expr), args, zs) for c in conds]
    g_np = [to_numpy(c.expr, _DECISION) for c in conds]
    bound = _position_bound(spec)
    bound_ca = ca.Function("position_bound", [z], [to_casadi(_smooth(bound), args, zs)])
    balls = [to_numpy(_ball(spec, i), _DECISION) for i in range(2)]
    return conds, ca.Function("conditions", [z], [ca.vertcat(*g_ca)]), g_np, bound_ca, \
        to_numpy(bound, _DECISION), balls


def _initial_guess(spec: DesignSpec) -> np.ndarray:
    Om = spec.robot.Omega
    k = 0.3
    return np.array([0.3, 0.3, 0.2, 0.2, k, k * Om[1] / Om[0], k / Om[0], 0.3])


def _objective(spec: DesignSpec, z, bound_ca):
    Om1 = float(spec.robot.Omega[0])
    b = bound_ca(z) / spec.position_bound_target
    decay = z[7] + z[4] + z[5]  # the position and velocity loops' contraction factors
    # l_x, l_y enter no corrected condition: keep them at the largest initial error, where the
    # tanh of (7) is still near its linear range
    reg = 1e-4 * ((z[2] - spec.max_initial_error) ** 2 + (z[3] - spec.max_initial_error) ** 2)
    if spec.objective == "largest_eta":
        return -z[6] * Om1 + 1e-2 * z[7] + reg
    if spec.objective == "smallest_bound":
        return b + reg
    if spec.objective == "fastest_decay":
        return decay + 1e-3 * b + reg
    w1, w2, w3 = spec.weights
    return w1 * b + w2 * decay - w3 * z[6] * Om1 + reg


def _required_margin(spec: DesignSpec, c: _ConditionForm) -> float:
    """The margin the solver keeps on an inequality: relative to its limit (absolute for 0)."""
    return spec.margin * (abs(c.limit) if c.limit != 0 else 1.0)


def _solve(spec: DesignSpec, slack: bool, extra=None, eta_min: float | None = None):
    conds, g_fun, _, bound_ca, _, _ = _compiled(spec)
    opti = ca.Opti()
    z = opti.variable(len(_DECISION) + 1)
    opti.subject_to(z[7] >= z[0])
    opti.subject_to(z[7] >= z[1])
    g = g_fun(z)
    slacks = opti.variable(len(conds)) if slack else None
    for i, c in enumerate(conds):
        s = slacks[i] if slack and c.relaxable else 0
        m = _required_margin(spec, c)
        if c.sense == "==":
            opti.subject_to(g[i] == c.limit)
        elif c.sense == "<=":
            opti.subject_to(g[i] <= c.limit - m + s)
        else:
            opti.subject_to(g[i] >= c.limit + m - s)
    opti.subject_to(opti.bounded(1e-3, z[2:4], 2.0))  # l_x, l_y: keep the search in a box
    for constraint in (extra or ()):
        opti.subject_to(constraint(z))
    if eta_min is not None:
        opti.subject_to(z[6] >= eta_min)
    if slack:
        opti.subject_to(slacks >= 0)
        opti.minimize(ca.sum1(slacks) + 1e-6 * _objective(spec, z, bound_ca))
    else:
        opti.minimize(_objective(spec, z, bound_ca))
    opti.set_initial(z, _initial_guess(spec))
    opti.solver("ipopt", {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"})
    t = time.perf_counter()
    try:
        sol = opti.solve()
        ok = True
        stats = sol.stats()
        zv = np.asarray(sol.value(z), dtype=float).ravel()
        sv = np.asarray(sol.value(slacks), dtype=float).ravel() if slack else None
    except RuntimeError:
        ok = False
        stats = opti.stats()
        zv = np.asarray(opti.debug.value(z), dtype=float).ravel()
        sv = np.asarray(opti.debug.value(slacks), dtype=float).ravel() if slack else None
    info = SolverInfo(status=str(stats.get("return_status", "unknown")), success=ok,
                      iterations=int(stats.get("iter_count", -1)),
                      time=time.perf_counter() - t)
    return ok, zv, sv, info, conds


def certify(spec: DesignSpec, gains: Gains, robust: bool = True) -> Certificate:
    """Evaluate every condition of ``spec`` for ``gains`` in numpy (independent of any solve);
    with ``robust``, also the linearized cascade's spectral radius over the uncertainty set
    (eigenvalues of the symbolic Jacobian at each point's fixed point)."""
    conds, _, g_np, _, bound_np, balls = _compiled(spec)
    z = [getattr(gains, n) for n in _NAMES]
    out = []
    for c, f in zip(conds, g_np):
        value = float(f(*z))
        if c.sense == "==":
            margin = EQUALITY_TOL - abs(value - c.limit)  # within the tolerance of an equality
            holds = margin > 0
        elif c.sense == "<=":
            margin = c.limit - value
            holds = margin > 0
        else:
            margin = value - c.limit
            holds = margin > 0
        out.append(Condition(c.name, value, c.sense, c.limit, margin, bool(holds)))
    if robust:
        rho = robust_stability(spec, gains).spectral_radius
        worst = float(np.nanmax(rho)) if np.all(np.isfinite(rho)) else math.inf
        out.append(Condition("linearized loop stable over the uncertainty set: max spectral "
                             "radius < 1", worst, "<=", 1.0, 1.0 - worst, worst < 1.0))
    return Certificate(tuple(out), (float(balls[0](*z)), float(balls[1](*z))), float(bound_np(*z)))


def _gains_from(z: np.ndarray, spec: DesignSpec) -> Gains:
    return Gains(k_x=z[0], k_y=z[1], l_x=z[2], l_y=z[3], k_v=z[4], k_w=z[5], eta=z[6], M=spec.M)


def _explain(spec: DesignSpec, sv: np.ndarray, conds) -> tuple[tuple[str, float, str], ...]:
    out = []
    for c, s in zip(conds, sv):
        if s <= 1e-6 or c.sense == "==":
            continue
        advice = f"relax '{c.name}' by {s:.4g}"
        if c.name.startswith("position ultimate bound"):
            allowed = spec.position_bound_target - _required_margin(spec, c)
            needed = allowed + s  # the smallest bound the other conditions allow
            u_needed = spec.u_bar * allowed / needed  # the bound is proportional to u_bar
            advice = (f"the ultimate-bound target {spec.position_bound_target:g} m needs "
                      f"{needed:.4g} m, or an approximation-error bound of {u_needed:.4g} or "
                      f"less (now {spec.u_bar:.4g})")
        elif c.name.startswith("command"):
            advice += (f" (or a largest initial error below {spec.max_initial_error:g} m: the "
                       "r~/T0 term of (7) is not saturated)")
        out.append((c.name, float(s), advice))
    return tuple(out)


#: Power of the state matrix in the robust-stability constraint: rho(A) <= ||A^m||_F^(1/m).
STABILITY_POWER = 64
#: Largest spectral radius accepted over the uncertainty set.
STABILITY_RADIUS = 0.999


def _operating_point(spec: DesignSpec, gains: Gains):
    from .linear import OperatingPoint
    from .trajectories import circle
    return OperatingPoint(robot=spec.robot, gains=gains, trajectory=circle(spec.radius, spec.rate))


def robust_stability(spec: DesignSpec, gains: Gains, n_random: int = 16, seed: int = 0):
    """The linear analyses over the uncertainty set: spectral radius of the linearized cascade
    (compensator off) at each payload of ``payload_range`` x (vertices, centre and ``n_random``
    seeded points of the box of relative theta errors).

    Returns :class:`rbfanalysis.UncertaintyResult`.
    """
    from .robustness import uncertainty_sweep
    masses = tuple(sorted(set(spec.payload_range)))
    return uncertainty_sweep(_operating_point(spec, gains), masses=masses,
                             rel_error=spec.theta_rel_error, n_random=n_random, seed=seed)


@lru_cache(maxsize=None)
def _state_matrix_function():
    """The symbolic Jacobian A of the cascade (:mod:`rbfanalysis.symbolic.loop`) as one CasADi
    Function of (state, inputs, params), built once."""
    from .symbolic.convert import casadi_function
    from .symbolic.loop import closed_loop_jacobians, loop_symbols
    syms = loop_symbols()
    A = closed_loop_jacobians()[0]
    args = [*syms.state, *syms.inputs, *syms.params]
    return casadi_function("cascade_state_matrix", A, args), syms


def _stability_constraint(spec: DesignSpec, gains: Gains, mass: float, param_error):
    """A constraint builder excluding gains whose linearized loop is unstable at one point of the
    uncertainty set: ``||A(gains)^m||_F <= STABILITY_RADIUS^m`` (sufficient for rho(A) below it),
    with A the symbolic Jacobian of the cascade at the fixed point of the current design."""
    from .disturbances import Disturbances
    from ._cascade import loop_params
    from .linear import linearize_loop
    op = _operating_point(spec, gains).replace(
        disturbances=Disturbances(payload=Payload(mass=mass) if mass > 0 else None,
                                  param_error=tuple(param_error)))
    z_eq = linearize_loop(op).z_eq
    F_A, syms = _state_matrix_function()
    params = loop_params(op)
    gain_index = {name: _NAMES.index(name) for name in ("k_x", "k_y", "l_x", "l_y", "k_v", "k_w")}
    m_exp = int(math.log2(STABILITY_POWER))

    def build(z):
        p = [z[gain_index[name]] if name in gain_index else float(params[name])
             for name in syms.param_names]
        Am = ca.reshape(F_A(ca.vertcat(*z_eq.tolist(), *[0.0] * len(syms.inputs), *p)), 5, 5)
        for _ in range(m_exp):
            Am = ca.mtimes(Am, Am)
        return ca.sumsqr(Am) <= STABILITY_RADIUS ** (2 * STABILITY_POWER)
    return build


def _uncertainty_constraints(spec: DesignSpec, gains: Gains) -> list:
    res = robust_stability(spec, gains)
    rho = res.spectral_radius
    bad = np.flatnonzero(~(rho < STABILITY_RADIUS))
    if bad.size == 0:
        return []
    # the worst few points (NaN: no fixed point, treated as worst)
    order = bad[np.argsort(-np.nan_to_num(rho[bad], nan=np.inf))][:3]
    return [_stability_constraint(spec, gains, float(res.masses[i]), res.param_errors[i])
            for i in order]


def synthesize(spec: DesignSpec = DEFAULT_SPEC, robust: bool = True,
               max_rounds: int = 6) -> GainDesign | InfeasibleDesign:
    """Choose gains and eta that meet ``spec``; certify them.

    Parameters
    ----------
    spec : DesignSpec
        What the design must achieve.
    robust : bool
        Check each solution with the linear analyses over the uncertainty set
        (:func:`robust_stability`); where the linearized cascade is not stable at some point, add
        that point as a constraint (:data:`STABILITY_POWER`) and solve again, until the set is
        covered or ``max_rounds`` solves have been made (then the design is reported with the
        failing condition in its certificate).

    Returns
    -------
    GainDesign or InfeasibleDesign

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> design = rbf.synthesize()
    >>> design.certificate.holds
    True
    """
    ok, zv, info, extra, checked, sv, conds = _robust_solve(spec, robust, max_rounds)
    if not ok:
        if sv is None:
            return InfeasibleDesign(spec, (("solver", math.nan, "the relaxed program did not "
                                            "solve either: " + info.status),), info, spec.u_bar)
        return InfeasibleDesign(spec, _explain(spec, sv, conds), info, spec.u_bar)
    gains = _gains_from(zv, spec)
    solver = info
    cert = certify(spec, gains, robust=robust)
    return GainDesign(spec, gains, cert, solver, spec.u_bar, checked)


def _robust_solve(spec: DesignSpec, robust: bool, max_rounds: int, extra=(),
                  eta_min: float | None = None):
    """Solve; with ``robust``, add unstable uncertainty points as constraints and solve again.

    Returns ``(ok, z, info, extra, checked, slacks, conds)``; on failure the slack program's
    solution explains it (``slacks``; None if that failed too).
    """
    extra = list(extra)
    solves, total_time, iters = 0, 0.0, 0
    checked: tuple = ()
    for _ in range(max_rounds):
        ok, zv, _, info, conds = _solve(spec, slack=False, extra=extra, eta_min=eta_min)
        solves += 1
        total_time += info.time
        iters += max(info.iterations, 0)
        if not ok:
            ok_s, _, sv, info_s, conds = _solve(spec, slack=True, extra=extra, eta_min=eta_min)
            info = SolverInfo(info.status, False, iters + max(info_s.iterations, 0),
                              total_time + info_s.time, solves + 1)
            return False, zv, info, extra, checked, (sv if ok_s else None), conds
        if not robust:
            break
        new = _uncertainty_constraints(spec, _gains_from(zv, spec))
        checked += (len(new),)
        if not new:
            break
        extra += new
    info = SolverInfo(info.status, True, iters, total_time, solves)
    return True, zv, info, extra, checked, None, conds


# --- trade-off study ---------------------------------------------------------------------------

@dataclass(frozen=True)
class ParetoFront:
    """Smallest certified position bound for each lower limit on the learning rate eta."""

    spec: DesignSpec
    eta_min: np.ndarray
    eta: np.ndarray
    position_bound: np.ndarray
    k_v: np.ndarray
    feasible: np.ndarray


def pareto_front(spec: DesignSpec = DEFAULT_SPEC, n_points: int = 20,
                 robust: bool = True) -> ParetoFront:
    """The trade-off between learning rate and ultimate bound (epsilon-constraint method).

    For ``n_points`` values of ``eta_min`` from 0 up to the largest feasible eta, minimise the
    position bound subject to ``eta >= eta_min``; with ``robust`` every point is also stable over
    the uncertainty set (as in :func:`synthesize`) and certified.
    """
    if n_points < 2:
        raise ValueError(f"n_points must be >= 2; got {n_points!r}")
    top_spec = replace(spec, objective="largest_eta")
    ok, z_top, _, extra, _, _, _ = _robust_solve(top_spec, robust, 6)
    if not ok:
        raise ValueError("the spec is infeasible: no Pareto front (see synthesize)")
    bound_spec = replace(spec, objective="smallest_bound")
    grid = np.linspace(0.0, z_top[6], n_points)
    out = {"eta": [], "bound": [], "k_v": [], "ok": []}
    for e_min in grid:
        # the robustness constraints found for the fastest learner hold for the whole front
        ok, zv, _, extra, _, _, _ = _robust_solve(bound_spec, robust, 3, extra, float(e_min))
        cert = certify(bound_spec, _gains_from(zv, spec), robust=robust) if ok else None
        ok = ok and cert.holds
        out["eta"].append(zv[6] if ok else math.nan)
        out["bound"].append(cert.position_bound if ok else math.nan)
        out["k_v"].append(zv[4] if ok else math.nan)
        out["ok"].append(ok)
    return ParetoFront(spec, grid, np.array(out["eta"]), np.array(out["bound"]),
                       np.array(out["k_v"]), np.array(out["ok"]))
