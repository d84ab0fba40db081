"""The package's version, in a module of its own: the campaign's manifest records it and the
command line prints it, without importing the package from inside itself.

0.3.0: the layout by stage (issue 27); campaign folders written by 0.2.0 are refused.
"""

import hashlib
from functools import lru_cache
from pathlib import Path

__all__ = ["__version__", "source_hash"]

__version__ = "0.3.0.dev0"


def source_hash(root=None) -> str:
    """SHA-256 of every ``.py`` file of the package (by path relative to ``root``, in order):
    what a result stored on disk was computed by, so that any change of the code invalidates
    it. ``root`` defaults to this package's folder (hashed once per process)."""
    if root is None:
        return _own_hash()
    h = hashlib.sha256()
    for path in sorted(Path(root).rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


@lru_cache(maxsize=1)
def _own_hash() -> str:
    return source_hash(Path(__file__).resolve().parent)
