"""The constraint graph factory: every state of "which gripper holds which handle", and
the transitions between them through waypoint states (HPP's graph factory).

**States.** A state is a set of grasps, at most one handle per gripper and one gripper
per handle, never a gripper on its own object, no object holding itself through a loop
of grasps, allowed by the rules. It is named ``free`` or ``"G1 grasps H1 : G2 grasps
H2"`` (grippers in declared order). Its constraints: its grasps, and the placement of
every object none of whose handles is held. Membership is tested with the states with
more grasps first.

**Ways to rest.** An object whose contact polygons meet several support polygons (a cube
with several faces, a table and the ground) can rest in several ways, one per pair:
which pair is a discrete choice, so each way of each object not held makes its own state
(named with `` | WAY``, the placement's name, e.g. ``"free | pokeball/bottom on
ground/surface#1"``; ``#k`` numbers the polygons of a surface that has several); on a
state's leaves the pose on that pair is fixed. An object with one way changes nothing in
the names.

**Transitions.** For each state and each grasp that can be added, a transition in each
direction, named ``"G > H | PART"`` (grasp) and ``"G < H | PART"`` (release), ``PART``
naming the source state by indices (``f`` for free, ``"gi-hi:gj-hj"`` otherwise, gripper
and handle indices in declared order; followed by ``/k,...``, the ways of the objects that
rest in several, when there are such objects), and a release that can put its object
down in several ways ends with ``" > WAY"``. Each is a chain of sub-transitions through
waypoint states (omitted when they do not apply):

* ``NAME_pregrasp``: the gripper at the pregrasp of the handle, the object at rest;
* ``NAME_intersec``: the grasp, the object still at rest (only if it rests in the source);
* ``NAME_preplace``: the grasp, the object lifted to its preplacement (only if it rests
  in the source and its placement has a preplacement).

Sub-transitions are named ``"G > H | PART_01"``, ``_12``, ... (``"G < H | PART_21"``,
``_10`` backwards, indices of the forward chain). Before the object leaves its placement
they are contained in the source state and keep the object's placement complement;
after, they are contained in the target state and keep the grasp complement; between
the grasp-while-placed and the preplacement they keep both (the object goes straight
up). Every state has a loop ``"Loop | PART"`` whose leaves keep the complements of its
grasps and placements (transit and transfer). Every transition also keeps the grasps
and placements that do not change.

**Weights.** Chains have weight 1 and loops ``loop_weight`` (default 0, as HPP's
factory): the planner extends along grasps and releases only, whose first leg already
moves the robot in the source state's leaf (transit, transfer), and uses the loops to
connect nodes. Change them on the graph or with ``weights`` in a problem file.

Example:
    >>> factory = GraphFactory(robot, space, robot_semantics(robot))       # doctest: +SKIP
    >>> graph = factory.build()                                           # doctest: +SKIP
    >>> graph.chain("ur5/gripper > pokeball/handle | f").weight = 2       # doctest: +SKIP
"""

from __future__ import annotations

import itertools
import logging
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from foliation.collision.margins import SecurityMargins
from foliation.configuration.space import ConfigurationSpace
from foliation.errors import FoliationError, UnknownNameError
from foliation.manipulation.derived import (
    Constraint,
    GraspConstraints,
    PlacementConstraints,
    contact_placement,
    grasp_constraints,
    locked_placement,
    root_freeflyer,
)
from foliation.model.composite import CompositeRobot
from foliation.model.semantics import Semantics, check_links

__all__ = ["Rule", "GraphFactory", "FactoryError", "GeneratedState", "GeneratedTransition",
           "state_name", "CONTACT_GAP"]

log = logging.getLogger(__name__)


CONTACT_GAP = 5e-4
"""Default height (m) of a resting object above its support polygon: five times the
certified validation's least clearance (1e-4 m), within the states' membership tolerance
(1e-3) so that a configuration given exactly on the polygon belongs to the state."""


class FactoryError(FoliationError, ValueError):
    """The factory's input is inconsistent (unknown gripper, ambiguous placement...)."""


@dataclass(frozen=True)
class Rule:
    """Which grasp states are allowed (HPP's rules).

    A state matches the rule when, for each ``i``, every gripper whose name matches the
    regular expression ``grippers[i]`` holds a handle whose name matches ``handles[i]``
    (``""`` matches a free gripper). Rules are tried in order; the first that matches
    decides (``link``: allowed or not). With rules, a state that none matches is
    forbidden; the state with no grasp is always allowed.

    Example:
        >>> Rule(["ur3/gripper"], ["sphere0/handle"], True)   # doctest: +SKIP
    """

    grippers: tuple[str, ...]
    handles: tuple[str, ...]
    link: bool = True

    def __post_init__(self):
        g, h = tuple(self.grippers), tuple(self.handles)
        if isinstance(self.grippers, str) or isinstance(self.handles, str) or len(g) != len(h) or not g:
            raise FactoryError(f"a rule takes two lists of regular expressions of the same length, "
                               f"got grippers={self.grippers!r}, handles={self.handles!r}")
        for r in g + h:
            try:
                re.compile(r)
            except re.error as exc:
                raise FactoryError(f"rule: bad regular expression {r!r}: {exc}") from None
        object.__setattr__(self, "grippers", g)
        object.__setattr__(self, "handles", h)
        object.__setattr__(self, "link", bool(self.link))

    def matches(self, held: Mapping[str, str | None]) -> bool:
        """Whether a state (gripper name -> handle name or ``None``) matches."""
        for gr, hr in zip(self.grippers, self.handles, strict=True):
            for g, h in held.items():
                if re.fullmatch(gr, g) and not re.fullmatch(hr, h or ""):
                    return False
        return True


@dataclass(frozen=True)
class GeneratedState:
    """A state made by the factory.

    Attributes:
        name: state name.
        grasps: per gripper (declared order), the index of the handle held or ``None``.
        waypoint: whether it is a waypoint state of a chain.
        kind: ``"state"``, or for waypoints ``"pregrasp"``, ``"intersec"``, ``"preplace"``.
    """

    name: str
    grasps: tuple[int | None, ...]
    waypoint: bool = False
    kind: str = "state"
    ways: tuple[int | None, ...] = ()
    """Per object (declared order), the way it rests (:meth:`GraphFactory.placements_of`),
    ``None`` if held."""


@dataclass(frozen=True)
class GeneratedTransition:
    """A transition made by the factory (a loop or a chain).

    Attributes:
        name: transition (loop) or chain name.
        source, target: state names.
        kind: ``"loop"``, ``"grasp"`` or ``"release"``.
        sub_transitions: names of the chain's sub-transitions (empty for a loop).
        waypoints: names of the chain's waypoint states, in travel order.
    """

    name: str
    source: str
    target: str
    kind: str
    sub_transitions: tuple[str, ...] = ()
    waypoints: tuple[str, ...] = ()


def state_name(grippers: Sequence[str], handles: Sequence[str], grasps: Sequence[int | None]) -> str:
    """``free`` or ``"G1 grasps H1 : G2 grasps H2"``."""
    parts = [f"{grippers[i]} grasps {handles[h]}" for i, h in enumerate(grasps) if h is not None]
    return " : ".join(parts) if parts else "free"


def _part(grasps: Sequence[int | None]) -> str:
    parts = [f"{i}-{h}" for i, h in enumerate(grasps) if h is not None]
    return ":".join(parts) if parts else "f"


class GraphFactory:
    """Generates a :class:`~foliation.manipulation.ConstraintGraph` from grippers,
    objects (handles, contact surfaces) and environment contact surfaces.

    Args:
        robot: the composite robot.
        space: its configuration space.
        semantics: grippers, handles and contacts (e.g. ``robot_semantics(robot)``,
            possibly combined with declarations in Python).
        grippers: names of the grippers used (default: all of ``semantics``), in order.
        handles: names of the handles used (default: every handle of an ``object``
            model), in order.
        environment_contacts: support surfaces (default: every contact of the
            ``environment`` models and of the obstacles).
        rules: :class:`Rule` list restricting the states.
        possible_grasps: gripper name -> handle names (regular expressions) it may hold;
            grippers not listed hold any handle.
        placements: object model name -> :class:`PlacementConstraints` replacing the
            derived placement (e.g. given in a problem file).
        preplacement_distance: lift of derived preplacements (m); ``None``: none.
        contact_gap: height (m) at which derived placements rest an object above its
            support polygon (:data:`CONTACT_GAP`; see
            :func:`~foliation.manipulation.derived.contact_placement`).
        pregrasp: whether chains go through pregrasp waypoints.
        loop_weight: weight of the loop transitions (>= 0; 0: never chosen to extend,
            used to connect).
        graph_constraints: constraints added to every state and transition.
        graph_options: keyword arguments of
            :class:`~foliation.manipulation.ConstraintGraph` (projector, validation...).
        security_margins: minimum distances between the bodies of pairs of models
            (:class:`~foliation.collision.margins.SecurityMargins`), kept along every
            transition and in every state except, where they are meant to touch, between
            a gripper and the object it grasps in the transition's source or target state
            and between an object resting there and its placement's support (see
            :meth:`margin_exemptions`).

    Raises:
        FactoryError: unknown names, an object with no root free-flyer, contact surfaces
            but no support.
    """

    def __init__(self, robot: CompositeRobot, space: ConfigurationSpace, semantics: Semantics,
                 grippers: Sequence[str] | None = None, handles: Sequence[str] | None = None,
                 environment_contacts: Sequence[str] | None = None, rules: Sequence[Rule] = (),
                 possible_grasps: Mapping[str, Sequence[str]] | None = None,
                 placements: Mapping[str, PlacementConstraints] | None = None,
                 preplacement_distance: float | None = 0.05, pregrasp: bool = True,
                 loop_weight: float = 0.0, contact_gap: float | None = None,
                 graph_constraints: Sequence[Constraint] = (), graph_options: Mapping | None = None,
                 security_margins: SecurityMargins | None = None):
        self.robot = robot
        self.space = space
        self.semantics = semantics
        try:
            check_links(robot, semantics)
            self.grippers = [semantics.gripper(n) for n in grippers] if grippers is not None \
                else list(semantics.grippers)
            object_models = {s.name for s in robot.specs if s.kind == "object"}
            self.handles = [semantics.handle(n) for n in handles] if handles is not None \
                else [h for h in semantics.handles if h.model in object_models]
            env_models = {s.name for s in robot.specs if s.kind == "environment"}
            env_models |= {o.name for o in getattr(robot, "obstacles", ())}
            self.supports = [semantics.contact(n) for n in environment_contacts] \
                if environment_contacts is not None \
                else [c for c in semantics.contacts if c.model in env_models]
        except UnknownNameError as exc:
            raise FactoryError(str(exc)) from None
        for what, items in (("gripper", self.grippers), ("handle", self.handles)):
            names = [x.name for x in items]
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise FactoryError(f"{what}s listed twice: {', '.join(dup)}")
        self.rules = [r if isinstance(r, Rule) else Rule(*r) for r in rules]
        self.possible_grasps = {}
        for g, hs in (possible_grasps or {}).items():
            if g not in [x.name for x in self.grippers]:
                raise FactoryError("possible_grasps: " + str(UnknownNameError(
                    "gripper", g, [x.name for x in self.grippers])))
            self.possible_grasps[g] = [re.compile(h) for h in hs]
        self.preplacement_distance = preplacement_distance
        self.contact_gap = CONTACT_GAP if contact_gap is None else float(contact_gap)
        self.pregrasp = bool(pregrasp)
        if not (isinstance(loop_weight, (int, float)) and loop_weight >= 0):
            raise FactoryError(f"loop_weight must be a number >= 0, got {loop_weight!r}")
        self.loop_weight = float(loop_weight)
        self.graph_constraints = list(graph_constraints)
        self.graph_options = dict(graph_options or {})
        # objects: the models carrying handles, in order of first handle
        self.objects: list[str] = []
        for h in self.handles:
            if h.model not in self.objects:
                self.objects.append(h.model)
        for o in self.objects:
            if root_freeflyer(self.space, next(h.link for h in self.handles if h.model == o)) is None:
                raise FactoryError(f"object {o!r}: its handles must be on a link of a free-flyer "
                                   "root joint")
        self._user_placements = dict(placements or {})
        for o in self._user_placements:
            if o not in self.objects:
                raise FactoryError("placements: " + str(UnknownNameError("object", o, self.objects)))
        self.security_margins = security_margins
        if security_margins is not None:
            known = [s.name for s in robot.specs] + [o.name for o in getattr(robot, "obstacles", ())]
            for m in sorted(security_margins.models):
                if m not in known:
                    raise FactoryError("security_margins: " + str(UnknownNameError("model", m, known)))
        # state name -> (grasps (gripper, handle), resting (object, way)): what touches
        self._touching: dict[str, tuple[frozenset, frozenset]] = {}
        self._grasp_cache: dict[tuple[int, int, bool], GraspConstraints] = {}
        self._placements: dict[str, list[PlacementConstraints]] = {}
        self.states: list[GeneratedState] = []
        self.transitions: list[GeneratedTransition] = []

    # -- derived constraints --------------------------------------------------------------
    def grasp(self, gi: int, hi: int, implicit: bool = False) -> GraspConstraints:
        """The constraints of gripper ``gi`` holding handle ``hi`` (made once).

        ``implicit``: an implicit grasp even where the hold could be explicit (a full mask
        on a free-flying object): the second grasp of an object already held, whose pose
        the first grasp sets."""
        key = (gi, hi, implicit)
        if key not in self._grasp_cache:
            self._grasp_cache[key] = grasp_constraints(self.space, self.grippers[gi], self.handles[hi],
                                                       explicit=False if implicit else "auto")
        return self._grasp_cache[key]

    def _grasps_of(self, grasps: tuple[int | None, ...]) -> dict[int, GraspConstraints]:
        """The grasp constraints of a grasp tuple, per gripper index: the grasps of an
        object held by several grippers are all implicit (two explicit holds would set
        the same joint; with all of them implicit, the chains into and out of the state
        meet at most one explicit hold, the one of the state they leave or reach)."""
        holders: dict[str, int] = {}
        for h in grasps:
            if h is not None:
                holders[self.handles[h].model] = holders.get(self.handles[h].model, 0) + 1
        return {gi: self.grasp(gi, h, implicit=holders[self.handles[h].model] > 1)
                for gi, h in enumerate(grasps) if h is not None}

    def placements_of(self, obj: str) -> list[PlacementConstraints]:
        """The ways object ``obj`` can rest: user-given, one per pair of one of its contact
        polygons and a support polygon, or its root joint locked if it has no contact
        surface. Several ways make several states (which pair is discrete, the pose on
        it is the leaf); each is named by its placement constraint."""
        if obj in self._placements:
            return self._placements[obj]
        if obj in self._user_placements:
            ps = [self._user_placements[obj]]
        else:
            own = [c for c in self.semantics.contacts if c.model == obj]
            pairs = [(c, i, s, j) for c in own for i in range(len(c.polygons))
                     for s in self.supports if s.model != obj for j in range(len(s.polygons))]
            if not own:
                ps = [locked_placement(self.space, obj, root_freeflyer(
                    self.space, next(h.link for h in self.handles if h.model == obj)).name)]
            elif not pairs:
                raise FactoryError(f"object {obj!r} has contact surfaces but there is no support "
                                   "surface (environment_contacts)")
            else:
                def label(surface, k):
                    return surface.name if len(surface.polygons) == 1 else f"{surface.name}#{k}"
                ps = [contact_placement(self.space, c, s, i, j, self.preplacement_distance,
                                        name=f"{label(c, i)} on {label(s, j)}", gap=self.contact_gap)
                      for c, i, s, j in pairs]
        self._placements[obj] = ps
        return ps

    def placement(self, obj: str, k: int = 0) -> PlacementConstraints:
        """Way ``k`` object ``obj`` rests (see :meth:`placements_of`)."""
        return self.placements_of(obj)[k]

    def _placement_label(self, obj: str, k: int) -> str:
        pl = self.placement(obj, k)
        return pl.placement[0].name if pl.placement else f"{obj} #{k}"

    # -- structure ------------------------------------------------------------------------
    def _allowed_pair(self, gi: int, hi: int) -> bool:
        g, h = self.grippers[gi], self.handles[hi]
        if g.model == h.model:
            return False
        pats = self.possible_grasps.get(g.name)
        return pats is None or any(p.fullmatch(h.name) for p in pats)

    def _valid(self, grasps: tuple[int | None, ...]) -> bool:
        used = [h for h in grasps if h is not None]
        if len(used) != len(set(used)):
            return False
        if not all(self._allowed_pair(gi, h) for gi, h in enumerate(grasps) if h is not None):
            return False
        # no object carried (through grasps) by itself
        carried_by: dict[str, set[str]] = {}
        for gi, h in enumerate(grasps):
            if h is not None:
                carried_by.setdefault(self.handles[h].model, set()).add(self.grippers[gi].model)
        for start in carried_by:
            seen, todo = set(), list(carried_by[start])
            while todo:
                m = todo.pop()
                if m == start:
                    return False
                if m not in seen:
                    seen.add(m)
                    todo.extend(carried_by.get(m, ()))
        if not used or not self.rules:
            return True
        held = {g.name: (self.handles[h].name if h is not None else None)
                for g, h in zip(self.grippers, grasps, strict=True)}
        for r in self.rules:
            if r.matches(held):
                return r.link
        return False

    def _held_objects(self, grasps) -> set[str]:
        return {self.handles[h].model for h in grasps if h is not None}

    def _state_constraints(self, key, skip_object: str | None = None) -> list[Constraint]:
        """The active grasps and the placements of the objects not held."""
        return self._per_grasp_and_placement(key, skip_object, loop=False)

    def _loop_constraints(self, key, skip_object: str | None = None) -> list[Constraint]:
        """Their complements: what a loop keeps (the leaf)."""
        return self._per_grasp_and_placement(key, skip_object, loop=True)

    def _per_grasp_and_placement(self, key, skip_object, loop: bool) -> list[Constraint]:
        grasps, ways = key
        out: list[Constraint] = []
        for g in self._grasps_of(grasps).values():
            c = g.complement if loop else g.grasp
            if c is not None:
                out.append(c)
        for o, k in zip(self.objects, ways, strict=True):
            if k is not None and o != skip_object:
                pl = self.placement(o, k)
                out.extend(pl.complement if loop else pl.placement)
        return out

    def enumerate_states(self) -> list[tuple[int | None, ...]]:
        """Valid grasp tuples (per gripper: handle index or ``None``), more grasps first."""
        n, m = len(self.grippers), len(self.handles)
        out = [t for t in itertools.product([None, *range(m)], repeat=n) if self._valid(t)]
        out.sort(key=lambda t: -sum(h is not None for h in t))
        return out

    def _state_keys(self) -> list[tuple]:
        """``(grasps, ways)`` of every state: a grasp tuple of :meth:`enumerate_states` and,
        per object (declared order), the index of the way it rests (``None`` if held)."""
        out = []
        for t in self.enumerate_states():
            held = self._held_objects(t)
            choices = [[None] if o in held else range(len(self.placements_of(o))) for o in self.objects]
            out += [(t, w) for w in itertools.product(*choices)]
        return out

    def _name(self, key) -> str:
        """The state's name: :func:`state_name`, then how each object that can rest in
        several ways rests (`` | WAY``)."""
        t, ways = key
        name = state_name([g.name for g in self.grippers], [h.name for h in self.handles], t)
        return name + "".join(f" | {self._placement_label(o, k)}"
                              for o, k in zip(self.objects, ways, strict=True)
                              if k is not None and len(self.placements_of(o)) > 1)

    def _key_part(self, key) -> str:
        """``PART`` of transition names (see the module docstring)."""
        t, ways = key
        extra = [str(k) for o, k in zip(self.objects, ways, strict=True)
                 if k is not None and len(self.placements_of(o)) > 1]
        return _part(t) + (f"/{','.join(extra)}" if extra else "")

    def build(self, graph=None):
        """Make the states, loops and chains and return the graph.

        Args:
            graph: an empty :class:`~foliation.manipulation.ConstraintGraph` to fill
                (default: a new one with ``graph_options``).

        The generated structure is also in :attr:`states` and :attr:`transitions`.
        """
        from foliation.manipulation.graph import ConstraintGraph

        if graph is None:
            graph = ConstraintGraph(self.robot, self.space, **self.graph_options)
        for c in self.graph_constraints:
            graph.add_global_constraint(c)
        keys = self._state_keys()
        valid = set(keys)
        self.states, self.transitions = [], []
        names = {}
        self._touching = {}
        for key in keys:
            names[key] = self._name(key)
            graph.add_state(names[key], self._state_constraints(key))
            self.states.append(GeneratedState(names[key], key[0], ways=key[1]))
            self._touching[names[key]] = self._touches(key[0], key[1])
        for key in keys:
            name = f"Loop | {self._key_part(key)}"
            graph.add_transition(name, names[key], names[key], names[key], weight=self.loop_weight,
                                 constraints=self._loop_constraints(key))
            self.transitions.append(GeneratedTransition(name, names[key], names[key], "loop"))
        for key in keys:
            t, ways = key
            for gi, hi in itertools.product(range(len(self.grippers)), range(len(self.handles))):
                if t[gi] is not None or hi in t:
                    continue
                t2 = tuple(hi if k == gi else x for k, x in enumerate(t))
                held = self._held_objects(t2)
                key2 = (t2, tuple(None if o in held else k
                                  for o, k in zip(self.objects, ways, strict=True)))
                if key2 not in valid:
                    continue
                self._add_chains(graph, key, key2, gi, hi, names)
        if self.security_margins is not None:
            self._apply_margins(graph)
        return graph

    def _add_chains(self, graph, key, key2, gi, hi, names) -> None:
        g, h = self.grippers[gi], self.handles[hi]
        obj = h.model
        t, t2 = key[0], key2[0]
        way = key[1][self.objects.index(obj)]
        placed = way is not None
        pl = self.placement(obj, way if placed else 0)
        # the new grasp as in the state reached (implicit if another gripper holds the
        # object already)
        gc = self.grasp(gi, hi, implicit=any(x is not None and self.handles[x].model == obj
                                             for x in t))
        fname = f"{g.name} > {h.name} | {self._key_part(key)}"
        bname = f"{g.name} < {h.name} | {self._key_part(key2)}"
        if placed and len(self.placements_of(obj)) > 1:  # which way the release puts it down
            bname += f" > {self._placement_label(obj, way)}"
        base = self._state_constraints(key, skip_object=obj)      # grasps of t, other placements
        before = self._loop_constraints(key)      # keeps the object's placement complement
        after = self._loop_constraints(key2)      # keeps the new grasp's complement
        # chain: list of (state name, kind, constraints)
        chain: list[tuple[str, str, list[Constraint] | None]] = [(names[key], "state", None)]
        if self.pregrasp:
            chain.append((f"{fname}_pregrasp", "pregrasp",
                          [*base, gc.pregrasp, *(pl.placement if placed else [])]))
        if placed and pl.placement:
            chain.append((f"{fname}_intersec", "intersec", [*base, gc.grasp, *pl.placement]))
            if pl.preplacement:
                chain.append((f"{fname}_preplace", "preplace", [*base, gc.grasp, *pl.preplacement]))
        chain.append((names[key2], "state", None))
        for name, kind, cs in chain[1:-1]:
            graph.add_state(name, cs, waypoint=True)
            if kind == "pregrasp":
                self._touching[name] = self._touches(t, key[1])
            else:  # the grasp made; at the intersection the object still rests
                rest = key[1] if kind == "intersec" else key2[1]
                self._touching[name] = self._touches(t2, rest)
            self.states.append(GeneratedState(name, t2 if kind != "pregrasp" else t, True, kind,
                                              key2[1] if kind != "pregrasp" else key[1]))
        kinds = [k for _, k, _ in chain]
        fw: list[str] = []
        bw: list[str] = []
        for a in range(len(chain) - 1):
            b = a + 1
            if kinds[a] in ("state", "pregrasp"):
                # the grasp is not made yet at the start: the object stays as in t
                containing, own = names[key], before
            elif kinds[a] == "intersec":
                # the object leaves its placement straight (placement complement kept)
                containing, own = names[key2], after + list(pl.complement)
            else:
                containing, own = names[key2], after
            sa, sb = chain[a][0], chain[b][0]
            fn, bn = f"{fname}_{a}{b}", f"{bname}_{b}{a}"
            graph.add_transition(fn, sa, sb, containing, constraints=own, selectable=False)
            graph.add_transition(bn, sb, sa, containing, constraints=own, selectable=False)
            fw.append(fn)
            bw.insert(0, bn)
        graph.add_chain(fname, fw)
        graph.add_chain(bname, bw)
        wps = tuple(n for n, _, _ in chain[1:-1])
        self.transitions.append(GeneratedTransition(fname, names[key], names[key2], "grasp", tuple(fw), wps))
        self.transitions.append(GeneratedTransition(bname, names[key2], names[key], "release", tuple(bw),
                                                    wps[::-1]))

    # -- security margins -----------------------------------------------------------------
    def _touches(self, grasps, ways) -> tuple[frozenset, frozenset]:
        return (frozenset((gi, h) for gi, h in enumerate(grasps) if h is not None),
                frozenset((o, k) for o, k in zip(self.objects, ways, strict=True) if k is not None))

    def _geometries(self, model: str) -> frozenset[int]:
        owner = self.robot.model_of_geometry
        return frozenset(g for g in range(self.robot.collision_model.ngeoms) if owner(g) == model)

    def _gripper_geometries(self, gi: int) -> frozenset[int]:
        """The bodies of the gripper's link and of the links below it (HPP: the gripper's
        joint and its children)."""
        g = self.grippers[gi]
        model = self.robot.model
        joint = int(model.frames[self.robot.frame_id(g.link)].parentJoint)
        below = set(model.subtrees[joint]) if joint else {0}
        owner = self.robot.model_of_geometry
        gm = self.robot.collision_model
        return frozenset(k for k in range(gm.ngeoms) if int(gm.geometryObjects[k].parentJoint) in below
                         and owner(k) == g.model)

    def margin_exemptions(self, state: str) -> list[tuple[frozenset[int], frozenset[int]]]:
        """The pairs of geometry sets without security margin in a state (a generated
        state or waypoint): each gripper and the object it grasps, each resting object
        (with the objects its own grippers hold) and its placement's support."""
        grasps, resting = self._touching[state]
        out = [(self._gripper_geometries(gi), self._geometries(self.handles[h].model)) for gi, h in grasps]
        for o, k in resting:
            # the resting object and what it holds itself (the spheres on a resting
            # cylinder's magnets): an assembly rests on the support as a whole
            assembly, todo = {o}, [o]
            while todo:
                m = todo.pop()
                for gi, h in grasps:
                    held = self.handles[h].model
                    if self.grippers[gi].model == m and held not in assembly:
                        assembly.add(held)
                        todo.append(held)
            for sup in self.placement(o, k).support:
                for part in sorted(assembly):
                    out.append((self._geometries(part), self._geometries(sup)))
        return out

    def _apply_margins(self, graph) -> None:
        """Set the security margins of every state and transition of ``graph``; a
        transition has the exemptions of its source and of its target."""
        sm = self.security_margins
        assert sm is not None
        cache: dict[tuple, np.ndarray] = {}

        def margins(*states: str) -> np.ndarray:
            grasps = frozenset().union(*(self._touching[s][0] for s in states))
            resting = frozenset().union(*(self._touching[s][1] for s in states))
            key = (grasps, resting)
            if key not in cache:
                ex = []
                for s in states:
                    ex += self.margin_exemptions(s)
                cache[key] = sm.pair_margins(self.robot, ex)
                cache[key].flags.writeable = False
            return cache[key]

        for st in graph.states:
            st.margins = margins(st.name)
        for t in graph.transitions:
            t.margins = margins(t.source.name, t.target.name)

    # -- inspection -----------------------------------------------------------------------
    def summary(self) -> str:
        """States and transitions, one a line (waypoints and sub-transitions indented)."""
        lines = [f"{sum(not s.waypoint for s in self.states)} states, "
                 f"{len(self.transitions)} transitions"]
        for s in self.states:
            if not s.waypoint:
                lines.append(f"state {s.name}")
        for t in self.transitions:
            lines.append(f"{t.kind:8s} {t.name}: {t.source} -> {t.target}")
            for w in t.waypoints:
                lines.append(f"           via {w}")
        return "\n".join(lines)
