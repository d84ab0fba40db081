"""The robot model and its Euler discretization, eqs. (1)-(6), derived with sympy.

The continuous model (1)-(2) is the only input; the discrete model (4)-(5) is its Euler step and
the Omega ratios of (6) follow by matching coefficients with the structure of (5).
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from .symbols import (
    Omega, T0, a, delta_omega, delta_rx, delta_ry, delta_v, omega, omega_next, omega_ref, psi,
    state, state_next, theta, v, v_next, v_ref,
)

__all__ = [
    "kinematic_matrix",
    "continuous_model",
    "discrete_model",
    "omega_ratios",
    "omega_solution",
    "theta_in_omega",
    "discrete_dynamics_in_omega",
]


def kinematic_matrix(angle=psi) -> sp.Matrix:
    """The 2 x 2 matrix J(psi) of eqs. (1) and (4) that maps (v, omega) to the point's velocity."""
    return sp.Matrix([[sp.cos(angle), -a * sp.sin(angle)],
                      [sp.sin(angle), a * sp.cos(angle)]])


@lru_cache(maxsize=None)
def continuous_model() -> sp.Matrix:
    """Right-hand side of the continuous model (1)-(2), d/dt (r_x, r_y, psi, v, omega).

    Returns
    -------
    sympy.Matrix, shape (5, 1)
        ``f(x, u)`` in the symbols of :mod:`rbfanalysis.symbolic.symbols`.
    """
    t1, t2, t3, t4, t5, t6 = theta
    kin = kinematic_matrix() * sp.Matrix([v, omega]) + sp.Matrix([delta_rx, delta_ry])
    dyn = sp.Matrix([
        t3 / t1 * omega**2 - t4 / t1 * v + v_ref / t1 + delta_v,
        -t5 / t2 * v * omega - t6 / t2 * omega + omega_ref / t2 + delta_omega,
    ])
    return sp.Matrix([kin[0], kin[1], omega, dyn[0], dyn[1]])


@lru_cache(maxsize=None)
def discrete_model() -> sp.Eq:
    """Euler step of (1)-(2) with sample time T0: the derived form of eqs. (4)-(5).

    The disturbances enter multiplied by T0.

    Returns
    -------
    sympy.Eq
        ``Eq(x(k+1), x(k) + T0 f(x(k), u(k)))``, 5-vectors.
    """
    return sp.Eq(state_next, sp.expand(state + T0 * continuous_model()))


@lru_cache(maxsize=None)
def omega_ratios() -> dict[str, sp.Expr]:
    """The Omega ratios of eq. (6), derived by matching the Euler step with the form of (5).

    Eq. (5) writes ``v(k+1) = (O3/O1) omega^2 + (O4/O1) v + v_ref/O1`` and
    ``omega(k+1) = -(O5/O2) v omega + (O6/O2) omega + omega_ref/O2``; each ratio is the coefficient
    of the Euler step that multiplies the same monomial (with the sign (5) puts in front of it).

    Returns
    -------
    dict of str to sympy.Expr
        ``"Omega_3/Omega_1"``, ``"Omega_4/Omega_1"``, ``"1/Omega_1"``, ``"Omega_5/Omega_2"``,
        ``"Omega_6/Omega_2"``, ``"1/Omega_2"`` in theta and T0.
    """
    step = discrete_model().rhs
    dv = sp.Poly(step[3].subs({delta_v: 0}), omega, v, v_ref)
    dw = sp.Poly(step[4].subs({delta_omega: 0}), v, omega, omega_ref)
    return {
        "Omega_3/Omega_1": sp.simplify(dv.coeff_monomial(omega**2)),
        "Omega_4/Omega_1": sp.simplify(dv.coeff_monomial(v)),
        "1/Omega_1": sp.simplify(dv.coeff_monomial(v_ref)),
        "Omega_5/Omega_2": sp.simplify(-dw.coeff_monomial(v * omega)),
        "Omega_6/Omega_2": sp.simplify(dw.coeff_monomial(omega)),
        "1/Omega_2": sp.simplify(dw.coeff_monomial(omega_ref)),
    }


def _ratio_equations(ratios: dict[str, sp.Expr]) -> list[sp.Eq]:
    O1, O2, O3, O4, O5, O6 = Omega
    lhs = {"Omega_3/Omega_1": O3 / O1, "Omega_4/Omega_1": O4 / O1, "1/Omega_1": 1 / O1,
           "Omega_5/Omega_2": O5 / O2, "Omega_6/Omega_2": O6 / O2, "1/Omega_2": 1 / O2}
    return [sp.Eq(lhs[name], value) for name, value in ratios.items()]


@lru_cache(maxsize=None)
def omega_solution() -> dict[sp.Symbol, sp.Expr]:
    """Omega_1..Omega_6 in terms of theta and T0, solved from the derived ratios of (6).

    Returns
    -------
    dict of sympy.Symbol to sympy.Expr
        Omega_i in theta and T0.
    """
    (solution,) = sp.solve(_ratio_equations(omega_ratios()), Omega, dict=True)
    return {O: sp.simplify(solution[O]) for O in Omega}


@lru_cache(maxsize=None)
def theta_in_omega() -> dict[sp.Symbol, sp.Expr]:
    """The inverse map: theta_1..theta_6 in terms of Omega and T0."""
    (solution,) = sp.solve([sp.Eq(O, expr) for O, expr in omega_solution().items()], theta,
                           dict=True)
    return {t: sp.simplify(solution[t]) for t in theta}


@lru_cache(maxsize=None)
def discrete_dynamics_in_omega() -> sp.Eq:
    """The dynamic part of the Euler step rewritten in Omega: the derived form of eq. (5).

    Returns ``Eq([v(k+1), omega(k+1)], ...)`` where the disturbances appear as ``T0 * delta``.
    """
    step = discrete_model().rhs
    rhs = sp.Matrix([step[3], step[4]]).subs(theta_in_omega())
    return sp.Eq(sp.Matrix([v_next, omega_next]), sp.simplify(sp.expand(rhs)))
