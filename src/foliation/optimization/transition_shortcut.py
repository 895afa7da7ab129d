"""Random shortcut along the transitions of a manipulation path.

A manipulation path is a sequence of edges, each on one leaf of one transition. Runs of
consecutive edges of the same transition on the same leaf are concatenated, and each run
is shortened by random shortcuts that stay on that leaf: two parameters ``t0 < t1`` of the
run are drawn and the transition's projected path from ``run(t0)`` to ``run(t1)`` replaces
the piece between them if it is valid (projected continuously, collision free with the
transition's collision semantics) and shorter. A shortcut never crosses a change of state
or of leaf, so grasps and releases happen at the same configurations; the result is never
longer than the input.

:func:`remove_detours` removes what those cannot: a detour through other states (a grasp
and a release) that brings the system back to a leaf it left, replaced by one path of a
loop of that leaf's state, when valid and shorter.

:func:`partial_shortcut_along_transitions` does the same with partial shortcuts (one joint
group moved straight, see :mod:`foliation.optimization.shortcut`): the modified knots are
projected onto the run's leaf (the transition's path constraints, right-hand side of the
run's start) and joined by the transition's valid paths.
"""

from __future__ import annotations

import time
from collections.abc import Callable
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
from foliation.paths.metrics import sample_states
from foliation.paths.path import Path, PathVector
from foliation.planners.roadmap import Edge

__all__ = ["TransitionShortcutOptions", "shortcut_along_transitions",
           "partial_shortcut_along_transitions", "remove_detours", "straighten_along_transitions"]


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


def _per_run(motions: GraphMotions, edges: list[Edge], improve: Callable[[str, PathVector], Path]
             ) -> list[Edge]:
    """One edge per run of same-transition, same-leaf edges, its path ``improve(label,
    run path)`` (unlabelled runs kept as they are)."""
    out: list[Edge] = []
    for run in _runs(motions, edges):
        label = run[0].label
        path = PathVector(motions.space, [e.path for e in run])
        new = improve(label, path) if label is not None else path
        out.append(Edge(run[0].start, run[-1].end, new, label))
    return out


def shortcut_along_transitions(motions: GraphMotions, edges: list[Edge], rng: np.random.Generator,
                               options: TransitionShortcutOptions | None = None) -> list[Edge]:
    """Shorten a manipulation path given as oriented edges; return the new edges (one per
    run of same-transition, same-leaf edges, in order)."""
    opts = options or TransitionShortcutOptions()

    def improve(label: str, path: PathVector) -> Path:
        return shortcut_path(motions.space, path, partial(motions.valid_path_between, label), rng, opts)
    return _per_run(motions, edges, improve)


def partial_shortcut_along_transitions(motions: GraphMotions, edges: list[Edge], rng: np.random.Generator,
                                       options: PartialShortcutOptions | None = None) -> list[Edge]:
    """Partial shortcuts of a manipulation path given as oriented edges, each on its own
    leaf; return the new edges (one per run of same-transition, same-leaf edges)."""
    opts = options or PartialShortcutOptions()
    groups = joint_groups(motions.space, opts.groups)

    def improve(label: str, path: PathVector) -> Path:
        solver = motions.path_solver(label)
        rhs = solver.rhs_from_configuration(path.initial)

        def project(q):
            res = solver.solve(q, rhs)
            return res.q if res.success else None

        return partial_shortcut_path(motions.space, path, partial(motions.valid_path_between, label),
                                     rng, groups, opts, project)
    return _per_run(motions, edges, improve)


def _loops(motions: GraphMotions) -> dict[str, list[str]]:
    """State name -> the names of its loop transitions (source and target the state)."""
    out: dict[str, list[str]] = {}
    for t in motions.graph.transitions:
        if t.source is t.target and t.containing is t.source:
            out.setdefault(t.source.name, []).append(t.name)
    return out


def remove_detours(motions: GraphMotions, edges: list[Edge], max_attempts: int = 200,
                   deadline: float | None = None) -> list[Edge]:
    """Remove the detours of a manipulation path through other states.

    Between two configurations of the path (the ends of its edges) that lie on one leaf of
    a loop of the same state, with an edge of another transition between them (a grasp
    and a release that bring the object back where it was, a useless regrasp), the loop's
    valid path replaces what lies between when it is shorter. Widest spans are tried
    first; each replacement starts the search again. At most ``max_attempts`` loop paths
    are validated, and none after ``deadline`` (a :func:`time.process_time` value).

    Returns the new edges (the same list when nothing was removed). Node indices of a
    replacement edge are those of the ends it joins.
    """
    graph = motions.graph
    loops = _loops(motions)
    attempts = 0
    tried: set[tuple[int, int, str]] = set()
    changed = True
    while changed:
        changed = False
        nodes = [edges[0].path.initial] + [e.path.end for e in edges]
        states = sample_states(graph, nodes)
        lengths = np.concatenate([[0.0], np.cumsum([e.path.length for e in edges])])
        n = len(nodes)
        spans = sorted(((i, j) for i in range(n) for j in range(i + 2, n)
                        if states[i] is not None and states[i] == states[j] and states[i] in loops),
                       key=lambda ij: ij[0] - ij[1])
        for i, j in spans:
            state = states[i]
            assert state is not None  # spans join configurations in a state
            if all(e.label in loops[state] for e in edges[i:j]):
                continue  # a run within the state: the shortcuts' work
            for loop in loops[state]:
                key = (i, j, loop)
                if key in tried or not motions.same_leaf(loop, nodes[i], nodes[j]):
                    continue
                if attempts >= max_attempts or (deadline is not None and time.process_time() > deadline):
                    return edges
                attempts += 1
                tried.add(key)
                path = motions.valid_path_between(loop, nodes[i], nodes[j])
                if path is not None and path.length < lengths[j] - lengths[i] - 1e-9:
                    edge = Edge(edges[i].start, edges[j - 1].end, path, loop)
                    edges = [*edges[:i], edge, *edges[j:]]
                    tried = set()
                    changed = True
                    break
            if changed:
                break
    return edges


def straighten_along_transitions(motions: GraphMotions, edges: list[Edge], iterations: int = 2,
                                 deadline: Callable[[], bool] | None = None) -> list[Edge]:
    """Pull each run of same-transition, same-leaf edges taut on its leaf
    (:func:`~foliation.optimization.leaf.straighten_on_leaf`); return the new edges (one
    per run). ``deadline``: called between knot moves, ``True`` stops."""
    from foliation.optimization.leaf import straighten_on_leaf

    def improve(label: str, path: PathVector) -> Path:
        if deadline is not None and deadline():
            return path
        return straighten_on_leaf(motions.motion(label), path, iterations, deadline=deadline)
    return _per_run(motions, edges, improve)
