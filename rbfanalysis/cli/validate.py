"""``rbfanalysis validate``: every theory-vs-simulation check."""

from __future__ import annotations

import sys

from ._common import (EXIT_CHECK_FAILED, EXIT_OK, add_common, emit_json, json_text, out_dir,
                      write_text_atomic)

__all__ = ["add_parser", "run"]


def run(args) -> int:
    from ..validate import validate

    out = out_dir(args)
    report = validate(n_monte_carlo=args.n_monte_carlo, seed=args.seed)
    payload = report.to_dict()
    if out is not None:
        write_text_atomic(out / "validate.json",
                          json_text(payload))
    if args.json:
        emit_json(payload)
    else:
        for c in report.checks:
            mark = "holds" if c.holds else "FAILS"
            sys.stdout.write(f"  {mark:5s} {c.form:9s} theory {c.theory:10.4g}  simulated "
                             f"{c.simulated:10.4g}  {c.name}\n")
        sys.stdout.write(("every check of the corrected theory holds" if report.passed else
                          "a check of the corrected theory FAILS")
                         + f"; printed-paper claims violated: {len(report.printed_violations)}\n")
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def add_parser(sub) -> None:
    """Register the subcommand with the parser's subparsers."""
    p = sub.add_parser("validate", help="every theory-vs-simulation check")
    add_common(p)
    p.add_argument("--n-monte-carlo", type=int, default=1000, metavar="N",
                   help="scenarios of the Monte Carlo of the design's uncertainty set")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run)
