"""Generate tests/data/golden_run.npz: a small reference run (run once; commit the output).

    python tests/data/make_golden.py
"""

from pathlib import Path

import numpy as np

import rbfanalysis as rbf


def golden_scenario() -> rbf.Scenario:
    """30 s of the paper's set-up with every default disturbance, compensator on at 10 s."""
    return rbf.paper_scenario(duration=30.0).replace(t_on=10.0, seed=7)


if __name__ == "__main__":
    res = rbf.simulate(golden_scenario())
    out = Path(__file__).with_name("golden_run.npz")
    np.savez(out, state=res.state, v_c=res.v_c, v_N=res.v_N, command=res.command,
             weights_norm=res.weights_norm, distance=res.distance)
    print(f"wrote {out}")
