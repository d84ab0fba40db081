"""The kinematic controller and the position-error loop, eqs. (7)-(9) and (49)-(58), with sympy.

The control law (7) is derived as the inverse of the discrete kinematics (4) for the target
``r(k+1) = r_ref(k+1) + s L(r_tilde(k))`` with ``L = (l_x tanh(k_x r~_x / l_x), l_y tanh(...))``.
``s = +1`` is the printed (7); it gives the printed (8), (49) and (50) and is the package default.
The Lyapunov analysis of the position error, (51)-(58), is done for V = h~^T h~ / 2 as printed in
(51); norm bounds use symbols for the norms so that each step can be compared with the paper's.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from .model import kinematic_matrix
from .symbols import (
    a, e_omega, e_v, e_vec, h_vec, k_x, K_xy, k_y, l_x, l_y, psi, r_x, r_xref_next, r_y,
    r_yref_next, rt_x, rt_y, T0,
)

__all__ = [
    "norm_h", "norm_e", "norm_H", "norm_K", "norm_L", "lambda_min",
    "H_matrix", "K_xy", "tanh_term", "kinematic_control_law", "position_error_loop",
    "linearized_position_loop", "lyapunov_position", "lyapunov_difference_position",
    "lyapunov_difference_saturated", "saturated_tanh_term", "norm_facts",
    "sufficient_condition_small", "ultimate_bound_small", "sufficient_condition_large",
    "ultimate_bound_large", "norm_dref", "norm_h0", "command_bound",
]

#: Norm symbols: ||h~(k)||, ||e(k)||, ||H||, ||K_xy||, ||L||, and the least eigenvalue of
#: I - K_xy^2.
norm_h, norm_e, norm_H, norm_K, norm_L = sp.symbols("|h~| |e| |H| |K_xy| |L|", nonnegative=True)
lambda_min = sp.Symbol("lambda_min(I-K_xy^2)", positive=True)



def H_matrix() -> sp.Matrix:
    """``H = T0 J(psi)`` of eq. (49), which maps the velocity error to the position error."""
    return T0 * kinematic_matrix(psi)


def tanh_term(h=h_vec) -> sp.Matrix:
    """The saturated correction L(h~) of eqs. (7)-(9)."""
    return sp.Matrix([l_x * sp.tanh(k_x * h[0] / l_x), l_y * sp.tanh(k_y * h[1] / l_y)])


def _target(tanh_sign: int) -> sp.Matrix:
    """``r_ref(k+1) + s L(r~(k)) - r(k)``: where (7) sends the point in one sample."""
    return (sp.Matrix([r_xref_next, r_yref_next]) + tanh_sign * tanh_term()
            - sp.Matrix([r_x, r_y]))


@lru_cache(maxsize=None)
def _kinematic_inverse() -> sp.Matrix:
    J = kinematic_matrix(psi)
    return J.adjugate() / sp.trigsimp(J.det())  # det J = a: the inverse exists for a != 0


@lru_cache(maxsize=None)
def kinematic_control_law(tanh_sign: int = 1) -> sp.Matrix:
    """The kinematic law (7): the velocity that takes the point to ``r_ref(k+1) + s L(r~(k))``.

    The position error ``r~(k) = r_ref(k) - r(k)`` appears as the symbols ``rtilde_x, rtilde_y``.

    Parameters
    ----------
    tanh_sign : int
        The sign ``s`` of the tanh term of (7): +1 as printed, -1 the opposite.

    Returns
    -------
    sympy.Matrix, shape (2, 1)
        ``(v^c(k), omega^c(k))``.
    """
    return _kinematic_inverse() * _target(tanh_sign) / T0


@lru_cache(maxsize=None)
def position_error_loop(tanh_sign: int = 1, perfect_tracking: bool = False) -> sp.Matrix:
    """h~(k+1) of the discrete kinematics (4) under the law (7): eqs. (8)-(9) and (49).

    With imperfect tracking the robot's velocity is ``v^c - e`` (eq. 32), which gives
    ``h~(k+1) = -s L(h~) + H e`` (49); with perfect tracking ``e = 0`` (8).

    Parameters
    ----------
    tanh_sign : int
        The sign ``s`` of the tanh term of (7): +1 as printed, -1 the opposite.
    perfect_tracking : bool
        Take the velocity error ``e = 0`` (eq. 8) instead of ``v = v^c - e`` (eq. 49).

    Returns
    -------
    sympy.Matrix, shape (2, 1)
        ``h~(k+1)``.
    """
    J = kinematic_matrix(psi)
    # T0 J v^c = (J J^-1) (target): simplify the 2 x 2 product, not the whole expression
    JJ_inv = (J * _kinematic_inverse()).applyfunc(sp.trigsimp)
    moved = JJ_inv * _target(tanh_sign)
    if not perfect_tracking:
        moved = moved - T0 * J * e_vec
    r_next = sp.Matrix([r_x, r_y]) + moved
    return sp.expand(sp.Matrix([r_xref_next, r_yref_next]) - r_next)


@lru_cache(maxsize=None)
def linearized_position_loop(tanh_sign: int = 1) -> tuple[sp.Matrix, sp.Matrix]:
    """Jacobians of (49) at h~ = 0, e = 0: ``(A, B)`` with ``h~(k+1) = A h~ + B e`` (eq. 50).

    Parameters
    ----------
    tanh_sign : int
        The sign ``s`` of the tanh term of (7): +1 as printed, -1 the opposite.

    Returns
    -------
    A : sympy.Matrix, shape (2, 2)
        Jacobian with respect to ``h~``.
    B : sympy.Matrix, shape (2, 2)
        Jacobian with respect to ``e``.
    """
    f = position_error_loop(tanh_sign)
    at0 = {rt_x: 0, rt_y: 0, e_v: 0, e_omega: 0}
    return (sp.simplify(f.jacobian(h_vec).subs(at0)), sp.simplify(f.jacobian(e_vec).subs(at0)))


def lyapunov_position(h=h_vec) -> sp.Expr:
    """The Lyapunov candidate (51), ``V = h~^T h~ / 2``."""
    return (sp.Matrix(h).T * sp.Matrix(h))[0, 0] / 2


@lru_cache(maxsize=None)
def lyapunov_difference_position() -> sp.Expr:
    """V(k+1) - V(k) of (51) along the linearized loop (50): the derived form of eq. (52).

    Returns
    -------
    sympy.Expr
    """
    A, B = linearized_position_loop()
    h_next = A * h_vec + B * e_vec
    return sp.expand(lyapunov_position(h_next) - lyapunov_position(h_vec))


def saturated_tanh_term() -> sp.Matrix:
    """The limit of L(h~) for large errors, eq. (55): ``(l_x sign r~_x, l_y sign r~_y)``."""
    x = sp.Symbol("x", positive=True)
    big = [sp.limit(l * sp.tanh(k * x / l), x, sp.oo) for l, k in ((l_x, k_x), (l_y, k_y))]
    return sp.Matrix([big[0] * sp.sign(rt_x), big[1] * sp.sign(rt_y)])


@lru_cache(maxsize=None)
def lyapunov_difference_saturated() -> sp.Expr:
    """V(k+1) - V(k) of (51) for saturated corrections, the derived form of eq. (56)."""
    h_next = -saturated_tanh_term() + H_matrix() * e_vec
    return sp.expand(lyapunov_position(h_next) - lyapunov_position(h_vec))


def norm_facts() -> dict[sp.Symbol, sp.Expr]:
    """The norms that the bounds use, for ``K_xy = diag(k_x, k_y)`` and ``H = T0 J(psi)``.

    ``||H||_2 = T0 max(1, a)`` (the singular values of J are 1 and a), ``||K_xy|| = max(k_x, k_y)``,
    ``lambda_min(I - K_xy^2) = 1 - max(k_x, k_y)^2``, ``||L|| = sqrt(l_x^2 + l_y^2)``.
    """
    kmax = sp.Max(k_x, k_y)
    return {norm_H: T0 * sp.Max(1, a), norm_K: kmax, lambda_min: 1 - kmax**2,
            norm_L: sp.sqrt(l_x**2 + l_y**2)}


def sufficient_condition_small() -> sp.Expr:
    """The derived form of (53): ΔV < 0 of (52) whenever this expression is positive.

    ``2 ΔV = -h~^T (I - K^2) h~ - 2 e^T H^T K h~ + e^T H^T H e
    <= -(lambda_min ||h~||^2 - 2 ||H|| ||K|| ||e|| ||h~|| - ||H||^2 ||e||^2)``.
    """
    return lambda_min * norm_h**2 - 2 * norm_H * norm_K * norm_e * norm_h - norm_H**2 * norm_e**2


@lru_cache(maxsize=None)
def ultimate_bound_small() -> sp.Expr:
    """The ultimate bound on ||h~|| that follows from (53): the positive root, derived (54).

    For diagonal K_xy it simplifies to ``||H|| ||e|| / (1 - ||K||)``, which is also the exact
    ultimate bound of the contraction ``||h~(k+1)|| <= ||K|| ||h~(k)|| + ||H|| ||e||``.

    Returns
    -------
    sympy.Expr
        The radius in the norm symbols ``||H||``, ``||K||``, ``||e||``, ``lambda_min``.
    """
    roots = sp.solve(sp.Eq(sufficient_condition_small(), 0), norm_h)
    (positive,) = [r for r in roots if r.subs({norm_e: 1, norm_H: 1, norm_K: sp.Rational(1, 2),
                                                lambda_min: sp.Rational(3, 4)}) > 0]
    return positive


def sufficient_condition_large() -> sp.Expr:
    """The derived form of (57): ΔV < 0 of (56) whenever this expression is positive."""
    return norm_h**2 - (norm_e * norm_H + norm_L)**2


def ultimate_bound_large() -> sp.Expr:
    """The derived form of (58): the radius outside which ΔV of (56) is negative.

    Returns
    -------
    sympy.Expr
        ``||e|| ||H|| + ||L||``, in the norm symbols.
    """
    (root,) = [r for r in sp.solve(sp.Eq(sufficient_condition_large(), 0), norm_h)
               if r.subs({norm_e: 1, norm_H: 1, norm_L: 1}) > 0]
    return root


#: Norm symbols of the command bound: ||r_ref(k+1) - r_ref(k)|| and the largest position error.
norm_dref, norm_h0 = sp.symbols("|Deltar_ref| |h~_0|", nonnegative=True)


def command_bound() -> tuple[sp.Expr, sp.Expr]:
    """Bounds on ``|v^c|`` and ``|omega^c|`` of the law (7) for ``||h~|| <= |h~_0|``.

    (7) is ``v^c = J^-1 q / T0`` with ``q = (r_ref(k+1) - r_ref(k)) + h~ + s L(h~)``; the rows of
    ``J^-1`` have norms 1 and 1/a, and ``||L(h~)|| <= min(||K|| ||h~||, ||L||)``
    (``|tanh x| <= |x|`` and ``<= 1``).

    Returns
    -------
    v_bound, omega_bound : sympy.Expr
        The bounds, m/s and rad/s, in the norm symbols.
    """
    q = norm_dref + norm_h0 + sp.Min(norm_K * norm_h0, norm_L)
    return q / T0, q / (a * T0)
