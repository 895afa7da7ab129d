"""Griffe extension: the package's reST cross-reference roles become links, and its
one-line ``.. math::`` directives become display maths.

The docstrings are Google style with Sphinx roles for cross-references
(``:class:`~foliation.planners.Planner```, ``:meth:`Solver.solve```, ``:mod:`foliation.model```).
Once the whole package is loaded, each role is resolved to the canonical path of the
object it names (relative names in the scope of the documented object, re-exports
followed to their definition) and replaced by an optional autorefs cross-reference: a
link when the target has a page, plain code otherwise (never a warning). Double
backquotes (reST inline literals) are already Markdown code spans and are left alone.
A ``.. math:: <TeX>`` line becomes a ``$$ <TeX> $$`` block, typeset by MathJax
(``pymdownx.arithmatex`` in ``mkdocs.yml``).
"""

from __future__ import annotations

import html
import re
from typing import Any

import griffe

MATH = re.compile(r"^(?P<indent>[ \t]*)\.\. math::[ \t]*(?P<tex>\S.*)$", flags=re.M)
ROLE = re.compile(r":(?:py:)?(?:class|meth|func|mod|attr|data|exc|obj|const):`(?P<body>[^`]+)`")


def _lookup(pkg: griffe.Module, path: str) -> str | None:
    """The canonical path of ``path`` (a dotted name from the package root), or None."""
    root, _, rest = path.partition(".")
    if root != pkg.name:
        return None
    obj: Any = pkg
    try:
        for part in rest.split(".") if rest else ():
            obj = obj.members[part]
            if obj.is_alias:
                obj = obj.final_target
    except (KeyError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None
    return obj.path


def _resolve(pkg: griffe.Module, scope: Any, name: str) -> str | None:
    if name.startswith(pkg.name + "."):
        return _lookup(pkg, name)
    head, _, tail = name.partition(".")
    while scope is not None:        # the name in the documented object's scope, then upwards
        if head in scope.members:
            found = _lookup(pkg, f"{scope.path}.{head}")
            if found is not None:
                return f"{found}.{tail}" if tail else found
        scope = scope.parent
    return None


def _rewrite(pkg: griffe.Module, obj: Any) -> None:
    docstring = obj.docstring
    if docstring is None or ":" not in docstring.value:
        return
    docstring.value = MATH.sub(lambda m: f"{m['indent']}$$\n{m['indent']}{m['tex']}\n{m['indent']}$$",
                               docstring.value)
    scope = obj if obj.is_module or obj.is_class else obj.parent

    def link(match: re.Match) -> str:
        body = match["body"].strip()
        label_match = re.fullmatch(r"(?P<label>.+?)\s*<(?P<target>[^>]+)>", body)
        if label_match:               # :meth:`title <target>`
            label, target = label_match["label"], label_match["target"]
        else:
            target = body.lstrip("~")
            label = target.rsplit(".", 1)[-1] if body.startswith("~") else target
        path = _resolve(pkg, scope, target)
        code = f"<code>{html.escape(label)}</code>"
        if path is None:
            return code
        return f'<autoref identifier="{html.escape(path)}" optional>{code}</autoref>'

    docstring.value = ROLE.sub(link, docstring.value)


class ReSTRoles(griffe.Extension):
    """Replace reST cross-reference roles by optional autorefs links."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        def walk(obj: Any) -> None:
            _rewrite(pkg, obj)
            for member in obj.members.values():
                if not member.is_alias:
                    walk(member)

        walk(pkg)
