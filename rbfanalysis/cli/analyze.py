"""``rbfanalysis analyze``: the linear analyses for given gains."""

from __future__ import annotations

import sys

from ._common import (EXIT_CHECK_FAILED, EXIT_OK, BadInput, add_common, emit_json, json_text,
                      out_dir, parse_gains, write_text_atomic)

__all__ = ["add_parser", "run"]


def run(args) -> int:
    from ..disturbances import Disturbances, Payload
    from ..linear import analyze
    from ..operating_point import OperatingPoint
    from ..responses import frequency_response, time_responses
    from ..floquet import floquet
    from ..robustness import pole_sweep, stability_map, uncertainty_sweep
    from ..params import PIONEER_2DX
    from ..trajectories import circle, line, setpoint

    gains = parse_gains(args.gains)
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
    out = out_dir(args)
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
        from ..plots import save_figure
        from ..plots_linear import (
            plot_poles, plot_singular_values, plot_stability_map, plot_time_responses,
        )
        sweep = None
        if traj.kind != "setpoint":
            sweep = pole_sweep(op, "speed", [0.02 * (i + 1) for i in range(25)])
        figs = {"poles.png": plot_poles(res, sweep),
                "stability_map.png": plot_stability_map(stability_map(op, n=args.map_size)),
                "singular_values.png": plot_singular_values(frequency_response(op)),
                "time_responses.png": plot_time_responses(time_responses(op))}
        payload_json["figures"] = [str(save_figure(f, out / n)) for n, f in figs.items()]
        write_text_atomic(out / "analyze.json", json_text(payload_json))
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


def add_parser(sub) -> None:
    """Register the subcommand with the parser's subparsers."""
    p = sub.add_parser("analyze", help="linearized closed-loop analyses (poles, norms, "
                                       "robustness, stability map)")
    add_common(p)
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
    p.set_defaults(func=run)
