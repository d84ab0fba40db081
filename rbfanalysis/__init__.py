"""rbfanalysis: the RBF neural compensator of Rossomando, Soria and Carelli (2011), derived,
audited, analysed, tuned and simulated.

Use as ``import rbfanalysis as rbf``. The public API is flat, like python-control's: every
module lists its public names in ``__all__`` and they are re-exported here (the package's
``__all__`` is their union, so nothing else leaks).
"""

from . import symbolic
from .params import *  # noqa: F401,F403 (each module's __all__ is its public API)
from .disturbances import *  # noqa: F401,F403
from .plant import *  # noqa: F401,F403
from .trajectories import *  # noqa: F401,F403
from .compensator import *  # noqa: F401,F403
from .adaptive import *  # noqa: F401,F403
from .controllers import *  # noqa: F401,F403
from .scenario import *  # noqa: F401,F403
from .simulate import *  # noqa: F401,F403
from .experiment import *  # noqa: F401,F403
from .linear import *  # noqa: F401,F403
from .responses import *  # noqa: F401,F403
from .robustness import *  # noqa: F401,F403
from .spec import *  # noqa: F401,F403
from .certificate import *  # noqa: F401,F403
from .synthesis import *  # noqa: F401,F403
from .falsification import *  # noqa: F401,F403
from .montecarlo import *  # noqa: F401,F403
from .validate import *  # noqa: F401,F403
from .paper import *  # noqa: F401,F403
from .plots import *  # noqa: F401,F403
from .export import *  # noqa: F401,F403
from .iosys import *  # noqa: F401,F403
from .compare import *  # noqa: F401,F403
from .conditions import *  # noqa: F401,F403

__version__ = "0.2.0"

PUBLIC_MODULES = ("params", "disturbances", "plant", "trajectories", "compensator", "controllers",
                  "scenario", "simulate", "experiment", "linear", "responses", "robustness",
                  "spec", "certificate", "synthesis", "falsification", "montecarlo", "validate",
                  "paper", "plots", "export", "iosys", "adaptive", "compare", "conditions")
"""The modules whose ``__all__`` make up the package's API (the names above, star-imported)."""

__all__ = ["symbolic", "PUBLIC_MODULES", "__version__"] + [
    name for module in PUBLIC_MODULES
    for name in __import__(f"{__name__}.{module}", fromlist=["__all__"]).__all__]
