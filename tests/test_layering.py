"""A lower layer never imports a higher one; the CLI and viewer are leaves."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).parent.parent / "src" / "foliation"

ORDER = ["errors", "fileio", "model", "configuration", "collision", "constraints", "solver", "paths",
         "validation", "planners", "manipulation", "optimization", "problems", "viewer", "cli"]


def layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "foliation" or len(parts) < 2:
        return None
    return parts[1]


def test_no_upward_imports():
    bad = []
    for f in ROOT.rglob("*.py"):
        rel = f.relative_to(ROOT)
        own = rel.parts[0].removesuffix(".py")
        if own not in ORDER:
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            for n in names:
                other = layer(n)
                if other in ORDER and ORDER.index(other) > ORDER.index(own):
                    bad.append(f"{rel} imports {n}")
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_core_never_imports_cli_or_viewer():
    for f in ROOT.rglob("*.py"):
        rel = f.relative_to(ROOT)
        if rel.parts[0] in ("cli", "viewer", "__main__.py"):
            continue
        text = f.read_text()
        assert "foliation.cli" not in text and "foliation.viewer" not in text, rel
