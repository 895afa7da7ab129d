"""Hypothesis strategies of hostile problem files and path files (:mod:`fuzz.mutate`
driven by hypothesis: every choice is a drawn integer, so failures shrink to fewer and
simpler mutations)."""

from __future__ import annotations

import functools
from typing import Any

from hypothesis import strategies as st

from .mutate import Chooser, Mutant, load_bases, mutate_path, mutate_problem

__all__ = ["bases", "path_files", "problem_files"]


class DrawChooser(Chooser):
    """Choices drawn by hypothesis."""

    def __init__(self, draw: Any) -> None:
        self.draw = draw

    def integer(self, lo: int, hi: int) -> int:
        return self.draw(st.integers(lo, hi))


@functools.cache
def bases() -> tuple[dict[str, Any], dict[str, Any]]:
    """The base documents: bundled problems, path fixtures (:func:`fuzz.mutate.load_bases`)."""
    return load_bases()


@st.composite
def problem_files(draw: Any, only: tuple[str, ...] | None = None) -> Mutant:
    """A mutated problem file; ``only``: the bundled examples to start from (default all)."""
    problems = bases()[0]
    if only is not None:
        problems = {k: v for k, v in problems.items() if k in only}
    return mutate_problem(DrawChooser(draw), problems)


@st.composite
def path_files(draw: Any) -> Mutant:
    """A mutated path file of ``ur5-obstacles`` or ``grasp-ball``."""
    return mutate_path(DrawChooser(draw), bases()[1])
