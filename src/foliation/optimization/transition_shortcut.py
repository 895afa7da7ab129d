"""Random shortcut along the transitions of a manipulation path.

A manipulation path is a sequence of edges, each on one leaf of one transition. Runs of
consecutive edges of the same transition on the same leaf are concatenated, and each run
is shortened by random shortcuts that stay on that leaf: two parameters ``t0 < t1`` of the
run are drawn and the transition's projected path from ``run(t0)`` to ``run(t1)`` replaces
the piece between them if it is valid (projected continuously, collision free with the
transition's collision semantics) and shorter. A shortcut never crosses a change of state
or of leaf, so grasps and releases happen at the same configurations; the result is never
longer than the input.

:func:`partial_shortcut_along_transitions` does the same with partial shortcuts (one joint
group moved straight, see :mod:`foliation.optimization.shortcut`): the modified knots are
projected onto the run's leaf (the transition's path constraints, right-hand side of the
run's start) and joined by the transition's valid paths.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from foliation.manipulation.motions import GraphMotions
from foliation.optimization.shortcut import (
    PartialShortcutOptions,
    ShortcutOptions,
    joint_groups,
    partial_shortcut_path,
    shortcut_path,
)
from foliation.paths.path import PathVector
from foliation.planners.roadmap import Edge

__all__ = ["TransitionShortcutOptions", "shortcut_along_transitions",
           "partial_shortcut_along_transitions"]


TransitionShortcutOptions = ShortcutOptions
"""Options of :func:`shortcut_along_transitions`: those of the plain random shortcut
(``iterations`` are per run of same-transition edges)."""


def _runs(motions: GraphMotions, edges: list[Edge]) -> list[list[Edge]]:
    runs: list[list[Edge]] = []
    for e in edges:
        if runs and e.label is not None and runs[-1][-1].label == e.label:
            first = runs[-1][0]
            if motions.same_leaf(e.label, first.path.initial, e.path.end):
                runs[-1].append(e)
                continue
        runs.append([e])
    return runs


def shortcut_along_transitions(motions: GraphMotions, edges: list[Edge], rng: np.random.Generator,
                               options: TransitionShortcutOptions | None = None) -> list[Edge]:
    """Shorten a manipulation path given as oriented edges; return the new edges (one per
    run of same-transition, same-leaf edges, in order)."""
    opts = options or TransitionShortcutOptions()
    space = motions.space
    out: list[Edge] = []
    for run in _runs(motions, edges):
        label = run[0].label
        current = PathVector(space, [e.path for e in run])
        if label is not None:
            current = shortcut_path(space, current, partial(motions.valid_path_between, label), rng, opts)
        out.append(Edge(run[0].start, run[-1].end, current, label))
    return out


def partial_shortcut_along_transitions(motions: GraphMotions, edges: list[Edge], rng: np.random.Generator,
                                       options: PartialShortcutOptions | None = None) -> list[Edge]:
    """Partial shortcuts of a manipulation path given as oriented edges, each on its own
    leaf; return the new edges (one per run of same-transition, same-leaf edges)."""
    opts = options or PartialShortcutOptions()
    space = motions.space
    groups = joint_groups(space, opts.groups)
    out: list[Edge] = []
    for run in _runs(motions, edges):
        label = run[0].label
        current = PathVector(space, [e.path for e in run])
        if label is not None:
            solver = motions.path_solver(label)
            rhs = solver.rhs_from_configuration(current.initial)

            def project(q, solver=solver, rhs=rhs):
                res = solver.solve(q, rhs)
                return res.q if res.success else None

            current = partial_shortcut_path(space, current, partial(motions.valid_path_between, label),
                                            rng, groups, opts, project)
        out.append(Edge(run[0].start, run[-1].end, current, label))
    return out
