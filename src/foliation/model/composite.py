"""The composite robot: several robots, objects and obstacles in one kinematic model.

Each model is loaded from a URDF file (and optionally an SRDF file), its joint, frame and
geometry names are prefixed with ``NAME/``, and it is appended to one pinocchio
:class:`pinocchio.Model` with its collision geometry in one
:class:`pinocchio.GeometryModel`. Every root joint hangs from the world; configurations
list the joints of the models in the order the models were given.

Obstacles declared without a URDF (:mod:`foliation.model.obstacles`: primitives, meshes,
point clouds) are appended after the models, each one geometry on the world.

Collision pairs are the pairs of geometries attached to different joints (so at least one
of the two moves: fixed obstacles are never paired with each other, nor with a robot's
fixed base), minus the SRDF ``disable_collisions`` pairs of each model. No pair between
two different models is ever dropped by a kinematic rule.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from foliation.errors import ModelError, UnknownNameError, show_numbers
from foliation.model.resources import package_dirs, resolve
from foliation.model.srdf import read_disabled_collisions

if TYPE_CHECKING:
    from foliation.model.obstacles import ObstacleSpec

__all__ = ["ModelSpec", "CollisionPair", "CompositeRobot", "ROOT_JOINTS", "MODEL_KINDS"]

log = logging.getLogger(__name__)

ROOT_JOINTS = ("anchor", "freeflyer", "planar")
"""Root joint types: ``anchor`` (fixed to the world), ``freeflyer`` (6 dof), ``planar``."""

MODEL_KINDS = ("robot", "object", "environment")
"""``environment`` models are obstacles: always anchored."""


def as_se3(value, what: str = "placement") -> pin.SE3:
    """A copy of a ``pinocchio.SE3``, or the pose ``[x, y, z, qx, qy, qz, qw]`` (unit
    quaternion, to 1e-6; normalized exactly) as one.

    Raises:
        ModelError: not 7 finite numbers, or a quaternion that is not unit; the message
            calls the value ``what``.
    """
    if isinstance(value, pin.SE3):
        return pin.SE3(value)
    p = np.asarray(value, dtype=float).reshape(-1)
    if p.shape != (7,) or not np.all(np.isfinite(p)):
        raise ModelError(f"a {what} is a pinocchio.SE3 or [x, y, z, qx, qy, qz, qw] (7 finite numbers), "
                         f"got {show_numbers(p)}")
    n = np.linalg.norm(p[3:])
    if abs(n - 1.0) > 1e-6:
        raise ModelError(f"the quaternion of {what} {show_numbers(p)} is not normalized (norm {n:.6g})")
    p[3:] /= n
    return pin.XYZQUATToSE3(p)


@dataclass(frozen=True)
class ModelSpec:
    """One model of the composite robot.

    Attributes:
        name: prefix of the model's joint, frame and geometry names (``ur5`` gives
            ``ur5/shoulder_pan_joint``). Must be non-empty and contain no ``/``.
        urdf: URDF file: a path (relative to ``base``) or a ``package://`` URI.
        srdf: optional SRDF file, same conventions; its ``disable_collisions`` apply.
        root_joint: ``anchor``, ``freeflyer`` or ``planar``.
        placement: pose of the model's root in the world, [x, y, z, qx, qy, qz, qw] or a
            :class:`pinocchio.SE3`. For a free-flyer, the pose its configuration is
            relative to.
        kind: ``robot``, ``object`` or ``environment`` (obstacles, always anchored).
        base: folder against which relative file paths are resolved.
    """

    name: str
    urdf: str | Path
    srdf: str | Path | None = None
    root_joint: str = "anchor"
    placement: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    kind: str = "robot"
    base: str | Path | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ModelError(f"a model name is a non-empty string without '/', got {self.name!r}")
        if self.root_joint not in ROOT_JOINTS:
            raise ModelError(
                f"model {self.name!r}: root_joint must be one of {', '.join(ROOT_JOINTS)}, "
                f"got {self.root_joint!r}")
        if self.kind not in MODEL_KINDS:
            raise ModelError(
                f"model {self.name!r}: kind must be one of {', '.join(MODEL_KINDS)}, got {self.kind!r}")
        if self.kind == "environment" and self.root_joint != "anchor":
            raise ModelError(f"model {self.name!r}: an environment model is fixed (root_joint anchor)")
        M = as_se3(self.placement)
        object.__setattr__(self, "placement", tuple(float(x) for x in pin.SE3ToXYZQUAT(M)))

    @property
    def placement_se3(self) -> pin.SE3:
        """Placement as a :class:`pinocchio.SE3` (a copy)."""
        return pin.XYZQUATToSE3(np.array(self.placement))


@dataclass(frozen=True)
class CollisionPair:
    """A pair of collision geometries that is checked.

    Attributes:
        index: index of the pair in the geometry model's ``collisionPairs``.
        first, second: geometry names (prefixed), e.g. ``ur5/forearm_link_0``.
        first_link, second_link: names of the links (frames) the geometries are attached to.
        first_joint, second_joint: indices of the joints that carry them (0: the world).
    """

    index: int
    first: str
    second: str
    first_link: str
    second_link: str
    first_joint: int
    second_joint: int

    def __str__(self) -> str:
        return f"{self.first} / {self.second}"


def _load_one(spec: ModelSpec, extra_dirs: Sequence[str | Path]):
    urdf = resolve(spec.urdf, spec.base, extra_dirs, what=f"URDF of model {spec.name!r}")
    srdf = None
    if spec.srdf is not None:
        srdf = resolve(spec.srdf, spec.base, extra_dirs, what=f"SRDF of model {spec.name!r}")
    dirs = [str(d) for d in package_dirs(extra_dirs)] + [str(urdf.parent)]
    try:
        if spec.root_joint == "anchor":
            m = pin.buildModelFromUrdf(str(urdf))
        else:
            jm = pin.JointModelFreeFlyer() if spec.root_joint == "freeflyer" else pin.JointModelPlanar()
            m = pin.buildModelFromUrdf(str(urdf), jm, "root_joint")
        col = pin.buildGeomFromUrdf(m, str(urdf), pin.COLLISION, package_dirs=dirs)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{urdf}: cannot load URDF of model {spec.name!r}: {exc}") from None
    try:
        vis = pin.buildGeomFromUrdf(m, str(urdf), pin.VISUAL, package_dirs=dirs)
    except (RuntimeError, ValueError) as exc:
        log.warning("%s: visual geometry not loaded (%s); showing collision geometry instead",
                    urdf, str(exc).splitlines()[0] if str(exc) else exc)
        vis = col.copy()
    prefix = spec.name + "/"
    for i in range(1, m.njoints):
        m.names[i] = prefix + m.names[i]
    for i in range(1, m.nframes):
        m.frames[i].name = prefix + m.frames[i].name
    for gm in (col, vis):
        for go in gm.geometryObjects:
            go.name = prefix + go.name
    return urdf, srdf, m, col, vis


class CompositeRobot:
    """Robots, objects and obstacles merged into one kinematic and geometric model.

    Build it with :meth:`build`. The pinocchio objects are public for reading
    (``model``, ``collision_model``, ``visual_model``); do not add or remove joints or
    geometries after construction.

    Attributes:
        specs: the model specifications, in order.
        obstacles: the obstacles declared without a URDF, in order.
        model: the merged :class:`pinocchio.Model`.
        collision_model: merged collision :class:`pinocchio.GeometryModel` with its
            collision pairs set.
        visual_model: merged visual geometry (collision geometry where visual meshes are
            missing).
        collision_pairs: the checked pairs, in the order of ``collision_model.collisionPairs``.
    """

    def __init__(self, specs: Sequence[ModelSpec], model: pin.Model,
                 collision_model: pin.GeometryModel, visual_model: pin.GeometryModel,
                 joint_owner: list[str], geometry_owner: list[str],
                 disabled: set[tuple[str, str]], obstacles: Sequence[ObstacleSpec] = ()):
        self.specs = tuple(specs)
        self.obstacles = tuple(obstacles)
        self.model = model
        self.collision_model = collision_model
        self.visual_model = visual_model
        self._joint_owner = joint_owner
        self._geometry_owner = geometry_owner
        self._build_pairs(disabled)

    # -- construction -------------------------------------------------------------------
    @classmethod
    def build(cls, specs: Iterable[ModelSpec], package_dirs: Sequence[str | Path] = (),
              obstacles: Iterable[ObstacleSpec] = ()) -> CompositeRobot:
        """Load and merge models, then add the obstacles.

        Args:
            specs: the models, in configuration order. Names must be unique.
            package_dirs: extra folders where ``package://`` URIs are looked up.
            obstacles: obstacles declared without a URDF (names unique among the models
                and the obstacles); each is added to the collision model if its
                ``collision`` flag is set and to the visual model if ``visual`` is.

        Raises:
            ModelError: a file is missing or unreadable, or two models or obstacles share
                a name (``model`` names the model or the obstacle).
        """
        specs = list(specs)
        obstacles = list(obstacles)
        if not specs:
            raise ModelError("a composite robot needs at least one model")
        names = [s.name for s in specs] + [o.name for o in obstacles]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ModelError(f"model and obstacle names must be unique; repeated: {', '.join(dup)}",
                             model=dup[0])
        model = pin.Model()
        model_v = pin.Model()  # same kinematic tree, carries the visual geometry
        col = pin.GeometryModel()
        vis = pin.GeometryModel()
        joint_owner = [""]
        disabled: set[tuple[str, str]] = set()
        for spec in specs:
            try:
                _, srdf, m, c, v = _load_one(spec, package_dirs)
                pairs = read_disabled_collisions(srdf) if srdf is not None else []
            except ModelError as exc:
                raise ModelError(str(exc), model=spec.name) from None
            model, col = pin.appendModel(model, m, col, c, 0, spec.placement_se3)
            model_v, vis = pin.appendModel(model_v, m, vis, v, 0, spec.placement_se3)
            joint_owner += [spec.name] * (m.njoints - 1)
            for a, b in pairs:
                disabled.add((spec.name + "/" + a, spec.name + "/" + b))
        if obstacles:
            from foliation.model.obstacles import obstacle_geometry, obstacle_object

            for o in obstacles:
                go = obstacle_object(o, obstacle_geometry(o, package_dirs))
                if o.collision:
                    col.addGeometryObject(go)
                if o.visual:
                    vis.addGeometryObject(pin.GeometryObject(go))
        # owners by name (``model/geometry``): appendModel does not keep the load order
        # of the geometries
        by_length = sorted(names, key=len, reverse=True)
        geometry_owner = [next((n for n in by_length if g.name.startswith(n + "/")), "")
                          for g in col.geometryObjects]
        model.name = "composite"
        return cls(specs, model, col, vis, joint_owner, geometry_owner, disabled, obstacles)

    def _build_pairs(self, disabled: set[tuple[str, str]]) -> None:
        gm = self.collision_model
        gm.removeAllCollisionPairs()
        objs = list(gm.geometryObjects)
        links = [self.model.frames[o.parentFrame].name for o in objs]
        known_links = set(links)
        for a, b in sorted(disabled):
            if a not in known_links or b not in known_links:
                log.debug("SRDF disable_collisions %s / %s names a link without geometry", a, b)
        pairs: list[CollisionPair] = []
        for i in range(len(objs)):
            for j in range(i + 1, len(objs)):
                if objs[i].parentJoint == objs[j].parentJoint:
                    continue
                if (links[i], links[j]) in disabled or (links[j], links[i]) in disabled:
                    continue
                gm.addCollisionPair(pin.CollisionPair(i, j))
                pairs.append(CollisionPair(
                    index=len(pairs), first=objs[i].name, second=objs[j].name,
                    first_link=links[i], second_link=links[j],
                    first_joint=int(objs[i].parentJoint), second_joint=int(objs[j].parentJoint)))
        self.collision_pairs: tuple[CollisionPair, ...] = tuple(pairs)

    # -- names --------------------------------------------------------------------------
    @property
    def joint_names(self) -> list[str]:
        """Names of the moving joints, in configuration order (without ``universe``)."""
        return list(self.model.names)[1:]

    @property
    def frame_names(self) -> list[str]:
        """Names of all frames."""
        return [f.name for f in self.model.frames]

    def joint_id(self, name: str) -> int:
        """Index of a joint in ``model``; raises :class:`UnknownNameError` with close matches."""
        if name in ("universe", "world"):
            return 0
        if not self.model.existJointName(name):
            raise UnknownNameError("joint", name, self.joint_names)
        return int(self.model.getJointId(name))

    def frame_id(self, name: str) -> int:
        """Index of a frame in ``model``; raises :class:`UnknownNameError` with close matches."""
        if name in ("universe", "world"):
            return 0
        if not self.model.existFrame(name):
            raise UnknownNameError("frame", name, self.frame_names)
        return int(self.model.getFrameId(name))

    def model_of_joint(self, joint_id: int) -> str:
        """Name of the model a joint belongs to (``""`` for the world)."""
        return self._joint_owner[joint_id]

    def model_of_geometry(self, geometry_id: int) -> str:
        """Name of the model (or obstacle) a collision geometry belongs to."""
        return self._geometry_owner[geometry_id]

    def spec(self, name: str) -> ModelSpec:
        """The specification of model ``name``."""
        for s in self.specs:
            if s.name == name:
                return s
        raise UnknownNameError("model", name, [s.name for s in self.specs])

    def __repr__(self) -> str:
        return (f"CompositeRobot(models={[s.name for s in self.specs]}, nq={self.model.nq}, "
                f"nv={self.model.nv}, geometries={self.collision_model.ngeoms}, "
                f"pairs={len(self.collision_pairs)})")

