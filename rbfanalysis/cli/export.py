"""``rbfanalysis export DESIGN --out DIR [--target host|cortex-m4f] [--precision double|single]``:
the design's controller as C99 (CasADi codegen), for this machine or a Cortex-M4F board (run
under qemu-system-arm), in double or single precision.

DESIGN is one of: the JSON that ``rbfanalysis design --json`` writes (its
``"controller_scenario"`` is the scenario's plain-dict form, its ``"predictor"`` the predictor
setting); a scenario TOML (the file of ``simulate``); a design spec TOML (``[robot]`` and
``[design]`` tables), synthesized first, whose design must provide ``scenario()``.
"""

from __future__ import annotations

import json
import sys
import tomllib

from .._files import read_text
from ._common import (EXIT_CHECK_FAILED, EXIT_OK, BadInput, add_common, emit_json, out_dir,
                      solver_output, stage)

__all__ = ["FILES", "add_parser", "run", "load_design"]

FILES = ("rbf_controller_step.c", "rbf_controller_step.h", "rbf_controller.h",
         "rbf_controller.c", "main.c", "startup.c", "rbf_math.h", "Makefile")
"""The files the export may write (checked not to be taken by folders before any work;
``startup.c`` for the Cortex-M target, ``rbf_math.h`` with ``--math portable``)."""


def load_design(path):
    """What a DESIGN file holds, ready for :func:`rbfanalysis.export_c`: a ``Scenario``, or a
    synthesized design, and the predictor setting (None: the design's own). Raises
    :class:`BadInput` naming the file and what is wrong."""
    from ..simulation import scenario_from_dict
    from ..validation.design_file import DESIGN_KEYS, design_from_dict

    try:
        path, text = read_text(path, "DESIGN")
    except ValueError as exc:
        raise BadInput(str(exc)) from None
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise BadInput(f"DESIGN file {path} is not valid JSON: {exc}") from None
        if not isinstance(data, dict) or "controller_scenario" not in data:
            raise BadInput(f"DESIGN file {path} has no 'controller_scenario' (the scenario of "
                           "the design, as `rbfanalysis design --json` writes it)")
        if all(k in data for k in DESIGN_KEYS):
            # a whole design: its scenario carries the covered set (the C checks it)
            try:
                return design_from_dict(data, f"DESIGN file {path}"), data.get("predictor")
            except ValueError as exc:
                raise BadInput(str(exc)) from None
        try:
            scenario = scenario_from_dict(data["controller_scenario"])
        except ValueError as exc:
            raise BadInput(f"DESIGN file {path}: controller_scenario: {exc}") from None
        return scenario, data.get("predictor")
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise BadInput(f"DESIGN file {path} is neither JSON nor valid TOML: {exc}") from None
    if "design" in data and set(data) <= {"robot", "design"}:
        from ..design import spec_from_dict, synthesize
        try:
            spec = spec_from_dict(data)
        except ValueError as exc:
            raise BadInput(f"DESIGN file {path} is not a valid design spec: {exc}") from None
        stage("export", "synthesizing the design of the spec...")
        return synthesize(spec), None
    try:
        return scenario_from_dict(data), None
    except ValueError as exc:
        raise BadInput(f"DESIGN file {path} is not a scenario: {exc}") from None


def run(args) -> int:
    from ..deploy import export_c
    from ..design import InfeasibleDesign

    if args.out is None:
        raise BadInput("--out DIR is required: the folder the C files are written to")
    out = out_dir(args, files=FILES)
    with solver_output():
        design, predictor = load_design(args.design)
    if isinstance(design, InfeasibleDesign):
        sys.stderr.write("rbfanalysis export: the spec is infeasible: no design to export\n")
        if args.json:
            emit_json({"feasible": False, "files": [], "error": "the spec is infeasible"})
        return EXIT_CHECK_FAILED
    with solver_output():
        result = export_c(design, out, predictor=predictor, target=args.target,
                          precision=args.precision, math=args.math)
    payload = result.to_dict()
    if args.json:
        emit_json(payload)
    else:
        s = result.settings
        sys.stdout.write(f"exported the {s['controller']} controller ({s['update_law']} law, "
                         f"tanh sign {s['tanh_sign']:+d}; {result.target}, {result.precision} "
                         f"precision) to {result.directory}:\n")
        for path in result.paths:
            sys.stdout.write(f"  {path}\n")
        sys.stdout.write(f"build: {payload['build']}\nrun:   {payload['run']}\n")
    return EXIT_OK


def add_parser(sub) -> None:
    """Register the subcommand with the parser's subparsers."""
    p = sub.add_parser("export", help="the design's controller as C99 source, header, example "
                                      "and Makefile")
    p.add_argument("design", metavar="DESIGN",
                   help="design JSON (design --json), scenario TOML or design spec TOML")
    p.add_argument("--target", choices=("host", "cortex-m4f"), default="host",
                   help="host: this machine's gcc (default); cortex-m4f: arm-none-eabi-gcc, "
                        "`make qemu INPUT=FILE` runs it under qemu-system-arm (mps2-an386)")
    p.add_argument("--precision", choices=("double", "single"), default="double",
                   help="the step's and the interface's reals: double (default) or float")
    p.add_argument("--math", choices=("system", "portable"), default="system",
                   help="exp, sin, cos, tanh of the double step: the C library's (default) or "
                        "rbf_math.h's, the same bits on every target")
    add_common(p)
    p.set_defaults(func=run)
