"""Invariant ellipsoids of the comparison system (:mod:`rbfanalysis.design.lpv`), found with an
SDP (cvxpy with Clarabel) and then verified in exact rational arithmetic (python-flint), so that
the certificate does not rest on the solver's tolerance.

For one cell of the parameter set the SDP finds ``P > 0``, ``lambda`` in (0, 1) and ``mu >= 0``
with ``sum(mu) <= 1 - lambda`` and, at every vertex ``(A, B)`` of the cell (parameters and
rotations),

``[A B]^T P [A B] - blkdiag(lambda P, diag(mu)) <= -eps I``   (in scaled coordinates).

Then along any run ``V(x) = x^T P x`` obeys ``V(k+1) <= lambda V(k) + sum mu_i u_i^2`` (the
condition is affine in (A, B) after a Schur complement, so it holds on the convex hull of the
vertices, hence for every parameter of the cell and every sequence of rotations), and with the
inputs scaled so that ``|u_i| <= s_i``, the ellipsoid ``V <= gamma = sum(mu s^2) / (1 -
lambda)`` is invariant: a run that starts in it never leaves it. Every output ``y = C x`` then
stays within ``sqrt(gamma t)`` where ``C^T C <= t P`` (:func:`certify_cell`).

The exact check (Peyrl and Parrilo, Theor. Comput. Sci. 409 (2008)): P, lambda and mu are
rounded to rationals, every vertex matrix is rebuilt from the exactly converted constants, and
each condition is shown positive definite by an exact LDL^T factorisation (every pivot > 0).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .lpv import exact

__all__ = ["EllipsoidCertificate", "solve_cell", "exact_check"]


@dataclass(frozen=True)
class EllipsoidCertificate:
    """An invariant ellipsoid of one cell, with its exact verification.

    Attributes
    ----------
    P : ndarray (n, n)
        The ellipsoid's matrix in the scaled coordinates (rationals as floats).
    lam : float
        The contraction ``lambda``.
    mu : ndarray (m,)
        The input weights.
    t : dict of str to float
        Per output, ``t`` with ``C^T C <= t P``.
    scale_x, scale_u : ndarray
        The state and input scalings (x = scale_x * x_scaled, u = scale_u * u_scaled).
    exact : bool
        True when every condition was verified in exact rational arithmetic.
    min_pivot : float
        The smallest pivot of the exact factorisations (relative to the matrix's scale).
    seconds : float
        Time of the solve and the check.
    """

    P: np.ndarray
    lam: float
    mu: np.ndarray
    t: dict
    scale_x: np.ndarray
    scale_u: np.ndarray
    exact: bool
    min_pivot: float
    seconds: float

    def gamma(self, u_bounds) -> float:
        """The invariant level ``sum(mu (u_bar / scale_u)^2) / (1 - lambda)`` for inputs within
        ``u_bounds``."""
        r = np.asarray(u_bounds, dtype=float) / self.scale_u
        return float(np.sum(self.mu * r * r) / (1 - self.lam))

    def peak(self, name: str, u_bounds) -> float:
        """The largest ``|C_name x|`` over the invariant ellipsoid for inputs within
        ``u_bounds``."""
        return math.sqrt(self.gamma(u_bounds) * self.t[name])


def _peak_constraints(cp, outputs: dict, Sx, ts: dict, P) -> list:
    """Per output, ``[[t I, C Sx], [(C Sx)^T, P]] >= 0``: ``|C x| <= sqrt(t)`` on the
    ellipsoid ``x^T P x <= 1`` (scaled state)."""
    out = []
    for name, C in outputs.items():
        Cs = C @ Sx
        out.append(cp.bmat([[ts[name] * np.eye(Cs.shape[0]), Cs], [Cs.T, P]]) >> 0)
    return out


def _solved(cp, cons: list, ts: dict, weights: dict, var) -> bool:
    """Minimise ``sum(weights t)`` under ``cons`` with Clarabel; True when a solution came back
    (``var`` has a value). An inaccurate solution is judged by the exact check, not by the
    solver's word."""
    prob = cp.Problem(cp.Minimize(sum(weights[k] * ts[k] for k in ts)), cons)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return False
    return prob.status in ("optimal", "optimal_inaccurate") and var.value is not None


def solve_cell(systems, outputs: dict, scale_x, u_nominal, lam: float, weights: dict,
               eps: float = 1e-7):
    """The SDP of the module docstring for one cell at a given ``lambda`` (cvxpy, Clarabel).

    Parameters
    ----------
    systems : list of (A, B)
        The cell's vertex systems (floats).
    outputs : dict of str to ndarray (p, n)
        Output matrices whose peaks are bounded.
    scale_x : ndarray (n,)
        State scaling (powers of two).
    u_nominal : ndarray (m,)
        Input bounds the solve is tuned for (rounded to powers of two: exact scalings).
    lam : float
        The contraction, in (0, 1).
    weights : dict of str to float
        Objective weight of each output's ``t``.
    eps : float
        Margin of the vertex conditions (kept so that the rational rounding does not break
        them).

    Returns
    -------
    (P, mu, t) or None
        None when the solver finds no solution.
    """
    import cvxpy as cp

    n = systems[0][0].shape[0]
    m = systems[0][1].shape[1]
    Sx = np.diag(scale_x)
    Sxi = np.diag(1 / scale_x)
    Su = np.diag(u_nominal)
    P = cp.Variable((n, n), symmetric=True)
    mu = cp.Variable(m, nonneg=True)
    ts = {name: cp.Variable(nonneg=True) for name in outputs}
    cons = [cp.sum(mu) <= 1 - lam, P >> eps * np.eye(n)]
    Z = np.zeros((n, m))
    for A, B in systems:
        G = np.hstack([Sxi @ A @ Sx, Sxi @ B @ Su])
        M = G.T @ P @ G - cp.bmat([[lam * P, Z], [Z.T, cp.diag(mu)]])
        cons.append((M + M.T) / 2 << -eps * np.eye(n + m))
    cons += _peak_constraints(cp, outputs, Sx, ts, P)
    if not _solved(cp, cons, ts, weights, P):
        return None
    return P.value, np.maximum(mu.value, 0.0), {k: float(v.value) for k, v in ts.items()}


def _ldl_min_pivot(N):
    """The smallest pivot of the LDL^T factorisation (no pivoting) of a symmetric
    python-flint rational matrix, or None when a pivot is <= 0 (not positive definite)."""
    n = N.nrows()
    rows = [[N[i, j] for j in range(n)] for i in range(n)]
    smallest = None
    for k in range(n):
        piv = rows[k][k]
        if piv <= 0:
            return None
        if smallest is None or piv < smallest:
            smallest = piv
        rk = rows[k]
        for i in range(k + 1, n):
            f = rows[i][k] / piv
            if f == 0:
                continue
            ri = rows[i]
            for j in range(k + 1, n):
                if rk[j] != 0:
                    ri[j] -= f * rk[j]
    return smallest


def _fmpq_mat(rows):
    import flint
    n, m = len(rows), len(rows[0])
    return flint.fmpq_mat(n, m, [x for row in rows for x in row])


def exact_check(systems_exact, outputs: dict, scale_x, u_nominal, P, lam, mu, t):
    """Verify the SDP's conditions in exact rational arithmetic (python-flint).

    Parameters
    ----------
    systems_exact : list of (A, B)
        The vertex systems as object arrays of python-flint rationals (the exactly converted
        constants and the outward-rounded parameter set).
    outputs : dict of str to ndarray
        Output matrices (their entries are converted exactly).
    scale_x, u_nominal : ndarray
        Powers of two (exact).
    P, lam, mu, t
        The SDP's solution (floats).

    Returns
    -------
    (ok, lam_q, mu_q, t_q, min_pivot)
        ``ok`` when every condition holds exactly; the rounded lambda, mu (floats that equal
        the rationals) and t (inflated by 1e-6), and the smallest pivot.
    """
    import flint

    den = 2 ** 40
    n = P.shape[0]
    m = len(mu)
    Pq = _fmpq_mat([[flint.fmpq(round(float(x) * den), den) for x in row] for row in (P + P.T) / 2])
    lam_q = flint.fmpq(round(lam * 2 ** 30), 2 ** 30)
    mu_q = [flint.fmpq(math.floor(max(float(x), 0.0) * den), den) for x in mu]
    total = sum(mu_q, flint.fmpq(0))
    if total > 1 - lam_q:  # keep sum(mu) <= 1 - lambda exactly
        mu_q = [flint.fmpq(math.floor(float(x * (1 - lam_q) / total) * den), den) for x in mu_q]
    t_q = {k: exact(v * (1 + 1e-6)) for k, v in t.items()}
    sx = [exact(x) for x in scale_x]
    su = [exact(x) for x in u_nominal]
    smallest = None
    ok = True
    for A, B in systems_exact:
        G = _fmpq_mat([[A[i][j] * sx[j] / sx[i] for j in range(n)]
                       + [B[i][j] * su[j] / sx[i] for j in range(m)] for i in range(n)])
        N = -(G.transpose() * Pq * G)
        for i in range(n):
            for j in range(n):
                N[i, j] += lam_q * Pq[i, j]
        for i in range(m):
            N[n + i, n + i] += mu_q[i]
        piv = _ldl_min_pivot(N)
        if piv is None:
            ok = False
            break
        smallest = piv if smallest is None or piv < smallest else smallest
    if ok:
        for name, C in outputs.items():
            Cs = _fmpq_mat([[exact(float(C[i][j])) * sx[j] for j in range(n)]
                            for i in range(len(C))])
            Mq = Pq - Cs.transpose() * Cs / t_q[name]
            if _ldl_min_pivot(Mq) is None:
                ok = False
                break
    to_f = lambda q: int(q.p) / int(q.q)
    return (ok, to_f(lam_q), np.array([to_f(x) for x in mu_q]),
            {k: to_f(v) for k, v in t_q.items()}, to_f(smallest) if smallest is not None else 0.0)
