"""Design: a spec, the bounds and the certificate, the CasADi synthesis of the gains and eta, and
the search for a counterexample.

Modules: :mod:`.spec` (:class:`DesignSpec`: what a design must achieve and the covered set),
:mod:`.spec_file` (its TOML form, read and written), :mod:`.model_error` (the model error f_bar
from the ideal compensation (35)), :mod:`.bounds` (the bound chain of
:mod:`rbfanalysis.symbolic.bounded` for a spec, the command bounds of (14)-(17)), :mod:`.certificate` (the conditions (37), (44)-(48), (53)-(58) and their
margins), :mod:`.robust_constraints` (robust stability and command noise over the uncertainty
set), :mod:`.synthesis` (:func:`synthesize`; eq. (46) and the initial command of (7) as
constraints), :mod:`.pareto` (the Pareto front between eta and the bound), :mod:`.results`
(:class:`GainDesign`, :class:`InfeasibleDesign`, the choices a design takes),
:mod:`.falsification` (searches for a way out of the certified set, on (37), (49)-(54)),
:mod:`.conditions` (the same conditions (37), (44)-(48) on any gains, checked before a run:
:func:`check_gains`, :func:`warn_gains`). The proof of the certified bounds for the loop with
its command delay: :mod:`.lpv` (the comparison system from the exact error equations (4)-(7),
(14)-(17), (32) with the delay), :mod:`.premise` (the premise made explicit and the inputs'
bounds), :mod:`.lmi` (invariant ellipsoids by SDP, verified in exact rationals), :mod:`.proof`
(per delay, the fixed point of the bounds and their premise); :mod:`.stored` (the
synthesis's solutions kept on disk, certified again when used); :mod:`.sampled` (the linearized
stability and command noise over the uncertainty set, informative). Uses both the numeric blocks
and the derivation.
"""

from .spec import *  # noqa: F401,F403 (each module's __all__ is its public API)
from .spec_file import *  # noqa: F401,F403
from .model_error import *  # noqa: F401,F403
from .certificate import *  # noqa: F401,F403
from .results import *  # noqa: F401,F403
from .synthesis import *  # noqa: F401,F403
from .pareto import *  # noqa: F401,F403
from .falsification import *  # noqa: F401,F403
from .conditions import *  # noqa: F401,F403
from .proof import *  # noqa: F401,F403
from .sampled import *  # noqa: F401,F403

API_MODULES = ("spec", "spec_file", "model_error", "certificate", "results", "synthesis", "pareto",
               "falsification", "conditions", "proof", "sampled")
"""The modules star-imported above: the stage's namespace (``rbfanalysis.design.name``) holds
every name of their ``__all__``, constants and building blocks included; its other modules are
its machinery, imported by their full name."""

__all__ = [
    "DesignSpec", "DEFAULT_SPEC", "spec_from_dict", "load_spec", "ModelErrorBound",
    "model_error_bound", "Condition", "Certificate", "ControllerSettings", "certify", "SolverInfo",
    "Relaxation", "GainDesign", "InfeasibleDesign", "synthesize", "ParetoFrontResult",
    "pareto_front", "Counterexample", "FalsificationResult", "falsify", "ConditionWarning",
    "GainCheck", "check_gains", "warn_gains",
]
"""The stage's share of the flat API (``rbf.name``): what a user runs, its parameters and its
results, and the presets."""
