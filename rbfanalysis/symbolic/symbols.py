"""The sympy symbols of the paper, defined once.

Signals at step k are plain symbols (``v``, ``omega``); values at k+1 carry ``(k+1)`` in their
name. All quantities are real; the sample time, the point-of-interest distance, the gains and the
learning rate are positive (the ranges that :class:`rbfanalysis.Gains` enforces).
"""

from __future__ import annotations

import sympy as sp

__all__ = [
    "T0", "a", "theta", "Omega", "r_x", "r_y", "psi", "v", "omega", "v_ref", "omega_ref",
    "delta_rx", "delta_ry", "delta_v", "delta_omega", "r_x_next", "r_y_next", "psi_next",
    "v_next", "omega_next", "r_xref", "r_yref", "r_xref_next", "r_yref_next", "k_x", "k_y",
    "l_x", "l_y", "k_v", "k_w", "eta", "v_c", "omega_c", "v_c_next", "omega_c_next", "e_v",
    "e_omega", "rt_x", "rt_y", "Omega_tilde", "Gamma", "state", "state_next",
]

_real = dict(real=True)
_pos = dict(positive=True)

T0 = sp.Symbol("T_0", **_pos)
a = sp.Symbol("a", **_pos)

theta = sp.symbols("vartheta_1:7", **_real)
Omega = sp.symbols("Omega_1:7", **_real)
Omega_tilde = sp.symbols("Omegatilde_1:7", **_real)

r_x, r_y, psi, v, omega = sp.symbols("r_x r_y psi v omega", **_real)
r_x_next, r_y_next, psi_next, v_next, omega_next = sp.symbols(
    "r_x(k+1) r_y(k+1) psi(k+1) v(k+1) omega(k+1)", **_real)
state = sp.Matrix([r_x, r_y, psi, v, omega])
state_next = sp.Matrix([r_x_next, r_y_next, psi_next, v_next, omega_next])

v_ref, omega_ref = sp.symbols("v_ref omega_ref", **_real)
delta_rx, delta_ry, delta_v, delta_omega = sp.symbols(
    "delta_rx delta_ry delta_v delta_omega", **_real)

r_xref, r_yref = sp.symbols("r_xref r_yref", **_real)
r_xref_next, r_yref_next = sp.symbols("r_xref(k+1) r_yref(k+1)", **_real)
rt_x, rt_y = sp.symbols("rtilde_x rtilde_y", **_real)

k_x, k_y, l_x, l_y, k_v, k_w, eta, Gamma = sp.symbols(
    "k_x k_y l_x l_y k_v k_omega eta Gamma", **_pos)

v_c, omega_c = sp.symbols("v^c_ref omega^c_ref", **_real)
v_c_next, omega_c_next = sp.symbols("v^c_ref(k+1) omega^c_ref(k+1)", **_real)
e_v, e_omega = sp.symbols("e_v e_omega", **_real)
