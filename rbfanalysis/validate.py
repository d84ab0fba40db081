"""Every derived claim checked against simulation: ``rbfanalysis validate``.

Each check reports the theory's number, the simulated number and whether the claim holds:

- the velocity ball (48), corrected and as printed, against the velocity loop of the numeric plant
  and inverse-dynamics law (14)-(17) driven by an NN approximation error of the assumed size:
  alternating, constant, random and adversarial sequences;
- the ultimate bound on the position error, (54) corrected and as printed, and (58), against the
  numeric kinematic loop (7) with injected velocity errors of a given size;
- the decay per step that the conditions promise (k_v, k_w for the velocity loop (36), max(k_x,
  k_y) for the position loop (8)) against the simulated decay;
- the linear analyses' predictions (spectral radius, stability verdict) against nonlinear runs;
- a synthesized design's certificate against a Monte Carlo of its uncertainty set (the batched
  simulator, 1,000 scenarios by default): the fraction of runs that stay within the certified
  bound after entering it.

Checks of the printed paper are reported too; they are expected to fail where the audit found the
printed form wrong, and only a failing check of the corrected theory counts as a failure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._checks import in_range, integer
from .controllers import InverseDynamicsController, KinematicController
from .disturbances import Disturbances, Payload
from .linear import OperatingPoint, analyze, linearize_loop
from .params import PAPER_GAINS, Gains, RobotParams
from .paper import printed_equations
from .plant import Plant, euler_step
from .scenario import Scenario
from .simulate import DivergenceError, simulate_batch
from .symbolic import kinematics as kin
from .symbolic import lyapunov as lyap
from .symbolic.convert import to_numpy
from .symbolic.symbols import T0, a, eta, k_x, k_y, l_x, l_y
from .synthesis import DEFAULT_SPEC, GainDesign, synthesize
from .trajectories import circle, line

__all__ = ["Check", "ValidationReport", "validate", "NN_ERROR_SEQUENCES", "SETTLE_TIME",
           "MONTE_CARLO_FRACTION"]

#: Time after which the Monte Carlo runs are held to the ultimate bound, s.
SETTLE_TIME = 20.0
#: Fraction of Monte Carlo runs that must stay within the certified bound.
MONTE_CARLO_FRACTION = 0.99

NN_ERROR_SEQUENCES = ("alternating", "constant", "random", "adversarial")
"""Shapes of the injected NN approximation error u(k), |u(k)| <= u_bar."""


@dataclass(frozen=True)
class Check:
    """One claim: the theory's value, the simulated value, and whether the claim holds.

    Attributes
    ----------
    name : str
    theory, simulated : float
        For bounds: the bound and the largest simulated value; for rates: the promised and the
        measured value.
    holds : bool
    form : str
        ``"corrected"`` (the derivation's) or ``"printed"`` (the paper's as printed).
    note : str
    """

    name: str
    theory: float
    simulated: float
    holds: bool
    form: str = "corrected"
    note: str = ""

    def to_dict(self) -> dict:
        return {"name": self.name, "theory": self.theory, "simulated": self.simulated,
                "holds": self.holds, "form": self.form, "note": self.note}


@dataclass(frozen=True)
class ValidationReport:
    """All checks; ``passed`` is True when every check of the corrected theory holds."""

    checks: tuple[Check, ...]
    design: GainDesign

    @property
    def passed(self) -> bool:
        return all(c.holds for c in self.checks if c.form == "corrected")

    @property
    def printed_violations(self) -> tuple[str, ...]:
        """Names of the printed-paper claims that the simulation violates."""
        return tuple(c.name for c in self.checks if c.form == "printed" and not c.holds)

    def to_dict(self) -> dict:
        return {"checks": [c.to_dict() for c in self.checks], "passed": self.passed,
                "printed_violations": list(self.printed_violations)}


# --- velocity loop: the ball (48) -----------------------------------------------------------------

def _nn_error(kind: str, u_bar: float, n: int, rng: np.random.Generator):
    """u(k) for k < n (2 channels); ``adversarial`` is decided online (None here)."""
    if kind == "alternating":
        return u_bar * (-1.0) ** np.arange(n)[:, None] * np.ones((1, 2))
    if kind == "constant":
        return np.full((n, 2), u_bar)
    if kind == "random":
        return rng.uniform(-u_bar, u_bar, size=(n, 2))
    if kind == "adversarial":
        return None
    raise ValueError(f"NN error sequence must be one of {NN_ERROR_SEQUENCES}; got {kind!r}")


def _velocity_peak(robot: RobotParams, gains: Gains, u_bar: float, kind: str, n: int = 400,
                   seed: int = 0) -> np.ndarray:
    """Largest |e| per channel over the second half of a run of the numeric plant and law.

    The plant is the nominal one, so the ideal compensation (35) is zero and a compensator output
    ``v_N = -u`` is an NN approximation error ``w_tilde^T xi = u``.
    """
    rng = np.random.default_rng(seed)
    u_seq = _nn_error(kind, u_bar, n, rng)
    law = InverseDynamicsController(robot, gains)
    vc = np.array([0.0707, 0.0942])  # the circle's speeds (59)
    x = np.array([0.0, 0.0, 0.0, *vc])
    peak = np.zeros(2)
    for k in range(n):
        e = vc - x[3:]
        # adversarial: the error that pushes e(k+1) = -K e + u/Omega farthest from 0
        u = -u_bar * np.sign(e + (e == 0)) if u_seq is None else u_seq[k]
        x = euler_step(x, law.step(x[3:], vc, vc) - u, robot.theta, robot.a, robot.T0)
        if k >= n // 2:
            peak = np.maximum(peak, np.abs(vc - x[3:]))
    return peak


def _velocity_checks(design: GainDesign, u_bars) -> list[Check]:
    robot, g, M = design.spec.robot, design.gains, design.spec.M
    ch = lyap.channel_symbols(M)
    corrected = to_numpy(lyap.velocity_ball_radius(M).subs(lyap.norm_xi_sq, M),
                         [lyap.u_bar, ch.k, ch.Omega, eta])
    printed = to_numpy(printed_equations()["48"], [lyap.u_bar, ch.k, ch.Omega, eta])
    out = []
    for u_bar in u_bars:
        peaks = np.max([_velocity_peak(robot, g, u_bar, kind) for kind in NN_ERROR_SEQUENCES],
                       axis=0)
        for i, (name, k) in enumerate((("v", g.k_v), ("omega", g.k_w))):
            Om = robot.Omega[i]
            sim = float(peaks[i])
            for form, f in (("corrected", corrected), ("printed", printed)):
                theory = float(f(u_bar, k, Om, g.eta))
                out.append(Check(f"velocity ball (48), e_{name}, u_bar = {u_bar:g}", theory, sim,
                                 sim <= theory * (1 + 1e-9), form,
                                 "worst of alternating, constant, random, adversarial NN errors"))
    return out


# --- position loop: (54) and (58) ---------------------------------------------------------------

def _position_peak(robot: RobotParams, gains: Gains, e_max: float, h0=(0.0, 0.0),
                   n: int = 300, skip: int | None = None) -> float:
    """Largest ||h~|| of the numeric kinematic loop (7) on a straight line with an alternating
    velocity error of norm e_max along the robot's heading (the direction ||H|| amplifies most
    for a < 1), over samples from ``skip`` (default: the second half) on."""
    law = KinematicController(robot, gains)
    plant = Plant(robot, fidelity="kinematic")
    traj = line(speed=0.1, heading=0.0)
    refs = traj.samples(n + 2, robot.T0)
    x = np.array([refs[0, 0] - h0[0], refs[0, 1] - h0[1], 0.0, 0.0, 0.0])
    peak = 0.0
    skip = n // 2 if skip is None else skip
    for k in range(n):
        vc = law.step(x[:3], refs[k], refs[k + 1])
        e = np.array([e_max * (-1.0) ** k, 0.0])
        x = plant.step(x, vc - e)
        if k + 1 >= skip:
            peak = max(peak, float(np.hypot(*(refs[k + 1] - x[:2]))))
    return peak


def _position_checks(robot: RobotParams, gains_list, e_max: float) -> list[Check]:
    facts = kin.norm_facts()
    corrected = to_numpy(kin.ultimate_bound_small().subs(facts).subs(kin.norm_e, e_max),
                         [k_x, k_y, T0, a])
    printed = to_numpy(printed_equations()["54"].subs(kin.norm_e, e_max), [k_x, k_y, T0, a])
    large = to_numpy(kin.ultimate_bound_large().subs(
        {kin.norm_e: e_max, kin.norm_H: facts[kin.norm_H], kin.norm_L: facts[kin.norm_L]}),
        [T0, a, l_x, l_y])
    out = []
    for label, g in gains_list:
        sim = _position_peak(robot, g, e_max)
        for form, f in (("corrected", corrected), ("printed", printed)):
            theory = float(f(g.k_x, g.k_y, robot.T0, robot.a))
            out.append(Check(f"position bound (54), {label} gains, |e| = {e_max:g}", theory, sim,
                             sim <= theory * (1 + 1e-9), form,
                             "alternating velocity error along the heading (the worst case)"))
        sim_large = _position_peak(robot, g, e_max, h0=(3.0, -2.0), n=50, skip=1)
        theory = float(large(robot.T0, robot.a, g.l_x, g.l_y))
        out.append(Check(f"position bound (58), {label} gains, |e| = {e_max:g}, start 3.6 m off",
                         theory, sim_large, sim_large <= theory * (1 + 1e-9), "corrected",
                         "(58) is consistent as printed; reached after one sample"))
    return out


# --- decay rates --------------------------------------------------------------------------------

def _decay_checks(robot: RobotParams, gains_list) -> list[Check]:
    out = []
    for label, g in gains_list:
        # velocity loop (36) on the nominal plant: e(k+1) = -K e(k)
        law = InverseDynamicsController(robot, g)
        vc = np.array([0.1, 0.2])
        x = np.array([0.0, 0.0, 0.0, 0.3, -0.1])
        errs = []
        for _ in range(12):
            errs.append(vc - x[3:])
            x = euler_step(x, law.step(x[3:], vc, vc), robot.theta, robot.a, robot.T0)
        errs = np.abs(np.array(errs))
        for i, (name, k) in enumerate((("v", g.k_v), ("omega", g.k_w))):
            rate = float(np.exp(np.mean(np.diff(np.log(errs[:, i])))))
            out.append(Check(f"velocity decay per sample (36), e_{name}, {label} gains", k, rate,
                             abs(rate - k) <= 1e-6 * max(k, 1e-3), "corrected",
                             "geometric mean of |e(k+1)/e(k)| over 11 samples"))
        # position loop (8) with perfect velocity tracking: ||h~(k+1)|| <= max(k) ||h~(k)||
        kc = KinematicController(robot, g)
        plant = Plant(robot, fidelity="kinematic")
        refs = line(speed=0.1, heading=0.4).samples(14, robot.T0)
        x = np.array([refs[0, 0] - 0.02, refs[0, 1] + 0.01, 0.4, 0.0, 0.0])
        ratios = []
        h_prev = np.hypot(*(refs[0] - x[:2]))
        for k in range(10):
            x = plant.step(x, kc.step(x[:3], refs[k], refs[k + 1]))
            h = np.hypot(*(refs[k + 1] - x[:2]))
            if h_prev > 1e-12 and h > 1e-14:
                ratios.append(h / h_prev)
            h_prev = h
        worst = float(max(ratios))
        kmax = max(g.k_x, g.k_y)
        out.append(Check(f"position decay per sample (8), {label} gains", kmax, worst,
                         worst <= kmax * (1 + 1e-9), "corrected",
                         "largest ||h~(k+1)||/||h~(k)|| with perfect velocity tracking"))
    return out


# --- linear predictions against nonlinear runs ---------------------------------------------------

def _deviation_rate(op: OperatingPoint, k1: int = 30, k2: int = 130, size: float = 1e-4):
    """Decay (or growth) rate per sample of a small deviation from the steady orbit, measured
    in the nonlinear simulation: the same scenario started on and next to the fixed point."""
    lin = linearize_loop(op)
    z0 = lin.z_eq[:5]
    base = Scenario(robot=op.robot, disturbances=op.disturbances, trajectory=op.trajectory,
                    controller="inverse_dynamics", gains=op.gains, duration=(k2 + 1) * op.robot.T0,
                    initial_state=tuple(z0), tanh_sign=op.tanh_sign)
    pert = base.replace(initial_state=tuple(z0 + size * np.array([1.0, -0.5, 0.3, 0.2, -0.4])))
    try:
        runs = simulate_batch([_without_disturbances(base), _without_disturbances(pert)])
    except DivergenceError:
        return math.inf
    d = np.linalg.norm(runs[1].state - runs[0].state, axis=1)
    if not np.all(np.isfinite(d[[k1, k2]])) or d[k1] == 0:
        return math.inf
    return float((d[k2] / d[k1]) ** (1.0 / (k2 - k1)))


def _without_disturbances(sc: Scenario) -> Scenario:
    """The scenario with only the parameter error of its disturbances (no noise, slip,
    friction, saturation): the plant that the linear analysis describes."""
    d = sc.disturbances
    return sc.replace(disturbances=Disturbances(payload=d.payload, param_error=d.param_error,
                                                saturation=False))


def _linear_checks(robot: RobotParams, gains: Gains) -> list[Check]:
    out = []
    cases = [("nominal", Disturbances()),
             ("6 kg payload", Disturbances(payload=Payload(mass=6.0)))]
    for label, dist in cases:
        op = OperatingPoint(robot=robot, gains=gains, trajectory=circle(), disturbances=dist)
        res = analyze(op)
        rate = _deviation_rate(op)
        out.append(Check(f"linear spectral radius vs nonlinear decay, circle, {label}",
                         res.spectral_radius, rate, abs(rate - res.spectral_radius) <= 0.01,
                         "corrected", "rate of a 1e-4 deviation between samples 30 and 130"))
    # a point of the uncertainty set that the linear analysis calls unstable must not decay
    unstable = Gains(k_x=0.5, k_y=0.5, k_v=0.9, k_w=0.8, eta=0.3)
    dist = Disturbances(param_error=(-0.1, 0.1, -0.1, 0.1, -0.1, -0.1))
    op = OperatingPoint(robot=robot, gains=unstable, trajectory=circle(), disturbances=dist)
    res = analyze(op)
    rate = _deviation_rate(op, k1=5, k2=40)
    out.append(Check("linear verdict 'unstable' vs nonlinear run (k_v = 0.9, theta error 10 %)",
                     res.spectral_radius, rate, (not res.stable) and rate > 1.0, "corrected",
                     "the deviation must grow where the linearized loop is unstable"))
    return out


# --- Monte Carlo of a design's uncertainty set -------------------------------------------------

def _monte_carlo(design: GainDesign, n: int, seed: int, duration: float) -> list[Check]:
    spec = design.spec
    rng = np.random.default_rng(seed)
    lo, hi = spec.payload_range
    base = Scenario(robot=spec.robot, trajectory=circle(spec.radius, spec.rate), controller="rbf",
                    gains=design.gains, duration=duration, t_on=min(83.0, duration / 2),
                    initial_state=(0.0, 0.0, 0.0, 0.0, 0.0))
    scenarios = []
    for i in range(n):
        err = tuple(rng.uniform(-spec.theta_rel_error, spec.theta_rel_error, size=6))
        mass = float(rng.uniform(lo, hi))
        dist = Disturbances(payload=Payload(mass=mass) if mass > 0 else None, param_error=err,
                            saturation=True)
        scenarios.append(base.replace(disturbances=dist, seed=i))
    summary = simulate_batch(scenarios, lean=True)
    bound = design.certificate.position_bound
    # "ultimately": after the start 0.75 m off the circle has settled (the slowest linear mode,
    # the heading at 0.966 per sample, decays by 1e-3 in 20 s)
    after = summary.t >= SETTLE_TIME
    tails = summary.distance[:, after]
    worst_per_run = tails.max(axis=1)
    outside = int(np.sum(worst_per_run > bound))
    fraction = 1.0 - outside / n
    worst = float(worst_per_run.max())
    return [Check(f"certificate vs Monte Carlo ({n} scenarios: payload, theta errors)", bound,
                  worst, fraction >= MONTE_CARLO_FRACTION, "corrected",
                  f"fraction of runs within the certified bound after {SETTLE_TIME:g} s: "
                  f"{fraction:.4f}, {outside} outside (holds when >= {MONTE_CARLO_FRACTION}; "
                  "the certificate assumes |w~^T xi| <= u_bar, which the update law (26) does "
                  "not enforce)")]


def validate(design: GainDesign | None = None, n_monte_carlo: int = 1000, seed: int = 0,
             duration: float = 150.0) -> ValidationReport:
    """Run every theory-vs-simulation check.

    Parameters
    ----------
    design : GainDesign, optional
        The synthesized design to check (default: :func:`rbfanalysis.synthesize` of the default
        spec).
    n_monte_carlo : int
        Scenarios of the Monte Carlo of the design's uncertainty set (>= 1).
    seed : int
        Seed of the Monte Carlo draws.
    duration : float
        Length of each Monte Carlo run, s (> :data:`SETTLE_TIME`).

    Returns
    -------
    ValidationReport
    """
    n_monte_carlo = integer("n_monte_carlo", n_monte_carlo, 1)
    duration = in_range("duration", duration, SETTLE_TIME)  # longer than the settling time
    if design is None:
        design = synthesize(DEFAULT_SPEC)
    if not isinstance(design, GainDesign):
        raise ValueError("design must be a GainDesign (the spec was infeasible)")
    robot = design.spec.robot
    gains_list = [("designed", design.gains), ("paper", PAPER_GAINS)]
    checks = []
    checks += _velocity_checks(design, (design.u_bar, 0.5))
    checks += _position_checks(robot, gains_list, e_max=0.05)
    checks += _decay_checks(robot, gains_list)
    checks += _linear_checks(robot, PAPER_GAINS)
    checks += _monte_carlo(design, int(n_monte_carlo), seed, duration)
    return ValidationReport(tuple(checks), design)
