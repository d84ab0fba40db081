"""What one closed-loop run needs (:class:`Scenario`), its TOML form, and its flat vectors.

A scenario fixes the nominal robot (the controller's model), what makes the simulated robot
differ from it (:mod:`rbfanalysis.model.disturbances`), the reference, the controller stack and its
settings, and the key of its random streams ``(seed, run)``: the noise and slip of (1) and the
network's initial weights and centres each come from their own counter-based stream
(:mod:`rbfanalysis.simulation.streams`), so runs with and without the compensator see the same
disturbances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .._checks import integer, nonnegative, numbers, positive
from .._tables import check_sizes, check_types, describe, load_toml, make, reject_unknown
from ..control.adaptive import Adaptation
from ..control.compensator import UPDATE_LAWS, check_network
from ..control.controllers import (CONTROLLER_KINDS, LEARNING_KINDS, SWITCH_TOL, controller_params,
                                   initial_controller_state)
from ..model.disturbances import Disturbances, Noise, Payload, Slip
from ..model.kernels import FIDELITIES
from ..model.params import PAPER_GAINS, PIONEER_2DX, Gains, RobotParams, read_robot
from ..model.plant import Friction
from ..model.trajectories import Trajectory
from .layout import INPUTS, PARAMS, Structure, carry_layout
from .step import initial_accumulators, pack_controller
from .streams import random_inputs, scenario_network, stream_key

__all__ = ["Scenario", "scenario_from_dict", "scenario_to_dict", "load_scenario"]


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs.

    Parameters
    ----------
    robot : RobotParams
        The nominal robot, the controller's model (the true plant is this with the disturbances).
    disturbances : Disturbances
        Payload, parameter error, friction, slip, noise, saturation, delay.
    trajectory : Trajectory
        The reference r_ref(k).
    controller : str
        ``"kinematic"``, ``"inverse_dynamics"``, ``"rbf"`` or ``"adaptive"``
        (:data:`rbfanalysis.control.CONTROLLER_KINDS`).
    gains : Gains
        Controller gains.
    duration : float
        Simulated time, s (> 0); ``round(duration / T0)`` samples.
    seed : int
        Seed of the noise, slip and network initialisation, in [0, 2^32) (a campaign's seed).
    run : int
        The run's index in its campaign, in [0, 2^32): the streams are keyed by ``(seed, run)``.
    fidelity : str
        ``"euler"``, ``"continuous"`` or ``"kinematic"`` (see :mod:`rbfanalysis.model.plant`).
    substeps : int
        RK4 steps per sample for the continuous plant (>= 1).
    t_on : float
        Switch-on time of the compensator (``"rbf"``) or of the adaptive law (``"adaptive"``),
        s (>= 0).
    initial_state : tuple of 5 float
        ``[r_x, r_y, psi, v, w]`` at k = 0.
    tanh_sign : int
        Sign of the tanh term of (7): +1 (default, printed (7)) or -1.
    update_law : str
        The compensator's learning law, one of :data:`rbfanalysis.control.UPDATE_LAWS` (default
        ``"gradient"``; ``"projection"`` needs a finite ``gains.weight_bound``).
    centre_rate : float, optional
        Learning rate of the centres (default ``0.1 * gains.eta``).
    sign_dv : tuple of 2 float
        ``sign(dv/dv_N)`` per channel (+1 from the model).
    centre_bound : tuple of 2 float
        The box of the centres under ``"projection"``, m/s and rad/s.
    weight_scale : float
        Standard deviation of the initial weights.
    centre_spread : tuple of 2 float
        Half-range of the initial centres for linear (m/s) and angular (rad/s) entries.
    adaptation : Adaptation
        Settings of the adaptive dynamic compensation (used by ``controller="adaptive"``).
    covered : CoveredSet, optional
        What the certificate of the design that made the scenario covers
        (:mod:`rbfanalysis.simulation.coverage`): a run outside it gives a ``CoverageWarning``.
        Not part of the scenario's equality, TOML or batch keys.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> sc = rbf.Scenario(duration=5.0)
    >>> sc.n_steps, sc.controller, sc.update_law
    (50, 'rbf', 'gradient')
    """

    robot: RobotParams = PIONEER_2DX
    disturbances: Disturbances = field(default_factory=Disturbances)
    trajectory: Trajectory = field(default_factory=Trajectory)
    controller: str = "rbf"
    gains: Gains = PAPER_GAINS
    duration: float = 100.0
    seed: int = 0
    run: int = 0
    fidelity: str = "euler"
    substeps: int = 10
    t_on: float = 0.0
    initial_state: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    tanh_sign: int = 1
    update_law: str = "gradient"
    centre_rate: float | None = None
    sign_dv: tuple[float, float] = (1.0, 1.0)
    centre_bound: tuple[float, float] = (1.0, 3.0)
    weight_scale: float = 1e-3
    centre_spread: tuple[float, float] = (0.2, 0.5)
    adaptation: Adaptation = field(default_factory=Adaptation)
    covered: object | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        for name, cls in (("robot", RobotParams), ("disturbances", Disturbances),
                          ("trajectory", Trajectory), ("gains", Gains),
                          ("adaptation", Adaptation)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} must be a {cls.__name__}; got "
                                 f"{type(getattr(self, name)).__name__}")
        duration = positive("duration", self.duration)
        object.__setattr__(self, "duration", duration)
        if round(duration / self.robot.T0) < 1:
            raise ValueError(f"duration must cover at least one sample of {self.robot.T0} s")
        for name, value in zip(("seed", "run"), stream_key(self.seed, self.run)):
            object.__setattr__(self, name, value)
        if self.fidelity not in FIDELITIES:
            raise ValueError(f"fidelity must be one of {FIDELITIES}; got {self.fidelity!r}")
        object.__setattr__(self, "substeps", integer("substeps", self.substeps, 1))
        object.__setattr__(self, "t_on", nonnegative("t_on", self.t_on))
        x0 = numbers("initial_state", self.initial_state, 5, lambda name, v: v)
        if not all(math.isfinite(v) for v in x0):
            raise ValueError(f"initial_state must be 5 finite numbers; got {self.initial_state!r}")
        object.__setattr__(self, "initial_state", x0)
        for name in ("sign_dv", "centre_bound", "centre_spread"):
            object.__setattr__(self, name, numbers(name, getattr(self, name), 2,
                                                   lambda nm, v: v))
        if self.centre_rate is not None:
            object.__setattr__(self, "centre_rate", nonnegative("centre_rate", self.centre_rate))
        object.__setattr__(self, "weight_scale", nonnegative("weight_scale", self.weight_scale))
        if self.update_law not in UPDATE_LAWS:
            raise ValueError(f"update_law must be one of {UPDATE_LAWS}; got {self.update_law!r}")
        # the controller settings are validated where the controller's parameters are made
        self.controller_parameters()
        check_network(self.weight_scale, self.centre_spread)

    @property
    def n_steps(self) -> int:
        """Number of samples N."""
        return int(round(self.duration / self.robot.T0))

    @property
    def key(self) -> tuple[int, int]:
        """The key ``(seed, run)`` of the run's streams (:mod:`rbfanalysis.simulation.streams`)."""
        return self.seed, self.run

    @property
    def true_robot(self) -> RobotParams:
        """The simulated robot: nominal theta with payload and parameter error."""
        return self.robot.with_theta(self.disturbances.true_theta(self.robot.theta))

    @property
    def structure(self) -> Structure:
        """What fixes the shapes of the compiled run (shared by the scenarios of a batch)."""
        g = self.gains
        return Structure(g.M, g.t_a, g.t_b, self.disturbances.delay, self.fidelity,
                         int(self.substeps))

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            New values of fields, by name (validated as on construction).

        Returns
        -------
        Scenario
        """
        return replace(self, **changes)

    def controller_arguments(self) -> tuple:
        """What the controller's parameters depend on.

        Returns
        -------
        tuple
            The arguments of :func:`rbfanalysis.controller_params`: nominal robot, gains,
            controller, tanh sign, learning law, centre rate, ``sign_dv``, centre bound,
            adaptation.
        """
        return (self.robot, self.gains, self.controller, self.tanh_sign, self.update_law,
                self.centre_rate, self.sign_dv, self.centre_bound, self.adaptation)

    def controller_parameters(self) -> dict:
        """The scalar parameters of the controller stack (the nominal model's).

        Returns
        -------
        dict
            :func:`rbfanalysis.controller_params` of the scenario's nominal robot, gains and laws.
        """
        return controller_params(*self.controller_arguments())

    def parameters(self, acc_start: int = 0, controller: dict | None = None) -> np.ndarray:
        """The numeric parameters of the run, laid out as
        :data:`rbfanalysis.simulation.layout.PARAMS`; metrics accumulate from sample ``acc_start``
        on.

        Parameters
        ----------
        acc_start : int
            First sample of the accumulated metrics.
        controller : dict, optional
            :meth:`controller_parameters` when already known (a batch computes them once per
            group of scenarios with the same :meth:`controller_arguments`).

        Returns
        -------
        ndarray
            The flat parameter vector of the compiled step: :meth:`plant_parameters`,
            ``acc_start`` and the controller's part.
        """
        ctrl = self.controller_parameters() if controller is None else controller
        return np.array(PARAMS.pack({**self.plant_parameters(), "acc_start": float(acc_start),
                                     **ctrl}), dtype=float)

    def plant_parameters(self) -> dict:
        """The plant's part of :meth:`parameters`.

        Returns
        -------
        dict
            ``theta`` (the nominal theta with payload and parameter error), ``friction``,
            ``slip_ratio`` and ``limits`` (``v_max``, ``w_max``; infinite without saturation).
        """
        d = self.disturbances
        limits = (self.robot.v_max, self.robot.w_max) if d.saturation else (math.inf,) * 2
        return {"theta": d.true_theta(self.robot.theta), "friction": d.friction.as_tuple(),
                "slip_ratio": d.slip.ratio, "limits": limits}

    def inputs(self, out: np.ndarray | None = None) -> np.ndarray:
        """The input sequences (N, 14), laid out as :data:`rbfanalysis.simulation.layout.INPUTS`:
        ``r_ref(k..k+2)``, noise, body-frame slip, switch-on flag.

        Written channel by channel into ``out`` of shape (14, N) when given; the result is the
        (N, 14) transposed view.

        Parameters
        ----------
        out : ndarray (14, N), optional
            Where to write the channels.

        Returns
        -------
        ndarray (N, 14)
        """
        N, T0 = self.n_steps, self.robot.T0
        if out is None:
            out = np.empty((INPUTS.size, N))
        sl = INPUTS.slices
        ref = self.trajectory.samples(N, T0)
        for j, name in enumerate(("ref0", "ref1", "ref2")):
            out[sl[name]] = ref[j:N + j].T
        (sn, bn), (ss, bs) = self.disturbances.random_channels()
        random_inputs([self.key], np.concatenate([sn, ss])[None], [[bn] * 5 + [bs] * 2], N,
                      out[sl["noise"].start:sl["slip_body"].stop, None])
        out[sl["on"]] = self.switch_on(N)
        return out.T

    def switch_on(self, n_steps: int):
        """The switch-on flag of the learning law per sample (0 for the stacks without one).

        Parameters
        ----------
        n_steps : int
            Number of samples.

        Returns
        -------
        ndarray of bool (n_steps,) or float
            True from ``t_on`` on for the learning stacks
            (:data:`rbfanalysis.control.LEARNING_KINDS`), else 0.0.
        """
        if self.controller not in LEARNING_KINDS:
            return 0.0
        return np.arange(n_steps) * self.robot.T0 >= self.t_on - SWITCH_TOL

    def initial_carry(self) -> np.ndarray:
        """The carried state at k = 0 (:func:`rbfanalysis.simulation.layout.carry_layout`).

        Returns
        -------
        ndarray
            The flat carried state: plant state, delay lines, sample counter, controller state
            (seeded initial network), accumulators.
        """
        st = self.structure
        W, C = scenario_network(self)
        cs = initial_controller_state(st, W.tolist(), C.tolist(), self.robot.theta)
        acc = {f"acc_{name}": value for name, value in initial_accumulators().items()}
        return np.array(carry_layout(st).pack({
            "x": self.initial_state, "buf_cmd": [0.0] * (2 * st.delay),
            "buf_vN": [0.0] * (2 * st.delay), "k": 0.0, **pack_controller(cs), **acc}),
            dtype=float)


# --- TOML scenarios ------------------------------------------------------------------------------

MAX_SAMPLES = 10 ** 12
"""The most samples a scenario file may ask for (a run of 1e11 s; far beyond any memory)."""
SIZE_LIMITS = {"gains.M": 10 ** 6, "gains.t_a": 1000, "gains.t_b": 1000,
               "disturbances.delay": 1000, "substeps": 1000}
"""The largest sizes a scenario file may ask for: a Scenario allocates its network, pattern and
delay line when it is made (M = 1e8 neurons takes 40 s and gigabytes before any run), and the
run traces substeps RK4 steps per sample."""


def scenario_from_dict(data: dict) -> Scenario:
    """A :class:`Scenario` from a dict (the parsed TOML); unknown fields (with the nearest known
    name), values of the wrong type and values out of range raise.

    Required: ``duration`` and a ``[trajectory]`` table with ``kind``; the other fields default to
    those of :class:`Scenario`. ``robot`` is a preset name (``"pioneer_2dx"``, ...) or a table
    (``preset`` plus overrides of RobotParams fields); ``[trajectory]`` overrides
    :class:`rbfanalysis.Trajectory` fields; ``[gains]`` overrides :data:`rbfanalysis.PAPER_GAINS`;
    ``[disturbances]`` may hold ``payload``, ``friction``, ``slip``, ``noise`` tables and
    ``param_error``, ``saturation``, ``delay``; ``[adaptation]`` overrides
    :class:`rbfanalysis.Adaptation` fields. A ``t_on`` at or after the end of the run of a learning
    controller is refused (it would never switch on).

    Parameters
    ----------
    data : dict
        The parsed TOML document.

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        Naming the field that is unknown, of the wrong type or out of range.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> sc = rbf.scenario_from_dict({"duration": 5.0, "trajectory": {"kind": "line"}})
    >>> sc.trajectory.kind, sc.n_steps
    ('line', 50)
    >>> rbf.scenario_from_dict({"trajectory": {"kind": "line"}})
    Traceback (most recent call last):
    ...
    ValueError: missing field: duration (a scenario needs duration and trajectory.kind; ...)
    >>> rbf.scenario_from_dict({"duraton": 5.0})
    Traceback (most recent call last):
    ...
    ValueError: unknown field duraton (did you mean duration?) (accepted: adaptation, ...)
    """
    if not isinstance(data, dict):
        raise ValueError(f"a scenario must be a table; got {describe(data)}")
    data = dict(data)
    known = [f.name for f in fields(Scenario) if f.name != "covered"]
    if "update_sign" in data:
        raise ValueError("unknown field update_sign (renamed update_law: 'gradient', 'printed' "
                         "or 'projection')")
    reject_unknown(data, known)
    required = "a scenario needs duration and trajectory.kind; every other field is optional"
    for req in ("duration", "trajectory"):
        if req not in data:
            raise ValueError(f"missing field: {req} ({required})")
    if not isinstance(data["trajectory"], dict):
        raise ValueError(f"trajectory must be a table; got {describe(data['trajectory'])}")
    if "kind" not in data["trajectory"]:
        raise ValueError(f"missing field: trajectory.kind ({required})")
    check_types(Scenario, data, skip=("robot",))
    for key, accepted in (("controller", CONTROLLER_KINDS), ("update_law", UPDATE_LAWS),
                          ("fidelity", FIDELITIES)):
        if key in data and data[key] not in accepted:
            raise ValueError(f"{key} must be one of {accepted}; got {data[key]!r}")
    check_sizes(data, SIZE_LIMITS)
    kw = {"robot": read_robot(data.pop("robot", "pioneer_2dx"))}
    duration = data["duration"]
    if math.isfinite(duration) and duration / kw["robot"].T0 > MAX_SAMPLES:
        raise ValueError(f"duration must be at most {MAX_SAMPLES * kw['robot'].T0:g} s; got "
                         f"{duration!r}")
    kw["trajectory"] = make(Trajectory, data.pop("trajectory"), "trajectory")
    gains = data.pop("gains", {})
    if not isinstance(gains, dict):
        raise ValueError(f"gains must be a table; got {describe(gains)}")
    merged = {f.name: getattr(PAPER_GAINS, f.name) for f in fields(Gains)}
    merged.update(gains)
    kw["gains"] = make(Gains, merged, "gains")
    dist = data.pop("disturbances", {})
    if not isinstance(dist, dict):
        raise ValueError(f"disturbances must be a table; got {describe(dist)}")
    dist = dict(dist)
    reject_unknown(dist, [f.name for f in fields(Disturbances)], "disturbances.")
    for name, cls in (("payload", Payload), ("friction", Friction), ("slip", Slip),
                      ("noise", Noise)):
        if name in dist:
            dist[name] = make(cls, dist[name], f"disturbances.{name}")
    kw["disturbances"] = make(Disturbances, dist, "disturbances")
    if "adaptation" in data:
        kw["adaptation"] = make(Adaptation, data.pop("adaptation"), "adaptation")
    kw.update(data)
    try:
        scenario = Scenario(**kw)
    except (TypeError, OverflowError) as exc:
        raise ValueError(f"scenario: {exc}") from None
    if scenario.controller in LEARNING_KINDS and scenario.t_on >= scenario.duration:
        raise ValueError(f"t_on = {scenario.t_on:g} s is at or after the end of the run "
                         f"(duration {scenario.duration:g} s): the {scenario.controller} "
                         "controller would never switch on")
    return scenario


def _table(obj) -> dict:
    """A dataclass's fields as a plain table (tuples as lists, infinite values left out: they
    are the fields' defaults, and JSON has no infinity)."""
    out = {}
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, tuple):
            value = [list(v) if isinstance(v, tuple) else v for v in value]
        if isinstance(value, float) and math.isinf(value):
            continue
        if isinstance(value, list) and any(isinstance(v, float) and math.isinf(v) for v in value):
            continue
        out[f.name] = value
    return out


def scenario_to_dict(scenario: Scenario) -> dict:
    """The plain-dict (TOML and JSON) form of a scenario: ``scenario_from_dict`` of it gives the
    same scenario back.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    dict

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> sc = rbf.Scenario(duration=5.0, tanh_sign=-1)
    >>> rbf.scenario_from_dict(rbf.scenario_to_dict(sc)) == sc
    True
    """
    d = scenario.disturbances
    dist = {"param_error": list(d.param_error), "friction": _table(d.friction),
            "slip": _table(d.slip), "noise": _table(d.noise), "saturation": d.saturation,
            "delay": d.delay}
    if d.payload is not None:
        dist["payload"] = _table(d.payload)
    out = {"robot": _table(scenario.robot), "disturbances": dist,
           "trajectory": _table(scenario.trajectory), "gains": _table(scenario.gains),
           "adaptation": _table(scenario.adaptation)}
    for f in fields(Scenario):
        if f.name in out or f.name == "covered":
            continue
        value = getattr(scenario, f.name)
        if value is None:
            continue
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def load_scenario(path) -> Scenario:
    """Read a scenario from a TOML file (see :func:`scenario_from_dict`); never evaluates code.

    Parameters
    ----------
    path : path-like
        The TOML file.

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        If the file cannot be read, is not TOML, or describes no valid scenario.
    """
    return load_toml(path, "scenario", scenario_from_dict)
