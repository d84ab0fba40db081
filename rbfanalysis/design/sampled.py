"""The certificate's sampled conditions: the linearized cascade's spectral radius over the
uncertainty set (vertices, centre and seeded points of the theta box at both payload ends), the
quasi-static learning loop's at two learning gains, and the command noise from the position noise
(H2 norm through the linearized loop). Informative beside the proofs of :mod:`.proof`, which do
not rest on them (the spec's command-noise limit is a target of its own).
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.linear import h2_norm, loop_matrices
from ..analysis.robustness import uncertainty_sweep
from .spec import DesignSpec

__all__ = ["LEARNING_SHARES", "command_noise", "robust_radius", "worst_radius"]


def command_noise(spec: DesignSpec, gains, tanh_sign: int, delay: int) -> tuple[float, float]:
    """Standard deviation of v_ref and w_ref caused by the position noise.

    The noise is white, ``position_noise`` on each axis; the standard deviation is its H2 norm
    through the linearized loop (delay states included), the larger over the ends of the payload
    range with the nominal theta; infinite when unstable.

    Parameters
    ----------
    spec : DesignSpec
    gains : Gains
    tanh_sign : int
        Sign of the tanh term of (7), +1 or -1.
    delay : int
        Command delay, samples (>= 0).

    Returns
    -------
    tuple of 2 float
        Standard deviations of v_ref (m/s) and w_ref (rad/s); ``(inf, inf)`` where no fixed
        point is found or the linearized loop's spectral radius is at least 1.

    Raises
    ------
    ValueError
        For a ``tanh_sign`` other than +1 or -1, or a bad ``delay``.
    """
    worst = [0.0, 0.0]
    for m in spec.payload_ends:
        op = spec.operating_point(gains, tanh_sign, delay=delay, mass=m)
        try:
            A, B, C, D = loop_matrices(op)
        except ArithmeticError:
            return (math.inf, math.inf)
        if np.max(np.abs(np.linalg.eigvals(A))) >= 1:
            return (math.inf, math.inf)
        for ch in range(2):
            norm = h2_norm(A, B[:, 4:6], C[4 + ch:5 + ch, :], D[4 + ch:5 + ch, 4:6])
            worst[ch] = max(worst[ch], spec.position_noise * norm)
    return tuple(worst)


LEARNING_SHARES = (1.0, 0.25)
"""The learning gains ``G = share * eta M`` at which the learning loop's stability is checked
(``||xi||^2`` is at most M; a smaller one learns more slowly)."""


def robust_radius(spec: DesignSpec, gains, tanh_sign: int, delay: int, n_random: int = 16,
                  seed: int = 0, learning_gain: float | None = None):
    """The linearized cascade's spectral radius over the uncertainty set.

    At both payload ends x the vertices, centre and ``n_random`` seeded points of the theta box,
    with ``delay`` samples of command delay, and with the quasi-static learning law of gain
    ``learning_gain`` when given.

    Parameters
    ----------
    spec : DesignSpec
    gains : Gains
    tanh_sign : int
        Sign of the tanh term of (7), +1 or -1.
    delay : int
        Command delay, samples (>= 0).
    n_random : int
        Seeded random points of the theta box, besides its 64 vertices and centre (>= 0).
    seed : int
        Seed of the random points.
    learning_gain : float, optional
        Integral gain ``G = eta ||xi||^2`` of the quasi-static learning law (>= 0, at most
        ``eta M``); None: compensator off.

    Returns
    -------
    rbfanalysis.UncertaintyResult
        NaN spectral radius where no fixed point was found.

    Raises
    ------
    ValueError
        For a ``tanh_sign`` other than +1 or -1, a bad ``delay`` or ``learning_gain``.
    """
    op = spec.operating_point(gains, tanh_sign, delay=delay, learning_gain=learning_gain)
    return uncertainty_sweep(op, masses=spec.payload_ends,
                             rel_error=spec.theta_rel_error, n_random=n_random, seed=seed)


def worst_radius(sweep) -> float:
    """The largest spectral radius of a sweep; infinite where a point has none (no fixed
    point).

    Parameters
    ----------
    sweep : UncertaintyResult
        From :func:`robust_radius`.

    Returns
    -------
    float
    """
    rho = sweep.spectral_radius
    return float(np.max(rho)) if np.all(np.isfinite(rho)) else math.inf
