"""DesignSpec.disturbances: the one translation of a spec into the disturbances of a run."""

import math
from dataclasses import replace

import pytest

import rbfanalysis as rbf

SPEC = rbf.DEFAULT_SPEC.replace(delay_steps=1, position_noise=2e-4, noise_bound=3.0)


def test_the_covered_noise_and_delay():
    d = SPEC.disturbances()
    assert d.noise == rbf.Noise(position=2e-4, bound=3.0)
    assert d.delay == 1
    # nothing else is added: no payload, no parameter error, the default (zero) slip as it is
    assert d.payload is None and d.slip == rbf.Slip() and d == rbf.Disturbances(
        noise=d.noise, delay=1)


def test_a_slip_gets_the_covered_bound_and_changes_come_last():
    slip = rbf.Slip(ratio=0.01, std_longitudinal=1e-3, std_lateral=1e-3)
    d = SPEC.disturbances(slip=slip, delay=0, payload=rbf.Payload(mass=2.0))
    assert d.slip == replace(slip, bound=SPEC.slip.bound)
    assert d.delay == 0 and d.payload.mass == 2.0


def test_a_base_keeps_its_own_and_takes_the_covered_set():
    base = rbf.PAPER_DISTURBANCES
    d = SPEC.disturbances(base)
    assert d.payload == base.payload and d.friction == base.friction
    assert d.slip == replace(base.slip, bound=SPEC.slip.bound)
    assert d.noise == rbf.Noise(position=2e-4, bound=3.0) and d.delay == 1


def test_the_design_scenario_and_the_experiment_use_it():
    design = rbf.synthesize()
    assert design.scenario().disturbances == design.spec.disturbances()
    sc = rbf.paper_scenario(design=design)
    assert sc.disturbances == design.spec.disturbances(rbf.PAPER_DISTURBANCES)


def test_bad_base_is_refused():
    with pytest.raises(ValueError, match="base must be a Disturbances"):
        SPEC.disturbances(rbf.PAPER_GAINS)
    with pytest.raises(TypeError):
        SPEC.disturbances(wind=1.0)


# --- the reference class of a spec --------------------------------------------------------------

CLASS = rbf.ReferenceClass((0.02, 0.0707), 0.2, 0.005)


def test_without_a_class_the_spec_covers_its_circle_alone():
    spec = rbf.DEFAULT_SPEC
    chord = 2 * spec.radius * math.sin(spec.rate * spec.robot.T0 / 2) / spec.robot.T0
    assert spec.references is None
    assert spec.reference_class == rbf.ReferenceClass((chord, chord), spec.rate, 0.0)
    assert (spec.reference_speed_max, spec.reference_rate_max,
            spec.reference_acceleration_max) == (chord, spec.rate, 0.0)
    (v, w), (dv, dw) = spec.steady_velocities, spec.velocity_margin
    assert spec.velocity_box == ((v - dv, v + dv), (w - dw, w + dw))


def test_a_class_sets_what_the_proof_and_the_model_error_use():
    spec = rbf.DEFAULT_SPEC.replace(references=CLASS)
    assert (spec.reference_speed_max, spec.reference_rate_max,
            spec.reference_acceleration_max) == (0.0707, 0.2, 0.005)
    (v, w), (dv, dw) = spec.steady_velocities, spec.velocity_margin
    # the box holds the class's speeds and turn rates either way, and the circle's
    assert spec.velocity_box == ((0.02 - dv, 0.0707 + dv), (-0.2 - dw, 0.2 + dw))
    assert spec.covered_set().references == CLASS


def test_a_class_must_hold_the_circle_and_reads_from_toml(tmp_path):
    with pytest.raises(ValueError, match="references must hold the spec's circle"):
        rbf.DEFAULT_SPEC.replace(references=rbf.ReferenceClass((0.02, 0.07), 0.2))
    with pytest.raises(ValueError, match="turns at up to"):
        rbf.DEFAULT_SPEC.replace(references=rbf.ReferenceClass((0.02, 0.08), 0.09))
    path = tmp_path / "spec.toml"
    path.write_text("[design]\n[design.references]\nspeed_range = [0.02, 0.0707]\n"
                    "turn_rate_max = 0.2\nacceleration_max = 0.005\n")
    spec = rbf.load_spec(path)
    assert spec.references == CLASS
    assert rbf.spec_from_dict(rbf.design.spec_to_dict(spec)) == spec
    path.write_text("[design.references]\nspeed_range = [0.02, 0.0707]\nturn = 0.2\n")
    with pytest.raises(ValueError, match="design.references.turn"):
        rbf.load_spec(path)


def test_a_reference_outside_the_class_warns(recwarn):
    """A design's scenario on a faster circle, or one that turns more, leaves the covered
    set: a CoverageWarning naming the measure; the spec's own circle does not."""
    spec = rbf.DEFAULT_SPEC
    covered = spec.covered_set()
    sc = rbf.Scenario(trajectory=rbf.circle(spec.radius, spec.rate), duration=10.0)
    assert rbf.simulation.coverage.scenario_outside(covered, sc) == ()
    fast = sc.replace(trajectory=rbf.circle(spec.radius, 1.1 * spec.rate))
    why = rbf.simulation.coverage.scenario_outside(covered, fast)
    assert any("moves at up to" in w for w in why) and any("turns at up to" in w for w in why)
    # as fast as the circle (a shorter chord), turning 1.5 times as much: the turn alone
    sharp = sc.replace(trajectory=rbf.circle(spec.radius / 1.5, 1.5 * spec.rate))
    why = rbf.simulation.coverage.scenario_outside(covered, sharp)
    assert len(why) == 1 and "turns at up to" in why[0]
    wide = spec.replace(references=CLASS).covered_set()
    assert rbf.simulation.coverage.scenario_outside(wide, sharp) == ()
    assert "moves at up to" in rbf.simulation.coverage.scenario_outside(wide, fast)[0]
    # the class's V_min is the comparison chain's, not the proof's: a slower circle is covered
    slow = sc.replace(trajectory=rbf.circle(spec.radius, 0.1 * spec.rate))
    assert rbf.simulation.coverage.scenario_outside(wide, slow) == ()
    with pytest.warns(rbf.CoverageWarning, match="moves at up to"):
        rbf.simulate(fast.replace(covered=covered))
