"""Configuration tables (the parsed TOML of scenarios and design specs) checked against the
dataclasses they fill, before those validate the values: unknown keys are named with the nearest
known name, and values of the wrong type (a string or a boolean for a number, a number for a
table, ...) with the type they must have. The dataclasses convert what they are given
(``float("0.3")``, ``float(True)``), so without these checks such values would pass unseen.
"""

from __future__ import annotations

import difflib
import json
import re
from dataclasses import fields, is_dataclass

from ._checks import shown
from ._files import read_text

__all__ = ["MAX_TOML_CHARS", "key_text", "field_kinds", "reject_unknown", "check_types",
           "describe", "is_number", "make",
           "check_sizes", "read_toml", "load_toml", "nearest"]

_WORDS = {"number": "a number", "numbers": "an array of numbers",
          "rows": "an array of arrays of numbers", "str": "a string", "bool": "true or false",
          "table": "a table"}


def field_kinds(cls) -> dict[str, str]:
    """``{field: kind}`` of a dataclass from its annotations: ``"number"``, ``"numbers"`` (a
    tuple of numbers: a TOML array), ``"rows"`` (a tuple of such tuples: an array of arrays),
    ``"str"``, ``"bool"`` or ``"table"`` (another dataclass)."""
    out = {}
    for f in fields(cls):
        ann = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        parts = {p.strip() for p in ann.split("|")} - {"None"}
        if any(p.startswith("tuple[tuple") for p in parts):
            out[f.name] = "rows"
        elif any(p.startswith("tuple") for p in parts):
            out[f.name] = "numbers"
        elif parts <= {"float", "int"}:
            out[f.name] = "number"
        elif parts == {"str"}:
            out[f.name] = "str"
        elif parts == {"bool"}:
            out[f.name] = "bool"
        else:
            out[f.name] = "table"
    return out


def describe(value) -> str:
    """A value as TOML writes it, and its type in words."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, str):
        return f"{json.dumps(value)} (a string)"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"{value!r} (an array)" if len(value) <= 12 and len(repr(value)) < 80 else \
            f"an array of {len(value)} values"
    return shown(value)


def nearest(name, known) -> str | None:
    """The name in ``known`` closest to ``name`` (difflib's ratio >= 0.6), or None: the hint of
    a misspelt field, table or option."""
    close = difflib.get_close_matches(str(name), list(known), n=1, cutoff=0.6)
    return close[0] if close else None


MAX_TOML_CHARS = 1_000_000
"""Largest scenario or spec file read, characters (a few hundred make a full one; a larger file
is refused before it is parsed, which takes seconds per million values)."""


def key_text(key) -> str:
    """A key of a file as a message shows it: as it is when it is a plain name (letters,
    digits, ``_``, ``-``, ``.``), else with its escapes (``repr``, shortened): a control
    character or a NUL of a file never reaches the terminal raw.

    Parameters
    ----------
    key : object

    Returns
    -------
    str

    Examples
    --------
    >>> from rbfanalysis._tables import key_text
    >>> key_text("k_x"), key_text("bad\\x1b[31m")
    ('k_x', "'bad\\\\x1b[31m'")
    """
    text = str(key)
    if re.fullmatch(r"[A-Za-z0-9_.-]{1,60}", text):
        return text
    return shown(text)


def reject_unknown(table: dict, known, where: str = "", label: str = "field") -> None:
    """ValueError for the first key of ``table`` not in ``known``, with the nearest known name;
    ``where`` prefixes the names (``"gains."``), ``label`` says what a key is."""
    known = sorted(known)
    for key in table:
        if key in known:
            continue
        close = nearest(key, known)
        hint = f" (did you mean {where}{close}?)" if close else ""
        raise ValueError(f"unknown {label} {where}{key_text(key)}{hint} (accepted: "
                         f"{', '.join(known)})")


def is_number(v) -> bool:
    """An int or a float, not a boolean (TOML's numbers)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_types(cls, table: dict, where: str = "", skip=()) -> None:
    """ValueError naming the first field of ``table`` whose value has the wrong type for its
    field of ``cls`` (see :func:`field_kinds`); fields in ``skip`` are left to the caller."""
    kinds = field_kinds(cls)
    for key, value in table.items():
        kind = kinds.get(key)
        if kind is None or key in skip:
            continue
        ok = {"number": is_number(value),
              "numbers": isinstance(value, (list, tuple)) and all(is_number(v) for v in value),
              "rows": isinstance(value, (list, tuple)) and all(
                  isinstance(row, (list, tuple)) and all(is_number(v) for v in row)
                  for row in value),
              "str": isinstance(value, str), "bool": isinstance(value, bool),
              # a table, or what the caller already made of one
              "table": isinstance(value, dict) or is_dataclass(value)}[kind]
        if not ok:
            raise ValueError(f"{where}{key} must be {_WORDS[kind]}; got {describe(value)}")


def make(cls, table, where: str):
    """``cls(**table)`` after the checks above, its errors prefixed with ``where``."""
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table; got {describe(table)}")
    reject_unknown(table, [f.name for f in fields(cls)], f"{where}.")
    check_types(cls, table, f"{where}.")
    try:
        return cls(**table)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def check_sizes(data: dict, limits: dict) -> None:
    """ValueError for a value above its limit (``{"gains.M": 10 ** 6, ...}``, dotted names)."""
    for name, limit in limits.items():
        table, _, key = name.rpartition(".")
        value = data.get(table) if table else data
        value = value.get(key) if isinstance(value, dict) else None
        if is_number(value) and value > limit:
            raise ValueError(f"{name} must be at most {limit}; got {shown(value)}")


def read_toml(path, what: str) -> dict:
    """The parsed TOML of the file ``path``; ValueError naming the file (and ``what`` it holds)
    for an empty name, a folder, an unreadable file, bytes that are not UTF-8 or not TOML."""
    import tomllib
    name = str(path)
    path, text = read_text(path, what)
    if len(text) > MAX_TOML_CHARS:
        raise ValueError(f"{what} file {name} has {len(text):,} characters, more than any "
                         f"{what} needs (at most {MAX_TOML_CHARS:,}): not read")
    try:
        return tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise ValueError(f"{what} file {path} is not valid TOML: {exc}") from None


def load_toml(path, what: str, from_dict):
    """``from_dict`` of the TOML file ``path`` (:func:`read_toml`), its ValueError prefixed with
    the file's name."""
    data = read_toml(path, what)
    try:
        return from_dict(data)
    except ValueError as exc:
        raise ValueError(f"{what} file {path}: {exc}") from None
