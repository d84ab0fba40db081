"""A design spec as a file: :func:`spec_from_dict` and :func:`load_spec` read the TOML layout
(a ``[robot]`` table and a ``[design]`` table), :func:`spec_to_dict` writes it back (the spec in a
design's JSON, so that a campaign of the file draws from the same covered set). Never evaluates
code. No equation of the paper is implemented here."""

from __future__ import annotations

from dataclasses import fields

from .._tables import (check_types, describe, key_text, load_toml, make, nearest,
                       reject_unknown)
from ..model.params import read_robot
from ..model.plant import Friction
from ..model.disturbances import Slip
from ..model.trajectories import ReferenceClass
from .spec import DesignSpec

__all__ = ["spec_from_dict", "load_spec", "spec_to_dict"]

_SPEC_KEYS = {f.name for f in fields(DesignSpec)} - {"robot"}
_TABLES = {"friction": Friction, "slip": Slip, "references": ReferenceClass}


def spec_from_dict(data: dict) -> DesignSpec:
    """A :class:`DesignSpec` from a plain dict: the TOML layout, a ``[robot]`` table (``preset``
    or ``theta`` and ``a, T0, v_max, w_max``) and a ``[design]`` table with the other fields
    (``[design.friction]``, ``[design.slip]`` and ``[design.references]`` as tables). Unknown
    keys (with the nearest known name) and values of the wrong type are errors.

    Parameters
    ----------
    data : dict
        The parsed TOML document.

    Returns
    -------
    DesignSpec

    Raises
    ------
    ValueError
        Naming the key that is unknown, of the wrong type or out of range.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> rbf.spec_from_dict({"design": {"delay_steps": 1}}).delay_steps
    1
    """
    if not isinstance(data, dict):
        raise ValueError(f"a design spec must be a table; got {describe(data)}")
    unknown = set(data) - {"robot", "design"}
    if unknown:
        key = sorted(unknown, key=str)[0]
        close = nearest(key, ["robot", "design"])
        hint = f" (did you mean [{close}]?)" if close else ""
        raise ValueError(f"unknown table [{key_text(key)}]{hint}; a design spec has the tables "
                         "[robot] "
                         "and [design]")
    robot = read_robot(data.get("robot", "pioneer_2dx"))
    design = data.get("design", {})
    if not isinstance(design, dict):
        raise ValueError(f"design must be a table; got {describe(design)}")
    design = dict(design)
    reject_unknown(design, _SPEC_KEYS, label="design key")
    check_types(DesignSpec, design, "design.")
    for key, cls in _TABLES.items():
        if key in design:
            design[key] = make(cls, design[key], f"design.{key}")
    try:
        return DesignSpec(robot=robot, **design)
    except (TypeError, ValueError) as exc:
        text = str(exc)
        raise ValueError(text if text.startswith(("design", "robot")) else
                         f"design.{text}") from None


def load_spec(path) -> DesignSpec:
    """Read a design spec from a TOML file (see :func:`spec_from_dict`); never evaluates code.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    DesignSpec

    Raises
    ------
    ValueError
        If the file cannot be read, is not TOML, or describes no valid spec.
    """
    return load_toml(path, "spec", spec_from_dict)


def spec_to_dict(spec: DesignSpec) -> dict:
    """The plain-dict (TOML and JSON) form of a spec: :func:`spec_from_dict` of it gives the
    same spec back (every field written, tuples as lists, ``None`` fields left out).

    Parameters
    ----------
    spec : DesignSpec

    Returns
    -------
    dict
        ``{"robot": {...}, "design": {...}}``.

    Raises
    ------
    ValueError
        If ``spec`` is not a :class:`DesignSpec`.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> spec = rbf.DEFAULT_SPEC.replace(delay_steps=0, weight_bound=(0.02, 0.03))
    >>> rbf.spec_from_dict(rbf.design.spec_to_dict(spec)) == spec
    True
    """
    if not isinstance(spec, DesignSpec):
        raise ValueError(f"spec must be a DesignSpec; got {type(spec).__name__}")

    def plain(obj) -> dict:
        out = {}
        for f in fields(obj):
            value = getattr(obj, f.name)
            if value is None or f.name == "robot":
                continue
            out[f.name] = (plain(value) if f.name in _TABLES else
                           list(value) if isinstance(value, tuple) else value)
        return out
    return {"robot": plain(spec.robot), "design": plain(spec)}
