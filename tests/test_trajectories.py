"""Trajectories: eq. (59) and the others, the samples ahead, validation."""

import math
from dataclasses import replace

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


# --- the reference class: what the proof uses of a sampled reference ------------------------

T0 = 0.1


def test_path_measures_of_a_circle_and_a_line_are_their_closed_forms():
    """A circle's chord is ``2 R sin(Omega T0 / 2)`` and turns by ``Omega T0`` per sample, at
    constant length; a line's displacement is ``speed T0``, straight. 1e-12 relative on the
    speeds, 1e-9 on the turn (the rounding of the samples)."""
    for R, rate in ((0.75, 0.03 * math.pi), (2.0, -0.4), (0.3, 1.5)):
        m = rbf.path_measures(rbf.circle(R, rate).samples(400, T0), T0)
        chord = 2 * R * math.sin(abs(rate) * T0 / 2) / T0
        assert m.speed_min == pytest.approx(chord, rel=1e-12)
        assert m.speed_max == pytest.approx(chord, rel=1e-12)
        assert m.turn_rate_max == pytest.approx(abs(rate), rel=1e-9)
        assert m.acceleration_max < 1e-9  # rounding of the chords (1e-14 m) over T0^2
    m = rbf.path_measures(rbf.line(speed=0.3, heading=2.0).samples(50, T0), T0)
    assert (m.speed_min, m.speed_max) == pytest.approx((0.3, 0.3), rel=1e-12)
    assert m.turn_rate_max < 1e-12 and m.acceleration_max < 1e-9


def test_path_measures_of_a_figure_eight_against_its_derivatives():
    """Gerono's curve ``(R sin u, R/2 sin 2u)``, ``u = Omega t``: speed ``R Omega sqrt(cos^2 u +
    cos^2 2u)`` (largest sqrt(2) R Omega at u = 0, smallest sqrt(7/16) R Omega at cos^2 u =
    3/8). The sampled chords agree to O((Omega T0)^2): 1e-3 relative at Omega T0 = 0.005."""
    R, rate = 1.0, 0.05
    m = rbf.path_measures(rbf.figure_eight(R, rate).samples(int(2 * math.pi / rate / T0), T0),
                          T0)
    assert m.speed_max == pytest.approx(math.sqrt(2) * R * rate, rel=1e-3)
    assert m.speed_min == pytest.approx(math.sqrt(7 / 16) * R * rate, rel=1e-3)
    # the speed changes: its largest rate of change, by finite differences of the closed form
    u = np.linspace(0, 2 * math.pi, 200001)
    speed = R * rate * np.sqrt(np.cos(u) ** 2 + np.cos(2 * u) ** 2)
    accel = np.abs(np.gradient(speed, u / rate)).max()
    assert m.acceleration_max == pytest.approx(accel, rel=1e-2)


def test_reference_class_validation_names_the_field():
    with pytest.raises(ValueError, match="speed_range"):
        rbf.ReferenceClass((0.2, 0.1), 0.1)
    with pytest.raises(ValueError, match="speed_range"):
        rbf.ReferenceClass((0.0, 0.0), 0.1)
    with pytest.raises(ValueError, match="turn_rate_max"):
        rbf.ReferenceClass((0.0, 0.1), -0.1)
    with pytest.raises(ValueError, match="acceleration_max"):
        rbf.ReferenceClass((0.0, 0.1), 0.1, math.nan)


def test_reference_class_outside_at_its_limits():
    cls = rbf.ReferenceClass((0.05, 0.1), 0.2, 0.01)
    inside = rbf.model.trajectories.PathMeasures(0.05, 0.1, 0.2, 0.01)
    assert cls.outside(inside) == ()
    for field, value, word in (("speed_max", 0.1 * (1 + 1e-6), "moves at up to"),
                               ("speed_min", 0.05 * (1 - 1e-6), "V_min"),
                               ("turn_rate_max", 0.2 * (1 + 1e-6), "turns"),
                               ("acceleration_max", 0.01 * (1 + 1e-6), "accelerates")):
        why = cls.outside(replace(inside, **{field: value}))
        assert len(why) == 1 and word in why[0]


def test_smooth_path_against_its_derivatives():
    """The circle with harmonics ``(a_x, b_x, a_y, b_y)`` of order n: the velocity is ``R Omega
    (cos u, -sin u) + sum n Omega (a_x cos nu - b_x sin nu, a_y cos nu - b_y sin nu)``, ``u =
    Omega t``, written here by hand; the sampled chords agree to O((Omega T0)^2) (1e-3 at
    Omega T0 = 0.005), the turn per sample is the curvature times the speed, and at t = 0 the
    path is the circle's point plus the cosine coefficients."""
    R, rate = 0.8, 0.05
    H = [(0.03, -0.02, 0.01, 0.04), (-0.01, 0.005, 0.02, 0.0)]
    path = rbf.model.smooth_path(R, rate, H, center=(1.0, -2.0))
    assert path.at(0.0).tolist() == pytest.approx([1.0 - 0.02 + 0.005, -2.0 + R + 0.04], abs=1e-15)
    u = np.linspace(0, 2 * math.pi, 400001)
    vx, vy = R * rate * np.cos(u), -R * rate * np.sin(u)
    ax, ay = -R * rate ** 2 * np.sin(u), -R * rate ** 2 * np.cos(u)
    for j, (a_x, b_x, a_y, b_y) in enumerate(H):
        n = j + 2
        c, s = np.cos(n * u), np.sin(n * u)
        vx, vy = vx + n * rate * (a_x * c - b_x * s), vy + n * rate * (a_y * c - b_y * s)
        ax = ax - (n * rate) ** 2 * (a_x * s + b_x * c)
        ay = ay - (n * rate) ** 2 * (a_y * s + b_y * c)
    speed = np.hypot(vx, vy)
    turn = np.abs(vx * ay - vy * ax) / speed ** 2
    m = rbf.path_measures(path.samples(int(2 * math.pi / rate / T0), T0), T0)
    assert m.speed_max == pytest.approx(speed.max(), rel=1e-3)
    assert m.speed_min == pytest.approx(speed.min(), rel=1e-3)
    assert m.turn_rate_max == pytest.approx(turn.max(), rel=1e-3)
    assert m.acceleration_max == pytest.approx(np.abs(np.gradient(speed, u / rate)).max(), rel=1e-2)
    # no harmonics: the circle
    assert np.array_equal(rbf.model.smooth_path(R, rate, []).samples(50, T0),
                          rbf.circle(R, rate).samples(50, T0))


@pytest.mark.parametrize("kwargs,match", [
    (dict(kind="circle", harmonics=[(0.1, 0, 0, 0)]), "harmonics.*'smooth'"),
    (dict(kind="smooth", harmonics=[(0.1, 0, 0)]), r"harmonics\[0\]"),
    (dict(kind="smooth", harmonics=[(0.1, 0, 0, 0), (0, math.nan, 0, 0)]), r"harmonics\[1\]"),
    (dict(kind="smooth", harmonics=3), "harmonics")])
def test_smooth_path_validation_names_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rbf.Trajectory(**kwargs)


def test_a_smooth_path_scenario_survives_its_file_form():
    path = rbf.model.smooth_path(0.6, 0.1, [(0.01, 0, 0, 0.02)])
    sc = rbf.Scenario(duration=3.0, trajectory=path)
    back = rbf.scenario_from_dict(rbf.scenario_to_dict(sc))
    assert back == sc and back.trajectory.harmonics == ((0.01, 0.0, 0.0, 0.02),)
    with pytest.raises(ValueError, match="smooth"):
        rbf.analysis.LoopPoint(trajectory=sc.trajectory)
