"""The certificate's proof for the loop that runs: for each command delay d from 0 to the spec's
``delay_steps``, an invariant ellipsoid of the comparison system of :mod:`.lpv` (the exact error
equations of :mod:`rbfanalysis.symbolic.delayed`, eqs. (4)-(7), (14)-(17), (32) with the delay)
found by the SDP of :mod:`.lmi` on cells of the parameter set and verified in exact rational
arithmetic, and the least fixed point of its bounds with the premise they imply.

What a proof covers: every run of the Euler model (4)-(5) with constant true parameters in the
spec's uncertainty set (payload range and relative error of each theta_i), viscous and Coulomb
friction up to the spec's, body-frame slip ``(-ratio v + random, random)`` within the spec's bounds,
position noise of any sequence within ``noise_bound`` standard deviations per axis, any
compensator output within the projection's ``W sqrt(M)`` (any learning, any switch-on time), a
constant command delay of d samples, a reference in the spec's class, and a start in the
invariant ellipsoid (the state of a run whose past tracked the reference exactly lies at its
centre). Its conclusion: ``||r_ref - r|| <= R`` and ``|v_c - v| <= E_v``, ``|w_c - w| <= E_w`` at
every sample, the premise (turn rate, speed, tanh arguments, no saturation) included. It does
not cover: a time-varying delay, noise on the heading or the velocities, the continuous-time
plant (the Euler model is the one proven), starts outside the ellipsoid.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .._files import write_atomic
from .._version import __version__, source_hash
from ..simulation.compiled import cache_root
from . import lmi, lpv
from .premise import Premise, command_peaks, input_bounds, premise

__all__ = ["MAX_CELLS", "SHARES", "DelayProof", "prove_delay", "prove", "proof_conditions"]

MAX_CELLS = 4
"""Cells of the parameter set tried per delay before a proof is given up."""
SHARES = (0.35, 0.6)
"""The contractions tried per cell: ``lambda = rho^2 + share (1 - rho^2)``, ``rho`` the largest
spectral radius of the cell's vertex systems. The SDP's constraints do not depend on the output
whose peak it minimises, so a contraction infeasible for the first output is not tried for the
others."""
_MAX_ITERATIONS = 200
_R_DIVERGED = 10.0


@dataclass(frozen=True)
class DelayProof:
    """The proof for one command delay.

    Attributes
    ----------
    delay : int
        Command delay, samples.
    proven : bool
        True when every cell's ellipsoid was verified exactly and the fixed point exists with its
        premise inside the rotation set the LMIs assumed.
    position_bound : float
        ``R``, m (inf when not proven).
    velocity_bound : tuple of 2 float
        ``E_v``, ``E_w``, m/s and rad/s (inf when not proven).
    premise : Premise or None
        What the covered runs stay within (at the fixed point).
    rotation_bound : float
        ``Phi``: the largest turn per sample the LMIs cover, rad.
    cells, vertices : int
        Cells of the parameter set and vertex conditions per cell.
    method : str
        How it was shown (for the JSON's ``method``).
    seconds : float
        Time of the solves and the exact checks.
    note : str
        Why a proof failed (empty when proven).
    """

    delay: int
    proven: bool
    position_bound: float
    velocity_bound: tuple[float, float]
    premise: Premise | None
    rotation_bound: float
    cells: int
    vertices: int
    method: str
    seconds: float
    note: str = ""

    def to_dict(self) -> dict:
        """JSON-ready.

        Returns
        -------
        dict
            The attributes (the premise as a dict).
        """
        pm = self.premise
        return {"delay": self.delay, "proven": self.proven,
                "position_bound": self.position_bound,
                "velocity_bound": list(self.velocity_bound),
                "premise": None if pm is None else {
                    "R": pm.R, "R_next": pm.R_next, "E": list(pm.E), "V": pm.V, "W": pm.W,
                    "Z": pm.Z},
                "rotation_bound": self.rotation_bound, "cells": self.cells,
                "vertices": self.vertices, "method": self.method, "seconds": self.seconds,
                "note": self.note}


def _pow2(x: float) -> float:
    return 2.0 ** round(math.log2(max(x, 1e-12)))


def _outputs(d: int) -> dict:
    lay = lpv.state_layout(d)
    eye = np.eye(lay.n)
    return {"R": eye[[lay.zeta(0, 0), lay.zeta(0, 1)]], "e_v": eye[[lay.e(0, 0)]],
            "e_w": eye[[lay.e(0, 1)]]}


def _state_scale(spec, d: int) -> np.ndarray:
    lay = lpv.state_layout(d)
    sx = np.ones(lay.n)
    noise = _pow2(max(math.sqrt(2) * spec.noise_max, 1e-4))
    for j in range(d + 1):
        for i in range(2):
            sx[lay.zeta(j, i)] = _pow2(spec.position_bound_target / 2)
            sx[lay.e(j, i)] = _pow2((0.05, 0.2)[i])
            sx[lay.noise(j, i)] = noise
    return sx


def _cell_ellipsoids(spec, gains, settings, d, cell, Phi, u_nom, sx, out):
    """Verified ellipsoids of one cell: one per output's objective (each is invariant, so each
    gives a valid bound on every output; the smallest is used), with two contractions tried
    for each. Returns ``(ellipsoids, vertex conditions)``; no ellipsoid when none verifies."""
    systems = lpv.vertex_systems(spec, gains, settings.tanh_sign, d, cell, Phi)
    rho = max(float(np.max(np.abs(np.linalg.eigvals(A)))) for A, _ in systems)
    if rho >= 1:
        return [], len(systems)
    exact = None
    u_pow = np.array([_pow2(x) for x in u_nom])
    scale = {"R": spec.position_bound_target, "e_v": 0.05, "e_w": 0.2}
    found = []
    solved = set()
    for target in out:
        weights = {k: (1.0 if k == target else 1e-3) / scale[k] ** 2 for k in out}
        best = None
        for share in SHARES:
            if solved and share not in solved:
                continue  # infeasible for the first target: the constraints are the same
            lam = rho ** 2 + share * (1 - rho ** 2)
            sol = lmi.solve_cell(systems, out, sx, u_pow, lam, weights, eps=1e-6)
            if sol is None:
                continue
            solved.add(share)
            if exact is None:
                exact = lpv.vertex_systems(spec, gains, settings.tanh_sign, d, cell, Phi,
                                           num=lpv.exact)
            P, mu, t = sol
            ok, lam_q, mu_q, t_q, pivot = lmi.exact_check(exact, out, sx, u_pow, P, lam, mu, t)
            if not ok:
                continue
            ell = lmi.EllipsoidCertificate(P, lam_q, mu_q, t_q, sx, u_pow, True, pivot, 0.0)
            if best is None or ell.peak(target, u_nom) < best.peak(target, u_nom):
                best = ell
        if best is not None:
            found.append(best)
        if not solved:
            break  # no contraction gave a solution: none will for the other outputs
    return found, len(systems)


def _fixed_point(spec, gains, settings, d, ells):
    """The least ``(R, E)`` with ``(R, E) >=`` the ellipsoids' peaks for the inputs their
    premise allows, by iteration from 0 (the map is increasing)."""
    W_nn = settings.weight_bound
    R, E = 0.0, (0.0, 0.0)
    for _ in range(_MAX_ITERATIONS):
        pm = premise(spec, gains, settings.tanh_sign, R, E)
        R_new, Ev, Ew = 0.0, 0.0, 0.0
        for cell, found in ells:
            u = input_bounds(spec, gains, settings.tanh_sign, W_nn, pm, cell, d)
            R_new = max(R_new, min(ell.peak("R", u) for ell in found))
            Ev = max(Ev, min(ell.peak("e_v", u) for ell in found))
            Ew = max(Ew, min(ell.peak("e_w", u) for ell in found))
        if not math.isfinite(R_new) or R_new > _R_DIVERGED:
            return None
        done = (abs(R_new - R) <= 1e-12 + 1e-10 * R and abs(Ev - E[0]) <= 1e-12 + 1e-10 * E[0]
                and abs(Ew - E[1]) <= 1e-12 + 1e-10 * E[1])
        R, E = R_new, (Ev, Ew)
        if done:
            # a relative safety factor for the double-precision arithmetic of the bounds
            f = 1 + 1e-9
            R, E = R * f, (E[0] * f, E[1] * f)
            return R, E, premise(spec, gains, settings.tanh_sign, R, E)
    return None


def prove_delay(spec, gains, settings, d: int, max_cells: int = MAX_CELLS) -> DelayProof:
    """The proof of the module docstring for one delay.

    Parameters
    ----------
    spec : DesignSpec
    gains : Gains
    settings : ControllerSettings
        The tanh sign and the weight bound W.
    d : int
        Command delay, samples (>= 0).
    max_cells : int
        Cells tried before giving up (>= 1).

    Returns
    -------
    DelayProof
        ``proven`` False (with ``note``) when no proof was found; never raises for a failed
        proof.
    """
    t0 = time.time()
    sets = lpv.channel_sets(spec)
    out = _outputs(d)
    sx = _state_scale(spec, d)
    # the rotation set from a first guess of the premise, widened until the premise fits in it
    guess = premise(spec, gains, settings.tanh_sign, spec.position_bound_target, (0.1, 0.4))
    Phi = spec.robot.T0 * guess.W
    note = ""
    for _ in range(3):
        cells = [lpv.whole_cell(sets)]
        ells, tried, n_vert = [], 0, 0
        while cells and tried < max_cells:
            cell = cells.pop()
            tried += 1
            u_nom = input_bounds(spec, gains, settings.tanh_sign, settings.weight_bound,
                                     guess, cell, d)
            found, n_vert = _cell_ellipsoids(spec, gains, settings, d, cell, Phi, u_nom, sx,
                                             out)
            if not found:
                a, b = lpv.split(cell, cell.widest(sets))
                cells += [a, b]
            else:
                ells.append((cell, found))
        if cells:
            note = (f"no verified invariant ellipsoid within {max_cells} cells of the parameter "
                    "set (the SDP was infeasible or its rounded solution failed the exact check)")
            break
        fp = _fixed_point(spec, gains, settings, d, ells)
        if fp is None:
            note = "the bounds' fixed point does not exist (the remainders grow faster)"
            break
        R, E, pm = fp
        if spec.robot.T0 * pm.W <= Phi:
            method = (f"invariant ellipsoid, LMIs at {n_vert} vertices in {len(ells)} cell(s), "
                      "exact rational check (python-flint)")
            return DelayProof(d, True, R, E, pm, Phi, len(ells), n_vert, method,
                              time.time() - t0)
        Phi = spec.robot.T0 * pm.W * 1.05
        note = "the premise's turn rate exceeds the rotation set of the LMIs"
    return DelayProof(d, False, math.inf, (math.inf, math.inf), None, Phi, 0, 0,
                      "invariant ellipsoid (not found)", time.time() - t0, note)


def _key(spec, gains, settings, d: int) -> str:
    """What a stored proof belongs to: the package's version, its code (every source file:
    the premise's input bounds as much as the LMIs), the spec, the gains, the settings and the
    delay (their reprs hold every field, floats exactly)."""
    text = repr((__version__, source_hash(), spec, gains, settings, d, MAX_CELLS))
    return hashlib.sha256(text.encode()).hexdigest()


def _from_dict(data: dict) -> DelayProof:
    pm = data["premise"]
    premise = None if pm is None else Premise(pm["R"], pm["R_next"], tuple(pm["E"]),
                                                  pm["V"], pm["W"], pm["Z"])
    return DelayProof(int(data["delay"]), bool(data["proven"]), float(data["position_bound"]),
                      tuple(float(x) for x in data["velocity_bound"]), premise,
                      float(data["rotation_bound"]), int(data["cells"]),
                      int(data["vertices"]), str(data["method"]), float(data["seconds"]),
                      str(data["note"]))


def _cached(spec, gains, settings, d: int, cache_dir=None) -> DelayProof:
    """:func:`prove_delay`, kept as JSON under the cache directory (``proofs/KEY.json``); a
    stored proof is used only when its recorded key is this one (see :func:`_key`)."""
    key = _key(spec, gains, settings, d)
    path = cache_root(cache_dir) / "proofs" / f"{key}.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("key") == key:
            return _from_dict(data["proof"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    proof = prove_delay(spec, gains, settings, d)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"key": key, "proof": proof.to_dict()})
        write_atomic(path, lambda f: f.write(text))
    except OSError:
        pass  # a read-only cache costs time, not correctness
    return proof


def _not_attempted(d: int, failed: int) -> DelayProof:
    return DelayProof(d, False, math.inf, (math.inf, math.inf), None, 0.0, 0, 0,
                      "not attempted", 0.0,
                      f"not attempted: the proof of delay {failed} failed (every delay must hold)")


@lru_cache(maxsize=32)
def prove(spec, gains, settings) -> tuple[DelayProof, ...]:
    """:func:`prove_delay` for every delay from 0 to ``spec.delay_steps`` (cached per process
    and on disk, keyed by what the proof belongs to), in order; after the first delay whose
    proof fails the others are not attempted (the certificate needs every one).

    Parameters
    ----------
    spec : DesignSpec
    gains : Gains
    settings : ControllerSettings

    Returns
    -------
    tuple of DelayProof
        One per delay, in order (``method`` ``"not attempted"`` after a failure).
    """
    out = []
    for d in range(spec.delay_steps + 1):
        failed = next((p.delay for p in out if not p.proven), None)
        out.append(_cached(spec, gains, settings, d) if failed is None
                   else _not_attempted(d, failed))
    return tuple(out)


def proof_conditions(spec, gains, settings, proofs, check) -> list:
    """The certificate's conditions of the proofs: per delay, the invariant ellipsoid, the
    premise's turn rate inside the rotation set the LMIs assumed and the commands within the
    robot's limits; then the certified position bound against the target.

    Parameters
    ----------
    spec : DesignSpec
    gains : Gains
    settings : ControllerSettings
    proofs : tuple of DelayProof
    check : callable
        :meth:`rbfanalysis.design.certificate.Condition.check` (passed in: the certificate's
        module imports this one).

    Returns
    -------
    list of Condition
    """
    T0 = spec.robot.T0
    out = []
    for p in proofs:
        d = p.delay
        out.append(check(f"delay {d}: the error loop with its delay has an invariant ellipsoid "
                         "(stability and bounds proven, from t = 0)",
                         1.0 if p.proven else 0.0, "==", 1.0, "proven", method=p.method,
                         note=p.note))
        if not p.proven:
            continue
        pm = p.premise
        out.append(check(f"delay {d}: the premise's turn per sample T0 max|w| within the "
                         "LMIs' rotation set, rad", T0 * pm.W, "<=", p.rotation_bound,
                         "proven"))
        u = command_peaks(spec, gains, settings.tanh_sign, settings.weight_bound, pm)
        for i, (name, limit, unit) in enumerate((("v_ref", spec.robot.v_max, "m/s"),
                                                 ("w_ref", spec.robot.w_max, "rad/s"))):
            shown = u[i] < limit
            out.append(check(
                f"delay {d}: no saturation, |{name}| <= its limit ({unit}; the value is the "
                "proof's own bound on the command)", u[i], "<=", limit,
                "proven" if shown else "assumed",
                note="" if shown else (
                    "the proof's velocity bounds are too wide to show it; the bounds above "
                    "hold for the runs that do not saturate, and the Monte Carlo counts a "
                    "saturated run as a violation")))
    R = max((p.position_bound for p in proofs), default=math.inf)
    out.append(check("position bound of the loop with its delay (proven, every sample) <= "
                     "target, m", R, "<=", spec.position_bound_target, "proven",
                     method="the largest over the delays of the invariant ellipsoids' bounds"))
    return out
