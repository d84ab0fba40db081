"""`validate`: theory against simulation, and that its checks can fail."""

import dataclasses
import json

import pytest

import rbfanalysis as rbf
from rbfanalysis.cli import main


@pytest.fixture(scope="module")
def report():
    return rbf.validate(n_monte_carlo=40, duration=60.0)


def test_corrected_theory_holds_and_printed_is_violated(report):
    assert report.passed
    failing = [c.name for c in report.checks if c.form == "corrected" and not c.holds]
    assert failing == []
    # the audit's findings show up in simulation: the printed (54) is too small for the
    # alternating velocity error, and the printed (48) has the wrong power of u_bar
    assert any(n.startswith("position bound (54)") for n in report.printed_violations)
    assert any(n.startswith("velocity ball (48)") for n in report.printed_violations)


def test_position_bound_is_reached_by_the_worst_case(report):
    """The corrected (54) is tight: the alternating velocity error excites the pole at -k, and
    after 150 samples the error is within 1 % of ||H|| ||e|| / (1 - k)."""
    tight = [c for c in report.checks
             if c.form == "corrected" and c.name.startswith("position bound (54), paper")]
    assert tight and tight[0].simulated == pytest.approx(tight[0].theory, rel=1e-2)


def test_a_wrong_certificate_fails_the_monte_carlo():
    design = rbf.synthesize()
    cert = dataclasses.replace(design.certificate,
                               position_bound=design.certificate.position_bound / 100)
    wrong = dataclasses.replace(design, certificate=cert)
    rep = rbf.validate(wrong, n_monte_carlo=20, duration=40.0)
    mc = [c for c in rep.checks if c.name.startswith("certificate vs Monte Carlo")][0]
    assert not mc.holds and not rep.passed


@pytest.mark.parametrize("kwargs,match", [(dict(n_monte_carlo=0), "n_monte_carlo"),
                                          (dict(duration=10.0), "duration")])
def test_validate_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rbf.validate(**kwargs)


def test_cli_validate_json(capsys):
    assert main(["validate", "--json", "--n-monte-carlo", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    for c in out["checks"]:
        assert {"name", "theory", "simulated", "holds"} <= set(c)
    assert out["passed"] is True and out["printed_violations"]
