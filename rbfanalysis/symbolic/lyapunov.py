"""The RBF update law and the Lyapunov analysis of the velocity loop, eqs. (20)-(26), (38)-(48).

Derived from the closed loop (37) of :mod:`.dynamics`, ``e(k+1) = -K e(k) + D^{-1} w_tilde^T xi``
with ``w_tilde = w* - w``:

- the gradient (23)-(25) of ``J = e^T e / 2`` through ``e = v^c - v`` gives the update
  ``Delta w = +eta e sign(dv/dv_N) xi`` (the printed (26) has the opposite sign), and with it
  ``w_tilde(k+1) = w_tilde(k) - eta e xi`` (which is the printed (43));
- along the corrected (37) the cross terms of Delta V are ``-2 (k/Omega_i + eta) e w_tilde^T xi``:
  no positive eta cancels them (the printed (46) cancels them only because of the sign error in
  (37)); the corrected bound (48) keeps the cross term and bounds it.

Vectors of M neurons are concrete sympy vectors (M is an argument); the analysis is the same for
each channel (v and omega) and is written for a channel with gain ``k``, ``Omega`` (Omega_1 or
Omega_2) and error ``e``.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from .dynamics import closed_loop_velocity, closed_loop_velocity_error, v_N, w_xi, wstar_xi
from .symbols import Gamma, Omega, e_v, eta, k_v, omega_c_next, v_c_next

__all__ = [
    "ChannelSymbols", "channel_symbols", "gaussian", "weight_gradient_update",
    "centre_gradient_update", "velocity_error_step", "lyapunov_velocity",
    "lyapunov_difference_velocity", "cross_term_coefficient", "eq46_solution",
    "u_bar", "norm_xi_sq", "abs_e", "velocity_sufficient_condition", "velocity_ball_radius",
    "velocity_ultimate_bound",
]

#: Bound symbols: ``|w_tilde^T xi| <= u_bar``, ``||xi||^2 <= norm_xi_sq`` (<= M since
#: 0 < xi_i <= 1), and ``abs_e`` for ``|e|`` in the sufficient conditions.
u_bar = sp.Symbol("ubar", positive=True)
norm_xi_sq = sp.Symbol("|xi|^2", positive=True)
abs_e = sp.Symbol("|e|", nonnegative=True)


class ChannelSymbols:
    """The sympy symbols of one channel of the velocity loop (v or omega), with M neurons."""

    def __init__(self, M: int):
        if M < 1:
            raise ValueError(f"M must be an integer >= 1; got {M!r}")
        self.M = M
        self.k, self.Omega = sp.symbols("k Omega_i", positive=True)
        self.e = sp.Symbol("e", real=True)
        self.w_tilde = sp.Matrix(sp.symbols(f"wtilde_1:{M + 1}", real=True))
        self.xi = sp.Matrix(sp.symbols(f"xi_1:{M + 1}", positive=True))

    @property
    def u(self) -> sp.Expr:
        """``w_tilde^T xi``, the NN approximation error of the channel."""
        return (self.w_tilde.T * self.xi)[0, 0]


@lru_cache(maxsize=None)
def channel_symbols(M: int = 3) -> ChannelSymbols:
    """The symbols of one channel with M neurons (cached so that expressions compare equal)."""
    return ChannelSymbols(M)


def gaussian(S: sp.Matrix, c: sp.Matrix) -> sp.Expr:
    """The Gaussian activation of eq. (20), ``exp(-||S - c||^2 / (2 Gamma^2))``, bounded by 1."""
    d = sp.Matrix(S) - sp.Matrix(c)
    return sp.exp(-(d.T * d)[0, 0] / (2 * Gamma**2))


@lru_cache(maxsize=None)
def _sign_symbols() -> sp.Matrix:
    return sp.Matrix(sp.symbols("s_v s_omega", real=True))


@lru_cache(maxsize=None)
def weight_gradient_update(M: int = 2) -> tuple[sp.Matrix, sp.Matrix]:
    """The weight update of eqs. (23)-(24), derived: ``Delta w = -eta dJ/dw``.

    J = e(k+1)^T e(k+1) / 2 with e(k+1) = v^c(k+1) - v(k+1) and ``v_N = w^T xi`` (21). The
    unknown plant derivative ``dv/dv_N`` is replaced by ``sign(Delta v / Delta v_N)`` (the symbols
    ``s_v, s_omega``).

    Parameters
    ----------
    M : int
        Number of neurons.

    Returns
    -------
    Delta_w_v, Delta_w_omega : sympy.Matrix, shape (M, 1)
        The update of each channel's weights.

    Raises
    ------
    ArithmeticError
        If the derived velocity loop's channels are coupled (then the per-channel law fails).
    """
    xi = sp.Matrix(sp.symbols(f"xi_1:{M + 1}", positive=True))
    w = [sp.Matrix(sp.symbols(f"w_{ch}1:{M + 1}", real=True)) for ch in ("v", "omega")]
    e_next = sp.Matrix([v_c_next, omega_c_next]) - closed_loop_velocity()
    de_dvN = e_next.jacobian(v_N)  # = -D^{-1}: diagonal, dv/dv_N = 1/Omega_i > 0
    if de_dvN[0, 1] != 0 or de_dvN[1, 0] != 0:
        raise ArithmeticError("the channels of the velocity loop are not decoupled")
    signs = _sign_symbols()
    e_sym = sp.Matrix(sp.symbols("e_v(k+1) e_omega(k+1)", real=True))
    updates = []
    for ch in range(2):
        vN_ch = (w[ch].T * xi)[0, 0]
        # chain rule: dJ/dw = e * de/dv_N * dv_N/dw with de/dv_N = -dv/dv_N ~ -sign(...)
        dJ_dw = sp.Matrix([e_sym[ch] * (-signs[ch]) * sp.diff(vN_ch, wi) for wi in w[ch]])
        updates.append(-eta * dJ_dw)
    return updates[0], updates[1]


@lru_cache(maxsize=None)
def centre_gradient_update(n_S: int = 2) -> sp.Matrix:
    """The centre update of eq. (25) for one neuron, derived: ``Delta c_i = -eta dJ/dc_i``.

    With the Gaussian (20) and two outputs, ``dJ/dc_i = -sum_ch e_ch s_ch w_{i,ch} dxi_i/dc_i`` and
    ``dxi_i/dc_i = xi_i (S - c_i) / Gamma^2``: a vector along ``S - c_i`` (the printed (26) has the
    scalar ``||S - c_i||`` instead, and the opposite sign).

    Parameters
    ----------
    n_S : int
        Length of the pattern S.

    Returns
    -------
    sympy.Matrix, shape (n_S, 1)
        ``Delta c_i``.
    """
    S = sp.Matrix(sp.symbols(f"S_1:{n_S + 1}", real=True))
    c = sp.Matrix(sp.symbols(f"c_1:{n_S + 1}", real=True))
    w_i = sp.Matrix(sp.symbols("w_iv w_iomega", real=True))
    e_sym = sp.Matrix(sp.symbols("e_v(k+1) e_omega(k+1)", real=True))
    signs = _sign_symbols()
    xi_i = gaussian(S, c)
    dJ_dc = sp.zeros(n_S, 1)
    for ch in range(2):
        v_N_ch = w_i[ch] * xi_i  # the neuron's contribution to channel ch
        dJ_dc += sp.Matrix([e_sym[ch] * (-signs[ch]) * sp.diff(v_N_ch, cj) for cj in c])
    return sp.simplify(-eta * dJ_dc)


def velocity_error_step(ch: ChannelSymbols) -> sp.Expr:
    """e(k+1) of one channel from the derived (37): ``-k e + w_tilde^T xi / Omega``."""
    eq = closed_loop_velocity_error()
    subs = {e_v: ch.e, k_v: ch.k, Omega[0]: ch.Omega,
            wstar_xi[0]: w_xi[0] + ch.u}  # w*^T xi = w^T xi + w_tilde^T xi
    return sp.expand(eq.rhs[0].subs(subs))


def lyapunov_velocity(ch: ChannelSymbols, e=None, w_tilde=None) -> sp.Expr:
    """One channel's share of the Lyapunov candidate (38): ``e^2 + w_tilde^T w_tilde``."""
    e = ch.e if e is None else e
    w_tilde = ch.w_tilde if w_tilde is None else w_tilde
    return e**2 + (w_tilde.T * w_tilde)[0, 0]


@lru_cache(maxsize=None)
def lyapunov_difference_velocity(M: int = 3, sign: int = 1) -> sp.Expr:
    """One channel's share of V(k+1) - V(k), eqs. (39)-(44), derived.

    Along the derived (37) with the update analysed in (43), ``w(k+1) = w(k) + sign eta e(k)
    xi(S(k))`` (``sign = +1``: the gradient update derived from (23)-(25) with sign(dv/dv_N) = +1,
    i.e. ``w_tilde(k+1) = w_tilde(k) - eta e xi``).

    Parameters
    ----------
    M : int
        Number of neurons of the channel (its symbols: :func:`channel_symbols`).
    sign : int
        +1 for the gradient update ``w_tilde(k+1) = w_tilde(k) - eta e xi``, -1 for the printed
        sign of (26).

    Returns
    -------
    sympy.Expr
        Delta V of one channel, in the symbols of :func:`channel_symbols`.
    """
    ch = channel_symbols(M)
    e_next = velocity_error_step(ch)
    w_tilde_next = ch.w_tilde - sign * eta * ch.e * ch.xi
    return sp.expand(lyapunov_velocity(ch, e_next, w_tilde_next) - lyapunov_velocity(ch))


def cross_term_coefficient(M: int = 3, sign: int = 1) -> sp.Expr:
    """The coefficient of ``e w_tilde^T xi`` in the derived Delta V (44), which (46) should null."""
    ch = channel_symbols(M)
    dV = lyapunov_difference_velocity(M, sign)
    return sp.simplify(sp.expand(dV).coeff(ch.e * ch.w_tilde[0] * ch.xi[0]))


def eq46_solution(M: int = 3, sign: int = 1) -> list[sp.Expr]:
    """The learning rates eta > 0 that cancel the cross terms of (44) (derived eq. 46).

    Empty for the derived loop and update (the cancellation needs ``eta = -k/Omega``).

    Parameters
    ----------
    M : int
        Number of neurons of the channel (its symbols: :func:`channel_symbols`).
    sign : int
        +1 for the gradient update ``w_tilde(k+1) = w_tilde(k) - eta e xi``, -1 for the printed
        sign of (26).

    Returns
    -------
    list of sympy.Expr
        The solutions that may be positive (empty when none can be).
    """
    ch = channel_symbols(M)
    eta_free = sp.Symbol("eta_free", real=True)
    sols = sp.solve(sp.Eq(cross_term_coefficient(M, sign).subs(eta, eta_free), 0), eta_free)
    return [s for s in sols if sp.ask(sp.Q.positive(s), sp.Q.positive(ch.k) &
                                      sp.Q.positive(ch.Omega)) is not False]


def velocity_sufficient_condition(M: int = 3, sign: int = 1) -> sp.Expr:
    """Derived (45)/(47): Delta V of a channel is negative whenever this expression is positive.

    From (44): ``Delta V = -(1 - k^2) e^2 - 2 (k/Omega + sign eta) e u + u^2/Omega^2
    + eta^2 ||xi||^2 e^2`` with ``u = w_tilde^T xi``; bound ``|u| <= u_bar``,
    ``||xi||^2 <= norm_xi_sq``.
    """
    ch = channel_symbols(M)
    cross = -cross_term_coefficient(M, sign) / 2  # = k/Omega + sign eta
    return ((1 - ch.k**2 - eta**2 * norm_xi_sq) * abs_e**2
            - 2 * sp.Abs(cross) * abs_e * u_bar - u_bar**2 / ch.Omega**2)


def velocity_ball_radius(M: int = 3, sign: int = 1) -> sp.Expr:
    """The radius outside which Delta V < 0 (the derived form of the ball (48)).

    Needs ``1 - k^2 - eta^2 ||xi||^2 > 0``. With ``eta -> 0`` it becomes
    ``u_bar / (Omega (1 - k))``, the exact ultimate bound of ``e(k+1) = -k e + u/Omega``.

    Parameters
    ----------
    M : int
        Number of neurons of the channel (its symbols: :func:`channel_symbols`).
    sign : int
        +1 for the gradient update ``w_tilde(k+1) = w_tilde(k) - eta e xi``, -1 for the printed
        sign of (26).

    Returns
    -------
    sympy.Expr
        The radius on ``|e|``, in ``u_bar``, k, Omega, eta and ``norm_xi_sq``.
    """
    f = velocity_sufficient_condition(M, sign)
    roots = sp.solve(sp.Eq(f, 0), abs_e)
    ch = channel_symbols(M)
    probe = {u_bar: 1, ch.k: sp.Rational(1, 2), ch.Omega: 3, eta: sp.Rational(1, 10),
             norm_xi_sq: 1}
    (positive,) = [r for r in roots if r.subs(probe) > 0]
    return positive


def velocity_ultimate_bound(M: int = 3) -> sp.Expr:
    """The exact ultimate bound of one channel when the NN error is any sequence
    ``|u| <= u_bar``: ``u_bar / (Omega (1 - k))`` (worst case: u alternating in sign with the pole
    at -k).

    Parameters
    ----------
    M : int
        Number of neurons of the channel's symbols (:func:`channel_symbols`).

    Returns
    -------
    sympy.Expr
        The bound, in the channel's symbols.
    """
    ch = channel_symbols(M)
    return u_bar / (ch.Omega * (1 - ch.k))
