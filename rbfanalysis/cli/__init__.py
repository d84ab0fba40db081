"""The ``rbfanalysis`` command line.

Every subcommand takes ``--json`` (one JSON object on stdout, nothing else) and ``--out DIR``
(where it writes files). Exit status: 0 on success, 1 on a failed check, 2 on bad input (message on
stderr). The JSON key names are a contract (see the project's DESIGN): extend, never rename.
Each subcommand is a module of this package with ``add_parser(subparsers)`` and ``run(args)``.
"""

from __future__ import annotations

import argparse
import sys

from . import analyze, audit, campaign, compare, design, export, reproduce, validate
from ._common import EXIT_BAD_INPUT, BadInput

__all__ = ["main", "build_parser"]

COMMANDS = (audit, reproduce, design, validate, analyze, export, compare, campaign)
"""The subcommand modules, in the order of the help text."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``rbfanalysis`` command."""
    parser = argparse.ArgumentParser(
        prog="rbfanalysis",
        description="Derive, audit, analyse, tune and simulate the RBF neural compensator of "
                    "Rossomando, Soria and Carelli (2011).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on bad usage, 0 on --help
        return int(exc.code or 0)
    try:
        return int(args.func(args))
    except (BadInput, ValueError) as exc:
        sys.stderr.write(f"rbfanalysis {args.command}: error: {exc}\n")
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
