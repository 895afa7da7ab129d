"""The motions along a constraint graph's transitions, and the graph operations of the
course (lecture, *Constraint graph*, *Manipulation RRT*).

:class:`GraphMotions` builds, once, for each transition of a :class:`ConstraintGraph
<foliation.manipulation.graph.ConstraintGraph>`, its :class:`~foliation.planners.motion.Motion`
(HPP's Edge: the path solver, the target solver, the path projector, the collision
checker with the transition's collision semantics, the path validator) and the solvers of
the states and chains. Its operations are public, for solving by hand as in the course:
:meth:`GraphMotions.project_onto_state`, :meth:`~GraphMotions.generate_target`,
:meth:`~GraphMotions.validate_transition_path`, :meth:`~GraphMotions.chain_targets`.

* **Path constraints** of a transition: the graph-wide constraints, the containing
  state's and its own, the own right-hand sides frozen at the path's start (one leaf).
* **Target constraints**: the target state's, the containing state's, and the own with
  the right-hand side of ``q_near``.
* **Collision semantics**: along a transition, bodies rigidly linked by its path
  constraints (a full relative pose, 6 rows, between the joints carrying them, possibly
  split over several constraints such as placement and its complement) are not checked
  against each other: a held ball against the gripper holding it, a resting ball against
  the world. Every other pair is.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from foliation.collision.checker import CollisionChecker
from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.functions import RelativeTransformation, carrying_joints
from foliation.constraints.implicit import ImplicitConstraint
from foliation.errors import UnknownNameError
from foliation.manipulation.graph import (
    PROJECTORS,
    Chain,
    ConstraintGraph,
    GraphError,
    State,
    Transition,
)
from foliation.paths.path import Path, StraightPath
from foliation.paths.projectors import PathProjectionResult
from foliation.planners.motion import DirectPathResult, Motion
from foliation.solver.newton import ProjectionResult, RightHandSide, Solver, SolverOptions

__all__ = ["GraphMotions"]

Constraint = ImplicitConstraint | ExplicitPose


def _split(constraints: Sequence[Constraint]):
    imp = [c for c in constraints if isinstance(c, ImplicitConstraint)]
    exp = [c for c in constraints if isinstance(c, ExplicitPose)]
    return imp, exp


class GraphMotions:
    """The motions of a constraint graph's transitions (see the module docstring).

    Args:
        graph: the constraint graph, complete (states, transitions and chains added);
            its :attr:`~ConstraintGraph.motion_settings` say how the motions are built.

    Each solver, motion and checker is built once, on first use. Not thread-safe
    (solvers and checkers are shared).
    """

    def __init__(self, graph: ConstraintGraph):
        self.graph = graph
        self.robot = graph.robot
        self.space = graph.space
        self.settings = graph.motion_settings
        self._motions: dict[str, Motion] = {}
        self._state_solvers: dict[str, Solver] = {}
        self._query_checkers: dict[str, CollisionChecker] = {}
        self._chain_solvers: dict[tuple[str, int], tuple[Solver, np.ndarray]] = {}
        self._chain_inv: dict[str, list[ImplicitConstraint]] = {}
        self._chain_new_leaf: dict[str, list[ImplicitConstraint]] = {}
        self._keys: dict[str, tuple] = {}
        self._build()

    # -- solvers -------------------------------------------------------------------------
    def _solver(self, constraints: Sequence[Constraint], merge: bool = False,
                mergeable: Sequence[Constraint] | None = None, options: SolverOptions | None = None
                ) -> Solver:
        """A solver of ``constraints``; with ``merge``, object poses fixed by several of
        them are made explicit (:meth:`_merge_world_poses`), only from the constraints
        in ``mergeable`` if given (those satisfied where the right-hand side is read)."""
        seen, uniq = set(), []
        for c in constraints:
            if id(c) not in seen:
                seen.add(id(c))
                uniq.append(c)
        if merge:
            uniq = self._merge_world_poses(
                uniq, None if mergeable is None else {id(c) for c in mergeable})
        imp, exp = _split(uniq)
        return Solver(self.space, imp, explicit=exp, options=options or self.settings.solver_options)

    def solver_of(self, constraints: Sequence[Constraint], mergeable: Sequence[Constraint],
                  options: SolverOptions | None = None) -> Solver:
        """A solver of ``constraints`` (duplicates dropped) in which the object poses that
        constraints of ``mergeable`` fix entirely (a placement and its complement) are
        explicit, their pose read where the right-hand side is read: the constraints of
        ``mergeable`` must hold there. Built anew at each call, with ``options`` (default:
        the graph's solver options)."""
        return self._solver(constraints, merge=True, mergeable=mergeable, options=options)

    def _merge_world_poses(self, constraints: list[Constraint], allowed: set[int] | None = None
                           ) -> list[Constraint]:
        """Replace implicit constraints that together fix an object's whole pose relative
        to one frame (placement and its complement, rows z, rx, ry and x, y, rz; a grasp
        with a free rotation and its complement) by one explicit constraint whose pose is
        parameterizable. On a leaf that pose is constant, so the object's configuration is
        computed instead of iterated. Only for equality rows, frames on an object's
        free-flyer root body, when no explicit constraint already sets that object, and
        from constraints that hold at the configuration the right-hand side is read from
        (``allowed``: their ids; None: all, as for path solvers, whose leaf is set from
        the path's start; a target solver reads it from ``q_near``, which satisfies the
        containing state's and the transition's constraints, not the target state's)."""
        model = self.space.model
        groups: dict[tuple[int, int | None], list[ImplicitConstraint]] = {}
        explicit_out = {c.joint.id for c in constraints if isinstance(c, ExplicitPose)}
        roots = {j.id: j for j in self.space.joints
                 if j.is_root_freeflyer}
        for c in constraints:
            if not (isinstance(c, ImplicitConstraint) and isinstance(c.function, RelativeTransformation)):
                continue
            if allowed is not None and id(c) not in allowed:
                continue
            f = c.function
            if f.frame2_id is None or c.has_inequality:
                continue
            jid = int(model.frames[f.frame2_id].parentJoint)
            if jid not in roots or jid in explicit_out:
                continue
            if f.frame1_id is not None and jid in carrying_joints(model, [f.frame1_id]):
                continue
            groups.setdefault((jid, f.frame1_id), []).append(c)
        out = list(constraints)
        merged_joints = set()
        for (jid, f1), cs in groups.items():
            if jid in merged_joints:
                continue
            mask = np.zeros(6, dtype=bool)
            for c in cs:
                fn = c.function
                assert isinstance(fn, RelativeTransformation)  # only those are grouped
                mask |= fn.mask
            if not mask.all():
                continue
            frame = None if f1 is None else model.frames[f1].name
            merged = ExplicitPose(self.space, model.names[jid], frame, None, constant_rhs=False,
                                  name=" + ".join(c.name for c in cs))
            out = [c for c in out if all(c is not x for x in cs)] + [merged]
            merged_joints.add(jid)
        return out

    def _build(self) -> None:
        """Check the graph. Solvers, motions and checkers are built on first use
        (:meth:`motion`, :meth:`state_solver`): a generated graph can have thousands of
        transitions, of which a run uses a part. Transitions whose paths are checked
        alike (the same active pairs and security margins) share one collision checker
        and path validator."""
        if not self.graph.states:
            raise GraphError("the constraint graph has no state")
        self._transitions = {t.name: t for t in self.graph.transitions}
        self._states = {s.name: s for s in self.graph.states}
        self._checkers: dict[tuple, tuple[CollisionChecker, object]] = {}

    def _checker_and_validator(self, active: np.ndarray, margins: np.ndarray | None):
        """The collision checker and path validator of paths checked with these active
        pairs and security margins (one per distinct pair)."""
        key = (active.tobytes(), None if margins is None else np.asarray(margins, dtype=float).tobytes())
        entry = self._checkers.get(key)
        if entry is None:
            checker = CollisionChecker(self.robot, active, margins=margins)
            entry = self._checkers[key] = (checker, self.settings.validation.validator(
                self.robot, self.space, checker))
        return entry

    def collision_calls(self) -> int:
        """Collision calls made so far by the checkers of the transitions' paths (those
        built; each shared checker counted once)."""
        return sum(c.calls for c, _ in self._checkers.values())

    def _build_motion(self, t: Transition) -> Motion:
        g = list(self.graph.global_constraints)
        path_c = g + list(t.containing.constraints) + list(t.constraints)
        target_c = g + list(t.target.constraints) + list(t.containing.constraints) + list(t.constraints)
        path = self._solver(path_c, merge=True)
        target = self._solver(target_c, merge=True,
                              mergeable=g + list(t.containing.constraints) + list(t.constraints))
        checker, validator = self._checker_and_validator(self._active_pairs(path_c), t.margins)
        proj_cls = PROJECTORS[self.settings.projector]
        return Motion(self.space, checker, validator, solver=path, target_solver=target,
                      projector=proj_cls(path, self.settings.projector_step), name=t.name)

    def _active_pairs(self, constraints: Sequence[Constraint]) -> np.ndarray:
        """Pairs to check along paths with these constraints: all but rigidly linked ones."""
        model = self.robot.model
        masks: dict[tuple[int, int], np.ndarray] = {}

        def joint_of_frame(fid):
            return 0 if fid is None else int(model.frames[fid].parentJoint)

        for c in constraints:
            if isinstance(c, ExplicitPose):
                key = tuple(sorted((c.joint.id, joint_of_frame(c.frame_id))))
                masks[key] = np.ones(6, dtype=bool)
            elif isinstance(c, ImplicitConstraint) and isinstance(c.function, RelativeTransformation):
                f = c.function
                if c.has_inequality:
                    continue
                key = tuple(sorted((joint_of_frame(f.frame1_id), joint_of_frame(f.frame2_id))))
                masks[key] = masks.get(key, np.zeros(6, dtype=bool)) | f.mask
        linked = {k for k, m in masks.items() if m.all() and k[0] != k[1]}
        active = np.ones(len(self.robot.collision_pairs), dtype=bool)
        if not linked:
            return active
        for i, p in enumerate(self.robot.collision_pairs):
            if tuple(sorted((p.first_joint, p.second_joint))) in linked:
                active[i] = False
        return active

    def motion(self, transition: Transition | str) -> Motion:
        """The motion along a transition: its solvers, projector, checker and validator."""
        name = transition.name if isinstance(transition, Transition) else transition
        m = self._motions.get(name)
        if m is None:
            t = self._transitions.get(name)
            if t is None:
                raise UnknownNameError("transition", name, self._transitions)
            m = self._motions[name] = self._build_motion(t)
        return m

    def state_solver(self, state: State | str) -> Solver:
        """The solver of a state's constraints."""
        name = state.name if isinstance(state, State) else state
        solver = self._state_solvers.get(name)
        if solver is None:
            st = self._states.get(name)
            if st is None:
                raise UnknownNameError("state", name, self._states)
            solver = self._state_solvers[name] = self._solver(list(self.graph.global_constraints)
                                                              + list(st.constraints))
        return solver

    def path_solver(self, transition: Transition | str) -> Solver:
        """The solver of a transition's path constraints."""
        solver = self.motion(transition).solver
        assert solver is not None  # the motion of a transition is constrained (_build)
        return solver

    def target_solver(self, transition: Transition | str) -> Solver:
        """The solver of a transition's targets."""
        solver = self.motion(transition).target_solver
        assert solver is not None  # the motion of a transition is constrained (_build)
        return solver

    def collision_checker(self, transition: Transition | str) -> CollisionChecker:
        """The collision checker of a transition (its collision semantics)."""
        return self.motion(transition).checker

    def state_checker(self, state: State | str) -> CollisionChecker:
        """The collision checker of a configuration of ``state``: every pair but those
        the state's own constraints link rigidly (a gripper and the object it holds).

        Stricter than the checkers of the state's loops: along a loop, a resting object
        and the world are rigidly linked too (the placement's complement keeps the
        object still), so their pairs keep along the path the status they have where it
        starts and are not checked; a query configuration is where that status is
        established."""
        st = self.graph.state(state) if isinstance(state, str) else state
        checker = self._query_checkers.get(st.name)
        if checker is None:
            checker = CollisionChecker(self.robot, self._active_pairs(list(self.graph.global_constraints)
                                                                      + list(st.constraints)),
                                       margins=st.margins)
            self._query_checkers[st.name] = checker
        return checker

    # -- operations -----------------------------------------------------------------------
    def project_onto_state(self, q: np.ndarray, state: State | str) -> ProjectionResult:
        """Project ``q`` onto a state's constraints (Newton from ``q``)."""
        st = self.graph.state(state) if isinstance(state, str) else state
        return self.state_solver(st).solve(q)

    def leaf_rhs(self, transition: Transition | str, q: np.ndarray) -> np.ndarray:
        """Right-hand side of the transition's path constraints through ``q`` (its leaf)."""
        return self.path_solver(transition).rhs_from_configuration(q)

    def generate_target(self, transition: Transition | str, q_near: np.ndarray,
                        q_rand: np.ndarray) -> ProjectionResult:
        """A configuration of the transition's target state on ``q_near``'s leaf, near
        ``q_rand`` (Newton from ``q_rand``)."""
        return self.motion(transition).generate_target(q_near, q_rand)

    def same_leaf(self, transition: Transition | str, q0: np.ndarray, q1: np.ndarray,
                  tol: float | None = None) -> bool:
        """Whether ``q0`` and ``q1`` lie on the same leaf of the transition: both satisfy
        its path constraints with the right-hand side through ``q0``."""
        return self.motion(transition).same_leaf(q0, q1, tol)

    def transition_path(self, transition: Transition | str, q0: np.ndarray, q1: np.ndarray
                        ) -> PathProjectionResult:
        """Project the straight path ``q0 -> q1`` onto the transition's leaf through ``q0``.

        The result carries the continuous prefix (a :class:`ConstrainedPath` with checked
        knots) and whether it is complete.
        """
        m = self.motion(transition)
        return m.project(StraightPath(self.space, q0, q1), m.leaf(q0))

    def validate_transition_path(self, transition: Transition | str, q0: np.ndarray,
                                 q1: np.ndarray) -> DirectPathResult:
        """Project, then check collisions with the transition's collision semantics
        (:meth:`Motion.direct_path <foliation.planners.motion.Motion.direct_path>`): the
        projected path, its valid prefix (the part that projects continuously and is
        collision free) and the first failure."""
        return self.motion(transition).direct_path(q0, q1)

    def chain_waypoints(self, chain: Chain | str, q0: np.ndarray, q1: np.ndarray
                        ) -> list[np.ndarray] | None:
        """Waypoint configurations of a chain from ``q0`` to ``q1``, or None.

        Waypoint ``i`` is generated like a target of sub-transition ``i`` from waypoint
        ``i - 1`` (Newton from waypoint ``i - 1``, then from ``q1``), and also on the
        leaves through ``q1`` of the own (parameterizable) constraints of the
        sub-transitions after it: these hold along the rest of the chain, so the chain can
        end exactly at ``q1`` (the released object where ``q1`` has it). The last
        sub-transition must then share its leaf with ``q1``.
        """
        c = self.graph.chain(chain) if isinstance(chain, str) else chain
        subs = c.transitions
        tol = self.settings.solver_options.error_threshold
        for con in self._chain_invariants(c):
            # kept by every sub-transition: no waypoint can change it (cheap rejection)
            if con.error(q1, con.rhs_from_configuration(q0)) > tol:
                return None
        ws = [np.array(q0, dtype=float)]
        for i in range(len(subs) - 1):
            q = self._chain_waypoint(c, i, ws[-1], q1, q1)
            if q is None:
                return None
            ws.append(q)
        if not self.same_leaf(subs[-1], ws[-1], q1):
            return None
        ws.append(np.array(q1, dtype=float))
        return ws

    def chain_new_leaf(self, chain: Chain | str) -> list[ImplicitConstraint]:
        """The constraints whose right-hand side travelling along the chain sets, and
        that its first sub-transition leaves free (a new grasp's complement, a released
        object's placement complement): the leaf reached is chosen by the chain's
        waypoints (see :meth:`chain_targets`). Empty if none."""
        c = self.graph.chain(chain) if isinstance(chain, str) else chain
        cache = self._chain_new_leaf
        if c.name not in cache:
            out: list[ImplicitConstraint] = []
            for i in range(len(c.transitions) - 1):
                solver, rows = self.chain_solver(c, i)
                for k, con in enumerate(solver.constraints):
                    if rows[solver.rows(k)].any() and all(con is not x for x in out):
                        out.append(con)
            cache[c.name] = out
        return cache[c.name]

    def leaf_key(self, constraints: Sequence[ImplicitConstraint], q: np.ndarray,
                 decimals: int = 3) -> tuple:
        """The right-hand sides of ``constraints`` through ``q``, rounded: configurations
        with the same key lie on the same leaf of these constraints (up to rounding)."""
        return tuple(np.round(np.concatenate([c.rhs_from_configuration(q) for c in constraints]),
                              decimals).tolist()) if constraints else ()

    def chain_targets(self, chain: Chain | str, q0: np.ndarray, q_guess: np.ndarray,
                      q_leaf: np.ndarray | None = None) -> list[np.ndarray] | None:
        """Targets of the sub-transitions of a chain from ``q0``: one configuration per
        sub-transition, the one it goes to (its waypoint, the last in the chain's target
        state), or None if one cannot be generated.

        Without ``q_leaf``, target ``i`` is generated like :meth:`generate_target` of
        sub-transition ``i`` from target ``i - 1`` (``q0`` for the first), Newton from
        ``q_guess`` for the first and the last, from target ``i - 1`` for the others
        (a small move: approach, grasp, lift). All are generated before any path is
        built, so that a chain that cannot be completed costs projections only.

        With ``q_leaf``, the chain ends on the leaf of ``q_leaf`` (a configuration of
        another connected component): waypoint ``i`` is generated like in
        :meth:`chain_waypoints`, the right-hand sides that the chain sets (the
        parameterizable constraints of the sub-transitions after waypoint ``i`` that
        earlier ones do not keep: a new grasp's complement, a released object's
        placement complement) taken from ``q_leaf``; Newton starts from the previous
        waypoint, then from ``q_guess``. Waypoints out of bounds or in collision (with
        the semantics of the sub-transition that reaches them) are then rejected at
        once: the leaf of ``q_leaf`` may be occupied here (the place of an object that
        another component has elsewhere). The last target is generated like
        :meth:`generate_target`, from ``q_guess``, else from the last waypoint.
        """
        from foliation.validation.validators import validate_configuration
        c = self.graph.chain(chain) if isinstance(chain, str) else chain
        subs = c.transitions
        ws = [np.array(q0, dtype=float)]
        for i in range(len(subs) - 1):
            q: np.ndarray | None
            if q_leaf is None:
                res = self.generate_target(subs[i], ws[-1], q_guess if i == 0 else ws[-1])
                if not res.success:
                    return None
                q = res.q
            else:
                q = self._chain_waypoint(c, i, ws[-1], q_leaf, q_guess)
                if q is None or validate_configuration(self.space, self.motion(subs[i]).checker,
                                                       q) is not None:
                    return None
            ws.append(q)
        last = self.generate_target(subs[-1], ws[-1], q_guess)
        if not last.success and len(subs) > 1:
            last = self.generate_target(subs[-1], ws[-1], ws[-1])
        if not last.success:
            return None
        ws.append(last.q)
        return ws[1:]

    def _chain_waypoint(self, c: Chain, i: int, q_from: np.ndarray, q_leaf: np.ndarray,
                        q_retry: np.ndarray) -> np.ndarray | None:
        """Waypoint ``i`` of chain ``c`` after ``q_from``: the leg's constraints with the
        right-hand side of ``q_from``, except the rows that take ``q_leaf``'s (the leaf the
        chain moves to); Newton from ``q_from``, then from ``q_retry``; None on failure."""
        solver, extra_rows = self.chain_solver(c, i)
        rhs = solver.leaf(q_from)
        if extra_rows.any():
            rows = extra_rows[:solver.m]  # implicit constraints only
            imp = rhs.implicit.copy()
            imp[rows] = solver.leaf(q_leaf).implicit[rows]
            rhs = RightHandSide(imp, rhs.explicit)
        res = solver.solve(q_from, rhs)
        if not res.success:
            res = solver.solve(q_retry, rhs)
        return res.q if res.success else None

    def _chain_invariants(self, chain: Chain) -> list[ImplicitConstraint]:
        """The parameterizable constraints that every sub-transition of the chain keeps."""
        cache = self._chain_inv
        if chain.name not in cache:
            first = [c for c in chain.transitions[0].constraints
                     if isinstance(c, ImplicitConstraint) and not c.constant_rhs]
            cache[chain.name] = [c for c in first if all(any(c is x for x in t.constraints)
                                                         for t in chain.transitions[1:])]
        return cache[chain.name]

    def chain_solver(self, chain: Chain, i: int):
        key = (chain.name, i)
        cache = self._chain_solvers
        if key not in cache:
            t = chain.transitions[i]
            g = list(self.graph.global_constraints)
            base = g + list(t.target.constraints) + list(t.containing.constraints) + list(t.constraints)
            extra: list[Constraint] = []
            for later in chain.transitions[i + 1:]:
                extra += [x for x in later.constraints
                          if isinstance(x, ImplicitConstraint) and not x.constant_rhs
                          and all(x is not y for y in base) and all(x is not y for y in extra)]
            solver = self._solver(base + extra, merge=True,
                                  mergeable=g + list(t.containing.constraints) + list(t.constraints))
            rows = np.zeros(solver.rhs_size, dtype=bool)
            for k, con in enumerate(solver.constraints):
                if any(con is x for x in extra):
                    rows[solver.rows(k)] = True
            cache[key] = (solver, rows)
        return cache[key]

    def motion_key(self, transition: Transition | str) -> tuple:
        """What a path of the transition is: its path constraints (names, and whether
        each right-hand side is parameterizable) and its collision semantics (the mask of
        active pairs). Two transitions with the same key certify the same paths."""
        t = self.graph.transition(transition) if isinstance(transition, str) else transition
        key = self._keys.get(t.name)
        if key is None:
            layout = self.path_solver(t).rhs_layout()
            key = (tuple(sorted((name, param) for name, _, param in layout)),
                   tuple(bool(x) for x in self.collision_checker(t).active))
            self._keys[t.name] = key
        return key

    def traversed_transition(self, transition: Transition | str, start: State, end: State
                             ) -> Transition | None:
        """The transition that a path of ``transition`` from a configuration of state
        ``start`` to one of state ``end`` traverses, when that is not ``transition``
        itself: an extension along a grasp that stopped before the grasp is a move
        within the state it started in.

        Returns the first transition from ``start`` to ``end`` with the same path
        constraints and collision semantics (:meth:`motion_key`), else the first loop of
        ``end`` with them, else ``None`` (no truthful name in the graph). ``transition``
        itself when it goes from ``start`` to ``end``.
        """
        t = self.graph.transition(transition) if isinstance(transition, str) else transition
        if t.source is start and t.target is end:
            return t
        key = self.motion_key(t)
        # only the candidates' keys (a key builds the transition's motion)
        for u in self.graph.transitions:
            if u.source is start and u.target is end and self.motion_key(u) == key:
                return u
        for u in self.graph.transitions:
            if u.source is end and u.target is end and self.motion_key(u) == key:
                return u
        return None

    def valid_path_between(self, transition: Transition | str, q0: np.ndarray, q1: np.ndarray,
                           max_gap: float = 1e-3) -> Path | None:
        """The valid path of a transition from ``q0`` to exactly ``q1``, or None
        (:meth:`Motion.path_between <foliation.planners.motion.Motion.path_between>`)."""
        return self.motion(transition).path_between(q0, q1, max_gap)
