"""The constraint graph: states are constraints, transitions are parameterizable
constraints (lecture, *Constraint graph* and *Foliation*).

* A **state** is a set of constraints with constant right-hand side (``grasp``: the ball
  in the gripper; ``placement``: the ball on the ground). A configuration belongs to the
  first state, in declared order, whose constraints it satisfies.
* A **transition** goes from a state to a state, has a weight (for random selection), a
  **containing state** (default: its source) and its own constraints, whose right-hand
  sides are parameterizable (``placement/complement``: where the ball lies).

  - Its **path constraints** are the graph-wide constraints, the containing state's and
    its own, with the own right-hand sides frozen at the path's start: a path of the
    transition stays in one **leaf** of the foliation.
  - Its **target configuration** from ``q_near`` satisfies the destination state's
    constraints, the containing state's, and its own with the right-hand side of
    ``q_near``.

* **Collision semantics**: along a transition, bodies rigidly linked by its path
  constraints (a full relative pose, 6 rows, between the joints carrying them, possibly
  split over several constraints such as placement and its complement) are not checked
  against each other: a held ball against the gripper holding it, a resting ball against
  the world. Every other pair is.

The graph operations are public: :meth:`ConstraintGraph.project_onto_state`,
:meth:`~ConstraintGraph.generate_target`, :meth:`~ConstraintGraph.transition_path`,
:meth:`~ConstraintGraph.validate_transition_path`, :meth:`~ConstraintGraph.state_of`,
:meth:`~ConstraintGraph.transitions_between`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from foliation.collision.checker import CollisionChecker
from foliation.configuration.space import ConfigurationSpace
from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.functions import RelativeTransformation, carrying_joints
from foliation.constraints.implicit import ImplicitConstraint
from foliation.errors import FoliationError, UnknownNameError
from foliation.model.composite import CompositeRobot
from foliation.paths.path import Path, StraightPath
from foliation.paths.projectors import (
    DichotomyProjector,
    GlobalProjector,
    PathProjectionResult,
    ProgressiveProjector,
)
from foliation.solver.newton import ProjectionResult, Solver, SolverOptions, _Rhs
from foliation.validation.result import FailureReason, PathValidationResult, ValidationFailure
from foliation.validation.validators import CertifiedValidator, DiscretizedValidator

__all__ = ["State", "Transition", "Chain", "ConstraintGraph", "GraphError", "StateMembershipError",
           "TransitionPathResult", "PROJECTORS"]

log = logging.getLogger(__name__)

Constraint = ImplicitConstraint | ExplicitPose

PROJECTORS = {"progressive": ProgressiveProjector, "dichotomy": DichotomyProjector,
              "global": GlobalProjector}


class GraphError(FoliationError, ValueError):
    """The constraint graph is malformed (unknown state, duplicate name, ...)."""


class StateMembershipError(FoliationError, ValueError):
    """A configuration belongs to no state; the message names the closest one."""


@dataclass(eq=False)
class State:
    """A state of the constraint graph.

    Attributes:
        name: unique name.
        constraints: constraints with constant right-hand side (implicit or explicit).
        waypoint: a waypoint state (intermediate state of a transition chain) is skipped
            by state membership.
    """

    name: str
    constraints: tuple[Constraint, ...] = ()
    waypoint: bool = False

    def __repr__(self) -> str:
        return f"State({self.name!r})"


@dataclass(eq=False)
class Transition:
    """A transition (edge) of the constraint graph.

    Attributes:
        name: unique name.
        source, target: states.
        containing: the state whose constraints hold along the transition's paths.
        weight: relative probability of being selected among the source's transitions.
        constraints: the transition's own constraints (parameterizable right-hand side).
        stats: counters filled by the planner (see :class:`TransitionStats`).
    """

    name: str
    source: State
    target: State
    containing: State
    weight: float = 1.0
    constraints: tuple[Constraint, ...] = ()
    selectable: bool = True
    stats: TransitionStats = field(default_factory=lambda: TransitionStats())

    def __repr__(self) -> str:
        return f"Transition({self.name!r}: {self.source.name} -> {self.target.name})"


@dataclass(eq=False)
class Chain:
    """A transition through waypoint states: sub-transitions taken one after the other.

    Selected like a transition from the first sub-transition's source; the planner
    extends along each sub-transition in turn, from the target configuration reached by
    the previous one.

    Attributes:
        name: unique name (among transitions and chains).
        transitions: the sub-transitions, consecutive (target of one = source of the next).
        weight: relative probability of being selected.
    """

    name: str
    transitions: tuple[Transition, ...]
    weight: float = 1.0
    stats: TransitionStats = field(default_factory=lambda: TransitionStats())

    @property
    def source(self) -> State:
        return self.transitions[0].source

    @property
    def target(self) -> State:
        return self.transitions[-1].target

    def __repr__(self) -> str:
        return f"Chain({self.name!r}: {' -> '.join([self.source.name] + [t.target.name for t in self.transitions])})"


@dataclass
class TransitionStats:
    """How often a transition was tried by the planner, and why it failed."""

    chosen: int = 0
    success: int = 0
    target_projection: int = 0
    path_projection: int = 0
    collision: int = 0
    leaf_sampled: int = 0
    """Chains: extensions whose new leaf was taken from another connected component."""

    def as_dict(self) -> dict:
        return {"chosen": self.chosen, "success": self.success, "leaf_sampled": self.leaf_sampled,
                "failures": {"target_projection": self.target_projection,
                             "path_projection": self.path_projection,
                             "collision": self.collision}}


@dataclass(frozen=True)
class TransitionPathResult:
    """Result of :meth:`ConstraintGraph.validate_transition_path`.

    Attributes:
        valid: the whole path projects continuously and is collision free.
        path: the projected path up to the first failure (the valid prefix).
        failure: the first failure (``PROJECTION``, ``COLLISION``...), or ``None``.
        projected: whether the projection covered the whole path.
    """

    valid: bool
    path: Path
    failure: ValidationFailure | None
    projected: bool


def _leaf(solver: Solver, q: np.ndarray):
    """``solver.rhs_from_configuration(q)`` parsed, for solver calls."""
    return solver._leaf_rhs(solver.space.check(q))


def _split(constraints: Sequence[Constraint]):
    imp = [c for c in constraints if isinstance(c, ImplicitConstraint)]
    exp = [c for c in constraints if isinstance(c, ExplicitPose)]
    return imp, exp


class _Solvers:
    """The solvers of a transition (path and target), made once."""

    def __init__(self, path: Solver, target: Solver, projector, checker: CollisionChecker,
                 validator):
        self.path = path
        self.target = target
        self.projector = projector
        self.checker = checker
        self.validator = validator


class ConstraintGraph:
    """States, transitions and the solvers that go with them.

    Args:
        robot: the composite robot.
        space: its configuration space.
        solver_options: Newton options for every projection.
        projector: ``progressive``, ``dichotomy`` or ``global`` path projector.
        projector_step: step of the path projector (path parameter).
        validation: ``certified`` or ``discretized``.
        validation_step: step of discretized validation.
        membership_tolerance: a configuration satisfies a constraint when its worst
            residual row is below this.

    Add states and transitions, then call :meth:`finalize` (the planner does) before
    projecting. Not thread-safe.
    """

    def __init__(self, robot: CompositeRobot, space: ConfigurationSpace,
                 solver_options: SolverOptions | None = None, projector: str = "progressive",
                 projector_step: float = 0.1, validation: str = "certified",
                 validation_step: float = 0.05, membership_tolerance: float = 1e-3,
                 min_clearance: float = 1e-4):
        if projector not in PROJECTORS:
            raise UnknownNameError("path projector", projector, PROJECTORS)
        if validation not in ("certified", "discretized"):
            raise GraphError(f"validation must be certified or discretized, got {validation!r}")
        self.robot = robot
        self.space = space
        self.solver_options = solver_options or SolverOptions()
        self.projector_name = projector
        self.projector_step = float(projector_step)
        self.validation = validation
        self.validation_step = float(validation_step)
        self.membership_tolerance = float(membership_tolerance)
        self.min_clearance = float(min_clearance)
        self.states: list[State] = []
        self.transitions: list[Transition] = []
        self.global_constraints: list[Constraint] = []
        self.chains: list[Chain] = []
        self._chain_by_name: dict[str, Chain] = {}
        self._state_by_name: dict[str, State] = {}
        self._tr_by_name: dict[str, Transition] = {}
        self._state_solvers: dict[str, Solver] = {}
        self._tr_solvers: dict[str, _Solvers] = {}
        self._finalized = False

    # -- building -------------------------------------------------------------------------
    def add_state(self, name: str, constraints: Sequence[Constraint] = (), waypoint: bool = False) -> State:
        """Add a state (membership is tested in the order states are added)."""
        if name in self._state_by_name:
            raise GraphError(f"state {name!r} already exists")
        for c in constraints:
            if isinstance(c, ImplicitConstraint) and not c.constant_rhs:
                raise GraphError(f"state {name!r}: constraint {c.name!r} has a parameterizable "
                                 "right-hand side; state constraints are constant")
        s = State(name, tuple(constraints), waypoint)
        self.states.append(s)
        self._state_by_name[name] = s
        self._finalized = False
        return s

    def add_transition(self, name: str, source: str, target: str, containing: str | None = None,
                       weight: float = 1.0, constraints: Sequence[Constraint] = (),
                       selectable: bool = True) -> Transition:
        """Add a transition between two existing states (containing: default the source).

        ``selectable=False`` makes a sub-transition of a chain: the planner takes it only
        as part of its chain, or from a node of its (waypoint) source state.
        """
        if name in self._tr_by_name or name in self._chain_by_name:
            raise GraphError(f"transition {name!r} already exists")
        if not weight >= 0:
            raise GraphError(f"transition {name!r}: weight must be >= 0, got {weight}")
        t = Transition(name, self.state(source), self.state(target),
                       self.state(containing if containing is not None else source), float(weight),
                       tuple(constraints), bool(selectable))
        self.transitions.append(t)
        self._tr_by_name[name] = t
        self._finalized = False
        return t

    def add_chain(self, name: str, transitions: Sequence[str], weight: float = 1.0) -> Chain:
        """Add a chain of sub-transitions through waypoint states (see :class:`Chain`)."""
        if name in self._tr_by_name or name in self._chain_by_name:
            raise GraphError(f"transition {name!r} already exists")
        subs = tuple(self.transition(n) for n in transitions)
        if not subs:
            raise GraphError(f"chain {name!r} has no sub-transition")
        for a, b in zip(subs[:-1], subs[1:]):
            if a.target is not b.source:
                raise GraphError(f"chain {name!r}: {a.name!r} ends in {a.target.name!r} but "
                                 f"{b.name!r} starts in {b.source.name!r}")
        if not weight >= 0:
            raise GraphError(f"chain {name!r}: weight must be >= 0, got {weight}")
        c = Chain(name, subs, float(weight))
        self.chains.append(c)
        self._chain_by_name[name] = c
        return c

    def chain(self, name: str) -> Chain:
        try:
            return self._chain_by_name[name]
        except KeyError:
            raise UnknownNameError("chain", name, self._chain_by_name) from None

    def selectable(self, state: State) -> list[Transition | Chain]:
        """What the planner may choose from a node of ``state``: its selectable outgoing
        transitions and chains, and, from a waypoint state, its sub-transitions."""
        out: list[Transition | Chain] = [
            t for t in self.transitions if t.source is state and (t.selectable or state.waypoint)]
        out += [c for c in self.chains if c.source is state]
        return out

    def add_global_constraint(self, constraint: Constraint) -> None:
        """A constraint that holds in every state and along every transition."""
        self.global_constraints.append(constraint)
        self._finalized = False

    def state(self, name: str) -> State:
        try:
            return self._state_by_name[name]
        except KeyError:
            raise UnknownNameError("state", name, self._state_by_name) from None

    def transition(self, name: str) -> Transition:
        try:
            return self._tr_by_name[name]
        except KeyError:
            raise UnknownNameError("transition", name, self._tr_by_name) from None

    def outgoing(self, state: State) -> list[Transition]:
        """Transitions leaving ``state``, in declared order."""
        return [t for t in self.transitions if t.source is state]

    def transitions_between(self, a: State, b: State) -> list[Transition]:
        """Transitions from ``a`` to ``b``."""
        return [t for t in self.transitions if t.source is a and t.target is b]

    # -- solvers --------------------------------------------------------------------------
    def _solver(self, constraints: Sequence[Constraint], merge: bool = False,
                mergeable: Sequence[Constraint] | None = None) -> Solver:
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
        return Solver(self.space, imp, explicit=exp, options=self.solver_options)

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
                 if j.type == "freeflyer" and int(model.parents[j.id]) == 0}
        for c in constraints:
            if not (isinstance(c, ImplicitConstraint) and isinstance(c.function, RelativeTransformation)):
                continue
            if allowed is not None and id(c) not in allowed:
                continue
            f = c.function
            if f._f2 is None or c._has_inequality:
                continue
            jid = int(model.frames[f._f2].parentJoint)
            if jid not in roots or jid in explicit_out:
                continue
            if f._f1 is not None and jid in carrying_joints(model, [f._f1]):
                continue
            groups.setdefault((jid, f._f1), []).append(c)
        out = list(constraints)
        merged_joints = set()
        for (jid, f1), cs in groups.items():
            if jid in merged_joints:
                continue
            mask = np.zeros(6, dtype=bool)
            for c in cs:
                mask |= c.function.mask
            if not mask.all():
                continue
            frame = None if f1 is None else model.frames[f1].name
            merged = ExplicitPose(self.space, model.names[jid], frame, None, constant_rhs=False,
                                  name=" + ".join(c.name for c in cs))
            out = [c for c in out if all(c is not x for x in cs)] + [merged]
            merged_joints.add(jid)
        return out

    def finalize(self) -> None:
        """Build the solvers, projectors and per-transition collision checkers."""
        if self._finalized:
            return
        if not self.states:
            raise GraphError("the constraint graph has no state")
        g = list(self.global_constraints)
        for cache in ("_chain_solvers", "_chain_inv", "_chain_new_leaf"):
            self.__dict__.pop(cache, None)
        self._state_solvers = {s.name: self._solver(g + list(s.constraints)) for s in self.states}
        self._tr_solvers = {}
        proj_cls = PROJECTORS[self.projector_name]
        for t in self.transitions:
            path_c = g + list(t.containing.constraints) + list(t.constraints)
            target_c = g + list(t.target.constraints) + list(t.containing.constraints) + list(t.constraints)
            path = self._solver(path_c, merge=True)
            target = self._solver(target_c, merge=True,
                                  mergeable=g + list(t.containing.constraints) + list(t.constraints))
            checker = CollisionChecker(self.robot, self._active_pairs(path_c))
            if self.validation == "certified":
                validator = CertifiedValidator(self.robot, self.space, checker,
                                               min_clearance=self.min_clearance)
            else:
                validator = DiscretizedValidator(self.space, checker, self.validation_step)
            self._tr_solvers[t.name] = _Solvers(path, target, proj_cls(path, self.projector_step),
                                                checker, validator)
        self._finalized = True
        for c in self.chains:  # their solvers too, so that planning does not build them
            for i in range(len(c.transitions) - 1):
                self._chain_solver(c, i)
            self.chain_new_leaf(c)
            self._chain_invariants(c)

    def _active_pairs(self, constraints: Sequence[Constraint]) -> np.ndarray:
        """Pairs to check along paths with these constraints: all but rigidly linked ones."""
        model = self.robot.model
        masks: dict[tuple[int, int], np.ndarray] = {}

        def joint_of_frame(fid):
            return 0 if fid is None else int(model.frames[fid].parentJoint)

        for c in constraints:
            if isinstance(c, ExplicitPose):
                key = tuple(sorted((c.joint.id, joint_of_frame(c._fid))))
                masks[key] = np.ones(6, dtype=bool)
            elif isinstance(c, ImplicitConstraint) and isinstance(c.function, RelativeTransformation):
                f = c.function
                if c._has_inequality:
                    continue
                key = tuple(sorted((joint_of_frame(f._f1), joint_of_frame(f._f2))))
                masks[key] = masks.get(key, np.zeros(6, dtype=bool)) | f.mask
        linked = {k for k, m in masks.items() if m.all() and k[0] != k[1]}
        active = np.ones(len(self.robot.collision_pairs), dtype=bool)
        if not linked:
            return active
        for i, p in enumerate(self.robot.collision_pairs):
            if tuple(sorted((p.first_joint, p.second_joint))) in linked:
                active[i] = False
        return active

    def state_solver(self, state: State | str) -> Solver:
        self.finalize()
        return self._state_solvers[state.name if isinstance(state, State) else state]

    def path_solver(self, transition: Transition | str) -> Solver:
        self.finalize()
        return self._tr(transition).path

    def target_solver(self, transition: Transition | str) -> Solver:
        self.finalize()
        return self._tr(transition).target

    def collision_checker(self, transition: Transition | str) -> CollisionChecker:
        self.finalize()
        return self._tr(transition).checker

    def _tr(self, transition) -> _Solvers:
        name = transition.name if isinstance(transition, Transition) else transition
        if name not in self._tr_solvers:
            raise UnknownNameError("transition", name, self._tr_solvers)
        return self._tr_solvers[name]

    # -- membership -----------------------------------------------------------------------
    def _residual(self, state: State, q: np.ndarray) -> float:
        err = 0.0
        for c in list(self.global_constraints) + list(state.constraints):
            err = max(err, float(c.error(q)))
        return err

    def state_of(self, q: np.ndarray) -> State:
        """The first (non-waypoint) state whose constraints ``q`` satisfies.

        Raises:
            StateMembershipError: ``q`` is in no state; names the closest and its residual.
        """
        best, best_err = None, np.inf
        for s in self.states:
            if s.waypoint:
                continue
            e = self._residual(s, q)
            if e <= self.membership_tolerance:
                return s
            if e < best_err:
                best, best_err = s, e
        raise StateMembershipError(
            f"configuration is in no state; closest is {best.name!r} with residual {best_err:.3g} "
            f"(tolerance {self.membership_tolerance:g})" if best else "the graph has no state")

    def in_state(self, q: np.ndarray, state: State) -> bool:
        return self._residual(state, q) <= self.membership_tolerance

    # -- operations -----------------------------------------------------------------------
    def project_onto_state(self, q: np.ndarray, state: State | str) -> ProjectionResult:
        """Project ``q`` onto a state's constraints (Newton from ``q``)."""
        st = self.state(state) if isinstance(state, str) else state
        return self.state_solver(st).solve(q)

    def leaf_rhs(self, transition: Transition | str, q: np.ndarray) -> np.ndarray:
        """Right-hand side of the transition's path constraints through ``q`` (its leaf)."""
        return self.path_solver(transition).rhs_from_configuration(q)

    def generate_target(self, transition: Transition | str, q_near: np.ndarray,
                        q_rand: np.ndarray) -> ProjectionResult:
        """A configuration of the transition's target state on ``q_near``'s leaf, near
        ``q_rand`` (Newton from ``q_rand``)."""
        tr = self._tr(transition) if self._finalized else (self.finalize() or self._tr(transition))
        return tr.target.solve(q_rand, _leaf(tr.target, q_near))

    def same_leaf(self, transition: Transition | str, q0: np.ndarray, q1: np.ndarray,
                  tol: float | None = None) -> bool:
        """Whether ``q0`` and ``q1`` lie on the same leaf of the transition: both satisfy
        its path constraints with the right-hand side through ``q0``."""
        s = self.path_solver(transition)
        tol = s.options.error_threshold if tol is None else tol
        r0 = _leaf(s, q0)
        return s.error(q0, r0) <= tol and s.error(q1, r0) <= tol

    def transition_path(self, transition: Transition | str, q0: np.ndarray, q1: np.ndarray
                        ) -> PathProjectionResult:
        """Project the straight path ``q0 -> q1`` onto the transition's leaf through ``q0``.

        The result carries the continuous prefix (a :class:`ConstrainedPath` with checked
        knots) and whether it is complete.
        """
        self.finalize()
        tr = self._tr(transition)
        inner = StraightPath(self.space, q0, q1)
        return tr.projector.project(inner, _leaf(tr.path, q0))

    def validate_transition_path(self, transition: Transition | str, q0: np.ndarray,
                                 q1: np.ndarray) -> TransitionPathResult:
        """Project, then check collisions with the transition's collision semantics.

        Returns the valid prefix: the part that projects continuously and is collision free.
        """
        self.finalize()
        tr = self._tr(transition)
        proj = self.transition_path(transition, q0, q1)
        if proj.path is None:
            f = ValidationFailure(FailureReason.PROJECTION, 0.0, np.array(q0), None,
                                  f"the start is not on the transition's constraints ({proj.status.value})")
            return TransitionPathResult(False, StraightPath(self.space, q0, q0), f, False)
        res: PathValidationResult = tr.validator.validate(proj.path)
        if not res.valid:
            return TransitionPathResult(False, res.prefix, res.failure, proj.complete)
        if not proj.complete:
            end = proj.path.end
            f = ValidationFailure(FailureReason.PROJECTION, proj.path.length, end, None,
                                  f"path projection stopped ({proj.status.value})")
            return TransitionPathResult(False, proj.path, f, False)
        return TransitionPathResult(True, proj.path, None, True)

    def chain_waypoints(self, chain: Chain | str, q0: np.ndarray, q1: np.ndarray
                        ) -> list[np.ndarray] | None:
        """Waypoint configurations of a chain from ``q0`` to ``q1``, or None.

        Waypoint ``i`` is generated like a target of sub-transition ``i`` from waypoint
        ``i - 1`` (Newton from waypoint ``i - 1``, then from ``q1``), and also on the leaves through ``q1`` of the own
        (parameterizable) constraints of the sub-transitions after it: these hold along the
        rest of the chain, so the chain can end exactly at ``q1`` (the released object
        where ``q1`` has it). The last sub-transition must then share its leaf with ``q1``.
        """
        self.finalize()
        c = self.chain(chain) if isinstance(chain, str) else chain
        subs = c.transitions
        tol = self.solver_options.error_threshold
        for con in self._chain_invariants(c):
            # kept by every sub-transition: no waypoint can change it (cheap rejection)
            if con.error(q1, con.rhs_from_configuration(q0)) > tol:
                return None
        ws = [np.array(q0, dtype=float)]
        for i, t in enumerate(subs[:-1]):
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
        self.finalize()
        c = self.chain(chain) if isinstance(chain, str) else chain
        cache = self.__dict__.setdefault("_chain_new_leaf", {})
        if c.name not in cache:
            out: list[ImplicitConstraint] = []
            for i in range(len(c.transitions) - 1):
                solver, rows = self._chain_solver(c, i)
                for k, con in enumerate(solver.constraints):
                    if rows[solver._constraint_rows[k]].any() and all(con is not x for x in out):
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

        self.finalize()
        c = self.chain(chain) if isinstance(chain, str) else chain
        subs = c.transitions
        ws = [np.array(q0, dtype=float)]
        for i in range(len(subs) - 1):
            if q_leaf is None:
                res = self.generate_target(subs[i], ws[-1], q_guess if i == 0 else ws[-1])
                if not res.success:
                    return None
                q = res.q
            else:
                q = self._chain_waypoint(c, i, ws[-1], q_leaf, q_guess)
                if q is None or validate_configuration(self.space, self._tr(subs[i]).checker, q) is not None:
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
        solver, extra_rows = self._chain_solver(c, i)
        rhs = _leaf(solver, q_from)
        if extra_rows.any():
            rows = extra_rows[:solver.m]  # implicit constraints only
            imp = rhs.implicit.copy()
            imp[rows] = _leaf(solver, q_leaf).implicit[rows]
            rhs = _Rhs(imp, rhs.explicit)
        res = solver.solve(q_from, rhs)
        if not res.success:
            res = solver.solve(q_retry, rhs)
        return res.q if res.success else None

    def _chain_invariants(self, chain: Chain) -> list[ImplicitConstraint]:
        """The parameterizable constraints that every sub-transition of the chain keeps."""
        cache = self.__dict__.setdefault("_chain_inv", {})
        if chain.name not in cache:
            first = [c for c in chain.transitions[0].constraints
                     if isinstance(c, ImplicitConstraint) and not c.constant_rhs]
            cache[chain.name] = [c for c in first if all(any(c is x for x in t.constraints)
                                                         for t in chain.transitions[1:])]
        return cache[chain.name]

    def _chain_solver(self, chain: Chain, i: int):
        key = (chain.name, i)
        cache = self.__dict__.setdefault("_chain_solvers", {})
        if key not in cache:
            t = chain.transitions[i]
            g = list(self.global_constraints)
            base = g + list(t.target.constraints) + list(t.containing.constraints) + list(t.constraints)
            extra = []
            for later in chain.transitions[i + 1:]:
                extra += [x for x in later.constraints
                          if isinstance(x, ImplicitConstraint) and not x.constant_rhs
                          and all(x is not y for y in base) and all(x is not y for y in extra)]
            solver = self._solver(base + extra, merge=True,
                                  mergeable=g + list(t.containing.constraints) + list(t.constraints))
            rows = np.zeros(solver.rhs_size, dtype=bool)
            for k, con in enumerate(solver.constraints):
                if any(con is x for x in extra):
                    rows[solver._constraint_rows[k]] = True
            cache[key] = (solver, rows)
        return cache[key]

    def chains_between(self, a: State, b: State) -> list[Chain]:
        """Chains from ``a`` to ``b``."""
        return [c for c in self.chains if c.source is a and c.target is b]

    def valid_path_between(self, transition: Transition | str, q0: np.ndarray, q1: np.ndarray,
                           max_gap: float = 1e-3) -> Path | None:
        """The valid path of a transition from ``q0`` to exactly ``q1``, or None.

        The projected path ends at the projection of ``q1``, which can differ from ``q1``
        by the solver's tolerance (an object's pose recomputed by an explicit constraint);
        a gap up to ``max_gap`` is closed by a straight piece, validated with the
        transition's collision semantics, so that consecutive paths meet exactly.
        """
        res = self.validate_transition_path(transition, q0, q1)
        if not res.valid:
            return None
        path = res.path
        if self.space.distance(path.end, q1) > 0.0:
            from foliation.paths.path import PathVector

            gap = StraightPath(self.space, path.end, q1)
            if gap.length > max_gap or not self._tr(transition).validator.validate(gap).valid:
                return None
            path = PathVector(self.space, [path, gap])
        return path

    def reset_stats(self) -> None:
        for t in self.transitions:
            t.stats = TransitionStats()
        for c in self.chains:
            c.stats = TransitionStats()

