"""Which random numbers a run draws from which stream: ``(seed, run, purpose)`` -> a stream.

Every random quantity of a run comes from its own stream, named by the campaign's seed, the run's
index and a purpose (:data:`PURPOSES`):

``parameters``
    what a Monte Carlo draws for the run (payload, theta error, friction, slip ratio, delay,
    switch-on time, start): numpy's ``Generator`` on its Philox4x64-10 bit generator keyed by
    ``(seed + 2^32 run, purpose)`` (:func:`parameter_generator`);
``noise``, ``slip``
    the measurement noise on ``[r_x, r_y, psi, v, w]`` and the body-frame slip velocities of (1):
    channel ``c`` at sample ``k`` is the normal ``z_{c mod 2}`` of the pair of Philox4x32-10
    (:mod:`rbfanalysis.simulation.philox`) at key ``(seed, run)`` and counter
    ``(k mod 2^32, k div 2^32, c div 2, purpose)``, clipped and scaled per channel;
``network``
    the initial weights and centres of (19)-(26): neuron ``i``'s two weights are the normal pair at
    counter ``(i, 0, 0, purpose)``, its centre entries ``e`` the uniforms at ``(i, 0, 1 + e div 2,
    purpose)``.

Distinct ``(seed, run, purpose)`` give distinct keys or counters by construction (seed and run
each below 2^32), so no two runs, campaigns or purposes share a stream, and a channel's numbers do
not depend on which other channels are drawn. The batch kernel computes the noise and slip in its
lanes (:mod:`rbfanalysis.simulation.simd`); :func:`random_inputs` computes the same bits in numpy
for the CasADi and numpy backends.
"""

from __future__ import annotations

import numpy as np

from .._checks import integer
from ..control.compensator import check_network, project_weights
from .philox import normal_pair, philox4x32, uniform_pair

__all__ = ["STREAMS", "PURPOSES", "MAX_KEY", "stream_key", "parameter_generator",
           "random_inputs", "network_draws", "initial_network", "scenario_network"]

STREAMS = "philox4x32-10/box-muller/1"
"""The name of this definition of the streams (a campaign's manifest records it)."""
PURPOSES = {"parameters": 0, "noise": 1, "slip": 2, "network": 3, "reference": 4}
"""The purposes of a run's streams and their number in the counter (or the key)."""
MAX_KEY = 2 ** 32
"""Seeds and run indices are below this (one 32-bit word of the key each)."""
NOISE_CHANNELS = 5
"""Noise channels ``[r_x, r_y, psi, v, w]``, then 2 slip channels: the random inputs."""
BLOCK = 1 << 18
"""Draws computed at once by :func:`random_inputs` (memory: about 100 bytes each)."""


def stream_key(seed, run=0) -> tuple[int, int]:
    """The key ``(seed, run)`` of a run's streams, checked.

    Parameters
    ----------
    seed : int
        The campaign's (or the scenario's) seed, in [0, 2^32).
    run : int
        The run's index in its campaign, in [0, 2^32).

    Returns
    -------
    tuple of 2 int

    Raises
    ------
    ValueError
        Naming ``seed`` or ``run`` when out of range.

    Examples
    --------
    >>> from rbfanalysis.simulation.streams import stream_key
    >>> stream_key(3, 12)
    (3, 12)
    """
    seed, run = integer("seed", seed, 0), integer("run", run, 0)
    for name, value in (("seed", seed), ("run", run)):
        if value >= MAX_KEY:
            raise ValueError(f"{name} must be an integer in [0, 2^32); got {value}")
    return seed, run


def _purpose(purpose: str) -> int:
    if purpose not in PURPOSES:
        raise ValueError(f"purpose must be one of {tuple(PURPOSES)}; got {purpose!r}")
    return PURPOSES[purpose]


def parameter_generator(seed, run, purpose: str = "parameters") -> np.random.Generator:
    """numpy's Generator of one run's ``purpose`` draws: Philox4x64-10 keyed by
    ``(seed + 2^32 run, PURPOSES[purpose])`` (distinct for distinct arguments).

    Parameters
    ----------
    seed, run : int
        See :func:`stream_key`.
    purpose : str
        One of :data:`PURPOSES` (default ``"parameters"``).

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    ValueError
        For a seed, run or purpose out of range.

    Examples
    --------
    >>> from rbfanalysis.simulation.streams import parameter_generator
    >>> a = parameter_generator(0, 3).uniform()
    >>> a == parameter_generator(0, 3).uniform() != parameter_generator(1, 3).uniform()
    True
    """
    seed, run = stream_key(seed, run)
    key = np.array([seed + (run << 32), _purpose(purpose)], dtype=np.uint64)
    return np.random.Generator(np.random.Philox(key=key))


def _keys(keys) -> np.ndarray:
    keys = np.asarray(keys, dtype=np.int64).reshape(-1, 2)
    if keys.size and (keys.min() < 0 or keys.max() >= MAX_KEY):
        raise ValueError("keys must be pairs (seed, run) of integers in [0, 2^32)")
    return keys.astype(np.uint64)


def _pairs(keys: np.ndarray, purpose: int, draw: int, steps: np.ndarray):
    """The normal pair of draw ``draw`` at each of ``steps`` for each key: two (B, n) arrays."""
    k = steps.astype(np.uint64)[None, :]
    x = philox4x32((k & np.uint64(0xFFFFFFFF), k >> np.uint64(32), draw, purpose),
                   (keys[:, :1], keys[:, 1:]))
    return normal_pair(x)


def random_inputs(keys, std, bound, n_steps: int, out=None, first_step: int = 0) -> np.ndarray:
    """The noise and slip inputs of runs, ``(7, B, n_steps)``: channel c (noise
    ``[r_x, r_y, psi, v, w]``, then slip ``[longitudinal, lateral]``) of run j at sample k is
    ``clip(z, -bound[j, c], bound[j, c]) * std[j, c]`` with z its stream's normal (see the
    module docstring), and exactly 0 where ``std[j, c] == 0`` (nothing drawn where a whole pair
    is 0): the numbers the batch kernel computes in its lanes, bit for bit.

    Parameters
    ----------
    keys : array_like (B, 2)
        Each run's ``(seed, run)``.
    std, bound : array_like (B, 7)
        Standard deviations (>= 0) and clipping levels in standard deviations (> 0, may be
        infinite).
    n_steps : int
        Samples.
    out : ndarray (7, B, n_steps), optional
        Written in place (a view with that shape will do).
    first_step : int
        The sample index of the first column (>= 0).

    Returns
    -------
    ndarray (7, B, n_steps)

    Raises
    ------
    ValueError
        For keys out of range or shapes that do not fit.

    Examples
    --------
    >>> import numpy as np
    >>> from rbfanalysis.simulation.streams import random_inputs
    >>> std = np.array([[1e-3, 0, 0, 0, 0, 0, 2e-3]])
    >>> U = random_inputs([(0, 5)], std, np.full((1, 7), np.inf), 4)
    >>> U.shape, bool(np.all(U[1:6] == 0) and np.all(U[0] != 0))
    ((7, 1, 4), True)
    """
    keys = _keys(keys)
    B = keys.shape[0]
    std, bound = np.asarray(std, dtype=float), np.asarray(bound, dtype=float)
    if std.shape != (B, 7) or bound.shape != (B, 7):
        raise ValueError(f"std and bound must have the shape ({B}, 7); got {std.shape}, "
                         f"{bound.shape}")
    n_steps, first_step = integer("n_steps", n_steps, 0), integer("first_step", first_step, 0)
    if out is None:
        out = np.empty((7, B, n_steps))
    elif out.shape != (7, B, n_steps):
        raise ValueError(f"out must have the shape (7, {B}, {n_steps}); got {out.shape}")
    # (channel a, channel b or None, purpose, draw): the pairs of the two streams
    pairs = [(0, 1, "noise", 0), (2, 3, "noise", 1), (4, None, "noise", 2),
             (5, 6, "slip", 0)]
    per = max(1, BLOCK // max(B, 1))
    for a, b, purpose, draw in pairs:
        chans = [c for c in (a, b) if c is not None]
        active = np.any(std[:, chans] > 0, axis=1)
        for c in chans:
            out[c] = 0.0
        rows = np.flatnonzero(active)
        if not rows.size:
            continue
        for k0 in range(0, n_steps, per):
            steps = np.arange(first_step + k0, first_step + min(n_steps, k0 + per))
            zs = _pairs(keys[rows], PURPOSES[purpose], draw, steps)
            for c, z in zip(chans, zs):
                sd, bd = std[rows, c][:, None], bound[rows, c][:, None]
                v = np.clip(z, -bd, bd) * sd
                out[c, rows, k0:k0 + steps.size] = np.where(sd > 0, v, 0.0)
    return out


def network_draws(keys, M: int, P: int) -> tuple[np.ndarray, np.ndarray]:
    """The draws of runs' initial networks: standard normal weights ``(B, M, 2)`` and uniform
    centre entries on [-1, 1) ``(B, M, P)`` from each run's ``network`` stream (see the module
    docstring); the caller scales them by the weight scale and the centres' half-ranges.

    Parameters
    ----------
    keys : array_like (B, 2)
        Each run's ``(seed, run)``.
    M : int
        Neurons (>= 1).
    P : int
        Entries of a centre (>= 1).

    Returns
    -------
    W : ndarray (B, M, 2)
    U : ndarray (B, M, P)

    Examples
    --------
    >>> from rbfanalysis.simulation.streams import network_draws
    >>> W, U = network_draws([(0, 1), (0, 2)], 10, 8)
    >>> W.shape, U.shape, bool(abs(U).max() <= 1)
    ((2, 10, 2), (2, 10, 8), True)
    """
    keys = _keys(keys)
    M, P = integer("M", M, 1), integer("P", P, 1)
    # all the draws at once, (B, M, 1 + ceil(P / 2)): draw 0 the weights, 1.. the centres
    k0, k1 = keys[:, None, :1], keys[:, None, 1:]
    i = np.arange(M, dtype=np.uint64)[None, :, None]
    j = np.arange(1 + (P + 1) // 2, dtype=np.uint64)[None, None, :]
    x = philox4x32((i, 0, j, PURPOSES["network"]), (k0, k1))
    W = np.stack(normal_pair([w[..., 0] for w in x]), axis=-1)
    u0, u1 = uniform_pair([w[..., 1:] for w in x])
    U = 2.0 * np.stack([u0, u1], axis=-1).reshape(keys.shape[0], M, -1)[..., :P] - 1.0
    return W, U


def initial_network(keys, M: int, weight_scale, spread_row, weight_bound):
    """The networks runs start from (step (a)): weights ``weight_scale * N(0, 1)`` and centres
    ``spread_row * U(-1, 1)`` from their ``network`` streams (:func:`network_draws`), the weights
    projected onto the balls ``weight_bound`` (the projection law's set; infinite bounds leave
    them) by :func:`rbfanalysis.control.compensator.project_weights`, all runs at once.

    Parameters
    ----------
    keys : array_like (B, 2)
        Each run's ``(seed, run)``.
    M : int
        Neurons.
    weight_scale : float
        Standard deviation of the weights (>= 0).
    spread_row : array_like (P,)
        Half-range of the centres per entry of the pattern S(k) (m/s for the v-type entries,
        rad/s for the w-type; finite, >= 0).
    weight_bound : pair of float
        The weight bound per channel (> 0, may be infinite).

    Returns
    -------
    W : ndarray (B, M, 2)
    C : ndarray (B, M, P)

    Raises
    ------
    ValueError
        For a weight scale or spread out of range.

    Examples
    --------
    >>> from rbfanalysis.simulation.streams import initial_network
    >>> W, C = initial_network([(7, 0)], 10, 1e-3, (0.2, 0.5, 0.2, 0.5), (0.01, 0.01))
    >>> W.shape, C.shape, bool((W[0] ** 2).sum(axis=0).max() <= 0.01 ** 2 + 1e-18)
    ((1, 10, 2), (1, 10, 4), True)
    """
    spread_row = np.asarray(spread_row, dtype=float)
    if spread_row.ndim != 1 or not np.all(np.isfinite(spread_row)) or np.any(spread_row < 0):
        raise ValueError(f"spread_row must be finite numbers >= 0; got {spread_row!r}")
    weight_scale, _ = check_network(weight_scale, (0.0, 0.0))
    Z, U = network_draws(keys, M, spread_row.size)
    W = weight_scale * Z
    C = spread_row * U
    if not all(np.isinf(b) for b in weight_bound):
        cols = project_weights(np, [[W[:, i, 0], W[:, i, 1]] for i in range(M)], weight_bound)
        W = np.stack([np.stack(c, axis=-1) for c in cols], axis=1)
    return W, C


def scenario_network(scenario) -> tuple[np.ndarray, np.ndarray]:
    """The network a scenario's run starts from (:func:`initial_network` of its key and
    settings): what :meth:`rbfanalysis.Scenario.initial_carry` holds.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    W : ndarray (M, 2)
        Initial weights, projected onto the scenario's weight bound.
    C : ndarray (M, P)
        Initial centres.

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> from rbfanalysis.simulation.streams import scenario_network
    >>> W, C = scenario_network(rbf.Scenario(duration=1.0, seed=3))
    >>> W.shape, C.shape
    ((10, 2), (10, 8))
    """
    g = scenario.gains
    W, C = initial_network([scenario.key], g.M, scenario.weight_scale,
                           np.tile(scenario.centre_spread, g.pattern_size // 2),
                           scenario.controller_parameters()["weight_bound"])
    return W[0], C[0]
