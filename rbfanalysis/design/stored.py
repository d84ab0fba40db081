"""The synthesis's solutions kept on disk, so that a fresh process designs at once: what
:func:`rbfanalysis.synthesize` chose for a spec (the gains, the settings, the solver's report,
the choices and the uncertainty points checked), under the cache directory as
``designs/KEY.json``.

What a stored solution belongs to is its key: the package's version, a hash of every source
file of the package, the versions of CasADi, numpy and sympy, the spec (its repr holds every
field, floats exactly) and the arguments of the synthesis. A stored solution is used only when
its recorded key is this one, and it is never trusted as a certificate: the caller certifies
the stored gains again (the proofs come from their own cache, :mod:`.proof`), and recomputes
them when that certificate does not hold. Infeasible specs are not stored.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

from .._files import write_atomic
from .._version import __version__, source_hash
from ..model.params import Gains
from ..simulation.compiled import cache_root
from .bounds import ControllerSettings
from .results import SolverInfo

__all__ = ["StoredSolution", "solution_key", "load_solution", "store_solution"]

def _library_versions() -> str:
    import casadi
    import numpy
    import sympy

    return f"casadi {casadi.__version__}, numpy {numpy.__version__}, sympy {sympy.__version__}"


def solution_key(spec, robust: bool, max_rounds: int, prove: bool) -> str:
    """What a stored solution belongs to (see the module docstring), as 64 hex digits.

    Parameters
    ----------
    spec : DesignSpec
    robust, max_rounds, prove
        The arguments of :func:`rbfanalysis.synthesize`.

    Returns
    -------
    str
    """
    text = repr((__version__, source_hash(), _library_versions(), spec, bool(robust),
                 int(max_rounds), bool(prove)))
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class StoredSolution:
    """What a stored synthesis chose (the fields of :class:`~rbfanalysis.GainDesign` but its
    spec, known from the key, and its certificate, made again)."""

    gains: Gains
    settings: ControllerSettings
    solver: SolverInfo
    choices: dict
    uncertainty_checked: tuple


def _path(key: str, cache_dir=None) -> Path:
    return cache_root(cache_dir) / "designs" / f"{key}.json"


def load_solution(key: str, cache_dir=None) -> StoredSolution | None:
    """The solution stored under ``key``, or None (missing, unreadable, malformed, or recorded
    for another key).

    Parameters
    ----------
    key : str
        :func:`solution_key`.
    cache_dir : path-like, optional
        Default :func:`rbfanalysis.simulation.compiled.cache_root`.

    Returns
    -------
    StoredSolution or None
    """
    try:
        data = json.loads(_path(key, cache_dir).read_text(encoding="utf-8"))
        if data.get("key") != key:
            return None
        gains = Gains(**data["gains"])  # validated by Gains (an unknown field: TypeError)
        s = data["settings"]
        settings = ControllerSettings(int(s["tanh_sign"]),
                                      tuple(float(x) for x in s["weight_bound"]),
                                      str(s["update_law"]))
        i = data["solver"]
        solver = SolverInfo(str(i["status"]), bool(i["success"]), int(i["iterations"]),
                            float(i["time"]), int(i["solves"]))
        choices = {str(k): str(v) for k, v in data["choices"].items()}
        checked = tuple(int(n) for n in data["uncertainty_checked"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    return StoredSolution(gains, settings, solver, choices, checked)


def store_solution(key: str, design, cache_dir=None) -> None:
    """Keep ``design`` (a :class:`~rbfanalysis.GainDesign`) under ``key``, atomically; a cache
    that cannot be written costs time, not correctness.

    Parameters
    ----------
    key : str
    design : GainDesign
    cache_dir : path-like, optional
    """
    g, s = design.gains, design.settings
    data = {"key": key,
            "gains": asdict(g),
            "settings": {"tanh_sign": s.tanh_sign, "weight_bound": list(s.weight_bound),
                         "update_law": s.update_law},
            "solver": design.solver.to_dict(), "choices": dict(design.choices),
            "uncertainty_checked": list(design.uncertainty_checked)}
    path = _path(key, cache_dir)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(data)
        write_atomic(path, lambda f: f.write(text))
    except OSError:
        pass
