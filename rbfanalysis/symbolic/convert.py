"""One conversion layer from the sympy derivation to numeric functions.

- :func:`to_numpy`: ``sympy.lambdify`` to numpy (vectorised, with common-subexpression elimination).
- :func:`to_casadi`: the same expression as a CasADi expression (SX or MX) or a named
  ``casadi.Function``, by walking the sympy expression tree. sympy has no CasADi printer, and
  ``lambdify`` with a CasADi namespace mistranslates ``Piecewise``, ``sign`` and ``Max``; the
  walker maps every node explicitly and refuses the ones it does not know.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import casadi as ca
import sympy as sp

__all__ = ["to_numpy", "to_casadi", "casadi_function"]


def to_numpy(expr, args: Sequence[sp.Symbol]) -> Callable:
    """A numpy function of ``args`` evaluating ``expr`` (a sympy expression or matrix).

    Parameters
    ----------
    expr : sympy expression or Matrix
        What to evaluate.
    args : sequence of sympy.Symbol
        The function's arguments, in order.

    Returns
    -------
    callable
        ``f(*values)`` (numpy lambdify with common subexpressions).

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> f = to_numpy(sp.tanh(x) * y, [x, y])
    >>> round(float(f(0.5, 2.0)), 6)
    0.924234
    """
    return sp.lambdify(list(args), expr, modules="numpy", cse=True)


_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.tanh: ca.tanh, sp.exp: ca.exp,
    sp.log: ca.log, sp.Abs: ca.fabs, sp.sign: ca.sign, sp.asin: ca.asin, sp.acos: ca.acos,
    sp.atan: ca.atan, sp.sinh: ca.sinh, sp.cosh: ca.cosh,
}


def _walk(expr, table: dict):
    if expr in table:
        return table[expr]
    if isinstance(expr, sp.Symbol):
        raise ValueError(f"symbol {expr} is not among the arguments of the conversion")
    if expr.is_Number or isinstance(expr, sp.NumberSymbol):
        return float(expr)
    if isinstance(expr, sp.Add):
        out = 0
        for term in expr.args:
            out = out + _walk(term, table)
        return out
    if isinstance(expr, sp.Mul):
        out = 1
        for factor in expr.args:
            out = out * _walk(factor, table)
        return out
    if isinstance(expr, sp.Pow):
        base, power = expr.args
        if power == sp.Rational(1, 2):
            return ca.sqrt(_walk(base, table))
        if power.is_Integer and power > 0:
            return _walk(base, table) ** int(power)
        return ca.power(_walk(base, table), _walk(power, table))
    if expr.func in _UNARY:
        (arg,) = expr.args
        return _UNARY[expr.func](_walk(arg, table))
    if isinstance(expr, (sp.Max, sp.Min)):
        combine = ca.fmax if isinstance(expr, sp.Max) else ca.fmin
        out = _walk(expr.args[0], table)
        for arg in expr.args[1:]:
            out = combine(out, _walk(arg, table))
        return out
    if isinstance(expr, sp.Piecewise):
        # evaluated from the last branch backwards so that the first true condition wins
        out = _walk(expr.args[-1][0], table)
        for value, cond in reversed(expr.args[:-1]):
            out = ca.if_else(_walk_condition(cond, table), _walk(value, table), out)
        return out
    raise ValueError(f"cannot convert {expr.func.__name__} to CasADi: {expr}")


def _walk_condition(cond, table: dict):
    if cond is sp.true:
        return 1
    if cond is sp.false:
        return 0
    ops = {sp.StrictLessThan: lambda x, y: x < y, sp.LessThan: lambda x, y: x <= y,
           sp.StrictGreaterThan: lambda x, y: x > y, sp.GreaterThan: lambda x, y: x >= y,
           sp.Eq: lambda x, y: x == y, sp.Ne: lambda x, y: x != y}
    if type(cond) in ops:
        lhs, rhs = cond.args
        return ops[type(cond)](_walk(lhs, table), _walk(rhs, table))
    if isinstance(cond, sp.And):
        out = 1
        for c in cond.args:
            out = ca.logic_and(out, _walk_condition(c, table))
        return out
    if isinstance(cond, sp.Or):
        out = 0
        for c in cond.args:
            out = ca.logic_or(out, _walk_condition(c, table))
        return out
    raise ValueError(f"cannot convert the condition {cond} to CasADi")


def to_casadi(expr, args: Sequence[sp.Symbol], values: Sequence):
    """``expr`` as a CasADi expression, with each sympy symbol of ``args`` replaced by the
    CasADi expression at the same place in ``values`` (SX or MX scalars).

    A sympy matrix becomes a CasADi matrix of the same shape.

    Parameters
    ----------
    expr : sympy expression or Matrix
        What to convert (``Piecewise`` becomes ``if_else``, ``sign`` stays ``sign``).
    args : sequence of sympy.Symbol
        The symbols to replace.
    values : sequence of casadi.SX or casadi.MX
        Their CasADi replacements, one per symbol.

    Returns
    -------
    casadi.SX or casadi.MX
        A scalar, or a matrix of the shape of ``expr``.

    Raises
    ------
    ValueError
        If ``args`` and ``values`` differ in length.
    """
    if len(args) != len(values):
        raise ValueError(f"args and values must have the same length; got {len(args)} and "
                         f"{len(values)}")
    table = dict(zip(args, values))
    if isinstance(expr, sp.MatrixBase):
        rows = [ca.horzcat(*[_walk(expr[i, j], table) for j in range(expr.cols)])
                for i in range(expr.rows)]
        return ca.vertcat(*rows)
    return _walk(expr if isinstance(expr, sp.Basic) else sp.Float(expr), table)


def casadi_function(name: str, expr, args: Sequence[sp.Symbol]) -> ca.Function:
    """A named ``casadi.Function`` of one vector input (the ``args`` in order) for ``expr``.

    Parameters
    ----------
    name : str
        The function's name.
    expr : sympy expression or Matrix
        Its output.
    args : sequence of sympy.Symbol
        The entries of its input vector ``z``, in order.

    Returns
    -------
    casadi.Function
        ``name(z) -> out``.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> f = casadi_function("f", sp.Max(x, y) * sp.tanh(x), [x, y])
    >>> round(float(f([0.5, 2.0])), 6)
    0.924234
    """
    z = ca.SX.sym("z", len(args))
    out = to_casadi(expr, args, [z[i] for i in range(len(args))])
    return ca.Function(name, [z], [out], ["z"], ["out"])
