"""OMPL's side of ``bench_peers.py``: RRTConnect, a warm process (``protocol.py``).

Runs in the OMPL virtual environment (``setup_peers.sh``: ``ompl`` 2.0.1 from PyPI over
the project's own pinocchio and coal). OMPL only plans: the scene is the problem file
loaded by foliation's loader (``load_problem(file).build()``), and the validity checker is
a Python function calling ``pinocchio.computeCollisions(model, data, geom_model,
geom_data, q, True)`` on that model (its collision pairs are foliation's, after the
SRDF). Joint bounds are the state space's.

Planner: ``ompl.geometric.RRTConnect`` with OMPL's defaults: range 0.2 x the space's
maximum extent, motions checked every ``longestValidSegmentFraction`` = 0.01 of the
maximum extent (about 0.154 rad, Euclidean in the joint coordinates), intermediate
states not added; ``RealVectorStateSpace`` (the UR5's joints are bounded revolute joints,
one coordinate each). A new ``SimpleSetup`` per run; the time limit is OMPL's (wall
clock). OMPL's random generator is seeded once (``RNG.setSeed``) with the first run's
seed: in a warm process its runs are one reproducible sequence, not one per seed. The
returned path is not simplified.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

sys.path.insert(0, str(Path(__file__).parent))
from protocol import serve, time_checks, timed

from foliation.problems import load_problem

SCENES: dict[str, dict] = {}
_SEEDED = []


def load(req):
    problem = load_problem(req["problem_file"]).build()
    robot, space = problem.robot, problem.space
    model, gm = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gm)
    n = model.nq

    def collides(q) -> bool:
        return bool(pin.computeCollisions(model, data, gm, gdata, q, True))

    q = np.zeros(n)

    def valid(state) -> bool:
        for i in range(n):
            q[i] = state[i]
        return not pin.computeCollisions(model, data, gm, gdata, q, True)

    SCENES[req["scene"]] = {"n": n, "lower": np.asarray(space.lower, dtype=float),
                            "upper": np.asarray(space.upper, dtype=float), "valid": valid,
                            "collides": collides, "q_init": problem.q_init.copy(),
                            "q_goal": problem.q_goals[0].copy()}
    return {"ok": True, "pairs": len(gm.collisionPairs), "nq": n}


def _state(space, values):
    s = space.allocState()
    for i, v in enumerate(values):
        s[i] = float(v)
    return s


def plan(req):
    s = SCENES[req["scene"]]
    if not _SEEDED:
        ou.RNG.setSeed(int(req["seed"]) + 1)  # 0 would let OMPL pick a seed
        _SEEDED.append(True)
    n = s["n"]
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(s["lower"][i]))
        bounds.setHigh(i, float(s["upper"][i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(s["valid"])
    ss.setStartAndGoalStates(_state(space, s["q_init"]), _state(space, s["q_goal"]))
    planner = og.RRTConnect(ss.getSpaceInformation())
    ss.setPlanner(planner)
    ss.setup()
    status, cpu, wall = timed(lambda: ss.solve(float(req["budget"])))
    solved = bool(ss.haveExactSolutionPath())
    out = {"solved": solved, "cpu_s": cpu, "wall_s": wall, "status": str(status),
           "resolution": space.getLongestValidSegmentLength(), "range": planner.getRange(),
           "waypoints": []}
    if solved:
        path = ss.getSolutionPath()
        out["waypoints"] = [[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())]
    return out


def collisions(req):
    c = SCENES[req["scene"]]["collides"]
    return {"in_collision": [c(np.asarray(q, dtype=float)) for q in req["qs"]]}


def checks(req):
    s = SCENES[req["scene"]]
    qs = [np.asarray(q, dtype=float) for q in req["qs"]]
    return time_checks(s["collides"], qs, int(req["repeats"]))


if __name__ == "__main__":
    ou.setLogLevel(ou.LOG_WARN)
    serve({"load": load, "plan": plan, "collisions": collisions, "time_checks": checks})
    sys.stderr.flush()
    os._exit(0)  # skip nanobind's reference-leak report at interpreter exit
