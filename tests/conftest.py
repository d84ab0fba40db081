"""Shared fixtures: seeded random robots, states and gains for symbolic-vs-numeric checks, and the
hypothesis profiles of the property tests.

The profile ``ci`` (the default) is derandomized and keeps no example database, so every run of
the suite draws the same examples and writes nothing outside ``tmp_path``;
``HYPOTHESIS_PROFILE=dev`` draws more, fresh examples on each run, for a local search.
"""

import os

import numpy as np
import pytest
from hypothesis import settings

settings.register_profile("ci", max_examples=25, derandomize=True, database=None, deadline=None,
                          print_blob=True)
settings.register_profile("dev", max_examples=300, database=None, deadline=None,
                          print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

collect_ignore = ["mutation_warmup.py"]
"""mutmut's fork-server preload: importing it switches the stored solutions off and empties
caches (its purpose under mutmut), which the doctest collection must not do to the suite."""


def random_theta(rng: np.random.Generator) -> np.ndarray:
    """A plausible theta of eq. (2), around the identified Pioneer sets."""
    return np.array([rng.uniform(0.15, 0.6), rng.uniform(0.12, 0.5), rng.uniform(-0.02, 0.02),
                     rng.uniform(0.9, 1.1), rng.uniform(-0.1, 0.1), rng.uniform(0.9, 1.1)])


@pytest.fixture
def rng():
    return np.random.default_rng(20110215)
