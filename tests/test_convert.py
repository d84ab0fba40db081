"""The sympy-to-CasADi conversion against the sympy-to-numpy one, on derived expressions."""

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from rbfanalysis.symbolic import casadi_function, dynamics, kinematics, lyapunov, to_casadi, to_numpy
from rbfanalysis.symbolic.symbols import k_x, k_y, l_x, l_y, rt_x, rt_y


def _free(expr):
    return sorted(expr.free_symbols, key=lambda s: s.name)


CASES = {
    "position loop (49)": kinematics.position_error_loop(1),
    "kinematic law (7)": kinematics.kinematic_control_law(1),
    "ultimate bound (54)": kinematics.ultimate_bound_small().subs(kinematics.norm_facts()),
    "saturated L (55)": kinematics.saturated_tanh_term(),
    "velocity error (37)": dynamics.closed_loop_velocity_error().rhs,
    "ball radius (48)": lyapunov.velocity_ball_radius(3),
    "Delta V (44)": sp.Matrix([lyapunov.lyapunov_difference_velocity(3)]),
    "Gaussian (20)": sp.Matrix([lyapunov.gaussian(sp.Matrix(sp.symbols("S_1:3")),
                                                  sp.Matrix(sp.symbols("c_1:3")))]),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_casadi_equals_numpy(name, rng):
    expr = CASES[name] if isinstance(CASES[name], sp.MatrixBase) else sp.Matrix([CASES[name]])
    args = _free(expr)
    f_np = to_numpy(expr, args)
    f_ca = casadi_function("f", expr, args)
    for _ in range(20):
        # positive values keep sqrt and the (0, 1) gain ranges valid; signs vary elsewhere
        z = rng.uniform(0.05, 0.95, size=len(args))
        want = np.asarray(f_np(*z), dtype=float).ravel()
        got = np.asarray(f_ca(z)).ravel()
        # both evaluate the same expression in double precision: agreement to rounding
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


def test_piecewise_and_sign_convert(rng):
    x, y = sp.symbols("x y", real=True)
    expr = sp.Piecewise((x**2, x < 0), (sp.sign(y) * x, True)) + sp.Min(x, y)
    f_np = to_numpy(expr, [x, y])
    f_ca = casadi_function("pw", expr, [x, y])
    for z in rng.normal(size=(30, 2)):
        assert float(f_ca(z)) == pytest.approx(float(f_np(*z)), rel=1e-14, abs=1e-15)


def test_mx_symbols_work():
    expr = kinematics.tanh_term()
    z = ca.MX.sym("z", 6)
    out = to_casadi(expr, [rt_x, rt_y, k_x, k_y, l_x, l_y], [z[i] for i in range(6)])
    f = ca.Function("L", [z], [out])
    got = np.asarray(f([0.1, -0.2, 0.5, 0.4, 0.2, 0.3])).ravel()
    want = [0.2 * np.tanh(0.5 * 0.1 / 0.2), 0.3 * np.tanh(0.4 * -0.2 / 0.3)]
    np.testing.assert_allclose(got, want, rtol=1e-14)


def test_unknown_symbol_is_reported():
    x, y = sp.symbols("x y")
    with pytest.raises(ValueError, match="symbol y is not among the arguments"):
        casadi_function("f", x + y, [x])


def test_unsupported_function_is_reported():
    x = sp.Symbol("x")
    with pytest.raises(ValueError, match="cannot convert"):
        casadi_function("f", sp.gamma(x), [x])
