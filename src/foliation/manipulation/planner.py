"""The Manipulation RRT (lecture, *Manipulation RRT*).

Each iteration:

1. shoot a random configuration ``q_rand``;
2. for each connected component and each state (waypoint states aside), take the node of
   that state nearest to ``q_rand`` (as HPP does), and the nearest node of any state when
   the component has nodes in waypoint states; select an outgoing
   transition of its state at random by weight, generate a target configuration
   (``q_rand`` projected onto the target state, on ``q_near``'s leaf), and extend along the
   transition: project the straight path ``q_near -> q_proj`` on the leaf and keep the
   largest prefix that projects continuously and is collision free; insert the new node
   and the edge. A chain (a transition through waypoint states) generates all its
   waypoints first, then extends leg after leg. When a chain chooses a new leaf (a grasp
   with a free rotation, a release), it takes that leaf, with probability
   ``leaf_sampling``, from a node of another connected component (HPP's level-set
   transitions): components can only be joined on a shared leaf, and leaves drawn at
   random never coincide. With probability ``local_targets``, a transition or chain that
   changes state generates its targets from ``q_near`` instead of ``q_rand``;
3. connect each new node to the other components: its few nearest nodes there, through any
   transition between their states whose leaf both share.

It stops when the initial configuration and a goal are in one component, and returns a
path vector whose segments carry their transition names.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from foliation.errors import PlanningError
from foliation.manipulation.graph import (
    Chain,
    ConstraintGraph,
    State,
    StateMembershipError,
    Transition,
)
from foliation.manipulation.motions import GraphMotions
from foliation.paths.path import PathVector
from foliation.planners.motion import straight_pieces
from foliation.planners.planner import MIN_EXTENSION, Planner
from foliation.planners.problem import Problem
from foliation.planners.result import PlannerOptions, PlanningResult, Progress
from foliation.planners.roadmap import Edge
from foliation.validation.result import FailureReason
from foliation.validation.validators import validate_configuration

__all__ = ["ManipulationProblem", "ManipulationRRT", "ManipulationResult", "TransitionStats",
           "SolutionSegment", "solution_segments"]

log = logging.getLogger(__name__)


class ManipulationProblem(Problem):
    """A manipulation planning query on a constraint graph.

    Args:
        graph: the constraint graph (its robot and space are the problem's).
        q_init: initial configuration (must belong to a state).
        q_goals: goal configurations.
        goal_state: alternatively (or in addition), a state every configuration of which
            is a goal: the planner generates goal configurations by projecting samples
            onto it (it becomes one of :attr:`goal_sets`).
        name: for reports.
        motions: the graph's motions, if already built (default: built here).
        goal_sets: goal sets (:class:`~foliation.goals.GoalSet`), sampled by the planner.

    Attributes:
        motions: the motions of the graph's transitions and the graph operations
            (:class:`~foliation.manipulation.motions.GraphMotions`), built once here.
    """

    planners = ("manipulation-rrt", "states-path-finder")
    graph: ConstraintGraph

    def __init__(self, graph: ConstraintGraph, q_init: np.ndarray, q_goals: Sequence[np.ndarray] = (),
                 goal_state: str | None = None, name: str = "problem", motions: GraphMotions | None = None,
                 goal_sets: Sequence = ()):
        self.graph = graph
        self.robot = graph.robot
        self.space = graph.space
        self.name = name
        self.q_init = self.space.check(q_init, "initial configuration")
        self.q_goals = [self.space.check(g, f"goal configuration {i}") for i, g in enumerate(q_goals)]
        self.goal_state = graph.state(goal_state) if goal_state is not None else None
        self.motions = motions if motions is not None else GraphMotions(graph)
        sets = list(goal_sets)
        if self.goal_state is not None:
            sets.append(self.state_goal(self.goal_state))
        self.goal_sets = tuple(sets)
        if not self.q_goals and not self.goal_sets:
            raise PlanningError("a manipulation problem needs goal configurations, a goal state or goal sets")

    def state_goal(self, state: State, constraints=(), randomized: np.ndarray | None = None,
                   name: str | None = None):
        """The goal set of the valid configurations of ``state`` that satisfy
        ``constraints`` (checked with :meth:`state_checker`); random starts draw
        every coordinate unless ``randomized`` says which."""
        from foliation.goals import ConstraintGoal

        space = self.space
        return ConstraintGoal(space, constraints, None, self.q_init,
                              np.ones(space.nq, dtype=bool) if randomized is None else randomized,
                              self.motions, [state], name=name or f"state {state.name!r}")

    def make_planner(self, name: str | None = None, options=None, progress=None, **settings):
        if self._planner_name(name) == "states-path-finder":
            from foliation.manipulation.states_path_finder import StatesPathFinder

            rrt_only = [k for k in ("leaf_sampling", "local_targets") if settings.get(k) is not None]
            if rrt_only:
                raise PlanningError(f"{rrt_only[0]} is a setting of the Manipulation RRT, not of "
                                    "states-path-finder")
            return StatesPathFinder(self, options, progress,
                                    **{k: v for k, v in settings.items() if v is not None
                                       and k not in ("leaf_sampling", "local_targets")})
        return ManipulationRRT(self, options, progress, **settings)

    def motion_of(self, transition: str | None):
        """The motion of a path segment's transition (a manipulation path names one)."""
        if not isinstance(transition, str):
            raise PlanningError(f"a manipulation path names the transition of each segment, "
                                f"got {transition!r}")
        return self.motions.motion(transition)

    def check_queries(self) -> None:
        """Raise :class:`~foliation.planners.problem.QueryError` if the start or a goal is
        in no state, out of bounds or in collision (every pair but those its state's
        constraints link rigidly: :meth:`state_checker`)."""
        def valid(what, q):
            try:
                s = self.graph.state_of(q)
            except StateMembershipError as exc:
                raise PlanningError(f"{what}: {exc}") from None
            solver = self.motions.state_solver(s)
            off = solver.unsatisfied(q)
            if off:  # within the membership tolerance, but no path reaches it exactly
                names = ", ".join(f"{n!r} (residual {r:.3g})" for n, r in off)
                raise PlanningError(
                    f"{what} is in state {s.name!r} only within the membership tolerance: {names} "
                    f"above the projection threshold {solver.options.error_threshold:g}; project it "
                    f"onto the state (project_initial / project_goals: {s.name})")
            f = validate_configuration(self.space, self.state_checker(s), q)
            if f is not None:
                raise PlanningError(f"{what} is invalid: {f.message}")
        self._check_query(valid)

    def state_checker(self, state: State):
        """The collision checker of configurations of ``state``
        (:meth:`GraphMotions.state_checker
        <foliation.manipulation.motions.GraphMotions.state_checker>`)."""
        return self.motions.state_checker(state)


@dataclass
class TransitionStats:
    """How often the planner tried a transition or chain in one run, and why it failed."""

    chosen: int = 0
    success: int = 0
    target_projection: int = 0
    path_projection: int = 0
    collision: int = 0
    leaf_sampled: int = 0
    """Chains: extensions whose new leaf was taken from another connected component."""
    colliding_pairs: dict[str, int] = field(default_factory=dict)
    """The pairs that stopped the ``collision`` failures (``first / second``), counted."""

    def add_collision(self, pair: str | None) -> None:
        """Count a collision failure, and its pair when known."""
        self.collision += 1
        if pair is not None:
            self.colliding_pairs[pair] = self.colliding_pairs.get(pair, 0) + 1

    def top_pairs(self, n: int = 3) -> list[tuple[str, int]]:
        """The ``n`` pairs that stopped most extensions, most first."""
        return sorted(self.colliding_pairs.items(), key=lambda x: (-x[1], x[0]))[:n]

    def as_dict(self) -> dict:
        out = {"chosen": self.chosen, "success": self.success, "leaf_sampled": self.leaf_sampled,
               "failures": {"target_projection": self.target_projection,
                            "path_projection": self.path_projection,
                            "collision": self.collision}}
        if self.colliding_pairs:
            out["colliding_pairs"] = dict(self.top_pairs(len(self.colliding_pairs)))
        return out


@dataclass(frozen=True)
class ManipulationResult(PlanningResult):
    """Outcome of a Manipulation RRT run: a :class:`PlanningResult` whose edges carry
    their transition names.

    Attributes:
        transition_stats: per transition and chain: chosen, successes, failures by
            reason (:meth:`TransitionStats.as_dict`).
    """

    transition_stats: dict = field(default_factory=dict)

    @property
    def details(self) -> dict:
        return {"transitions": self.transition_stats}

    @property
    def transitions(self) -> list[str | None]:
        """The transition of each edge of the solution."""
        return [e.label for e in self.edges] if self.edges else []


class ManipulationRRT(Planner):
    """Manipulation RRT on a constraint graph.

    Args:
        problem: the manipulation problem.
        options: budget (time, iterations) and ``connect_neighbours`` (nearest nodes of
            each other component tried when connecting; default 3 here if left at 1).
        progress: progress callback.
        leaf_sampling: probability, in [0, 1], that an extension along a chain that
            chooses a new leaf (a grasp with a free rotation, a release) takes that leaf
            from a random node of another connected component in the chain's target
            state (HPP's level-set transitions). Two components can only be joined
            through a shared leaf: an object released at the same place, a grasp made
            the same way; random leaves never coincide. The default is HPP's ratio
            (level-set transitions weigh 10, the others 1).
        local_targets: probability, in [0, 1], that an extension along a transition or
            chain that changes state generates its targets by Newton from the near node
            instead of from the random configuration: the configuration of the target
            state nearest the node on its leaf (the gripper lowered onto the ball from
            just above it, not from an arbitrary posture), reached by a short path that
            is cheap to validate and seldom collides. Targets from the random
            configuration explore; local ones join states where the tree already is.
            Loops are not concerned (their target is on the node's own leaf).

    Attributes:
        stats: per transition and chain name, the :class:`TransitionStats` of the run.
    """

    name = "manipulation-rrt"
    problem: ManipulationProblem

    def __init__(self, problem: ManipulationProblem, options: PlannerOptions | None = None,
                 progress: Callable[[Progress], None] | None = None, leaf_sampling: float = 0.9,
                 local_targets: float = 0.5):
        for name, p in (("leaf_sampling", leaf_sampling), ("local_targets", local_targets)):
            if not 0.0 <= p <= 1.0:
                raise PlanningError(f"{name} must be in [0, 1], got {p}")
        super().__init__(problem, options, progress)
        self.leaf_sampling = float(leaf_sampling)
        self.local_targets = float(local_targets)
        self.graph = problem.graph
        self.motions = problem.motions
        self.k_connect = max(self.options.connect_neighbours, 3)
        self._leaf_keys: dict[tuple[str, int], tuple] = {}
        self.stats: dict[str, TransitionStats] = {}

    # -- the loop's hooks -----------------------------------------------------------------
    def _prepare(self) -> None:
        g = self.graph
        self.stats = {t.name: TransitionStats() for t in list(g.transitions) + list(g.chains)}

    def _collision_calls(self) -> int:
        return self.motions.collision_calls()

    def _add_query(self, q: np.ndarray) -> int:
        return self._add(q)

    def _solution_path(self, goal: int, edges) -> PathVector:
        return PathVector(self.problem.space, [e.path for e in edges])

    def _result(self, status, path, edges, stats, goal) -> ManipulationResult:
        tstats = {name: s.as_dict() for name, s in self.stats.items()}
        return ManipulationResult(status, path, edges, self.roadmap, stats, goal, tstats)

    def _add(self, q: np.ndarray, state: State | None = None) -> int:
        return self.roadmap.add_node(q, tag=(state or self.graph.state_of(q)).name)

    def _node_state(self, node: int) -> State:
        """The state of a roadmap node."""
        name = self.roadmap.tag(node)
        assert isinstance(name, str)  # every node is tagged with its state's name (_add)
        return self.graph.state(name)

    def iterate(self, rng: np.random.Generator) -> None:
        """One iteration: extend every component towards a random configuration, then
        connect the new nodes to the other components."""
        pb, g, rm = self.problem, self.graph, self.roadmap
        q_rand = pb.space.random(rng)
        new_nodes = []
        for cc in rm.components():
            tags = rm.tags_in_component(cc[0])
            nears = []
            for s in g.states:
                if s.waypoint or s.name not in tags:
                    continue
                nears.append(rm.nearest(q_rand, component=cc[0], tag=s.name)[0])
            if any(g.state(t).waypoint for t in tags):
                # one more from the nearest node whatever its state, so that chains
                # interrupted in a waypoint state go on
                nearest = rm.nearest(q_rand, component=cc[0])[0]
                if nearest not in nears:
                    nears.append(nearest)
            for near in nears:
                new = self.extend(near, q_rand, rng)
                if new is not None:
                    new_nodes.append(new)
        for n in new_nodes:
            self.connect(n)

    def select_transition(self, state: State, rng: np.random.Generator) -> Transition | Chain | None:
        """A transition or chain selectable from ``state``, drawn by weight (``None`` if none)."""
        out = [t for t in self.graph.selectable(state) if t.weight > 0]
        if not out:
            return None
        w = np.array([t.weight for t in out])
        return out[int(rng.choice(len(out), p=w / w.sum()))]

    def extend(self, near: int, q_rand: np.ndarray, rng: np.random.Generator) -> int | None:
        """Extend node ``near`` towards ``q_rand`` along a transition (or a chain, one
        sub-transition after the other); the last new node or None."""
        m, rm = self.motions, self.roadmap
        choice = self.select_transition(self._node_state(near), rng)
        if choice is None:
            return None
        stats = self.stats[choice.name]
        stats.chosen += 1
        steps = choice.transitions if isinstance(choice, Chain) else (choice,)
        if (self.local_targets > 0 and choice.source is not choice.target
                and rng.random() < self.local_targets):
            q_rand = rm.configuration(near)
        targets: list[np.ndarray] | None = None
        if isinstance(choice, Chain):
            # every waypoint first (cheap), then the legs (paths, collisions)
            if self.leaf_sampling > 0 and rng.random() < self.leaf_sampling:
                leaf_targets = self._leaf_targets(near, choice, q_rand, rng)
                if leaf_targets is False:
                    return None
                targets = leaf_targets
            if targets is None:
                targets = m.chain_targets(choice, rm.configuration(near), q_rand)
                if targets is None:
                    stats.target_projection += 1
                    return None
        node, last = near, None
        for k, t in enumerate(steps):
            if isinstance(choice, Chain):
                self.stats[t.name].chosen += 1
            # each leg goes to its waypoint (re-projected on the leaf of the node reached,
            # which is the waypoint up to the path projector's tolerance); a node of a
            # waypoint state goes on along one sub-transition
            guess = targets[k] if targets is not None else q_rand
            new, complete = self._extend_one(node, t, guess)
            if new is None:
                break
            last = node = new
            if not complete:
                break
            if k == len(steps) - 1 and isinstance(choice, Chain):
                stats.success += 1
        return last

    def _leaf_targets(self, near: int, chain: Chain, q_rand: np.ndarray,
                      rng: np.random.Generator) -> list[np.ndarray] | Literal[False] | None:
        """Targets of the legs of ``chain`` from node ``near`` that end on the leaf of a
        random node of another connected component in the chain's target state (the
        grasp made, or the object released, as there), or None if the chain chooses no
        leaf or there is no such node (the extension then proceeds as usual), False if
        the waypoints could not be generated (a failed extension)."""
        m, rm = self.motions, self.roadmap
        cons = m.chain_new_leaf(chain)
        if not cons:
            return None
        cands = rm.nodes_with_tag(chain.target.name, exclude=near)
        if not cands:
            return None
        # a leaf, uniformly among those of the candidates (many nodes share a leaf: a
        # component grows along it), then one of its nodes (HPP's leaf histograms)
        bins: dict[tuple, list[int]] = {}
        for n in cands:
            key = self._leaf_keys.get((chain.name, n))
            if key is None:
                key = self._leaf_keys[(chain.name, n)] = m.leaf_key(cons, rm.configuration(n))
            bins.setdefault(key, []).append(n)
        self.stats[chain.name].leaf_sampled += 1
        nodes = list(bins.values())[int(rng.integers(len(bins)))]
        q_leaf = rm.configuration(nodes[int(rng.integers(len(nodes)))])
        targets = m.chain_targets(chain, rm.configuration(near), q_rand, q_leaf)
        if targets is None:
            self.stats[chain.name].target_projection += 1
            return False
        return targets

    def _extend_one(self, near: int, t: Transition, q_rand: np.ndarray) -> tuple[int | None, bool]:
        m, rm = self.motions.motion(t), self.roadmap
        stats = self.stats[t.name]
        q_near = rm.configuration(near)
        target = m.generate_target(q_near, q_rand)
        if not target.success:
            stats.target_projection += 1
            return None, False
        res = m.direct_path(q_near, target.q)
        if res.failure is not None:
            if res.failure.reason is FailureReason.PROJECTION:
                stats.path_projection += 1
            else:
                c = res.failure.collision
                stats.add_collision(str(c.pair) if c is not None else None)
        else:
            stats.success += 1
        if res.prefix.length <= MIN_EXTENSION:
            return None, False
        if res.valid:
            state = t.target
        elif t.containing.waypoint:
            state = t.containing
        else:
            state = None
        try:
            state = state or self.graph.state_of(res.prefix.end)
        except StateMembershipError:
            log.debug("extension along %s ended in no state; dropped", t.name)
            return None, False
        label = t.name
        if not res.valid:  # a prefix: label it with the transition it traversed
            traversed = self.motions.traversed_transition(t, self._node_state(near), state)
            if traversed is not None:
                label = traversed.name
        return self._add_prefix(near, res.prefix, label, state.name), res.valid

    def connect(self, node: int) -> None:
        """Try to join ``node`` to the nearest nodes of every other component."""
        rm = self.roadmap
        q = rm.configuration(node)
        for cc in rm.components():
            if rm.connected(cc[0], node):
                continue
            for other in rm.nearest(q, component=cc[0], k=self.k_connect):
                if self._connect(node, other):
                    break

    def _connect(self, a: int, b: int) -> bool:
        """Add an edge a -> b through a transition whose leaf both share, or a chain of
        edges through waypoint configurations, if valid."""
        g, m, rm = self.graph, self.motions, self.roadmap
        qa, qb = rm.configuration(a), rm.configuration(b)
        sa, sb = self._node_state(a), self._node_state(b)
        for src, dst, qs, qd, forward in ((sa, sb, qa, qb, True), (sb, sa, qb, qa, False)):
            for t in g.transitions_between(src, dst):
                if not m.same_leaf(t, qs, qd):
                    continue
                path = self._leg(t, qs, qd)
                if path is not None:
                    if forward:
                        rm.add_edge(a, b, path, t.name)
                    else:
                        rm.add_edge(b, a, path, t.name)
                    return True
            for c in g.chains_between(src, dst):
                ws = m.chain_waypoints(c, qs, qd)
                if ws is None:
                    continue
                paths, ends = [], []
                w = ws[0]
                for t, target in zip(c.transitions, ws[1:], strict=True):
                    path = self._leg(t, w, target)
                    if path is None:
                        break
                    paths.append(path)
                    w = path.end
                    ends.append(w)
                else:
                    self.stats[c.name].success += 1
                    nodes = [a if forward else b]
                    for t, q in zip(c.transitions[:-1], ends[:-1], strict=True):
                        nodes.append(rm.add_node(q, tag=t.target.name))
                    nodes.append(b if forward else a)
                    for t, p, n0, n1 in zip(c.transitions, paths, nodes[:-1], nodes[1:], strict=True):
                        rm.add_edge(n0, n1, p, t.name)
                    return True
        return False

    def _leg(self, t: Transition, q0: np.ndarray, q1: np.ndarray):
        return self.motions.valid_path_between(t, q0, q1)


@dataclass(frozen=True)
class SolutionSegment:
    """One roadmap edge of a solution, as certified straight pieces.

    Attributes:
        path: straight pieces through the projected configurations (a ``PathVector``).
        transition: transition name.
        state: containing state of the transition.
        reversed: whether the edge is travelled backwards (its leaf is the same).
        partial: whether the segment is a prefix of an extension along a transition
            between two states that stopped before the target state (labelled with the
            transition tried only when the graph has no transition with the same
            constraints between the states it joins).
    """

    path: PathVector
    transition: str | None
    state: str | None
    reversed: bool
    partial: bool = False

    def as_label(self) -> dict:
        """The segment's labels as in a path file (``partial`` only when true)."""
        out = {"transition": self.transition, "state": self.state, "reversed": self.reversed}
        if self.partial:
            out["partial"] = True
        return out


def _orientation(graph: ConstraintGraph, t: Transition, q0: np.ndarray, q1: np.ndarray) -> tuple[bool, bool]:
    """``(reversed, partial)`` of a path of ``t`` from ``q0`` to ``q1``.

    States overlap (a ball grasped on the ground also satisfies the placement), so the
    orientation is the one that the ends' memberships support most: forward counts
    ``q0`` in the source and ``q1`` in the target, backward the converse; a tie is
    forward. A path of a transition between two states is partial when the end it goes
    to is not in the state it should reach.
    """
    if t.source is t.target:
        return False, False
    def inside(q, st):
        return graph.in_state(q, st)
    fwd = inside(q0, t.source) + inside(q1, t.target)
    bwd = inside(q0, t.target) + inside(q1, t.source)
    rev = bwd > fwd
    partial = not (inside(q0, t.target) if rev else inside(q1, t.target))
    return rev, partial


def solution_segments(motions: GraphMotions, result: ManipulationResult,
                      knot_step: float = 0.01, edges: list[Edge] | None = None) -> list[SolutionSegment]:
    """The solution of a run as straight pieces between projected configurations.

    Each edge's constrained path is re-projected every ``knot_step`` of parameter and the
    straight pieces between those configurations are validated again with the
    transition's collision semantics; if that fails, the edge's own (coarser, already
    validated) interpolation points are kept. The straight pieces are what is certified
    collision free; they satisfy the path constraints at their ends and, in between, up
    to a second-order error in ``knot_step``. ``edges`` replaces the result's edges (for
    an optimized path).
    """
    graph = motions.graph
    out = []
    for e in (edges if edges is not None else result.edges) or []:
        t = graph.transition(e.label) if e.label else None
        pieces = e.path.paths if isinstance(e.path, PathVector) else [e.path]
        pieces = [p for p in pieces if p.length > 0] or pieces[:1]
        path = straight_pieces(motions.space, motions.motion(t).validator if t else None, pieces, knot_step)
        rev, partial = _orientation(graph, t, e.path.initial, e.path.end) if t else (False, False)
        out.append(SolutionSegment(path, e.label, t.containing.name if t else None, rev, partial))
    return out
