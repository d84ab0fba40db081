"""Trajectories: eq. (59) and the others, the samples ahead, validation."""

import math

import numpy as np
import pytest

import rbfanalysis as rbf


def test_circle_is_eq59():
    ref = rbf.circle().samples(100, 0.1)
    k = np.arange(103)
    np.testing.assert_allclose(ref[:, 0], 0.75 * np.sin(0.03 * math.pi * k * 0.1), atol=1e-15)
    np.testing.assert_allclose(ref[:, 1], 0.75 * np.cos(0.03 * math.pi * k * 0.1), atol=1e-15)
    assert ref.shape == (103, 2)          # k = 0..N+2: the law needs r_ref(k+2)


def test_other_kinds():
    t = np.array([0.0, 1.0, 2.0])
    fe = rbf.figure_eight(radius=1.0, rate=0.5).at(t)
    np.testing.assert_allclose(fe[:, 0], np.sin(0.5 * t))
    np.testing.assert_allclose(fe[:, 1], 0.5 * np.sin(t))
    ln = rbf.line(speed=0.2, heading=math.pi / 2, start=(1.0, 0.0)).at(t)
    np.testing.assert_allclose(ln, [[1, 0], [1, 0.2], [1, 0.4]], atol=1e-15)
    sp = rbf.setpoint((0.3, -0.4)).samples(2, 0.1)
    np.testing.assert_allclose(sp, [[0.3, -0.4]] * 5)


def test_trajectory_validation():
    with pytest.raises(ValueError, match="kind"):
        rbf.Trajectory(kind="spiral")
    with pytest.raises(ValueError, match="radius"):
        rbf.circle(radius=-1.0)
    with pytest.raises(ValueError, match="rate"):
        rbf.circle(rate=float("nan"))
    with pytest.raises(ValueError, match="center"):
        rbf.circle(center=(0.0, float("inf")))
    with pytest.raises(ValueError, match="n_steps"):
        rbf.circle().samples(-1, 0.1)
