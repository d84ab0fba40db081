"""A design read back from its JSON (``rbfanalysis design --json``), for a campaign without a
synthesis, and the canonical hashes by which a campaign names its design and spec.

What the design's Monte Carlo (:mod:`rbfanalysis.validation.montecarlo`) reads of a design is
its spec (the covered set the runs are drawn from), its controller scenario, its certified
bounds (the position bound (54)-(58), the velocity bounds (48)-(53), the hypothesis ``nu_bar``)
and its weight bound: :class:`DesignRecord` holds exactly those, read from the JSON's ``spec``,
``controller_scenario``, ``bounds`` and ``weight_bound``. No equation is evaluated here: the
bounds are the certificate's, as written.

A design and the JSON written from it hash alike (:func:`design_hash`: the canonical JSON of
:data:`DESIGN_KEYS` of :meth:`GainDesign.to_dict`, without the solver's statistics, which differ
between two syntheses of one design), so a campaign started from a spec resumes from the file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from .._files import read_text
from ..design.bounds import ControllerSettings
from ..design.premise import Premise
from ..design.results import GainDesign
from ..design.spec import DesignSpec
from ..design.spec_file import spec_from_dict, spec_to_dict
from ..simulation.scenario import Scenario, scenario_from_dict
from .campaign_store import canonical_hash

__all__ = ["DESIGN_KEYS", "TIMING_KEYS", "RecordedBounds", "DesignRecord", "design_from_dict",
           "load_design_file", "design_hash", "spec_hash"]

DESIGN_KEYS = ("spec", "gains", "eta", "weight_bound", "update_law", "tanh_sign",
               "delay_steps", "bounds", "controller_scenario")
"""The keys of a design's JSON that decide its campaign's runs and their verdicts."""
TIMING_KEYS = ("seconds", "time")
"""Keys left out of a design's hash at any depth: how long its solves took (they differ between
two syntheses of one design)."""


@dataclass(frozen=True)
class RecordedBounds:
    """The certified bounds of a design as its JSON records them (a certificate's share that a
    campaign judges runs by).

    Parameters
    ----------
    position_bound : float
        Certified bound on the position error, m (> 0).
    velocity_bound : tuple of 2 float
        Certified bounds on the velocity errors, m/s and rad/s (> 0).
    nu_bar : tuple of 2 float
        The hypothesis bound in velocity units per sample (> 0).
    premise : Premise or None
        The premise the proofs imply (the widest over the delays, as
        :attr:`Certificate.premise`), or None where the design has no proof.
    """

    position_bound: float
    velocity_bound: tuple[float, float]
    nu_bar: tuple[float, float]
    premise: Premise | None = None

    def __post_init__(self):
        if self.premise is not None and not isinstance(self.premise, Premise):
            raise ValueError(f"premise must be a Premise or None; got "
                             f"{type(self.premise).__name__}")
        for name in ("position_bound", "velocity_bound", "nu_bar"):
            value = getattr(self, name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < 1e300
                       for v in values) or len(values) != (1 if name == "position_bound" else 2):
                raise ValueError(f"bounds.{name} must be "
                                 + ("a number" if name == "position_bound" else "2 numbers")
                                 + f" in (0, 1e300); got {value!r}"[:120])


@dataclass(frozen=True, eq=False)
class DesignRecord:
    """A certified design read from its JSON: what a campaign of it needs, no synthesis.

    Parameters
    ----------
    spec : DesignSpec
        The spec it was synthesized for (the covered set).
    controller : Scenario
        The scenario of the design's controller (:meth:`GainDesign.scenario`).
    settings : ControllerSettings
        Tanh sign, weight bound and learning law.
    certificate : RecordedBounds
        The certified bounds.
    data : dict
        The JSON's :data:`DESIGN_KEYS` (its hash names the design).
    """

    spec: DesignSpec
    controller: Scenario
    settings: ControllerSettings
    certificate: RecordedBounds
    data: dict = field(repr=False)

    def __post_init__(self):
        if not isinstance(self.spec, DesignSpec):
            raise ValueError(f"spec must be a DesignSpec; got {type(self.spec).__name__}")
        if not isinstance(self.controller, Scenario):
            raise ValueError("controller must be a Scenario; got "
                             f"{type(self.controller).__name__}")

    @property
    def gains(self):
        """The controller's gains (with the weight bound)."""
        return self.controller.gains

    def scenario(self, **overrides) -> Scenario:
        """The controller's scenario with ``overrides`` (as :meth:`GainDesign.scenario`: it
        carries the covered set of the spec and the proofs' premise).

        Parameters
        ----------
        **overrides
            Any :class:`rbfanalysis.Scenario` field, by name.

        Returns
        -------
        Scenario
        """
        pm = self.certificate.premise
        covered = self.spec.covered_set(None if pm is None else (pm.V, pm.W))
        return self.controller.replace(**{"covered": covered, **overrides})

    def to_dict(self) -> dict:
        """The JSON keys it was read from (:data:`DESIGN_KEYS`).

        Returns
        -------
        dict
        """
        return dict(self.data)


def design_from_dict(data: dict, where: str = "design") -> DesignRecord:
    """A :class:`DesignRecord` from the JSON of ``rbfanalysis design --json``.

    Parameters
    ----------
    data : dict
        The parsed JSON (a feasible design's, written with its ``spec``).
    where : str
        The name of the source in messages (the file's).

    Returns
    -------
    DesignRecord

    Raises
    ------
    ValueError
        Naming ``where`` and the key that is missing, of the wrong kind or out of range, and
        for an infeasible design.
    """
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a JSON object (the output of `rbfanalysis design "
                         f"--json`); got {type(data).__name__}")
    if data.get("feasible") is False:
        raise ValueError(f"{where} is an infeasible design: there is nothing to run a "
                         "campaign on")
    missing = [k for k in DESIGN_KEYS if k not in data]
    if missing:
        raise ValueError(f"{where} has no {', '.join(repr(k) for k in missing)} (written by "
                         "`rbfanalysis design --json` of this version)")
    try:
        spec = spec_from_dict(data["spec"])
    except ValueError as exc:
        raise ValueError(f"{where}: spec: {exc}") from None
    try:
        controller = scenario_from_dict(data["controller_scenario"])
    except ValueError as exc:
        raise ValueError(f"{where}: controller_scenario: {exc}") from None
    bounds = data["bounds"]
    if not isinstance(bounds, dict):
        raise ValueError(f"{where}: bounds must be a table; got {type(bounds).__name__}")

    def pair(key):
        value = bounds.get(key)
        return tuple(value) if isinstance(value, list) else value

    try:
        cert = RecordedBounds(bounds.get("position_bound"), pair("velocity_bound"),
                              pair("nu_bar"), _premise(bounds.get("proofs") or ()))
    except (ValueError, TypeError, KeyError) as exc:
        raise ValueError(f"{where}: bounds: {exc}"[:300]) from None
    law, sign, W = data["update_law"], data["tanh_sign"], data["weight_bound"]
    if sign not in (1, -1) or isinstance(sign, bool):
        raise ValueError(f"{where}: tanh_sign must be 1 or -1; got {sign!r}"[:160])
    if law != controller.update_law or sign != controller.tanh_sign:
        raise ValueError(f"{where}: update_law and tanh_sign must be those of its "
                         "controller_scenario")
    if not isinstance(W, list) or tuple(W) != tuple(controller.gains.weight_bound or ()):
        raise ValueError(f"{where}: weight_bound must be that of its controller_scenario's "
                         "gains")
    settings = ControllerSettings(sign, tuple(W), law)
    return DesignRecord(spec, controller, settings, cert,
                        {k: data[k] for k in DESIGN_KEYS})


def _premise(proofs) -> Premise | None:
    """The widest premise of the JSON's proofs (by ``W``, then ``V``), as
    :attr:`Certificate.premise` chooses it."""
    pms = [Premise(float(p["premise"]["R"]), float(p["premise"]["R_next"]),
                   tuple(float(e) for e in p["premise"]["E"]), float(p["premise"]["V"]),
                   float(p["premise"]["W"]), float(p["premise"]["Z"]))
           for p in proofs if isinstance(p, dict) and p.get("premise") is not None]
    return max(pms, key=lambda pm: (pm.W, pm.V)) if pms else None


def load_design_file(path) -> DesignRecord:
    """A :class:`DesignRecord` from a design JSON file (:func:`design_from_dict`); never
    evaluates code.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    DesignRecord

    Raises
    ------
    ValueError
        Naming the file, if it cannot be read, is not JSON or holds no design.
    """
    name = str(path)
    _, text = read_text(path, "design")
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ValueError(f"design file {name} is not valid JSON: {exc}"[:300]) from None
    return design_from_dict(data, f"design file {name}")


def design_hash(design) -> str | None:
    """The canonical hash of a design (:data:`DESIGN_KEYS` of its JSON), or None for anything
    that is neither a :class:`GainDesign` nor a :class:`DesignRecord`.

    Parameters
    ----------
    design : GainDesign, DesignRecord or other

    Returns
    -------
    str or None
        64 hex digits.
    """
    if isinstance(design, (GainDesign, DesignRecord)):
        d = design.to_dict()
        return canonical_hash(_without_timings({k: d[k] for k in DESIGN_KEYS}))
    return None


def _without_timings(obj):
    """``obj`` without the keys of :data:`TIMING_KEYS`, at any depth."""
    if isinstance(obj, dict):
        return {k: _without_timings(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, (list, tuple)):
        return [_without_timings(v) for v in obj]
    return obj


def spec_hash(spec) -> str | None:
    """The canonical hash of a spec (:func:`~rbfanalysis.design.spec_to_dict`), None for
    anything else.

    Parameters
    ----------
    spec : DesignSpec or other

    Returns
    -------
    str or None
    """
    return canonical_hash(spec_to_dict(spec)) if isinstance(spec, DesignSpec) else None
