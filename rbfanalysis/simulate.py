"""Closed-loop simulation: one run or a batch of scenarios, with metrics.

The loop per sample k (Fig. 2 of the paper): measure (true state plus noise), run the controller
stack of :mod:`rbfanalysis.controllers` (kinematic law (7), predicted v_c(k+1), inverse dynamics
(14)-(17), RBF compensator (19)-(26)), saturate at the robot's limits, delay by whole samples, and
step the plant of :mod:`rbfanalysis.plant` ((4)-(5), or (1)-(2) integrated) with the slip and
friction of :mod:`rbfanalysis.disturbances`.

The step is written once (``_loop_step``, over a math namespace) and traced into a
``casadi.Function`` named ``closed_loop_step``; a run is its ``mapaccum`` over the samples, a batch
a ``map`` of that over scenarios (all without the interpreter per step). For large batches,
``simulate_batch(..., compile=True)`` has CasADi generate C for the run function, compiles it with
gcc and loads it with ``casadi.external``. ``backend="numpy"`` runs the same step in a Python
loop on floats (the reference for the tests). Randomness (noise, slip, the network's initial
weights and centres) is drawn before the run from numpy generators seeded by the scenario's
``seed``: the disturbances from ``default_rng([seed, 0])`` and the network from
``default_rng([seed, 1])``, so runs with and without the compensator see the same disturbances.

A run that diverges (a non-finite value, or a state beyond :data:`STATE_BOUND`) raises
:class:`DivergenceError` naming the step and the reason; it never returns numbers.
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import shutil
import subprocess
import tempfile
import tomllib
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ._checks import integer, nonnegative, positive
from .controllers import CONTROLLER_KINDS, UPDATE_SIGNS, _controller_step, _params, init_rbf
from .disturbances import Disturbances, Noise, Payload, Slip
from .params import PAPER_GAINS, PIONEER_2DX, Gains, RobotParams, robot_from_table
from .plant import CASADI_OPS, FIDELITIES, NUMPY_OPS, Friction, _plant_step
from .trajectories import Trajectory

__all__ = [
    "Scenario",
    "SimulationResult",
    "DivergenceError",
    "STATE_BOUND",
    "simulate",
    "simulate_batch",
    "CompileWarning",
    "BatchSummary",
    "scenario_from_dict",
    "load_scenario",
]

STATE_BOUND = {"position": 1e3, "v": 1e3, "w": 1e4, "command": 1e6, "weights": 1e8}
"""Bounds beyond which a run is declared diverged (m, m/s, rad/s, command units, weight norm)."""

_N_INPUT = 14
_P_NAMES = ("th1", "th2", "th3", "th4", "th5", "th6", "Om1", "Om2", "Om3", "Om4", "Om5", "Om6",
            "a", "T0", "k_x", "k_y", "l_x", "l_y", "k_v", "k_w", "eta", "eta_c", "Gamma",
            "epsilon", "tanh_sign", "update_sign", "sign_v", "sign_w", "use_dyn", "use_nn",
            "v_max", "w_max", "coulomb_v", "viscous_v", "coulomb_w", "viscous_w", "slip_ratio")
_Y_NAMES = (("state", 5), ("v_c", 2), ("v_c_next", 2), ("e", 2), ("v_d", 2), ("v_N", 2),
            ("v_ref", 2), ("command", 2), ("adapted", 1), ("saturated", 1),
            ("weights_norm", 1), ("r_tilde", 2), ("distance", 1))


class DivergenceError(RuntimeError):
    """A simulation left the sane range; the message names the step and the reason."""


# --- scenario ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs.

    Parameters
    ----------
    robot : RobotParams
        The nominal robot, the controller's model (the true plant is this with the disturbances).
    disturbances : Disturbances
        Payload, parameter error, friction, slip, noise, saturation, delay.
    trajectory : Trajectory
        The reference r_ref(k).
    controller : str
        ``"kinematic"``, ``"inverse_dynamics"`` or ``"rbf"``.
    gains : Gains
        Controller gains.
    duration : float
        Simulated time, s (> 0); ``round(duration / T0)`` samples.
    seed : int
        Seed of the noise, slip and network initialisation (>= 0).
    fidelity : str
        ``"euler"``, ``"continuous"`` or ``"kinematic"`` (see :mod:`rbfanalysis.plant`).
    substeps : int
        RK4 steps per sample for the continuous plant.
    t_on : float
        Switch-on time of the compensator, s (>= 0).
    initial_state : tuple of 5 float
        ``[r_x, r_y, psi, v, w]`` at k = 0.
    tanh_sign : int
        Sign of the tanh term of (7): +1 (default, printed (7)) or -1.
    update_sign : str
        ``"derived"`` (default) or ``"printed"``.
    centre_rate : float, optional
        Learning rate of the centres (default ``0.1 * gains.eta``).
    sign_dv : tuple of 2 float
        ``sign(dv/dv_N)`` per channel (+1 from the model).
    weight_scale : float
        Standard deviation of the initial weights.
    centre_spread : tuple of 2 float
        Half-range of the initial centres for linear (m/s) and angular (rad/s) entries.
    """

    robot: RobotParams = PIONEER_2DX
    disturbances: Disturbances = field(default_factory=Disturbances)
    trajectory: Trajectory = field(default_factory=Trajectory)
    controller: str = "rbf"
    gains: Gains = PAPER_GAINS
    duration: float = 100.0
    seed: int = 0
    fidelity: str = "euler"
    substeps: int = 10
    t_on: float = 0.0
    initial_state: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    tanh_sign: int = 1
    update_sign: str = "derived"
    centre_rate: float | None = None
    sign_dv: tuple[float, float] = (1.0, 1.0)
    weight_scale: float = 1e-3
    centre_spread: tuple[float, float] = (0.2, 0.5)

    def __post_init__(self):
        for name, cls in (("robot", RobotParams), ("disturbances", Disturbances),
                          ("trajectory", Trajectory), ("gains", Gains)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} must be a {cls.__name__}")
        duration = positive("duration", self.duration)
        object.__setattr__(self, "duration", duration)
        if round(duration / self.robot.T0) < 1:
            raise ValueError(f"duration must cover at least one sample of {self.robot.T0} s")
        object.__setattr__(self, "seed", integer("seed", self.seed, 0))
        if self.fidelity not in FIDELITIES:
            raise ValueError(f"fidelity must be one of {FIDELITIES}; got {self.fidelity!r}")
        object.__setattr__(self, "substeps", integer("substeps", self.substeps, 1))
        object.__setattr__(self, "t_on", nonnegative("t_on", self.t_on))
        x0 = tuple(float(v) for v in np.ravel(np.asarray(self.initial_state, dtype=float)))
        if len(x0) != 5 or not all(math.isfinite(v) for v in x0):
            raise ValueError(f"initial_state must be 5 finite numbers; got {self.initial_state!r}")
        object.__setattr__(self, "initial_state", x0)
        object.__setattr__(self, "sign_dv", tuple(float(s) for s in self.sign_dv))
        object.__setattr__(self, "centre_spread", tuple(float(s) for s in self.centre_spread))
        # controller settings are validated by the controller parameters
        _params(self.robot, self.gains, self.controller, self.tanh_sign, self.update_sign,
                self.centre_rate, self.sign_dv)
        init_rbf(self.gains, 0, self.weight_scale, self.centre_spread)

    @property
    def n_steps(self) -> int:
        """Number of samples N."""
        return int(round(self.duration / self.robot.T0))

    @property
    def true_robot(self) -> RobotParams:
        """The simulated robot: nominal theta with payload and parameter error."""
        return self.robot.with_theta(self.disturbances.true_theta(self.robot.theta))

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed."""
        return replace(self, **changes)

    # structural (compile-time) part and numeric parameters
    def _struct(self):
        g = self.gains
        return (g.M, g.t_a, g.t_b, self.disturbances.delay, self.fidelity, int(self.substeps))

    def _param_vector(self) -> np.ndarray:
        cp = _params(self.robot, self.gains, self.controller, self.tanh_sign, self.update_sign,
                     self.centre_rate, self.sign_dv)
        d = self.disturbances
        vmax, wmax = (self.robot.v_max, self.robot.w_max) if d.saturation else (math.inf,) * 2
        values = (list(self.true_robot.theta) + list(cp["Omega"])
                  + [cp[n] for n in ("a", "T0", "k_x", "k_y", "l_x", "l_y", "k_v", "k_w", "eta",
                                     "eta_c", "Gamma", "epsilon", "tanh_sign", "update_sign")]
                  + list(cp["sign_dv"]) + [cp["use_dyn"], cp["use_nn"], vmax, wmax]
                  + list(d.friction.as_tuple()) + [d.slip.ratio])
        return np.array(values, dtype=float)

    def _inputs(self, out: np.ndarray | None = None) -> np.ndarray:
        """Input sequences (N, 14): r_ref(k..k+2), noise, body-frame slip, switch-on flag.

        Written channel by channel into ``out`` of shape (14, N) when given; the result is the
        (N, 14) transposed view.
        """
        N, T0 = self.n_steps, self.robot.T0
        if out is None:
            out = np.empty((_N_INPUT, N))
        ref = self.trajectory.samples(N, T0)
        for j in range(3):
            out[2 * j:2 * j + 2] = ref[j:N + j].T
        noise, slip = self.disturbances.draw(np.random.default_rng([self.seed, 0]), N)
        out[6:11], out[11:13] = noise.T, slip.T
        out[13] = (np.arange(N) * T0 >= self.t_on - 1e-9) if self.controller == "rbf" else 0.0
        return out.T

    def _carry0(self) -> np.ndarray:
        M, t_a, t_b, delay, _, _ = self._struct()
        W, C = init_rbf(self.gains, [self.seed, 1], self.weight_scale, self.centre_spread)
        P = self.gains.pattern_size
        return np.concatenate([np.asarray(self.initial_state), np.zeros(2 * delay), W.ravel(),
                               C.ravel(), np.zeros(M + P + 1 + 2 * (t_a - 1) + 2 * (t_b - 1))])


# --- the loop step, written once ---------------------------------------------------------------

def _carry_sizes(struct):
    M, t_a, t_b, delay, _, _ = struct
    P = 2 * (t_a - 1) + 2 * t_b + 2
    return (("x", 5), ("buf", 2 * delay), ("W", 2 * M), ("C", M * P), ("xi", M), ("S", P),
            ("prev_on", 1), ("vN_hist", 2 * (t_a - 1)), ("v_hist", 2 * (t_b - 1)))


def _unpack_carry(c, struct):
    M = struct[0]
    out, i = {}, 0
    for name, n in _carry_sizes(struct):
        out[name] = list(c[i:i + n])
        i += n
    pairs = (lambda v: [v[j:j + 2] for j in range(0, len(v), 2)])
    P = len(out["S"])
    cs = {"W": pairs(out["W"]), "C": [out["C"][i * P:(i + 1) * P] for i in range(M)],
          "xi": out["xi"], "S": out["S"], "prev_on": out["prev_on"][0],
          "vN_hist": pairs(out["vN_hist"]), "v_hist": pairs(out["v_hist"])}
    return out["x"], pairs(out["buf"]), cs


def _pack_carry(x, buf, cs):
    flat = list(x) + [c for b in buf for c in b] + [c for w in cs["W"] for c in w] \
        + [c for ci in cs["C"] for c in ci] + list(cs["xi"]) + list(cs["S"]) + [cs["prev_on"]] \
        + [c for h in cs["vN_hist"] for c in h] + [c for h in cs["v_hist"] for c in h]
    return flat


def _loop_step(xp, carry, u, p, struct):
    """One sample of the closed loop; lists of scalars in, lists of scalars out."""
    _, _, _, delay, fidelity, substeps = struct
    x, buf, cs = _unpack_carry(carry, struct)
    P = dict(zip(_P_NAMES, p))
    cp = {k: P[k] for k in ("a", "T0", "k_x", "k_y", "l_x", "l_y", "k_v", "k_w", "eta",
                            "Gamma", "epsilon", "tanh_sign", "update_sign", "use_dyn",
                            "use_nn")}
    cp.update(Omega=[P[f"Om{i}"] for i in range(1, 7)], eta_c=P["eta_c"],
              sign_dv=[P["sign_v"], P["sign_w"]])
    ref0, ref1, ref2 = list(u[0:2]), list(u[2:4]), list(u[4:6])
    noise, slip_body, on = u[6:11], u[11:13], u[13]

    y = [xi + ni for xi, ni in zip(x, noise)]
    cs_new, sig = _controller_step(xp, cs, y, ref0, ref1, ref2, on, cp)

    # the robot: saturation at its limits, then the command delay
    v_ref = sig["cmd"]
    lim = (P["v_max"], P["w_max"])
    cmd = [xp.fmin(xp.fmax(v_ref[i], -lim[i]), lim[i]) for i in range(2)]
    saturated = 0
    for i in range(2):
        saturated = saturated + xp.if_else(xp.ge(v_ref[i] * v_ref[i], lim[i] * lim[i] * 1.0000001),
                                           1.0, 0.0)
    if delay:
        applied, buf = buf[0], buf[1:] + [cmd]
    else:
        applied = cmd

    # wheel slip, eq. (1): longitudinal ratio plus random body-frame slip, rotated by psi
    psi, v = x[2], x[3]
    s_long = -P["slip_ratio"] * v + slip_body[0]
    s_lat = slip_body[1]
    c, s = xp.cos(psi), xp.sin(psi)
    slip = [c * s_long - s * s_lat, s * s_long + c * s_lat]
    theta = [P[f"th{i}"] for i in range(1, 7)]
    fric = (P["coulomb_v"], P["viscous_v"], P["coulomb_w"], P["viscous_w"])
    x_next = _plant_step(xp, fidelity, substeps, x, applied, theta, P["a"], P["T0"], slip, fric)

    wn2 = 0
    for w in cs_new["W"]:
        wn2 = wn2 + w[0] * w[0] + w[1] * w[1]
    rt = [ref0[0] - x[0], ref0[1] - x[1]]
    out = (list(x) + sig["vc"] + sig["vc_next"] + sig["e"] + sig["vd"] + sig["vN"] + v_ref
           + cmd + [sig["gate"], saturated, xp.sqrt(wn2)] + rt
           + [xp.sqrt(rt[0] * rt[0] + rt[1] * rt[1])])
    return _pack_carry(x_next, buf, cs_new), out


_LEAN = ("distance", "weights_norm", "saturated")


@functools.lru_cache(maxsize=32)
def _step_function(struct, lean=False):
    import casadi as ca
    n_c = sum(n for _, n in _carry_sizes(struct))
    c = ca.SX.sym("carry", n_c)
    u = ca.SX.sym("u", _N_INPUT)
    p = ca.SX.sym("p", len(_P_NAMES))
    split = (lambda v: [v[i] for i in range(v.shape[0])])
    c_next, y = _loop_step(CASADI_OPS, split(c), split(u), split(p), struct)
    if lean:
        sl = _y_slices()
        y = [y[sl[name].start] for name in _LEAN]
    return ca.Function("closed_loop_step", [c, u, p], [ca.vertcat(*c_next), ca.vertcat(*y)],
                       ["carry", "u", "p"], ["carry_next", "y"], {"cse": True})


@functools.lru_cache(maxsize=32)
def _run_function(struct, n_steps, lean=False):
    """One run: ``(carry0, U[14 x N], p) -> (carry_N, Y[ny x N])``, a ``mapaccum`` (its
    ``fold`` form, which keeps only the last carry)."""
    import casadi as ca
    step = _step_function(struct, lean)
    c0 = ca.MX.sym("carry0", step.size1_in(0))
    U = ca.MX.sym("u", _N_INPUT, n_steps)
    p = ca.MX.sym("p", len(_P_NAMES))
    C, Y = step.fold(n_steps)(c0, U, ca.repmat(p, 1, n_steps))
    return ca.Function("closed_loop_run", [c0, U, p], [C, Y],
                       ["carry0", "u", "p"], ["carry_final", "y"])


class CompileWarning(RuntimeWarning):
    """``simulate_batch(compile=True)`` could not build its C library and ran in the CasADi VM."""


_CC_FLAGS = ("-O3", "-ffp-contract=off", "-shared", "-fPIC")
"""gcc flags of the generated batch code: no FMA contraction, so the arithmetic is the VM's."""


def _cache_root(cache_dir) -> Path:
    """``cache_dir``, else ``$RBFANALYSIS_CACHE``, else ``$XDG_CACHE_HOME/rbfanalysis`` (default
    ``~/.cache/rbfanalysis``): a directory of the user's."""
    if cache_dir is not None:
        return Path(cache_dir)
    if os.environ.get("RBFANALYSIS_CACHE"):
        return Path(os.environ["RBFANALYSIS_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rbfanalysis"


def _run_library(struct, n_steps, lean, cache_dir) -> str:
    """The shared library of ``closed_loop_run``: C from CasADi's code generator, compiled with
    gcc once and kept under the cache directory, named by the hash of the source and flags.

    Compiles to a temporary name and renames, so concurrent builders never load a partial file.
    Raises RuntimeError when gcc is missing or fails, OSError when the cache is not writable.
    """
    import casadi as ca
    gcc = shutil.which("gcc")
    if gcc is None:
        raise RuntimeError("gcc is not on the PATH")
    cg = ca.CodeGenerator("closed_loop_run.c", {"with_header": False})
    cg.add(_run_function(struct, n_steps, lean))
    src = cg.dump()
    digest = hashlib.sha256("\n".join([src, *_CC_FLAGS]).encode()).hexdigest()[:20]
    cache = _cache_root(cache_dir)
    lib = cache / f"closed_loop_run_{digest}.so"
    if not lib.exists():
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cache, prefix=".build-") as tmp:
            c_file, part = Path(tmp) / "closed_loop_run.c", Path(tmp) / "closed_loop_run.so"
            c_file.write_text(src, encoding="utf-8")
            proc = subprocess.run([gcc, *_CC_FLAGS, "-o", str(part), str(c_file), "-lm"],
                                  capture_output=True, text=True)
            if proc.returncode:
                raise RuntimeError(f"gcc failed: {proc.stderr.strip()[-2000:]}")
            os.replace(part, lib)
    return str(lib)


@functools.lru_cache(maxsize=32)
def _batch_function(struct, n_steps, n_batch, n_threads, lean, library=None):
    """The ``map`` over a batch of ``closed_loop_run``: the VM's, or the compiled one loaded
    from ``library`` with ``casadi.external``."""
    import casadi as ca
    if library is None:
        run = _run_function(struct, n_steps, lean)
    else:
        run = ca.external("closed_loop_run", library)
    if n_threads > 1:
        return run.map(n_batch, "thread", n_threads)
    return run.map(n_batch)


_CHUNK = 64
"""Scenarios per call of a mapped run function. CasADi builds (and hashes) the sparsity of a
map's inputs, which grows with the batch (seconds for a map over 1,000 runs of 2,500 samples),
so a batch runs as maps over chunks of at most this many scenarios."""


def _batch_inputs(scenarios, n_steps) -> np.ndarray:
    """The input sequences of a batch side by side, (14, B N), column-major."""
    U = np.empty((len(scenarios) * n_steps, _N_INPUT)).T
    for j, s in enumerate(scenarios):
        s._inputs(U[:, j * n_steps:(j + 1) * n_steps])
    return U


def _evaluate(F, args, outs):
    """``outs = F(*args)`` on column-major numpy arrays, in place, through CasADi's
    ``FunctionBuffer`` (the conversion to and from ``DM`` takes seconds for a large batch)."""
    buf, trigger = F.buffer()
    args = [np.asfortranarray(a, dtype=float) for a in args]
    for i, a in enumerate(args):
        buf.set_arg(i, memoryview(a.T).toreadonly())
    for i, o in enumerate(outs):
        buf.set_res(i, memoryview(o.T))
    trigger()


def _run_batch(struct, n_steps, lean, library, n_threads, scenarios, C0, P):
    """Final carries (nc, B) and outputs (ny, B N) of a batch, chunk by chunk; the inputs of the
    next chunk are drawn while CasADi runs the current one (it releases the GIL)."""
    B = C0.shape[1]
    ny = len(_LEAN) if lean else sum(n for _, n in _Y_NAMES)
    C, Y = np.empty((B, C0.shape[0])).T, np.empty((B * n_steps, ny)).T
    with ThreadPoolExecutor(1) as pool:
        running = None
        for b0 in range(0, B, _CHUNK):
            b1 = min(B, b0 + _CHUNK)
            F = _batch_function(struct, n_steps, b1 - b0, n_threads, lean, library)
            U = _batch_inputs(scenarios[b0:b1], n_steps)
            cols = slice(b0 * n_steps, b1 * n_steps)
            if running is not None:
                running.result()
            running = pool.submit(_evaluate, F, (C0[:, b0:b1], U, P[:, b0:b1]),
                                  (C[:, b0:b1], Y[:, cols]))
        running.result()
    return C, Y


# --- results -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SimulationResult:
    """Time series and metrics of one run (arrays have one row per sample k = 0..N-1).

    Attributes
    ----------
    scenario : Scenario
        The inputs that made the result.
    t : ndarray (N,)
        Time k T0, s.
    state : ndarray (N, 5)
        True ``[r_x, r_y, psi, v, w]`` at k.
    r_ref : ndarray (N, 2)
        Reference at k, m.
    v_c, v_c_next, v_d, v_N : ndarray (N, 2)
        Kinematic command (7), its prediction at k+1, inverse-dynamics command (17), compensator
        output (21).
    v_ref : ndarray (N, 2)
        Controller output before saturation; ``command`` after it (what the robot receives,
        before any delay).
    e : ndarray (N, 2)
        Velocity error ``v_c - v`` (measured), eq. (32).
    r_tilde : ndarray (N, 2)
        Position error ``r_ref - r`` (true), m; ``distance`` its norm.
    weights_norm : ndarray (N,)
        Frobenius norm of the weights after the update at k.
    adapted, saturated : ndarray (N,)
        1 where the network adapted; the number of saturated channels.
    final_state : ndarray (5,)
        State at k = N.
    weights, centres : ndarray
        The network at the end.
    """

    scenario: Scenario
    t: np.ndarray
    state: np.ndarray
    r_ref: np.ndarray
    v_c: np.ndarray
    v_c_next: np.ndarray
    e: np.ndarray
    v_d: np.ndarray
    v_N: np.ndarray
    v_ref: np.ndarray
    command: np.ndarray
    adapted: np.ndarray
    saturated: np.ndarray
    weights_norm: np.ndarray
    r_tilde: np.ndarray
    distance: np.ndarray
    final_state: np.ndarray
    weights: np.ndarray
    centres: np.ndarray

    def _mask(self, window):
        if window is None:
            return np.ones(self.t.shape, dtype=bool)
        t0, t1 = (float(w) for w in window)
        mask = (self.t >= t0 - 1e-9) & (self.t < t1 - 1e-9)
        if not mask.any():
            raise ValueError(f"window {window!r} contains no samples of a run of "
                             f"{self.scenario.duration} s")
        return mask

    def distance_stats(self, window=None) -> dict:
        """Distance error ``||r_ref - r||`` over ``window = (t_start, t_end)`` s: mean, rms and
        max (m).

        Examples
        --------
        >>> import rbfanalysis as rbf
        >>> res = rbf.simulate(rbf.Scenario(controller="inverse_dynamics", duration=5.0,
        ...                    initial_state=(0.0, 0.75, 0.0, 0.0, 0.0)))
        >>> res.distance_stats((1.0, 5.0))["max"] < 0.01
        True
        """
        d = self.distance[self._mask(window)]
        return {"mean": float(d.mean()), "rms": float(np.sqrt(np.mean(d * d))),
                "max": float(d.max())}

    def metrics(self, window=None) -> dict:
        """Distance statistics, IAE (m s), control effort (sum of ||command||^2 T0), saturation
        count (samples with a saturated channel) and the largest weight norm, over ``window``."""
        m = self._mask(window)
        T0 = self.scenario.robot.T0
        out = {"distance": self.distance_stats(window)}
        out["iae"] = float(np.sum(self.distance[m]) * T0)
        out["control_effort"] = float(np.sum(self.command[m] ** 2) * T0)
        out["saturation_count"] = int(np.count_nonzero(self.saturated[m]))
        out["weights_norm_max"] = float(np.max(self.weights_norm[m]))
        return out

    def columns(self) -> dict:
        """The time series as named 1-D columns (for CSV)."""
        cols = {"t": self.t}
        for i, n in enumerate(("r_x", "r_y", "psi", "v", "w")):
            cols[n] = self.state[:, i]
        for name in ("r_ref", "v_c", "v_c_next", "v_d", "v_N", "v_ref", "command", "e",
                     "r_tilde"):
            arr = getattr(self, name)
            sfx = ("x", "y") if name in ("r_ref", "r_tilde") else ("v", "w")
            for i in range(2):
                cols[f"{name}_{sfx[i]}"] = arr[:, i]
        for name in ("distance", "weights_norm", "adapted", "saturated"):
            cols[name] = getattr(self, name)
        return cols

    def to_csv(self) -> str:
        """The time series as CSV text with a header row."""
        cols = self.columns()
        data = np.column_stack(list(cols.values()))
        lines = [",".join(cols)]
        lines += [",".join(f"{v:.10g}" for v in row) for row in data]
        return "\n".join(lines) + "\n"


def _check_divergence(scenario, Y, struct):
    """Raise DivergenceError at the first bad sample."""
    sl = _y_slices()
    x = Y[:, sl["state"]]
    checks = [
        ("a non-finite value", ~np.all(np.isfinite(Y), axis=1)),
        (f"the position beyond {STATE_BOUND['position']:g} m",
         np.any(np.abs(x[:, :2]) > STATE_BOUND["position"], axis=1)),
        (f"|v| beyond {STATE_BOUND['v']:g} m/s", np.abs(x[:, 3]) > STATE_BOUND["v"]),
        (f"|w| beyond {STATE_BOUND['w']:g} rad/s", np.abs(x[:, 4]) > STATE_BOUND["w"]),
        (f"a command beyond {STATE_BOUND['command']:g}",
         np.any(np.abs(Y[:, sl["v_ref"]]) > STATE_BOUND["command"], axis=1)),
        (f"the weight norm beyond {STATE_BOUND['weights']:g}",
         Y[:, sl["weights_norm"]][:, 0] > STATE_BOUND["weights"]),
    ]
    first = None
    for reason, bad in checks:
        idx = np.flatnonzero(bad)
        if idx.size and (first is None or idx[0] < first[0]):
            first = (int(idx[0]), reason)
    if first is not None:
        k, reason = first
        raise DivergenceError(
            f"simulation diverged at step {k} (t = {k * scenario.robot.T0:.1f} s): {reason} "
            f"(controller={scenario.controller!r}, update_sign={scenario.update_sign!r})")


@functools.lru_cache(maxsize=1)
def _y_slices():
    out, i = {}, 0
    for name, n in _Y_NAMES:
        out[name] = slice(i, i + n)
        i += n
    return out


def _result(scenario, Y, carry_final, struct):
    _check_divergence(scenario, Y, struct)
    sl = _y_slices()
    N = scenario.n_steps
    x_f, _, cs = _unpack_carry(list(carry_final), struct)
    series = {name: Y[:, sl[name]].copy() for name, _ in _Y_NAMES}
    for name in ("adapted", "saturated", "weights_norm", "distance"):
        series[name] = series[name][:, 0]
    return SimulationResult(
        scenario=scenario, t=np.arange(N) * scenario.robot.T0,
        r_ref=scenario.trajectory.samples(N, scenario.robot.T0)[:N],
        final_state=np.array(x_f, dtype=float),
        weights=np.array(cs["W"], dtype=float), centres=np.array(cs["C"], dtype=float),
        **series)


def simulate(scenario: Scenario, backend: str = "casadi") -> SimulationResult:
    """Run one scenario.

    Parameters
    ----------
    scenario : Scenario
        What to run.
    backend : str
        ``"casadi"`` (default: the compiled ``mapaccum``) or ``"numpy"`` (the same step in a
        Python loop; slow, for checks).

    Returns
    -------
    SimulationResult

    Raises
    ------
    DivergenceError
        If the run diverges (the message names the step and why).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> sc = rbf.Scenario(controller="inverse_dynamics", duration=10.0,
    ...                   initial_state=(0.0, 0.75, 0.0, 0.0, 0.0))
    >>> res = rbf.simulate(sc)
    >>> res.state.shape
    (100, 5)
    """
    if not isinstance(scenario, Scenario):
        raise ValueError("scenario must be a Scenario")
    struct = scenario._struct()
    U, p, c0 = scenario._inputs(), scenario._param_vector(), scenario._carry0()
    if backend == "casadi":
        F = _run_function(struct, scenario.n_steps)
        C, Y = F(c0, U.T, p)
        return _result(scenario, np.asarray(Y).T, np.asarray(C)[:, 0], struct)
    if backend == "numpy":
        carry, p_list, rows = list(c0), list(p), []
        with np.errstate(all="ignore"):
            for u in U:
                carry, y = _loop_step(NUMPY_OPS, carry, list(u), p_list, struct)
                carry = [float(c) for c in carry]
                rows.append([float(v) for v in y])
        return _result(scenario, np.array(rows), np.array(carry), struct)
    raise ValueError(f"backend must be 'casadi' or 'numpy'; got {backend!r}")


@dataclass(frozen=True)
class BatchSummary:
    """The lean result of :func:`simulate_batch` with ``lean=True``: a few series per scenario.

    Attributes
    ----------
    scenarios : tuple of Scenario
    t : ndarray (N,)
        Time, s.
    distance : ndarray (B, N)
        Distance error ``||r_ref - r||``, m.
    weights_norm : ndarray (B, N)
        Norm of the compensator weights.
    saturated : ndarray (B, N)
        Number of saturated command channels.
    final_state : ndarray (B, 5)
    """

    scenarios: tuple
    t: np.ndarray
    distance: np.ndarray
    weights_norm: np.ndarray
    saturated: np.ndarray
    final_state: np.ndarray

    def distance_stats(self, window=None) -> dict:
        """Per-scenario mean, rms, max of the distance error over ``window`` (arrays of B)."""
        if window is None:
            mask = np.ones(self.t.shape, dtype=bool)
        else:
            mask = (self.t >= window[0] - 1e-9) & (self.t < window[1] - 1e-9)
            if not mask.any():
                raise ValueError(f"window {window!r} contains no samples")
        d = self.distance[:, mask]
        return {"mean": d.mean(axis=1), "rms": np.sqrt(np.mean(d * d, axis=1)),
                "max": d.max(axis=1)}


def _lean_check(scenario, Y):
    bad = ~np.all(np.isfinite(Y), axis=1) | (Y[:, 0] > STATE_BOUND["position"]) \
        | (Y[:, 1] > STATE_BOUND["weights"])
    idx = np.flatnonzero(bad)
    if idx.size:
        k = int(idx[0])
        raise DivergenceError(f"simulation diverged at step {k} (t = {k * scenario.robot.T0:.1f} "
                              f"s): a non-finite value, the distance error beyond "
                              f"{STATE_BOUND['position']:g} m or the weight norm beyond "
                              f"{STATE_BOUND['weights']:g} (seed={scenario.seed})")


def simulate_batch(scenarios, n_threads: int = 2, lean: bool = False, compile: bool = False,
                   cache_dir=None):
    """Run many scenarios at once: one ``casadi`` ``map`` over the batch of a run function.

    All scenarios must share the structure (number of neurons M, t_a, t_b, delay, fidelity,
    substeps) and the number of samples; numeric settings (gains, disturbances, controller kind,
    seed, ...) may differ. Gives the same numbers as :func:`simulate` one by one.

    Parameters
    ----------
    scenarios : iterable of Scenario
    n_threads : int
        Threads of the ``map`` (CasADi ``"thread"`` parallelisation).
    lean : bool
        Return a :class:`BatchSummary` (distance, weight norm, saturation only) instead of full
        results: for large Monte Carlo batches.
    compile : bool
        Run the batch as C: CasADi's code generator writes C for the run function
        (``closed_loop_run``, the ``fold`` of ``closed_loop_step`` over the samples), the system
        ``gcc`` compiles it once (about a second; ``-ffp-contract=off``, so the numbers are the
        VM's), and ``casadi.external`` loads it for the same threaded ``map``. The library is kept
        in ``cache_dir`` under the hash of its source. Without gcc, or when the build fails, the
        batch runs in the VM with a :class:`CompileWarning`.
    cache_dir : path, optional
        Where compiled libraries are kept (default ``$RBFANALYSIS_CACHE``, else
        ``$XDG_CACHE_HOME/rbfanalysis``, else ``~/.cache/rbfanalysis``).

    Returns
    -------
    list of SimulationResult, or BatchSummary when ``lean``

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> base = rbf.Scenario(controller="inverse_dynamics", duration=5.0)
    >>> runs = rbf.simulate_batch([base, base.replace(seed=1)])
    >>> len(runs)
    2
    """
    scenarios = list(scenarios)
    if not scenarios:
        raise ValueError("scenarios must not be empty")
    for s in scenarios:
        if not isinstance(s, Scenario):
            raise ValueError("scenarios must be Scenario objects")
    struct, N = scenarios[0]._struct(), scenarios[0].n_steps
    names = ("M", "t_a", "t_b", "delay", "fidelity", "substeps")
    for j, s in enumerate(scenarios):
        for name, a, b in zip(names, struct, s._struct()):
            if a != b:
                raise ValueError(f"scenario {j}: {name} differs from scenario 0 ({b!r} vs "
                                 f"{a!r}); a batch shares the structure")
        if s.n_steps != N:
            raise ValueError(f"scenario {j}: duration gives {s.n_steps} samples, scenario 0 "
                             f"{N}; a batch shares the number of samples")
    B = len(scenarios)
    P = np.column_stack([s._param_vector() for s in scenarios])
    C0 = np.column_stack([s._carry0() for s in scenarios])
    n_threads = max(1, int(n_threads))
    library = None
    if compile:
        try:
            library = _run_library(struct, N, bool(lean),
                                   None if cache_dir is None else str(cache_dir))
            _batch_function(struct, N, min(B, _CHUNK), n_threads, bool(lean), library)
        except (RuntimeError, OSError) as exc:
            library = None
            warnings.warn(f"simulate_batch(compile=True) could not build the C library ({exc}); "
                          f"running the batch in the CasADi virtual machine", CompileWarning,
                          stacklevel=2)
    C, Y = _run_batch(struct, N, bool(lean), library, n_threads, scenarios, C0, P)
    if lean:
        Yb = Y.reshape(len(_LEAN), B, N)
        for j, s in enumerate(scenarios):
            _lean_check(s, Yb[:, j, :].T)
        return BatchSummary(scenarios=tuple(scenarios), t=np.arange(N) * scenarios[0].robot.T0,
                            distance=Yb[0], weights_norm=Yb[1], saturated=Yb[2],
                            final_state=C[:5].T.copy())
    return [_result(s, Y[:, j * N:(j + 1) * N].T, C[:, j], struct)
            for j, s in enumerate(scenarios)]


# --- TOML scenarios ------------------------------------------------------------------------------

def _from_table(cls, table, where):
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table")
    known = {f.name for f in fields(cls)}
    for key in table:
        if key not in known:
            raise ValueError(f"unknown field {where}.{key} (accepted: {', '.join(sorted(known))})")
    try:
        return cls(**table)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def scenario_from_dict(data: dict) -> Scenario:
    """A :class:`Scenario` from a dict (the parsed TOML); unknown or missing fields raise.

    Required: ``duration`` and a ``[trajectory]`` table with ``kind``. ``robot`` is a preset name
    (``"pioneer_2dx"``, ...) or a table (``preset`` plus overrides of RobotParams fields);
    ``[gains]`` overrides :data:`rbfanalysis.PAPER_GAINS`; ``[disturbances]`` may hold
    ``payload``, ``friction``, ``slip``, ``noise`` tables and ``param_error``, ``saturation``,
    ``delay``.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> sc = rbf.scenario_from_dict({"duration": 5.0, "trajectory": {"kind": "line"}})
    >>> sc.trajectory.kind, sc.n_steps
    ('line', 50)
    >>> rbf.scenario_from_dict({"trajectory": {"kind": "line"}})
    Traceback (most recent call last):
    ...
    ValueError: missing field: duration
    """
    if not isinstance(data, dict):
        raise ValueError("scenario must be a table")
    data = dict(data)
    for req in ("duration", "trajectory"):
        if req not in data:
            raise ValueError(f"missing field: {req}")
    if not isinstance(data["trajectory"], dict) or "kind" not in data["trajectory"]:
        raise ValueError("missing field: trajectory.kind")
    known = {f.name for f in fields(Scenario)}
    for key in data:
        if key not in known:
            raise ValueError(f"unknown field {key} (accepted: {', '.join(sorted(known))})")
    kw = {}
    kw["robot"] = robot_from_table(data.pop("robot", "pioneer_2dx"))
    kw["trajectory"] = _from_table(Trajectory, data.pop("trajectory"), "trajectory")
    gains = data.pop("gains", {})
    if not isinstance(gains, dict):
        raise ValueError("gains must be a table")
    merged = {f.name: getattr(PAPER_GAINS, f.name) for f in fields(Gains)}
    for key in gains:
        if key not in merged:
            raise ValueError(f"unknown field gains.{key}")
    merged.update(gains)
    kw["gains"] = _from_table(Gains, merged, "gains")
    dist = dict(data.pop("disturbances", {}))
    if not isinstance(dist, dict):
        raise ValueError("disturbances must be a table")
    for name, cls in (("payload", Payload), ("friction", Friction), ("slip", Slip),
                      ("noise", Noise)):
        if name in dist:
            dist[name] = _from_table(cls, dist[name], f"disturbances.{name}")
    kw["disturbances"] = _from_table(Disturbances, dist, "disturbances")
    for key in ("controller", "update_sign", "fidelity"):
        accepted = {"controller": CONTROLLER_KINDS, "update_sign": UPDATE_SIGNS,
                    "fidelity": FIDELITIES}[key]
        if key in data and data[key] not in accepted:
            raise ValueError(f"{key} must be one of {accepted}; got {data[key]!r}")
    kw.update(data)
    try:
        return Scenario(**kw)
    except TypeError as exc:
        raise ValueError(f"scenario: {exc}") from None


def load_scenario(path) -> Scenario:
    """Read a scenario from a TOML file (see :func:`scenario_from_dict`); never evaluates code."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"cannot read scenario file {path}: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"scenario file {path} is not valid TOML: {exc}") from None
    return scenario_from_dict(data)
