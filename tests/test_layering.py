"""A lower layer never imports a higher one; the CLI and viewer are leaves."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).parent.parent / "src" / "foliation"

ORDER = ["errors", "fileio", "model", "configuration", "collision", "constraints", "solver", "paths",
         "validation", "planners", "manipulation", "optimization", "problems", "campaign", "viewer", "cli"]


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
        assert "foliation.cli" not in text, rel
        # the top level names the viewer, imported only when a user asks for fo.Viewer
        assert "foliation.viewer" not in text or rel == Path("__init__.py"), rel


def _package(rel: Path) -> str:
    return rel.parts[0].removesuffix(".py")


def _private_names_by_package() -> dict[str, set[str]]:
    """Private names each package defines: functions, classes, methods, class attributes,
    ``self._x`` assignments and ``__slots__`` entries."""
    out: dict[str, set[str]] = {}
    for f in ROOT.rglob("*.py"):
        names = out.setdefault(_package(f.relative_to(ROOT)), set())
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.add(node.name)
            elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for t in targets:
                    for sub in ast.walk(t):
                        if isinstance(sub, ast.Attribute):
                            names.add(sub.attr)
                        elif isinstance(sub, ast.Name):
                            names.add(sub.id)
                if (isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__slots__"
                                                         for t in node.targets)):
                    for elt in ast.walk(node.value):
                        if isinstance(elt, ast.Constant) and isinstance(elt.value, str):
                            names.add(elt.value)
    return out


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_no_private_names_across_packages():
    """No module reads a private attribute (``obj._name``) that its own package does not
    define (an object of another package's class), and none imports a private name from
    another package: what one package needs from another is public."""
    defined = _private_names_by_package()
    bad = []
    for f in ROOT.rglob("*.py"):
        rel = f.relative_to(ROOT)
        own = _package(rel)
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                other = layer(node.module)
                if other is not None and other != own:
                    bad += [f"{rel}:{node.lineno} imports {a.name} from {node.module}"
                            for a in node.names if _is_private(a.name)]
            elif isinstance(node, ast.Attribute) and _is_private(node.attr):
                if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                    continue
                if node.attr not in defined.get(own, set()):
                    bad.append(f"{rel}:{node.lineno} reads .{node.attr} (defined in another package)")
    assert not bad, "private names across packages:\n" + "\n".join(sorted(set(bad)))
