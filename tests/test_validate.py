"""`validate`: theory against simulation, the Monte Carlo of the certificate, and that its checks
can fail."""

import json

import pytest

import rbfanalysis as rbf
from rbfanalysis.cli import main


@pytest.fixture(scope="module")
def design():
    return rbf.synthesize()


@pytest.fixture(scope="module")
def report(design):
    return rbf.validate(design, n_monte_carlo=200, n_worst_case=16)


def test_corrected_theory_holds_and_printed_is_violated(report):
    failing = [c.name for c in report.checks if c.form == "corrected" and not c.holds]
    assert failing == [] and report.passed
    # every bound check of the corrected theory: theory >= simulated (to the round-off of the
    # bound's own evaluation: the comparison bound is reached exactly)
    for c in report.checks:
        if c.form == "corrected" and "bound" in c.name and "<=" not in c.name:
            assert c.theory * (1 + 1e-9) >= c.simulated, c
    # the audit's findings show up in simulation: the printed (54) is too small for the
    # alternating velocity error, and the printed (48) has the wrong power of u_bar
    assert any(n.startswith("position bound (54)") for n in report.printed_violations)
    assert any(n.startswith("velocity bound (48)") for n in report.printed_violations)


def test_comparison_velocity_bound_is_reached(report):
    """The alternating NN error reaches the comparison bound u_bar / (Omega (1 - k)) (tight)."""
    tight = [c for c in report.checks if c.form == "corrected"
             and c.name.startswith("velocity bound (comparison)")]
    assert len(tight) == 4
    for c in tight:
        assert c.simulated == pytest.approx(c.theory, rel=1e-6)


def test_position_bound_is_reached_by_the_worst_case(report):
    """The corrected (54) is tight: the alternating velocity error excites the pole at -k, and
    after 150 samples the error is within 1 % of ||H|| ||e|| / (1 - k)."""
    tight = [c for c in report.checks
             if c.form == "corrected" and c.name.startswith("position bound (54), paper")]
    assert tight and tight[0].simulated == pytest.approx(tight[0].theory, rel=1e-2)


def test_monte_carlo_of_the_certificate(report):
    (mc,) = [c for c in report.checks if c.form == "corrected"
             and c.name.startswith("Monte Carlo (projection law, random runs): every")]
    assert mc.runs == 200 and mc.violations == 0 and mc.holds
    # zero violations in N runs: the 95 % upper bound is 1 - 0.05^(1/N)
    assert mc.violation_probability_upper == pytest.approx(1 - 0.05 ** (1 / 200), rel=1e-12)


def test_tightness_is_the_ratio_of_each_bound_to_the_worst_run(report, design):
    """The tightness row: the certified R and E over the largest errors of the certified law's
    Monte Carlo rows (random and extreme), each ratio at least 1 (the bounds hold)."""
    (row,) = [c for c in report.checks if c.name.startswith("tightness: certified position")]
    rows = [c for c in report.checks if c.form == "corrected"
            and c.name.startswith("Monte Carlo (projection law")]
    pos = max(c.simulated for c in rows if c.name.endswith("position bound"))
    e = [max(c.simulated for c in rows if c.name.endswith(f"velocity bound e_{ch}"))
         for ch in "vw"]
    cert = design.certificate
    assert row.simulated == pos and row.extra["ratio"] == cert.position_bound / pos
    assert row.extra["worst_velocity"] == e
    assert row.extra["velocity_ratio"] == [cert.velocity_bound[i] / e[i] for i in range(2)]
    assert row.extra["ratio"] >= 1 and min(row.extra["velocity_ratio"]) >= 1


def test_the_worst_case_search_holds_and_its_tightness_takes_every_search(report, design):
    """The search's rows: no violation, the same counts as the search run alone; the tightness
    over every search is the certified bounds over the larger of its and the Monte Carlo's
    worst errors."""
    found = rbf.validation.adversary.worst_case_search(design, runs=16)
    rows = {c.name: c for c in report.checks if c.name.startswith("worst-case search")}
    assert len(rows) == 4 and all(c.holds and c.violations == 0 for c in rows.values())
    pos = rows["worst-case search (projection law): position bound"]
    assert pos.runs == 16 * len(rbf.validation.adversary.TARGETS) == found.runs
    assert pos.simulated == found.worst["position"] and pos.theory == design.certificate.position_bound
    (mc,) = [c for c in report.checks if c.name.startswith("tightness: certified position")]
    (every,) = [c for c in report.checks if c.name.startswith("tightness over every search")]
    worst = max(mc.simulated, found.worst["position"])
    e = [max(mc.extra["worst_velocity"][i], found.worst["velocity"][i]) for i in range(2)]
    cert = design.certificate
    assert every.simulated == worst and every.extra["ratio"] == cert.position_bound / worst
    assert every.extra["velocity_ratio"] == [cert.velocity_bound[i] / e[i] for i in range(2)]


def test_the_gradient_law_leaves_the_certified_set(report):
    """The same draws with the unbounded gradient law: its weights leave the ball that the
    certificate's hypothesis needs (the check can fail)."""
    (mc,) = [c for c in report.checks if c.form == "gradient"
             and c.name.startswith("Monte Carlo (gradient law, random runs): every")]
    assert mc.violations > 0 and not mc.holds
    weights = [c for c in report.checks if c.form == "gradient" and "weights" in c.name]
    assert any(c.simulated > c.theory for c in weights)


def test_designed_controller_on_the_paper_experiment(report):
    rows = {c.name: c for c in report.checks if c.name.startswith("paper experiment")}
    assert len(rows) == 4 and all(c.holds for c in rows.values())
    std = rows["paper experiment (designed): std of v_ref <= command noise limit"]
    assert std.simulated < 0.05  # the limit on the command noise


@pytest.mark.parametrize("kwargs,match", [(dict(n_monte_carlo=0), "n_monte_carlo"),
                                          (dict(seed=-1), "seed"),
                                          (dict(n_worst_case=0), "n_worst_case")])
def test_validate_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rbf.validate(**kwargs)


def test_cli_validate_json(capsys):
    assert main(["validate", "--json", "--n-monte-carlo", "40", "--n-worst-case", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    for c in out["checks"]:
        assert {"name", "theory", "simulated", "holds"} <= set(c)
    mc = [c for c in out["checks"] if c["name"].startswith("Monte Carlo")]
    assert mc and all({"runs", "violations", "violation_probability_upper"} <= set(c) for c in mc)
    assert out["passed"] is True and out["printed_violations"]


def test_cli_validate_text_shows_the_counts(capsys):
    assert main(["validate", "--n-monte-carlo", "30", "--n-worst-case", "2"]) == 0
    out = capsys.readouterr().out
    assert "of 30 runs violate" in out and "expected to fail" in out


@pytest.mark.parametrize("argv,option", [(["--seed", "-1"], "--seed"),
                                         (["--n-monte-carlo", "0"], "--n-monte-carlo"),
                                         (["--n-worst-case", "0"], "--n-worst-case")])
def test_cli_validate_bad_options_exit_2_before_work(capsys, argv, option):
    assert main(["validate", *argv]) == 2
    assert option in capsys.readouterr().err


@pytest.mark.parametrize("extra", [["--workers", "0"], ["--workers", "2", "--scheduler", "x"]])
def test_cli_validate_cluster_options_are_checked_before_work(extra, capsys):
    """``--workers``/``--scheduler`` (the Monte Carlo on Dask, as for ``campaign``): bad values
    exit 2 naming the option, before any check runs."""
    from rbfanalysis.cli import main
    assert main(["validate", "--json", *extra]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and ("--workers" in captured.err or "--scheduler" in captured.err)
