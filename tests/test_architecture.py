"""The DESIGN's dependency rule: the numeric blocks and the symbolic derivation are independent
implementations of the paper (the tests and `validate` are where they meet)."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "rbfanalysis"
NUMERIC = ["plant", "controllers", "trajectories", "disturbances", "simulate", "experiment",
           "compensator", "scenario", "batching", "_soa", "_batch", "_distributed", "_compiled",
           "_kernels", "_loop", "_layout"]
SYMBOLIC = sorted(p.stem for p in (PACKAGE / "symbolic").glob("*.py"))


def _imports(path: Path) -> set[str]:
    """Module names imported by a file, resolved relative to the package."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = list(parts[:len(parts) - node.level]) if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out.add(mod)
            out.update(f"{mod}.{alias.name}" for alias in node.names)
    return out


@pytest.mark.parametrize("name", NUMERIC)
def test_numeric_blocks_never_import_the_derivation(name):
    imported = _imports(PACKAGE / f"{name}.py")
    bad = {m for m in imported if m.startswith(("rbfanalysis.symbolic", "rbfanalysis.paper"))}
    assert not bad, f"{name}.py imports {sorted(bad)}"


@pytest.mark.parametrize("name", SYMBOLIC)
def test_derivation_never_imports_the_numeric_blocks(name):
    imported = _imports(PACKAGE / "symbolic" / f"{name}.py")
    bad = {m for m in imported for n in NUMERIC if m.startswith(f"rbfanalysis.{n}")}
    assert not bad, f"symbolic/{name}.py imports {sorted(bad)}"


def test_relative_imports_are_resolved():
    # plant.py imports ``from .params import ...``: the resolver must see rbfanalysis.params,
    # or the checks above could never fail
    assert "rbfanalysis.params" in _imports(PACKAGE / "plant.py")
    assert "rbfanalysis.symbolic.model" in _imports(PACKAGE / "symbolic" / "dynamics.py")
