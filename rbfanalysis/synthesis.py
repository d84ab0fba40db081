"""Gain and learning-rate synthesis with CasADi: a design, its certificate, infeasibility explained,
and the Pareto front between learning rate and ultimate bound.

The program (``casadi.Opti`` with IPOPT, written like CasADi's own examples: named decision
variables, then the constraints, then the objective) chooses ``k_x, k_y, l_x, l_y, k_v, k_w,
eta`` for a given tanh sign of (7) under

- eq. (46) as an equality for both channels (``eta = k_v/Omega_1 = k_w/Omega_2``),
- the gain ranges and the Lyapunov condition of the learning law,
- the certified position bound of :mod:`rbfanalysis.certificate`, ``R >= R_needed(R)`` (the
  comparison bound with the projection's hypothesis, noise and slip) and ``R <= target``,
- the decay per sample and the kinematic commands (7) for the largest initial error,
- stability of the linearized cascade over the uncertainty set for every delay from 0 to
  ``delay_steps`` and the command noise from the position noise (H2): checked after each solve
  and, where they fail, added as constraints at the failing points and solved again.

Every bound is a sympy expression of :mod:`rbfanalysis.symbolic` converted to CasADi; the
certificate re-evaluates every condition in numpy after the solve. Where the spec leaves the tanh
sign free, both signs are solved and the certified design with the better objective is kept (the
printed +1 does not survive one sample of delay). A delay predictor is not among the choices: see
:func:`predictor_choice`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import numpy as np
import sympy as sp

from .certificate import C_N, K_MAX, Certificate, Settings, certify, chain, robust_radius, \
    steady_model_error
from .disturbances import Disturbances, Noise, Payload
from .params import Gains
from .scenario import Scenario, scenario_to_dict
from .spec import DEFAULT_SPEC, DesignSpec
from .symbolic import bounded as bd
from .symbolic.convert import to_casadi
from .symbolic.symbols import eta as eta_s, k_v as kv_s, k_w as kw_s, k_x as kx_s, \
    k_y as ky_s, l_x as lx_s, l_y as ly_s
from .trajectories import circle

__all__ = ["SolverInfo", "Relaxation", "GainDesign", "InfeasibleDesign", "synthesize",
           "robust_stability", "default_weight_bound", "predictor_choice", "STABILITY_POWER",
           "STABILITY_RADIUS", "ParetoFront", "pareto_front"]

GAIN_NAMES = ("k_x", "k_y", "l_x", "l_y", "k_v", "k_w", "eta")
"""The gains the program chooses."""
STABILITY_POWER = 256
"""Power of the state matrix in the robust-stability constraint: rho(A) <= ||A^m||_F^(1/m) (a
high power keeps the bound near rho where A is far from normal, as the learning loop's is)."""
STABILITY_RADIUS = 0.999
"""Largest spectral radius accepted over the uncertainty set (a margin below 1)."""
L_BOX = (1e-3, 2.0)
"""The box of l_x, l_y, m: the saturation levels of (7) enter the bounds only through tanh's
slope, so the search is kept in a physical range."""
L_REG = 1e-4
"""Weight of the regularisation that keeps l_x, l_y near 1 m where no condition fixes them."""
TIE = 1e-2
"""Weight of the secondary objective terms (ties broken toward a small bound and fast decay)."""
SLACK_WEIGHT = 1e-6
"""Weight of the objective in the relaxed program (the slacks dominate)."""
BOUND_GAP = 1e-6
"""The gains' simple bounds stay this far below 1 (the bounds divide by 1 - k)."""
MAX_ITER = 500
"""IPOPT iterations per solve (a program that needs more is reported as not solved)."""
WEIGHT_BOUND_FACTOR = 1.0
"""Default W: this times the steady model error over sqrt(M) (see :func:`default_weight_bound`)."""
_STARTS = {1: {"k_x": 0.3, "k_v": 0.1, "l_x": 0.2}, -1: {"k_x": 0.9, "k_v": 0.05, "l_x": 1.0}}
"""Initial guesses per tanh sign (the sign -1 needs slow loops to survive a delay)."""


def default_weight_bound(spec: DesignSpec) -> tuple[float, float]:
    """``W = f_steady / sqrt(M)`` per channel: with every activation at 1 the M neurons can then
    output the largest model error on the steady circle (:func:`rbfanalysis.certificate.
    steady_model_error`), no more. A larger W gives the compensator more authority and the
    certificate a larger hypothesis ``u_bar = f_bar + W sqrt(M)``; the spec's ``weight_bound``
    overrides it."""
    if spec.weight_bound is not None:
        return spec.weight_bound
    f = steady_model_error(spec)
    return tuple(WEIGHT_BOUND_FACTOR * fi / math.sqrt(spec.M) for fi in f)


def predictor_choice(spec: DesignSpec, gains: Gains) -> tuple[str, str]:
    """Whether the design takes a delay predictor, and why: a predictor over d samples makes the
    nominal velocity loop ``v(k+1) = alpha v(k) + u(k-d)/Omega_1`` with the inverse dynamics on
    the predicted state exact for a delay of exactly d; for a shorter actual delay the loop is
    ``[[alpha(1 - k - alpha), -(k + alpha)], [-(k + alpha) alpha, -(k + alpha)]]`` (d = 1 on an
    undelayed robot), unstable for the Pioneer's alpha. The spec covers delays 0 to
    ``delay_steps``, so the design takes none."""
    if spec.delay_steps == 0:
        return "none", "no command delay to predict"
    Om = spec.robot.Omega
    alpha, k = Om[3] / Om[0], gains.k_v
    A = np.array([[alpha * (1 - k - alpha), -(k + alpha)], [-(k + alpha) * alpha, -(k + alpha)]])
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    return "none", (f"a one-sample predictor would make the nominal velocity loop at delay 0 "
                    f"{'unstable' if rho >= 1 else 'stable'} (spectral radius {rho:.3g}); the "
                    f"spec covers delays 0 to {spec.delay_steps}")


# --- results -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class SolverInfo:
    """What the solver reported (over all the solves of a synthesis)."""

    status: str
    success: bool
    iterations: int
    time: float
    solves: int = 1

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"status": self.status, "success": self.success, "iterations": self.iterations,
                "time": self.time, "solves": self.solves}


@dataclass(frozen=True)
class Relaxation:
    """A condition that the spec must relax, by how much, and in words."""

    condition: str
    by: float
    advice: str

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"condition": self.condition, "by": self.by, "advice": self.advice}


@dataclass(frozen=True, eq=False)
class GainDesign:
    """A synthesized design: the gains, the controller settings, the certificate and how it was
    obtained.

    Attributes
    ----------
    spec : DesignSpec
    gains : Gains
        Including ``weight_bound``.
    settings : Settings
        The tanh sign, the weight bound and the learning law.
    certificate : Certificate
    solver : SolverInfo
    choices : dict
        The choices the synthesis took and why (``tanh_sign``, ``predictor``).
    uncertainty_checked : tuple of int
        Points added as robust-stability constraints per round.
    """

    spec: DesignSpec
    gains: Gains
    settings: Settings
    certificate: Certificate
    solver: SolverInfo
    choices: dict = field(default_factory=dict)
    uncertainty_checked: tuple = ()

    @property
    def u_bar(self) -> float:
        """The larger channel's hypothesis bound ``f_bar + W sqrt(M)`` (command units)."""
        return max(self.certificate.u_bar)

    @property
    def predictor(self) -> str:
        """``"none"``: the design takes no delay predictor (see :func:`predictor_choice`; the
        reason is ``choices["predictor"]``)."""
        return "none"

    def scenario(self, **overrides) -> Scenario:
        """A scenario that runs the design's whole controller: its gains (and weight bound),
        learning law, tanh sign, the spec's robot and reference; the robot's command delay and
        position noise of the spec (bounded as the certificate covers); no payload, friction or
        slip unless given in ``overrides`` (any :class:`rbfanalysis.Scenario` field)."""
        spec = self.spec
        base = dict(robot=spec.robot, trajectory=circle(spec.radius, spec.rate),
                    controller="rbf", gains=self.gains, tanh_sign=self.settings.tanh_sign,
                    update_law=self.settings.update_law,
                    disturbances=Disturbances(delay=spec.delay_steps,
                                              noise=Noise(position=spec.position_noise,
                                                          bound=spec.noise_bound)))
        base.update(overrides)
        return Scenario(**base)

    def to_dict(self) -> dict:
        """The JSON payload of ``rbfanalysis design`` (the DESIGN contract: ``gains``, ``eta``,
        ``certificate``, ``solver``, and the controller settings)."""
        g, cert = self.gains, self.certificate
        return {"gains": {n: getattr(g, n) for n in GAIN_NAMES if n != "eta"},
                "eta": g.eta, "certificate": cert.to_dict(), "certificate_holds": cert.holds,
                "velocity_ball": list(cert.velocity_bound), "position_bound": cert.position_bound,
                "bounds": cert.bounds_dict(), "approx_error_bound": self.u_bar,
                "conditions_form": self.spec.conditions, "solver": self.solver.to_dict(),
                "feasible": True, "update_law": self.settings.update_law,
                "tanh_sign": self.settings.tanh_sign, "delay_steps": self.spec.delay_steps,
                "weight_bound": list(self.settings.weight_bound), "predictor": self.predictor,
                "choices": dict(self.choices),
                "controller_scenario": scenario_to_dict(self.scenario())}

    def __repr__(self) -> str:
        g = self.gains
        return (f"GainDesign(k_x={g.k_x:.4g}, k_y={g.k_y:.4g}, k_v={g.k_v:.4g}, "
                f"k_w={g.k_w:.4g}, eta={g.eta:.4g}, tanh_sign={self.settings.tanh_sign}, "
                f"certificate={self.certificate!r})")


@dataclass(frozen=True, eq=False)
class InfeasibleDesign:
    """No gains meet the spec: what must be relaxed, and by how much."""

    spec: DesignSpec
    relaxations: tuple[Relaxation, ...]
    solver: SolverInfo
    u_bar: float = math.nan

    def to_dict(self) -> dict:
        """JSON-ready (``feasible: false`` and the relaxations)."""
        return {"feasible": False, "gains": None, "eta": None, "certificate": [],
                "relax": [r.to_dict() for r in self.relaxations],
                "approx_error_bound": self.u_bar, "solver": self.solver.to_dict()}

    def __repr__(self) -> str:
        return f"InfeasibleDesign(relax={[r.condition for r in self.relaxations]})"


# --- the program ---------------------------------------------------------------------------------

_ARGS = (kx_s, ky_s, lx_s, ly_s, kv_s, kw_s, eta_s, K_MAX, C_N, bd.R)
"""The sympy symbols of the decision variables, in the order of :data:`_VARIABLES`."""
_VARIABLES = GAIN_NAMES + ("k_max", "c_n", "R")


@dataclass(frozen=True)
class _Form:
    """A condition of the program: ``expr sense limit`` (``relaxable``: a target of the spec)."""

    name: str
    expr: sp.Expr
    sense: str
    limit: float
    relaxable: bool = False


def _printed_forms(spec: DesignSpec, settings: Settings) -> list[_Form]:
    """The paper's conditions as printed (for comparison): the printed (48) with the derived
    ``u_bar`` feeding the printed (54), ``q - eta^2 > 0`` and ``k/l < 1``."""
    from .paper import printed_equations
    from .symbolic import kinematics as kin
    from .symbolic import lyapunov as lyap
    from .symbolic.symbols import T0, a
    from .certificate import model_error_bound
    ch = lyap.channel_symbols(spec.M)
    b = model_error_bound(spec)
    W = settings.weight_bound
    u = [b.f_bar[i] + W[i] * math.sqrt(spec.M) for i in range(2)]
    Om = spec.robot.Omega
    balls = [printed_equations()["48"].subs({ch.k: k, ch.Omega: Om[i], lyap.u_bar: u[i]})
             for i, k in enumerate((kv_s, kw_s))]
    bound = printed_equations()["54"].subs({kin.norm_e: sp.sqrt(balls[0] ** 2 + balls[1] ** 2),
                                           T0: spec.robot.T0, a: spec.robot.a})
    return [
        _Form("lyapunov_v (48): q_v - eta^2 > 0", 1 - kv_s ** 2 - eta_s ** 2, ">=", 0.0),
        _Form("lyapunov_w (48): q_w - eta^2 > 0", 1 - kw_s ** 2 - eta_s ** 2, ">=", 0.0),
        _Form("k_x/l_x < 1 (after (9))", kx_s / lx_s, "<=", 1.0),
        _Form("k_y/l_y < 1 (after (9))", ky_s / ly_s, "<=", 1.0),
        _Form("position ultimate bound (54) <= target", bound.subs(
            {sp.Min(kx_s, ky_s): K_MAX, sp.Max(kx_s, ky_s): K_MAX}), "<=",
            spec.position_bound_target, True),
    ]


def _forms(spec: DesignSpec, settings: Settings) -> list[_Form]:
    """Every condition of the program for one tanh sign (the certificate's, in sympy)."""
    Om = spec.robot.Omega
    lo, hi = spec.position_gain_range
    T0, a = spec.robot.T0, spec.robot.a
    chord = 2 * spec.radius * math.sin(spec.rate * T0 / 2)
    h0 = spec.max_initial_error
    q0 = chord + h0 + K_MAX * h0  # (7) for the largest initial error, min(K h0, ||L||) <= K h0
    forms = [
        _Form("eq46_v: eta = k_v/Omega_1", eta_s - kv_s / Om[0], "==", 0.0),
        _Form("eq46_w: eta = k_w/Omega_2", eta_s - kw_s / Om[1], "==", 0.0),
        _Form(f"k_x > {lo:g}", kx_s, ">=", lo), _Form(f"k_x < {hi:g}", kx_s, "<=", hi),
        _Form(f"k_y > {lo:g}", ky_s, ">=", lo), _Form(f"k_y < {hi:g}", ky_s, "<=", hi),
        _Form("k_v > 0", kv_s, ">=", 0.0), _Form("k_v < 1", kv_s, "<=", 1.0),
        _Form("k_w > 0", kw_s, ">=", 0.0), _Form("k_w < 1", kw_s, "<=", 1.0),
        _Form("k_max >= k_x", K_MAX - kx_s, ">=", 0.0),
        _Form("k_max >= k_y", K_MAX - ky_s, ">=", 0.0),
        _Form("position decay max(k_x, k_y) <= target", K_MAX, "<=", spec.decay_target, True),
        _Form("velocity decay k_v <= target", kv_s, "<=", spec.decay_target, True),
        _Form("velocity decay k_w <= target", kw_s, "<=", spec.decay_target, True),
        _Form("command |v_c| <= v_max (7) for the largest initial error", q0 / T0, "<=",
              spec.robot.v_max, True),
        _Form("command |w_c| <= w_max (7) for the largest initial error", q0 / (a * T0), "<=",
              spec.robot.w_max, True),
    ]
    if spec.conditions == "printed":
        return forms + _printed_forms(spec, settings)
    c = chain(spec, settings)
    forms += [
        _Form("lyapunov_v: 1 - k_v^2 (1 + eta^2 M) > 0",
              1 - kv_s ** 2 * (1 + eta_s ** 2 * spec.M), ">=", 0.0),
        _Form("lyapunov_w: 1 - k_w^2 (1 + eta^2 M) > 0",
              1 - kw_s ** 2 * (1 + eta_s ** 2 * spec.M), ">=", 0.0),
        _Form("c_n >= noise factor x", C_N - c["noise_factor_x"], ">=", 0.0),
        _Form("c_n >= noise factor y", C_N - c["noise_factor_y"], ">=", 0.0),
        _Form("R >= R_needed(R) (the bound is invariant)", bd.R - c["R_needed"], ">=", 0.0),
        _Form("position ultimate bound (comparison, with noise and slip) <= target", bd.R, "<=",
              spec.position_bound_target, True),
    ]
    return forms


@lru_cache(maxsize=32)
def _compiled(spec: DesignSpec, settings: Settings):
    """The program's conditions as one CasADi Function of the decision vector (built once per
    spec and settings)."""
    forms = _forms(spec, settings)
    z = ca.SX.sym("z", len(_VARIABLES))
    vals = [z[i] for i in range(len(_VARIABLES))]
    g = [to_casadi(f.expr, _ARGS, vals) for f in forms]
    return forms, ca.Function("conditions", [z], [ca.vertcat(*g)], ["z"], ["g"])


def _initial_guess(spec: DesignSpec, settings: Settings) -> dict:
    start = _STARTS[settings.tanh_sign]
    Om = spec.robot.Omega
    lo, hi = spec.position_gain_range
    k = min(max(start["k_x"], lo + 0.01), hi - 0.01) if hi > lo else lo
    k_v = start["k_v"]
    return {"k_x": k, "k_y": k, "l_x": start["l_x"], "l_y": start["l_x"], "k_v": k_v,
            "k_w": k_v * Om[1] / Om[0], "eta": k_v / Om[0], "k_max": k, "c_n": 1.0 + k,
            "R": spec.position_bound_target}


def _objective(spec: DesignSpec, z: dict):
    """The spec's objective over the named decision variables (``z`` name -> MX)."""
    Om1 = float(spec.robot.Omega[0])
    bound = z["R"] / spec.position_bound_target
    decay = z["k_max"] + z["k_v"] + z["k_w"]  # the loops' contraction factors
    # l_x, l_y are fixed by no target: keep them near 1 m
    reg = L_REG * ((z["l_x"] - 1.0) ** 2 + (z["l_y"] - 1.0) ** 2)
    if spec.objective == "largest_eta":
        return -z["eta"] * Om1 + TIE * bound + reg
    if spec.objective == "smallest_bound":
        return bound + reg
    if spec.objective == "fastest_decay":
        return decay + TIE * bound + reg
    w1, w2, w3 = spec.weights
    return w1 * bound + w2 * decay - w3 * z["eta"] * Om1 + reg


def _required_margin(spec: DesignSpec, f: _Form) -> float:
    """The margin the solver keeps on an inequality: relative to its limit (absolute for 0)."""
    return spec.margin * (abs(f.limit) if f.limit != 0 else 1.0)


def _solve(spec: DesignSpec, settings: Settings, slack: bool, extra=(),
           eta_min: float | None = None):
    """One IPOPT solve; with ``slack``, the targets may be exceeded at a cost (to explain an
    infeasible spec). Returns ``(ok, z, slacks, info, forms)``."""
    forms, g_fun = _compiled(spec, settings)
    opti = ca.Opti()
    # decision variables, named as the paper's symbols
    z = {name: opti.variable() for name in _VARIABLES}
    zv = ca.vertcat(*[z[name] for name in _VARIABLES])
    g = g_fun(zv)
    slacks = opti.variable(len(forms)) if slack else None
    # constraints: the conditions, each with the spec's margin
    for i, f in enumerate(forms):
        s = slacks[i] if slack and f.relaxable else 0
        m = _required_margin(spec, f)
        if f.sense == "==":
            opti.subject_to(g[i] == f.limit)
        elif f.sense == "<=":
            opti.subject_to(g[i] <= f.limit - m + s)
        else:
            opti.subject_to(g[i] >= f.limit + m - s)
    # simple bounds (IPOPT keeps its iterates inside them): the gains' ranges, where every
    # expression of the program is defined
    lo, hi = spec.position_gain_range
    for name, (a, b) in {"k_x": (lo, hi), "k_y": (lo, hi), "k_max": (0.0, 1.0 - BOUND_GAP),
                         "k_v": (0.0, 1.0 - BOUND_GAP), "k_w": (0.0, 1.0 - BOUND_GAP),
                         "eta": (0.0, 10.0), "l_x": L_BOX, "l_y": L_BOX, "c_n": (0.0, 3.0),
                         "R": (0.0, 10.0)}.items():
        opti.subject_to(opti.bounded(a, z[name], b))
    for constraint in extra:
        opti.subject_to(constraint(z))
    if eta_min is not None:
        opti.subject_to(z["eta"] >= eta_min)
    # objective
    if slack:
        opti.subject_to(slacks >= 0)
        opti.minimize(ca.sum1(slacks) + SLACK_WEIGHT * _objective(spec, z))
    else:
        opti.minimize(_objective(spec, z))
    for name, value in _initial_guess(spec, settings).items():
        opti.set_initial(z[name], value)
    opti.solver("ipopt", {"print_time": False, "detect_simple_bounds": True,
                          "show_eval_warnings": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                          "ipopt.max_iter": MAX_ITER})
    t = time.perf_counter()
    try:
        sol = opti.solve()
        ok, stats = True, sol.stats()
        value = sol.value
    except RuntimeError:
        ok, stats = False, opti.stats()
        value = opti.debug.value
    zs = {name: float(value(z[name])) for name in _VARIABLES}
    sv = np.asarray(value(slacks), dtype=float).ravel() if slack else None
    info = SolverInfo(status=str(stats.get("return_status", "unknown")), success=ok,
                      iterations=int(stats.get("iter_count", -1)),
                      time=time.perf_counter() - t)
    return ok, zs, sv, info, forms


def _gains_from(z: dict, spec: DesignSpec, weight_bound) -> Gains:
    return Gains(**{n: z[n] for n in GAIN_NAMES}, M=spec.M, weight_bound=weight_bound)


__all__ += ["GAIN_NAMES"]


# --- robustness over the uncertainty set, with the command delay ---------------------------------

@lru_cache(maxsize=None)
def _jacobian_functions(tanh_sign: int, delay: int, learning: bool = False):
    """The symbolic Jacobians (A, B, C, D) of the cascade with the delay line (and the
    quasi-static learning law) as CasADi Functions of (state, inputs, params), built once."""
    from .symbolic.convert import casadi_function
    from .symbolic.loop import closed_loop_jacobians, loop_symbols
    syms = loop_symbols(0, 1, 1, delay, learning)
    args = [*syms.state, *syms.inputs, *syms.params]
    mats = closed_loop_jacobians(tanh_sign, 0, 1, 1, delay, learning)
    return tuple(casadi_function(f"cascade_{n}", m, args) for n, m in zip("ABCD", mats)), syms


def _linear_point(spec, gains, settings, mass, param_error, delay, share=None):
    """The symbolic Jacobians at the fixed point of the current design at one point of the
    uncertainty set, as functions of the named decision variables (with the quasi-static
    learning law of gain ``share * eta M`` when ``share`` is given)."""
    from ._cascade import loop_params
    from .linear import OperatingPoint, linearize_loop
    op = OperatingPoint(robot=spec.robot, gains=gains, tanh_sign=settings.tanh_sign,
                        trajectory=circle(spec.radius, spec.rate),
                        disturbances=Disturbances(payload=Payload(mass=mass) if mass > 0
                                                  else None, param_error=tuple(param_error),
                                                  delay=delay),
                        learning_gain=None if share is None else share * gains.eta * spec.M)
    z_eq = linearize_loop(op).z_eq
    fns, syms = _jacobian_functions(settings.tanh_sign, delay, share is not None)
    params = loop_params(op)
    n = len(syms.state)

    def value(z, name):
        if name == "G":
            return share * z["eta"] * spec.M
        return z[name] if name in GAIN_NAMES else float(params[name])

    def matrices(z):
        p = [value(z, name) for name in syms.param_names]
        x = ca.vertcat(*z_eq.tolist(), *[0.0] * len(syms.inputs), *p)
        shapes = ((n, n), (n, len(syms.inputs)), (6, n), (6, len(syms.inputs)))
        return [ca.reshape(f(x), *s) for f, s in zip(fns, shapes)]
    return matrices


def _stability_constraint(spec, gains, settings, mass, param_error, delay, share=None):
    """Excludes gains whose linearized loop is unstable at one point of the uncertainty set:
    ``||A(gains)^m||_F <= STABILITY_RADIUS^m`` (sufficient for rho(A) below it), A at the fixed
    point of the current design (re-checked by eigenvalues after each solve)."""
    matrices = _linear_point(spec, gains, settings, mass, param_error, delay, share)
    squarings = int(math.log2(STABILITY_POWER))

    def build(z):
        # log ||A^m||_F by repeated squaring, normalised at each step so that nothing
        # overflows where the current design is far from stable: A^(2^i) = exp(s_i) C_i
        C = matrices(z)[0]
        s = 0
        for _ in range(squarings):
            C = ca.mtimes(C, C)
            n = ca.sqrt(ca.sumsqr(C))
            C, s = C / n, 2 * s + ca.log(n)
        return s <= STABILITY_POWER * math.log(STABILITY_RADIUS)
    build.kind = f"stability, delay {delay}" + ("" if share is None else ", learning")
    return build


def _noise_constraint(spec, gains, settings, mass, delay, channel):
    """Keeps the H2 command noise of one channel within the limit at one payload: the
    stationary covariance ``P = A P A^T + B B^T`` of the linearized loop driven by the position
    noise, solved in vectorised form (``(I - A (x) A) vec P = vec B B^T``)."""
    matrices = _linear_point(spec, gains, settings, mass, (0.0,) * 6, delay)
    limit = spec.command_noise_limit[channel] * (1 - spec.margin)

    def build(z):
        A, B, C, D = matrices(z)
        Bn, Cu, Du = B[:, 4:6], C[4 + channel, :], D[4 + channel, 4:6]
        n = A.shape[0]
        P = ca.reshape(ca.solve(ca.MX.eye(n * n) - ca.kron(A, A),
                                ca.vec(ca.mtimes(Bn, Bn.T))), n, n)
        var = ca.mtimes(ca.mtimes(Cu, P), Cu.T) + ca.sumsqr(Du)
        return spec.position_noise ** 2 * var <= limit ** 2
    build.kind = f"noise of {('v_ref', 'w_ref')[channel]}, delay {delay}"
    return build


def robust_stability(spec: DesignSpec, gains: Gains, tanh_sign: int = -1, delay: int = 0,
                     n_random: int = 16, seed: int = 0):
    """The linear analyses over the uncertainty set: the spectral radius of the linearized
    cascade (compensator off, ``delay`` samples of command delay) at each payload of
    ``payload_range`` x (vertices, centre and ``n_random`` seeded points of the box of relative
    theta errors).

    Returns
    -------
    rbfanalysis.UncertaintyResult
    """
    return robust_radius(spec, gains, tanh_sign, delay, n_random, seed)


SEED_POINTS = 2
"""Worst points of the uncertainty set (per delay and learning gain) of the initial guess that
seed the program before its first solve, so that it starts near the robust region."""


def _robust_constraints(spec, gains, settings, seed_points: int = 0) -> list:
    """Constraints at the failing points of the current design: the worst few unstable points
    of the uncertainty set per delay, and the command noise where it exceeds its limit; with
    ``seed_points``, that many worst points whether they fail or not."""
    from .certificate import command_noise
    out = []
    for d in range(spec.delay_steps + 1):
        # the learning loop at its largest gain (a smaller one learns more slowly; the
        # certificate checks it too)
        for share in (None, 1.0):
            res = robust_radius(spec, gains, settings.tanh_sign, d, learning_gain=None
                                if share is None else share * gains.eta * spec.M)
            rho = res.spectral_radius
            bad = np.flatnonzero(~(rho < STABILITY_RADIUS))
            if seed_points:
                bad = np.arange(rho.size)
            order = bad[np.argsort(-np.nan_to_num(rho[bad], nan=np.inf))][:seed_points or 3]
            out += [_stability_constraint(spec, gains, settings, float(res.masses[i]),
                                          res.param_errors[i], d, share) for i in order]
        noise = command_noise(spec, gains, settings.tanh_sign, d)
        for ch in range(2):
            if not noise[ch] < spec.command_noise_limit[ch] * (1 - spec.margin):
                out += [_noise_constraint(spec, gains, settings, m, d, ch)
                        for m in sorted(set(spec.payload_range))]
    return out


def _robust_solve(spec, settings, robust, max_rounds, extra=(), eta_min=None):
    """Solve; with ``robust``, add the failing points as constraints and solve again. Returns
    ``(ok, z, info, extra, checked, slacks, forms)``; on failure the relaxed program's slacks
    explain it (None when that failed too)."""
    extra = list(extra)
    if robust and not extra:
        start = _initial_guess(spec, settings)
        extra = _robust_constraints(spec, _gains_from(start, spec, settings.weight_bound),
                                    settings, SEED_POINTS)
    solves, total, iters = 0, 0.0, 0
    checked: tuple = ()
    info = None
    for _ in range(max_rounds):
        ok, z, _, info, forms = _solve(spec, settings, False, extra, eta_min)
        solves, total, iters = solves + 1, total + info.time, iters + max(info.iterations, 0)
        if not ok:
            ok_s, _, sv, info_s, forms = _solve(spec, settings, True, extra, eta_min)
            info = SolverInfo(info.status, False, iters + max(info_s.iterations, 0),
                              total + info_s.time, solves + 1)
            return False, z, info, extra, checked, ((sv, extra) if ok_s else (None, extra)), \
                forms
        if not robust:
            break
        new = _robust_constraints(spec, _gains_from(z, spec, settings.weight_bound), settings)
        checked += (len(new),)
        if not new:
            break
        extra += new
    info = SolverInfo(info.status, True, iters, total, solves)
    return True, z, info, extra, checked, None, forms


# --- the synthesis -------------------------------------------------------------------------------

def _printed_certificate(spec, gains, settings, robust) -> Certificate:
    """The certificate of the printed conditions: each printed form re-evaluated in numpy, the
    robust conditions as for the corrected ones, the printed balls (48) and bound (54)."""
    from .certificate import certify
    from .symbolic.convert import to_numpy
    forms, _ = _compiled(spec, settings)
    base = certify(spec, gains, settings, robust)
    z = {n: getattr(gains, n) for n in GAIN_NAMES}
    z.update(k_max=max(gains.k_x, gains.k_y), c_n=1.0, R=0.0)
    vals = [z[n] for n in _VARIABLES]
    printed = _printed_forms(spec, settings)
    conds = [c for c in base.conditions if "position ultimate bound" not in c.name
             and not c.name.startswith("lyapunov")]
    from .certificate import Condition
    for f in printed:
        conds.append(Condition.check(f.name, float(to_numpy(f.expr, _ARGS)(*vals)), f.sense,
                                     f.limit, "rule"))
    bound = float(to_numpy(printed[-1].expr, _ARGS)(*vals))
    return replace(base, conditions=tuple(conds), position_bound=bound)


def _tanh_choice(spec: DesignSpec) -> tuple[tuple[int, ...], str]:
    """The tanh signs to try, and why. With a command delay of d >= 1 samples and perfect
    velocity tracking the position loop of (7) is ``r~(k+1) = r~(k) - (1 + s k) r~(k-1)`` (d = 1):
    for s = +1 the product of the roots of ``z^2 - z + 1 + k`` is 1 + k > 1, unstable for every
    k > 0; so the printed sign is tried only without delay."""
    if spec.tanh_sign is not None:
        return (spec.tanh_sign,), "given by the spec"
    if spec.delay_steps >= 1:
        return (-1,), ("-1: with the printed +1 and one sample of delay the kinematic loop has "
                       "the characteristic polynomial z^2 - z + 1 + k, roots of modulus "
                       "sqrt(1 + k) > 1 for every k")
    return (1, -1), "the better certified objective of +1 and -1"


def synthesize(spec: DesignSpec = DEFAULT_SPEC, robust: bool = True,
               max_rounds: int = 6) -> GainDesign | InfeasibleDesign:
    """Choose gains, eta and the tanh sign that meet ``spec``; certify them.

    Parameters
    ----------
    spec : DesignSpec
        What the design must achieve and what its certificate covers.
    robust : bool
        Check each solution with the linear analyses over the uncertainty set for every delay
        from 0 to ``spec.delay_steps`` (stability and command noise); where they fail, add those
        points as constraints and solve again, until covered or ``max_rounds`` solves have been
        made (then the spec is reported infeasible, with what failed).
    max_rounds : int
        Largest number of solves per tanh sign (>= 1).

    Returns
    -------
    GainDesign or InfeasibleDesign

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> design = rbf.synthesize()
    >>> design.certificate.holds, design.settings.tanh_sign
    (True, -1)
    """
    if not isinstance(spec, DesignSpec):
        raise ValueError(f"spec must be a DesignSpec; got {type(spec).__name__}")
    if isinstance(max_rounds, bool) or not isinstance(max_rounds, int) or max_rounds < 1:
        raise ValueError(f"max_rounds must be an integer >= 1; got {max_rounds!r}")
    W = default_weight_bound(spec)
    signs, why = _tanh_choice(spec)
    found, failures = [], []
    for s in signs:
        settings = Settings(s, W, spec.update_law)
        ok, z, info, extra, checked, sv, forms = _robust_solve(spec, settings, robust, max_rounds)
        if not ok:
            failures.append((s, _explain(spec, sv[0], forms, info, sv[1])))
            continue
        gains = _gains_from(z, spec, W)
        cert = (certify(spec, gains, settings, robust) if spec.conditions == "corrected"
                else _printed_certificate(spec, gains, settings, robust))
        if not cert.holds:
            failures.append((s, _unmet(spec, cert, info)))
            continue
        value = float(_objective(spec, {n: z[n] for n in _VARIABLES}))
        found.append((value, gains, settings, cert, info, checked))
    if not found:
        return min((f for _, f in failures),
                   key=lambda f: sum(r.by for r in f.relaxations if math.isfinite(r.by)))
    value, gains, settings, cert, info, checked = min(found, key=lambda f: f[0])
    if len(signs) > 1:
        if failures:
            (s_bad, f_bad), = failures
            why = (f"{settings.tanh_sign:+d}: with {s_bad:+d} the spec is infeasible ("
                   f"{f_bad.relaxations[0].advice})")
        else:
            why = f"{settings.tanh_sign:+d}: the better certified objective of +1 and -1"
    choices = {"tanh_sign": why, "predictor": predictor_choice(spec, gains)[1]}
    return GainDesign(spec, gains, settings, cert, info, choices, checked)


def _extra_advice(extra) -> list[Relaxation]:
    """Advice for the constraints the robust rounds added (they cannot be relaxed by slacks)."""
    kinds = sorted({getattr(c, "kind", "") for c in extra} - {""})
    out = []
    if any(k.startswith("stability") for k in kinds):
        out.append(Relaxation("robust stability", math.nan, (
            "the linearized loop had to be kept stable at points of the uncertainty set ("
            + "; ".join(k for k in kinds if k.startswith("stability")) + "): if that excludes "
            "every design, reduce delay_steps, theta_rel_error or payload_range")))
    if any(k.startswith("noise") for k in kinds):
        out.append(Relaxation("command noise", math.nan, (
            "the command noise (H2) had to be kept within its limit ("
            + "; ".join(k for k in kinds if k.startswith("noise")) + "): raise "
            "command_noise_limit or lower position_noise")))
    return out


def _explain(spec: DesignSpec, sv, forms, info, extra=()) -> InfeasibleDesign:
    """What the relaxed program had to relax, in words."""
    if sv is None:
        return InfeasibleDesign(spec, (Relaxation(
            "solver", math.nan, "no gains meet the spec, and the relaxed program (targets may "
            f"be exceeded) did not solve either (IPOPT: {info.status}); the robust-stability or "
            "noise constraints of the uncertainty set may exclude every design: reduce "
            "delay_steps, theta_rel_error or payload_range"),) + tuple(_extra_advice(extra)),
            info)
    out = _extra_advice(extra)
    for f, s in zip(forms, sv):
        if s <= 1e-6 or not f.relaxable:
            continue
        if f.name.startswith("position ultimate bound"):
            needed = f.limit + s
            advice = (f"the certified bound cannot go below about {needed:.4g} m here: raise "
                      f"position_bound_target to {needed:.4g} m, or cover less (noise, slip, "
                      "friction, uncertainty, delay)")
        elif f.name.startswith("command"):
            advice = (f"relax '{f.name}' by {s:.4g} (or a largest initial error below "
                      f"{spec.max_initial_error:g} m: the r~/T0 term of (7) is not saturated)")
        else:
            advice = f"relax '{f.name}' by {s:.4g}"
        out.append(Relaxation(f.name, float(s), advice))
    if not any(math.isfinite(r.by) for r in out) and not extra:
        out.append(Relaxation("solver", math.nan, f"IPOPT reported '{info.status}' and the "
                              "relaxed program needs no relaxation: a numerical failure; try "
                              "another objective or margin"))
    return InfeasibleDesign(spec, tuple(out), info)


def _unmet(spec: DesignSpec, cert: Certificate, info) -> InfeasibleDesign:
    """A solution whose certificate fails (after the robust rounds): what failed, and what to
    relax."""
    out = []
    for c in cert.conditions:
        if c.holds:
            continue
        if "stable over the uncertainty set" in c.name:
            advice = (f"{c.name}: {c.value:.4g} after the robust rounds; reduce delay_steps, "
                      "theta_rel_error or payload_range")
        elif c.name.startswith("std of"):
            advice = (f"{c.name}: {c.value:.4g} > {c.limit:g}; raise command_noise_limit or "
                      "lower position_noise")
        else:
            advice = f"{c.name}: {c.value:.4g} {c.sense} {c.limit:g} fails by {-c.margin:.3g}"
        out.append(Relaxation(c.name, -float(c.margin), advice))
    return InfeasibleDesign(spec, tuple(out), info, max(cert.u_bar))


# --- trade-off study -----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ParetoFront:
    """Smallest certified position bound for each lower limit on the learning rate eta.

    Attributes
    ----------
    spec : DesignSpec
    eta_min, eta, position_bound, k_v : ndarray
    feasible : ndarray of bool
    """

    spec: DesignSpec
    eta_min: np.ndarray
    eta: np.ndarray
    position_bound: np.ndarray
    k_v: np.ndarray
    feasible: np.ndarray


def pareto_front(spec: DesignSpec = DEFAULT_SPEC, n_points: int = 20,
                 robust: bool = True, *, progress=None) -> ParetoFront:
    """The trade-off between learning rate and ultimate bound (epsilon-constraint method).

    For ``n_points`` values of ``eta_min`` from 0 up to the largest feasible eta, minimise the
    certified position bound subject to ``eta >= eta_min``; with ``robust`` every point is also
    stable over the uncertainty set (as in :func:`synthesize`) and certified.

    Parameters
    ----------
    spec : DesignSpec
    n_points : int
        Points of the front (>= 2).
    robust : bool
    progress : callable, optional
        Called with the number of points done after each point.

    Returns
    -------
    ParetoFront

    Raises
    ------
    ValueError
        If ``n_points < 2`` or the spec is infeasible.
    """
    if isinstance(n_points, bool) or not isinstance(n_points, int) or n_points < 2:
        raise ValueError(f"n_points must be an integer >= 2; got {n_points!r}")
    top = synthesize(replace(spec, objective="largest_eta"), robust)
    if not isinstance(top, GainDesign):
        raise ValueError("the spec is infeasible: no Pareto front (see synthesize)")
    settings = top.settings
    bound_spec = replace(spec, objective="smallest_bound", tanh_sign=settings.tanh_sign)
    _, _, _, extra, _, _, _ = _robust_solve(bound_spec, settings, robust, 6)
    grid = np.linspace(0.0, top.gains.eta, n_points)
    out = {"eta": [], "bound": [], "k_v": [], "ok": []}
    for e_min in grid:
        ok, z, _, extra, _, _, _ = _robust_solve(bound_spec, settings, robust, 3, extra,
                                                 float(e_min))
        cert = certify(bound_spec, _gains_from(z, spec, settings.weight_bound), settings,
                       robust) if ok else None
        ok = ok and cert.holds
        out["eta"].append(z["eta"] if ok else math.nan)
        out["bound"].append(cert.position_bound if ok else math.nan)
        out["k_v"].append(z["k_v"] if ok else math.nan)
        out["ok"].append(ok)
        if progress is not None:
            progress(len(out["ok"]))
    return ParetoFront(spec, grid, np.array(out["eta"]), np.array(out["bound"]),
                       np.array(out["k_v"]), np.array(out["ok"]))
