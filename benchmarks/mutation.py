"""Mutation testing of the modules that decide whether a user may trust a number (issue 26).

Two parts, run on demand (not in CI; they take minutes to hours):

``python benchmarks/mutation.py hand [--only N ...]``
    The 17 one-token changes of issue 26's table (and one more, the Lyapunov ball's maximum;
    six in the proof certificate of issue 20; seven in the stored solutions, the reference
    class and the C's coverage bits),
    each applied to a scratch copy of the package in a temporary folder (never to the work
    tree), with the test files that concern the module run against it (``-x``, first the test
    named in :data:`MUTANTS` as the one that catches it). Prints, per change, whether the
    suite failed (killed) and the first failing test; exits 1 if any survives.
``python benchmarks/mutation.py tool [--max-children 2] [--sample N --seed 26] [--modules ...]``
    mutmut (the ``[mutation]`` extra) on the six modules and the proof's six, as configured in
    ``[tool.mutmut]`` of ``pyproject.toml``: every mutant against the test files listed there,
    each in a worker forked from a server that only imported the package (so no cache filled
    by another mutant's run is shared); then ``mutmut results``. The README's testing section
    has the score and the survivors. With ``--sample N`` a uniform random sample of N of the
    mutants (of a ``mutants/`` folder generated before) is run: the score with its binomial
    uncertainty, in a fraction of the time.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CERT_TESTS = ["tests/test_certificate_chain.py", "tests/test_certificate_thresholds.py",
              "tests/test_certificate.py", "tests/test_bounds.py", "tests/test_model_error.py"]
TESTS = {
    "design/bounds.py": CERT_TESTS,
    "design/certificate.py": CERT_TESTS,
    "design/sampled.py": CERT_TESTS,
    "design/model_error.py": ["tests/test_model_error.py", *CERT_TESTS],
    "control/compensator.py": ["tests/test_compensator.py"],
    "validation/montecarlo.py": ["tests/test_montecarlo.py"],
    "validation/campaign.py": ["tests/test_campaign.py"],
    # the proof certificate of this round (issue 20)
    "design/lmi.py": ["tests/test_proof.py"],
    "design/lpv.py": ["tests/test_proof.py"],
    "design/premise.py": ["tests/test_proof.py"],
    "design/proof.py": ["tests/test_proof.py"],
    "symbolic/delayed.py": ["tests/test_proof.py"],
    # this round's stored solutions, reference class, coverage bits
    "design/synthesis.py": ["tests/test_stored.py", "tests/test_synthesis.py"],
    "design/stored.py": ["tests/test_stored.py"],
    "model/trajectories.py": ["tests/test_trajectories.py", "tests/test_spec.py"],
    "simulation/coverage.py": ["tests/test_spec.py", "tests/test_proof.py"],
    "validation/references.py": ["tests/test_montecarlo.py"],
    "deploy/csource.py": ["tests/test_export.py"],
    # the worst-case search and the smooth paths (2026-12-20, third session)
    "validation/adversary.py": ["tests/test_adversary.py", "tests/test_validate.py"],
}
"""The test files run against a change of each module (the mutmut run uses the same list)."""

MUTANTS = [
    # (module, old text, new text, what it means, the test that catches it)
    ("design/bounds.py", "b.f_bar[i] + weight_bound[i] * math.sqrt(spec.M) for i",
     "b.f_bar[i] for i", "u_bar without its W sqrt(M) term",
     "tests/test_certificate_chain.py::test_certify_agrees_with_the_second_computation"),
    ("design/bounds.py", "nf = [1 + K_MAX] * 2", "nf = [K_MAX] * 2",
     "the noise factor 1 + k_max written k_max",
     "tests/test_certificate_chain.py::test_certify_agrees_with_the_second_computation"),
    ("design/bounds.py", "    else:\n        R = math.inf\n", "    else:\n        R = R\n",
     "a fixed point not reached in MAX_ITERATIONS reported as converged",
     "tests/test_bounds.py::test_no_fixed_point_is_no_bound"),
    ("design/certificate.py", "for d in range(spec.delay_steps + 1):",
     "for d in range(spec.delay_steps):", "robust checks over delays 0 .. delay_steps - 1",
     "tests/test_certificate_chain.py::test_the_robust_conditions_cover_every_delay_up_to_"
     "delay_steps"),
    ("design/certificate.py", "learning_gain=share * gains.eta * spec.M",
     "learning_gain=share * gains.eta", "the learning loop's gain share * eta",
     "tests/test_certificate_thresholds.py::test_the_learning_loop_is_checked_at_the_gain_eta_M"),
    ("design/sampled.py", "return float(np.max(rho)) if", "return float(np.min(rho)) if",
     "the worst spectral radius over the uncertainty set taken as a min",
     "tests/test_certificate_chain.py::test_sampled_conditions_against_the_linearized_loop_at_"
     "the_vertices"),
    ("design/certificate.py", "margin = EQUALITY_TOL - abs(value - limit)",
     "margin = EQUALITY_TOL + abs(value - limit)", "the equality margin's sign",
     "tests/test_certificate_thresholds.py::test_an_equality_holds_within_its_tolerance_only"),
    ("design/model_error.py", "Om_t[..., :2]", "Om_t[..., 1:3]", "the Omega columns shifted",
     "tests/test_model_error.py::test_vertex_maximum_is_the_true_plants_inverse"),
    ("design/model_error.py", "(1 + SEARCH_TOL) + 1e-15", "(1 + SEARCH_TOL) + 1.0",
     "the guard's slack 1e-15 made 1.0",
     "tests/test_model_error.py::test_a_search_above_the_vertices_is_refused"),
    ("control/compensator.py", "bound[j % 2]), bound[j % 2])",
     "bound[(j + 1) % 2]), bound[(j + 1) % 2])", "the centres' box of the other channel",
     "tests/test_compensator.py::test_clip_centres_uses_each_entrys_own_box"),
    ("control/compensator.py", "clip_centres(xp, C_new, centre_bound)", "C_new",
     "the centres not projected",
     "tests/test_compensator.py::test_the_projection_law_keeps_weights_and_centres_in_their_sets"),
    ("validation/montecarlo.py",
     "np.max(np.abs(metrics.w_range), axis=1) > pm.W * tol)",
     "np.max(np.abs(metrics.w_range), axis=1) > np.inf)",
     "the premise's angular-velocity check dropped",
     "tests/test_montecarlo.py::test_every_violation_flag_just_inside_and_just_past_its_bound"),
    ("validation/montecarlo.py", "premise = metrics.saturated_fraction > 0\n",
     "premise = metrics.saturated_fraction > 0.5\n",
     "saturated at all made saturated half the time",
     "tests/test_montecarlo.py::test_every_violation_flag_just_inside_and_just_past_its_bound"),
    ("validation/montecarlo.py", "counts = {name: sum(r[0][name]",
     "counts = {name: max(r[0][name]", "violations over chunks added with max",
     "tests/test_montecarlo.py::test_a_multi_chunk_count_equals_the_single_chunk_count"),
    ("validation/campaign.py", '"metrics_from": mc.metrics_from,', "",
     "metrics_from left out of the campaign's identity",
     "tests/test_campaign.py::test_every_field_of_a_campaigns_identity_matters"),
    ("validation/campaign.py", '"design": _design_id(design),', '"design": None,',
     "the design's hash left out of the identity",
     "tests/test_campaign.py::test_every_field_of_a_campaigns_identity_matters"),
    ("validation/campaign.py", 'diverged[start:stop] = np.asarray(data["first_bad"]) >= 0',
     'diverged[start:stop] = np.asarray(data["first_bad"]) < 0',
     "diverged counting the healthy runs",
     "tests/test_campaign.py::test_campaign_counts_the_diverged_runs"),
    # not in the table: the Lyapunov ball's maximum over the uncertainty set
    ("design/certificate.py", "out.append(float(np.max(fn(u_bar[ch]",
     "out.append(float(np.min(fn(u_bar[ch]", "the Lyapunov ball's max taken as a min",
     "tests/test_certificate_chain.py::test_certify_agrees_with_the_second_computation"),
    # the proof of this round (issue 20): the exact check and what the certificate says of it
    ("design/lmi.py", "N[i, j] += lam_q * Pq[i, j]", "N[i, j] += Pq[i, j]",
     "the exact check's contraction lambda taken as 1",
     "tests/test_proof.py::test_exact_check_refuses_a_perturbed_ellipsoid"),
    ("design/lmi.py", "Mq = Pq - Cs.transpose() * Cs / t_q[name]", "Mq = Pq",
     "the exact check without the output bounds",
     "tests/test_proof.py::test_exact_check_refuses_a_perturbed_ellipsoid"),
    ("design/lmi.py", "ri[j] -= f * rk[j]", "ri[j] += f * rk[j]",
     "the exact LDL's elimination with the wrong sign",
     "tests/test_proof.py::test_exact_ldl_agrees_with_the_eigenvalues"),
    ("symbolic/delayed.py", "return k * Z - l * np.tanh(k * Z / l)",
     "return k * Z - l * np.tanh(k * Z)", "the tanh remainder's argument without 1/l",
     "tests/test_proof.py::test_tanh_remainder_bound_is_the_maximum_over_the_interval"),
    ("design/proof.py", "shown = u[i] < limit", "shown = True",
     "no saturation reported as shown when only assumed",
     "tests/test_proof.py::test_assumed_premise_is_reported_and_left_out_of_holds"),
    ("design/proof.py", "failed = next((p.delay for p in out if not p.proven), None)",
     "failed = None", "the longer delays proven after a failed one",
     "tests/test_proof.py::test_after_a_failed_delay_the_longer_ones_are_not_attempted"),
    # the stored solutions: never trusted without their key and a new certificate
    ("design/synthesis.py", "if cert.holds:  # the stored gains certified again",
     "if True:  # the stored gains certified again", "a stored solution taken on trust",
     "tests/test_stored.py::test_a_stored_solution_is_used_only_when_it_is_this_specs_and_"
     "certifies"),
    ("design/stored.py", 'if data.get("key") != key:', "if False:",
     "a stored solution of another key used",
     "tests/test_stored.py::test_a_stored_solution_is_used_only_when_it_is_this_specs_and_"
     "certifies"),
    # the reference class: its measures, its check, its draws
    ("model/trajectories.py", "float(length.max() / T0),", "float(length.mean() / T0),",
     "the fastest chord measured as the mean one",
     "tests/test_trajectories.py::test_path_measures_of_a_figure_eight_against_its_derivatives"),
    ("simulation/coverage.py",
     'if covered.references is not None and scenario.trajectory.kind != "setpoint":',
     "if False:",
     "a reference outside its class not reported",
     "tests/test_spec.py::test_a_reference_outside_the_class_warns"),
    ("validation/references.py", "if _inside(spec, path, n_steps):", "if True:",
     "a figure-eight or smooth path drawn without the check that it is inside the class",
     "tests/test_montecarlo.py::test_the_runs_of_a_class_follow_circles_eights_and_lines_"
     "inside_it"),
    # a survivor of the mutmut sample of 2026-12-20, masked there by the derived functions'
    # disk cache (mutmut's trampolines give every mutant one source hash)
    ("design/bounds.py", "bd.nu_bar: nu[1]})", "bd.nu_bar: nu[0]})",
     "the chain's E_w from the v channel's nu_bar",
     "tests/test_certificate_chain.py::test_certify_agrees_with_the_second_computation"),
    # the covered set in C
    ("deploy/csource.py", "        bits |= RBF_OUT_SPEED;\n", "",
     "the C leaving the premise's speed unreported",
     "tests/test_export.py::test_c_coverage_bits_mark_the_samples_a_run_leaves_the_premise"),
    # the worst-case search: its step, its counts, its best run; the smooth paths' draw
    ("validation/adversary.py", "sign = lambda g: np.where(g < 0, -1.0, 1.0)",
     "sign = lambda g: np.where(g < 0, 1.0, -1.0)",
     "the search descending instead of ascending",
     "tests/test_adversary.py::test_ascend_is_the_maximiser_of_the_linearization"),
    ("validation/adversary.py", "sl = slice(w_slice.start + ch, w_slice.stop, 2)",
     "sl = slice(w_slice.start + 1 - ch, w_slice.stop, 2)",
     "each channel's weights scaled to the other channel's ball",
     "tests/test_adversary.py::test_ascend_is_the_maximiser_of_the_linearization"),
    ("validation/adversary.py", "per_check[name] += int(np.count_nonzero(v[name]))",
     "per_check[name] = int(np.count_nonzero(v[name]))",
     "the search's violations of one target overwriting the others'",
     "tests/test_adversary.py::test_a_bound_below_the_worst_run_is_reported_broken"),
    ("validation/adversary.py", "i = int(np.nanargmax(value))", "i = int(np.nanargmin(value))",
     "the best run of a target taken as its least",
     "tests/test_adversary.py::test_the_search_beats_random_bang_bang_noise"),
    ("validation/references.py", "lambda rate: smooth_path(R, rate, harmonics)",
     "lambda rate: round_", "a smooth path drawn as its bare circle",
     "tests/test_montecarlo.py::test_the_runs_of_a_class_follow_circles_eights_and_lines_"
     "inside_it"),
    ("model/trajectories.py", "s_, c_ = np.sin((j + 2) * self.rate * t), np.cos((j + 2)",
     "s_, c_ = np.sin((j + 1) * self.rate * t), np.cos((j + 2)",
     "a smooth path's sine harmonics one order low",
     "tests/test_trajectories.py::test_smooth_path_against_its_derivatives"),
    # survivors of the mutmut sample of the proof's modules (2026-12-20, third session), whose
    # killing tests mutmut's map missed (during its stats run those tests read the proof that
    # an earlier test had stored) or that are new
    ("design/lmi.py", "r = np.asarray(u_bounds, dtype=float) / self.scale_u",
     "r = np.asarray(None, dtype=float) / self.scale_u", "the invariant level made NaN",
     "tests/test_proof.py::test_default_design_is_proven_with_pinned_bounds"),
    ("design/lpv.py", "g, h = p[2 * i], p[2 * i + 1]", "g, h = p[2 * i], p[2 * i - 1]",
     "each channel's rows with the other channel's h",
     "tests/test_proof.py::test_each_channels_rows_depend_on_its_own_parameters_only"),
    ("design/premise.py", 'if ch == "v" else (th[1], th[5], gains.k_w)',
     'if ch == "XXvXX" else (th[1], th[5], gains.k_w)',
     "the v channel's remainders with the omega channel's parameters",
     "tests/test_proof.py::test_default_design_is_proven_with_pinned_bounds"),
    ("design/proof.py", 'if data.get("key") == key:', "if data.get(None) == key:",
     "a stored proof never used", "tests/test_proof.py::test_a_stored_proof_is_written_read_"
     "back_whole_and_used"),
    ("design/proof.py", 'return {"delay": self.delay, "proven": self.proven,',
     'return {"delay": self.delay, "PROVEN": self.proven,', "a proof's JSON key renamed",
     "tests/test_proof.py::test_a_stored_proof_is_written_read_back_whole_and_used"),
    ("design/proof.py", 'pm["R_next"]', 'pm["r_next"]', "a stored premise read from a wrong key",
     "tests/test_proof.py::test_a_stored_proof_is_written_read_back_whole_and_used"),
    ("design/proof.py", '1.0 if p.proven else 0.0, "==", 1.0, "proven", method=p.method,',
     '1.0 if p.proven else 0.0, "==", 1.0, "PROVEN", method=p.method,',
     "the ellipsoid's condition not marked proven",
     "tests/test_proof.py::test_default_design_is_proven_with_pinned_bounds"),
    ("design/premise.py", "        if i == 0:\n            out.append(th[0] / T0 * gap",
     "        if i == 1:\n            out.append(th[0] / T0 * gap",
     "the command bounds' channels swapped",
     "tests/test_proof.py::test_command_peaks_against_their_closed_form"),
    ("design/premise.py", "k = gains.k_v if i == 0 else gains.k_w",
     "k = gains.k_v if i == 1 else gains.k_w", "the command bounds' velocity gains swapped",
     "tests/test_proof.py::test_command_peaks_against_their_closed_form"),
    ("design/premise.py", "T0 * d_bar + dk * (Rm + n2) + phi)",
     "T0 * d_bar + dk / (Rm + n2) + phi)",
     "the gains' anisotropy divided instead of multiplied in the command bound",
     "tests/test_proof.py::test_command_peaks_against_their_closed_form"),
    ("validation/adversary.py", 'runs = integer("runs", runs, 1)',
     'runs = integer("XXrunsXX", runs, 1)', "a bad runs reported under another name",
     "tests/test_adversary.py::test_worst_case_search_rejects_bad_input"),
]


def _pytest(cwd: Path, args, timeout: float) -> tuple[int, str]:
    env = dict(os.environ, PYTHONPATH=str(cwd), MPLBACKEND="Agg")
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o",
           "addopts=--strict-markers", "-rf", *args]
    try:
        proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return -1, "timeout"
    return proc.returncode, proc.stdout


def hand(only=None, timeout: float = 900.0) -> int:
    """Apply each change of :data:`MUTANTS` to a scratch copy and run its tests."""
    survivors = 0
    with tempfile.TemporaryDirectory(prefix="rbf-mutation-") as tmp:
        for n, (module, old, new, what, catcher) in enumerate(MUTANTS, 1):
            if only and n not in only:
                continue
            work = Path(tmp) / f"m{n:02d}"
            shutil.copytree(ROOT / "rbfanalysis", work / "rbfanalysis",
                            ignore=shutil.ignore_patterns("__pycache__"))
            shutil.copytree(ROOT / "tests", work / "tests",
                            ignore=shutil.ignore_patterns("__pycache__"))
            shutil.copy(ROOT / "pyproject.toml", work / "pyproject.toml")
            path = work / "rbfanalysis" / module
            source = path.read_text(encoding="utf-8")
            if source.count(old) != 1:
                raise SystemExit(f"mutant {n}: {old!r} occurs {source.count(old)} times in "
                                 f"{module}: the table is out of date")
            path.write_text(source.replace(old, new), encoding="utf-8")
            t0 = time.perf_counter()
            # the named test first, then every test file of the module
            code, out = _pytest(work, [catcher], timeout)
            first = catcher
            if code == 0:
                code, out = _pytest(work, TESTS[module], timeout)
                first = None
            failed = re.findall(r"^FAILED (.+?)(?: - |$)", out, flags=re.M)
            errors = re.findall(r"^ERROR (.+?)(?: - |$)", out, flags=re.M)
            killed = code != 0
            survivors += not killed
            by = (failed or errors or [first or "?"])[0] if killed else "-"
            print(f"{n:2d} {'killed ' if killed else 'SURVIVED'} {module:26s} {what}: {by} "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
            shutil.rmtree(work)
    print(f"{len(only or MUTANTS) - survivors} of {len(only or MUTANTS)} killed")
    return 1 if survivors else 0


def mutant_names() -> list[str]:
    """Every mutant mutmut generated for the six modules (from its ``mutants/`` folder; run
    ``mutmut run`` once, or ``tool`` without ``--sample``, to generate them)."""
    names = []
    for meta in sorted((ROOT / "mutants").rglob("*.py.meta")):
        names += sorted(json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"])
    return names


def tool(max_children: int = 2, sample: int | None = None, seed: int = 26,
         modules=None) -> int:
    """Run mutmut as configured in pyproject.toml (all mutants, or a uniform random sample of
    ``sample`` of them drawn with ``seed``, of the modules named in ``modules`` when given:
    paths under ``rbfanalysis/`` such as ``design/proof.py``), then print the results of those
    run."""
    names = []
    if sample:
        everything = mutant_names()
        if not everything:
            raise SystemExit("no mutants/ folder yet: run 'mutmut run' once to generate them")
        if modules:
            prefixes = tuple("rbfanalysis." + m.removesuffix(".py").replace("/", ".") + "."
                             for m in modules)
            everything = [n for n in everything if n.startswith(prefixes)]
            if not everything:
                raise SystemExit(f"no mutants of {modules}: are they in [tool.mutmut]?")
        rng = random.Random(seed)
        names = sorted(rng.sample(everything, min(sample, len(everything))))
        print(f"{len(names)} of {len(everything)} mutants, seed {seed}", flush=True)
    code = subprocess.call([sys.executable, "-m", "mutmut", "run", "--max-children",
                            str(max_children), *names], cwd=ROOT)
    summary = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"],
                             cwd=ROOT, capture_output=True, text=True).stdout
    status = dict(re.findall(r"^\s*(\S+): (.+)$", summary, flags=re.M))
    chosen = names or sorted(status)
    counts: dict = {}
    for name in chosen:
        counts[status.get(name, "?")] = counts.get(status.get(name, "?"), 0) + 1
    print(counts)
    for name in chosen:
        if status.get(name) not in ("killed", "timeout"):
            print(f"  {name}: {status.get(name, '?')}")
    return code


def main(argv=None) -> int:
    """The command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="part", required=True)
    h = sub.add_parser("hand", help="the issue's changes, one by one, on a scratch copy")
    h.add_argument("--only", type=int, nargs="*", help="numbers of the changes to apply")
    h.add_argument("--timeout", type=float, default=900.0, help="per pytest run, s")
    t = sub.add_parser("tool", help="mutmut on the six modules")
    t.add_argument("--max-children", type=int, default=2)
    t.add_argument("--sample", type=int, help="run a uniform random sample of this many mutants")
    t.add_argument("--seed", type=int, default=26, help="seed of the sample")
    t.add_argument("--modules", nargs="*", metavar="PATH",
                   help="sample only these modules' mutants (paths under rbfanalysis/)")
    args = ap.parse_args(argv)
    if args.part == "hand":
        return hand(args.only, args.timeout)
    return tool(args.max_children, args.sample, args.seed, args.modules)


if __name__ == "__main__":
    sys.exit(main())
