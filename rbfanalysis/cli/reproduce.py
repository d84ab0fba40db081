"""``rbfanalysis reproduce`` (the paper's experiment) and ``rbfanalysis simulate`` (one run from a
TOML scenario)."""

from __future__ import annotations

import sys
from pathlib import Path

from ._common import (EXIT_CHECK_FAILED, EXIT_OK, BadInput, add_common, emit_json, json_text,
                      parse_gains, write_text_atomic)

__all__ = ["DEFAULT_OUT", "add_parser", "run", "run_simulate"]


DEFAULT_OUT = "rbfanalysis-out"
_LAW_OF_SIGN = {"derived": "gradient", "printed": "printed"}


def run(args) -> int:
    from ..experiment import reproduce
    from ..plots import paper_figures
    from ..simulate import DivergenceError

    out = Path(args.out if args.out is not None else DEFAULT_OUT)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out must be a directory; {out} is a file")
    if args.designed and args.gains:
        raise BadInput("--designed and --gains exclude each other")
    design = None
    if args.designed:
        from ..synthesis import GainDesign, synthesize
        design = synthesize()
        if not isinstance(design, GainDesign):  # pragma: no cover - the default spec is feasible
            raise BadInput("--designed: the default design spec is infeasible")
        gains = design.gains
    else:
        gains = parse_gains(args.gains)
    try:
        res = reproduce(update_law=args.update_law or _LAW_OF_SIGN[args.update_sign],
                        duration=args.duration, fidelity=args.fidelity, seed=args.seed,
                        gains=gains, design=design)
    except DivergenceError as exc:
        sys.stderr.write(f"rbfanalysis reproduce: {exc}\n")
        return EXIT_CHECK_FAILED
    out.mkdir(parents=True, exist_ok=True)
    figures = paper_figures(res.with_nn, res.without_nn, out)
    payload = res.to_dict()
    payload["figures"] = figures
    write_text_atomic(out / "reproduce.json",
                      json_text(payload))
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


def run_simulate(args) -> int:
    from ..scenario import load_scenario
    from ..simulate import DivergenceError, simulate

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


def add_parser(sub) -> None:
    """Register the subcommand with the parser's subparsers."""
    p = sub.add_parser("reproduce", help="the paper's experiment (Figs. 5-8) with and "
                                         "without the compensator")
    add_common(p)
    p.add_argument("--duration", type=float, default=250.0, help="run length in s (> 83)")
    p.add_argument("--update-sign", choices=("derived", "printed"), default="derived",
                   help="sign of the weight update (default: the derived one); see also "
                        "--update-law")
    p.add_argument("--update-law", choices=("gradient", "printed", "projection"),
                   help="the compensator's learning law (overrides --update-sign; "
                        "'projection' needs --gains weight_bound)")
    p.add_argument("--fidelity", choices=("euler", "continuous"), default="euler")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--gains", metavar="NAME=VALUE,...",
                   help="override PAPER_GAINS, e.g. k_x=0.3,k_v=0.4 (k_w and eta are not "
                        "adjusted to eq. 46)")
    p.add_argument("--designed", action="store_true",
                   help="run the built-in synthesis's controller (rbfanalysis design: gains, "
                        "learning law, tanh sign) with its spec's delay and position noise")
    p.set_defaults(func=run)

    p = sub.add_parser("simulate", help="one run from a TOML scenario; writes a CSV")
    p.add_argument("scenario", metavar="SCENARIO.toml")
    add_common(p)
    p.set_defaults(func=run_simulate)
