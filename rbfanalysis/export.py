"""The controller as C99 for the robot's computer: one step of (7), (14)-(17), (19)-(26).

:func:`export_c` traces :func:`rbfanalysis.controllers.controller_step` (the one implementation
of the stack that the simulation also runs) with CasADi symbols into a ``casadi.Function`` named
``rbf_controller_step`` (:func:`controller_function`) and writes, with CasADi's code generator:

* ``rbf_controller_step.c`` / ``.h``: the generated step: the kinematic law (7) with its tanh
  sign, the causal prediction of ``v^c(k+1)`` (the pose one sample ahead by the nominal
  kinematics (4), then (7) there; eqs. 15 and 19), the inverse dynamics (14)-(17) on the nominal
  Omega, the RBF compensator (19)-(21) and its learning law (23)-(26) (``"gradient"``,
  ``"printed"``, or ``"projection"`` onto the weight ball and the centre box);
* ``rbf_controller.h`` / ``.c``: a small interface: the state struct (weights, centres, the last
  activation and pattern, the histories of ``v_N`` and ``v`` that make the input delays t_a, t_b
  of (19)), ``rbf_init`` (the design's initial network) and ``rbf_step``;
* ``main.c``: an example that reads measurements and references from stdin and writes the
  commands to stdout, and a ``Makefile`` (plain ``make`` builds it).

The design's numbers (nominal Omega, a, T0, gains, learning law, bounds, switch-on time) are
baked into the generated code as constants, printed with 17 significant digits (they round-trip
exactly); the arithmetic is the Python controller's, so the C commands equal the simulation's to
rounding. No Python at run time, no heap: the step works on the caller's struct and its own
stack.

Post-processing of the generated file: CasADi's calling convention passes work arrays and a
memory index that a purely scalar function leaves unused, which ``-Wextra`` flags; the export
adds ``(void)name;`` for each unused parameter at the top of the function that has it (see
:func:`silence_unused_parameters`), so the file compiles under ``-std=c99 -Wall -Wextra -Werror``
without disabling any warning.
"""

from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._kernels import casadi_ops
from ._layout import carry_layout, controller_state_layout
from ._loop import pack_controller, unpack_controller
from .controllers import SWITCH_TOL, controller_step
from .scenario import Scenario

__all__ = ["PREDICTORS", "STEP_FUNCTION", "CFLAGS", "SIGNALS", "CExport", "controller_function",
           "controller_initial_state", "design_scenario", "export_settings", "silence_unused_parameters", "export_c"]

PREDICTORS = ("none",)
"""Command-delay predictors the export knows: ``"none"`` (the controller predicts only
``v^c(k+1)``, from the nominal kinematics; no delay predictor exists in the package)."""

STEP_FUNCTION = "rbf_controller_step"
"""Name of the CasADi Function and of its generated C symbol."""

CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off")
"""Flags of the exported Makefile. ``-ffp-contract=off`` keeps gcc from fusing multiplies and
adds (it does on targets with FMA), so the C arithmetic stays the Python controller's."""

SIGNALS = (("v_c", 2), ("v_c_next", 2), ("e", 2), ("v_d", 2), ("v_N", 2), ("adapted", 1))
"""Signals of a step the C interface can log (:class:`rbf_signals`): the kinematic command (7),
its prediction at k+1, the velocity error, the inverse-dynamics command (17), the compensator
output (21), 1 where the network adapted."""

_SIG_KEYS = {"v_c": "vc", "v_c_next": "vc_next", "e": "e", "v_d": "vd", "v_N": "vN",
             "adapted": "gate"}


def design_scenario(design) -> Scenario:
    """The scenario that carries a design's controller: ``design`` itself if it is a
    :class:`~rbfanalysis.Scenario`, else ``design.scenario()``.

    Raises
    ------
    ValueError
        If ``design`` is neither (for example a ``GainDesign`` of a version without
        ``scenario()``).
    """
    if isinstance(design, Scenario):
        return design
    make = getattr(design, "scenario", None)
    if not callable(make):
        raise ValueError(f"design must be a Scenario or have a scenario() method returning one; "
                         f"got {type(design).__name__} without scenario()")
    sc = make()
    if not isinstance(sc, Scenario):
        raise ValueError(f"design.scenario() must return a Scenario; got {type(sc).__name__}")
    return sc


def _predictor(design, predictor):
    value = getattr(design, "predictor", "none") if predictor is None else predictor
    if value not in PREDICTORS:
        raise ValueError(f"predictor must be one of {PREDICTORS} (no command-delay predictor "
                         f"exists in rbfanalysis); got {value!r}")
    return value


def controller_function(design):
    """The controller step as ``casadi.Function`` ``rbf_controller_step``, the design's numbers
    as constants.

    Inputs ``state`` (the controller state, :func:`rbfanalysis._layout.controller_state_layout`),
    ``y`` (measured ``[r_x, r_y, psi, v, w]``), ``r_ref`` (``r_ref(k), r_ref(k+1), r_ref(k+2)``,
    6), ``on`` (1 from the switch-on time on); outputs ``state_next``, ``v_ref`` (the command
    before the robot's limits) and the signals of :data:`SIGNALS`.

    Parameters
    ----------
    design : Scenario or object with ``scenario()``

    Returns
    -------
    casadi.Function

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> F = rbf.controller_function(rbf.paper_scenario())
    >>> F.name(), F.name_in(), F.size1_out("v_ref")
    ('rbf_controller_step', ['state', 'y', 'r_ref', 'on'], 2)
    """
    import casadi as ca
    sc = design_scenario(design)
    st = sc.structure
    lay = controller_state_layout(st)
    x, y = ca.SX.sym("state", lay.size), ca.SX.sym("y", 5)
    r, on = ca.SX.sym("r_ref", 6), ca.SX.sym("on")
    split = (lambda v: [v[i] for i in range(v.shape[0])])
    cs = unpack_controller(lay.unpack(split(x)), st)
    ref = split(r)
    new, sig = controller_step(casadi_ops(), cs, split(y), ref[0:2], ref[2:4], ref[4:6], on,
                               sc.controller_parameters())
    outs = [ca.vertcat(*lay.pack(pack_controller(new))), ca.vertcat(*sig["cmd"])]
    outs += [ca.vertcat(*(sig[_SIG_KEYS[n]] if m > 1 else [sig[_SIG_KEYS[n]]]))
             for n, m in SIGNALS]
    return ca.Function(STEP_FUNCTION, [x, y, r, on], outs, ["state", "y", "r_ref", "on"],
                       ["state_next", "v_ref"] + [n for n, _ in SIGNALS], {"cse": True})


def controller_initial_state(design) -> np.ndarray:
    """The controller state at k = 0 as the simulation starts it: the network of
    :meth:`Scenario.initial_carry` (``init_rbf`` seeded ``[seed, 1]``, projected), zero
    activation, pattern and histories; laid out as the ``state`` of :func:`controller_function`.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> rbf.controller_initial_state(rbf.paper_scenario()).shape
    (123,)
    """
    sc = design_scenario(design)
    st = sc.structure
    c0, sl = sc.initial_carry(), carry_layout(st).slices
    return np.concatenate([c0[sl[n]] for n in controller_state_layout(st).names])


def export_settings(design, predictor: str | None = None) -> dict:
    """The settings of the exported controller (JSON-ready; an infinite bound is ``inf``).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> s = rbf.export_settings(rbf.paper_scenario())
    >>> s["controller"], s["update_law"], s["predictor"], s["t_on"], s["state_size"]
    ('rbf', 'gradient', 'none', 83.0, 123)
    """
    sc = design_scenario(design)
    p, g = sc.controller_parameters(), sc.gains
    return {
        "controller": sc.controller, "update_law": sc.update_law, "tanh_sign": sc.tanh_sign,
        "delay_steps": sc.disturbances.delay, "predictor": _predictor(design, predictor),
        "weight_bound": list(p["weight_bound"]), "centre_bound": list(p["centre_bound"]),
        "centre_rate": p["eta_c"], "sign_dv": list(p["sign_dv"]), "t_on": sc.t_on,
        "T0": sc.robot.T0, "a": sc.robot.a, "Omega": list(p["Omega"]),
        "gains": {n: getattr(g, n) for n in ("k_x", "k_y", "l_x", "l_y", "k_v", "k_w", "eta",
                                             "M", "t_a", "t_b", "Gamma", "epsilon")},
        "seed": sc.seed, "weight_scale": sc.weight_scale,
        "centre_spread": list(sc.centre_spread),
        "state_size": controller_state_layout(sc.structure).size,
    }


_FUNC = re.compile(r"^(?!\s)(?:[A-Za-z_][\w]*[ \t\*]+)+(?P<name>[A-Za-z_]\w*)\((?P<params>[^()]*)"
                   r"\)\s*\{", re.M)


def silence_unused_parameters(src: str) -> str:
    """``(void)name;`` added at the top of each function definition of ``src`` (C, functions at
    column 0) for each parameter its body never names.

    Examples
    --------
    >>> print(silence_unused_parameters("int f(int a, int *b) {\\n  return a;\\n}\\n"))
    int f(int a, int *b) {
      (void)b;
      return a;
    }
    <BLANKLINE>
    """
    out, pos = [], 0
    for m in _FUNC.finditer(src):
        if m.group("name") in ("if", "for", "while", "switch"):
            continue
        depth, i = 1, m.end()
        while depth and i < len(src):
            depth += {"{": 1, "}": -1}.get(src[i], 0)
            i += 1
        body = src[m.end():i]
        names = [re.findall(r"\w+", p)[-1] for p in m.group("params").split(",")
                 if re.findall(r"\w+", p) and p.strip() != "void"]
        unused = [n for n in names if not re.search(rf"\b{n}\b", body)]
        out.append(src[pos:m.end()])
        out.extend(f"\n  (void){n};" for n in unused)
        pos = m.end()
    out.append(src[pos:])
    return "".join(out)


def _c(value: float) -> str:
    """A double as a C literal that round-trips (Python's shortest repr)."""
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"cannot write the non-finite value {value!r} into C")
    text = repr(value)
    return text if any(ch in text for ch in ".en") else text + ".0"


def _fields(st):
    """(name, length, C declarator, comment) of the state struct, in the layout's order."""
    M, P = st.M, st.pattern_size
    doc = {
        "W": (f"W[{M}][2]", "weights w_i of eq. (21): column 0 channel v (m/s), 1 channel "
                            "omega (rad/s)"),
        "C": (f"C[{M}][{P}]", "centres c_i of eq. (20), in the units of S(k)"),
        "xi": (f"xi[{M}]", "activation xi(S(k-1)) of eq. (20), for the update at k"),
        "S": (f"S[{P}]", "the last pattern S(k-1) of eq. (19)"),
        "prev_on": ("prev_on", "1 if the compensator was on at k-1 (it adapts only then)"),
        "vN_hist": (f"vN_hist[{st.t_a - 1}][2]", "v_N(k-1) .. v_N(k-t_a+1), newest first"),
        "v_hist": (f"v_hist[{st.t_b - 1}][2]", "[v, w](k-1) .. [v, w](k-t_b+1), newest first"),
    }
    return [(name, n, *doc[name]) for name, n in controller_state_layout(st).fields]


def _header(sc: Scenario, settings: dict) -> str:
    st = sc.structure
    lay = controller_state_layout(st)
    members = "\n".join(f"    double {decl}; /* {text} */" for _, n, decl, text in _fields(st)
                        if n > 0)
    lines = "\n".join(f" *   {k} = {v}" for k, v in settings.items() if k != "gains")
    gains = ", ".join(f"{k} = {v}" for k, v in settings["gains"].items())
    return f"""/* rbf_controller.h: the RBF-compensated tracking controller of Rossomando, Soria and
 * Carelli (2011), exported by rbfanalysis: kinematic law (7), predicted v^c(k+1), inverse
 * dynamics (14)-(17) on the nominal model, RBF compensator (19)-(26).
 *
 * The design's settings are compiled into rbf_controller_step.c as constants:
{lines}
 *   gains: {gains}
 * (an infinite bound means none). One sample is T0 = {_c(sc.robot.T0)} s.
 *
 * Use: rbf_init(&s) once, then rbf_step(&s, y, r_ref, v_ref, NULL) every sample with the measured
 * y = [r_x, r_y, psi, v, w] (m, m, rad, m/s, rad/s) and r_ref = [r_ref(k), r_ref(k+1),
 * r_ref(k+2)] (x, y pairs, m). v_ref = [v, w] is the command before the robot's limits. No heap:
 * the state lives in the caller's struct. C99.
 */
#ifndef RBF_CONTROLLER_H
#define RBF_CONTROLLER_H

#define RBF_M {st.M}            /* neurons */
#define RBF_P {st.pattern_size}            /* length of the pattern S(k), eq. (19) */
#define RBF_TA {st.t_a}           /* input delays t_a, t_b of (19) */
#define RBF_TB {st.t_b}
#define RBF_NX {lay.size}          /* doubles in the flat state of rbf_controller_step */
#define RBF_T0 {_c(sc.robot.T0)}         /* sample time, s */
#define RBF_T_ON {_c(sc.t_on)}       /* switch-on time of the compensator, s */
#define RBF_USES_NN {1 if sc.controller == "rbf" else 0}      /* controller kind {sc.controller!r} */

#define RBF_OK 0
#define RBF_ERR_NONFINITE 1       /* a command or state was not finite: nothing changed */
#define RBF_ERR_STEP 2            /* the generated step reported a failure */

/* The controller's memory between samples. */
typedef struct {{
{members}
    long k; /* samples since rbf_init: k T0 >= RBF_T_ON switches the compensator on */
}} rbf_state;

/* What one step computed, for logging (pass NULL to rbf_step when not needed). */
typedef struct {{
    double v_c[2];      /* kinematic command (7) at k */
    double v_c_next[2]; /* its prediction at k+1 (eqs. 15, 19) */
    double e[2];        /* velocity error v_c - [v, w] */
    double v_d[2];      /* inverse-dynamics command (17) */
    double v_N[2];      /* compensator output (21) */
    double adapted;     /* 1 if the network adapted at k */
}} rbf_signals;

/* The state at k = 0: the design's initial network, empty histories. */
void rbf_init(rbf_state *s);

/* One sample: v_ref from y and r_ref; advances s. Returns RBF_OK, or an RBF_ERR_ code with s
 * unchanged and v_ref = [0, 0]. */
int rbf_step(rbf_state *s, const double y[5], const double r_ref[6], double v_ref[2],
             rbf_signals *signals);

#endif
"""


def _source(sc: Scenario) -> str:
    st = sc.structure
    lay = controller_state_layout(st)
    x0 = controller_initial_state(sc)
    copies = []
    for name, n, _, _ in _fields(st):
        if n == 0:
            continue
        target = f"&s->{name}" if name == "prev_on" else f"s->{name}"
        off = lay.slices[name].start
        copies.append((f"    memcpy(x + {off}, {target}, sizeof(s->{name}));",
                       f"    memcpy({target}, x + {off}, sizeof(s->{name}));"))
    pack = "\n".join(a for a, _ in copies)
    unpack = "\n".join(b for _, b in copies)
    rows = [", ".join(_c(v) for v in x0[i:i + 4]) for i in range(0, x0.size, 4)]
    init = ",\n    ".join(rows)
    sig_res = "\n".join(
        f"    res[{2 + j}] = signals ? {'&' if m == 1 else ''}signals->{n} : 0;"
        for j, (n, m) in enumerate(SIGNALS))
    return f"""/* rbf_controller.c: the interface of the exported controller (see rbf_controller.h). */
#include <math.h>
#include <string.h>

#include "rbf_controller.h"
#include "rbf_controller_step.h"

/* The state at k = 0 in the layout of rbf_controller_step (initial network of the design). */
static const double RBF_STATE0[RBF_NX] = {{
    {init}
}};

static void pack(const rbf_state *s, double *x)
{{
{pack}
}}

static void unpack(const double *x, rbf_state *s)
{{
{unpack}
}}

void rbf_init(rbf_state *s)
{{
    unpack(RBF_STATE0, s);
    s->k = 0;
}}

int rbf_step(rbf_state *s, const double y[5], const double r_ref[6], double v_ref[2],
             rbf_signals *signals)
{{
    double x[RBF_NX], x_next[RBF_NX], cmd[2], on;
    const casadi_real *arg[{STEP_FUNCTION}_SZ_ARG];
    casadi_real *res[{STEP_FUNCTION}_SZ_RES];
    casadi_int iw[{STEP_FUNCTION}_SZ_IW + 1];
    casadi_real w[{STEP_FUNCTION}_SZ_W + 1];
    int i;

    /* the same switch-on test as the simulation's: k T0 >= t_on, to within {SWITCH_TOL:g} s */
    on = (RBF_USES_NN && (double)s->k * RBF_T0 >= RBF_T_ON - {_c(SWITCH_TOL)}) ? 1.0 : 0.0;
    pack(s, x);
    arg[0] = x;
    arg[1] = y;
    arg[2] = r_ref;
    arg[3] = &on;
    res[0] = x_next;
    res[1] = cmd;
{sig_res}
    if ({STEP_FUNCTION}(arg, res, iw, w, 0) != 0) {{
        v_ref[0] = v_ref[1] = 0.0;
        return RBF_ERR_STEP;
    }}
    for (i = 0; i < RBF_NX; i++) {{
        if (!isfinite(x_next[i])) {{
            v_ref[0] = v_ref[1] = 0.0;
            return RBF_ERR_NONFINITE;
        }}
    }}
    if (!isfinite(cmd[0]) || !isfinite(cmd[1])) {{
        v_ref[0] = v_ref[1] = 0.0;
        return RBF_ERR_NONFINITE;
    }}
    unpack(x_next, s);
    s->k += 1;
    v_ref[0] = cmd[0];
    v_ref[1] = cmd[1];
    return RBF_OK;
}}
"""


MAIN_C = r"""/* main.c: the exported controller on stdin and stdout.
 *
 * Each input record is 11 numbers separated by white space (one line per sample):
 *   r_x r_y psi v w  r_xref(k) r_yref(k)  r_xref(k+1) r_yref(k+1)  r_xref(k+2) r_yref(k+2)
 * (the measured state, then the references); each output line is the command "v_ref w_ref"
 * (m/s, rad/s, before the robot's limits) with 17 significant digits. Exit status 0 at the end
 * of the input, 1 if the controller fails, 2 on malformed input.
 */
#include <stdio.h>

#include "rbf_controller.h"

int main(void)
{
    rbf_state s;
    double in[11], v_ref[2];
    long record = 0;
    int n, got, status;

    rbf_init(&s);
    for (;;) {
        got = 1;
        for (n = 0; n < 11; n++) {
            got = scanf("%lf", &in[n]);
            if (got != 1)
                break;
        }
        if (n == 0 && got == EOF)
            return 0;
        if (n < 11) {
            fprintf(stderr, "rbf_example: record %ld: expected 11 numbers, read %d\n",
                    record + 1, n);
            return 2;
        }
        status = rbf_step(&s, in, in + 5, v_ref, NULL);
        if (status != RBF_OK) {
            fprintf(stderr, "rbf_example: record %ld: the controller failed (code %d)\n",
                    record + 1, status);
            return 1;
        }
        printf("%.17g %.17g\n", v_ref[0], v_ref[1]);
        record++;
    }
}
"""


def _makefile() -> str:
    objs = "main.o rbf_controller.o rbf_controller_step.o"
    return (f"# Builds the example: plain `make`. No Python needed.\n"
            f"CFLAGS = {' '.join(CFLAGS)}\n"
            f"LDLIBS = -lm\n\n"
            f"rbf_example: {objs}\n\t$(CC) $(CFLAGS) -o $@ {objs} $(LDLIBS)\n\n"
            f"main.o: main.c rbf_controller.h\n"
            f"rbf_controller.o: rbf_controller.c rbf_controller.h rbf_controller_step.h\n"
            f"rbf_controller_step.o: rbf_controller_step.c rbf_controller_step.h\n\n"
            f"clean:\n\trm -f rbf_example {objs}\n\n.PHONY: clean\n")


@dataclass(frozen=True)
class CExport:
    """What :func:`export_c` wrote.

    Attributes
    ----------
    directory : str
        The folder.
    files : tuple of str
        The files written, relative to ``directory``.
    settings : dict
        :func:`export_settings` of the design.
    """

    directory: str
    files: tuple[str, ...]
    settings: dict = field(default_factory=dict)

    @property
    def paths(self) -> list[str]:
        """The files as paths."""
        return [str(Path(self.directory) / f) for f in self.files]

    def to_dict(self) -> dict:
        """The JSON payload of ``rbfanalysis export``."""
        return {"directory": self.directory, "files": self.paths, "function": STEP_FUNCTION,
                "build": f"make -C {self.directory}", "cflags": list(CFLAGS),
                "settings": self.settings}


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def export_c(design, path, predictor: str | None = None) -> CExport:
    """Write the design's controller as C99 into the folder ``path`` (see the module docstring).

    Parameters
    ----------
    design : Scenario or object with ``scenario()``
        Its controller is exported: the nominal robot, the gains (with ``weight_bound``), the
        kind, ``tanh_sign``, ``update_law``, ``centre_rate``, ``sign_dv``, ``centre_bound``, the
        initial network (``init_rbf(gains, [seed, 1], weight_scale, centre_spread)``, projected as
        in the simulation) and the switch-on time ``t_on``.
    path : path-like
        The folder (created if missing; an existing file is refused). Files are written
        atomically.
    predictor : str, optional
        Command-delay predictor, one of :data:`PREDICTORS` (default: ``design.predictor`` if it
        has one, else ``"none"``).

    Returns
    -------
    CExport

    Raises
    ------
    ValueError
        If the design has no scenario, the predictor is unknown or ``path`` is a file.

    Examples
    --------
    >>> import tempfile, rbfanalysis as rbf
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = rbf.export_c(rbf.paper_scenario(), tmp)
    >>> out.files
    ('rbf_controller_step.c', 'rbf_controller_step.h', 'rbf_controller.h', 'rbf_controller.c', \
'main.c', 'Makefile')
    """
    import casadi as ca
    sc = design_scenario(design)
    settings = export_settings(design, predictor)
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"path must be a directory; {folder} is a file")
    folder.mkdir(parents=True, exist_ok=True)
    F = controller_function(sc)
    texts = {}
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{STEP_FUNCTION}.c", {"with_header": True})
        cg.add(F)
        cg.generate(str(Path(tmp)) + os.sep)
        for suffix in (".c", ".h"):
            texts[STEP_FUNCTION + suffix] = (Path(tmp) / f"{STEP_FUNCTION}{suffix}").read_text(
                encoding="utf-8")
    texts[f"{STEP_FUNCTION}.c"] = silence_unused_parameters(texts[f"{STEP_FUNCTION}.c"])
    texts["rbf_controller.h"] = _header(sc, settings)
    texts["rbf_controller.c"] = _source(sc)
    texts["main.c"] = MAIN_C
    texts["Makefile"] = _makefile()
    for name, text in texts.items():
        _write_atomic(folder / name, text)
    return CExport(directory=str(folder), files=tuple(texts), settings=settings)
