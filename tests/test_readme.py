"""The README's examples are true: its TOML files load, the spec example is the built-in spec,
and the scenario example is a stable run of one sample of delay."""

import re
import tomllib
from pathlib import Path

import numpy as np

import rbfanalysis as rbf

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
TOML_BLOCKS = re.findall(r"```toml\n(.*?)```", README, flags=re.S)


def test_readme_has_the_scenario_and_the_spec_examples():
    assert len(TOML_BLOCKS) == 2


def test_readme_spec_example_is_the_builtin_spec():
    """The README says its spec lists the defaults: the file must give DEFAULT_SPEC exactly."""
    spec = rbf.spec_from_dict(tomllib.loads(TOML_BLOCKS[1]))
    assert spec == rbf.DEFAULT_SPEC


def test_readme_scenario_example_runs_with_its_delay_and_law():
    sc = rbf.scenario_from_dict(tomllib.loads(TOML_BLOCKS[0]))
    assert (sc.controller, sc.update_law, sc.tanh_sign) == ("rbf", "projection", -1)
    assert sc.disturbances.delay == 1 and sc.gains.weight_bound == (0.01, 0.015)
    run = rbf.simulate(sc)
    # the comment says the slow gains survive the delay: the run settles to millimetres on the
    # figure-eight (the paper's gains diverge to the robot's limits here); 1 cm leaves room for
    # the noise (1 mm) and the transient of the switch-on
    last = run.t >= sc.duration - 20.0
    assert np.all(np.isfinite(run.distance))
    assert np.max(run.distance[last]) < 0.01
    # the projection keeps both channels' weights within W (1e-12: the projection's rounding)
    assert np.max(run.weights_norm) <= np.hypot(*sc.gains.weight_bound) + 1e-12
