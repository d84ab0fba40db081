"""The Monte Carlo of a certificate (rbfanalysis.validation.montecarlo): a check just past its
threshold, draws reproducible run by run, the Clopper-Pearson bound, the progress."""

import dataclasses

import numpy as np

import pytest
from scipy import stats

import rbfanalysis as rbf


@pytest.fixture(scope="module")
def design():
    return rbf.synthesize()


def _shrunk(design, factor):
    cert = dataclasses.replace(design.certificate,
                               position_bound=design.certificate.position_bound * factor)
    return dataclasses.replace(design, certificate=cert)


def test_monte_carlo_position_check_just_past_its_threshold(design):
    """Just above the worst simulated distance the check holds; just below it fails."""
    m = rbf.monte_carlo(design, runs=60, seed=3)
    worst = m.worst["position"]
    above = rbf.monte_carlo(_shrunk(design, worst * 1.001 / design.certificate.position_bound),
                            runs=60, seed=3)
    below = rbf.monte_carlo(_shrunk(design, worst * 0.999 / design.certificate.position_bound),
                            runs=60, seed=3)
    assert above.per_check["position"] == 0 and below.per_check["position"] >= 1


def test_monte_carlo_draws_are_reproducible_per_run(design):
    chunk = rbf.validation.monte_carlo_scenarios(design, range(10), seed=5)
    alone = rbf.validation.monte_carlo_scenarios(design, [7], seed=5)[0]
    assert chunk[7] == alone
    # the delays drawn cover 0 .. delay_steps (a spec asking for one sample of delay)
    import dataclasses
    delayed = dataclasses.replace(design, spec=design.spec.replace(delay_steps=1))
    draws = rbf.validation.monte_carlo_scenarios(delayed, range(40), 5)
    delays = {s.disturbances.delay for s in draws}
    assert delays == {0, 1}


@pytest.mark.parametrize("k,n", [(0, 10), (0, 10000), (3, 100), (17, 250)])
def test_clopper_pearson_bound(k, n):
    """The bound p is where seeing k or fewer events in n trials has probability 5 %."""
    p = rbf.validation.violation_upper_bound(k, n)
    assert stats.binom.cdf(k, n, p) == pytest.approx(0.05, rel=1e-9)


def test_monte_carlo_reports_the_runs_done(design):
    seen = []
    rbf.monte_carlo(design, runs=25, chunk=10, progress=seen.append)
    assert seen == [10, 20, 25]


# --- every flag driven by a metric just past its bound (issue 26) ------------------------------

SLACK = 1e-9
"""The documented relative slack of every certified bound (a run 1e-9 above still meets it)."""


def _metrics(design, **values):
    """One run's metrics, every one halfway inside its bound, then ``values`` set."""
    cert, spec = design.certificate, design.spec
    (v_lo, v_hi), (w_lo, w_hi) = spec.velocity_box
    steps = np.array(spec.acceleration_limits) * spec.robot.T0
    row = lambda x: np.array([x], dtype=float)  # noqa: E731
    pair = lambda x: np.array([x], dtype=float).reshape(1, 2)  # noqa: E731
    fields = dict(
        n_runs=1, metrics_from=30.0, n_samples=1200, T0=spec.robot.T0,
        distance_max=row(0.5 * cert.position_bound), iae=row(0.0), itae=row(0.0),
        ise=row(0.0), itse=row(0.0), e_max=pair(0.5 * np.array(cert.velocity_bound)),
        nu_max=pair(0.5 * np.array(cert.nu_bar)), accel_max=pair(0.5 * steps),
        target_accel_max=pair(0.5 * steps),
        v_range=pair([0.75 * v_lo + 0.25 * v_hi, 0.25 * v_lo + 0.75 * v_hi]),
        w_range=pair([0.75 * w_lo + 0.25 * w_hi, 0.25 * w_lo + 0.75 * w_hi]),
        weights_max=pair(0.5 * np.array(design.settings.weight_bound)),
        saturated_fraction=row(0.0), energy=row(1.0), command_peak=pair([0.1, 0.1]),
        v_ref_std=pair([0.0, 0.0]), first_bad=np.array([-1]), final_state=np.zeros((1, 5)))
    for key, value in values.items():
        fields[key] = value
    return rbf.MetricsResult(**fields)


def _past(design):
    """(check, metrics field, value just inside, value just past) for every bound."""
    cert = design.certificate
    W = design.settings.weight_bound
    base = _metrics(design)
    cases = [("position", "distance_max", lambda x: np.array([x]), cert.position_bound)]
    for name, field, bound in (("velocity", "e_max", cert.velocity_bound),
                               ("weights", "weights_max", W)):
        for ch, sfx in enumerate("vw"):
            def put(x, field=field, ch=ch):
                a = getattr(base, field).copy()
                a[0, ch] = x
                return a
            cases.append((f"{name}_{sfx}", field, put, bound[ch]))
    out = [(check, field, put(b * (1 + SLACK / 10)), put(b * (1 + 1e-6)))
           for check, field, put, b in cases]

    def edge(field, i, x):
        a = getattr(base, field).copy()
        a[0, i] = x
        return a
    # the premise the proofs imply: each end of each velocity range within +-V, +-W (the
    # bound's slack), any saturation
    pm = cert.premise
    for field, i, lim in (("v_range", 0, -pm.V), ("v_range", 1, pm.V),
                          ("w_range", 0, -pm.W), ("w_range", 1, pm.W)):
        out.append(("premise", field, edge(field, i, lim * (1 + SLACK / 10)),
                    edge(field, i, lim * (1 + 1e-6))))
    out.append(("premise", "saturated_fraction", np.array([0.0]), np.array([1e-4])))
    out.append(("diverged", "first_bad", np.array([-1]), np.array([0])))
    return out


def test_every_violation_flag_just_inside_and_just_past_its_bound(design):
    cases = _past(design)
    assert {c[0] for c in cases} == set(rbf.validation.CHECKS)
    clean = rbf.validation.violations(design, _metrics(design))
    assert not any(bool(v[0]) for v in clean.values())
    for check, field, inside, past in cases:
        held = rbf.validation.violations(design, _metrics(design, **{field: inside}))
        assert not any(bool(v[0]) for v in held.values()), (check, field, inside)
        broken = rbf.validation.violations(design, _metrics(design, **{field: past}))
        assert [k for k, v in broken.items() if v[0]] == [check], (check, field, past)
        assert bool(rbf.validation.any_violation(design, _metrics(design, **{field: past}))[0])


def test_a_nan_metric_is_a_violation(design):
    v = rbf.validation.violations(design, _metrics(design, distance_max=np.array([np.nan])))
    assert bool(v["position"][0])


def _at_median(design, runs, seed):
    """The design with its position bound at the median of the runs' worst distance: about
    half of the runs violate it, spread over every chunk."""
    m = rbf.simulate_metrics(rbf.validation.monte_carlo_scenarios(design, range(runs), seed),
                             metrics_from=rbf.validation.SETTLE_TIME)
    return _shrunk(design, float(np.median(m.distance_max)) / design.certificate.position_bound), m


def test_a_multi_chunk_count_equals_the_single_chunk_count(design):
    runs, seed = 30, 4
    shrunk, m = _at_median(design, runs, seed)
    expected = rbf.validation.violations(shrunk, m)
    one = rbf.monte_carlo(shrunk, runs=runs, seed=seed, chunk=runs)
    many = rbf.monte_carlo(shrunk, runs=runs, seed=seed, chunk=7)
    direct = {k: int(np.count_nonzero(v)) for k, v in expected.items()}
    assert 5 <= direct["position"] <= 25  # violations in every chunk of 7
    for res in (one, many):
        assert res.per_check == direct
        assert res.violations == int(np.count_nonzero(
            rbf.validation.any_violation(shrunk, m)))
        assert res.worst["position"] == pytest.approx(float(m.distance_max.max()), rel=1e-12)
    assert one.violation_probability_upper == many.violation_probability_upper
    assert one.worst == many.worst


def test_the_json_of_a_monte_carlo(design):
    res = rbf.monte_carlo(design, runs=4, seed=2, chunk=2)
    d = res.to_dict()
    assert d == {"runs": 4, "violations": res.violations,
                 "violation_probability_upper": rbf.validation.violation_upper_bound(
                     res.violations, 4),
                 "confidence": 0.95, "per_check": res.per_check, "worst": res.worst,
                 "update_law": "projection", "seed": 2, "holds": res.violations == 0}
    assert set(d["per_check"]) == set(rbf.validation.CHECKS)
    assert set(d["worst"]) == {"position", "velocity", "hypothesis", "weights", "target_accel",
                               "accel", "v_range", "w_range", "saturated_fraction",
                               "v_ref_std"}


@pytest.mark.parametrize("kw, name", [({"runs": 0}, "runs"), ({"runs": 2.5}, "runs"),
                                      ({"chunk": 0}, "chunk"), ({"seed": -1}, "seed"),
                                      ({"update_law": "paper"}, "update_law")])
def test_bad_monte_carlo_parameters_are_named(design, kw, name):
    with pytest.raises(ValueError, match=name):
        rbf.monte_carlo(design, **{"runs": 3, **kw})


@pytest.mark.parametrize("args, name", [((0, 0), "runs"), ((-1, 5), "violations"),
                                        ((6, 5), "violations"), ((1, 5, 1.0), "confidence")])
def test_bad_violation_bound_parameters_are_named(args, name):
    with pytest.raises(ValueError, match=name):
        rbf.validation.violation_upper_bound(*args)


def test_bad_scenario_seed_is_named(design):
    with pytest.raises(ValueError, match="seed"):
        rbf.validation.monte_carlo_scenarios(design, [0], seed=-1)


def test_every_run_violating_bounds_the_probability_at_one():
    assert rbf.validation.violation_upper_bound(5, 5) == 1.0
    assert rbf.validation.violation_upper_bound(4, 5) < 1.0


def test_the_draws_cover_the_covered_set(design):
    """200 runs' draws (no simulation): each quantity inside its range of the module docstring,
    both ends of each range reached to within a tenth of its width, the axes drawn apart."""
    from rbfanalysis.validation import montecarlo as mc
    spec = design.spec
    runs = rbf.validation.monte_carlo_scenarios(design, range(200), seed=1)
    dist = [s.disturbances for s in runs]
    masses = np.array([d.payload.mass if d.payload else 0.0 for d in dist])
    errors = np.array([d.param_error for d in dist])
    friction = np.array([d.friction.as_tuple() for d in dist])
    ratios = np.array([d.slip.ratio for d in dist])
    t_on = np.array([s.t_on for s in runs])

    def spans(x, lo, hi):
        assert np.all((x >= lo) & (x <= hi))
        assert x.min() <= lo + 0.1 * (hi - lo) and x.max() >= hi - 0.1 * (hi - lo)
    spans(masses, *spec.payload_range)
    for i in range(6):
        spans(errors[:, i], -spec.theta_rel_error, spec.theta_rel_error)
    for i, f in enumerate(spec.friction.as_tuple()):
        spans(friction[:, i], 0.0, f)
    spans(ratios, 0.0, spec.slip.ratio)
    spans(t_on, 0.0, mc.T_ON_MAX)
    assert {d.delay for d in dist} == set(range(spec.delay_steps + 1))
    # every run its own key (seed, run) of the streams: the campaign's seed, the run's index
    assert {s.seed for s in runs} == {1} and [s.run for s in runs] == list(range(200))


def test_the_start_is_drawn_around_the_reference(design):
    """The start is in the proofs' initial set: the point of interest on the reference's first
    point, the heading within START_HEADING of the reference's direction (drawn over the whole
    range), and velocities under which the point of interest moves as the reference does over
    the first sample (the unicycle's kinematics (1) of the point at distance a, written here)."""
    from rbfanalysis.validation import montecarlo as mc
    runs = rbf.validation.monte_carlo_scenarios(design, range(200), seed=1)
    robot = runs[0].robot
    r = runs[0].trajectory.samples(2, robot.T0)
    heading = np.arctan2(*(r[1] - r[0])[::-1])
    x0 = np.array([s.initial_state for s in runs])
    np.testing.assert_allclose(x0[:, :2], np.broadcast_to(r[0], (200, 2)), rtol=0, atol=1e-15)
    dh = x0[:, 2] - heading
    assert np.all(np.abs(dh) <= mc.START_HEADING)
    assert dh.min() < -0.8 * mc.START_HEADING and dh.max() > 0.8 * mc.START_HEADING
    psi, v, w = x0[:, 2], x0[:, 3], x0[:, 4]
    moving = np.stack([v * np.cos(psi) - robot.a * w * np.sin(psi),
                       v * np.sin(psi) + robot.a * w * np.cos(psi)], axis=1)
    np.testing.assert_allclose(moving, np.broadcast_to((r[1] - r[0]) / robot.T0, (200, 2)),
                               rtol=1e-12, atol=1e-14)


# --- a spec with a reference class ----------------------------------------------------------

REFERENCES = rbf.ReferenceClass((0.02, 0.0707), 0.2, 0.005)


def _chord_turn(traj, T0):
    """A circle's or a line's speed and turn per sample by hand (closed forms)."""
    if traj.kind == "line":
        return abs(traj.speed), 0.0
    return 2 * traj.radius * np.sin(abs(traj.rate) * T0 / 2) / T0, abs(traj.rate)


def test_without_a_class_every_run_follows_the_spec_circle(design):
    scs = rbf.validation.monte_carlo_scenarios(design, range(20))
    assert {sc.trajectory for sc in scs} == {design.scenario().trajectory}


def test_the_runs_of_a_class_follow_circles_eights_and_lines_inside_it(design):
    """Every drawn reference inside the class (circles and lines by their closed forms, the
    figure-eights and smooth paths by their samples' measures), each kind drawn, each run
    started on its own reference (the initial set), and the draws its own stream's: another
    seed, other paths; no two smooth paths alike."""
    spec = design.spec.replace(references=REFERENCES)
    wide = dataclasses.replace(design, spec=spec)
    scs = rbf.validation.monte_carlo_scenarios(wide, range(90))
    T0 = spec.robot.T0
    kinds = {sc.trajectory.kind for sc in scs}
    assert kinds == {"circle", "figure_eight", "line", "smooth"}
    smooth = [sc.trajectory.harmonics for sc in scs if sc.trajectory.kind == "smooth"]
    assert len(smooth) >= 10 and len(set(smooth)) == len(smooth)
    for sc in scs:
        traj = sc.trajectory
        if traj.kind in ("figure_eight", "smooth"):
            m = rbf.path_measures(traj.samples(sc.n_steps, T0), T0)
            assert not REFERENCES.outside(m)
        else:
            v, w = _chord_turn(traj, T0)
            assert 0.02 <= v <= 0.0707 * (1 + 1e-12) and w <= 0.2
            if traj.kind == "circle":
                assert traj.radius >= 2 * abs(spec.robot.a) * (1 - 1e-12)  # asin(sin) rounding
        r0 = traj.samples(1, T0)
        assert sc.initial_state[:2] == pytest.approx(tuple(r0[0]), abs=1e-15)
    other = rbf.validation.monte_carlo_scenarios(wide, range(10), seed=1)
    assert [sc.trajectory for sc in other] != [sc.trajectory for sc in scs[:10]]


@pytest.mark.slow
def test_a_design_proven_for_a_class_holds_on_its_references():
    """The class of speeds 0.02-0.0707 m/s, turns up to 0.2 rad/s and accelerations up to
    0.005 m/s^2 is proven for the default robot (measured 54.9 mm, beside 54.6 mm for the circle
    alone), and its Monte Carlo on circles, figure-eights, lines and smooth paths, counted from
    t = 0, finds no violation of any certified bound."""
    import contextlib
    import io
    with contextlib.redirect_stdout(io.StringIO()):
        wide = rbf.synthesize(rbf.DEFAULT_SPEC.replace(references=REFERENCES))
    cert = wide.certificate
    assert cert.holds and cert.proven
    assert cert.position_bound < wide.spec.position_bound_target
    res = rbf.monte_carlo(wide, runs=150)
    assert res.runs == 150 and res.violations == 0, res.per_check
    kinds = {sc.trajectory.kind for sc in rbf.validation.monte_carlo_scenarios(wide, range(150))}
    assert kinds == {"circle", "figure_eight", "line", "smooth"}
    # the extreme runs take the class's corners in turn: its circle, the fastest line, the
    # fastest and sharpest circles either way and the fastest eight, none left out
    V = len(wide.spec.uncertainty_points())
    corners = rbf.validation.extreme_references(wide.spec, wide.scenario().n_steps,
                                                wide.scenario().trajectory)
    assert [c.kind for c in corners] == ["circle", "line", "circle", "circle", "figure_eight"]
    ext = rbf.validation.extreme_scenarios(wide, range(0, 2 * V * 5, 2 * V))
    assert [sc.trajectory for sc in ext] == corners
    res = rbf.monte_carlo(wide, runs=2 * V * 5, kind="extreme")
    assert res.violations == 0, res.per_check


def test_worst_of_takes_each_extreme_of_the_velocity_ranges(design):
    """The worst values of two runs: each bounded quantity's largest, and of the velocity
    ranges the smallest lower end and the largest upper end (by hand from the rows)."""
    a, b = _metrics(design), _metrics(design, v_range=np.array([[-0.2, 0.1]]),
                                      w_range=np.array([[-0.9, 0.05]]),
                                      distance_max=np.array([0.01]))
    m = dataclasses.replace(a, n_runs=2, **{f: np.concatenate([getattr(a, f), getattr(b, f)])
                                            for f in ("distance_max", "e_max", "nu_max",
                                                      "weights_max", "target_accel_max",
                                                      "accel_max", "v_range", "w_range",
                                                      "saturated_fraction", "v_ref_std",
                                                      "first_bad")})
    w = rbf.validation.montecarlo.worst_of(m)
    assert w["v_range"] == [-0.2, float(a.v_range[0, 1])]
    assert w["w_range"] == [-0.9, float(a.w_range[0, 1])]
    assert w["position"] == float(a.distance_max[0])


def test_a_chunk_of_one_run_gives_the_same_counts(design):
    one = rbf.monte_carlo(design, runs=2, seed=3, chunk=1)
    two = rbf.monte_carlo(design, runs=2, seed=3, chunk=2)
    assert one.per_check == two.per_check and one.worst == two.worst and one.runs == 2
