"""Gain and learning-rate synthesis with CasADi: a design, its certificate, infeasibility explained
(the Pareto front between learning rate and bound is :mod:`rbfanalysis.design.pareto`).

The program (``casadi.Opti`` with IPOPT, written like CasADi's own examples: named decision
variables, then the constraints, then the objective) chooses ``k_x, k_y, l_x, l_y, k_v, k_w,
eta`` for a given tanh sign of (7) under

- eq. (46) as an equality for both channels (``eta = k_v/Omega_1 = k_w/Omega_2``),
- the gain ranges and the Lyapunov condition of the learning law,
- the certified position bound of :mod:`rbfanalysis.design.certificate`, ``R >= R_needed(R)`` (the
  comparison bound with the projection's hypothesis, noise and slip) and ``R <= target``,
- the decay per sample and the kinematic commands (7) for the largest initial error,
- stability of the linearized cascade over the uncertainty set for every delay from 0 to
  ``delay_steps`` and the command noise from the position noise (H2): checked after each solve
  and, where they fail, added as constraints at the failing points and solved again.

Every bound is a sympy expression of :mod:`rbfanalysis.symbolic` converted to CasADi; the
certificate re-evaluates every condition in numpy after the solve. Where the spec leaves the tanh
sign free, both signs are solved and the certified design with the better objective is kept (the
printed +1 does not survive one sample of delay). A delay predictor is not among the choices: see
:func:`~rbfanalysis.design.predictor_choice`.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass, replace
from functools import lru_cache

import casadi as ca
import numpy as np
import sympy as sp

from .._checks import integer
from ..analysis.derived import derived_casadi
from ..model.params import Gains
from ..symbolic import bounded as bd
from ..symbolic import kinematics as kin
from ..symbolic import lyapunov as lyap
from ..symbolic.convert import to_casadi, to_numpy
from ..symbolic.printed import printed_equations
from ..symbolic.symbols import (eta as eta_s, k_v as kv_s, k_w as kw_s, k_x as kx_s, k_y as ky_s,
                                l_x as lx_s, l_y as ly_s)
from ..symbolic.symbols import T0 as T0_s, a as a_s
from .bounds import (C_N, K_MAX, ControllerSettings, bound_chain, initial_command_form,
                     lyapunov_form, u_bound)
from .certificate import Certificate, Condition, certify
from .results import (GAIN_NAMES, GainDesign, InfeasibleDesign, SolverInfo, default_weight_bound,
                      explain_infeasible, predictor_choice, reference_limits, tanh_choice,
                      unmet_certificate)
from .robust_constraints import (SEED_POINTS, STABILITY_POWER, STABILITY_RADIUS,
                                 robust_constraints)
from .spec import DEFAULT_SPEC, DesignSpec
from .stored import load_solution, solution_key, store_solution

__all__ = ["synthesize", "STABILITY_POWER", "STABILITY_RADIUS"]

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
_STARTS = {1: {"k_x": 0.3, "k_v": 0.1, "l_x": 0.2}, -1: {"k_x": 0.9, "k_v": 0.05, "l_x": 1.0}}
"""Initial guesses per tanh sign (the sign -1 needs slow loops to survive a delay)."""


# --- the program ---------------------------------------------------------------------------------

_ARGS = (kx_s, ky_s, lx_s, ly_s, kv_s, kw_s, eta_s, K_MAX, C_N, bd.R)
"""The sympy symbols of the decision variables, in the order of :data:`_VARIABLES`."""
_VARIABLES = GAIN_NAMES + ("k_max", "c_n", "R")


@dataclass(frozen=True)
class _Form:
    """A condition of the program: ``expr sense limit`` (``relaxable``: a target of the spec;
    ``expr`` None where the compiled program is loaded from the disk cache)."""

    name: str
    expr: sp.Expr | None
    sense: str
    limit: float
    relaxable: bool = False


def _printed_forms(spec: DesignSpec, settings: ControllerSettings) -> list[_Form]:
    """The paper's conditions as printed (for comparison): the printed (48) with the derived
    ``u_bar`` feeding the printed (54), ``q - eta^2 > 0`` and ``k/l < 1``."""
    ch = lyap.channel_symbols(spec.M)
    u = u_bound(spec, settings.weight_bound)
    Om = spec.robot.Omega
    balls = [printed_equations()["48"].subs({ch.k: k, ch.Omega: Om[i], lyap.u_bar: u[i]})
             for i, k in enumerate((kv_s, kw_s))]
    bound = printed_equations()["54"].subs({kin.norm_e: sp.sqrt(balls[0] ** 2 + balls[1] ** 2),
                                           T0_s: spec.robot.T0, a_s: spec.robot.a})
    return [
        _Form("lyapunov_v (48): q_v - eta^2 > 0", 1 - kv_s ** 2 - eta_s ** 2, ">=", 0.0),
        _Form("lyapunov_w (48): q_w - eta^2 > 0", 1 - kw_s ** 2 - eta_s ** 2, ">=", 0.0),
        _Form("k_x/l_x < 1 (after (9))", kx_s / lx_s, "<=", 1.0),
        _Form("k_y/l_y < 1 (after (9))", ky_s / ly_s, "<=", 1.0),
        _Form("position ultimate bound (54) <= target", bound.subs(
            {sp.Min(kx_s, ky_s): K_MAX, sp.Max(kx_s, ky_s): K_MAX}), "<=",
            spec.position_bound_target, True),
    ]


def _forms(spec: DesignSpec, settings: ControllerSettings) -> list[_Form]:
    """Every condition of the program for one tanh sign (the certificate's, in sympy)."""
    Om = spec.robot.Omega
    lo, hi = spec.position_gain_range
    v_c0, w_c0 = initial_command_form(spec)  # (7) for the largest initial error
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
        _Form("command |v_c| <= v_max (7) for the largest initial error", v_c0, "<=",
              spec.robot.v_max, True),
        _Form("command |w_c| <= w_max (7) for the largest initial error", w_c0, "<=",
              spec.robot.w_max, True),
    ]
    if spec.conditions == "printed":
        return forms + _printed_forms(spec, settings)
    c = bound_chain(spec, settings)
    forms += [
        _Form("lyapunov_v: 1 - k_v^2 (1 + eta^2 M) > 0", lyapunov_form(kv_s, spec.M), ">=", 0.0),
        _Form("lyapunov_w: 1 - k_w^2 (1 + eta^2 M) > 0", lyapunov_form(kw_s, spec.M), ">=", 0.0),
        _Form("c_n >= noise factor x", C_N - c["noise_factor_x"], ">=", 0.0),
        _Form("c_n >= noise factor y", C_N - c["noise_factor_y"], ">=", 0.0),
        _Form("R >= R_needed(R) (the bound is invariant)", bd.R - c["R_needed"], ">=", 0.0),
        _Form("position ultimate bound (comparison, with noise and slip) <= target", bd.R, "<=",
              spec.position_bound_target, True),
    ]
    return forms


@lru_cache(maxsize=32)
def _compiled(spec: DesignSpec, settings: ControllerSettings):
    """The program's conditions as one CasADi Function of the decision vector (built once per
    spec and settings, and kept on disk: :func:`rbfanalysis.analysis.derived.derived_casadi`;
    the forms come back without their sympy expressions, which only the Function needs)."""
    def build():
        forms = _forms(spec, settings)
        z = ca.SX.sym("z", len(_VARIABLES))
        vals = [z[i] for i in range(len(_VARIABLES))]
        g = [to_casadi(f.expr, _ARGS, vals) for f in forms]
        return ({"g": ca.Function("conditions", [z], [ca.vertcat(*g)], ["z"], ["g"])},
                [[f.name, f.sense, f.limit, f.relaxable] for f in forms])

    key = hashlib.sha256(f"{spec!r}\n{settings!r}".encode()).hexdigest()[:20]
    fns, forms = derived_casadi(f"conditions_{key}", build)
    return [_Form(name, None, sense, limit, relaxable)
            for name, sense, limit, relaxable in forms], fns["g"]


def _initial_guess(spec: DesignSpec, settings: ControllerSettings) -> dict:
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


def _solve(spec: DesignSpec, settings: ControllerSettings, slack: bool, extra=(),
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
    for name, (low, high) in {"k_x": (lo, hi), "k_y": (lo, hi), "k_max": (0.0, 1.0 - BOUND_GAP),
                         "k_v": (0.0, 1.0 - BOUND_GAP), "k_w": (0.0, 1.0 - BOUND_GAP),
                         "eta": (0.0, 10.0), "l_x": L_BOX, "l_y": L_BOX, "c_n": (0.0, 3.0),
                         "R": (0.0, 10.0)}.items():
        opti.subject_to(opti.bounded(low, z[name], high))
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


def gains_from(z: dict, spec: DesignSpec, weight_bound) -> Gains:
    """The :class:`~rbfanalysis.Gains` of a solution ``z`` (name -> value) of the program."""
    return Gains(**{n: z[n] for n in GAIN_NAMES}, M=spec.M, weight_bound=weight_bound)


def robust_solve(spec, settings, robust, max_rounds, extra=(), eta_min=None):
    """Solve; with ``robust``, add the failing points as constraints and solve again. Returns
    ``(ok, z, info, extra, checked, slacks, forms)``; on failure the relaxed program's slacks
    explain it (None when that failed too)."""
    extra = list(extra)
    if robust and not extra:
        start = _initial_guess(spec, settings)
        extra = robust_constraints(spec, gains_from(start, spec, settings.weight_bound),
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
        new = robust_constraints(spec, gains_from(z, spec, settings.weight_bound), settings)
        checked += (len(new),)
        if not new:
            break
        extra += new
    info = SolverInfo(info.status, True, iters, total, solves)
    return True, z, info, extra, checked, None, forms


# --- the synthesis -------------------------------------------------------------------------------

def _proof_names(cert: Certificate) -> set[str]:
    """The names of a certificate's conditions that come from its proofs."""
    if not cert.proofs:
        return set()
    return {c.name for c in cert.conditions
            if c.name.startswith("delay ") or c.name.startswith("position bound of the loop")}


def _printed_certificate(spec, gains, settings, robust) -> Certificate:
    """The certificate of the printed conditions: each printed form re-evaluated in numpy, the
    robust conditions as for the corrected ones, the printed balls (48) and bound (54)."""
    base = certify(spec, gains, settings, robust, prove=False)
    # the paper's claims only: the proof of the loop that runs (design/proof.py) is the corrected
    # certificate's, not the printed one's
    base = replace(base, conditions=tuple(c for c in base.conditions
                                          if c.name not in _proof_names(base)), proofs=())
    z = {n: getattr(gains, n) for n in GAIN_NAMES}
    z.update(k_max=max(gains.k_x, gains.k_y), c_n=1.0, R=0.0)
    vals = [z[n] for n in _VARIABLES]
    printed = _printed_forms(spec, settings)
    conds = [c for c in base.conditions if "position ultimate bound" not in c.name
             and not c.name.startswith("lyapunov")]
    for f in printed:
        conds.append(Condition.check(f.name, float(to_numpy(f.expr, _ARGS)(*vals)), f.sense,
                                     f.limit, "rule"))
    # the last printed form is the bound (54) itself
    return replace(base, conditions=tuple(conds), position_bound=conds[-1].value,
                   velocity_bound=tuple(base.chain["velocity_bound"]))


def synthesize(spec: DesignSpec = DEFAULT_SPEC, robust: bool = True,
               max_rounds: int = 6, prove: bool = True) -> GainDesign | InfeasibleDesign:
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
    prove : bool
        With ``robust``, prove the design returned (:mod:`rbfanalysis.design.proof`: seconds
        to minutes, cached on disk); False keeps the comparison chain's certificate, which is
        not a proof (``certificate.proven`` is then False; for a quick look, or a robot whose
        proof is not found).

    Returns
    -------
    GainDesign or InfeasibleDesign
        The certified design with the best objective over the tanh signs tried, or, when no
        sign gives one, what the spec must relax (the infeasible result with the least finite
        total relaxation); without a solve when the reference is beyond the robot's velocity
        limits (:func:`rbfanalysis.design.results.reference_limits`). A design this package
        synthesized before for the same spec and arguments comes from its stored solution
        (:mod:`rbfanalysis.design.stored`: no solve), certified again.

    Raises
    ------
    ValueError
        If ``spec`` is not a :class:`DesignSpec` or ``max_rounds`` is not an integer >= 1.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> design = rbf.synthesize()
    >>> design.certificate.holds, design.settings.tanh_sign
    (True, -1)
    """
    if not isinstance(spec, DesignSpec):
        raise ValueError(f"spec must be a DesignSpec; got {type(spec).__name__}")
    max_rounds = integer("max_rounds", max_rounds, 1)
    key = solution_key(spec, robust, max_rounds, prove)
    stored = load_solution(key)
    if stored is not None:
        cert = _final_certificate(spec, stored.gains, stored.settings, robust, prove)
        if cert.holds:  # the stored gains certified again, never taken on trust
            return GainDesign(spec, stored.gains, stored.settings, cert, stored.solver,
                              stored.choices, stored.uncertainty_checked)
    design = _synthesize(spec, robust, max_rounds, prove)
    if isinstance(design, GainDesign):
        store_solution(key, design)
    return design


def _final_certificate(spec, gains, settings, robust, prove) -> Certificate:
    """The certificate :func:`synthesize` returns for ``gains``: proven (corrected conditions,
    robust, ``prove``), the chain's, or the printed conditions'."""
    if spec.conditions != "corrected":
        return _printed_certificate(spec, gains, settings, robust)
    return certify(spec, gains, settings, robust, prove=robust and prove)


def _synthesize(spec, robust, max_rounds, prove):
    """:func:`synthesize` without its stored solutions (arguments checked)."""
    beyond = reference_limits(spec)
    if beyond:  # no gains can follow the reference: nothing to solve
        return InfeasibleDesign(spec, beyond, SolverInfo(
            "not solved: the reference is beyond the limits", False, 0, 0.0, 0))
    W = default_weight_bound(spec)
    signs, why = tanh_choice(spec)
    found, failures = [], []
    for s in signs:
        settings = ControllerSettings(s, W, spec.update_law)
        ok, z, info, extra, checked, sv, forms = robust_solve(spec, settings, robust, max_rounds)
        if not ok:
            failures.append((s, explain_infeasible(spec, sv[0], forms, info, sv[1])))
            continue
        gains = gains_from(z, spec, W)
        # the chain's certificate first: the proof is made for the sign the objective prefers
        cert = (certify(spec, gains, settings, robust, prove=False)
                if spec.conditions == "corrected"
                else _printed_certificate(spec, gains, settings, robust))
        if not cert.holds:
            failures.append((s, unmet_certificate(spec, cert, info)))
            continue
        value = float(_objective(spec, {n: z[n] for n in _VARIABLES}))
        found.append((value, gains, settings, cert, info, checked))
    chosen = None
    for value, gains, settings, cert, info, checked in sorted(found, key=lambda f: f[0]):
        if spec.conditions == "corrected" and robust and prove:
            cert = certify(spec, gains, settings, robust)
            if not cert.holds:
                failures.append((settings.tanh_sign, unmet_certificate(spec, cert, info)))
                continue
        chosen = (value, gains, settings, cert, info, checked)
        break
    if chosen is None:
        return min((f for _, f in failures),
                   key=lambda f: sum(r.by for r in f.relaxations if math.isfinite(r.by)))
    value, gains, settings, cert, info, checked = chosen
    if len(signs) > 1:
        if failures:
            (s_bad, f_bad), = failures
            why = (f"{settings.tanh_sign:+d}: with {s_bad:+d} the spec is infeasible ("
                   f"{f_bad.relaxations[0].advice})")
        else:
            why = f"{settings.tanh_sign:+d}: the better certified objective of +1 and -1"
    choices = {"tanh_sign": why, "predictor": predictor_choice(spec, gains)[1]}
    return GainDesign(spec, gains, settings, cert, info, choices, checked)
