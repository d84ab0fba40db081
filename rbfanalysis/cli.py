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


# --- reproduce / simulate ----------------------------------------------------------------------

DEFAULT_OUT = "rbfanalysis-out"


def _cmd_reproduce(args) -> int:
    from .experiment import reproduce
    from .plots import paper_figures
    from .simulate import DivergenceError

    out = Path(args.out if args.out is not None else DEFAULT_OUT)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out must be a directory; {out} is a file")
    try:
        res = reproduce(update_sign=args.update_sign, duration=args.duration,
                        fidelity=args.fidelity, seed=args.seed)
    except DivergenceError as exc:
        sys.stderr.write(f"rbfanalysis reproduce: {exc}\n")
        return EXIT_CHECK_FAILED
    out.mkdir(parents=True, exist_ok=True)
    figures = paper_figures(res.with_nn, res.without_nn, out)
    payload = res.to_dict()
    payload["figures"] = figures
    write_text_atomic(out / "reproduce.json",
                      json.dumps(_clean_floats(payload), indent=2, default=_json_default))
    if args.json:
        emit_json(payload)
    else:
        w = payload["window"]
        sys.stdout.write(f"distance error over the last lap ({w[0]:.1f}-{w[1]:.1f} s), m:\n")
        for key in ("without_nn", "with_nn"):
            st = payload[key]
            sys.stdout.write(f"  {key:11s} mean {st['mean']:.3e}  rms {st['rms']:.3e}  "
                             f"max {st['max']:.3e}\n")
        sys.stdout.write(f"  weights norm max {payload['weights_norm_max']:.3e}\n")
        sys.stdout.write(f"figures in {out}\n")
    return EXIT_OK


def _cmd_simulate(args) -> int:
    from .simulate import DivergenceError, load_scenario, simulate

    scenario = load_scenario(args.scenario)
    out = Path(args.out if args.out is not None else DEFAULT_OUT)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out must be a directory; {out} is a file")
    try:
        res = simulate(scenario)
    except DivergenceError as exc:
        sys.stderr.write(f"rbfanalysis simulate: {exc}\n")
        return EXIT_CHECK_FAILED
    out.mkdir(parents=True, exist_ok=True)
    csv = out / (Path(args.scenario).stem + ".csv")
    write_text_atomic(csv, res.to_csv())
    payload = {"scenario": str(args.scenario), "csv": str(csv), "n_steps": scenario.n_steps,
               "controller": scenario.controller, "metrics": res.metrics(),
               "final_state": res.final_state.tolist()}
    if args.json:
        emit_json(payload)
    else:
        d = payload["metrics"]["distance"]
        sys.stdout.write(f"{scenario.n_steps} steps; distance error mean {d['mean']:.3e} m, "
                         f"rms {d['rms']:.3e} m, max {d['max']:.3e} m\nwrote {csv}\n")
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

    p = sub.add_parser("reproduce", help="the paper's experiment (Figs. 5-8) with and "
                                         "without the compensator")
    _add_common(p)
    p.add_argument("--duration", type=float, default=250.0, help="run length in s (> 83)")
    p.add_argument("--update-sign", choices=("derived", "printed"), default="derived",
                   help="sign of the weight update (default: the derived one)")
    p.add_argument("--fidelity", choices=("euler", "continuous"), default="euler")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser("simulate", help="one run from a TOML scenario; writes a CSV")
    p.add_argument("scenario", metavar="SCENARIO.toml")
    _add_common(p)
    p.set_defaults(func=_cmd_simulate)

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
