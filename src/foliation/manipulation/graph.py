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

The graph holds the structure: :meth:`ConstraintGraph.state_of`,
:meth:`~ConstraintGraph.transitions_between`, :meth:`~ConstraintGraph.selectable`. The
motion along each transition (its solvers, projector, collision checker and validator: a
:class:`~foliation.planners.motion.Motion`) and the graph operations of the course
(projecting onto a state, generating a target, validating a transition's path, a chain's
waypoints) are in :mod:`foliation.manipulation.motions`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from foliation.configuration.space import ConfigurationSpace
from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.implicit import ImplicitConstraint
from foliation.errors import FoliationError, UnknownNameError
from foliation.model.composite import CompositeRobot
from foliation.paths.projectors import DichotomyProjector, GlobalProjector, ProgressiveProjector
from foliation.solver.newton import SolverOptions
from foliation.validation.settings import ValidationSettings

__all__ = ["State", "Transition", "Chain", "ConstraintGraph", "MotionSettings", "GraphError",
           "StateMembershipError", "PROJECTORS"]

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
    margins: np.ndarray | None = None
    """Security margin (m) of each collision pair of the robot in a configuration of the
    state (``None``: none); the factory sets them from its ``security_margins``."""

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
        selectable: ``False`` for a sub-transition of a chain (see
            :meth:`ConstraintGraph.add_transition`).
    """

    name: str
    source: State
    target: State
    containing: State
    weight: float = 1.0
    constraints: tuple[Constraint, ...] = ()
    selectable: bool = True
    margins: np.ndarray | None = None
    """Security margin (m) of each collision pair along the transition's paths (``None``:
    none): a path on which two bodies come closer than their pair's margin is refused."""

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

    @property
    def source(self) -> State:
        return self.transitions[0].source

    @property
    def target(self) -> State:
        return self.transitions[-1].target

    def __repr__(self) -> str:
        states = [self.source.name, *(t.target.name for t in self.transitions)]
        return f"Chain({self.name!r}: {' -> '.join(states)})"


@dataclass(frozen=True)
class MotionSettings:
    """How the motions of a graph's transitions are built (:class:`GraphMotions
    <foliation.manipulation.motions.GraphMotions>`)."""

    solver_options: SolverOptions = field(default_factory=SolverOptions)
    """Newton options of every projection."""
    projector: str = "progressive"
    """Path projector: ``progressive``, ``dichotomy`` or ``global``."""
    projector_step: float = 0.1
    """Step of the path projector (path parameter)."""
    validation: ValidationSettings = field(default_factory=ValidationSettings)
    """Path validation of the transitions' paths."""

    def __post_init__(self):
        if self.projector not in PROJECTORS:
            raise UnknownNameError("path projector", self.projector, PROJECTORS)
        if not isinstance(self.validation, ValidationSettings):
            raise GraphError(f"validation must be ValidationSettings, got {type(self.validation).__name__}")
        if not isinstance(self.solver_options, SolverOptions):
            raise GraphError("solver_options must be SolverOptions, "
                             f"got {type(self.solver_options).__name__}")
        if not (math.isfinite(self.projector_step) and self.projector_step > 0):
            raise GraphError(f"projector_step must be a finite number > 0, got {self.projector_step}")


class ConstraintGraph:
    """States, transitions and chains: the structure of a manipulation problem.

    Args:
        robot: the composite robot.
        space: its configuration space.
        motion_settings: how the transitions' motions are built (solver options, path
            projector, path validation); default :class:`MotionSettings`.
        membership_tolerance: a configuration satisfies a constraint when its worst
            residual row is below this.

    The graph holds structure only (states, transitions, chains, weights, state
    membership); the motions along its transitions (solvers, projectors, collision
    checkers, validators) are built from it by :class:`GraphMotions
    <foliation.manipulation.motions.GraphMotions>`, and the planner's statistics live in
    its result. Not thread-safe.
    """

    def __init__(self, robot: CompositeRobot, space: ConfigurationSpace,
                 motion_settings: MotionSettings | None = None, membership_tolerance: float = 1e-3):
        self.robot = robot
        self.space = space
        self.motion_settings = motion_settings if motion_settings is not None else MotionSettings()
        if not isinstance(self.motion_settings, MotionSettings):
            raise GraphError(f"motion_settings must be MotionSettings, got {type(motion_settings).__name__}")
        if not (math.isfinite(membership_tolerance) and membership_tolerance > 0):
            raise GraphError(f"membership_tolerance must be a finite number > 0, got {membership_tolerance}")
        self.membership_tolerance = float(membership_tolerance)
        self.states: list[State] = []
        self.transitions: list[Transition] = []
        self.global_constraints: list[Constraint] = []
        self.chains: list[Chain] = []
        self._chain_by_name: dict[str, Chain] = {}
        self._state_by_name: dict[str, State] = {}
        self._tr_by_name: dict[str, Transition] = {}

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
        return t

    def add_chain(self, name: str, transitions: Sequence[str], weight: float = 1.0) -> Chain:
        """Add a chain of sub-transitions through waypoint states (see :class:`Chain`)."""
        if name in self._tr_by_name or name in self._chain_by_name:
            raise GraphError(f"transition {name!r} already exists")
        subs = tuple(self.transition(n) for n in transitions)
        if not subs:
            raise GraphError(f"chain {name!r} has no sub-transition")
        for a, b in pairwise(subs):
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

    def chains_between(self, a: State, b: State) -> list[Chain]:
        """Chains from ``a`` to ``b``."""
        return [c for c in self.chains if c.source is a and c.target is b]
