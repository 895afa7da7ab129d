"""Strict checking of the YAML documents of problem files.

Every mapping of a problem file is checked against the keys it may have: an unknown key
is an error that names the key, where it is, the file, and close matches.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from foliation.errors import ProblemFileError, close_matches

__all__ = ["Where", "check_keys", "expect"]


class Where:
    """A location in a problem file, for error messages: ``file: models[1].urdf``."""

    def __init__(self, file: str | Path | None, path: str = ""):
        self.file = str(file) if file is not None else "<problem>"
        self.path = path

    def __truediv__(self, key) -> Where:
        if isinstance(key, int):
            return Where(self.file, f"{self.path}[{key}]")
        return Where(self.file, f"{self.path}.{key}" if self.path else str(key))

    def error(self, message: str) -> ProblemFileError:
        where = self.path or "top level"
        return ProblemFileError(f"{self.file}: {where}: {message}")

    def __str__(self) -> str:
        return f"{self.file}: {self.path or 'top level'}"


def check_keys(obj: Any, where: Where, allowed: Iterable[str], required: Iterable[str] = ()
               ) -> Mapping[str, Any]:
    """Check that ``obj`` is a mapping with only ``allowed`` keys and all ``required``."""
    allowed = list(allowed)
    if not isinstance(obj, Mapping):
        raise where.error(f"expected a mapping with keys among {', '.join(allowed)}, "
                          f"got {type(obj).__name__}")
    for key in obj:
        if key not in allowed:
            hint = close_matches(str(key), allowed)
            msg = f"unknown key {key!r}"
            msg += f"; did you mean {hint[0]!r}?" if hint else f"; valid keys: {', '.join(allowed)}"
            raise where.error(msg)
    for key in required:
        if key not in obj:
            raise where.error(f"missing required key {key!r}")
    return obj


def expect(value: Any, types, where: Where, what: str):
    """Check the type of a value (bool is not a number)."""
    if isinstance(value, bool) and bool not in (types if isinstance(types, tuple) else (types,)):
        raise where.error(f"expected {what}, got {value!r}")
    if not isinstance(value, types):
        raise where.error(f"expected {what}, got {value!r}")
    return value
