"""``rbfanalysis design``: CasADi synthesis of gains and eta with a certificate."""

from __future__ import annotations

import sys

from ._common import (EXIT_CHECK_FAILED, EXIT_OK, add_common, emit_json, json_text, out_dir,
                      write_text_atomic)

__all__ = ["add_parser", "run"]


def run(args) -> int:
    from ..plots import pareto_figure, save_figure
    from ..falsification import falsify
    from ..synthesis import DEFAULT_SPEC, GainDesign, load_spec, pareto_front, synthesize

    spec = load_spec(args.spec) if args.spec is not None else DEFAULT_SPEC
    out = out_dir(args)
    design = synthesize(spec)
    payload = design.to_dict()
    if isinstance(design, GainDesign):
        if args.falsify:
            fal = falsify(design)
            payload["falsification"] = {
                "found": fal.found, "starts": fal.starts, "best_delta_V": fal.best,
                "counterexamples": [{"loop": c.loop, "state": c.state, "delta_V": c.delta_V,
                                     "ball": c.ball} for c in fal.counterexamples]}
        if args.pareto:
            front = pareto_front(spec, n_points=args.pareto)
            payload["pareto"] = {"eta": front.eta.tolist(),
                                 "position_bound": front.position_bound.tolist()}
            if out is not None:
                save_figure(pareto_figure(front), out / "pareto.png")
    if out is not None:
        write_text_atomic(out / "design.json",
                          json_text(payload))
    if args.json:
        emit_json(payload)
    elif isinstance(design, GainDesign):
        g = design.gains
        sys.stdout.write(f"gains: k_x={g.k_x:.4g} k_y={g.k_y:.4g} l_x={g.l_x:.4g} l_y={g.l_y:.4g} "
                         f"k_v={g.k_v:.4g} k_w={g.k_w:.4g} eta={g.eta:.4g}\n")
        for c in design.certificate.conditions:
            mark = "holds" if c.holds else "FAILS"
            sys.stdout.write(f"  {mark:5s}  {c.name:45s} {c.value:.4g} {c.sense} {c.limit:g} "
                             f"(margin {c.margin:.3g})\n")
        sys.stdout.write(f"solver: {design.solver.status}, {design.solver.iterations} "
                         f"iterations, {design.solver.time:.3f} s\n")
    else:
        sys.stdout.write("infeasible: no gains meet the spec; relax:\n")
        for name, by, advice in design.relaxations:
            sys.stdout.write(f"  {advice}\n")
    if not isinstance(design, GainDesign):
        return EXIT_CHECK_FAILED
    if not design.certificate.holds:
        return EXIT_CHECK_FAILED
    return EXIT_OK


def add_parser(sub) -> None:
    """Register the subcommand with the parser's subparsers."""
    p = sub.add_parser("design", help="CasADi synthesis of gains and eta with a certificate")
    p.add_argument("spec", metavar="SPEC.toml", nargs="?", help="design spec (default: built-in)")
    add_common(p)
    p.add_argument("--falsify", action="store_true",
                   help="search for counterexamples outside the certified balls")
    p.add_argument("--pareto", type=int, metavar="N", default=0,
                   help="also compute an N-point Pareto front (eta vs ultimate bound)")
    p.set_defaults(func=run)
