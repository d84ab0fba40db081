"""``rbfanalysis validate``: every theory-vs-simulation check."""

from __future__ import annotations

import sys

from ._common import (EXIT_CHECK_FAILED, EXIT_OK, BadInput, add_common, emit_json, json_text,
                      out_dir, progress_bar, write_text_atomic)

__all__ = ["add_parser", "run"]


def run(args) -> int:
    from ..validate import validate

    if args.n_monte_carlo < 1:
        raise BadInput(f"--n-monte-carlo must be an integer >= 1; got {args.n_monte_carlo}")
    if args.seed < 0:
        raise BadInput(f"--seed must be an integer >= 0; got {args.seed}")
    out = out_dir(args)
    # each run of the Monte Carlo is repeated with the gradient law: twice the runs
    with progress_bar(2 * args.n_monte_carlo, "Monte Carlo runs", enabled=not args.json) as bar:
        report = validate(n_monte_carlo=args.n_monte_carlo, seed=args.seed, progress=bar)
    payload = report.to_dict()
    if out is not None:
        write_text_atomic(out / "validate.json", json_text(payload))
    if args.json:
        emit_json(payload)
    else:
        for c in report.checks:
            sys.stdout.write(f"  {c}\n")
            if not c.holds and c.form != "corrected":
                sys.stdout.write(f"        ({c.form} claim: expected to fail; {c.note})\n")
        sys.stdout.write(("every check of the corrected theory holds" if report.passed else
                          "a check of the corrected theory FAILS")
                         + f"; printed-paper claims violated: {len(report.printed_violations)}\n")
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def add_parser(sub) -> None:
    """Register the subcommand with the parser's subparsers."""
    p = sub.add_parser("validate", help="every theory-vs-simulation check")
    add_common(p)
    p.add_argument("--n-monte-carlo", type=int, default=10000, metavar="N",
                   help="runs of the Monte Carlo of the design's covered set (default 10000; "
                        "each repeated with the gradient law for comparison)")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo draws (>= 0)")
    p.set_defaults(func=run)
