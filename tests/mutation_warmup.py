"""What mutmut's fork server imports before forking a worker per mutant
(``[tool.mutmut] preload_modules``; ``python benchmarks/mutation.py tool``).

It derives once what no mutated module computes: the symbolic derivations and their numpy and
CasADi forms (cached in ``symbolic/``, ``analysis/`` and in the undecorated helpers that mutmut
leaves alone), by certifying the default design; then it empties every cache whose value a
mutated function computes (the model error, the bound chain), so that each worker computes
those under its own mutant. The synthesis's stored solutions (:mod:`rbfanalysis.design.stored`)
are switched off in the workers: mutmut's mutants share one source (its trampolines), so a
solution stored under one mutant would otherwise serve the others. For the same reason the
proofs (:mod:`rbfanalysis.design.proof`) are kept in a fresh folder per call, and the
per-process caches of the proof and of the delayed error equations it rests on are emptied.
"""

import tempfile
from pathlib import Path

import rbfanalysis as rbf
from rbfanalysis.design import bounds, certify, lpv, model_error, proof, synthesis
from rbfanalysis.symbolic import delayed
from tests.test_certificate_chain import FIXED_GAINS, FIXED_SETTINGS

__all__ = ["warm"]


def warm():
    """Certify the default design, then clear the caches of mutated code's values."""
    certify(rbf.DEFAULT_SPEC, FIXED_GAINS, FIXED_SETTINGS)
    certify(rbf.DEFAULT_SPEC, FIXED_GAINS, FIXED_SETTINGS.__class__(1, FIXED_GAINS.weight_bound))
    model_error.model_error_bound.cache_clear()
    bounds.chain_functions.cache_clear()
    synthesis.load_solution = lambda key, cache_dir=None: None  # every synthesis solves
    synthesis.store_solution = lambda key, design, cache_dir=None: None
    # no proof stored under one mutant serves another: each is solved (and kept) in a new folder
    proof.cache_root = lambda cache_dir=None: Path(tempfile.mkdtemp(prefix="rbf-proof-"))
    for cached in (proof.prove, lpv.channel_coefficient_functions, delayed.velocity_error_step,
                   delayed.velocity_error_residual, delayed.kinematic_identities):
        cached.cache_clear()


warm()
