"""Every derived claim checked against simulation: ``rbfanalysis validate``.

Each check reports the theory's number, the simulated number and whether the claim holds:

- the velocity loop's comparison bound ``u_bar / (Omega (1 - k))`` (the certified velocity bound
  without noise) and the printed (48) against the numeric plant and inverse-dynamics law
  (14)-(17) driven by an NN approximation error of the design's size: alternating, constant,
  random and adversarial sequences;
- the ultimate bound on the position error, (54) corrected and as printed, and (58), against the
  numeric kinematic loop (7) with injected velocity errors; the certified position bound with
  bounded position noise (the noise factor of :mod:`rbfanalysis.symbolic.bounded`) against the
  same loop with adversarial noise;
- the decay per step that the conditions promise against the simulated decay;
- the linear analyses' predictions (spectral radius, stability verdict; with the command delay;
  the quasi-static learning loop) against nonlinear runs;
- the design's controller on the paper's experiment (flagged outside the covered set: its
  payload) and the spec's position noise: the distance error, the command noise, the
  compensator's effect;
- a Monte Carlo of the design's covered set (:mod:`rbfanalysis.validation.montecarlo`, 10,000
  random and 2,048 extreme runs, each from t = 0): zero violations of every certified bound, with
  the count and the 95 % upper bound; the same draws with the unbounded gradient law for
  comparison;
- the worst-case search (:mod:`rbfanalysis.validation.adversary`: noise, slip and initial
  weights chosen against each bound by gradient ascent through the loop, at every parameter
  vertex and both friction ends): zero violations; the bounds' tightness against the worst run
  of every search.

Checks of the printed paper (``form="printed"``) and of the gradient law (``form="gradient"``)
are expected to fail where the audit found the printed form wrong or the law does not prove the
certificate's hypothesis; only a failing check of the corrected theory counts as a failure.
"""

from __future__ import annotations

import math

import numpy as np

from .._checks import integer
from ..analysis.linear import analyze
from ..analysis.operating_point import LoopPoint
from ..control.controllers import InverseDynamicsController, KinematicController
from ..design.results import GainDesign
from ..design.spec import DEFAULT_SPEC
from ..design.synthesis import synthesize
from ..experiments.paper_experiment import last_lap_window, paper_scenario
from ..model.disturbances import Disturbances, Payload
from ..model.params import PAPER_GAINS, Gains, RobotParams
from ..model.plant import Plant, euler_step
from ..model.trajectories import circle, line
from ..simulation.coverage import scenario_outside
from ..simulation.scenario import Scenario
from ..simulation.simulate import DivergenceError, simulate_batch
from ..symbolic import bounded as bd, kinematics as kin, lyapunov as lyap
from ..symbolic.convert import to_numpy
from ..symbolic.printed import printed_equations
from ..symbolic.symbols import T0, a, eta, k_x, k_y, l_x, l_y
from .checks import Check, ValidationResult
from .adversary import worst_case_search
from .montecarlo import BOUND_TOL, SETTLE_TIME, monte_carlo, violation_upper_bound
from .worstcase import NN_ERROR_SEQUENCES, noise_position_peak, position_peak, velocity_peak

__all__ = ["validate"]

# --- velocity loop: the comparison bound and the printed (48) ---------------------------------

def _velocity_checks(design: GainDesign) -> list[Check]:
    robot, g, M = design.spec.robot, design.gains, design.spec.M
    ch = lyap.channel_symbols(M)
    comparison = to_numpy(bd.velocity_comparison_bound(ch.k).subs(
        {bd.p_bar: 0, bd.nu_bar: lyap.u_bar / ch.Omega}), [lyap.u_bar, ch.k, ch.Omega])
    printed = to_numpy(printed_equations()["48"], [lyap.u_bar, ch.k, ch.Omega, eta])
    out = []
    for label, u_bar in (("the design's u_bar", design.certificate.u_bar), ("5", (5.0, 5.0))):
        peaks = np.max([velocity_peak(robot, g, u_bar, kind) for kind in NN_ERROR_SEQUENCES],
                       axis=0)
        for i, (name, k) in enumerate((("v", g.k_v), ("omega", g.k_w))):
            Om = robot.Omega[i]
            sim = float(peaks[i])
            for form, theory in (("corrected", float(comparison(u_bar[i], k, Om))),
                                 ("printed", float(printed(u_bar[i], k, Om, g.eta)))):
                out.append(Check(f"velocity bound ({'comparison' if form == 'corrected' else '48'}"
                                 f"), e_{name}, u_bar = {label}", theory, sim,
                                 sim <= theory * (1 + BOUND_TOL), form,
                                 "worst of alternating, constant, random, adversarial NN errors"))
    return out


# --- position loop: (54) and (58) ---------------------------------------------------------------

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
        sim = position_peak(robot, g, e_max)
        for form, f in (("corrected", corrected), ("printed", printed)):
            theory = float(f(g.k_x, g.k_y, robot.T0, robot.a))
            out.append(Check(f"position bound (54), {label} gains, |e| = {e_max:g}", theory, sim,
                             sim <= theory * (1 + 1e-9), form,
                             "alternating velocity error along the heading (the worst case)"))
        sim_large = position_peak(robot, g, e_max, h0=(3.0, -2.0), n=50, skip=1)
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
            # only the samples well above round-off (a fast loop reaches 1e-13 in 12 samples)
            used = errs[errs[:, i] > 1e-9 * errs[0, i], i]
            rate = float(np.exp(np.mean(np.diff(np.log(used)))))
            out.append(Check(f"velocity decay per sample (36), e_{name}, {label} gains", k, rate,
                             abs(rate - k) <= 1e-6 * max(k, 1e-3), "corrected",
                             "geometric mean of |e(k+1)/e(k)| over the samples above 1e-9 |e(0)|"))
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

def _deviation_rate(op: LoopPoint, z_eq, k1: int = 30, k2: int = 130,
                    size: float = 1e-4):
    """Decay (or growth) rate per sample of a small deviation from the steady orbit, measured
    in the nonlinear simulation: the same scenario started on and next to the fixed point
    ``z_eq`` (of the linearized loop)."""
    z0 = np.asarray(z_eq)[:5]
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
        op = LoopPoint(robot=robot, gains=gains, trajectory=circle(), disturbances=dist)
        res = analyze(op)
        rate = _deviation_rate(op, res.loop.z_eq)
        out.append(Check(f"linear spectral radius vs nonlinear decay, circle, {label}",
                         res.spectral_radius, rate, abs(rate - res.spectral_radius) <= 0.01,
                         "corrected", "rate of a 1e-4 deviation between samples 30 and 130"))
    # a point of the uncertainty set that the linear analysis calls unstable must not decay
    unstable = Gains(k_x=0.5, k_y=0.5, k_v=0.9, k_w=0.8, eta=0.3)
    dist = Disturbances(param_error=(-0.1, 0.1, -0.1, 0.1, -0.1, -0.1))
    op = LoopPoint(robot=robot, gains=unstable, trajectory=circle(), disturbances=dist)
    res = analyze(op)
    rate = _deviation_rate(op, res.loop.z_eq, k1=5, k2=40)
    out.append(Check("linear verdict 'unstable' vs nonlinear run (k_v = 0.9, theta error 10 %)",
                     res.spectral_radius, rate, (not res.stable) and rate > 1.0, "corrected",
                     "the deviation must grow where the linearized loop is unstable"))
    return out


# --- the certified position bound with noise ----------------------------------------------------

def _noise_checks(design: GainDesign) -> list[Check]:
    """The comparison chain's position bound (reported beside the proof) against the kinematic
    loop driven by its own velocity bound, noise and slip at their bounds."""
    chain = design.certificate.chain
    R, E = chain["position_bound"], chain["velocity_bound"]
    out = []
    for kind in ("constant", "alternating", "random"):
        sim = noise_position_peak(design, E, kind)
        out.append(Check(f"comparison chain's position bound with bounded noise and slip, {kind} "
                         "noise", R, sim, sim <= R * (1 + BOUND_TOL), "corrected",
                         "perfect velocity tracking up to the chain's velocity bound "
                         "(alternating), position noise at its bound, slip at its bound"))
    return out


# --- linear predictions against nonlinear runs ----------------------------------------------------

def _designed_linear_checks(design: GainDesign) -> list[Check]:
    """The designed loop with one sample of delay: linear spectral radius against the decay of a
    small deviation in the nonlinear simulation; and the quasi-static learning loop's verdict."""
    spec, g = design.spec, design.gains
    out = []
    for d in range(min(spec.delay_steps, 1) + 1):
        op = spec.operating_point(g, design.settings.tanh_sign, delay=d)
        res = analyze(op)
        rate = _deviation_rate(op, res.loop.z_eq, k1=60, k2=260)
        out.append(Check(f"linear spectral radius vs nonlinear decay, designed gains, delay {d}",
                         res.spectral_radius, rate, abs(rate - res.spectral_radius) <= 0.01,
                         "corrected", "rate of a 1e-4 deviation between samples 60 and 260"))
    return out


# --- the design on the paper's experiment ---------------------------------------------------------

PAPER_SETTLE = 30.0
"""The paper's experiment starts off its path (not in the certificate's initial set): its
distance is compared with the certified bound after this time, s."""


def _paper_experiment_checks(design: GainDesign) -> list[Check]:
    """The designed controller on the paper's experiment (6 kg, friction, slip; switch-on at 83 s)
    with the spec's command delay and position noise (:func:`rbfanalysis.paper_scenario` with
    ``design``). The experiment's payload sits 0.05 m ahead of the axle, which moves theta3 and
    theta5 out of the spec's box: its checks say so (``coverage``), and the distance is compared
    with the certified bound only as an indication."""
    spec = design.spec
    with_sc, without_sc = paper_scenario(True, design=design), paper_scenario(False, design=design)
    outside = list(scenario_outside(spec.covered_set(), with_sc))
    with_nn, without = simulate_batch([with_sc, without_sc])
    after = with_nn.t >= PAPER_SETTLE
    window = last_lap_window()
    ratio = with_nn.distance_stats(window)["mean"] / without.distance_stats(window)["mean"]
    std = np.std(with_nn.v_ref[after], axis=0)
    note = (f"delay {spec.delay_steps}, position noise {spec.position_noise:g} m bounded at "
            f"{spec.noise_bound:g} sigma, the paper's payload, friction and slip")
    if outside:
        note += "; OUTSIDE the covered set (the bound does not apply): " + "; ".join(outside)
    extra = {"coverage": outside}
    peak = float(with_nn.distance[after].max())
    bound = design.certificate.position_bound
    lim = spec.command_noise_limit
    return [
        Check(f"paper experiment (designed): distance after {PAPER_SETTLE:g} s <= certified "
              "bound" + (" (outside the covered set: indicative)" if outside else ""), bound,
              peak, peak <= bound, "corrected", note, extra=extra),
        Check("paper experiment (designed): std of v_ref <= command noise limit", lim[0],
              float(std[0]), bool(std[0] <= lim[0]), "corrected", note, extra=extra),
        Check("paper experiment (designed): std of w_ref <= command noise limit", lim[1],
              float(std[1]), bool(std[1] <= lim[1]), "corrected", note, extra=extra),
        Check("paper experiment (designed): last-lap mean distance, with / without compensator "
              "<= 1/2 (the compensator halves it)", 0.5, float(ratio), bool(ratio <= 0.5),
              "corrected", note, extra=extra),
    ]


# --- the Monte Carlo of the certificate -----------------------------------------------------

EXTREME_RUNS = 2048
"""Extreme runs of the Monte Carlo (:func:`rbfanalysis.validation.extreme_scenarios`): every
parameter vertex at both payload ends and both friction ends, eight times over with other noise
signs and switch-on times."""


def _mc_rows(design, mc, label: str, form: str, kind: str) -> list[Check]:
    cert = design.certificate
    w = mc.worst
    random = kind == "random"
    common = dict(form=form, runs=mc.runs)
    nan2 = [math.nan, math.nan]
    rows = [("position bound", cert.position_bound, w.get("position", math.nan), "position")]
    for key, title, bound in (("velocity", "velocity bound e_{}", cert.velocity_bound),
                              ("weights", "weights ||w_{}|| <= W", design.settings.weight_bound)):
        for ch, sfx in enumerate(("v", "w")):
            rows.append((title.format(sfx), bound[ch], w.get(key, nan2)[ch], f"{key}_{sfx}"))
    what = "random runs" if random else "extreme runs (vertices, friction ends, bang-bang noise)"
    out = []
    for name, theory, sim, key in rows:
        k = mc.per_check[key]
        upper = violation_upper_bound(k, mc.runs) if random else None
        out.append(Check(f"Monte Carlo ({label} law, {what}): {name}", float(theory), float(sim),
                         k == 0, violations=k, violation_probability_upper=upper,
                         note=f"runs violating '{key}' from t = {SETTLE_TIME:g} s", **common))
    out.append(Check(f"Monte Carlo ({label} law, {what}): every certified bound and the premise, "
                     f"{mc.runs} runs (payload, theta, friction, slip, delay 0-"
                     f"{design.spec.delay_steps}, noise, switch-on)", 0.0, float(mc.violations),
                     mc.holds, violations=mc.violations,
                     violation_probability_upper=mc.violation_probability_upper if random
                     else None, note=f"violations per check: {mc.per_check}"
                     + ("" if random else "; not a random sample: a count, no probability"),
                     **common))
    return out


def _monte_carlo_checks(design: GainDesign, n: int, seed: int, progress=None,
                        client=None, n_extreme: int = EXTREME_RUNS) -> list[Check]:
    cert = design.certificate
    out = []
    worst, worst_e = 0.0, [0.0, 0.0]
    for form, law in (("corrected", None), ("gradient", "gradient")):
        if law == design.settings.update_law:
            continue
        for kind, runs in (("random", n), ("extreme", n_extreme)):
            if law is not None and kind == "extreme":
                continue
            mc = monte_carlo(design, runs=runs, seed=seed, update_law=law, progress=progress,
                             client=client, kind=kind)
            out += _mc_rows(design, mc, mc.update_law, form, kind)
            if law is None:
                worst = max(worst, mc.worst.get("position", 0.0))
                e = mc.worst.get("velocity", [0.0, 0.0])
                worst_e = [max(worst_e[i], float(e[i])) for i in range(2)]
    out.append(_tightness(cert, worst, worst_e, "tightness: certified position bound / the worst "
                          "position error found (the random and extreme runs of the certified "
                          "law)", "the Monte Carlo's runs"))
    return out


def _tightness(cert, worst: float, worst_e, name: str, what: str) -> Check:
    """The tightness row: the certified bounds over the worst errors found."""
    ratio = cert.position_bound / worst if worst > 0 else math.inf
    e_ratio = [cert.velocity_bound[i] / worst_e[i] if worst_e[i] > 0 else math.inf
               for i in range(2)]
    return Check(name, cert.position_bound, worst, worst <= cert.position_bound * (1 + BOUND_TOL),
                 "corrected", f"ratio {ratio:.3g} (the goal is at most 2); the velocity bounds "
                 f"E_v, E_w over the worst |e_v|, |e_w|: {e_ratio[0]:.3g}, {e_ratio[1]:.3g}"
                 f" ({what})",
                 extra={"ratio": ratio, "velocity_ratio": e_ratio, "worst_velocity": worst_e})


def _worst_case_checks(design: GainDesign, n: int, seed: int, mc_tightness: Check) -> list[Check]:
    """The worst-case search's rows and the tightness over every search."""
    cert = design.certificate
    found = worst_case_search(design, runs=n, seed=seed)
    w = found.worst
    what = (f"{found.runs} runs of {found.horizon} samples: {n} extreme runs, each pushed "
            "towards each of ||r~||, +-e_v, +-e_w by gradient ascent on the noise, the slip and "
            "the initial weights (a search: a lower bound on the worst case)")
    common = dict(form="corrected", runs=found.runs)
    rows = [("position bound", cert.position_bound, w.get("position", math.nan), "position")]
    for ch, sfx in enumerate(("v", "w")):
        rows.append((f"velocity bound e_{sfx}", cert.velocity_bound[ch],
                     w.get("velocity", [math.nan] * 2)[ch], f"velocity_{sfx}"))
    law = design.settings.update_law
    out = [Check(f"worst-case search ({law} law): {name}", float(theory), float(sim),
                 found.per_check[key] == 0, violations=found.per_check[key], note=what,
                 **common) for name, theory, sim, key in rows]
    out.append(Check(f"worst-case search ({law} law): every certified bound and the premise",
                     0.0, float(found.violations), found.holds, violations=found.violations,
                     note=f"violations per check: {found.per_check}; a count, not a random "
                     "sample", extra={"targets": found.to_dict()["targets"]}, **common))
    worst = max(mc_tightness.simulated, w.get("position", 0.0))
    worst_e = [max(mc_tightness.extra["worst_velocity"][i], w.get("velocity", [0.0] * 2)[i])
               for i in range(2)]
    out.append(_tightness(cert, worst, worst_e, "tightness over every search: certified bounds / "
                          "the worst errors of the Monte Carlo and the worst-case search",
                          "the largest of both"))
    return out


def validate(design: GainDesign | None = None, n_monte_carlo: int = 10000, seed: int = 0,
             progress=None, client=None, n_worst_case: int = 256) -> ValidationResult:
    """Run every theory-vs-simulation check.

    Parameters
    ----------
    design : GainDesign, optional
        The synthesized design to check (default: :func:`rbfanalysis.synthesize` of the default
        spec).
    n_monte_carlo : int
        Runs of the Monte Carlo of the design's covered set (>= 1); each is repeated with the
        gradient law for comparison.
    seed : int
        Seed of the Monte Carlo draws (>= 0).
    progress : callable, optional
        Called with the number of Monte Carlo runs done after each chunk.
    client : distributed.Client or str, optional
        Run the Monte Carlo's batches on a Dask cluster (same numbers as in-process).
    n_worst_case : int
        Base runs of the worst-case search (>= 1;
        :func:`rbfanalysis.validation.adversary.worst_case_search`).

    Returns
    -------
    ValidationResult

    Raises
    ------
    ValueError
        For a bad ``n_monte_carlo``, ``seed`` or ``n_worst_case``, or an infeasible design.
    """
    n_monte_carlo = integer("n_monte_carlo", n_monte_carlo, 1)
    n_worst_case = integer("n_worst_case", n_worst_case, 1)
    seed = integer("seed", seed, 0)
    if design is None:
        design = synthesize(DEFAULT_SPEC)
    if not isinstance(design, GainDesign):
        raise ValueError("design must be a GainDesign (the spec was infeasible)")
    robot = design.spec.robot
    gains_list = [("designed", design.gains), ("paper", PAPER_GAINS)]
    checks = []
    checks += _velocity_checks(design)
    checks += _position_checks(robot, gains_list, e_max=0.05)
    checks += _noise_checks(design)
    checks += _decay_checks(robot, gains_list)
    checks += _linear_checks(robot, PAPER_GAINS)
    checks += _designed_linear_checks(design)
    checks += _paper_experiment_checks(design)
    checks += _monte_carlo_checks(design, n_monte_carlo, seed, progress, client)
    checks += _worst_case_checks(design, n_worst_case, seed, checks[-1])
    return ValidationResult(tuple(checks), design)
