"""MkDocs hook: the problem-file reference page, generated from the JSON Schema.

At build time, ``foliation.problems.sections.problem_json_schema()`` (what ``foliation
schema`` prints) is turned into ``reference/problem-files.md``: one section per object of
the schema (the file itself first, then each section in the order the file refers to
it), one table row per field with its type, default and description. The page is never
stored in ``docs/``; it is rebuilt from the code on every build, so it cannot go stale.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

PAGE = "reference/problem-files.md"

INTRO = """\
# Problem files

A problem file is a strict, versioned YAML document (`schema: 1`). This page is
generated from the JSON Schema that `foliation schema` prints (the same pydantic models
that read the files, `foliation.problems.sections`), so it lists every key the loader
accepts, and no other. Unknown keys are errors; a key given as `null` takes its default.
Relative paths are relative to the file.

Types: `number` is a finite float (YAML 1.2: `1e-4` is a number), `integer` is not
satisfied by `1.0`, `boolean` is not satisfied by `"false"`. A pose is
`[x, y, z, qx, qy, qz, qw]` (metres, unit quaternion in pinocchio's order).
"""


def _anchor(name: str) -> str:
    return name.lower()


def _code(text: str) -> str:
    """Docstring markup (reST double backquotes, ``:data:`X```) to Markdown inline code."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text)
    return text.replace("``", "`")


def _cell(text: str) -> str:
    return " ".join(_code(text).split()).replace("|", "\\|")


def _literal(value: Any) -> str:
    return json.dumps(value, allow_nan=True)


def _group(text: str) -> str:
    """Parentheses around alternatives nested in a list or a map."""
    return f"({text})" if " or " in text or "\\|" in text else text


def _type(schema: dict[str, Any], refs: list[str]) -> str:
    """A short human-readable type; referenced sections become links (and are recorded)."""
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[-1]
        if name not in refs:
            refs.append(name)
        return f"[{name}](#{_anchor(name)})"
    for key in ("anyOf", "oneOf"):
        if key in schema:
            options = [s for s in schema[key] if s.get("type") != "null"]
            parts = []
            for option in options:
                text = _type(option, refs)
                if text not in parts:
                    parts.append(text)
            return " or ".join(parts) if parts else "null"
    if "const" in schema:
        return f"`{_literal(schema['const'])}`"
    if "enum" in schema:
        return " \\| ".join(f"`{_literal(v)}`" for v in schema["enum"])
    kind = schema.get("type")
    if kind == "array":
        item = _group(_type(schema["items"], refs)) if "items" in schema else "any"
        lo, hi = schema.get("minItems"), schema.get("maxItems")
        size = ""
        if lo is not None and lo == hi:
            size = f" of {lo}"
        elif lo or hi is not None:
            size = f" ({'' if not lo else f'>= {lo}'}{', ' if lo and hi is not None else ''}"
            size += f"{'' if hi is None else f'<= {hi}'})"
        return f"list{size} of {item}"
    if kind == "object":
        extra = schema.get("additionalProperties")
        if isinstance(extra, dict):
            return f"map of name -> {_group(_type(extra, refs))}"
        return "object"
    if isinstance(kind, list):
        return " or ".join(k for k in kind if k != "null")
    text = kind or "any"
    bounds = []
    for key, sign in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="),
                      ("exclusiveMaximum", "<")):
        if key in schema:
            bounds.append(f"{sign} {_literal(schema[key])}")
    if bounds:
        text += " (" + ", ".join(bounds) + ")"
    return text


def _section(name: str, schema: dict[str, Any], defs: dict[str, Any], refs: list[str],
             title: str | None = None) -> list[str]:
    lines = [f"## {title or name} {{#{_anchor(name)}}}", ""]
    if schema.get("description"):
        lines += [_code(schema["description"]), ""]
    required = set(schema.get("required", ()))
    lines += ["| Key | Type | Default | Description |", "| --- | --- | --- | --- |"]
    for key, field in schema.get("properties", {}).items():
        description = field.get("description")
        if description is None:
            # a field that is one section: the section's own description
            targets = [s["$ref"] for s in [field, *field.get("anyOf", ())] if "$ref" in s]
            if targets:
                description = defs[targets[0].rsplit("/", 1)[-1]].get("description", "")
        if key in required:
            default = "required"
        elif "default" in field:
            default = f"`{_literal(field['default'])}`"
            if default == "`null`":
                default = "none"
        elif any("$ref" in s for s in [field, *field.get("anyOf", ())]):
            default = "the section's defaults"
        else:
            default = "see description"
        lines.append(f"| `{key}` | {_type(field, refs)} | {_cell(default)} | "
                     f"{_cell(description or '')} |")
    lines.append("")
    return lines


def problem_reference() -> str:
    """The Markdown page: every section and field of the problem-file schema."""
    from foliation.problems.sections import problem_json_schema

    schema = problem_json_schema()
    defs: dict[str, Any] = schema.get("$defs", {})
    refs: list[str] = []
    lines = [INTRO, ""]
    lines += _section("problem-file", schema, defs, refs, title="The file")
    done: set[str] = set()
    # sections in the order the file first refers to them, then any the walk did not reach
    while True:
        todo = [name for name in refs if name not in done] or [n for n in defs if n not in done]
        if not todo:
            break
        done.add(todo[0])
        lines += _section(todo[0], defs[todo[0]], defs, refs)
    return "\n".join(lines)


def on_config(config: Any) -> Any:
    """Document the checkout being built: its ``src/`` first on the import path (the
    schema and the API pages then come from the same sources, installed or not)."""
    src = str(Path(config.config_file_path).resolve().parent / "src")
    if src not in sys.path:
        sys.path.insert(0, src)
    return config


def on_files(files: Files, config: Any) -> Files:
    files.append(File.generated(config, PAGE, content=problem_reference()))
    return files
