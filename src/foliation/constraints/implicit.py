"""Implicit numerical constraints: a function, a comparison per row, a right-hand side.

An implicit constraint on ``q`` reads, row by row (lecture: *Numerical constraints*),

=================  =====================  =========================================
comparison         constraint             residual row (0 when satisfied)
=================  =====================  =========================================
``EQUAL_TO_ZERO``  ``f_i(q) = 0``         ``f_i(q)``
``EQUALITY``       ``f_i(q) = rhs_i``     ``f_i(q) - rhs_i``
``SUPERIOR``       ``f_i(q) >= rhs_i``    ``min(f_i(q) - rhs_i, 0)``
``INFERIOR``       ``f_i(q) <= rhs_i``    ``max(f_i(q) - rhs_i, 0)``
=================  =====================  =========================================

Values live in R^m and are compared by subtraction; rows the function marks ``periodic``
(angles) are compared modulo 2 pi, the difference wrapped into (-pi, pi].

A constraint with a **constant right-hand side** (the lecture's
``setConstantRightHandSide(True)``) keeps the right-hand side it was built with: it defines
one submanifold (a *state*). A **parameterizable** one (``constant_rhs=False``) has its
right-hand side set per use, typically from a configuration (``f0 := f(q)``): its leaves
``{q : f(q) = f0}`` form a *foliation* (transit: the object stays where it is, wherever
that is).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from foliation.constraints.functions import ConstraintError, DifferentiableFunction
from foliation.errors import show_numbers

__all__ = ["ComparisonType", "ImplicitConstraint", "DEFAULT_TOLERANCE"]

DEFAULT_TOLERANCE = 1e-4
"""Default tolerance of :meth:`ImplicitConstraint.is_satisfied` (same unit as the rows)."""


class ComparisonType(enum.Enum):
    """How one row of ``f(q)`` is compared to its right-hand side."""

    EQUAL_TO_ZERO = "equal_to_zero"
    """``f_i(q) = 0``; the right-hand side of the row is always 0."""
    EQUALITY = "equality"
    """``f_i(q) = rhs_i``."""
    SUPERIOR = "superior"
    """``f_i(q) >= rhs_i``; active (pushed on) only when violated."""
    INFERIOR = "inferior"
    """``f_i(q) <= rhs_i``; active only when violated."""


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


class ImplicitConstraint:
    """A function, a comparison type per row and a right-hand side.

    Args:
        function: the differentiable function ``f`` (``m`` rows).
        comparison: one :class:`ComparisonType` for all rows, or one per row.
        rhs: right-hand side, shape ``(m,)`` (default zeros). Must be 0 on
            ``EQUAL_TO_ZERO`` rows.
        constant_rhs: ``True`` (default): the right-hand side never changes
            (:meth:`set_rhs` and :meth:`set_rhs_from_configuration` raise). ``False``: a
            parameterizable constraint.
        name: defaults to the function's name.

    Raises:
        ConstraintError: sizes or values that do not match.

    Attributes:
        function: the function ``f``.
        comparison: the comparison type of each row, a tuple of ``m``.
        constant_rhs: whether the right-hand side is constant.
        equal_to_zero, equality, superior, inferior: bool arrays ``(m,)``, the rows of
            each comparison type (what a solver stacks).
        periodic: bool ``(m,)``, the angle rows (compared modulo 2 pi), a copy of the
            function's.
        has_inequality: whether any row is ``SUPERIOR`` or ``INFERIOR``.

    Example:
        >>> # ball on the ground: z = 0.025 and level (constant); x, y, yaw from q (parameterizable)
        >>> level = ImplicitConstraint(Transformation(space, "pokeball/base_link",
        ...     mask=[0, 0, 1, 1, 1, 0]), ComparisonType.EQUALITY, rhs=[0.025, 0, 0])  # doctest: +SKIP
    """

    def __init__(self, function: DifferentiableFunction,
                 comparison: ComparisonType | Sequence[ComparisonType] = ComparisonType.EQUAL_TO_ZERO,
                 rhs: ArrayLike | None = None, constant_rhs: bool = True,
                 name: str | None = None):
        if not isinstance(function, DifferentiableFunction):
            raise ConstraintError(f"an implicit constraint needs a DifferentiableFunction, "
                                  f"got {type(function).__name__}")
        self.function = function
        m = function.m
        if isinstance(comparison, ComparisonType):
            comp = (comparison,) * m
        else:
            comp = tuple(comparison)
            if len(comp) != m or not all(isinstance(c, ComparisonType) for c in comp):
                raise ConstraintError(f"comparison of {function.name!r} must be a ComparisonType or "
                                      f"{m} of them, got {comparison!r}")
        self.comparison: tuple[ComparisonType, ...] = comp
        self.constant_rhs = bool(constant_rhs)
        self.name = name or function.name
        self.equal_to_zero = np.array([c is ComparisonType.EQUAL_TO_ZERO for c in comp])
        self.superior = np.array([c is ComparisonType.SUPERIOR for c in comp])
        self.inferior = np.array([c is ComparisonType.INFERIOR for c in comp])
        self.equality = ~(self.equal_to_zero | self.superior | self.inferior)
        self.has_inequality = bool(self.superior.any() or self.inferior.any())
        self.periodic = function.periodic.copy()
        self._rhs = np.zeros(m)
        if rhs is not None:
            self._rhs = self.check_rhs(rhs)


    # -- right-hand side ------------------------------------------------------------------
    @property
    def m(self) -> int:
        return self.function.m

    @property
    def rhs(self) -> np.ndarray:
        """Right-hand side, shape ``(m,)`` (a copy)."""
        return self._rhs.copy()

    def check_rhs(self, rhs) -> np.ndarray:
        """``rhs`` as a new float array ``(m,)`` after checking it (finite, 0 on
        ``EQUAL_TO_ZERO`` rows); does not change the constraint.

        Raises:
            ConstraintError: wrong size, non-finite numbers or non-zero ``EQUAL_TO_ZERO``
                rows.
        """
        r = np.asarray(rhs, dtype=float).reshape(-1)
        if r.shape != (self.m,) or not np.all(np.isfinite(r)):
            raise ConstraintError(f"right-hand side of {self.name!r} must be {self.m} finite numbers, "
                                  f"got {show_numbers(np.asarray(rhs).reshape(-1))}")
        if np.any(r[self.equal_to_zero] != 0.0):
            raise ConstraintError(f"right-hand side of {self.name!r} must be 0 on EQUAL_TO_ZERO rows "
                                  f"{[int(i) for i in np.nonzero(self.equal_to_zero)[0]]}, "
                                  f"got {show_numbers(r)}")
        return r.copy()

    def set_rhs(self, rhs: Sequence[float]) -> None:
        """Set the right-hand side (parameterizable constraints only)."""
        if self.constant_rhs:
            raise ConstraintError(f"constraint {self.name!r} has a constant right-hand side")
        self._rhs = self.check_rhs(rhs)

    def rhs_from_configuration(self, q: np.ndarray) -> np.ndarray:
        """The right-hand side ``f(q)`` on ``EQUALITY`` rows (other rows keep theirs), ``(m,)``.

        Does not change the constraint. For a constant right-hand side, returns it.
        """
        if self.constant_rhs:
            return self._rhs.copy()
        r = self._rhs.copy()
        eq = self.equality
        r[eq] = self.function.value(q)[eq]
        return r

    def set_rhs_from_configuration(self, q: np.ndarray) -> None:
        """``rhs := f(q)`` on ``EQUALITY`` rows: the leaf through ``q``."""
        if self.constant_rhs:
            raise ConstraintError(f"constraint {self.name!r} has a constant right-hand side")
        self._rhs = self.rhs_from_configuration(q)

    # -- residuals ------------------------------------------------------------------------
    def residual_from_value(self, value: np.ndarray, rhs: np.ndarray | None = None) -> np.ndarray:
        """Residual (see the module table) of a value ``f(q)``, shape ``(m,)``."""
        r = self._rhs if rhs is None else rhs
        e = value - r
        if self.periodic.any():
            e[self.periodic] = _wrap(e[self.periodic])
        if self.has_inequality:
            e[self.superior] = np.minimum(e[self.superior], 0.0)
            e[self.inferior] = np.maximum(e[self.inferior], 0.0)
        return e

    def residual(self, q: np.ndarray, rhs: np.ndarray | None = None) -> np.ndarray:
        """Residual at ``q`` (0 rows where satisfied), shape ``(m,)``."""
        return self.residual_from_value(self.function.value(q), rhs)

    def error(self, q: np.ndarray, rhs: np.ndarray | None = None) -> float:
        """Largest absolute residual row at ``q`` (inf norm)."""
        return float(np.max(np.abs(self.residual(q, rhs)), initial=0.0))

    def is_satisfied(self, q: np.ndarray, tol: float = DEFAULT_TOLERANCE,
                     rhs: np.ndarray | None = None) -> bool:
        """Whether every residual row is at most ``tol`` in absolute value."""
        return self.error(q, rhs) <= tol

    def __repr__(self) -> str:
        kinds = sorted({c.name for c in self.comparison})
        return (f"ImplicitConstraint({self.name!r}, m={self.m}, {'/'.join(kinds)}, "
                f"{'constant' if self.constant_rhs else 'parameterizable'} rhs)")
