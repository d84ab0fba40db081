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
_LAW_OF_SIGN = {"derived": "gradient", "printed": "printed"}


def _cmd_reproduce(args) -> int:
    from .experiment import reproduce
    from .plots import paper_figures
    from .simulate import DivergenceError

    out = Path(args.out if args.out is not None else DEFAULT_OUT)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out must be a directory; {out} is a file")
    if args.designed and args.gains:
        raise BadInput("--designed and --gains exclude each other")
    if args.designed:
        from .synthesis import GainDesign, synthesize
        design = synthesize()
        if not isinstance(design, GainDesign):  # pragma: no cover - the default spec is feasible
            raise BadInput("--designed: the default design spec is infeasible")
        gains = design.gains
    else:
        gains = _parse_gains(args.gains)
    try:
        res = reproduce(update_law=args.update_law or _LAW_OF_SIGN[args.update_sign],
                        duration=args.duration,
                        fidelity=args.fidelity, seed=args.seed, gains=gains)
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
    from .scenario import load_scenario
    from .simulate import DivergenceError, simulate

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


# --- design ------------------------------------------------------------------------------------

def _cmd_design(args) -> int:
    from .plots import pareto_figure, save_figure
    from .falsification import falsify
    from .synthesis import DEFAULT_SPEC, GainDesign, load_spec, pareto_front, synthesize

    spec = load_spec(args.spec) if args.spec is not None else DEFAULT_SPEC
    out = _out_dir(args)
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
                          json.dumps(_clean_floats(payload), indent=2, default=_json_default))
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


# --- analyze -----------------------------------------------------------------------------------

def _parse_gains(text: str | None):
    """``"k_x=0.3,k_v=0.6"`` -> PAPER_GAINS with those fields replaced (validated by Gains)."""
    from dataclasses import fields, replace

    from .params import PAPER_GAINS, Gains

    if not text:
        return PAPER_GAINS
    known = {f.name for f in fields(Gains)}
    changes = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in known:
            raise BadInput(f"--gains: expected NAME=VALUE with NAME among {sorted(known)}; "
                           f"got {item!r}")
        try:
            changes[name] = int(value) if name in ("M", "t_a", "t_b") else float(value)
        except ValueError:
            raise BadInput(f"--gains: {name} must be a number; got {value!r}") from None
    return replace(PAPER_GAINS, **changes)


def _cmd_analyze(args) -> int:
    from .disturbances import Disturbances, Payload
    from .linear import OperatingPoint, analyze, frequency_response, pole_sweep, time_responses
    from .robustness import floquet, stability_map, uncertainty_sweep
    from .params import PIONEER_2DX
    from .trajectories import circle, line, setpoint

    gains = _parse_gains(args.gains)
    robot = PIONEER_2DX if args.a is None else PIONEER_2DX.__class__(
        theta=PIONEER_2DX.theta, a=args.a, T0=PIONEER_2DX.T0, name=PIONEER_2DX.name)
    if args.param_error is not None:
        try:
            err = tuple(float(e) for e in args.param_error.split(","))
        except ValueError:
            raise BadInput(f"--param-error must be 6 comma-separated numbers; "
                           f"got {args.param_error!r}") from None
    else:
        err = (0.0,) * 6
    try:
        payload = Payload(mass=args.payload) if args.payload else None
    except ValueError as exc:
        raise BadInput(f"--payload: payload {exc}") from None
    dist = Disturbances(payload=payload, param_error=err)
    traj = {"circle": circle, "line": lambda: line(speed=args.speed), "setpoint": setpoint}[
        args.trajectory]()
    op = OperatingPoint(robot=robot, gains=gains, trajectory=traj, disturbances=dist,
                        direction=args.direction)
    out = _out_dir(args)
    try:
        res = analyze(op)
        worst = uncertainty_sweep(op, rel_error=args.rel_error)
        fl = floquet(robot, gains, disturbances=dist)
    except ArithmeticError as exc:
        sys.stderr.write(f"rbfanalysis analyze: {exc}\n")
        return EXIT_CHECK_FAILED
    payload_json = {"trajectory": traj.kind, "direction": op.direction,
                    "gains": {k: getattr(gains, k) for k in ("k_x", "k_y", "l_x", "l_y", "k_v",
                                                             "k_w")},
                    "a": robot.a, "payload_mass": args.payload, "param_error": list(err)}
    payload_json.update(res.to_dict())
    payload_json["worst_case"] = dict(worst.worst, rel_error=args.rel_error,
                                      masses=sorted(set(worst.masses.tolist())),
                                      n_samples=int(worst.masses.size))
    payload_json["figure_eight"] = {"period_steps": fl.period_steps,
                                    "spectral_radius": fl.spectral_radius, "stable": fl.stable,
                                    "per_step_rates": fl.exponents.tolist()}
    if out is not None:
        from .plots import (
            plot_poles, plot_singular_values, plot_stability_map, plot_time_responses, save_figure,
        )
        sweep = None
        if traj.kind != "setpoint":
            sweep = pole_sweep(op, "speed", [0.02 * (i + 1) for i in range(25)])
        figs = {"poles.png": plot_poles(res, sweep),
                "stability_map.png": plot_stability_map(stability_map(op, n=args.map_size)),
                "singular_values.png": plot_singular_values(frequency_response(op)),
                "time_responses.png": plot_time_responses(time_responses(op))}
        payload_json["figures"] = [str(save_figure(f, out / n)) for n, f in figs.items()]
        write_text_atomic(out / "analyze.json", json.dumps(_clean_floats(payload_json), indent=2,
                                                           default=_json_default))
    if args.json:
        emit_json(payload_json)
    else:
        verdict = "stable" if res.stable else "UNSTABLE"
        sys.stdout.write(f"{traj.kind} ({op.direction}): spectral radius "
                         f"{res.spectral_radius:.4f}, {verdict}\n")
        for p, wn, z in zip(res.poles, res.natural_frequency, res.damping):
            sys.stdout.write(f"  pole {p.real:+.4f}{p.imag:+.4f}j  |p| {abs(p):.4f}  "
                             f"wn {wn:.3g} rad/s  zeta {z:.3g}\n")
        sys.stdout.write("  promised (separate design): "
                         + ", ".join(f"{p:+.4f}" for p in res.promised) + "\n")
        sys.stdout.write(f"  H2 {res.h2_norm:.4g}, Hinf {res.hinf_norm:.4g} "
                         f"(disturbances -> position error)\n")
        w = worst.worst
        sys.stdout.write(f"  worst case over the uncertainty set: radius "
                         f"{w['spectral_radius']:.4f} at payload {w['payload_mass']:g} kg, "
                         f"theta error {w['param_error']}\n")
        sys.stdout.write(f"  figure-eight Floquet: radius {fl.spectral_radius:.3g}, "
                         f"{'stable' if fl.stable else 'UNSTABLE'}\n")
    return EXIT_OK


# --- validate ----------------------------------------------------------------------------------

def _cmd_validate(args) -> int:
    from .validate import validate

    out = _out_dir(args)
    report = validate(n_monte_carlo=args.n_monte_carlo, seed=args.seed)
    payload = report.to_dict()
    if out is not None:
        write_text_atomic(out / "validate.json",
                          json.dumps(_clean_floats(payload), indent=2, default=_json_default))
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
                   help="use the gains of the built-in synthesis (rbfanalysis design)")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser("simulate", help="one run from a TOML scenario; writes a CSV")
    p.add_argument("scenario", metavar="SCENARIO.toml")
    _add_common(p)
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("design", help="CasADi synthesis of gains and eta with a certificate")
    p.add_argument("spec", metavar="SPEC.toml", nargs="?", help="design spec (default: built-in)")
    _add_common(p)
    p.add_argument("--falsify", action="store_true",
                   help="search for counterexamples outside the certified balls")
    p.add_argument("--pareto", type=int, metavar="N", default=0,
                   help="also compute an N-point Pareto front (eta vs ultimate bound)")
    p.set_defaults(func=_cmd_design)

    p = sub.add_parser("validate", help="every theory-vs-simulation check")
    _add_common(p)
    p.add_argument("--n-monte-carlo", type=int, default=1000, metavar="N",
                   help="scenarios of the Monte Carlo of the design's uncertainty set")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("analyze", help="linearized closed-loop analyses (poles, norms, "
                                       "robustness, stability map)")
    _add_common(p)
    p.add_argument("--gains", metavar="NAME=VALUE,...",
                   help="gains replacing the paper's defaults, e.g. k_x=0.3,k_v=0.6")
    p.add_argument("--trajectory", choices=("circle", "line", "setpoint"), default="circle")
    p.add_argument("--speed", type=float, default=0.1, help="speed of the line, m/s")
    p.add_argument("--direction", choices=("forward", "backward"), default="forward")
    p.add_argument("--payload", type=float, default=0.0, help="payload mass, kg")
    p.add_argument("--param-error", metavar="E1,...,E6",
                   help="relative error of theta1..theta6 of the true robot")
    p.add_argument("--a", type=float, help="point-of-interest offset, m")
    p.add_argument("--rel-error", type=float, default=0.1,
                   help="half-width of the relative theta box of the uncertainty set")
    p.add_argument("--map-size", type=int, default=50, help="grid points per gain of the map")
    p.set_defaults(func=_cmd_analyze)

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
