"""The ``rbfanalysis`` command line.

Every subcommand takes ``--json`` (one JSON object on stdout, nothing else) and ``--out DIR``
(where it writes files). Exit status: 0 on success, 1 on a failed check, 2 on bad input (message on
stderr). The JSON key names are a contract (see the project's DESIGN): extend, never rename.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

__all__ = ["main"]

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2


class BadInput(ValueError):
    """Raised for invalid command-line input; reported on stderr with exit status 2."""


def _json_default(obj):
    # numpy scalars and arrays reach the JSON writer from result objects
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a dependency
        raise TypeError(f"not JSON serializable: {type(obj)!r}")
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj)!r}")


def _clean_floats(obj):
    """Replace non-finite floats by None so that the output is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean_floats(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean_floats(v) for v in obj]
    return obj


def emit_json(payload: dict) -> None:
    """Write one JSON object on stdout."""
    text = json.dumps(_clean_floats(json.loads(json.dumps(payload, default=_json_default))),
                      indent=2, allow_nan=False)
    sys.stdout.write(text + "\n")


def write_text_atomic(path: Path, text: str) -> None:
    """Write a text file so that a crash never leaves it half-written."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def _out_dir(args) -> Path | None:
    if getattr(args, "out", None) is None:
        return None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out must be a directory; {out} is a file")
    out.mkdir(parents=True, exist_ok=True)
    return out


# --- audit -----------------------------------------------------------------------------------

def _cmd_audit(args) -> int:
    from .paper import audit, audit_table_markdown, audit_table_text

    result = audit()
    out = _out_dir(args)
    if out is not None:
        write_text_atomic(out / "audit.md", audit_table_markdown(result))
    if args.json:
        emit_json(result.to_dict())
    else:
        sys.stdout.write(audit_table_text(result) + "\n")
    return EXIT_OK


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", help="directory for the files this command writes")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``rbfanalysis`` command."""
    parser = argparse.ArgumentParser(
        prog="rbfanalysis",
        description="Derive, audit, analyse and simulate the RBF neural compensator of "
                    "Rossomando, Soria and Carelli (2011).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("audit", help="derive each equation and compare it with the printed one")
    _add_common(p)
    p.set_defaults(func=_cmd_audit)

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
