"""The robot and its world: parameters, the plant, disturbances and reference trajectories.

Modules: :mod:`.params` (:class:`RobotParams`, :class:`Gains`, the presets; Omega of (5)-(6)
from theta of (2), eta of (46)), :mod:`.plant` (the unicycle (1)-(2) and its Euler form
(4)-(5)), :mod:`.disturbances` (payload, slip, noise: what makes the simulated robot differ from
the nominal model of (2)), :mod:`.trajectories` (the references r_ref(k) of (7), the circle
(59)), :mod:`.kernels` (the arithmetic of one sample, (1)-(2), (4)-(7), (14)-(17), written once
for numpy and CasADi). A numeric stage: it never imports :mod:`rbfanalysis.symbolic`.
"""

from .params import *  # noqa: F401,F403 (each module's __all__ is its public API)
from .disturbances import *  # noqa: F401,F403
from .plant import *  # noqa: F401,F403
from .trajectories import *  # noqa: F401,F403

API_MODULES = ("params", "disturbances", "plant", "trajectories")
"""The modules star-imported above: the stage's namespace (``rbfanalysis.model.name``) holds
every name of their ``__all__``, constants and building blocks included; its other modules are
its machinery, imported by their full name."""

__all__ = [
    "RobotParams", "Gains", "PIONEER_2DX", "PIONEER_2DX_NO_COMPUTER", "PIONEER_3DX_LASER",
    "PIONEER_3DX", "PAPER_GAINS", "omega_from_theta", "eta_from_eq46", "Payload", "Slip", "Noise",
    "Disturbances", "Friction", "Plant", "Trajectory", "circle", "figure_eight", "line", "setpoint",
    "ReferenceClass", "path_measures",
]
"""The stage's share of the flat API (``rbf.name``): what a user runs, its parameters and its
results, and the presets."""
