"""The results of a synthesis (:func:`rbfanalysis.synthesize`): a certified design
(:class:`GainDesign`) or what a spec must relax (:class:`InfeasibleDesign`), and the choices a
design takes with their reasons: the weight bound W, the tanh sign of (7), no delay predictor.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..model.params import Gains
from ..model.trajectories import circle
from ..simulation.coverage import start_on
from ..simulation.scenario import Scenario, scenario_to_dict
from .bounds import ControllerSettings
from .certificate import Certificate
from .model_error import steady_model_error
from .spec_file import spec_to_dict
from .spec import DesignSpec

__all__ = ["GAIN_NAMES", "WEIGHT_BOUND_FACTOR", "SolverInfo", "Relaxation", "GainDesign",
           "InfeasibleDesign", "default_weight_bound", "predictor_choice", "reference_limits",
           "design_scenario", "spec_to_dict"]

GAIN_NAMES = ("k_x", "k_y", "l_x", "l_y", "k_v", "k_w", "eta")
"""The gains the program chooses."""
WEIGHT_BOUND_FACTOR = 1.0
"""Default W: this times the steady model error over sqrt(M) (see :func:`default_weight_bound`)."""


def default_weight_bound(spec: DesignSpec) -> tuple[float, float]:
    """The radius W of the projection per channel, ``W = f_steady / sqrt(M)``.

    With every activation at 1 the M neurons can then output the largest model error on the
    steady circle (:func:`rbfanalysis.design.steady_model_error`), no more. A larger W gives the
    compensator more authority and the certificate a larger hypothesis ``u_bar = f_bar + W
    sqrt(M)``; the spec's ``weight_bound`` overrides it.

    Parameters
    ----------
    spec : DesignSpec
        Its ``weight_bound`` (returned as it is when given), ``M`` and the covered set.

    Returns
    -------
    tuple of 2 float
        W of the v and omega channels, command units (m/s, rad/s), times
        :data:`WEIGHT_BOUND_FACTOR`.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> rbf.design.default_weight_bound(rbf.DEFAULT_SPEC.replace(weight_bound=(0.02, 0.03)))
    (0.02, 0.03)
    """
    if spec.weight_bound is not None:
        return spec.weight_bound
    f = steady_model_error(spec)
    return tuple(WEIGHT_BOUND_FACTOR * fi / math.sqrt(spec.M) for fi in f)


def predictor_choice(spec: DesignSpec, gains: Gains) -> tuple[str, str]:
    """Whether the design takes a delay predictor, and why.

    A predictor over d samples makes the nominal velocity loop ``v(k+1) = alpha v(k) +
    u(k-d)/Omega_1`` with the inverse dynamics on the predicted state exact for a delay of
    exactly d; for a shorter actual delay the loop is ``[[alpha(1 - k - alpha), -(k + alpha)],
    [-(k + alpha) alpha, -(k + alpha)]]`` (d = 1 on an undelayed robot), unstable for the
    Pioneer's alpha. The spec covers delays 0 to ``delay_steps``, so the design takes none.

    Parameters
    ----------
    spec : DesignSpec
        Its ``delay_steps`` and the robot's Omega (``alpha = Omega_4 / Omega_1``).
    gains : Gains
        Its ``k_v`` (the k of the loop above).

    Returns
    -------
    choice : str
        Always ``"none"``.
    reason : str
        Why, with the spectral radius of the loop above when the spec has a delay.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> rbf.design.predictor_choice(rbf.DEFAULT_SPEC.replace(delay_steps=0), rbf.PAPER_GAINS)
    ('none', 'no command delay to predict')
    """
    if spec.delay_steps == 0:
        return "none", "no command delay to predict"
    Om = spec.robot.Omega
    alpha, k = Om[3] / Om[0], gains.k_v
    A = np.array([[alpha * (1 - k - alpha), -(k + alpha)], [-(k + alpha) * alpha, -(k + alpha)]])
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    return "none", (f"a one-sample predictor would make the nominal velocity loop at delay 0 "
                    f"{'unstable' if rho >= 1 else 'stable'} (spectral radius {rho:.3g}); the "
                    f"spec covers delays 0 to {spec.delay_steps}")


def tanh_choice(spec: DesignSpec) -> tuple[tuple[int, ...], str]:
    """The tanh signs to try, and why. With a command delay of d >= 1 samples and perfect
    velocity tracking the position loop of (7) is ``r~(k+1) = r~(k) - (1 + s k) r~(k-1)`` (d = 1):
    for s = +1 the product of the roots of ``z^2 - z + 1 + k`` is 1 + k > 1, unstable for every
    k > 0; so the printed sign is tried only without delay."""
    if spec.tanh_sign is not None:
        return (spec.tanh_sign,), "given by the spec"
    if spec.delay_steps >= 1:
        return (-1,), ("-1: with the printed +1 and one sample of delay the kinematic loop has "
                       "the characteristic polynomial z^2 - z + 1 + k, roots of modulus "
                       "sqrt(1 + k) > 1 for every k")
    return (1, -1), "the better certified objective of +1 and -1"


# --- results -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SolverInfo:
    """What the solver reported (over all the solves of a synthesis).

    Parameters
    ----------
    status : str
        IPOPT's ``return_status`` of the program's last solve (not of the relaxed program that
        explains an infeasible spec; ``"unknown"`` when IPOPT reported none).
    success : bool
        Whether the synthesis's program solved (False: the spec was reported infeasible).
    iterations : int
        IPOPT iterations, summed over the solves (-1 where a single solve reported none).
    time : float
        Wall time of the solves, s.
    solves : int
        Number of IPOPT solves (the robust rounds and the relaxed program count).
    """

    status: str
    success: bool
    iterations: int
    time: float
    solves: int = 1

    def to_dict(self) -> dict:
        """JSON-ready (the DESIGN contract's ``solver``).

        Returns
        -------
        dict
            The fields by name: ``status``, ``success``, ``iterations``, ``time``, ``solves``.
        """
        return asdict(self)


@dataclass(frozen=True)
class Relaxation:
    """A condition that the spec must relax, by how much, and in words.

    Parameters
    ----------
    condition : str
        The condition's name (as in the certificate), or ``"solver"``, ``"robust stability"``,
        ``"command noise"`` where no single condition is to blame.
    by : float
        How much it must be relaxed, in the condition's units (NaN where no amount is known).
    advice : str
        What to change in the spec, in words.
    """

    condition: str
    by: float
    advice: str

    def to_dict(self) -> dict:
        """JSON-ready (an entry of the infeasible design's ``relax``).

        Returns
        -------
        dict
            The fields by name: ``condition``, ``by``, ``advice``.
        """
        return asdict(self)


@dataclass(frozen=True, eq=False)
class GainDesign:
    """A synthesized design: the gains, the controller settings, the certificate and how it was
    obtained.

    Attributes
    ----------
    spec : DesignSpec
    gains : Gains
        Including ``weight_bound``.
    settings : ControllerSettings
        The tanh sign, the weight bound and the learning law.
    certificate : Certificate
    solver : SolverInfo
    choices : dict
        The choices the synthesis took and why (``tanh_sign``, ``predictor``).
    uncertainty_checked : tuple of int
        Points added as robust-stability constraints per round.
    """

    spec: DesignSpec
    gains: Gains
    settings: ControllerSettings
    certificate: Certificate
    solver: SolverInfo
    choices: dict = field(default_factory=dict)
    uncertainty_checked: tuple = ()

    @property
    def u_bar(self) -> float:
        """The larger channel's hypothesis bound ``f_bar + W sqrt(M)`` (command units)."""
        return max(self.certificate.u_bar)

    @property
    def predictor(self) -> str:
        """``"none"``: the design takes no delay predictor (see :func:`predictor_choice`; the
        reason is ``choices["predictor"]``)."""
        return "none"

    def scenario(self, **overrides) -> Scenario:
        """A scenario that runs the design's whole controller.

        Its gains (and weight bound), learning law, tanh sign, the spec's robot and reference;
        the robot's command delay and position noise of the spec (bounded as the certificate
        covers); no payload, friction or slip unless given in ``overrides``. It starts in the
        certificate's initial set (on the reference, at the velocities (7) commands there:
        :func:`rbfanalysis.simulation.coverage.initial_state`) and carries the covered set
        (``covered``): a run of it outside the set gives a ``CoverageWarning``.

        Parameters
        ----------
        **overrides
            Any :class:`rbfanalysis.Scenario` field, by name (``disturbances`` replaces the
            delay and noise above as a whole).

        Returns
        -------
        Scenario

        Raises
        ------
        ValueError
            If an override is out of range (the scenario's validation).
        TypeError
            If an override names no field of :class:`rbfanalysis.Scenario`.
        """
        spec = self.spec
        pm = self.certificate.premise
        covered = spec.covered_set(None if pm is None else (pm.V, pm.W))
        traj = circle(spec.radius, spec.rate)
        start = start_on(traj, spec.robot)
        base = dict(robot=spec.robot, trajectory=traj, controller="rbf", gains=self.gains,
                    tanh_sign=self.settings.tanh_sign, update_law=self.settings.update_law,
                    disturbances=spec.disturbances(), covered=covered, initial_state=start)
        base.update(overrides)
        return Scenario(**base)

    def to_dict(self) -> dict:
        """The JSON payload of ``rbfanalysis design``.

        Returns
        -------
        dict
            The DESIGN contract's ``gains`` (without ``eta``), ``eta``, ``certificate``
            (:meth:`Certificate.to_dict`) and ``solver``; also ``certificate_holds``,
            ``velocity_ball`` and ``position_bound`` (the certified bounds), ``bounds``
            (:meth:`Certificate.bounds_dict`), ``approx_error_bound`` (:attr:`u_bar`),
            ``conditions_form``, ``feasible`` (True), the controller settings ``update_law``,
            ``tanh_sign``, ``delay_steps``, ``weight_bound``, ``predictor``, ``choices``,
            ``controller_scenario`` (:meth:`scenario` as a scenario file's dict), and ``spec``
            (:func:`~rbfanalysis.design.spec_to_dict`: what a campaign of the design file
            draws from).
        """
        g, cert = self.gains, self.certificate
        return {"gains": {n: getattr(g, n) for n in GAIN_NAMES if n != "eta"},
                "eta": g.eta, "certificate": cert.to_dict(), "certificate_holds": cert.holds,
                "velocity_ball": list(cert.velocity_bound), "position_bound": cert.position_bound,
                "bounds": cert.bounds_dict(), "approx_error_bound": self.u_bar,
                "conditions_form": self.spec.conditions, "solver": self.solver.to_dict(),
                "feasible": True, "update_law": self.settings.update_law,
                "tanh_sign": self.settings.tanh_sign, "delay_steps": self.spec.delay_steps,
                "weight_bound": list(self.settings.weight_bound), "predictor": self.predictor,
                "choices": dict(self.choices),
                "controller_scenario": scenario_to_dict(self.scenario()),
                "spec": spec_to_dict(self.spec)}

    def __repr__(self) -> str:
        g = self.gains
        return (f"GainDesign(k_x={g.k_x:.4g}, k_y={g.k_y:.4g}, k_v={g.k_v:.4g}, "
                f"k_w={g.k_w:.4g}, eta={g.eta:.4g}, tanh_sign={self.settings.tanh_sign}, "
                f"certificate={self.certificate!r})")


@dataclass(frozen=True, eq=False)
class InfeasibleDesign:
    """No gains meet the spec: what must be relaxed, and by how much.

    Parameters
    ----------
    spec : DesignSpec
        The spec that no design meets.
    relaxations : tuple of Relaxation
        What to relax (at least one).
    solver : SolverInfo
        What the solver reported.
    u_bar : float
        The larger channel's hypothesis bound ``f_bar + W sqrt(M)`` where a solution was found
        and its certificate failed, command units; NaN otherwise.
    """

    spec: DesignSpec
    relaxations: tuple[Relaxation, ...]
    solver: SolverInfo
    u_bar: float = math.nan

    def to_dict(self) -> dict:
        """JSON-ready (``feasible: false`` and the relaxations).

        Returns
        -------
        dict
            ``feasible`` (False), ``gains`` and ``eta`` (None), ``certificate`` (empty), ``relax``
            (:meth:`Relaxation.to_dict` of each), ``approx_error_bound`` (:attr:`u_bar`) and
            ``solver``.
        """
        return {"feasible": False, "gains": None, "eta": None, "certificate": [],
                "relax": [r.to_dict() for r in self.relaxations],
                "approx_error_bound": self.u_bar, "solver": self.solver.to_dict()}

    def __repr__(self) -> str:
        return f"InfeasibleDesign(relax={[r.condition for r in self.relaxations]})"


# --- infeasibility explained ---------------------------------------------------------------------

def _robust_advice(extra, stability: bool = True) -> list[Relaxation]:
    """Advice for the constraints the robust rounds added (they cannot be relaxed by slacks):
    the command noise whenever it was constrained (it is only where it failed); the robust
    stability (constrained from the start) only with ``stability``."""
    kinds = sorted({getattr(c, "kind", "") for c in extra} - {""})
    out = []
    if stability and any(k.startswith("stability") for k in kinds):
        out.append(Relaxation("robust stability", math.nan, (
            "the linearized loop had to be kept stable at points of the uncertainty set ("
            + "; ".join(k for k in kinds if k.startswith("stability")) + "): if that excludes "
            "every design, reduce delay_steps, theta_rel_error or payload_range")))
    if any(k.startswith("noise") for k in kinds):
        out.append(Relaxation("command noise", math.nan, (
            "the command noise (H2) had to be kept within its limit ("
            + "; ".join(k for k in kinds if k.startswith("noise")) + "): raise "
            "command_noise_limit or lower position_noise")))
    return out


def reference_limits(spec: DesignSpec) -> tuple[Relaxation, ...]:
    """The relaxations that no gains can avoid: a reference circle whose steady body velocities
    (with the premise's margin) reach the robot's limits ``v_max``, ``w_max``; empty when the
    reference is within them.

    Parameters
    ----------
    spec : DesignSpec

    Returns
    -------
    tuple of Relaxation
        One per velocity beyond its limit, ``by`` the excess (m/s, rad/s).
    """
    (v_lo, v_hi), (w_lo, w_hi) = spec.velocity_box
    out = []
    for name, lo, hi, limit, unit in (("v", v_lo, v_hi, spec.robot.v_max, "m/s"),
                                      ("w", w_lo, w_hi, spec.robot.w_max, "rad/s")):
        need = max(abs(lo), abs(hi))
        if need >= limit:
            out.append(Relaxation(
                f"reference |{name}| + velocity_margin < {name}_max", need - limit,
                f"the circle of radius {spec.radius:g} m at {spec.rate:g} rad/s needs |{name}| "
                f"up to {need:.4g} {unit} (with the velocity_margin), above the robot's "
                f"{name}_max = {limit:g} {unit}: no gains can follow it; reduce radius or rate"))
    return tuple(out)


def explain_infeasible(spec: DesignSpec, sv, forms, info, extra=()) -> InfeasibleDesign:
    """What the relaxed program had to relax, in words."""
    if sv is None:
        return InfeasibleDesign(spec, (Relaxation(
            "solver", math.nan, "no gains meet the spec, and the relaxed program (targets may "
            f"be exceeded) did not solve either (IPOPT: {info.status}); the robust-stability or "
            "noise constraints of the uncertainty set may exclude every design: reduce "
            "delay_steps, theta_rel_error or payload_range"),) + tuple(_robust_advice(extra)),
            info)
    out = _robust_advice(extra, stability=False)
    for f, s in zip(forms, sv):
        if s <= 1e-6 or not f.relaxable:
            continue
        if f.name.startswith("position ultimate bound"):
            needed = f.limit + s
            advice = (f"the certified bound cannot go below about {needed:.4g} m here: raise "
                      f"position_bound_target to {needed:.4g} m, or cover less (noise, slip, "
                      "friction, uncertainty, delay)")
        elif f.name.startswith("command"):
            advice = (f"relax '{f.name}' by {s:.4g} (or a largest initial error below "
                      f"{spec.max_initial_error:g} m: the r~/T0 term of (7) is not saturated)")
        else:
            advice = f"relax '{f.name}' by {s:.4g}"
        out.append(Relaxation(f.name, float(s), advice))
    if not any(math.isfinite(r.by) for r in out):
        named = {r.condition for r in out}
        out += [r for r in _robust_advice(extra) if r.condition not in named]
    if not out:
        out.append(Relaxation("solver", math.nan, f"IPOPT reported '{info.status}' and the "
                              "relaxed program needs no relaxation: a numerical failure; try "
                              "another objective or margin"))
    return InfeasibleDesign(spec, tuple(out), info)


def unmet_certificate(spec: DesignSpec, cert: Certificate, info) -> InfeasibleDesign:
    """A solution whose certificate fails (after the robust rounds): what failed, and what to
    relax."""
    out = []
    for c in cert.conditions:
        if c.holds:
            continue
        if "stable over the uncertainty set" in c.name:
            advice = (f"{c.name}: {c.value:.4g} after the robust rounds; reduce delay_steps, "
                      "theta_rel_error or payload_range")
        elif c.name.startswith("std of"):
            advice = (f"{c.name}: {c.value:.4g} > {c.limit:g}; raise command_noise_limit or "
                      "lower position_noise")
        else:
            advice = f"{c.name}: {c.value:.4g} {c.sense} {c.limit:g} fails by {-c.margin:.3g}"
        out.append(Relaxation(c.name, -float(c.margin), advice))
    return InfeasibleDesign(spec, tuple(out), info, max(cert.u_bar))


def design_scenario(design) -> Scenario:
    """The scenario that carries a design's controller: ``design`` itself if it is a
    :class:`~rbfanalysis.Scenario`, else ``design.scenario()``.

    Parameters
    ----------
    design : Scenario or GainDesign
        The design: a scenario, or anything with a ``scenario()`` method returning one.

    Returns
    -------
    Scenario
        The scenario of the design's controller.

    Raises
    ------
    ValueError
        If ``design`` is neither (for example a ``GainDesign`` of a version without
        ``scenario()``).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> rbf.design.design_scenario(rbf.paper_scenario()).t_on
    83.0
    >>> rbf.design.design_scenario(rbf.PAPER_GAINS)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: design must be a Scenario or have a scenario() method ...; got Gains without ...
    """
    if isinstance(design, Scenario):
        return design
    make = getattr(design, "scenario", None)
    if not callable(make):
        raise ValueError(f"design must be a Scenario or have a scenario() method returning one; "
                         f"got {type(design).__name__} without scenario()")
    sc = make()
    if not isinstance(sc, Scenario):
        raise ValueError(f"design.scenario() must return a Scenario; got {type(sc).__name__}")
    return sc
