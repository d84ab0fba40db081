"""Falsification of a synthesized design: a CasADi search (several starts) for states outside the
certified balls where the Lyapunov difference computed from the derived closed loop (not from the
bound) is positive.

Velocity loop: Delta V of (44), derived, with the weight update of (43); position loop: Delta V of
V = h~^T h~ / 2 (51) along the derived (49). A design certified with the printed conditions is
exposed where the printed bound (48) or (54) is wrong; a corrected design yields none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from .symbolic import kinematics as kin
from .symbolic import lyapunov as lyap
from .symbolic.convert import casadi_function
from .symbolic.symbols import T0, a, e_omega, e_v, eta, k_x, k_y, l_x, l_y, psi, rt_x, rt_y
from .synthesis import GainDesign

__all__ = ["Counterexample", "FalsificationResult", "falsify"]


@dataclass(frozen=True)
class Counterexample:
    """A state outside a certified ball where the derived Lyapunov difference is positive."""

    loop: str
    state: dict
    delta_V: float
    ball: float


@dataclass(frozen=True)
class FalsificationResult:
    """Outcome of :func:`falsify`: counterexamples, or none with the effort spent."""

    counterexamples: tuple[Counterexample, ...]
    starts: int
    best: dict

    @property
    def found(self) -> bool:
        return bool(self.counterexamples)


def _maximize(build, starts: int, rng: np.random.Generator):
    """Maximise with IPOPT from several random starts; returns the best (value, point)."""
    best = (-math.inf, None)
    for _ in range(starts):
        opti, objective, variables, init = build()
        for var, val in zip(variables, init(rng)):
            opti.set_initial(var, val)
        opti.minimize(-objective)
        opti.solver("ipopt", {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                              "ipopt.max_iter": 500})
        try:
            sol = opti.solve()
            value = float(sol.value(objective))
            point = [np.atleast_1d(sol.value(v)) for v in variables]
        except RuntimeError:
            continue
        if value > best[0]:
            best = (value, point)
    return best


def falsify(design: GainDesign, starts: int = 8, seed: int = 0) -> FalsificationResult:
    """Search for states outside the certified balls where the derived Delta V is positive.

    Velocity loop: one channel's Delta V of (44), derived (with the weight update of (43)),
    maximised over ``|e| >= ball (48)``, ``0 < xi_i <= 1``, ``|w_tilde^T xi| <= u_bar``. Position
    loop: Delta V of V = h~^T h~ / 2 along the derived (49), maximised over
    ``||h~|| >= bound (54)`` and ``||e|| <=`` the velocity ball. Each search region reaches out to
    100 times the ball's radius; each start runs IPOPT for at most 500 iterations. The balls are
    those of the design's condition form (corrected or printed), so a printed, wrong bound is
    exposed. A maximiser counts only if it re-evaluates (in numpy, after moving it back onto the
    constraints that the solver meets only to its tolerance) as outside the ball with Delta V > 0;
    ``best`` holds that re-evaluated Delta V (None if no start converged).
    """
    spec, g = design.spec, design.gains
    rng = np.random.default_rng(seed)
    M = spec.M
    dV_fn, h_next_fn = _falsification_functions(M)
    found = []
    best = {}
    # velocity loop, channel v
    r_v = design.certificate.velocity_ball[0]
    Om1 = float(spec.robot.Omega[0])

    def build_velocity():
        opti = ca.Opti()
        e = opti.variable()
        xi = opti.variable(M)
        wt = opti.variable(M)
        expr = dV_fn(ca.vertcat(e, g.k_v, Om1, g.eta, wt, xi))
        u = ca.dot(wt, xi)
        # outside the ball, up to a hundred times its radius (the search region stays compact)
        opti.subject_to(opti.bounded((r_v * (1 + 1e-4)) ** 2, e**2, (100 * r_v) ** 2))
        opti.subject_to(opti.bounded(1e-6, xi, 1))
        opti.subject_to(opti.bounded(-design.u_bar, u, design.u_bar))
        opti.subject_to(opti.bounded(-10, wt, 10))

        def init(rng):
            return [rng.choice([-1, 1]) * r_v * rng.uniform(1, 3), rng.uniform(0.1, 1, M),
                    rng.normal(size=M) * design.u_bar / M]
        return opti, expr, [e, xi, wt], init

    val, point = _maximize(build_velocity, starts, rng)
    # keep only what re-evaluates as a point outside the ball within the constraints
    ok = point is not None and abs(point[0][0]) > r_v \
        and abs(float(point[2] @ point[1])) <= design.u_bar * (1 + 1e-9)
    if ok:
        val = float(dV_fn(np.concatenate([[point[0][0], g.k_v, Om1, g.eta], point[2],
                                          point[1]])))
    best["velocity"] = val if ok else None
    if ok and val > 1e-12:
        found.append(Counterexample("velocity", {"e": float(point[0][0]),
                                                 "xi": point[1].tolist(),
                                                 "w_tilde": point[2].tolist()}, val, r_v))
    # position loop
    r_h = design.certificate.position_bound
    e_max = float(np.hypot(*design.certificate.velocity_ball))

    def build_position():
        opti = ca.Opti()
        h = opti.variable(2)
        e = opti.variable(2)
        ps = opti.variable()
        h1 = h_next_fn(ca.vertcat(h, e, ps, g.k_x, g.k_y, g.l_x, g.l_y, spec.robot.a,
                                  spec.robot.T0))
        expr = (ca.dot(h1, h1) - ca.dot(h, h)) / 2
        opti.subject_to(opti.bounded((r_h * (1 + 1e-4)) ** 2, ca.dot(h, h), (100 * r_h) ** 2))
        opti.subject_to(ca.dot(e, e) <= e_max**2)
        opti.subject_to(opti.bounded(-math.pi, ps, math.pi))

        def init(rng):
            ang = rng.uniform(0, 2 * math.pi)
            return [r_h * rng.uniform(1, 2) * np.array([math.cos(ang), math.sin(ang)]),
                    rng.normal(size=2) * e_max / 2, rng.uniform(-math.pi, math.pi)]
        return opti, expr, [h, e, ps], init

    val, point = _maximize(build_position, starts, rng)
    ok = point is not None
    if ok:
        # back onto the constraints (IPOPT's tolerance), then Delta V re-evaluated there
        h, e = point[0], point[1]
        h = h * max(1.0, r_h * (1 + 1e-4) / max(np.linalg.norm(h), 1e-300))
        e = e * min(1.0, e_max / max(np.linalg.norm(e), 1e-300))
        h1 = np.asarray(h_next_fn(np.concatenate([h, e, point[2], [g.k_x, g.k_y, g.l_x, g.l_y,
                                                                    spec.robot.a,
                                                                    spec.robot.T0]]))).ravel()
        val = float((h1 @ h1 - h @ h) / 2)
        point = [h, e, point[2]]
    best["position"] = val if ok else None
    if ok and val > 1e-12:
        found.append(Counterexample("position", {"h": point[0].tolist(), "e": point[1].tolist(),
                                                 "psi": float(point[2][0])}, val, r_h))
    return FalsificationResult(tuple(found), starts, best)


@lru_cache(maxsize=None)
def _falsification_functions(M: int):
    """The derived Delta V of (44) and h~(k+1) of (49) as CasADi Functions (built once)."""
    ch = lyap.channel_symbols(M)
    dV = casadi_function("delta_V_velocity", lyap.lyapunov_difference_velocity(M),
                         [ch.e, ch.k, ch.Omega, eta, *ch.w_tilde, *ch.xi])
    h_next = casadi_function("position_error_step", kin.position_error_loop(1),
                             [rt_x, rt_y, e_v, e_omega, psi, k_x, k_y, l_x, l_y, a, T0])
    return dV, h_next
