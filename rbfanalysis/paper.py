"""The paper's equations as printed, transcribed once as sympy, and the audit against the
derivation in :mod:`rbfanalysis.symbolic`.

Transcription choices (the text is a scan, and a few indices are ambiguous):

- hats on Omega in (27) and (33) are read as tildes, the 5-entry second row of (12) as
  ``[0 0 0 0 v*omega omega]``, the untilded h of (50) as h~, the stray transposes of (46) as
  products, and the ``sum_i |w~_i|`` of (48) as a bound ``ubar >= |w~^T xi|`` (it is one, since
  0 < xi_i <= 1);
- the error index of the update: (26) prints e(k), but step (d) measures e(k+1) and step (e)
  updates with it. (26) is transcribed with e(k+1) and xi(S(k)), the gradient of J through the
  weights that produced v(k+1) and the update the simulator runs. (43) and (44)-(48) are
  transcribed as printed, with e(k): (43) is audited against the e(k+1) update, and the derived
  (44)-(48) are those of the update that (43) prints (as in :mod:`rbfanalysis.symbolic.lyapunov`);
- q of (44) is read as (45)-(48) use it, ``q = 1 - k^2 > 0``; (42), which prints
  ``Q = K^T K - I < 0``, is audited against that use.

Each entry compares the printed and the derived form of the same quantity; ``difference =
printed - derived`` after simplification, and the status is ``consistent`` exactly when it is
zero. Each inconsistent entry has a ``kind`` (:data:`KINDS`): ``mistake`` (wrong given everything
before it, corrected), ``follows`` (right given an earlier printed mistake, its ``root``),
``repeats`` (the mistake of its ``root`` made again), ``notation`` (a symbol reused for another
quantity), ``cosmetic`` (wrong as printed, with no consequence for the controller or the bound).
``root`` is the equation where the mistake starts (the entry itself unless it follows or repeats
one); consistent entries have ``kind = root = None``. ``premise`` states what the verdict assumes
and ``consequence`` what the root mistake changes for the controller or the bound.

Equations audited: (4)-(10), (12)-(18), (20), (21), (26)-(29), (31), (33)-(38), (40)-(58).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import sympy as sp

from .symbolic import dynamics as dyn
from .symbolic import kinematics as kin
from .symbolic import lyapunov as lyap
from .symbolic import model
from .symbolic.symbols import latex
from .symbolic.symbols import (
    a, D_mat, delta_omega, delta_rx, delta_ry, delta_v, delta_vel, e_next_vec, e_omega, e_v, e_vec,
    eta, Gamma, h_vec, k_v, K_vel, k_w, k_x, K_xy, k_y, l_x, l_y, Omega, omega, omega_c,
    omega_c_next, omega_next, omega_ref, Omega_tilde_vec, Omega_vec, psi, r_x, r_xref_next, r_y,
    r_yref_next, rt_x, rt_y, T0, theta, v, v_c, v_c_next, v_next, v_ref, vel, vel_c, vel_c_next,
    vel_next,
)

__all__ = ["AuditEntry", "AuditResult", "audit", "audit_table_text", "audit_table_markdown",
           "printed_equations"]

CONSISTENT = "consistent"
INCONSISTENT = "inconsistent"
MISTAKE = "mistake"
FOLLOWS = "follows"
REPEATS = "repeats"
NOTATION = "notation"
COSMETIC = "cosmetic"
#: The kinds of finding, in the order the summary counts them.
KINDS = (MISTAKE, FOLLOWS, REPEATS, NOTATION, COSMETIC)


@dataclass(frozen=True)
class AuditEntry:
    """One equation of the paper compared with its derivation.

    Attributes
    ----------
    id : str
        The paper's equation number.
    printed, derived : sympy object
        The printed and the derived form of the same quantity.
    difference : sympy object
        ``printed - derived`` simplified (zero when consistent).
    status : str
        ``"consistent"`` or ``"inconsistent"``.
    note : str
        One line on the consistent form.
    kind : str or None
        For an inconsistent entry, one of :data:`KINDS`; None when consistent.
    root : str or None
        The equation where the mistake starts (``id`` itself unless the entry follows or repeats
        an earlier one); None when consistent.
    premise : str
        What the verdict assumes (empty when it rests on nothing beyond the printed text).
    consequence : str
        What the root mistake changes for the controller or the bound (empty when consistent).
    """

    id: str
    printed: sp.Basic
    derived: sp.Basic
    difference: sp.Basic
    status: str
    note: str
    kind: str | None = None
    root: str | None = None
    premise: str = ""
    consequence: str = ""

    def to_dict(self) -> dict:
        """The JSON form of the DESIGN contract (plus LaTeX of each form).

        Returns
        -------
        dict
            ``id``, ``status``, ``printed``, ``derived``, ``difference`` (sympy strings), ``note``,
            ``kind``, ``root``, ``premise``, ``consequence``, ``printed_latex``, ``derived_latex``.
        """
        return {"id": self.id, "status": self.status, "printed": sp.sstr(self.printed),
                "derived": sp.sstr(self.derived), "difference": sp.sstr(self.difference),
                "note": self.note, "kind": self.kind, "root": self.root,
                "premise": self.premise, "consequence": self.consequence,
                "printed_latex": latex(self.printed), "derived_latex": latex(self.derived)}


@dataclass(frozen=True)
class AuditResult:
    """The audit: one :class:`AuditEntry` per equation, in the paper's order.

    Indexing by the equation's number gives its entry: ``audit()["9"]``.

    Parameters
    ----------
    entries : tuple of AuditEntry
        One per audited equation, in the paper's order.
    """

    entries: tuple[AuditEntry, ...]

    def __getitem__(self, eq_id: str) -> AuditEntry:
        for entry in self.entries:
            if entry.id == eq_id:
                return entry
        raise KeyError(f"equation {eq_id!r} is not audited")

    @property
    def inconsistent(self) -> tuple[str, ...]:
        """The numbers of the equations whose printed form is inconsistent."""
        return tuple(e.id for e in self.entries if e.status == INCONSISTENT)

    @property
    def counts(self) -> dict[str, int]:
        """The number of inconsistent equations of each kind (every kind of :data:`KINDS`)."""
        return {kind: sum(e.kind == kind for e in self.entries) for kind in KINDS}

    def groups(self) -> tuple[tuple[str, tuple[AuditEntry, ...]], ...]:
        """The findings grouped by root, in the paper's order: ``(root, (root entry, the entries
        that follow or repeat it...))``.

        Returns
        -------
        tuple of (str, tuple of AuditEntry)
            Per root equation, the entries it accounts for (the root's entry first).
        """
        roots = [e.id for e in self.entries if e.status == INCONSISTENT and e.root == e.id]
        return tuple((r, tuple(sorted((e for e in self.entries if e.root == r),
                                      key=lambda e: (e.id != r, int(e.id)))))
                     for r in roots)

    def headline(self) -> str:
        """One line: how many equations, how many inconsistent, the counts by kind.

        Returns
        -------
        str
        """
        c = self.counts
        return (f"{len(self.entries)} equations audited, {len(self.inconsistent)} inconsistent as "
                f"printed: {c[MISTAKE]} independent mistakes, {c[FOLLOWS]} follow from an earlier "
                f"printed mistake, {c[REPEATS]} repeat one, {c[NOTATION]} notation, "
                f"{c[COSMETIC]} cosmetic")

    def findings_markdown(self) -> str:
        """The findings as a Markdown table grouped by root mistake (the README's table).

        Returns
        -------
        str
            The table, one row per inconsistent equation.
        """
        lines = ["| root | eq. | kind | finding | consequence for the controller or the bound |",
                 "|---|---|---|---|---|"]
        for root, entries in self.groups():
            for e in entries:
                consequence = e.consequence if e.id == root else f"as ({root})"
                lines.append(f"| ({root}) | ({e.id}) | {e.kind} | {_md(e.note)} | "
                             f"{_md(consequence)} |")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        """The JSON payload of ``rbfanalysis audit``.

        Returns
        -------
        dict
            ``equations`` (each :meth:`AuditEntry.to_dict`), ``counts`` by kind, ``summary``.
        """
        return {"equations": [e.to_dict() for e in self.entries], "counts": self.counts,
                "summary": self.headline()}

    def __repr__(self) -> str:
        return (f"AuditResult({len(self.entries)} equations, "
                f"{len(self.inconsistent)} inconsistent)")


def _md(text: str) -> str:
    """Text for a Markdown table cell (a bare | would end the cell)."""
    return text.replace("|", "\\|")


def _is_zero(expr) -> bool:
    if isinstance(expr, sp.MatrixBase):
        return all(_is_zero(x) for x in expr)
    return sp.simplify(expr) == 0


def _simplify(expr):
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda x: sp.simplify(sp.expand(x)))
    return sp.simplify(sp.expand(expr))


def _entry(eq_id, printed, derived, note_ok, note_bad) -> AuditEntry:
    # sign() would be rewritten as Piecewise by simplify: keep such differences as they are
    diff = printed - derived
    if diff.has(sp.sign):
        diff = sp.expand(diff)
        ok = _is_zero(diff)
    else:
        diff = _simplify(diff)  # already simplified: zero shows as zero
        ok = all(x == 0 for x in diff) if isinstance(diff, sp.MatrixBase) else diff == 0
    return AuditEntry(eq_id, printed, derived, diff, CONSISTENT if ok else INCONSISTENT,
                      note_ok if ok else note_bad)


# --- the printed equations -------------------------------------------------------------------

_O1, _O2, _O3, _O4, _O5, _O6 = Omega
_J = model.kinematic_matrix(psi)
_L = kin.tanh_term()


def _printed_regressor(next_velocity):
    nv = sp.Matrix(next_velocity)
    return sp.Matrix([[nv[0], 0, -omega**2, v, 0, 0],
                      [0, nv[1], 0, 0, v * omega, omega]])


def _printed_eta():
    return sp.Matrix([[0, 0, -omega**2, v, 0, 0], [0, 0, 0, 0, v * omega, omega]]) * Omega_vec


def _printed_sigma():
    return vel_c_next + K_vel * (vel_c - vel)


@lru_cache(maxsize=None)
def printed_equations() -> dict[str, sp.Basic]:
    """The printed right-hand sides (or conditions), keyed by equation number.

    Returns
    -------
    dict of str to sympy expression
        The equations as the paper prints them (transcribed), e.g. ``"9"``.
    """
    t1, t2, t3, t4, t5, t6 = theta
    M = 3
    ch = lyap.channel_symbols(M)
    k, Om, e, u = ch.k, ch.Omega, ch.e, ch.u
    xi_sq = (ch.xi.T * ch.xi)[0, 0]
    rho = u**2 / Om**2  # (41), printed "xi^T w~ Omega^-2 w~^T xi"
    w_tilde_next = ch.w_tilde - eta * e * ch.xi  # (43) as printed: e(k), xi(S(k))
    q = 1 - k**2  # q of (44) as (45)-(48) use it (q e^2 >= ..., sqrt(1 / (q - eta^2)))
    norm_IK2 = 1 - sp.Min(k_x, k_y)**2  # ||I - K_xy^2||_2 for diagonal K_xy
    L_printed = sp.Matrix([l_x, l_y])
    H = kin.H_matrix()
    S = sp.Matrix(sp.symbols("S_1:3", real=True))
    c = sp.Matrix(sp.symbols("c_1:3", real=True))
    xi_S = sp.Matrix(sp.symbols("xi_1:3", positive=True))
    s_v = sp.Symbol("s_v", real=True)
    e_next_v = e_next_vec[0]
    G = dyn.control_law()[0]  # (15) as derived: (27)-(33) are audited for their algebra
    return {
        "4": T0 * _J * vel + sp.Matrix([r_x, r_y]) + sp.Matrix([delta_rx, delta_ry]),
        "5": sp.Matrix([_O3 / _O1 * omega**2 + _O4 / _O1 * v + v_ref / _O1 + delta_v,
                        -_O5 / _O2 * v * omega + _O6 / _O2 * omega + omega_ref / _O2
                        + delta_omega]),
        "6": sp.Matrix([t3 / t1 * T0, 1 - t4 / t1 * T0, T0 / t1,
                        -t5 / t2 * T0, 1 - t6 / t2 * T0, T0 / t2]),
        "7": sp.Matrix([[sp.cos(psi) / T0, sp.sin(psi) / T0],
                        [-sp.sin(psi) / (a * T0), sp.cos(psi) / (a * T0)]])
        * (sp.Matrix([r_xref_next, r_yref_next]) + _L - sp.Matrix([r_x, r_y])),
        "8": -_L,
        "9": _L,
        "10": _printed_regressor(vel_next) * Omega_vec,
        "12": D_mat * vel_next + _printed_eta(),
        "13": _printed_eta(),
        "14": G * Omega_vec,
        "15": _printed_regressor(_printed_sigma()),
        "16": _printed_sigma(),
        "17": D_mat * dyn.sigma() + dyn.inverse_dynamics()[2],
        "18": dyn.control_law()[1] + dyn.v_N,
        "20": sp.exp(((S - c).T * (S - c))[0, 0] / (2 * Gamma**2)),
        "21": dyn.w_xi,
        "26": -eta * e_next_v * s_v * xi_S,
        "27": G * Omega_vec + G * Omega_tilde_vec,
        "28": D_mat * dyn.sigma() + G * Omega_tilde_vec + dyn.inverse_dynamics()[2]
        + dyn.v_N,
        "29": D_mat * vel_next + dyn.inverse_dynamics()[2] + delta_vel,
        "31": D_mat * (vel_next - dyn.sigma()) - (G * Omega_tilde_vec - dyn.delta_29),
        "33": (-D_mat * (e_next_vec + K_vel * e_vec) - (G * Omega_tilde_vec - dyn.delta_29)).subs(
            {v: v_c - e_v, omega: omega_c - e_omega}),
        "34": dyn.wstar_xi,  # w~^T xi + w^T xi
        "35": dyn.control_law()[0] * Omega_tilde_vec + dyn.delta_29,
        "36": -K_vel * e_vec - D_mat.inv() * (dyn.wstar_xi - dyn.w_xi),
        "37": -k * e - u / Om,
        "38": e**2 + (ch.w_tilde.T * ch.w_tilde)[0, 0],
        "40": k**2 * e**2 + 2 * e * k * u / Om + rho,
        "41": rho,
        "42": sp.diag(k_v**2 - 1, k_w**2 - 1),
        "43": w_tilde_next,
        "44": -q * e**2 + 2 * e * k * u / Om + rho - 2 * eta * e * u + eta**2 * e**2 * xi_sq,
        "45": q * e**2 - (2 * e * k * u / Om + rho - 2 * eta * e * u + eta**2 * e**2 * xi_sq),
        "46": k / Om,
        "47": q * lyap._abs_e**2 - lyap.u_bar**2 / Om**2
        - eta**2 * lyap.norm_xi_sq * lyap._abs_e**2,
        "48": sp.sqrt(lyap.u_bar / (q - eta**2)) / Om,
        "49": -_L + H * e_vec,
        "50": -K_xy * h_vec + H * e_vec,
        "51": (h_vec.T * h_vec)[0, 0] / 2,
        "52": (e_vec.T * H.T * H * e_vec - 2 * e_vec.T * H.T * K_xy * h_vec
               + h_vec.T * K_xy.T * K_xy * h_vec
               - h_vec.T * h_vec)[0, 0],
        "53": norm_IK2 * kin.norm_h**2 - kin.norm_H**2 * kin.norm_e**2
        - 2 * kin.norm_H * kin.norm_K * kin.norm_e * kin.norm_h,
        "54": ((1 - kin.norm_K) * kin.norm_H * kin.norm_e / norm_IK2).subs(kin.norm_facts()),
        "55": L_printed,
        "56": (e_vec.T * H.T * H * e_vec - 2 * e_vec.T * H.T * L_printed + L_printed.T * L_printed
               - h_vec.T * h_vec)[0, 0],
        "57": kin.norm_h**2 - (kin.norm_e**2 * kin.norm_H**2 + 2 * kin.norm_e * kin.norm_H
                               * kin.norm_L + kin.norm_L**2),
        "58": kin.norm_e * kin.norm_H + kin.norm_L,
    }


# --- the derived forms -----------------------------------------------------------------------

#: e(k+1) of one channel, the error that step (d) measures and the simulator's update uses.
E_NEXT = sp.Symbol("e(k+1)", real=True)


def _q_as_used() -> sp.Matrix:
    """Q of (42) as (44) uses it, ``Delta V = -q e^2 + ...``: minus the e^2 coefficient of the
    derived Delta V without NN error and learning (w~ = 0, eta = 0), per channel."""
    ch = lyap.channel_symbols(3)
    dV = lyap.lyapunov_difference_velocity(3).subs({w: 0 for w in ch.w_tilde}).subs(eta, 0)
    q = -sp.expand(dV).coeff(ch.e, 2)
    return sp.diag(q.subs(ch.k, k_v), q.subs(ch.k, k_w))


def _derived_equations() -> dict[str, sp.Basic]:
    M = 3
    ch = lyap.channel_symbols(M)
    Om, u = ch.Omega, ch.u
    step = model.discrete_model().rhs
    ratios = model.omega_ratios()
    Y, D, eta_vec = dyn.inverse_dynamics()
    G, v_d = dyn.control_law()
    # (29): what the true plant gives for v_ref, solved from (5) with disturbances
    plant = model.discrete_dynamics_in_omega()
    sol_29 = sp.solve([sp.Eq(l, r) for l, r in zip(plant.lhs, plant.rhs)], [v_ref, omega_ref],
                      dict=True)[0]
    # (31), (33): solve the closed loop (28) = (29) for v_N, with the lumped delta_29
    law_28 = D_mat * dyn.sigma() + G * Omega_tilde_vec + eta_vec + dyn.v_N
    model_29 = D_mat * vel_next + eta_vec + dyn.delta_29
    sol_vN = sp.solve(list(law_28 - model_29), list(dyn.v_N), dict=True)[0]
    vN_31 = sp.Matrix([sol_vN[dyn.v_N[0]], sol_vN[dyn.v_N[1]]])
    vN_33 = vN_31.subs({v_next: v_c_next - e_next_vec[0], omega_next: omega_c_next - e_next_vec[1]})
    vN_33 = vN_33.subs({v: v_c - e_v, omega: omega_c - e_omega})
    # (35): ideal compensation in terms of delta_29 = -D T0 delta
    ideal = dyn.ideal_compensation()
    ideal_29 = ideal.subs({delta_v: -dyn.delta_29[0] / (_O1 * T0),
                           delta_omega: -dyn.delta_29[1] / (_O2 * T0)})
    e37 = lyap.velocity_error_step(ch)
    dV = lyap.lyapunov_difference_velocity(M)
    # the update the simulator runs (step (d)-(e)): w(k+1) = w(k) + eta e(k+1) xi(S(k)) with
    # sign(dv/dv_N) = +1, i.e. w~(k+1) = w~(k) - eta e(k+1) xi(S(k)) for w~ = w* - w
    w_tilde_next = ch.w_tilde - eta * E_NEXT * ch.xi
    S = sp.Matrix(sp.symbols("S_1:3", real=True))
    c = sp.Matrix(sp.symbols("c_1:3", real=True))
    dw_v, _ = lyap.weight_gradient_update(2)
    facts = kin.norm_facts()
    A_50, B_50 = kin.linearized_position_loop(1)
    return {
        "4": sp.Matrix(step[:2]),
        "5": model.discrete_dynamics_in_omega().rhs,
        "6": sp.Matrix([ratios[n] for n in ("Omega_3/Omega_1", "Omega_4/Omega_1", "1/Omega_1",
                                              "Omega_5/Omega_2", "Omega_6/Omega_2",
                                              "1/Omega_2")]),
        "7": kin.kinematic_control_law(1),
        "8": kin.position_error_loop(1, perfect_tracking=True),
        "9": kin.position_error_loop(1, perfect_tracking=True),
        "10": Y * Omega_vec,
        "12": D * vel_next + eta_vec,
        "13": eta_vec,
        "14": v_d,
        "15": G,
        "16": dyn.sigma(),
        "17": v_d,
        "18": v_d + dyn.v_N,
        "20": lyap.gaussian(S, c),
        "21": dyn.v_N.subs({dyn.v_N[0]: dyn.w_xi[0], dyn.v_N[1]: dyn.w_xi[1]}),
        "26": dw_v,
        "27": G * (Omega_vec + Omega_tilde_vec),
        "28": G * (Omega_vec + Omega_tilde_vec) + dyn.v_N,
        "29": sp.Matrix([sol_29[v_ref], sol_29[omega_ref]]),
        "31": vN_31,
        "33": vN_33,
        "34": dyn.w_xi,
        "35": ideal_29.subs({v: v_c - e_v, omega: omega_c - e_omega}),
        "36": dyn.closed_loop_velocity_error().rhs,
        "37": e37,
        "38": lyap.lyapunov_velocity(ch),
        "40": sp.expand(e37**2),
        "41": u**2 / Om**2,
        "42": _q_as_used(),
        "43": w_tilde_next,
        "44": dV,
        "45": -dV,
        "46": sp.Symbol("no eta > 0: cancellation needs eta = -k/Omega_i"),
        "47": lyap.velocity_sufficient_condition(M),
        "48": lyap.velocity_ball_radius(M).subs(lyap.norm_xi_sq, M),
        "49": kin.position_error_loop(1),
        "50": A_50 * h_vec + B_50 * e_vec,
        "51": kin.lyapunov_position(),
        "52": kin.lyapunov_difference_position(),
        "53": kin.sufficient_condition_small().subs(kin.lambda_min, facts[kin.lambda_min]),
        "54": kin.ultimate_bound_small().subs(facts),
        "55": kin.saturated_tanh_term(),
        # the printed (56) is written for positive errors (L = (l_x, l_y)); compare like with like
        "56": kin.lyapunov_difference_saturated().subs({sp.sign(rt_x): 1, sp.sign(rt_y): 1}),
        "57": kin.sufficient_condition_large(),
        "58": kin.ultimate_bound_large(),
    }


_NOTES: dict[str, tuple[str, str]] = {
    "4": ("", "the slip terms of (1) enter the Euler step as T0*delta_rx, T0*delta_ry; printed "
              "without T0 (consistent only if delta is redefined as a per-sample displacement)"),
    "5": ("", "delta_v, delta_omega of (2) enter the Euler step as T0*delta; the Omega part agrees "
              "with (2) for Omega = (th1/T0, th2/T0, th3, th1/T0-th4, th5, th2/T0-th6)"),
    "6": ("", "Omega_5/Omega_2 = +theta5*T0/theta2: with the '-Omega_5/Omega_2' of (5) the printed "
              "sign flips the v*omega term of (2); the other ratios are right"),
    "7": ("the inverse of (4) for the target r_ref(k+1) + L(r~(k)); det J = a", ""),
    "8": ("r~(k+1) = -L(r~(k)) under perfect velocity tracking; contraction for k_x, k_y < 1 "
          "(k/l < 1 is not needed: |l tanh(k x/l)| <= k|x|)", ""),
    "9": ("", "sign: (7) gives r~(k+1) = -L(r~(k)) as in (8); the printed +L holds for the law "
              "with -L in (7)"),
    "10": ("", "from (5) with Omega of (6): v_ref = O1 v(k+1) - O3 w^2 - O4 v, w_ref = O2 w(k+1) "
               "+ O5 v w - O6 w; the O4 and O6 columns carry -v and -omega"),
    "12": ("", "same regressor signs as (10): eta = [-O3 w^2 - O4 v, O5 v w - O6 w] (the printed "
               "second row also lacks one zero)"),
    "13": ("", "eta = [-O3 w^2 - O4 v, O5 v w - O6 w]"),
    "14": ("v_d = G Omega holds with the corrected G of (15)", ""),
    "15": ("", "sigma is right; G needs -v and -omega in the O4 and O6 columns, as in (10)"),
    "16": ("sigma = v^c(k+1) + K(v^c(k) - v(k)); v^c(k+1) must be predicted (causality)", ""),
    "17": ("v_d = D sigma + eta holds with the corrected eta of (13)", ""),
    "18": ("definition of the complete law", ""),
    "20": ("", "the Gaussian needs exp(-||S - c||^2 / (2 Gamma^2)); the printed exponent is "
               "positive, so xi is not bounded by 1 as (47)-(48) assume"),
    "21": ("v_N = w^T xi", ""),
    "26": ("", "the gradient of J through e = v^c - v (de/dv = -1) gives Delta w = +eta e "
               "sign(dv/dv_N) xi; for the centres Delta c_i = +eta sum(e s w_i) xi_i (S - c_i) "
               "/ Gamma^2 (a vector, not the scalar ||S - c_i||)"),
    "27": ("with Omega_tilde = Omega_nominal - Omega (the printed hat read as tilde)", ""),
    "28": ("the complete law (18) on the nominal model, written with the true Omega", ""),
    "29": ("", "from (5): v_ref = D v(k+1) + eta - D T0 delta; the printed +delta holds only for a "
               "lumped delta_29 = -D T0 delta (used from (31) on)"),
    "31": ("algebra of (28) = (29) with delta_29", ""),
    "33": ("with v(k+1) - sigma = -(e(k+1) + K e(k))", ""),
    "34": ("", "with v_N = w^T xi (21) the right side is w^T xi; the printed w~^T xi + w^T xi = "
               "w*^T xi, and the line before writes v_N = -w^T xi - w~^T xi, against (21)"),
    "35": ("", "the ideal compensation is w*^T xi = delta_29 - G Omega_tilde (sign of G "
               "Omega_tilde)"),
    "36": ("", "sign: e(k+1) = -K e(k) + D^-1 w~^T xi with w~ = w* - w"),
    "37": ("", "sign: e(k+1) = -k e(k) + Omega_i^-1 w~^T xi per channel"),
    "38": ("Lyapunov candidate", ""),
    "40": ("", "with the corrected (37) the cross term is -2 e k Omega^-1 w~^T xi"),
    "41": ("rho = (w~^T xi)^2 / Omega_i^2 (the printed 'Omega_1^-2' read as Omega_1^(-2))", ""),
    "42": ("Q = I - K^T K > 0 for k < 1, as (44)-(48) use it",
           "(44)-(48) use q = 1 - k^2 > 0 (-q e^2 in (44), q e^2 >= ... in (45) and (47), "
           "sqrt(1 / (q - eta^2)) in (48)), i.e. Q = I - K^T K; the printed K^T K - I < 0 has the "
           "opposite sign"),
    "43": ("(43) is the update the simulator runs",
           "the algorithm (d)-(e) and the simulator update with e(k+1): w~(k+1) = w~(k) - eta "
           "e(k+1) xi(S(k)); the printed e(k) makes it a different law (its sign is the "
           "gradient's, not the printed (26)'s)"),
    "44": ("", "with q = 1 - k^2 the e^2 term is right; the k cross term has the sign of the "
               "printed (37): along the corrected (37), Delta V = -(1-k^2) e^2 - 2(k/Omega + eta) "
               "e w~^T xi + rho + eta^2 ||xi||^2 e^2"),
    "45": ("", "the k cross term enters with the sign of the printed (37), as in (44)"),
    "46": ("", "along the corrected (37) the cross terms of (44) are -2(k/Omega + eta) e w~^T xi: "
               "no eta > 0 cancels them (that needs eta = -k/Omega); the printed eta = k/Omega "
               "cancels them along the printed (37), or with the printed sign of (26)"),
    "47": ("", "the cross term does not cancel: (1-k^2-eta^2||xi||^2) e^2 - 2(k/Omega+eta)|e| "
               "ubar - ubar^2/Omega^2 > 0"),
    "48": ("", "radius ubar (k/O + eta + sqrt((k/O+eta)^2 + (1-k^2-eta^2 M)/O^2)) / (1-k^2-eta^2 "
               "M) with ubar >= |w~^T xi| and ||xi||^2 <= M; even from the printed (47) the radius "
               "is ubar / (O sqrt(q - eta^2 M)): the printed one has the square root of a sum of "
               "|w~_i|, and eta^2 for eta^2 ||xi||^2"),
    "49": ("r~(k+1) = -L(r~) + H e, H = T0 J(psi)", ""),
    "50": ("linearization of (49) at r~ = 0 (the printed h read as h~)", ""),
    "51": ("Lyapunov candidate V = h~^T h~ / 2", ""),
    "52": ("", "for V = h~^T h~ / 2 of (51) the difference is half the printed one (the printed "
               "form is the difference of h~^T h~); the sign argument is unaffected"),
    "53": ("", "the quadratic form needs lambda_min(I - K^2) = 1 - max(k_x,k_y)^2, not "
               "||I - K^2|| = 1 - min(k_x,k_y)^2 (equal only for k_x = k_y)"),
    "54": ("", "positive root of (53): ||H|| ||e|| (||K|| + sqrt(||K||^2 + lambda_min)) / "
               "lambda_min = ||H|| ||e|| / (1 - max(k_x,k_y)); the printed root has the sign of "
               "the linear term and the discriminant wrong, and its bound is too small by "
               "(1-k)/(1+k)"),
    "55": ("", "for large errors L -> (l_x sign r~_x, l_y sign r~_y); the printed (l_x, l_y) "
               "holds for positive errors only (the norm, used in (57)-(58), is the same)"),
    "56": ("", "for V of (51) the difference is half the printed one, with L = l * sign(h~)"),
    "57": ("sufficient condition (||H|| ||e|| + ||L||)^2 <= ||h~||^2", ""),
    "58": ("ultimate bound ||h~|| <= ||H|| ||e|| + ||L|| (in fact reached after one step)", ""),
}


#: (kind, root) of each finding: where a mistake starts and how the other findings relate to it.
_KINDS: dict[str, tuple[str, str]] = {
    "4": (NOTATION, "4"), "5": (NOTATION, "5"), "29": (NOTATION, "29"),
    "6": (MISTAKE, "6"), "9": (MISTAKE, "9"), "10": (MISTAKE, "10"), "12": (REPEATS, "10"),
    "13": (REPEATS, "10"), "15": (REPEATS, "10"), "20": (MISTAKE, "20"), "26": (MISTAKE, "26"),
    "34": (MISTAKE, "34"), "35": (MISTAKE, "35"), "36": (MISTAKE, "36"), "37": (REPEATS, "36"),
    "40": (FOLLOWS, "36"), "44": (FOLLOWS, "36"), "45": (FOLLOWS, "36"), "46": (FOLLOWS, "36"),
    "47": (FOLLOWS, "36"), "42": (COSMETIC, "42"), "43": (MISTAKE, "43"), "48": (MISTAKE, "48"),
    "52": (COSMETIC, "52"), "53": (COSMETIC, "53"), "54": (MISTAKE, "54"),
    "55": (COSMETIC, "55"), "56": (COSMETIC, "56"),
}

_VELOCITY_PREMISE = ("along the corrected (37), with the update (43) as printed (e(k), the "
                     "gradient's sign); q = 1 - k^2 as in (45)-(48)")
_PREMISES: dict[str, str] = {
    "4": "delta_rx, delta_ry are the slip velocities of (1)",
    "5": "delta_v, delta_omega are the accelerations of (2)",
    "6": "with the structure of (5) as printed (-Omega_5/Omega_2 in front of v omega)",
    "7": "the target r_ref(k+1) + L(r~(k)) of (7) as printed",
    "8": "perfect velocity tracking, v = v^c (as the text states), and the law (7) as printed",
    "9": "perfect velocity tracking and the law (7) as printed",
    "10": "the nominal model (5) without disturbances, with the Omega of (6)",
    "12": "as (10)", "13": "as (10)",
    "14": "G as derived in (15)", "15": "v(k+1) = sigma(k) in the regressor of (10)",
    "17": "eta as derived in (13)",
    "20": "Gamma > 0; (47)-(48) need 0 < xi_i <= 1",
    "26": ("(26)'s e(k) read as the e(k+1) of step (d) (a transcription choice); "
           "sign(dv/dv_N) = +1, as dv(k+1)/dv_N(k) = 1/Omega_i > 0"),
    "27": "Omega_tilde = Omega_nominal - Omega (the printed hat read as tilde)",
    "28": "the law (18) on the nominal Omega + Omega_tilde",
    "29": "the plant (5) with the delta of (2)",
    "31": "the lumped delta_29 = -D T0 delta of (29)",
    "33": "e = v^c - v (32)",
    "34": "v_N = w^T xi (21) and w~ = w* - w",
    "35": "the ideal compensation makes e(k+1) = -K e(k); delta is the lumped delta_29",
    "36": "v_N = w^T xi (21), w*^T xi the ideal compensation (35), w~ = w* - w",
    "37": "as (36)",
    "40": "along the corrected (37)",
    "41": "the printed 'Omega_1^-2' read as Omega_1^(-2)",
    "42": "Q as (44)-(48) use it: Delta V = -q e^2 + ... with q > 0",
    "43": ("against the update the simulator runs, w(k+1) = w(k) + eta e(k+1) xi(S(k)): the "
           "gradient (23)-(25) applied at step (e) with the e(k+1) of step (d), "
           "sign(dv/dv_N) = +1"),
    "44": _VELOCITY_PREMISE, "45": _VELOCITY_PREMISE,
    "46": ("with the gradient update (23)-(25) as (43) writes it and the corrected (37); with the "
           "printed sign of (26) (w~(k+1) = w~(k) + eta e(k) xi) the printed eta = k/Omega does "
           "cancel the cross terms"),
    "47": _VELOCITY_PREMISE + "; |w~^T xi| <= ubar",
    "48": _VELOCITY_PREMISE + "; |w~^T xi| <= ubar, ||xi||^2 <= M (0 < xi_i <= 1)",
    "49": "v = v^c - e (32) and the law (7) as printed",
    "50": "the linearization L(h~) ~ K_xy h~ at h~ = 0 (the printed h read as h~)",
    "52": "along the linear loop (50), with V of (51)",
    "53": ("along (50); cosmetic for k_x = k_y, where ||I - K_xy^2|| = lambda_min(I - K_xy^2) "
           "(for k_x != k_y the printed condition is not sufficient)"),
    "54": "the positive root of (53) with lambda_min(I - K_xy^2); ||H|| = T0 max(1, a)",
    "55": "large errors of either sign",
    "56": "L of (55) for positive errors (sign(h~) = +1), with V of (51)",
    "57": "||L(h~)|| <= ||L||",
}

#: What each root finding changes for the controller or the bound.
_CONSEQUENCES: dict[str, str] = {
    "4": "none: delta is an unknown disturbance wherever it is used; with the delta of (1) the "
         "step carries T0 delta",
    "5": "none: as (4), for the delta of (2)",
    "29": "none: from (31) on delta is the lumped unknown delta_29 = -D T0 delta that the "
          "compensator learns",
    "6": "the identified Omega_5 would carry the wrong sign, and with it the v omega term of the "
         "nominal inverse dynamics (small for the Pioneer 2-DX, theta5 = -0.0038 s/m); the "
         "package uses Omega_5 = theta5",
    "9": "(7) as printed gives the pole -k (an alternating error), not the +k of (9): the same "
         "contraction, but one sample of command delay makes the printed loop unstable "
         "(z^2 - z + 1 + k) where the loop of (9) stays stable (z^2 - z + 1 - k)",
    "10": "the printed regressor does not invert (5): v_ref is off by 2 Omega_4 v (about 4.1 v "
          "for the Pioneer 2-DX) and omega_ref by 2 Omega_6 omega, so the nominal loop would not "
          "follow e(k+1) = -K e(k); the package uses the derived signs",
    "20": "as printed xi_i >= 1 grows without bound with ||S - c_i||; the bounds (47)-(48) "
          "assume 0 < xi_i <= 1; the package uses the negative exponent",
    "26": "as printed the update ascends J: run with update_sign=\"printed\" the error is not "
          "reduced and the weights grow; the centre update needs the vector xi_i (S - c_i) / "
          "Gamma^2",
    "34": "the analysis only: v_N is set against (21); the controller is unaffected",
    "35": "the analysis only: the compensator learns whatever the ideal compensation is; the "
          "sign of G Omega_tilde matters only for reading w*",
    "36": "the stability argument: with the corrected sign the cross terms of (44) are "
          "-2 (k/Omega + eta) e w~^T xi and no eta > 0 cancels them, so the rule eta = k/Omega of "
          "(46) (used by PAPER_GAINS) has no basis and the bound (47)-(48) must keep the cross "
          "term (the derived radius)",
    "42": "none once Q is read as I - K^T K; read literally, (45) and (47) could never hold and "
          "the root in (48) would be imaginary",
    "43": "(44)-(48), printed or corrected, analyse the e(k) law, not the update that the "
          "algorithm (d)-(e) and the simulator run: the ball (48) is not proven for the law "
          "that runs",
    "48": "the printed ball grows like the square root of the NN error and misses the factor M "
          "of ||xi||^2: for large errors it is too small (validate shows the simulation leaving "
          "it); the corrected radius keeps the cross term",
    "52": "none: the sign argument is the same for V and 2V",
    "53": "none for k_x = k_y; for k_x != k_y the condition needs lambda_min(I - K_xy^2) = "
          "1 - max(k_x, k_y)^2, which the derived (54) uses",
    "54": "the printed bound is too small by (1 - k)/(1 + k) (a third at k = 0.5); an "
          "alternating velocity error reaches the corrected ||H|| ||e|| / (1 - max(k_x, k_y))",
    "55": "none: (57)-(58) use only ||L||, the same for either sign",
    "56": "none: the condition (57) uses norms only",
}


def _classified(entry: AuditEntry) -> AuditEntry:
    """The entry with its premise and, when inconsistent, its kind, root and consequence."""
    premise = _PREMISES.get(entry.id, "")
    if entry.status == CONSISTENT:
        return replace(entry, premise=premise)
    kind, root = _KINDS.get(entry.id, (None, None))
    return replace(entry, kind=kind, root=root, premise=premise,
                   consequence=_CONSEQUENCES.get(root, "") if root else "")


@lru_cache(maxsize=None)
def audit() -> AuditResult:
    """Derive each audited equation, compare it with the printed one and classify the findings.

    Returns
    -------
    AuditResult
        One entry per equation with ``status`` ``"consistent"`` or ``"inconsistent"`` and, for
        the inconsistent ones, ``kind``, ``root`` and ``consequence``; every entry carries the
        ``premise`` its verdict rests on.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> result = rbf.audit()
    >>> result["9"].status, result["8"].status
    ('inconsistent', 'consistent')
    >>> result["37"].kind, result["37"].root, result["8"].kind
    ('repeats', '36', None)
    >>> result.counts["mistake"]
    11
    """
    printed = printed_equations()
    derived = _derived_equations()
    entries = []
    for eq_id, p_form in printed.items():
        ok_note, bad_note = _NOTES[eq_id]
        if eq_id == "46":
            entry = _entry_46(p_form, derived[eq_id], ok_note, bad_note)
        else:
            entry = _entry(eq_id, p_form, derived[eq_id], ok_note, bad_note)
        entries.append(_classified(entry))
    return AuditResult(tuple(entries))


def _entry_46(p_form, d_form, ok_note, bad_note) -> AuditEntry:
    """(46) is a choice of eta: the cross coefficient of the derived (44) at the printed eta."""
    diff = sp.simplify(lyap.cross_term_coefficient(3).subs(eta, p_form))
    solutions = lyap.eq46_solution(3)
    ok = diff == 0 and bool(solutions)
    return AuditEntry("46", sp.Eq(eta, p_form), solutions[0] if solutions else d_form, diff,
                      CONSISTENT if ok else INCONSISTENT, ok_note if ok else bad_note)


def audit_table_text(result: AuditResult) -> str:
    """The audit as a plain-text table for the terminal, with the counts by kind at the end.

    Parameters
    ----------
    result : AuditResult
        The result of :func:`rbfanalysis.audit`.

    Returns
    -------
    str
    """
    lines = [f"{'eq':>4}  {'status':<12}  {'kind':<8}  {'root':>4}  note",
             f"{'-' * 4}  {'-' * 12}  {'-' * 8}  {'-' * 4}  {'-' * 60}"]
    for e in result.entries:
        lines.append(f"{e.id:>4}  {e.status:<12}  {e.kind or '':<8}  {e.root or '':>4}  {e.note}")
    lines += ["", result.headline() + ".", "Inconsistent, by root: " + "; ".join(
        f"({root}) " + " ".join(e.id for e in group) for root, group in result.groups())]
    return "\n".join(lines)


def audit_table_markdown(result: AuditResult) -> str:
    """The audit as a Markdown table (with the printed and derived forms in LaTeX).

    Parameters
    ----------
    result : AuditResult
        The result of :func:`rbfanalysis.audit`.

    Returns
    -------
    str
    """
    lines = ["| eq. | status | kind | root | printed | derived | note | premise |",
             "|---|---|---|---|---|---|---|---|"]
    for e in result.entries:
        root = f"({e.root})" if e.root else ""
        lines.append(f"| ({e.id}) | {e.status} | {e.kind or ''} | {root} | ${latex(e.printed)}$ "
                     f"| ${latex(e.derived)}$ | {_md(e.note)} | {_md(e.premise)} |")
    return "\n".join(lines) + "\n"
