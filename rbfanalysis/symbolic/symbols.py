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
    "vel", "vel_next", "vel_c", "vel_c_next", "e_vec", "e_next_vec", "h_vec", "K_vel", "K_xy",
    "D_mat", "delta_vel", "Omega_vec", "Omega_tilde_vec", "latex",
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

# --- the paper's vectors and matrices, built once from the symbols above --------------------------
#: v(k) = [v, omega], v(k+1), v^c(k), v^c(k+1), e(k) = v^c - v (32), e(k+1).
vel = sp.Matrix([v, omega])
vel_next = sp.Matrix([v_next, omega_next])
vel_c = sp.Matrix([v_c, omega_c])
vel_c_next = sp.Matrix([v_c_next, omega_c_next])
e_vec = sp.Matrix([e_v, e_omega])
e_next_vec = sp.Matrix(sp.symbols("e_v(k+1) e_omega(k+1)", real=True))
#: h~(k) = r_ref(k) - r(k), the position error of (8).
h_vec = sp.Matrix([rt_x, rt_y])
#: K = diag(k_v, k_omega) of (16), K_xy = diag(k_x, k_y) of (50), D = diag(Omega_1, Omega_2).
K_vel = sp.diag(k_v, k_w)
K_xy = sp.diag(k_x, k_y)
D_mat = sp.diag(Omega[0], Omega[1])
#: delta = [delta_v, delta_omega] of (2); Omega and Omega_tilde as column vectors.
delta_vel = sp.Matrix([delta_v, delta_omega])
Omega_vec = sp.Matrix(Omega)
Omega_tilde_vec = sp.Matrix(Omega_tilde)


# --- LaTeX -------------------------------------------------------------------------------------
#: LaTeX for the symbol names that sympy's printer cannot split on its own (by symbol name).
_TEX = {
    "v(k+1)": r"v(k+1)", "omega(k+1)": r"\omega(k+1)", "r_x(k+1)": r"r_x(k+1)",
    "r_y(k+1)": r"r_y(k+1)", "psi(k+1)": r"\psi(k+1)",
    "v^c_ref": r"v^c_{ref}", "omega^c_ref": r"\omega^c_{ref}",
    "v^c_ref(k+1)": r"v^c_{ref}(k+1)", "omega^c_ref(k+1)": r"\omega^c_{ref}(k+1)",
    "r_xref": r"r_{x,ref}", "r_yref": r"r_{y,ref}",
    "r_xref(k+1)": r"r_{x,ref}(k+1)", "r_yref(k+1)": r"r_{y,ref}(k+1)",
    "r_xref(k+2)": r"r_{x,ref}(k+2)", "r_yref(k+2)": r"r_{y,ref}(k+2)",
    "e_v(k+1)": r"e_v(k+1)", "e_omega(k+1)": r"e_\omega(k+1)",
    "w_v^Txi": r"\mathbf{w}_v^T\xi", "w_omega^Txi": r"\mathbf{w}_\omega^T\xi",
    "w*_v^Txi": r"\mathbf{w}_v^{*T}\xi", "w*_omega^Txi": r"\mathbf{w}_\omega^{*T}\xi",
    "v_N^*": r"v_N^*", "omega_N^*": r"\omega_N^*",
    "delta_29v": r"\delta_{29,v}", "delta_29omega": r"\delta_{29,\omega}",
    "ubar": r"\bar{u}", "|xi|^2": r"\|\xi\|^2", "|e|": r"\|e\|", "|h~|": r"\|\tilde{h}\|",
    "|H|": r"\|H\|", "|K_xy|": r"\|K_{xy}\|", "|L|": r"\|L\|",
    "|Deltar_ref|": r"\|\Delta r_{ref}\|", "|h~_0|": r"\|\tilde{h}_0\|",
    "lambda_min(I-K_xy^2)": r"\lambda_{min}(I - K_{xy}^2)", "k_max": r"k_{max}",
    **{f"Omegatilde_{i}": rf"\tilde{{\Omega}}_{i}" for i in range(1, 7)},
}


def latex(expr) -> str:
    """LaTeX of a derived expression, with readable names for the package's symbols.

    Parameters
    ----------
    expr : sympy expression or Matrix
        What to print.

    Returns
    -------
    str
    """
    free = expr.free_symbols if hasattr(expr, "free_symbols") else set()
    names = {s: _TEX[s.name] for s in free if s.name in _TEX}
    return sp.latex(expr, symbol_names=names)
