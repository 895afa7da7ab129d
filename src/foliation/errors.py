"""Exceptions raised by foliation.

Every error the library raises on misuse derives from :class:`FoliationError`, so a
caller can catch the whole family at once. Outcomes (a planner that runs out of time, a
projection that does not converge) are not errors: they are returned as result objects
with a status.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "BoundsError",
    "CampaignFileError",
    "ConfigurationError",
    "ConstraintError",
    "FoliationError",
    "MissingExtraError",
    "ModelError",
    "PathFileError",
    "PlanningError",
    "InputError",
    "ProblemFileError",
    "UnknownNameError",
    "close_matches",
    "show_numbers",
    "format_key_path",
]


class FoliationError(Exception):
    """Root of all errors raised by foliation."""


class ModelError(FoliationError):
    """A model file is missing, unreadable or inconsistent.

    Attributes:
        model: the name of the model concerned, when one is (``None`` otherwise).
    """

    def __init__(self, message: str, model: str | None = None):
        super().__init__(message)
        self.model = model


class UnknownNameError(FoliationError, KeyError):
    """A joint, frame, model, state or other named item does not exist.

    The message lists close matches among the valid names.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        super().__init__(kind, name)

    def __str__(self) -> str:
        msg = f"unknown {self.kind} {self.name!r}"
        matches = close_matches(self.name, self.valid)
        if matches:
            msg += "; did you mean " + ", ".join(repr(m) for m in matches) + "?"
        elif self.valid:
            shown = self.valid[:12]
            more = "" if len(self.valid) <= 12 else f" (and {len(self.valid) - 12} more)"
            msg += "; valid names: " + ", ".join(shown) + more
        else:
            msg += f"; there is no {self.kind} at all"
        return msg


class ConfigurationError(FoliationError, ValueError):
    """A configuration or tangent vector has the wrong size, NaN, or an unnormalized
    quaternion."""


class BoundsError(FoliationError, ValueError):
    """Joint bounds are inverted, infinite where they must be finite, or of the wrong
    size."""


class InputError(FoliationError):
    """An input document (a problem, path or trajectory file) is malformed: unknown key,
    wrong type, missing file; or a command-line value is out of range.

    Attributes:
        message: what is wrong, without the location.
        file: the file (``None``: a document built in Python).
        key_path: where in the file: keys and list indices, ``("models", 1, "urdf")``;
            empty for the whole file.
        errors: every error found in the file, this one alone when there is one (a file
            with several problems reports them all at once).
        more: errors found beyond those listed.
    """

    def __init__(self, message: str, file: str | None = None, key_path: tuple[str | int, ...] = (),
                 errors: tuple[InputError, ...] = (), more: int = 0):
        self.message = message
        self.file = file
        self.key_path = tuple(key_path)
        self.errors = tuple(errors) or (self,)
        self.more = more
        super().__init__(str(self))

    @classmethod
    def many(cls, errors: Iterable[InputError], limit: int | None = None) -> InputError:
        """One error standing for several (the first ``limit`` of them listed)."""
        found = list(errors)
        if not found:
            raise ValueError("InputError.many needs at least one error")
        shown = found if limit is None else found[:limit]
        if len(found) == 1:
            return found[0]
        first = shown[0]
        return cls(first.message, first.file, first.key_path, tuple(shown), len(found) - len(shown))

    @property
    def where(self) -> str:
        """The key path as written in messages: ``models[1].urdf``."""
        return format_key_path(self.key_path)

    def line(self) -> str:
        """This error alone, on one line: ``file: key.path: message``."""
        head = [self.file] if self.file is not None else []
        if self.key_path or self.file is not None:
            head.append(self.where or "top level")
        return ": ".join([*head, self.message])

    def __str__(self) -> str:
        lines = [e.line() for e in self.errors]
        if self.more:
            where = f"{self.file}: " if self.file is not None else ""
            lines.append(f"{where}... and {self.more} more error(s)")
        return "\n".join(lines)


class ProblemFileError(InputError):
    """A problem file is malformed: unknown key, wrong type, missing file."""


class PathFileError(InputError):
    """A path or trajectory file is malformed or does not match its problem."""


class CampaignFileError(InputError):
    """A campaign file is malformed: unknown key, wrong type, a problem that is not found."""


def format_key_path(key_path: Iterable[str | int]) -> str:
    """``("models", 1, "urdf")`` as ``models[1].urdf``."""
    out = ""
    for k in key_path:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out


class ConstraintError(FoliationError, ValueError):
    """A constraint or solver is misused: wrong sizes, inconsistent comparison types or
    right-hand sides, a constant right-hand side that is asked to change."""


class PlanningError(FoliationError):
    """A planning query is ill-posed (for instance a start configuration in collision)."""


class MissingExtraError(FoliationError, ImportError):
    """An optional dependency is not installed; the message names the extra."""

    def __init__(self, module: str, extra: str):
        self.module = module
        self.extra = extra
        super().__init__(
            f"this feature needs the optional module {module!r}: "
            f"install it with `pip install 'foliation[{extra}]'`"
        )


def show_numbers(values: Iterable) -> str:
    """Numbers for a message: ``[1, 2.5, -0.1]`` (never ``np.float64(1.0)``)."""
    return "[" + ", ".join(f"{float(x):.12g}" for x in values) + "]"


def close_matches(name: str, valid: Iterable[str], n: int = 3) -> list[str]:
    """Return up to ``n`` names of ``valid`` close to ``name``, best first.

    Matches on the whole name and on the part after the last ``/`` (so that
    ``shoulder_pan_joint`` finds ``ur5/shoulder_pan_joint``).
    """
    valid = list(valid)
    found = difflib.get_close_matches(name, valid, n=n, cutoff=0.6)
    tails = {v.rsplit("/", 1)[-1]: v for v in valid}
    for t in difflib.get_close_matches(name.rsplit("/", 1)[-1], list(tails), n=n, cutoff=0.6):
        if tails[t] not in found:
            found.append(tails[t])
    return found[:n]
