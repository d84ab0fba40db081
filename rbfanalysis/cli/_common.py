"""What every subcommand shares: exit statuses, bad-input errors, JSON on stdout, atomic files."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

__all__ = ["EXIT_OK", "EXIT_CHECK_FAILED", "EXIT_BAD_INPUT", "BadInput", "emit_json",
           "json_text", "write_text_atomic", "out_dir", "add_common", "parse_gains",
           "progress_bar"]

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2


class BadInput(ValueError):
    """Raised for invalid command-line input; reported on stderr with exit status 2."""


def _json_default(obj):
    # numpy scalars and arrays reach the JSON writer from result objects
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a dependency
        raise TypeError(f"not JSON serializable: {type(obj)!r}")
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj)!r}")


def _clean_floats(obj):
    """Replace non-finite floats by None so that the output is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean_floats(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean_floats(v) for v in obj]
    return obj


def emit_json(payload: dict) -> None:
    """Write one JSON object on stdout."""
    sys.stdout.write(json_text(payload) + "\n")


def write_text_atomic(path: Path, text: str) -> None:
    """Write a text file so that a crash never leaves it half-written."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def out_dir(args) -> Path | None:
    if getattr(args, "out", None) is None:
        return None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out must be a directory; {out} is a file")
    out.mkdir(parents=True, exist_ok=True)
    return out


def json_text(payload: dict) -> str:
    """The strict JSON text of a payload (non-finite floats as null)."""
    return json.dumps(_clean_floats(json.loads(json.dumps(payload, default=_json_default))),
                      indent=2, allow_nan=False)


def add_common(p: argparse.ArgumentParser) -> None:
    """The options every subcommand takes: ``--json`` and ``--out DIR``."""
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", help="directory for the files this command writes")


def parse_gains(text: str | None):
    """``"k_x=0.3,k_v=0.6"`` -> PAPER_GAINS with those fields replaced (validated by Gains)."""
    from dataclasses import fields, replace

    from ..params import PAPER_GAINS, Gains

    if not text:
        return PAPER_GAINS
    known = {f.name for f in fields(Gains)}
    changes = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in known:
            raise BadInput(f"--gains: expected NAME=VALUE with NAME among {sorted(known)}; "
                           f"got {item!r}")
        try:
            changes[name] = int(value) if name in ("M", "t_a", "t_b") else float(value)
        except ValueError:
            raise BadInput(f"--gains: {name} must be a number; got {value!r}") from None
    return replace(PAPER_GAINS, **changes)




class progress_bar:
    """A tqdm progress bar on stderr, only where stderr is a terminal (never in ``--json``
    output or a log); used as a context manager and called with the number of items done.

    Parameters
    ----------
    total : int
        Items in all.
    desc : str
        Label.
    enabled : bool
        False turns it off (``--json``).
    """

    def __init__(self, total: int, desc: str, enabled: bool = True):
        self._bar = None
        self._offset = 0
        self._last = 0
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm
            self._bar = tqdm(total=total, desc=desc, file=sys.stderr, leave=False)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.close()
        return False

    def __call__(self, done: int) -> None:
        # a caller may restart its count (a second pass): keep the bar increasing
        if done < self._last:
            self._offset += self._last
        self._last = done
        if self._bar is not None:
            self._bar.n = min(self._bar.total, self._offset + done)
            self._bar.refresh()
