"""Shared fixtures: seeded random robots, states and gains for symbolic-vs-numeric checks."""

import numpy as np
import pytest


def random_theta(rng: np.random.Generator) -> np.ndarray:
    """A plausible theta of eq. (2), around the identified Pioneer sets."""
    return np.array([rng.uniform(0.15, 0.6), rng.uniform(0.12, 0.5), rng.uniform(-0.02, 0.02),
                     rng.uniform(0.9, 1.1), rng.uniform(-0.1, 0.1), rng.uniform(0.9, 1.1)])


@pytest.fixture
def rng():
    return np.random.default_rng(20110215)
