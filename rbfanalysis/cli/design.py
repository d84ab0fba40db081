"""``rbfanalysis design``: CasADi synthesis of gains and eta with a certificate."""

from __future__ import annotations

import sys

from ._common import (EXIT_CHECK_FAILED, EXIT_OK, BadInput, add_common, emit_json, json_text,
                      out_dir, write_text_atomic)

__all__ = ["add_parser", "run"]


def _text(design, fal, front) -> str:
    """The design, its certificate and the optional studies, for the terminal."""
    g, cert, st = design.gains, design.certificate, design.settings
    lines = [f"gains: k_x={g.k_x:.4g} k_y={g.k_y:.4g} l_x={g.l_x:.4g} l_y={g.l_y:.4g} "
             f"k_v={g.k_v:.4g} k_w={g.k_w:.4g} eta={g.eta:.4g}",
             f"controller: update_law={st.update_law} tanh_sign={st.tanh_sign:+d} "
             f"weight_bound=({st.weight_bound[0]:.4g}, {st.weight_bound[1]:.4g}) "
             f"delay_steps={design.spec.delay_steps} predictor={design.predictor}",
             f"certified: position bound {cert.position_bound:.4g} m, velocity bounds "
             f"({cert.velocity_bound[0]:.4g} m/s, {cert.velocity_bound[1]:.4g} rad/s), "
             f"u_bar = f_bar + W sqrt(M) = ({cert.u_bar[0]:.4g}, {cert.u_bar[1]:.4g})",
             "conditions:"]
    lines += [f"  {c}" for c in cert.conditions]
    lines += [f"choice: {key}: {why}" for key, why in design.choices.items()]
    lines.append(f"solver: {design.solver.status}, {design.solver.iterations} iterations, "
                 f"{design.solver.solves} solves, {design.solver.time:.3f} s")
    if fal is not None:
        if fal.found:
            lines.append(f"falsification ({fal.update_law} law): FOUND {len(fal.counterexamples)}"
                         " way(s) out of the certified set:")
            for c in fal.counterexamples:
                lines.append(f"  {c.loop}: {c.delta_V:.4g} (bound {c.ball:.4g})")
        else:
            lines.append(f"falsification ({fal.update_law} law, {fal.starts} starts per search): "
                         f"nothing leaves the certified set; best: " + ", ".join(
                             f"{k} {v:.4g}" for k, v in fal.best.items() if v is not None))
    if front is not None:
        ok = front.feasible
        lines.append(f"Pareto front: {int(ok.sum())} of {ok.size} points certified; eta "
                     f"{min(front.eta[ok], default=float('nan')):.4g}-"
                     f"{max(front.eta[ok], default=float('nan')):.4g}, bound "
                     f"{min(front.position_bound[ok], default=float('nan')):.4g}-"
                     f"{max(front.position_bound[ok], default=float('nan')):.4g} m")
    return "\n".join(lines) + "\n"


def run(args) -> int:
    from ..falsification import falsify
    from ..plots import pareto_figure, save_figure
    from ..spec import DEFAULT_SPEC, load_spec
    from ..synthesis import GainDesign, pareto_front, synthesize

    if args.pareto != 0 and args.pareto < 2:
        raise BadInput(f"--pareto must be 0 (none) or an integer >= 2; got {args.pareto}")
    spec = load_spec(args.spec) if args.spec is not None else DEFAULT_SPEC
    out = out_dir(args)
    design = synthesize(spec)
    payload = design.to_dict()
    fal = front = None
    if isinstance(design, GainDesign):
        if args.falsify:
            fal = falsify(design)
            payload["falsification"] = {
                "found": fal.found, "starts": fal.starts, "best_delta_V": fal.best,
                "update_law": fal.update_law,
                "counterexamples": [{"loop": c.loop, "state": c.state, "delta_V": c.delta_V,
                                     "ball": c.ball} for c in fal.counterexamples]}
        if args.pareto:
            front = pareto_front(spec, n_points=args.pareto)
            payload["pareto"] = {"eta": front.eta.tolist(),
                                 "position_bound": front.position_bound.tolist(),
                                 "feasible": front.feasible.tolist()}
            if out is not None:
                save_figure(pareto_figure(front), out / "pareto.png")
    if out is not None:
        write_text_atomic(out / "design.json", json_text(payload))
    if args.json:
        emit_json(payload)
    elif isinstance(design, GainDesign):
        sys.stdout.write(_text(design, fal, front))
    else:
        sys.stdout.write("infeasible: no gains meet the spec; relax:\n")
        for r in design.relaxations:
            sys.stdout.write(f"  {r.advice}\n")
    if not isinstance(design, GainDesign) or not design.certificate.holds:
        return EXIT_CHECK_FAILED
    if fal is not None and fal.found:
        return EXIT_CHECK_FAILED
    return EXIT_OK


def add_parser(sub) -> None:
    """Register the subcommand with the parser's subparsers."""
    p = sub.add_parser("design", help="CasADi synthesis of gains and eta with a certificate")
    p.add_argument("spec", metavar="SPEC.toml", nargs="?", help="design spec (default: built-in)")
    add_common(p)
    p.add_argument("--falsify", action="store_true",
                   help="search for a way out of the certified set (exit 1 if one is found)")
    p.add_argument("--pareto", type=int, metavar="N", default=0,
                   help="also compute an N-point Pareto front (eta vs ultimate bound)")
    p.set_defaults(func=run)
