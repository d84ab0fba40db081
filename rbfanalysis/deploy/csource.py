"""The C text of :func:`rbfanalysis.export_c`: the interface around the generated step of (7),
(14)-(17), (19)-(26).

The header ``rbf_controller.h`` (the design's settings as comments and macros, the state struct
in the order of :func:`rbfanalysis.simulation.layout.controller_state_layout`, ``rbf_init`` and
``rbf_step``), its implementation ``rbf_controller.c`` (packing the struct into the flat state of
the generated ``rbf_controller_step``, the switch-on test of the simulation, the finiteness
check), the example ``main.c`` and the host's ``Makefile``; and the post-processing of the generated
file (:func:`silence_unused_parameters`). Every real of the interface is ``rbf_real``, the
``casadi_real`` of the generated step: ``double``, or ``float`` for the single-precision export
(:data:`PRECISIONS`); the example reads and prints doubles in either case.
"""

from __future__ import annotations

import re
import textwrap

import numpy as np

from ..control.controllers import LEARNING_KINDS, SWITCH_TOL
from ..simulation.layout import controller_state_layout

__all__ = ["STEP_FUNCTION", "CFLAGS", "SIGNALS", "PRECISIONS", "MAIN_C",
           "silence_unused_parameters", "c_literal", "c_type", "switch_on_sample", "state_fields",
           "header_text", "interface_text", "makefile_text"]

STEP_FUNCTION = "rbf_controller_step"
"""Name of the CasADi Function and of its generated C symbol."""

CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off")
"""Flags of the exported Makefile. ``-ffp-contract=off`` keeps gcc from fusing multiplies and
adds (it does on targets with FMA), so the C arithmetic stays the Python controller's."""

SIGNALS = (("v_c", 2), ("v_c_next", 2), ("e", 2), ("v_d", 2), ("v_N", 2), ("adapted", 1))
"""Signals of a step the C interface can log (:class:`rbf_signals`): the kinematic command (7),
its prediction at k+1, the velocity error, the inverse-dynamics command (17), the compensator
output (21), 1 where the network adapted."""

PRECISIONS = {"double": "double", "single": "float"}
"""The export's precisions and their C type (``rbf_real``, CasADi's ``casadi_real``)."""

LONG_MAX32 = 2147483647
"""The largest ``long`` on every C99 target (32 bits at least): the switch-on sample's cap."""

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


def c_literal(value: float) -> str:
    """A double as a C literal that round-trips (Python's shortest repr)."""
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"cannot write the non-finite value {value!r} into C")
    text = repr(value)
    return text if any(ch in text for ch in ".en") else text + ".0"


def c_type(precision: str) -> str:
    """The C type of ``rbf_real`` for a precision of :data:`PRECISIONS`.

    Raises
    ------
    ValueError
        If ``precision`` is not one of :data:`PRECISIONS`.
    """
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {tuple(PRECISIONS)}; got {precision!r}")
    return PRECISIONS[precision]


def switch_on_sample(t_on: float, T0: float) -> int:
    """The first sample k with ``k T0 >= t_on - SWITCH_TOL`` in double precision: the test of
    :meth:`rbfanalysis.Scenario.switch_on`, done once here so that the C step compares integers
    (k T0 rounds monotonically in k, so ``k >= K_ON`` is that test for every k). Capped at
    :data:`LONG_MAX32`.

    Examples
    --------
    >>> switch_on_sample(83.0, 0.1), switch_on_sample(0.0, 0.1), switch_on_sample(0.25, 0.1)
    (830, 0, 3)
    """
    bound = float(t_on) - SWITCH_TOL
    if not bound <= LONG_MAX32 * float(T0):
        return LONG_MAX32
    k = max(0, int(np.ceil(bound / T0)))
    while k > 0 and (k - 1) * T0 >= bound:
        k -= 1
    while k * T0 < bound:
        k += 1
    return min(k, LONG_MAX32)


def state_fields(st):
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
        "theta_hat": ("theta_hat[6]", "the adaptive law's estimate of theta (kind 'adaptive'; "
                                      "unused otherwise)"),
        "regressor": ("regressor[6]", "the adaptive law's regressor of the last sample"),
        "sigma_prev": ("sigma_prev[2]", "the velocity target sigma (16) of the last sample"),
    }
    return [(name, n, *doc[name]) for name, n in controller_state_layout(st).fields]


def _coverage_macros(sc):
    """``(RBF_COVERED, RBF_V_PREMISE, RBF_W_PREMISE, comment)`` of the header from the
    scenario's covered set (:mod:`rbfanalysis.simulation.coverage`): the run-time checks of
    :func:`rbfanalysis.simulation.coverage.run_outside` (a saturated command, the premise's
    velocities left)."""
    cov = sc.covered
    limits = None if cov is None else cov.velocity_limits
    V, W = ("INFINITY", "INFINITY") if limits is None else map(c_literal, limits)
    if cov is None:
        comment = (" * this scenario carries no certificate (no covered set): coverage stays 0.\n"
                   " */")
    else:
        comment = (" * a saturated command always; the premise's |v|, |w| when a proof gives them.\n"
                   " * Checked here: what one controller sees. Not checked: the delay, the\n"
                   " * payload, theta, friction, slip and noise of the robot (see the design's\n"
                   " * covered set).\n */")
    return (0 if cov is None else 1), V, W, comment


def header_text(sc, settings: dict, precision: str = "double") -> str:
    """``rbf_controller.h``: the settings, the state struct, the interface; reals of the C type
    of ``precision`` (:func:`c_type`)."""
    st = sc.structure
    lay = controller_state_layout(st)
    real = c_type(precision)
    members = "\n".join(f"    rbf_real {decl}; /* {text} */" for _, n, decl, text in
                        state_fields(st) if n > 0)
    lines = "\n".join(f" *   {k} = {v}" for k, v in settings.items() if k != "gains")
    items = [f"{k}={v}" for k, v in settings["gains"].items()]
    gains = "\n *     ".join(w.replace("=", " = ") for w in textwrap.wrap(", ".join(items), 80))
    cov_flag, V_text, W_text, coverage_comment = _coverage_macros(sc)
    return f"""/* rbf_controller.h: the RBF-compensated tracking controller of Rossomando, Soria and
 * Carelli (2011), exported by rbfanalysis: kinematic law (7), predicted v^c(k+1), inverse
 * dynamics (14)-(17) on the nominal model, RBF compensator (19)-(26).
 *
 * The design's settings are compiled into rbf_controller_step.c as constants:
{lines}
 *   gains:
 *     {gains}
 * (an infinite bound means none). One sample is T0 = {c_literal(sc.robot.T0)} s.
 *
 * Precision: {precision} (every real is rbf_real, the casadi_real of rbf_controller_step).
 *
 * Use: rbf_init(&s) once, then rbf_step(&s, y, r_ref, v_ref, NULL) every sample with the measured
 * y = [r_x, r_y, psi, v, w] (m, m, rad, m/s, rad/s) and r_ref = [r_ref(k), r_ref(k+1),
 * r_ref(k+2)] (x, y pairs, m). v_ref = [v, w] is the command before the robot's limits. No heap:
 * the state lives in the caller's struct. C99. s.coverage != 0 after a step: the run has left
 * what the certificate covers (RBF_OUT_ bits below); the controller goes on, its bounds do not.
 */
#ifndef RBF_CONTROLLER_H
#define RBF_CONTROLLER_H

#define RBF_M {st.M}            /* neurons */
#define RBF_P {st.pattern_size}            /* length of the pattern S(k), eq. (19) */
#define RBF_TA {st.t_a}           /* input delays t_a, t_b of (19) */
#define RBF_TB {st.t_b}
#define RBF_NX {lay.size}          /* reals in the flat state of rbf_controller_step */
#define RBF_T0 {c_literal(sc.robot.T0)}         /* sample time, s */
#define RBF_T_ON {c_literal(sc.t_on)}       /* switch-on time of the compensator, s */
#define RBF_K_ON {switch_on_sample(sc.t_on, sc.robot.T0)}L       /* its sample: on from k >= it */
#define RBF_SINGLE {1 if precision == "single" else 0}       /* 1: rbf_real is float */

typedef {real} rbf_real;
#define RBF_LEARNS {1 if sc.controller in LEARNING_KINDS else 0}      /* kind {sc.controller!r} */

#define RBF_OK 0
#define RBF_ERR_NONFINITE 1       /* a command or state was not finite: nothing changed */
#define RBF_ERR_STEP 2            /* the generated step reported a failure */

/* What the design's certificate covers, checked at every step into rbf_state.coverage:
{coverage_comment}
#define RBF_COVERED {cov_flag}          /* 1: the design carries a certificate's covered set */
#define RBF_V_MAX {c_literal(sc.robot.v_max)}         /* the robot's limits, m/s and rad/s */
#define RBF_W_MAX {c_literal(sc.robot.w_max)}
#define RBF_V_PREMISE {V_text}     /* the proof's premise: max |v|, m/s */
#define RBF_W_PREMISE {W_text}     /* and max |w|, rad/s */
#define RBF_OUT_SATURATED 1u      /* a command beyond the robot's limits (it saturates) */
#define RBF_OUT_SPEED 2u          /* the measured |v| above the premise's */
#define RBF_OUT_TURN 4u           /* the measured |w| above the premise's */

/* The controller's memory between samples. */
typedef struct {{
{members}
    long k; /* samples since rbf_init: k >= RBF_K_ON (k T0 >= RBF_T_ON) switches the RBF on */
    unsigned coverage; /* RBF_OUT_ bits of every step since rbf_init (kept once set): not 0
                        * means this run left what the certificate covers, its bounds void */
}} rbf_state;

/* What one step computed, for logging (pass NULL to rbf_step when not needed). */
typedef struct {{
    rbf_real v_c[2];      /* kinematic command (7) at k */
    rbf_real v_c_next[2]; /* its prediction at k+1 (eqs. 15, 19) */
    rbf_real e[2];        /* velocity error v_c - [v, w] */
    rbf_real v_d[2];      /* inverse-dynamics command (17) */
    rbf_real v_N[2];      /* compensator output (21) */
    rbf_real adapted;     /* 1 if the network adapted at k */
}} rbf_signals;

/* The state at k = 0: the design's initial network, empty histories. */
void rbf_init(rbf_state *s);

/* One sample: v_ref from y and r_ref; advances s. Returns RBF_OK, or an RBF_ERR_ code with s
 * unchanged and v_ref = [0, 0] (signals, when given, then hold the failed step's values). */
int rbf_step(rbf_state *s, const rbf_real y[5], const rbf_real r_ref[6], rbf_real v_ref[2],
             rbf_signals *signals);

#endif
"""


def interface_text(sc, x0) -> str:
    """``rbf_controller.c``: ``rbf_init`` (the state ``x0`` at k = 0, rounded to ``rbf_real``
    by the compiler) and ``rbf_step`` (through ``step_on``, the step with the switch given)."""
    st = sc.structure
    lay = controller_state_layout(st)
    copies = []
    for name, n, _, _ in state_fields(st):
        if n == 0:
            continue
        target = f"&s->{name}" if name == "prev_on" else f"s->{name}"
        off = lay.slices[name].start
        copies.append((f"    memcpy(x + {off}, {target}, sizeof(s->{name}));",
                       f"    memcpy({target}, x + {off}, sizeof(s->{name}));"))
    pack = "\n".join(a for a, _ in copies)
    unpack = "\n".join(b for _, b in copies)
    rows = [", ".join(c_literal(v) for v in x0[i:i + 4]) for i in range(0, x0.size, 4)]
    init = ",\n    ".join(rows)
    sig_res = "\n".join(
        f"    res[{2 + j}] = signals ? {'&' if m == 1 else ''}signals->{n} : 0;"
        for j, (n, m) in enumerate(SIGNALS))
    return f"""/* rbf_controller.c: the exported controller's interface (see rbf_controller.h). */
#include <math.h>
#include <string.h>

#include "rbf_controller.h"
#include "rbf_controller_step.h"

/* rbf_real and casadi_real must be one type (a negative array size otherwise) */
typedef char rbf_real_is_casadi_real[sizeof(rbf_real) == sizeof(casadi_real) ? 1 : -1];

/* The state at k = 0 in the layout of rbf_controller_step (initial network of the design). */
static const rbf_real RBF_STATE0[RBF_NX] = {{
    {init}
}};

static void pack(const rbf_state *s, rbf_real *x)
{{
{pack}
}}

static void unpack(const rbf_real *x, rbf_state *s)
{{
{unpack}
}}

void rbf_init(rbf_state *s)
{{
    unpack(RBF_STATE0, s);
    s->k = 0;
    s->coverage = 0u;
}}

/* The RBF_OUT_ bits of one step: the tests of rbfanalysis.simulation.coverage.run_outside
 * (a channel saturates when v_ref^2 >= limit^2 (1 + 1e-7), as the simulation counts it). */
static unsigned outside(const rbf_real y[5], const rbf_real v_ref[2])
{{
    unsigned bits = 0u;
    if (!RBF_COVERED)
        return bits;
    if ((double)v_ref[0] * v_ref[0] >= RBF_V_MAX * RBF_V_MAX * 1.0000001
        || (double)v_ref[1] * v_ref[1] >= RBF_W_MAX * RBF_W_MAX * 1.0000001)
        bits |= RBF_OUT_SATURATED;
    if (fabs((double)y[3]) > RBF_V_PREMISE)
        bits |= RBF_OUT_SPEED;
    if (fabs((double)y[4]) > RBF_W_PREMISE)
        bits |= RBF_OUT_TURN;
    return bits;
}}

/* One sample with the compensator's switch given (on: 1 or 0). */
static int step_on(rbf_state *s, const rbf_real y[5], const rbf_real r_ref[6], rbf_real on,
                   rbf_real v_ref[2], rbf_signals *signals)
{{
    rbf_real x[RBF_NX], x_next[RBF_NX], cmd[2];
    const casadi_real *arg[{STEP_FUNCTION}_SZ_ARG];
    casadi_real *res[{STEP_FUNCTION}_SZ_RES];
    casadi_int iw[{STEP_FUNCTION}_SZ_IW + 1];
    casadi_real w[{STEP_FUNCTION}_SZ_W + 1];
    int i;

    pack(s, x);
    arg[0] = x;
    arg[1] = y;
    arg[2] = r_ref;
    arg[3] = &on;
    res[0] = x_next;
    res[1] = cmd;
{sig_res}
    if ({STEP_FUNCTION}(arg, res, iw, w, 0) != 0) {{
        v_ref[0] = v_ref[1] = 0;
        return RBF_ERR_STEP;
    }}
    for (i = 0; i < RBF_NX; i++) {{
        if (!isfinite(x_next[i])) {{
            v_ref[0] = v_ref[1] = 0;
            return RBF_ERR_NONFINITE;
        }}
    }}
    if (!isfinite(cmd[0]) || !isfinite(cmd[1])) {{
        v_ref[0] = v_ref[1] = 0;
        return RBF_ERR_NONFINITE;
    }}
    unpack(x_next, s);
    s->k += 1;
    v_ref[0] = cmd[0];
    v_ref[1] = cmd[1];
    s->coverage |= outside(y, v_ref);
    return RBF_OK;
}}

int rbf_step(rbf_state *s, const rbf_real y[5], const rbf_real r_ref[6], rbf_real v_ref[2],
             rbf_signals *signals)
{{
    /* the simulation's switch-on test, k T0 >= t_on to within {SWITCH_TOL:g} s, as k >= RBF_K_ON */
    return step_on(s, y, r_ref, (RBF_LEARNS && s->k >= RBF_K_ON) ? 1 : 0, v_ref, signals);
}}
"""


MAIN_C = r"""/* main.c: the exported controller on a file or stdin, the commands on stdout.
 *
 * rbf_example [FILE] reads FILE (or stdin without one). Each input record is 11 numbers
 * separated by white space (one line per sample):
 *   r_x r_y psi v w  r_xref(k) r_yref(k)  r_xref(k+1) r_yref(k+1)  r_xref(k+2) r_yref(k+2)
 * (the measured state, then the references), read as doubles and handed to the controller as
 * rbf_real; each output line is the command "v_ref w_ref" (m/s, rad/s, before the robot's
 * limits) as doubles with 17 significant digits, whatever rbf_real is. Exit status 0 at the end
 * of the input, 1 if the controller fails, 2 on malformed input or a file that cannot be read.
 * Each time the run leaves more of what the design's certificate covers (new bits in
 * rbf_state.coverage), one line on stderr says which; the commands and the exit status do not
 * change.
 */
#include <stdio.h>

#include "rbf_controller.h"

int main(int argc, char **argv)
{
    rbf_state s;
    double in[11];
    rbf_real y[11], v_ref[2];
    long record = 0;
    unsigned reported = 0u;
    int n, got, status;
    FILE *input = stdin;

    if (argc > 1 && (input = fopen(argv[1], "r")) == NULL) {
        fprintf(stderr, "rbf_example: cannot open %s\n", argv[1]);
        return 2;
    }
    rbf_init(&s);
    for (;;) {
        got = 1;
        for (n = 0; n < 11; n++) {
            got = fscanf(input, "%lf", &in[n]);
            if (got != 1)
                break;
            y[n] = (rbf_real)in[n];
        }
        if (n == 0 && got == EOF)
            return 0;
        if (n < 11) {
            fprintf(stderr, "rbf_example: record %ld: expected 11 numbers, read %d\n",
                    record + 1, n);
            return 2;
        }
        status = rbf_step(&s, y, y + 5, v_ref, NULL);
        if (status != RBF_OK) {
            fprintf(stderr, "rbf_example: record %ld: the controller failed (code %d)\n",
                    record + 1, status);
            return 1;
        }
        printf("%.17g %.17g\n", (double)v_ref[0], (double)v_ref[1]);
        record++;
        if (s.coverage != reported) {
            fprintf(stderr, "rbf_example: record %ld: outside the certificate's covered set "
                    "(coverage 0x%x:%s%s%s)\n", record, s.coverage,
                    s.coverage & RBF_OUT_SATURATED ? " saturated" : "",
                    s.coverage & RBF_OUT_SPEED ? " speed" : "",
                    s.coverage & RBF_OUT_TURN ? " turn" : "");
            reported = s.coverage;
        }
    }
}
"""


def makefile_text() -> str:
    """The example's Makefile (:data:`CFLAGS`)."""
    objs = "main.o rbf_controller.o rbf_controller_step.o"
    return (f"# Builds the example: plain `make`. No Python needed.\n"
            f"CFLAGS = {' '.join(CFLAGS)}\n"
            f"LDLIBS = -lm\n\n"
            f"rbf_example: {objs}\n\t$(CC) $(CFLAGS) -o $@ {objs} $(LDLIBS)\n\n"
            f"main.o: main.c rbf_controller.h\n"
            f"rbf_controller.o: rbf_controller.c rbf_controller.h rbf_controller_step.h\n"
            f"rbf_controller_step.o: rbf_controller_step.c rbf_controller_step.h\n\n"
            f"clean:\n\trm -f rbf_example {objs}\n\n.PHONY: clean\n")
