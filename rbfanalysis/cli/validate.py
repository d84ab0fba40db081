"""``rbfanalysis validate``: every theory-vs-simulation check."""

from __future__ import annotations

import sys

from ._common import (
    EXIT_CHECK_FAILED, EXIT_OK, add_cluster_options, add_common, add_robot_option,
    cluster_client, emit_json, integer, json_text, out_dir, progress_bar, robot_option,
    solver_output, write_text_atomic,
)

__all__ = ["add_parser", "run"]


def run(args) -> int:
    from ..design.results import GainDesign
    from ..design.spec import DEFAULT_SPEC
    from ..design.synthesis import synthesize
    from ..validation import validate
    from .design import load_spec_file, with_robot

    spec = load_spec_file(args.spec) if args.spec is not None else None
    robot = robot_option(args)
    if robot is not None:
        spec = with_robot(spec or DEFAULT_SPEC, robot)
    out = out_dir(args, files=("validate.json",))
    design = None
    if spec is not None:
        with solver_output():
            design = synthesize(spec)
        if not isinstance(design, GainDesign):  # nothing to validate, as in ``campaign``
            sys.stderr.write("the spec is infeasible: " + "; ".join(
                r.advice for r in design.relaxations) + "\n")
            if args.json:
                emit_json({"checks": [], "infeasible": design.to_dict()})
            return EXIT_CHECK_FAILED
    # each run of the Monte Carlo is repeated with the gradient law: twice the runs
    bar = progress_bar(2 * args.n_monte_carlo, "Monte Carlo runs", enabled=not args.json)
    with cluster_client(args) as client, bar as progress, solver_output():
        report = validate(design=design, n_monte_carlo=args.n_monte_carlo, seed=args.seed,
                          progress=progress, client=client,
                          n_worst_case=args.n_worst_case)
    payload = report.to_dict()
    if out is not None:
        write_text_atomic(out / "validate.json", json_text(payload))
    if args.json:
        emit_json(payload)
    else:
        last_note = None
        for c in report.checks:
            sys.stdout.write(f"  {c}\n")
            if not c.holds and c.form != "corrected":
                sys.stdout.write(f"        ({c.form} claim: expected to fail; {c.note})\n")
            elif c.note and c.note != last_note:
                # what "theory" and "simulated" are for this check (the JSON's note), once for
                # the checks that share it
                sys.stdout.write(f"        ({c.note})\n")
            last_note = c.note
        sys.stdout.write(("every check of the corrected theory holds" if report.passed else
                          "a check of the corrected theory FAILS")
                         + f"; printed-paper claims violated: {len(report.printed_violations)}\n")
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def add_parser(sub) -> None:
    """Register the subcommand with the parser's subparsers."""
    p = sub.add_parser("validate", help="every theory-vs-simulation check")
    p.add_argument("spec", metavar="SPEC.toml", nargs="?",
                   help="design spec whose design is checked (default: the built-in one)")
    add_common(p)
    add_robot_option(p, "the robot of the spec (replaces its [robot])")
    p.add_argument("--n-monte-carlo", type=integer(1), default=10000, metavar="N",
                   help="runs of the Monte Carlo of the design's covered set (default 10000; "
                        "each repeated with the gradient law for comparison)")
    p.add_argument("--n-worst-case", type=integer(1), default=256, metavar="N",
                   help="base runs of the worst-case search (default 256: every parameter "
                        "vertex at both friction ends; each pushed towards five targets)")
    p.add_argument("--seed", type=integer(0), default=0,
                   help="seed of the Monte Carlo draws (>= 0)")
    add_cluster_options(p)
    p.set_defaults(func=run)
