"""Robustness of the linearized cascade: the spectral radius over an uncertainty set, stability
maps over two gains with the regions the Lyapunov conditions certify, and Floquet multipliers of
periodic references (the figure-eight).

Split from :mod:`rbfanalysis.linear` (same machinery: the symbolic one-step map of
:mod:`rbfanalysis.symbolic.loop`, lambdified and vectorised over samples, its fixed points found by
Newton's method) so that each module stays one concept: here the sweeps over many loops, there the
analyses of one loop. Conditions certified: the paper's printed ones (after (9) and (42):
``k < 1``, ``k/l < 1``) and the corrected derivation's (``k < 1`` and, for the velocity ball
(48), ``1 - k^2 - eta^2 M > 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .disturbances import Disturbances, Payload
from ._cascade import (
    STABILITY_TOL, evaluate, fixed_points, functions, is_stable, jacobians, loop_params,
    spectral_radius, structure,
)
from .linear import OperatingPoint
from .symbolic.loop import INPUT_NAMES
from .params import PAPER_GAINS, PIONEER_2DX, Gains, RobotParams
from .trajectories import Trajectory, circle, figure_eight

__all__ = ["UncertaintyResult", "StabilityMap", "FloquetResult", "uncertainty_sweep",
           "stability_map", "floquet"]



@dataclass(frozen=True, eq=False)
class UncertaintyResult:
    """Spectral radius over a payload range and a box of relative theta errors.

    Attributes
    ----------
    op : OperatingPoint
        The nominal operating point (its disturbances are replaced by the samples).
    payload : Payload
        The payload model whose ``mass`` is varied.
    masses : ndarray (n,)
        Payload mass of each sample, kg.
    param_errors : ndarray (n, 6)
        Relative theta error of each sample.
    spectral_radius : ndarray (n,)
        NaN where no fixed point was found.
    worst_index : int
    """

    op: OperatingPoint
    payload: Payload
    masses: np.ndarray
    param_errors: np.ndarray
    spectral_radius: np.ndarray
    worst_index: int

    @property
    def worst(self) -> dict:
        """The worst sample: spectral radius, mass, relative theta error, stable."""
        i = self.worst_index
        rho = float(self.spectral_radius[i])
        return {"spectral_radius": rho, "payload_mass": float(self.masses[i]),
                "param_error": self.param_errors[i].tolist(), "stable": is_stable(rho),
                "all_stable": bool(np.all(self.spectral_radius < 1 - STABILITY_TOL))}


def uncertainty_sweep(op: OperatingPoint, masses=(0.0, 3.0, 6.0, 9.0, 12.0),
                      rel_error: float | tuple = 0.1, n_random: int = 200, seed: int = 0,
                      payload: Payload | None = None) -> UncertaintyResult:
    """The spectral radius over payload masses x (vertices, centre and seeded random points of the
    box ``|param_error_i| <= rel_error_i``); worst case and where it occurs.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> res = rbf.uncertainty_sweep(rbf.OperatingPoint(), masses=(0.0, 6.0), n_random=10,
    ...                             rel_error=0.05)
    >>> res.masses.shape, res.worst["all_stable"]
    ((150,), True)
    """
    payload = payload if payload is not None else Payload()
    rel = np.broadcast_to(np.asarray(rel_error, dtype=float), (6,))
    if np.any(~np.isfinite(rel)) or np.any(rel < 0) or np.any(rel >= 1):
        raise ValueError(f"rel_error must be in [0, 1); got {rel_error!r}")
    masses = np.asarray(masses, dtype=float).ravel()
    if np.any(~np.isfinite(masses)) or np.any(masses < 0):
        raise ValueError(f"payload masses must be finite and >= 0; got {masses.tolist()}")
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6, indexing="ij")).reshape(6, -1).T
    rng = np.random.default_rng(seed)
    box = np.vstack([np.zeros((1, 6)), signs, rng.uniform(-1, 1, (n_random, 6))]) * rel
    mm = np.repeat(masses, box.shape[0])
    errs = np.tile(box, (masses.size, 1))
    from .disturbances import payload_theta
    base = np.array([payload_theta(op.robot.theta, replace(payload, mass=m)) for m in masses])
    theta = np.repeat(base, box.shape[0], axis=0) * (1.0 + errs)
    over = {f"theta{i + 1}": theta[:, i] for i in range(6)}
    params = loop_params(op.replace(disturbances=Disturbances()), **over)
    z, ok = fixed_points(op, params, mm.size)
    rho = spectral_radius(jacobians(op, z, params)[0])
    rho[~ok] = np.nan
    worst = int(np.nanargmax(np.where(np.isnan(rho), np.inf, rho)))
    return UncertaintyResult(op=op, payload=payload, masses=mm, param_errors=errs,
                             spectral_radius=rho, worst_index=worst)


@dataclass(frozen=True, eq=False)
class StabilityMap:
    """Spectral radius over a grid of two gains, with the Lyapunov-certified regions.

    Attributes
    ----------
    op : OperatingPoint
    x_name, y_name : str
        The gains on the axes (``k_x``, ``k_y``, ``k_v``, ``k_w``, ``l_x``, ``l_y``).
    x_values, y_values : ndarray
    coupled : bool
        If true, ``k_y`` follows ``k_x`` and ``k_w`` follows ``k_v`` (ratio of ``op.gains``).
    spectral_radius : ndarray (ny, nx)
        NaN where no fixed point was found.
    certified_paper : ndarray of bool (ny, nx)
        The printed conditions: ``k < 1`` and ``k / l < 1`` for the kinematic gains, ``k < 1``
        for the velocity gains (section 6, condition (42)).
    certified_derived : ndarray of bool (ny, nx)
        The corrected derivation: ``0 < k < 1`` for the kinematic gains
        (:func:`rbfanalysis.symbolic.ultimate_bound_small`), and ``1 - k^2 - eta^2 M > 0`` for the
        velocity gains (:func:`rbfanalysis.symbolic.velocity_ball_radius`, ``||xi||^2 <= M``).
    """

    op: OperatingPoint
    x_name: str
    y_name: str
    x_values: np.ndarray
    y_values: np.ndarray
    coupled: bool
    spectral_radius: np.ndarray
    certified_paper: np.ndarray
    certified_derived: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """``spectral_radius < 1`` per grid point."""
        with np.errstate(invalid="ignore"):
            return self.spectral_radius < 1 - STABILITY_TOL


_MAP_GAINS = ("k_x", "k_y", "k_v", "k_w", "l_x", "l_y")


def _gain_grid(op: OperatingPoint, names: dict, coupled: bool) -> dict:
    g = op.gains
    out = {k: np.full(next(iter(names.values())).shape, getattr(g, k)) for k in _MAP_GAINS}
    out.update(names)
    if coupled:
        if "k_x" in names and "k_y" not in names:
            out["k_y"] = names["k_x"] * g.k_y / g.k_x
        if "k_v" in names and "k_w" not in names:
            out["k_w"] = names["k_v"] * g.k_w / g.k_v
    return out


def _certified(grid: dict, gains: Gains, tanh_sign: int) -> tuple[np.ndarray, np.ndarray]:
    kin_ok_paper = np.ones(grid["k_x"].shape, bool)
    kin_ok_derived = np.ones(grid["k_x"].shape, bool)
    for k, l in (("k_x", "l_x"), ("k_y", "l_y")):
        kin_ok_paper &= (grid[k] < 1) & (grid[k] / grid[l] < 1) & (grid[k] > 0)
        kin_ok_derived &= (grid[k] > 0) & (grid[k] < 1)
    vel_ok_paper = np.ones(grid["k_x"].shape, bool)
    vel_ok_derived = np.ones(grid["k_x"].shape, bool)
    for k in ("k_v", "k_w"):
        vel_ok_paper &= (grid[k] > 0) & (grid[k] < 1)
        vel_ok_derived &= (grid[k] > 0) & (1 - grid[k] ** 2 - gains.eta ** 2 * gains.M > 0)
    return kin_ok_paper & vel_ok_paper, kin_ok_derived & vel_ok_derived


MAP_CHUNK = 2500
"""Grid points per batch of :func:`stability_map` when it reports its progress."""


def stability_map(op: OperatingPoint, x_name: str = "k_x", y_name: str = "k_v",
                  x_values=None, y_values=None, n: int = 50,
                  coupled: bool = True, *, progress=None) -> StabilityMap:
    """The spectral radius of the cascade over a grid of two gains (batched fixed points and
    eigenvalues), with the regions the Lyapunov conditions certify.

    The grid may leave the range that :class:`~rbfanalysis.Gains` accepts (default: (0, 1.6)),
    so that the boundary of the true stability region shows. With ``progress`` (a callable), the
    grid runs in chunks of :data:`MAP_CHUNK` points and ``progress`` is called with the number
    of points done after each (Newton's method iterates a batch until all of it has converged,
    so the last bits of a radius depend on the chunks).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> m = rbf.stability_map(rbf.OperatingPoint(), n=5)
    >>> m.spectral_radius.shape, bool(m.stable[0, 0])
    ((5, 5), True)
    """
    for name in (x_name, y_name):
        if name not in _MAP_GAINS:
            raise ValueError(f"map gains must be among {_MAP_GAINS}; got {name!r}")
    if x_name == y_name:
        raise ValueError("x_name and y_name must differ")
    xs = np.linspace(0.02, 1.6, n) if x_values is None else np.asarray(x_values, float).ravel()
    ys = np.linspace(0.02, 1.6, n) if y_values is None else np.asarray(y_values, float).ravel()
    X, Y = np.meshgrid(xs, ys)
    grid = _gain_grid(op, {x_name: X.ravel(), y_name: Y.ravel()}, coupled)
    params = loop_params(op, **grid)
    n_all = X.size
    step = n_all if progress is None else MAP_CHUNK
    rho = np.empty(n_all)
    for a in range(0, n_all, step):
        b = min(n_all, a + step)
        sub = {k: (v[a:b] if np.ndim(v) and np.shape(v)[0] == n_all else v)
               for k, v in params.items()}
        z, ok = fixed_points(op, sub, b - a)
        rho[a:b] = np.where(ok, spectral_radius(jacobians(op, z, sub)[0]), np.nan)
        if progress is not None:
            progress(b)
    paper, derived = _certified(grid, op.gains, op.tanh_sign)
    shape = X.shape
    return StabilityMap(op=op, x_name=x_name, y_name=y_name, x_values=xs, y_values=ys,
                        coupled=coupled, spectral_radius=rho.reshape(shape),
                        certified_paper=paper.reshape(shape),
                        certified_derived=derived.reshape(shape))


# --- periodic references -------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class FloquetResult:
    """Floquet multipliers of the cascade along a periodic reference.

    Attributes
    ----------
    op : OperatingPoint
        Robot, gains, disturbances (its trajectory field is unused).
    trajectory : Trajectory
        The periodic reference, with its rate adjusted to a whole number of samples per period.
    period_steps : int
    multipliers : ndarray (complex)
        Eigenvalues of the product of the one-step Jacobians over one period.
    exponents : ndarray
        Per-sample growth rates ``|mu|^(1/N)`` from a QR-accumulated product (accurate also for
        the tiny multipliers), decreasing.
    spectral_radius : float
        ``max |mu|``.
    stable : bool
    closure : float
        ``max |x(N) - x(0)|`` of the orbit used, heading modulo 2 pi (small: it is periodic).
    orbit : ndarray (N + 1, 5)
        The periodic orbit in the world frame.
    """

    op: OperatingPoint
    trajectory: Trajectory
    period_steps: int
    multipliers: np.ndarray
    exponents: np.ndarray
    spectral_radius: float
    stable: bool
    closure: float
    orbit: np.ndarray


def floquet(robot: RobotParams = PIONEER_2DX, gains: Gains = PAPER_GAINS,
            trajectory: Trajectory | None = None,
            disturbances: Disturbances | None = None, tanh_sign: int = 1,
            settle_periods: int = 3) -> FloquetResult:
    """Floquet multipliers of the loop linearized along one period of a periodic reference.

    The reference's rate is rounded so that a period is a whole number N of samples. The orbit is
    found by running the symbolic one-step map (world frame) for ``settle_periods`` periods from
    the reference with its velocity; the multipliers are the eigenvalues of
    ``A(N-1) ... A(1) A(0)``.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fl = rbf.floquet()
    >>> fl.period_steps, fl.stable, bool(fl.closure < 1e-9)
    (667, True, True)
    """
    traj = trajectory if trajectory is not None else figure_eight()
    if traj.kind not in ("figure_eight", "circle"):
        raise ValueError("floquet needs a periodic reference (figure_eight or circle)")
    if traj.rate == 0:
        raise ValueError("trajectory rate must be non-zero for a periodic reference")
    if settle_periods < 1:
        raise ValueError(f"settle_periods must be >= 1; got {settle_periods!r}")
    T0 = robot.T0
    N = int(round(2 * math.pi / (abs(traj.rate) * T0)))
    traj = replace(traj, rate=math.copysign(2 * math.pi / (N * T0), traj.rate))
    op = OperatingPoint(robot=robot, gains=gains, trajectory=circle(),
                        disturbances=disturbances or Disturbances(), tanh_sign=tanh_sign)
    fns = functions(*structure(op))
    ref = traj.at(np.arange(N + 2) * T0)
    k = np.arange(N)
    base = loop_params(op, beta=0.0, c_x=0.0, c_y=0.0, tau_x=0.0, tau_y=0.0)
    per_k = dict(base)
    for j in range(3):
        per_k[f"r_ref{j}_x"] = ref[(k + j) % N, 0]
        per_k[f"r_ref{j}_y"] = ref[(k + j) % N, 1]
    F_fn, _ = fns["F"]
    names = fns["symbols"].param_names
    u0 = [0.0] * len(INPUT_NAMES)
    vel = (ref[1] - ref[0]) / T0
    x = np.array([ref[0, 0], ref[0, 1], math.atan2(vel[1], vel[0]), math.hypot(*vel), 0.0])
    orbit = np.empty((N + 1, 5))
    table = np.column_stack([np.broadcast_to(np.asarray(per_k[nm], float), (N,)) for nm in names])
    rows = table.tolist()
    with np.errstate(all="ignore"):
        for period in range(settle_periods + 1):
            if period == settle_periods:
                orbit[0] = x
            for i in range(N):
                x = [float(c) for c in F_fn(*x, *u0, *rows[i])]
                if period == settle_periods:
                    orbit[i + 1] = x
            x = list(x)
    if not np.all(np.isfinite(orbit)):
        raise ArithmeticError("the orbit diverged: no periodic steady state to linearize about")
    A = evaluate(fns, "A", orbit[:N], np.zeros((N, len(INPUT_NAMES))), per_k)
    Phi = np.eye(5)
    Q = np.eye(5)
    logs = np.zeros(5)
    for Ak in A:
        Phi = Ak @ Phi
        Q, R = np.linalg.qr(Ak @ Q)
        logs += np.log(np.abs(np.diag(R)))
    mult = np.linalg.eigvals(Phi)
    mult = mult[np.argsort(-np.abs(mult))]
    radius = float(np.max(np.abs(mult)))
    return FloquetResult(op=op, trajectory=traj, period_steps=N, multipliers=mult,
                         exponents=np.sort(np.exp(logs / N))[::-1], spectral_radius=radius,
                         stable=is_stable(radius),
                         closure=_closure(orbit[N], orbit[0]), orbit=orbit)


def _closure(x_end, x_start) -> float:
    """Largest difference of two states, the heading compared modulo 2 pi."""
    d = np.asarray(x_end, dtype=float) - np.asarray(x_start, dtype=float)
    d[2] = math.remainder(d[2], 2 * math.pi)
    return float(np.max(np.abs(d)))
