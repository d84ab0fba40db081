"""Validation: every derived claim held against simulation, and the Monte Carlo of a design's
certificate at any size.

Modules: :mod:`.montecarlo` (scenarios drawn from the covered set, each run held to every
certified bound), :mod:`.references` (the references of a spec's class the Monte Carlo
draws), :mod:`.worstcase` (the NN errors, velocity errors and noise that reach the
bounds (48), (54), (58)), :mod:`.adversary` (the worst-case search: noise, slip and initial
weights chosen against the certificate by gradient ascent through the loop),
:mod:`.validate` (:func:`validate`: theory against simulation, the printed forms against the
derived; its results are :mod:`.checks`), :mod:`.campaign` (a Monte Carlo large enough to bound
the violation probability; chunks on disk, Dask clusters), :mod:`.campaign_store` (the
campaign's folder: a manifest, self-verifying chunks, a lock), :mod:`.design_file` (a design
read back from its JSON, for a campaign without a synthesis), :mod:`.precision` (the exported C
controller, single against double precision, over the paper's experiment and in the Monte
Carlo's loop). Uses both the numeric blocks and the derivation.
"""

from .montecarlo import *  # noqa: F401,F403 (each module's __all__ is its public API)
from .references import *  # noqa: F401,F403
from .worstcase import *  # noqa: F401,F403
from .adversary import *  # noqa: F401,F403
from .checks import *  # noqa: F401,F403
from .validate import *  # noqa: F401,F403
from .campaign import *  # noqa: F401,F403
from .precision import *  # noqa: F401,F403

API_MODULES = ("montecarlo", "references", "worstcase", "adversary", "checks", "validate",
               "campaign", "precision")
"""The modules star-imported above: the stage's namespace (``rbfanalysis.validation.name``) holds
every name of their ``__all__``, constants and building blocks included; its other modules are
its machinery, imported by their full name."""

__all__ = [
    "MonteCarloResult", "monte_carlo", "Check", "ValidationResult", "validate", "MonteCarlo",
    "CampaignResult", "default_monte_carlo", "campaign", "precision_error",
    "precision_monte_carlo",
]
"""The stage's share of the flat API (``rbf.name``): what a user runs, its parameters and its
results, and the presets."""
