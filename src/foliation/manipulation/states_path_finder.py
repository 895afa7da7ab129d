"""A task-level planner: a sequence of states first, then the motions (HPP's
``StatesPathFinder``).

The Manipulation RRT explores the graph blindly: with several objects to move in order,
the number of state sequences it may wander through explodes. This planner reasons at the
level of the graph first. Each iteration:

1. takes the next **walk** of the graph from the initial state to a goal state, shortest
   first (:class:`WalkEnumerator`). A step is a transition between two different states
   or a chain (a grasp or a release through its waypoint states); loops are left out,
   since each step's motion is planned on its leaf anyway. A walk is skipped at once when
   a leaf constraint that it never leaves (an object it never grasps, a grasp it never
   opens) takes different values at the start and at the goal;
2. solves for **every waypoint configuration of the walk together**
   (:class:`WaypointSolver`): waypoint ``q_i`` lies in the state between transitions
   ``t_i`` and ``t_{i+1}`` and on the leaves of both, the leaf of ``t_i`` through
   ``q_{i-1}`` and the leaf of ``t_{i+1}`` through ``q_{i+1}``. The coupled problem is
   solved by block sweeps, forwards then backwards, each waypoint projected (Newton) onto
   its state and both leaves through its current neighbours, until every transition's
   two ends share its leaf and every waypoint is collision free: what the goal fixes (an
   object's final place) travels back along the walk to the release that sets it, what the
   start fixes travels forwards;
3. plans each transition's motion between its two waypoints: the direct path on the leaf
   first, then a bidirectional RRT on the leaf (``segment_iterations``), with the transition's
   collision semantics; on success the waypoints and motions join the start to the goal in
   the roadmap. On failure the walk is tried again from new random waypoints, up to
   ``attempts_per_walk`` times, then the next walk is taken (backtracking).

A goal configuration fixes the last waypoint; a goal given as constraints in goal states
(a :class:`~foliation.goals.ConstraintGoal`) leaves it free: it is solved with the others,
on the goal's constraints (a cylinder left where it already stands needs no move).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from foliation.constraints.explicit import ExplicitPose
from foliation.errors import PlanningError
from foliation.manipulation.graph import PROJECTORS, Chain, ConstraintGraph, State, Transition
from foliation.manipulation.motions import GraphMotions
from foliation.manipulation.planner import ManipulationRRT
from foliation.paths.path import PathVector, StraightPath
from foliation.planners.result import PlannerOptions
from foliation.solver.newton import RightHandSide, Solver
from foliation.validation.validators import validate_configuration

__all__ = ["StatesPathFinder", "WalkEnumerator", "WaypointSolver", "WaypointResult", "Walk"]

log = logging.getLogger(__name__)

WAYPOINT_ITERATIONS = 20
"""Newton steps of one start of a waypoint's projection (at most the graph's own)."""

NEAR_MISS = 2
"""A walk whose waypoint solve leaves at most this many waypoints unsolved gets one more
attempt before it counts as failed (a collision of one waypoint that new random starts
may avoid)."""


def _parametric(t: Transition) -> list:
    """The constraints whose right-hand side names the leaf of ``t``'s paths."""
    return [c for c in t.constraints if not c.constant_rhs]


@dataclass(frozen=True)
class Walk:
    """A walk of the constraint graph: its steps (transitions and chains) and the
    transitions they flatten to (chains through their waypoint states)."""

    steps: tuple[Transition | Chain, ...]

    @property
    def transitions(self) -> tuple[Transition, ...]:
        out: list[Transition] = []
        for s in self.steps:
            out.extend(s.transitions if isinstance(s, Chain) else (s,))
        return tuple(out)

    @property
    def states(self) -> list[str]:
        """The states it goes through (waypoint states of chains left out)."""
        if not self.steps:
            return []
        return [self.steps[0].source.name] + [s.target.name for s in self.steps]

    def __str__(self) -> str:
        return " -> ".join(self.states) if self.steps else "(no step)"


@dataclass(frozen=True)
class WaypointResult:
    """Outcome of :meth:`WaypointSolver.solve`.

    Attributes:
        waypoints: the start, the waypoints and the goal end, or None.
        forward_failure: the waypoint (index) that the forward pass could not generate
            from the previous one, if it stopped there: no walk that begins with the
            same transitions up to the one after it can be completed from this start
            either (up to the random starts).
        backward_failure: likewise for the backward pass from the goal.
    """

    waypoints: list[np.ndarray] | None
    forward_failure: int | None = None
    backward_failure: int | None = None
    unsolved: int | None = None
    """Waypoints left unsolved by the last sweep."""


class WalkEnumerator:
    """The walks of a graph from a start state to goal states, shortest first.

    Args:
        graph: the constraint graph.
        start: the initial state.
        goals: the goal states.
        required: leaf constraints (parameterizable right-hand side) that each walk must
            leave at least once: those whose value differs at the start and at the goal.
            A walk that keeps one of them along all its transitions cannot reach the goal.
            A constraint is known by its name (the factory gives one constraint one name
            in every transition that holds it).
        max_steps: the longest walk enumerated.
        rng: orders the steps tried from each state (shuffled once), so that two seeds
            try walks of one length in different orders.

    The search runs on the graph's states paired with the set of required constraints
    left so far; walks of each length are enumerated depth first, cutting branches from
    which no goal can be reached in the steps left (breadth-first distances to the goals),
    and trying last the steps that go straight back to the state before (a release
    followed by a new grasp of the same object is a regrasp: useful, seldom).
    """

    def __init__(self, graph: ConstraintGraph, start: State, goals: Sequence[State],
                 required: Sequence = (), max_steps: int = 16, rng: np.random.Generator | None = None):
        self.graph = graph
        self.start = start
        self.goals = set(id(g) for g in goals)
        self.required = list(required)
        self.max_steps = int(max_steps)
        steps: dict[int, list[tuple[Transition | Chain, int]]] = {}
        full = (1 << len(self.required)) - 1
        for s in graph.states:
            if s.waypoint:
                continue
            out = []
            for c in graph.selectable(s):
                if c.source is c.target:
                    continue  # loops: each step's motion is planned on its leaf anyway
                subs = c.transitions if isinstance(c, Chain) else (c,)
                mask = 0
                for k, req in enumerate(self.required):
                    if any(req.name not in {x.name for x in _parametric(t)} for t in subs):
                        mask |= 1 << k
                out.append((c, mask))
            if rng is not None and out:
                out = [out[i] for i in rng.permutation(len(out))]
            steps[id(s)] = out
        self._steps = steps
        self._full = full
        self._dist = self._distances()
        self.dead_prefixes: set[tuple[str, ...]] = set()
        """Step names that no walk may begin with (walks are cut there as enumerated)."""
        self.dead_suffixes: set[tuple[str, ...]] = set()
        """Step names that no walk may end with."""

    def is_dead(self, walk: Walk) -> bool:
        """Whether ``walk`` begins or ends with a dead prefix or suffix."""
        names = tuple(c.name for c in walk.steps)
        return any(names[:k] in self.dead_prefixes for k in range(1, len(names) + 1)) or any(
            names[k:] in self.dead_suffixes for k in range(len(names)))

    def _distances(self) -> dict[tuple[int, int], int]:
        """Fewest steps from each (state, constraints left) to a goal, by a backward
        breadth-first search over the product graph."""
        nodes = [(id(s), m) for s in self.graph.states if not s.waypoint for m in range(self._full + 1)]
        back: dict[tuple[int, int], list[tuple[int, int]]] = {n: [] for n in nodes}
        for sid, m in nodes:
            for c, mask in self._steps.get(sid, []):
                back[(id(c.target), m | mask)].append((sid, m))
        dist: dict[tuple[int, int], int] = {}
        queue: deque = deque()
        for gid in self.goals:
            n = (gid, self._full)
            if n in back:
                dist[n] = 0
                queue.append(n)
        while queue:
            n = queue.popleft()
            for p in back[n]:
                if p not in dist:
                    dist[p] = dist[n] + 1
                    queue.append(p)
        return dist

    def shortest(self) -> int | None:
        """The length of the shortest walk (``None``: no walk reaches a goal)."""
        return self._dist.get((id(self.start), 0))

    def __iter__(self) -> Iterator[Walk]:
        first = self.shortest()
        if first is None:
            return
        for length in range(first, self.max_steps + 1):
            yield from self._walks(length)

    def _walks(self, length: int) -> Iterator[Walk]:
        dist = self._dist
        path: list[Transition | Chain] = []

        names: list[str] = []

        def rec(sid: int, m: int, left: int) -> Iterator[Walk]:
            if left == 0:
                if sid in self.goals and m == self._full:
                    walk = Walk(tuple(path))
                    if not self.is_dead(walk):
                        yield walk
                return
            steps = self._steps.get(sid, [])
            if path:  # a step that undoes the previous one (back to its state) is tried last
                back = id(path[-1].source)
                steps = [x for x in steps if id(x[0].target) != back] + [
                    x for x in steps if id(x[0].target) == back]
            for c, mask in steps:
                n = (id(c.target), m | mask)
                d = dist.get(n)
                if d is None or d > left - 1:
                    continue
                path.append(c)
                names.append(c.name)
                if tuple(names) not in self.dead_prefixes:
                    yield from rec(n[0], n[1], left - 1)
                path.pop()
                names.pop()

        yield from rec(id(self.start), 0, length)


class WaypointSolver:
    """The waypoint configurations of a walk, solved together (see the module docstring).

    Args:
        motions: the graph's motions.
        max_sweeps: sweeps (alternately backwards and forwards) before giving up.
        restarts: random starts of Newton for one waypoint, after its current value and
            its neighbour's.

    Waypoint ``i`` (between transitions ``t_i`` and ``t_{i+1}``) is projected with one
    solver of the target state of ``t_i``, the path constraints of ``t_i`` and those of
    ``t_{i+1}``; each parameterizable constraint takes its right-hand side from the
    neighbour on the side of the transition it belongs to (from the previous waypoint on
    a forward sweep and from the next one on a backward sweep when both transitions
    share it).
    """

    def __init__(self, motions: GraphMotions, max_sweeps: int = 6, restarts: int = 10):
        self.motions = motions
        self.restarts = int(restarts)
        base = motions.settings.solver_options
        # a waypoint has many random starts: a start that has not converged within
        # WAYPOINT_ITERATIONS steps is given up for the next one
        self._options = replace(base, max_iterations=min(base.max_iterations, WAYPOINT_ITERATIONS))
        self.space = motions.space
        self.max_sweeps = int(max_sweeps)
        self._solvers: dict[tuple, tuple[Solver, list[int], list[int]]] = {}
        self._kept = np.zeros(self.space.nq, dtype=bool)
        """Coordinates a random start copies from a neighbour (free-flying objects)."""
        for j in self.space.joints:
            if j.is_root_freeflyer:
                self._kept[j.q_slice] = True

    def random_start(self, near: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A random start of Newton for a waypoint next to ``near``: the robots' joints
        drawn in their bounds, the free-flying objects where ``near`` has them (most
        stay where they are; Newton moves those the waypoint's constraints move)."""
        q = self.space.random(rng)
        q[self._kept] = near[self._kept]
        return q

    def _solver(self, t_in: Transition | None, t_out: Transition | None, goal: Sequence = (),
                state: State | None = None) -> tuple[Solver, list[int], list[int]]:
        """The solver of a waypoint after ``t_in`` and before ``t_out`` (either may be
        None: that side's leaf left out; both None: ``state`` alone), on the goal's
        constraints if given, and the
        indices of its constraints (implicit then explicit) that take their right-hand
        side from the previous and from the next waypoint."""
        key = (t_in.name if t_in is not None else None, t_out.name if t_out is not None else None,
               tuple(id(c) for c in goal), state.name if state is not None else None)
        hit = self._solvers.get(key)
        if hit is not None:
            return hit
        if state is None:
            state = t_in.target if t_in is not None else t_out.source  # type: ignore[union-attr]
        cons = list(self.motions.graph.global_constraints) + list(state.constraints)
        for t in (t_in, t_out):
            if t is not None:
                cons += list(t.containing.constraints) + list(t.constraints)
        cons += list(goal)
        # object poses fixed by a placement and its complement (or a grasp and its
        # complement) along either transition are substituted, their pose read from the
        # neighbour on that transition's side
        on_paths = [c for t in (t_in, t_out) if t is not None
                    for c in list(t.containing.constraints) + list(t.constraints)]
        solver = self.motions.solver_of(
            cons, mergeable=list(self.motions.graph.global_constraints) + on_paths, options=self._options)
        allc = list(solver.constraints) + list(solver.explicit)
        prev_names = {c.name for c in _parametric(t_in)} if t_in is not None else set()
        next_names = {c.name for c in _parametric(t_out)} if t_out is not None else set()

        def parts(c) -> set[str]:
            return set(c.name.split(" + ")) if isinstance(c, ExplicitPose) else {c.name}

        prev = [k for k, c in enumerate(allc) if parts(c) & prev_names]
        nxt = [k for k, c in enumerate(allc) if parts(c) & next_names]
        self._solvers[key] = (solver, prev, nxt)
        return self._solvers[key]

    @staticmethod
    def _mixed_rhs(solver: Solver, base: RightHandSide, other: RightHandSide, take: list[int]
                   ) -> RightHandSide:
        """``base`` with the right-hand sides of constraints ``take`` from ``other``."""
        if not take:
            return base
        imp = base.implicit.copy()
        exp = list(base.explicit)
        m = len(solver.constraints)
        for k in take:
            if k < m:
                sl = solver.rows(k)
                imp[sl] = other.implicit[sl]
            else:
                exp[k - m] = other.explicit[k - m]
        return RightHandSide(imp, exp)

    def solve(self, transitions: Sequence[Transition], q_start: np.ndarray, q_goal: np.ndarray | None,
              goal_constraints: Sequence, rng: np.random.Generator) -> WaypointResult:
        """Waypoints ``[q_start, q_1, ..., q_n]`` of ``transitions`` (``q_n`` is
        ``q_goal`` when given, else a configuration on ``goal_constraints``), each valid
        with the collision semantics of the transitions it ends and starts.

        A forward pass generates each waypoint from the previous one (what the start
        fixes); where it fails, a backward pass generates each from the next one (what
        the goal fixes; its waypoints are kept as starts of Newton). Then sweeps, backwards first, project
        each waypoint onto both leaves through its neighbours, until the walk is solved
        or a sweep leaves as many waypoints unsolved as the one before.
        On failure, :class:`WaypointResult` says where each pass first stopped."""
        ts = list(transitions)
        n = len(ts)
        free_last = q_goal is None
        last = n if free_last else n - 1
        goal = tuple(goal_constraints) if free_last else ()
        qs: list[np.ndarray | None] = [np.array(q_start, dtype=float)] + [None] * n
        if not free_last:
            qs[n] = np.array(q_goal, dtype=float)
        fwd_fail = bwd_fail = None
        for i in range(1, last + 1):
            if not self._project(ts, qs, i, True, goal, rng, restarts=self.restarts):
                fwd_fail = i if fwd_fail is None else fwd_fail
                qs[i] = np.array(qs[i - 1], dtype=float)  # left to the sweeps
        back: list[np.ndarray | None] = [None] * (n + 1)
        if not free_last and fwd_fail is not None:
            back[0], back[n] = qs[0], qs[n]
            for i in range(n - 1, 0, -1):
                solver, _, _ = self._solver(None, ts[i], ())
                q_next = back[i + 1]
                assert q_next is not None  # set by the previous step of this pass
                randoms: list[np.ndarray | None] = [None] * self.restarts
                guesses = [q_next, *randoms] if ts[i].source.waypoint else [*randoms, q_next]
                if not self._first(solver, solver.leaf(q_next), guesses, ts, back, i, rng, True,
                                   near=q_next):
                    bwd_fail = i if bwd_fail is None else bwd_fail
                    back[i] = back[i + 1]
        bad = None
        for sweep in range(self.max_sweeps):
            forward = sweep % 2 == 1
            order = range(1, last + 1) if forward else range(last, 0, -1)
            for i in order:
                self._project(ts, qs, i, forward, goal, rng, extra=back[i])
            left = self.unsolved(ts, qs, goal)  # type: ignore[arg-type]
            if not left:
                return WaypointResult(qs)  # type: ignore[arg-type]
            if bad is not None and left >= bad:  # a sweep that solved nothing more: stop
                break
            bad = left
        return WaypointResult(None, fwd_fail, bwd_fail, bad)

    def _project(self, ts, qs, i, forward: bool, goal, rng, restarts: int = 2,
                 extra: np.ndarray | None = None) -> bool:
        """Project waypoint ``i`` onto its state and the leaves through its neighbours
        (only the previous one while the next is unknown): Newton from its current value,
        its neighbour on the sweep's side, ``extra``, then ``restarts`` random starts;
        False if none succeeds. In a sweep, a waypoint whose two leaves disagree is then
        projected on the sweep's side alone, so that what the start or the goal fixes
        still travels along the walk."""
        t_in = ts[i - 1]
        t_out = ts[i] if i < len(ts) else None
        nxt_q = qs[i + 1] if i + 1 < len(qs) else None
        if t_out is not None and nxt_q is None:
            t_out = None
        solver, prev, nxt = self._solver(t_in, t_out, goal if i == len(ts) else ())
        rhs = solver.leaf(qs[i - 1])
        if t_out is not None:
            assert nxt_q is not None  # t_out is dropped while the next waypoint is unknown
            r_next = solver.leaf(nxt_q)
            take = nxt if not forward else [k for k in nxt if k not in prev]
            rhs = self._mixed_rhs(solver, rhs, r_next, take)
        guesses: list[np.ndarray | None] = [
            q for q in (qs[i], qs[i - 1] if forward or nxt_q is None else nxt_q, extra) if q is not None]
        randoms: list[np.ndarray | None] = [None] * restarts
        # a first guess of the end of a step (not a waypoint state of a chain) is drawn at
        # random: where an object is carried and released is explored, not inherited
        guesses = randoms + guesses if qs[i] is None and not t_in.target.waypoint else guesses + randoms
        if self._first(solver, rhs, guesses, ts, qs, i, rng, True):
            return True
        if qs[i] is None:
            return False
        if t_out is None:
            if i == len(ts) and goal and not forward:  # the goal alone, to travel backwards
                solver, _, _ = self._solver(None, None, goal, state=t_in.target)
                self._first(solver, solver.right_hand_side, guesses[:2], ts, qs, i, rng, False)
            return False
        if forward:
            solver, _, _ = self._solver(t_in, None, ())
            rhs = solver.leaf(qs[i - 1])
        else:
            assert nxt_q is not None
            solver, _, _ = self._solver(None, t_out, ())
            rhs = solver.leaf(nxt_q)
        self._first(solver, rhs, guesses[:2], ts, qs, i, rng, False)
        return False

    def _first(self, solver: Solver, rhs: RightHandSide, guesses, ts, qs, i: int,
               rng: np.random.Generator, valid: bool, near: np.ndarray | None = None) -> bool:
        """Newton from each guess in turn (None: a random start next to ``near``, by
        default the previous waypoint); the first solution (collision free with
        ``valid``) becomes waypoint ``i``."""
        for guess in guesses:
            start = self.random_start(qs[i - 1] if near is None else near, rng) if guess is None else guess
            res = solver.solve(start, rhs)
            if res.success and (not valid or self._valid(ts, i, res.q)):
                qs[i] = res.q
                return True
        return False

    def _valid(self, ts, i, q) -> bool:
        m = self.motions
        for t in (ts[i - 1], ts[i] if i < len(ts) else None):
            if t is not None and validate_configuration(self.space, m.motion(t).checker, q) is not None:
                return False
        return True

    def unsolved(self, ts: Sequence[Transition], qs: Sequence[np.ndarray], goal: Sequence = ()) -> int:
        """How many waypoints of ``qs`` (of ``ts``) are not yet a solution: out of their
        state, off the leaf they share with the previous one, in collision, or (the last)
        off ``goal``; 0 when the walk is solved."""
        m = self.motions
        tol = m.settings.solver_options.error_threshold
        bad = 0
        for i, t in enumerate(ts, start=1):
            if (not m.same_leaf(t, qs[i - 1], qs[i]) or m.state_solver(t.target).error(qs[i]) > tol
                    or not self._valid(ts, i, qs[i])):
                bad += 1
        if any(c.error(qs[-1]) > tol for c in goal):
            bad += 1
        return bad


class StatesPathFinder(ManipulationRRT):
    """Task-level planner: walks of the graph, their waypoints solved together, then the
    motions (see the module docstring).

    Args:
        problem: the manipulation problem.
        options: budget (time, iterations: one iteration is one attempt at one walk).
        progress: progress callback.
        attempts_per_walk: attempts (random starts of the waypoint solve, then the
            motions) at a walk before the next one is taken.
        segment_iterations: iterations of the RRT on one transition's leaf when the
            direct path between its waypoints is not valid (a count, not a time, so that a
            seed gives the same run on any machine; the run's own time limit still
            applies).
        max_steps: longest walk considered (steps: transitions and chains).
        max_sweeps: sweeps of the waypoint solve (:class:`WaypointSolver`).
        dead_after: failures of the waypoint solve after which a walk is left.
        dead_part_after: failures of the forward (backward) pass within the same first
            (last) steps, over all walks, after which no walk that begins (ends) with
            them is tried until every other walk has been (then all are tried again,
            from the shortest, with new random starts).

    Attributes:
        walks_tried: walks taken so far in the run; ``walk`` the current one.
    """

    name = "states-path-finder"

    def __init__(self, problem, options: PlannerOptions | None = None, progress=None,
                 attempts_per_walk: int = 8, segment_iterations: int = 300, max_steps: int = 16,
                 max_sweeps: int = 6, dead_after: int = 1, dead_part_after: int = 4):
        if min(attempts_per_walk, max_steps, max_sweeps, dead_after, dead_part_after) < 1:
            raise PlanningError("attempts_per_walk, max_steps, max_sweeps, dead_after and "
                                "dead_part_after must be >= 1")
        if segment_iterations < 1:
            raise PlanningError(f"segment_iterations must be >= 1, got {segment_iterations}")
        super().__init__(problem, options, progress)
        self.attempts_per_walk = int(attempts_per_walk)
        self.segment_iterations = int(segment_iterations)
        self.max_steps = int(max_steps)
        self.waypoints = WaypointSolver(self.motions, max_sweeps)
        self.dead_after = int(dead_after)
        self.dead_part_after = int(dead_part_after)
        self.enumerator: WalkEnumerator | None = None
        self._walks: Iterator[Walk] | None = None
        self.walk: Walk | None = None
        self.walks_tried = 0
        self._attempts = self._waypoint_failures = 0
        self._near_missed = False
        self._failures: dict[tuple[str, tuple[str, ...]], int] = {}
        self._leaf_solvers: dict[str, Solver] = {}

    # -- the goal --------------------------------------------------------------------------
    def _goal(self) -> tuple[np.ndarray | None, list, list[State]]:
        """``(q_goal, goal constraints, goal states)``: the configuration of the first goal
        node (the problem's first goal configuration, else the first drawn from a goal
        set), unless a goal set is a constraint goal: its constraints and states, the last
        waypoint then solved with the others."""
        from foliation.goals import ConstraintGoal

        pb, g = self.problem, self.graph
        if not pb.q_goals:
            for gs in pb.goal_sets:
                if isinstance(gs, ConstraintGoal) and gs.states:
                    return None, list(gs.constraints), list(gs.states)
        q = self.roadmap.configuration(self.goal_nodes[0])
        return q, [], [g.state_of(q)]

    def _required(self, q_goal: np.ndarray | None) -> list:
        """The leaf constraints whose value differs at the start and at the goal
        configuration (none known for a goal given as constraints)."""
        if q_goal is None:
            return []
        tol = self.motions.settings.solver_options.error_threshold
        out, seen = [], set()
        for t in self.graph.transitions:
            for c in _parametric(t):
                if c.name in seen:  # one constraint, whichever transition holds it
                    continue
                seen.add(c.name)
                if c.error(q_goal, c.rhs_from_configuration(self.problem.q_init)) > tol:
                    out.append(c)
        return out

    def _prepare(self) -> None:
        super()._prepare()
        self.enumerator = None
        self._walks = None
        self.walk = None
        self.walks_tried = 0
        self._attempts = self._waypoint_failures = 0
        self._failures = {}

    def _next_walk(self, rng: np.random.Generator) -> Walk | None:
        if self.enumerator is None:
            q_goal, _, states = self._goal()
            start = self.graph.state_of(self.problem.q_init)
            self.enumerator = WalkEnumerator(self.graph, start, states, self._required(q_goal),
                                             self.max_steps, rng)
            if self.enumerator.shortest() is None:
                raise PlanningError("no walk of the constraint graph reaches a goal state: the graph "
                                    "has no sequence of transitions from the initial state to a goal "
                                    "state that frees every constraint whose value differs there")
            self._walks = iter(self.enumerator)
        assert self._walks is not None
        self.walk = next(self._walks, None)
        self._attempts = self._waypoint_failures = 0
        self._near_missed = False
        if self.walk is not None:
            self.walks_tried += 1
            log.debug("walk %d: %s", self.walks_tried, self.walk)
        return self.walk

    def _step_of(self, walk: Walk, transition: int) -> int:
        """The index of the step of ``walk`` that transition ``transition`` belongs to."""
        k = 0
        for j, st in enumerate(walk.steps):
            k += len(st.transitions) if isinstance(st, Chain) else 1
            if transition < k:
                return j
        return len(walk.steps) - 1

    def _walk_failed(self, walk: Walk, res: WaypointResult) -> None:
        """Count a failure of the waypoint solve; a prefix or suffix of steps whose
        waypoints failed ``dead_after`` times is never tried again."""
        enum = self.enumerator
        assert enum is not None
        log.debug("waypoints failed: forward %s, backward %s of %d", res.forward_failure,
                  res.backward_failure, len(walk.transitions))
        self._waypoint_failures += 1
        names = tuple(c.name for c in walk.steps)
        n = len(walk.transitions)
        for index, memo, part in ((res.forward_failure, enum.dead_prefixes, "prefix"),
                                  (res.backward_failure, enum.dead_suffixes, "suffix")):
            if index is None:
                continue
            if part == "prefix":  # waypoint i: generated on t_i, checked with t_{i+1}'s pairs
                key = names[:self._step_of(walk, min(index, n - 1)) + 1]
            else:
                key = names[self._step_of(walk, index - 1):]
            count = self._failures[(part, key)] = self._failures.get((part, key), 0) + 1
            if count >= self.dead_part_after:
                memo.add(key)

    # -- one iteration: one attempt at the current walk --------------------------------------
    def iterate(self, rng: np.random.Generator) -> None:
        walk = self.walk
        if (walk is None or self._attempts >= self.attempts_per_walk
                or self._waypoint_failures >= self.dead_after
                or (self.enumerator is not None and self.enumerator.is_dead(walk))):
            walk = self._next_walk(rng)
            if walk is None:  # every walk tried: again from the shortest, new random starts
                self.enumerator = None
                self._failures = {}
                return
        self._attempts += 1
        ts = walk.transitions
        if not ts:
            return
        q_goal, goal_cons, _ = self._goal()
        res = self.waypoints.solve(ts, self.problem.q_init, q_goal, goal_cons, rng)
        if res.waypoints is None:
            if res.unsolved is not None and res.unsolved <= NEAR_MISS and not self._near_missed:
                self._near_missed = True  # one more attempt at a walk that nearly converged
                return
            self._walk_failed(walk, res)
            return
        qs = res.waypoints
        paths = self._motions(ts, qs, rng)
        if paths is None:
            return
        rm = self.roadmap
        nodes = [self.init_node]
        for t, q in zip(ts[:-1], qs[1:-1], strict=True):
            nodes.append(rm.add_node(q, tag=t.target.name))
        if q_goal is not None:  # the goal node's own configuration (_goal)
            nodes.append(self.goal_nodes[0])
        else:
            nodes.append(rm.add_node(qs[-1], tag=ts[-1].target.name))
            self.goal_nodes.append(nodes[-1])
        for t, p, a, b in zip(ts, paths, nodes[:-1], nodes[1:], strict=True):
            rm.add_edge(a, b, p, t.name)
            self.stats[t.name].success += 1

    def _motions(self, ts: Sequence[Transition], qs: Sequence[np.ndarray], rng: np.random.Generator):
        """A valid path of each transition between its waypoints, or None: the direct
        paths first (cheap), then an RRT on the leaf of each of the others."""
        paths: list = [None] * len(ts)
        for i, t in enumerate(ts):
            self.stats[t.name].chosen += 1
            paths[i] = self.motions.valid_path_between(t, qs[i], qs[i + 1])
        for i, t in enumerate(ts):
            if paths[i] is None:
                paths[i] = self._leaf_rrt(t, qs[i], qs[i + 1], rng)
                if paths[i] is None:
                    self.stats[t.name].collision += 1
                    return None
        return paths

    def _leaf_rrt(self, t: Transition, q0: np.ndarray, q1: np.ndarray, rng: np.random.Generator):
        """A path of ``t`` from ``q0`` to exactly ``q1`` on their leaf, by a
        bidirectional RRT of at most ``segment_iterations`` iterations, or None."""
        from foliation.planners.constrained import ConstrainedPlanningProblem
        from foliation.planners.result import Status
        from foliation.planners.rrt import BiRRT

        m = self.motions.motion(t)
        path_solver = m.solver
        assert path_solver is not None  # a transition's motion is constrained
        solver = self._leaf_solvers.get(t.name)
        if solver is None:
            solver = Solver(self.problem.space, path_solver.constraints, explicit=path_solver.explicit,
                            options=path_solver.options)
            self._leaf_solvers[t.name] = solver
        solver.set_rhs(path_solver.leaf(q0))
        settings = self.motions.settings
        projector = PROJECTORS[settings.projector](solver, settings.projector_step)
        pb = ConstrainedPlanningProblem(self.problem.robot, self.problem.space, m.checker, m.validator,
                                        q0, [q1], solver=solver, projector=projector, name=t.name)
        left = self.options.time_limit - self.budget.elapsed()
        if left <= 0:
            return None
        opts = PlannerOptions(time_limit=left, clock=self.options.clock,
                              max_iterations=self.segment_iterations,
                              max_extension=self.options.max_extension)
        try:
            res = BiRRT(pb, opts).solve(rng)
        except PlanningError:
            return None
        if res.status is not Status.SOLVED or res.path is None:
            return None
        path = res.path
        if self.problem.space.distance(path.end, q1) > 0.0:
            gap = StraightPath(self.problem.space, path.end, q1)
            if gap.length > 1e-3 or not m.validator.validate(gap).valid:
                return None
            path = PathVector(self.problem.space, [path, gap])
        return path
