#!/usr/bin/env python3
"""Solve ONE benchmark problem with HPP 9.0.2 (pyhpp) and print ONE JSON line on stdout.

Run it with the python of the HPP virtual environment made by ``setup_hpp.sh``::

    VENV/bin/python benchmarks/hpp/hpp_solve.py --problem ur5-obstacles --seed 3 \
        --planner birrt --validation discretized --step 0.05 --cpu-budget 10

The script re-executes itself once with ``LD_LIBRARY_PATH`` (the venv's
``site-packages/cmeel.prefix/lib``) and ``ROS_PACKAGE_PATH`` (its ``share`` folder, so that
``package://example-robot-data/...`` resolves) set, so the caller needs no environment.

Timing covers the planning only (``startSolve`` to ``finishSolve``), not the loading of the
models. The planner is driven step by step (``oneStep``) and stopped as soon as the CPU time
of this process (``time.process_time``) reaches the budget: HPP's own ``timeOut`` is wall
clock. A run stopped by the budget reports ``solved: false`` and ``cpu_time_s`` equal to the
budget (the CPU time really used is in ``cpu_time_used_s``). ``path_length`` is the
planner's raw path; after a solve, HPP's random shortcut (``--optimizer``, default
parameters) is run on it, timed apart (``optimization_cpu_s``, not in ``cpu_time_s``), and
gives ``path_length_optimized`` (``--no-optimize`` skips it). Then (``measurement_cpu_s``,
which callers take out of the whole process's CPU) the raw and optimized paths are
re-checked at ``--check-samples`` evenly spaced parameters, which also give the arm's
joint-space length (``arm_length_rad``, the metric ``ours_solve.py`` computes the same way)
and the raw path's largest excursion past a joint bound (``raw_bound_excursion``).
Everything HPP prints goes to stderr; stdout only carries the JSON line.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import sys
import sysconfig
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
from metrics import path_metrics  # noqa: E402  (the same metric on both sides)

REPO_ROOT = os.path.dirname(os.path.dirname(HERE))
SCENES = os.path.join(REPO_ROOT, "src", "foliation", "problems", "data", "scenes")
# The same scene files ship with the course data kept in shared/ (used as a fallback).
SCENES_FALLBACK = os.path.normpath(
    os.path.join(REPO_ROOT, "..", "shared", "reference", "hpp-practicals", "urdf")
)

PROBLEMS = ("ur5-obstacles", "grasp-ball", "grasp-ball-in-box", "grasp-ball-factory",
            "grasp-ball-in-box-factory", "ur3-spheres", "ur3-three-spheres", "construction-set")
# Step of the Progressive path projector when --projector-step is not given: as in HPP's
# benchmarks on ur3-spheres (0.01) and construction-set (0.05), 0.1 (the course) elsewhere.
PROJECTOR_STEP = {"ur3-spheres": 0.01, "ur3-three-spheres": 0.01, "construction-set": 0.05}
# Path validation when --validation is not given: HPP's benchmark settings
# (construction-set: Progressive, tolerance 0.02), discretized elsewhere.
DEFAULT_VALIDATION = {"construction-set": ("progressive", 0.02)}
PLANNERS = ("birrt", "diffusing", "manipulation", "states-path-finder")
# Planners of the problems with a constraint graph: HPP's ManipulationPlanner (M-RRT) and
# its StatesPathFinder.
MANIPULATION_PLANNERS = ("manipulation", "states-path-finder")
VALIDATIONS = ("discretized", "dichotomy", "progressive")
_ENV_FLAG = "_FOLIATION_HPP_ENV_READY"


# --------------------------------------------------------------------------------------
# Environment: find the cmeel prefix of this interpreter and re-exec with it on the paths.
# --------------------------------------------------------------------------------------
def cmeel_prefix() -> str:
    return os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix")


def _prepend(var: str, value: str, env: dict) -> None:
    old = env.get(var, "")
    parts = [p for p in old.split(os.pathsep) if p]
    if value not in parts:
        env[var] = os.pathsep.join([value] + parts)


def ensure_environment(hash_seed: int) -> None:
    """Re-exec this script once with the library and package paths that pyhpp needs, and
    with PYTHONHASHSEED set: pyhpp's ConstraintGraphFactory keeps constraint names in
    Python sets, so the order of the constraints of its states and transitions (and with
    it the planner's tree) follows the string hash seed of the process."""
    if os.environ.get(_ENV_FLAG) == "1":
        return
    prefix = cmeel_prefix()
    if not os.path.isdir(os.path.join(prefix, "lib")):
        return  # not the HPP venv: the import below reports it as a JSON error
    env = dict(os.environ)
    _prepend("LD_LIBRARY_PATH", os.path.join(prefix, "lib"), env)
    _prepend("ROS_PACKAGE_PATH", os.path.join(prefix, "share"), env)
    env["PYTHONHASHSEED"] = str(hash_seed)
    env[_ENV_FLAG] = "1"
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, os.path.abspath(__file__)] + sys.argv[1:], env)


def robots_dir() -> str:
    return os.path.join(cmeel_prefix(), "share", "example-robot-data", "robots")


def scene_file(name: str) -> str:
    """Absolute path of a scene URDF/SRDF of the repository (course copy as a fallback)."""
    path = os.path.join(SCENES, name)
    if os.path.exists(path):
        return path
    sub = "srdf" if name.endswith(".srdf") else "urdf"
    fallback = os.path.join(os.path.dirname(SCENES_FALLBACK), sub, name)
    if os.path.exists(fallback):
        return fallback
    raise FileNotFoundError(f"scene file {name} not found in {SCENES}")


# --------------------------------------------------------------------------------------
# Problems. Each builder returns a dict with robot, problem, q_init, q_goal, kinds, info.
# --------------------------------------------------------------------------------------
def validation_tolerance(args) -> float:
    """Tolerance of the continuous validations: 0 for dichotomy (as in the course); the
    progressive one refuses 0, so it defaults to 1 mm."""
    if args.tolerance is not None:
        return args.tolerance
    return 1e-3 if args.validation == "progressive" else 0.0


def make_path_validation(core, robot, args):
    if args.validation == "discretized":
        # The CORBA ProblemSolver's "Discretized" is collision + joint bounds.
        return core.DiscretizedCollisionAndJointBound(robot, args.step)
    if args.validation == "dichotomy":
        return core.Dichotomy(robot, validation_tolerance(args))
    if args.validation == "progressive":
        return core.Progressive(robot, validation_tolerance(args))
    raise ValueError(args.validation)


def build_ur5_obstacles(args):
    import numpy as np
    import pyhpp.core as core
    from pinocchio import SE3
    from pyhpp.pinocchio import Device, urdf

    robot = Device("ur5-obstacles")
    rd = robots_dir()
    urdf.loadModel(
        robot, 0, "ur5", "anchor",
        os.path.join(rd, "ur_description/urdf/ur5_joint_limited_robot.urdf"),
        os.path.join(rd, "ur_description/srdf/ur5_joint_limited_robot.srdf"),
        SE3.Identity(),
    )
    for name in ("obstacles", "table", "wall"):
        # Fixed obstacles: models anchored to the world at identity, no SRDF.
        urdf.loadModel(robot, 0, name, "anchor", scene_file(name + ".urdf"), "", SE3.Identity())

    problem = core.Problem(robot)
    # A new pyhpp Problem checks nothing until these are added.
    problem.addConfigValidation("CollisionValidation")
    problem.addConfigValidation("JointBoundValidation")
    problem.errorThreshold = 1e-4  # unused here (no constraint), set to be defined
    problem.maxIterProjection = 40
    # Problem.pathValidation is a method: call it (assigning the attribute does nothing).
    problem.pathValidation(make_path_validation(core, robot, args))

    q_init = np.array([0.2, -1.57, -1.8, 0.0, 0.8, 0.0])
    q_goal = np.array([1.57, -1.57, -1.8, 0.0, 0.8, 0.0])
    return {
        "robot": robot,
        "problem": problem,
        "graph": None,
        "q_init": q_init,
        "q_goal": q_goal,
        "planners": ("birrt", "diffusing"),
        "collision_pairs": len(robot.geomModel().collisionPairs),
    }


def _load_ur5_ball_ground(name: str, with_box: bool):
    """UR5 with gripper (anchored), the ball (free flyer), the ground, optionally the box."""
    from pinocchio import SE3
    from pyhpp.manipulation import Device, urdf

    robot = Device(name)
    rd = robots_dir()
    urdf.loadModel(
        robot, 0, "ur5", "anchor",
        os.path.join(rd, "ur_description/urdf/ur5_gripper.urdf"),
        os.path.join(rd, "ur_description/srdf/ur5_gripper.srdf"),
        SE3.Identity(),
    )
    urdf.loadModel(
        robot, 0, "pokeball", "freeflyer",
        scene_file("pokeball.urdf"), scene_file("pokeball.srdf"), SE3.Identity(),
    )
    robot.setJointBounds(
        "pokeball/root_joint", [-0.4, 0.4, -0.4, 0.4, -0.1, 2.0] + [-1.0001, 1.0001] * 4
    )
    urdf.loadModel(
        robot, 0, "ground", "anchor",
        scene_file("ground.urdf"), scene_file("ground.srdf"), SE3.Identity(),
    )
    if with_box:
        # The open box of the course: the four thin walls of box.urdf where the course
        # script moves them, an 8 cm open cube centred on (0.3, 0, 0.04); the project ships
        # them already placed (open_box.urdf), the same file foliation loads.
        urdf.loadModel(robot, 0, "box", "anchor", scene_file("open_box.urdf"), "", SE3.Identity())
    return robot


def _transformation(problem, name, joint1, joint2, xyzquat, mask, constant=True):
    """Pose of joint2 in the frame of joint1 ("" = world), x y z qx qy qz qw, masked rows.

    createTransformationConstraint(name, joint1, joint2, frame1, frame2, mask) constrains
    (joint1 * frame1)^-1 (joint2 * frame2); with frame2 = identity, frame1 is the pose of
    joint2 in joint1. Its one-SE3 overload puts the SE3 in frame2 instead (unlike the CORBA
    ProblemSolver's createTransformationConstraint): do not use it.
    """
    import numpy as np
    import pinocchio as pin

    c = problem.createTransformationConstraint(
        name, joint1, joint2, pin.XYZQUATToSE3(np.array(xyzquat, dtype=float)),
        pin.SE3.Identity(), list(mask),
    )
    problem.setConstantRightHandSide(c, constant)
    return c


def _manipulation_problem(args, robot, states, transitions, constraints_of):
    """Problem + constraint graph. states: [(name, [constraints])], most restrictive first;
    transitions: [(name, from, to, containing state, [own constraints])], weight 1."""
    import pyhpp.core as core
    from pyhpp.manipulation import Graph

    problem = constraints_of["problem"]
    graph = Graph("graph", robot, problem)
    made = {}
    for rank, (name, _) in enumerate(states):
        # Higher priority first; creation order is the same order.
        made[name] = graph.createState(name, False, len(states) - rank)
    for name, cons in states:
        graph.addNumericalConstraintsToState(made[name], [constraints_of[c] for c in cons])
    for name, src, dst, inside, cons in transitions:
        t = graph.createTransition(made[src], made[dst], name, 1, made[inside])
        if cons:
            graph.addNumericalConstraintsToTransition(t, [constraints_of[c] for c in cons])
    graph.maxIterations(40)
    graph.errorThreshold(1e-4)
    _initialize_graph(problem, graph, core, robot, args)
    return graph, made


def _initialize_graph(problem, graph, core, robot, args) -> None:
    """Path validation and projector, then ``graph.initialize()`` (the transitions build
    their own validations from the problem's, so these come first), and the graph set on
    the problem."""
    from pyhpp.manipulation import ProgressiveProjector

    problem.pathValidation(make_path_validation(core, robot, args))
    problem.pathProjector(
        ProgressiveProjector(problem.distance(), problem.steeringMethod(), args.projector_step)
    )
    graph.initialize()
    problem.constraintGraph(graph)


# --drop-gripper-object-pairs: set by main() before the problem is built.
DROP_GRIPPER_OBJECT_PAIRS = False
DROPPED_PAIRS = None  # how many pairs drop_gripper_object_pairs removed


def drop_gripper_object_pairs(robot) -> int:
    """Remove the collision pairs between the geometries of the gripper's joint (the
    wrist's last joint, which carries the fingers) and those of the objects (free-flyer
    root joints). UNSOUND: the gripper may then pass through an object anywhere, not only
    while holding it; it brackets what per-transition pairs (which pyhpp 9.0.2 cannot set)
    would save. Returns the number of pairs removed. Must run before the problem is made
    (its CollisionValidation copies the pairs)."""
    import pinocchio as pin

    model, gm = robot.model(), robot.geomModel()
    gripper = {j for j in range(model.njoints) if model.names[j].endswith("/wrist_3_joint")}
    objects = {j for j in range(model.njoints) if model.names[j].endswith("/root_joint")
               and model.joints[j].nq == 7}
    drop = []
    for cp in gm.collisionPairs:
        a = gm.geometryObjects[cp.first].parentJoint
        b = gm.geometryObjects[cp.second].parentJoint
        if (a in gripper and b in objects) or (b in gripper and a in objects):
            drop.append(pin.CollisionPair(cp.first, cp.second))
    for cp in drop:
        gm.removeCollisionPair(cp)
    return len(drop)


def _new_manipulation_problem(robot):
    from pyhpp.manipulation import Problem

    global DROPPED_PAIRS
    if DROP_GRIPPER_OBJECT_PAIRS:
        DROPPED_PAIRS = drop_gripper_object_pairs(robot)
    problem = Problem(robot)
    # A new pyhpp Problem checks nothing until these are added, and its projection
    # parameters start uninitialised.
    problem.addConfigValidation("CollisionValidation")
    problem.addConfigValidation("JointBoundValidation")
    problem.errorThreshold = 1e-4
    problem.maxIterProjection = 40
    return problem


BALL_IN_GRIPPER = (0.0, 0.137, 0.0, 0.5, 0.5, -0.5, 0.5)  # ball in ur5/wrist_3_joint
BALL_ON_GROUND = (0.0, 0.0, 0.025, 0.0, 0.0, 0.0, 1.0)
Q0_GRASP_BALL = (0, -1.57, 1.57, 0, 0, 0, 0.3, 0, 0.025, 0, 0, 0, 1)


def _init_and_goal(graph, state, goal_ball_y=0.2):
    import numpy as np

    q0 = np.array(Q0_GRASP_BALL, dtype=float)
    ok_i, q_init, err_i = graph.applyStateConstraints(state, q0)
    qg = q0.copy()
    qg[7] = goal_ball_y
    ok_g, q_goal, err_g = graph.applyStateConstraints(state, qg)
    if not (ok_i and ok_g):
        raise RuntimeError(f"projection onto placement failed (errors {err_i}, {err_g})")
    return np.array(q_init), np.array(q_goal)


def build_grasp_ball(args):
    robot = _load_ur5_ball_ground("ur5-pokeball", with_box=False)
    problem = _new_manipulation_problem(robot)
    F, T = False, True
    cons = {
        "problem": problem,
        "grasp": _transformation(problem, "grasp", "ur5/wrist_3_joint", "pokeball/root_joint",
                                 BALL_IN_GRIPPER, [T] * 6),
        "placement": _transformation(problem, "placement", "", "pokeball/root_joint",
                                     BALL_ON_GROUND, [F, F, T, T, T, F]),
        "placement/complement": _transformation(
            problem, "placement/complement", "", "pokeball/root_joint", BALL_ON_GROUND,
            [T, T, F, F, F, T], constant=False),
    }
    states = [("grasp", ["grasp"]), ("placement", ["placement"])]
    transitions = [
        ("transit", "placement", "placement", "placement", ["placement/complement"]),
        ("grasp-ball", "placement", "grasp", "placement", ["placement/complement"]),
        ("transfer", "grasp", "grasp", "grasp", []),
        ("release-ball", "grasp", "placement", "grasp", []),
    ]
    graph, made = _manipulation_problem(args, robot, states, transitions, cons)
    q_init, q_goal = _init_and_goal(graph, made["placement"])
    return _manipulation_entry(robot, problem, graph, q_init, q_goal)


PREGRASP_IN_BOX = (0.0, 0.237, 0.0, 0.5, 0.5, -0.5, 0.5)  # gripperAboveBall of the YAML
BALL_ABOVE_GROUND_IN_BOX = (0.0, 0.0, 0.125, 0.0, 0.0, 0.0, 1.0)  # ballAboveGround (z row)


def build_grasp_ball_in_box(args):
    """The harder course exercise: the ball starts in the open box; five-state graph,
    posed as our ``grasp-ball-in-box.yaml``: pregrasp 10 cm back along the approach axis,
    the ball lifted to z = 0.125, no complement on the lift transitions."""
    robot = _load_ur5_ball_ground("ur5-pokeball-box", with_box=True)
    problem = _new_manipulation_problem(robot)
    F, T = False, True
    ball = "pokeball/root_joint"
    cons = {
        "problem": problem,
        "grasp": _transformation(problem, "grasp", "ur5/wrist_3_joint", ball,
                                 BALL_IN_GRIPPER, [T] * 6),
        "placement": _transformation(problem, "placement", "", ball, BALL_ON_GROUND,
                                     [F, F, T, T, T, F]),
        "placement/complement": _transformation(
            problem, "placement/complement", "", ball, BALL_ON_GROUND, [T, T, F, F, F, T],
            constant=False),
        # As grasp-ball-in-box.yaml: the gripper 10 cm further back along the approach
        # axis than in the grasp (0.137 + 0.1).
        "gripper-above-ball": _transformation(
            problem, "gripper-above-ball", "ur5/wrist_3_joint", ball,
            PREGRASP_IN_BOX, [T] * 6),
        # The ball held 12.5 cm above the ground, level (z, rx, ry), x, y, rz free.
        "ball-above-ground": _transformation(
            problem, "ball-above-ground", "", ball, BALL_ABOVE_GROUND_IN_BOX,
            [F, F, T, T, T, F]),
    }
    states = [  # most restrictive first
        ("grasp-placement", ["grasp", "placement"]),
        ("gripper-above-ball", ["placement", "gripper-above-ball"]),
        ("ball-above-ground", ["grasp", "ball-above-ground"]),
        ("placement", ["placement"]),
        ("grasp", ["grasp"]),
    ]
    # take-ball-up / put-ball-down carry no complement (as grasp-ball-in-box.yaml): the
    # lift is not held vertical.
    pc, bc = ["placement/complement"], []
    transitions = [
        ("transit", "placement", "placement", "placement", pc),
        ("approach-ball", "placement", "gripper-above-ball", "placement", pc),
        ("move-gripper-away", "gripper-above-ball", "placement", "placement", pc),
        ("grasp-ball", "gripper-above-ball", "grasp-placement", "placement", pc),
        ("move-gripper-up", "grasp-placement", "gripper-above-ball", "placement", pc),
        ("take-ball-up", "grasp-placement", "ball-above-ground", "grasp", bc),
        ("put-ball-down", "ball-above-ground", "grasp-placement", "grasp", bc),
        ("take-ball-away", "ball-above-ground", "grasp", "grasp", []),
        ("approach-ground", "grasp", "ball-above-ground", "grasp", []),
        ("transfer", "grasp", "grasp", "grasp", []),
    ]
    graph, made = _manipulation_problem(args, robot, states, transitions, cons)
    q_init, q_goal = _init_and_goal(graph, made["placement"])
    return _manipulation_entry(robot, problem, graph, q_init, q_goal)


# --------------------------------------------------------------------------------------
# Problems whose graph is made by HPP's ConstraintGraphFactory (pyhpp's Python factory,
# pyhpp/manipulation/constraint_graph_factory.py), as HPP's own scripts use it.
# --------------------------------------------------------------------------------------
def _factory_graph(args, robot, problem, grippers, objects, handles, contacts, env_contacts,
                   constraints=None, preplacement=None, preplace_guide=False, after=None,
                   possible_grasps=None, after_factory=None):
    """Graph generated by ConstraintGraphFactory, then validation, projector, initialize.

    grippers: gripper names; objects: object names; handles / contacts: one list per
    object; env_contacts: environment contact surfaces; constraints: name -> constraint
    given to the factory (placements of objects with no contact surface);
    preplacement: object -> preplacement distance; preplace_guide: keep the placement
    complement on the sub-transition grasp-while-placed -> preplacement; after(graph):
    edits made once the graph is generated (before initialize); possible_grasps: gripper
    -> handles (HPP's setPossibleGrasps); after_factory(graph, factory): the same, given
    the factory too (security margins)."""
    import pyhpp.core as core
    from pyhpp.manipulation import Graph
    from pyhpp.manipulation.constraint_graph_factory import ConstraintGraphFactory

    graph = Graph("graph", robot, problem)
    graph.maxIterations(40)
    graph.errorThreshold(1e-4)
    factory = ConstraintGraphFactory(graph, dict(constraints or {}))
    factory.setGrippers(list(grippers))
    factory.setObjects(list(objects), [list(h) for h in handles], [list(c) for c in contacts])
    if env_contacts:
        factory.environmentContacts(list(env_contacts))
    for obj, distance in (preplacement or {}).items():
        factory.setPreplacementDistance(obj, distance)
    factory.setPreplaceGuide(bool(preplace_guide))
    if possible_grasps is not None:
        factory.setPossibleGrasps(dict(possible_grasps))
    factory.generate()
    if after is not None:
        after(graph)
    if after_factory is not None:
        after_factory(graph, factory)
    _initialize_graph(problem, graph, core, robot, args)
    return graph, factory


def _manipulation_entry(robot, problem, graph, q_init, q_goal, factory=None, **extra) -> dict:
    """What a manipulation problem's builder returns: the HPP objects, the query, the
    planners, the collision pairs, the graph's counts (a factory graph) and ``extra``."""
    import numpy as np

    out = {"robot": robot, "problem": problem, "graph": graph,
           "q_init": np.array(q_init, dtype=float), "q_goal": np.array(q_goal, dtype=float),
           "planners": MANIPULATION_PLANNERS,
           "collision_pairs": len(robot.geomModel().collisionPairs)}
    if factory is not None:
        out["graph_counts"] = _graph_counts(graph, factory)
    return {**out, **extra}


def _graph_counts(graph, factory) -> dict:
    """States and transitions of a generated graph (waypoints and sub-transitions apart)."""
    names = list(graph.getStateNames())
    main_states = [s.name for s in factory.states.values()]
    transitions = list(graph.getTransitionNames())
    return {
        "states": len(main_states),
        "waypoint_states": len(names) - len(main_states),
        # loops + the two directions of each grasp (factory.transitions holds name pairs)
        "transitions": len(main_states) + 2 * len(factory.transitions),
        "graph_transitions_total": len(transitions),
        "level_set_transitions": sum(t.endswith("_ls") for t in transitions),
    }


def _grasp_ball_factory(args, name, with_box, handle_clearance=None, preplace=0.05):
    robot = _load_ur5_ball_ground(name, with_box=with_box)
    if handle_clearance is not None:
        # robot.handles() returns the device's handles: the change is seen by the factory.
        robot.handles()["pokeball/handle"].clearance = handle_clearance
    problem = _new_manipulation_problem(robot)
    graph, factory = _factory_graph(
        args, robot, problem, ["ur5/gripper"], ["pokeball"], [["pokeball/handle"]],
        [["pokeball/bottom"]], ["ground/surface"], preplacement={"pokeball": preplace},
        # Our factory keeps the placement complement between grasp-while-placed and
        # preplacement (the ball goes straight up); HPP's factory does when asked.
        preplace_guide=True)
    free = graph.getState("free")
    q_init, q_goal = _init_and_goal(graph, free)
    return _manipulation_entry(robot, problem, graph, q_init, q_goal, factory,
                               handle_clearance=robot.handles()["pokeball/handle"].clearance)


def build_grasp_ball_factory(args):
    """grasp-ball with the graph of ConstraintGraphFactory: the UR5's gripper, the ball's
    handle and contact surface (pokeball.srdf), the ground's contact surface."""
    return _grasp_ball_factory(args, "ur5-pokeball-factory", with_box=False)


def build_grasp_ball_in_box_factory(args):
    """grasp-ball-in-box with the factory graph: handle clearance 0.07 (pregrasp 0.03 +
    0.07 = 10 cm back), preplacement 10 cm, as our grasp-ball-in-box-factory.yaml."""
    return _grasp_ball_factory(args, "ur5-pokeball-box-factory", with_box=True,
                               handle_clearance=0.07, preplace=0.1)


UR3_SPHERES_Q_INIT = (math.pi / 6, -math.pi / 2, math.pi / 2, 0, 0, 0,
                      0.2, 0, 0.02, 0, 0, 0, 1, 0.3, 0, 0.02, 0, 0, 0, 1)


def _level_placements(problem, objects, z: float, pre_z: float) -> dict:
    """Each object's placement (level, at height ``z``: z, roll, pitch constant), its
    complement (x, y, yaw parameterizable) and its preplacement (at ``pre_z``), as HPP's
    benchmarks give them: ``place_OBJ``, ``place_OBJ/complement``, ``preplace_OBJ``."""
    F, T = False, True
    cons = {}
    for obj in objects:
        joint = obj + "/root_joint"
        placed = (0.0, 0.0, z, 0.0, 0.0, 0.0, 1.0)
        cons["place_" + obj] = _transformation(problem, "place_" + obj, "", joint, placed,
                                               [F, F, T, T, T, F])
        cons["place_" + obj + "/complement"] = _transformation(
            problem, "place_" + obj + "/complement", "", joint, placed, [T, T, F, F, F, T],
            constant=False)
        cons["preplace_" + obj] = _transformation(
            problem, "preplace_" + obj, "", joint, (0.0, 0.0, pre_z, 0.0, 0.0, 0.0, 1.0),
            [F, F, T, T, T, F])
    return cons


def _register_holds(graph, robot, cons: dict, objects, z: float) -> None:
    """Placement + complement = the object's pose: registered with an explicit locked
    joint, as HPP's benchmarks do."""
    import numpy as np
    from pyhpp.constraints import ComparisonType, ComparisonTypes, LockedJoint

    for obj in objects:
        cts = ComparisonTypes()
        cts[:] = (ComparisonType.Equality, ComparisonType.Equality,
                  ComparisonType.EqualToZero, ComparisonType.EqualToZero,
                  ComparisonType.EqualToZero, ComparisonType.Equality)
        hold = LockedJoint(robot, obj + "/root_joint", np.array([0, 0, z, 0, 0, 0, 1.0]), cts)
        graph.registerConstraints(cons["place_" + obj], cons["place_" + obj + "/complement"], hold)


def _ur3_spheres(args, name, n_spheres, q_init, q_goal):
    """UR3 of example-robot-data and ``n_spheres`` construction-set spheres ``sphere0``,
    ``sphere1``, ...: the same models, bounds, handle mask, placements and graph for
    every sphere (HPP's ur3-spheres benchmark, hpp-python
    tests/integration/ur3-spheres.py, with any number of spheres)."""
    import numpy as np
    from pinocchio import SE3
    from pyhpp.manipulation import Device, urdf

    robot = Device(name)
    rd = robots_dir()
    urdf.loadModel(
        robot, 0, "ur3", "anchor",
        os.path.join(rd, "ur_description/urdf/ur3_gripper.urdf"),
        os.path.join(rd, "ur_description/srdf/ur3_gripper.srdf"),
        SE3.Identity(),
    )
    objects = [f"sphere{i}" for i in range(n_spheres)]
    for obj in objects:
        urdf.loadModel(
            robot, 0, obj, "freeflyer", scene_file("construction_set/sphere.urdf"),
            scene_file("construction_set/sphere.srdf"), SE3.Identity(),
        )
        robot.setJointBounds(obj + "/root_joint",
                             [-1.0, 1.0, -1.0, 1.0, -0.1, 1.0] + [-1.0001, 1.0001] * 4)
    urdf.loadModel(
        robot, 0, "ground", "anchor", scene_file("construction_set/ground.urdf"),
        scene_file("construction_set/ground.srdf"), SE3.Identity(),
    )
    robot.setJointBounds("ur3/shoulder_pan_joint", [-math.pi, 4.0])
    robot.setJointBounds("ur3/shoulder_lift_joint", [-math.pi, 0.0])
    robot.setJointBounds("ur3/elbow_joint", [-2.6, 2.6])
    for obj in objects:
        # Rotation about the handle's x axis (the approach axis) left free.
        robot.handles()[obj + "/handle"].mask = [True, True, True, False, True, True]
    problem = _new_manipulation_problem(robot)

    cons = _level_placements(problem, objects, 0.02, 0.1)

    def after(graph):
        _register_holds(graph, robot, cons, objects, 0.02)
        # As HPP's benchmark: the placement complement on the sub-transitions between
        # grasp-while-placed and preplacement (the sphere goes straight up and down).
        for i, obj in enumerate(objects):
            for tname in (f"ur3/gripper > {obj}/handle | f_23",
                          f"ur3/gripper < {obj}/handle | 0-{i}_32"):
                graph.addNumericalConstraintsToTransition(
                    graph.getTransition(tname), [cons["place_" + obj + "/complement"]])

    graph, factory = _factory_graph(
        args, robot, problem, ["ur3/gripper"], objects, [[o + "/handle"] for o in objects],
        [[] for _ in objects], [], constraints=cons, after=after)
    return _manipulation_entry(robot, problem, graph, q_init, q_goal, factory,
                               handle_mask=[bool(b) for b in robot.handles()["sphere0/handle"].mask])


def build_ur3_spheres(args):
    """HPP's ur3-spheres benchmark (hpp-python tests/integration/ur3-spheres.py): the UR3
    of example-robot-data swaps two construction-set spheres; placements given as
    constraints (the spheres have no contact surface), graph by ConstraintGraphFactory."""
    q_init = UR3_SPHERES_Q_INIT
    q_goal = q_init[:6] + q_init[13:20] + q_init[6:13]
    return _ur3_spheres(args, "ur3-spheres", 2, q_init, q_goal)


# Spheres at (0.2, 0), (0.3, 0), (0.25, 0.1), all at z = 0.02, level; moved around a cycle
# (sphere0 to sphere1's place, sphere1 to sphere2's, sphere2 to sphere0's), as foliation's
# ur3-three-spheres.yaml.
_UR3_ARM = (math.pi / 6, -math.pi / 2, math.pi / 2, 0, 0, 0)
_LEVEL = (0.02, 0, 0, 0, 1)
UR3_THREE_SPHERES_Q_INIT = _UR3_ARM + (0.2, 0) + _LEVEL + (0.3, 0) + _LEVEL + (0.25, 0.1) + _LEVEL
UR3_THREE_SPHERES_Q_GOAL = _UR3_ARM + (0.3, 0) + _LEVEL + (0.25, 0.1) + _LEVEL + (0.2, 0) + _LEVEL


def build_ur3_three_spheres(args):
    """ur3-spheres with a third sphere (sphere2, same model, handle mask and placements):
    the three spheres moved around a cycle, so one must first be put down elsewhere;
    start and goal of foliation's ur3-three-spheres.yaml (not projected)."""
    return _ur3_spheres(args, "ur3-three-spheres", 3, UR3_THREE_SPHERES_Q_INIT,
                        UR3_THREE_SPHERES_Q_GOAL)


CS_ARM = (math.pi / 6, -math.pi / 2, math.pi / 2, 0, 0, 0)
CS_Q_INIT = CS_ARM + CS_ARM + (0, -0.08, 0.025, 0, 0, 0, 1, -0.05, -0.16, 0.025, 0, 0, 0, 1,
                               0.45, -0.16, 0.025, 0, 0, 0, 1, 0.5, -0.08, 0.025, 0, 0, 0, 1)
_C = math.sqrt(2) / 2
CS_Q_GOAL = CS_ARM + CS_ARM + (-0.06202136144745322, -0.15, 0.025, _C, 0, -_C, 0,
                               0.06202136144745322, -0.15, 0.025, _C, 0, _C, 0,
                               0, -0.15, 0.025, 0, 0, 0, 1, 0.5, -0.08, 0.025, 0, 0, 0, 1)


def build_construction_set(args):
    """HPP's construction-set benchmark (hpp_benchmark, construction-set-mrrt: the
    ManipulationPlanner on the whole graph): two UR3 arms, two spheres, two cylinder_08,
    the possible grasps and the security margins (2 cm, SecurityMargins) of its script,
    placements given as constraints (z = 0.025, preplacement 0.075), the goal configuration
    of its script (pyhpp 9.0.2 has no goal constraints: only the `construction-set` form)."""
    import numpy as np
    import pinocchio as pin
    from pinocchio import SE3
    from pyhpp.manipulation import Device, urdf
    from pyhpp.manipulation.security_margins import SecurityMargins

    robot = Device("construction-set")
    rd = robots_dir()
    ur3 = (os.path.join(rd, "ur_description/urdf/ur3_gripper.urdf"),
           os.path.join(rd, "ur_description/srdf/ur3_gripper.srdf"))
    urdf.loadModel(robot, 0, "r0", "anchor", *ur3, SE3(np.eye(3), np.array([-0.25, 0, 0])))
    urdf.loadModel(robot, 0, "r1", "anchor", *ur3,
                   SE3(pin.utils.rpyToMatrix(0, 0, math.pi), np.array([0.25, 0, 0])))
    for r in ("r0", "r1"):
        robot.setJointBounds(r + "/shoulder_pan_joint", [-math.pi, 4.0])
        robot.setJointBounds(r + "/shoulder_lift_joint", [-math.pi, 0.0])
        robot.setJointBounds(r + "/elbow_joint", [-2.6, 2.6])
    urdf.loadModel(robot, 0, "ground", "anchor", scene_file("construction_set/ground.urdf"),
                   scene_file("construction_set/ground.srdf"), SE3.Identity())
    objects = ["sphere0", "sphere1", "cylinder0", "cylinder1"]
    for obj in objects:
        kind = "sphere" if obj.startswith("sphere") else "cylinder_08"
        urdf.loadModel(robot, 0, obj, "freeflyer", scene_file(f"construction_set/{kind}.urdf"),
                       scene_file(f"construction_set/{kind}.srdf"), SE3.Identity())
        robot.setJointBounds(obj + "/root_joint",
                             [-1.0, 1.0, -1.0, 1.0, -0.1, 1.0] + [-1.0001, 1.0001] * 4)
    problem = _new_manipulation_problem(robot)

    cons = _level_placements(problem, objects, 0.025, 0.075)

    def after(graph):
        _register_holds(graph, robot, cons, objects, 0.025)

    def margins(graph, factory):
        sm = SecurityMargins(problem, factory, ["r0", "r1", *objects], robot)
        sm.defaultMargin = 0.02
        sm.apply()

    arm_handles = ["sphere0/handle", "sphere1/handle", "cylinder0/handle", "cylinder1/handle"]
    grippers = ["cylinder0/magnet0", "cylinder1/magnet0", "cylinder0/magnet1", "cylinder1/magnet1",
                "r0/gripper", "r1/gripper"]
    graph, factory = _factory_graph(
        args, robot, problem, grippers, objects,
        [["sphere0/handle", "sphere0/magnet"], ["sphere1/handle", "sphere1/magnet"],
         ["cylinder0/handle"], ["cylinder1/handle"]], [[] for _ in objects], [],
        constraints=cons, after=after, after_factory=margins,
        possible_grasps={"r0/gripper": arm_handles, "r1/gripper": arm_handles,
                         "cylinder0/magnet0": ["sphere0/magnet"],
                         "cylinder0/magnet1": ["sphere1/magnet"]})
    return _manipulation_entry(robot, problem, graph, CS_Q_INIT, CS_Q_GOAL, factory, security_margin=0.02)


BUILDERS = {
    "ur5-obstacles": build_ur5_obstacles,
    "grasp-ball": build_grasp_ball,
    "grasp-ball-in-box": build_grasp_ball_in_box,
    "grasp-ball-factory": build_grasp_ball_factory,
    "grasp-ball-in-box-factory": build_grasp_ball_in_box_factory,
    "ur3-spheres": build_ur3_spheres,
    "ur3-three-spheres": build_ur3_three_spheres,
    "construction-set": build_construction_set,
}


# StatesPathFinder parameters set by HPP's -spf benchmark scripts (hpp_benchmark
# construction-set-spf, hpp-python's ur3-spheres StatesPathFinder benchmark): no time-out
# of the inner planner (0 = none), 100 iterations of it per pair of waypoints, 3 tries
# at a waypoint before backtracking. Other parameters keep HPP's defaults (maxDepth =
# INT_MAX, maxTriesBuildPath 5, maxTriesCollisionAnalysis 100).
SPF_PARAMETERS = {
    "StatesPathFinder/innerPlannerTimeOut": 0.0,
    "StatesPathFinder/innerPlannerMaxIterations": 100,
    "StatesPathFinder/nTriesUntilBacktrack": 3,
}


def spf_parameters(args) -> dict:
    return {
        "StatesPathFinder/innerPlannerTimeOut": float(args.spf_inner_timeout),
        "StatesPathFinder/innerPlannerMaxIterations": int(args.spf_inner_max_iterations),
        "StatesPathFinder/nTriesUntilBacktrack": int(args.spf_tries_until_backtrack),
    }


def make_planner(name: str, problem, args=None, record=None):
    import pyhpp.core as core

    if name == "states-path-finder":
        # HPP's StatesPathFinder as the path planner itself (as HPP's -spf scripts select
        # it): it searches the constraint graph for a sequence of transitions, solves the
        # waypoint configurations along it, then links consecutive waypoints with an
        # inner DiffusingPlanner on each transition's leaf (hpp-manipulation builds that
        # inner planner itself; pyhpp 9.0.2 exposes no InStatePath).
        from pyhpp.manipulation import StatesPathFinder

        params = spf_parameters(args) if args is not None else dict(SPF_PARAMETERS)
        for key, value in params.items():
            problem.setParameter(key, value)
        if record is not None:
            # Read back: the Parameter's type must match its declaration (float / int).
            got = {}
            for key, value in params.items():
                p = problem.getParameter(key)
                got[key] = p.floatValue() if isinstance(value, float) else p.intValue()
            record["spf_parameters"] = got
        return StatesPathFinder(problem)
    if name == "birrt":
        return core.BiRRTPlanner(problem)
    if name == "diffusing":
        return core.DiffusingPlanner(problem)
    if name == "manipulation":
        from pyhpp.manipulation import ManipulationPlanner

        return ManipulationPlanner(problem)
    raise ValueError(name)


def arm_coordinates(robot) -> list:
    """Configuration indices of the robot arm's joints (the joints of the ``ur5/`` or
    ``ur3/`` model), the coordinates of the common path-length metric."""
    model = robot.model()
    idx = []
    for j in range(1, model.njoints):
        if model.names[j].split("/")[0] in ("ur5", "ur3", "r0", "r1"):
            iq, nq = model.joints[j].idx_q, model.joints[j].nq
            idx.extend(range(iq, iq + nq))
    return idx


def coordinate_names(robot) -> list:
    model = robot.model()
    names = [None] * model.nq
    for j in range(1, model.njoints):
        iq, nq = model.joints[j].idx_q, model.joints[j].nq
        for i in range(nq):
            names[iq + i] = model.names[j] + (f"[{i}]" if nq > 1 else "")
    return names


def check_path(problem, path, samples: int, robot=None) -> dict:
    """Validate `samples` evenly spaced configurations of the path (collision + bounds).

    invalid counts the refused samples; of them, out_of_bounds those refused for a joint
    bound only (the report of JointBoundValidation), projection those whose evaluation
    failed; the others collide. With ``robot``, the same samples give path_metrics (the
    joint-space length of the arm, the largest bound excursion)."""
    tr = path.timeRange()
    t0, t1 = tr.first, tr.second
    invalid, bounds, projection, first = 0, 0, 0, None
    qs = []
    for k in range(samples):
        t = t0 + (t1 - t0) * k / max(samples - 1, 1)
        q, ok = path.eval(t)
        qs.append(q)
        if not ok:
            invalid += 1
            projection += 1
            first = first or f"t={t:.4f}: path evaluation failed (projection)"
            continue
        valid, report = problem.isConfigValid(q)
        if not valid:
            invalid += 1
            if "out of range" in report and "ollision" not in report:
                bounds += 1
            first = first or f"t={t:.4f}: {report.strip()}"
    out = {"samples": samples, "invalid": invalid, "out_of_bounds": bounds,
           "projection": projection, "first_invalid": first, "_qs": qs}
    if robot is not None and qs:
        model = robot.model()
        out.update(path_metrics(qs, arm_coordinates(robot), model.lowerPositionLimit,
                                model.upperPositionLimit, coordinate_names(robot)))
    return out


OPTIMIZERS = ("auto", "core", "manipulation", "graph")


def make_optimizer(args, problem):
    """HPP's random shortcut, with its default parameters; returns (optimizer, name).

    core: pyhpp.core.RandomShortcut. manipulation: pyhpp.manipulation.RandomShortcut
    (hpp-manipulation's variant, the one its ProblemSolver calls "RandomShortcut").
    graph: pyhpp.manipulation.GraphRandomShortcut (hpp-manipulation's GraphOptimizer around
    core RandomShortcut: each part of the path on one transition of the constraint graph
    is shortcut under that transition's constraints). auto: core on ur5-obstacles,
    manipulation on the manipulation problems (graph's paths on grasp-ball put a finger of
    the gripper inside the ball, even with the continuous Dichotomy validation)."""
    kind = args.optimizer
    if kind == "auto":
        kind = "core" if args.problem == "ur5-obstacles" else "manipulation"
    if kind == "core":
        import pyhpp.core as core

        return core.RandomShortcut(problem), "core.RandomShortcut"
    if args.problem == "ur5-obstacles":
        raise ValueError(f"optimizer {kind!r} needs a manipulation problem")
    import pyhpp.manipulation as manipulation

    if kind == "manipulation":
        return manipulation.RandomShortcut(problem), "manipulation.RandomShortcut"
    # A factory function: the object's Python type is the base class PathOptimizer.
    return manipulation.GraphRandomShortcut(problem), "manipulation.GraphRandomShortcut"


def optimize_path(args, problem, path, record: dict):
    """Run the path optimizer on the solved path; its CPU time is kept apart from
    cpu_time_s. Returns the optimized path, or None: a failure is recorded
    (optimization_error), never raised."""
    record["optimizer"] = None
    record["path_length_optimized"] = None
    record["optimization_cpu_s"] = None
    record["optimization_error"] = None
    c0 = time.process_time()
    try:
        optimizer, name = make_optimizer(args, problem)
        record["optimizer"] = name
        c0 = time.process_time()
        optimized = optimizer.optimize(path)
        record["optimization_cpu_s"] = round(time.process_time() - c0, 6)
        record["path_length_optimized"] = round(float(optimized.length()), 6)
        record["path_subpaths_optimized"] = (
            optimized.numberPaths() if hasattr(optimized, "numberPaths") else None)
    except Exception as e:  # noqa: BLE001 - the optimization never fails the run
        if record["optimization_cpu_s"] is None:
            record["optimization_cpu_s"] = round(time.process_time() - c0, 6)
        record["optimization_error"] = f"{type(e).__name__}: {str(e).strip()}"
        traceback.print_exc(file=sys.stderr)
        return None
    return optimized


# --------------------------------------------------------------------------------------
def solve(args, record: dict) -> None:
    import importlib.metadata as md

    record["hpp_version"] = md.version("hpp-core")
    setup_c0 = time.process_time()
    built = BUILDERS[args.problem](args)
    record["setup_cpu_s"] = round(time.process_time() - setup_c0, 4)
    record["collision_pairs"] = built["collision_pairs"]
    record["dropped_collision_pairs"] = DROPPED_PAIRS
    for key in ("graph_counts", "handle_clearance", "handle_mask"):
        if key in built:
            record[key] = built[key]
    if args.planner not in built["planners"]:
        raise ValueError(
            f"planner {args.planner!r} not supported on {args.problem} "
            f"(choose from {', '.join(built['planners'])})"
        )
    problem = built["problem"]
    q_init, q_goal = built["q_init"], built["q_goal"]
    init_valid, init_report = problem.isConfigValid(q_init)
    goal_valid, goal_report = problem.isConfigValid(q_goal)
    record["init_valid"], record["goal_valid"] = bool(init_valid), bool(goal_valid)
    record["q_init"] = [round(float(v), 6) for v in q_init]
    record["q_goal"] = [round(float(v), 6) for v in q_goal]
    if not (init_valid and goal_valid):
        raise RuntimeError(f"invalid init/goal: {init_report.strip()} {goal_report.strip()}")

    problem.initConfig(q_init)
    problem.addGoalConfig(q_goal)
    planner = make_planner(args.planner, problem, args, record)

    # HPP draws from libc rand(): seed it right before planning (srand(0) == srand(1)).
    libc = ctypes.CDLL(None)
    libc.srand(ctypes.c_uint(args.seed))

    budget = float(args.cpu_budget)
    wall_limit = args.wall_limit if args.wall_limit is not None else 3.0 * budget + 30.0
    steps = 0
    path = None
    over_budget = False
    c0, w0 = time.process_time(), time.perf_counter()
    try:
        if args.solve_mode == "solve":
            # HPP's own loop; its time-out is wall clock, so CPU is only checked afterwards.
            planner.maxIterations(10**9)
            planner.timeOut(budget)
            try:
                path = planner.solve()
            except RuntimeError as e:
                if "time" in str(e).lower() or "iteration" in str(e).lower():
                    over_budget = True
                else:
                    raise
        else:
            planner.startSolve()
            planner.tryConnectInitAndGoals()
            roadmap = planner.roadmap()
            while not roadmap.pathExists():
                if time.process_time() - c0 >= budget:
                    over_budget = True
                    break
                if time.perf_counter() - w0 >= wall_limit:
                    over_budget = True
                    record["error"] = f"wall-clock safety limit {wall_limit:.0f} s reached"
                    break
                try:
                    planner.oneStep()
                except RuntimeError as e:
                    # StatesPathFinder gives up by raising (no sequence of transitions
                    # left: "Maximal depth reached."); HPP's solve() fails the same way.
                    if args.planner != "states-path-finder":
                        raise
                    over_budget = True
                    record["error"] = f"planner gave up: {str(e).strip()}"
                    record["planner_gave_up"] = True
                    break
                steps += 1
            if not over_budget:
                path = planner.finishSolve(planner.computePath())
    finally:
        cpu = time.process_time() - c0
        wall = time.perf_counter() - w0
        record["cpu_time_used_s"] = round(cpu, 6)
        record["wall_time_s"] = round(wall, 6)
        record["steps"] = steps
        try:
            roadmap = planner.roadmap()
            record["nodes"] = len(roadmap.nodes())
            record["connected_components"] = roadmap.numberConnectedComponents()
        except Exception:  # noqa: BLE001 - the counts are informative only
            pass

    if path is not None and cpu > budget:
        over_budget = True  # solve mode: wall time-out not hit, CPU budget exceeded
    if over_budget or path is None:
        record["solved"] = False
        record["cpu_time_s"] = budget
        record.setdefault("error", None)
        if record["error"] is None:
            record["error"] = f"CPU budget {budget:g} s exhausted"
        return
    record["solved"] = True
    record["cpu_time_s"] = round(cpu, 6)
    record["path_length"] = round(float(path.length()), 6)
    record["path_subpaths"] = path.numberPaths() if hasattr(path, "numberPaths") else None
    optimized = optimize_path(args, problem, path, record) if args.optimize else None
    # Measurement (not part of the work compared): dense samples of the raw and the
    # optimized path, re-checked, and the path metrics; its CPU time is reported so that
    # the caller can take it out of the whole process's.
    m0 = time.process_time()
    try:
        measure_paths(args, problem, built["robot"], path, optimized, record)
    except Exception as e:  # noqa: BLE001 - the measurement never fails the run
        record["measurement_error"] = f"{type(e).__name__}: {e}"
        traceback.print_exc(file=sys.stderr)
    record["measurement_cpu_s"] = round(time.process_time() - m0, 6)


def save_samples(path: str, qs, names) -> None:
    """The final path's samples for ``compare.py`` (which measures both sides' samples
    with the same function): ``q`` (n, nq) and the name of each coordinate."""
    import numpy as np

    np.savez(path, q=np.asarray([list(q) for q in qs], dtype=float), names=np.asarray(names, dtype=str))


def measure_paths(args, problem, robot, path, optimized, record) -> None:
    if args.check_samples > 0:
        record["path_check"] = check_path(problem, path, args.check_samples, robot)
        if optimized is not None:
            try:
                record["path_check_optimized"] = check_path(problem, optimized, args.check_samples, robot)
            except Exception as e:  # noqa: BLE001
                record["path_check_optimized"] = {"error": f"{type(e).__name__}: {e}"}
        final = record.get("path_check_optimized") if optimized is not None else record["path_check"]
        if args.samples_out and isinstance(final, dict) and final.get("_qs"):
            save_samples(args.samples_out, final["_qs"], coordinate_names(robot))
            record["samples_file"] = args.samples_out
        for check in (record.get("path_check"), record.get("path_check_optimized")):
            if isinstance(check, dict):
                check.pop("_qs", None)
        if isinstance(final, dict) and "arm_length_rad" in final:
            record["arm_length_rad"] = final["arm_length_rad"]
            record["arm_length_rad_half_samples"] = final["arm_length_rad_half_samples"]
        record["raw_bound_excursion"] = record["path_check"].get("bound_excursion")
        record["raw_bound_excursion_coordinate"] = record["path_check"].get("bound_excursion_coordinate")


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problem", required=True, choices=PROBLEMS)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--planner", default=None, choices=PLANNERS,
                    help="default: birrt for ur5-obstacles, manipulation (M-RRT) for the "
                         "manipulation problems; states-path-finder: HPP's StatesPathFinder "
                         "(manipulation problems)")
    ap.add_argument("--validation", default=None, choices=VALIDATIONS,
                    help="default: progressive (tolerance 0.02) on construction-set as in HPP's "
                         "benchmark, discretized elsewhere")
    ap.add_argument("--step", type=float, default=0.05,
                    help="discretization step of the discretized validation (ignored by the "
                         "continuous dichotomy/progressive validations, see --tolerance)")
    ap.add_argument("--tolerance", type=float, default=None,
                    help="tolerance of the continuous validations (default: 0 for dichotomy, "
                         "1e-3 for progressive, which refuses 0)")
    ap.add_argument("--projector-step", type=float, default=None,
                    help="step of the Progressive path projector (manipulation problems; "
                         "default 0.01 on ur3-spheres as in HPP's benchmark, 0.1 elsewhere)")
    ap.add_argument("--spf-inner-timeout", type=float,
                    default=SPF_PARAMETERS["StatesPathFinder/innerPlannerTimeOut"],
                    help="states-path-finder: StatesPathFinder/innerPlannerTimeOut (wall s, "
                         "0 = none; default 0 as HPP's -spf benchmarks)")
    ap.add_argument("--spf-inner-max-iterations", type=int,
                    default=SPF_PARAMETERS["StatesPathFinder/innerPlannerMaxIterations"],
                    help="states-path-finder: StatesPathFinder/innerPlannerMaxIterations "
                         "(default 100 as HPP's -spf benchmarks)")
    ap.add_argument("--spf-tries-until-backtrack", type=int,
                    default=SPF_PARAMETERS["StatesPathFinder/nTriesUntilBacktrack"],
                    help="states-path-finder: StatesPathFinder/nTriesUntilBacktrack "
                         "(default 3 as HPP's -spf benchmarks)")
    ap.add_argument("--cpu-budget", type=float, default=30.0, help="CPU seconds")
    ap.add_argument("--wall-limit", type=float, default=None,
                    help="wall-clock safety stop (default 3 x budget + 30 s)")
    ap.add_argument("--solve-mode", default="steps", choices=("steps", "solve"),
                    help="steps: oneStep() loop stopped on CPU time (default); "
                         "solve: HPP's planner.solve() with its wall-clock timeOut")
    ap.add_argument("--hash-seed", type=int, default=None,
                    help="PYTHONHASHSEED of the solving process (default: --seed); it fixes "
                         "the order in which HPP's graph factory adds constraints")
    ap.add_argument("--drop-gripper-object-pairs", action="store_true",
                    help="UNSOUND: remove the collision pairs between the gripper's joint and "
                         "the objects (brackets what per-transition pairs would save)")
    ap.add_argument("--check-samples", type=int, default=2001,
                    help="re-check this many configurations of the found path (0: no check)")
    ap.add_argument("--samples-out", metavar="FILE.npz", default=None,
                    help="write the final path's --check-samples configurations and their "
                         "coordinate names there (compare.py's common metric)")
    ap.add_argument("--no-optimize", dest="optimize", action="store_false",
                    help="do not run HPP's random shortcut on the solved path (by default it "
                         "runs after the solve, timed apart in optimization_cpu_s)")
    ap.add_argument("--optimizer", default="auto", choices=OPTIMIZERS,
                    help="random shortcut run on the solved path: core (pyhpp.core."
                         "RandomShortcut), manipulation (pyhpp.manipulation.RandomShortcut), "
                         "graph (pyhpp.manipulation.GraphRandomShortcut); auto (default): "
                         "core on ur5-obstacles, manipulation on the others")
    args = ap.parse_args(argv)
    if args.planner is None:
        args.planner = "birrt" if args.problem == "ur5-obstacles" else "manipulation"
    if args.hash_seed is None:
        args.hash_seed = args.seed
    default_validation, default_tolerance = DEFAULT_VALIDATION.get(args.problem, ("discretized", None))
    if args.validation is None:
        args.validation = default_validation
    if args.tolerance is None and args.validation == default_validation:
        args.tolerance = default_tolerance
    if args.problem == "ur5-obstacles" and args.optimizer in ("manipulation", "graph"):
        ap.error(f"--optimizer {args.optimizer} needs a manipulation problem")
    if not 0 <= args.hash_seed <= 4294967295:
        ap.error("--hash-seed must be in [0, 4294967295] (PYTHONHASHSEED)")
    if args.projector_step is None:
        args.projector_step = PROJECTOR_STEP.get(args.problem, 0.1)
    return args


def main(argv=None) -> int:
    global DROP_GRIPPER_OBJECT_PAIRS
    args = parse_args(argv)
    ensure_environment(args.hash_seed)
    DROP_GRIPPER_OBJECT_PAIRS = args.drop_gripper_object_pairs
    record = {
        "problem": args.problem,
        "planner": args.planner,
        "validation": args.validation,
        "step": args.step if args.validation == "discretized" else None,
        "seed": args.seed,
        "tolerance": None if args.validation == "discretized" else validation_tolerance(args),
        "solved": False,
        "cpu_time_s": None,
        "wall_time_s": None,
        "nodes": None,
        "path_length": None,
        "path_length_optimized": None,
        "optimization_cpu_s": None,
        "optimizer": None,
        "error": None,
        "cpu_budget_s": args.cpu_budget,
        "solve_mode": args.solve_mode,
        "python_hash_seed": os.environ.get("PYTHONHASHSEED"),
    }
    if args.problem != "ur5-obstacles":
        record["projector"] = {"type": "Progressive", "step": args.projector_step}
    # Keep stdout for the JSON line only: point fd 1 at stderr while HPP runs.
    sys.stdout.flush()
    saved_stdout = os.dup(1)
    os.dup2(2, 1)
    rc = 0
    try:
        solve(args, record)
    except ImportError as e:
        record["error"] = f"cannot import pyhpp ({e}); run with the python of setup_hpp.sh's venv"
        rc = 2
    except Exception as e:  # noqa: BLE001 - report every failure as data
        record["solved"] = False
        if record.get("cpu_time_s") is None and record.get("cpu_time_used_s") is not None:
            record["cpu_time_s"] = record["cpu_time_used_s"]
        record["error"] = f"{type(e).__name__}: {str(e).strip()}"
        traceback.print_exc(file=sys.stderr)
    finally:
        sys.stderr.flush()
        os.dup2(saved_stdout, 1)
        os.close(saved_stdout)
    for key, value in list(record.items()):  # JSON has no NaN/inf
        if isinstance(value, float) and not math.isfinite(value):
            record[key] = None
    sys.stdout.write(json.dumps(record) + "\n")
    sys.stdout.flush()
    return rc


if __name__ == "__main__":
    sys.exit(main())
