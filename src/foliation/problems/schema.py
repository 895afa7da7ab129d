"""Locations in problem files and the errors found while building a problem.

The structure of a file is checked by its typed sections (:mod:`foliation.problems.sections`);
what only the models can tell (a joint, frame or constraint name, a configuration's size)
is checked while building, and reported the same way: a
:class:`~foliation.errors.ProblemFileError` carrying the file and the key path as data.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from foliation.errors import FoliationError, InputError, ProblemFileError
from foliation.inputs import MAX_ERRORS

__all__ = ["Errors", "Where"]


class Where:
    """A location in a problem file: the file and a key path (``models[1].urdf``)."""

    def __init__(self, file: str | Path | None, key_path: tuple[str | int, ...] = ()):
        self.file = str(file) if file is not None else None
        self.key_path = tuple(key_path)

    def __truediv__(self, key: str | int) -> Where:
        return Where(self.file, (*self.key_path, key))

    def error(self, message: str) -> ProblemFileError:
        """The error ``message`` at this location."""
        return ProblemFileError(message, file=self.file, key_path=self.key_path)

    def located(self, exc: FoliationError) -> ProblemFileError:
        """A library error raised while building what is at this location: a
        :class:`ProblemFileError` already located is kept as it is."""
        if isinstance(exc, ProblemFileError):
            return exc
        return self.error(str(exc))


class Errors:
    """Collects the errors of independent parts of a problem, raised together.

    ::

        errors = Errors()
        for i, g in enumerate(goals):
            with errors.at(where / "goals" / i):
                ...
        errors.raise_any()
    """

    def __init__(self) -> None:
        self.found: list[InputError] = []

    @contextmanager
    def at(self, where: Where) -> Iterator[None]:
        """Record a :class:`~foliation.errors.FoliationError` raised in the block at
        ``where`` and go on."""
        try:
            yield
        except FoliationError as exc:
            self.found.extend(where.located(exc).errors)

    def raise_any(self) -> None:
        """Raise the errors recorded, if any, as one :class:`ProblemFileError`."""
        if self.found:
            raise ProblemFileError.many(self.found, MAX_ERRORS)
