"""What mutmut's fork server imports before forking a worker per mutant
(``[tool.mutmut] preload_modules``; ``python benchmarks/mutation.py tool``).

It derives once what no mutated module computes: the symbolic derivations and their numpy and
CasADi forms (cached in ``symbolic/``, ``analysis/`` and in the undecorated helpers that mutmut
leaves alone), by certifying the default design (without its proof); then it empties every cache whose value a
mutated function computes (the model error, the bound chain), so that each worker computes
those under its own mutant. The synthesis's stored solutions (:mod:`rbfanalysis.design.stored`)
are switched off in the workers: mutmut's mutants share one source (its trampolines), so a
solution stored under one mutant would otherwise serve the others. For the same reason the
proofs (:mod:`rbfanalysis.design.proof`) are kept in a folder of each mutant's own (named by
mutmut's ``MUTANT_UNDER_TEST``: within one mutant's run they are stored and read back as
usual), and the per-process caches of the proof and of the delayed error equations it rests
on are emptied.
"""

import os
import tempfile
from pathlib import Path

import rbfanalysis as rbf
from rbfanalysis.design import bounds, certify, lpv, model_error, proof, synthesis
from rbfanalysis.symbolic import delayed
from tests.test_certificate_chain import FIXED_GAINS, FIXED_SETTINGS

__all__ = ["warm"]


def _mutant_cache(cache_dir=None) -> Path:
    """The proofs' folder of the mutant under test (the package's own argument is ignored)."""
    name = os.environ.get("MUTANT_UNDER_TEST", "") or "none"
    return Path(tempfile.gettempdir()) / "rbf-mutant-proofs" / name


def warm():
    """Certify the default design, then clear the caches of mutated code's values."""
    # without the proof: its SDP solver (Clarabel) starts a thread pool that a forked worker
    # would inherit without its threads, and wait on for ever
    certify(rbf.DEFAULT_SPEC, FIXED_GAINS, FIXED_SETTINGS, prove=False)
    certify(rbf.DEFAULT_SPEC, FIXED_GAINS, FIXED_SETTINGS.__class__(1, FIXED_GAINS.weight_bound),
            prove=False)
    model_error.model_error_bound.cache_clear()
    bounds.chain_functions.cache_clear()
    synthesis.load_solution = lambda key, cache_dir=None: None  # every synthesis solves
    synthesis.store_solution = lambda key, design, cache_dir=None: None
    # no proof stored under one mutant serves another: each mutant keeps its own
    proof.cache_root = _mutant_cache
    for cached in (proof.prove, lpv.channel_coefficient_functions, delayed.velocity_error_step,
                   delayed.velocity_error_residual, delayed.kinematic_identities):
        cached.cache_clear()


warm()
