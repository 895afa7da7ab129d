"""roboplan's side of ``bench_peers.py``: RRT-Connect, a warm process (``protocol.py``).

Runs in the peers' virtual environment (``setup_peers.sh``), never imports foliation. A
scene is a roboplan ``Scene`` of the robot's URDF and SRDF (roboplan loads them with its
own pinocchio) plus the environment sent by the driver as coal primitives (boxes,
cylinders, spheres at their world poses, attached to ``universe``), with the collisions
between the robot's fixed base link and the environment switched off, as foliation's
pairs do (geometries on the same joint are never paired), and those between two obstacles
(roboplan pairs them too). roboplan checks its pairs through its broadphase.

Planner: ``roboplan.rrt.RRT`` with ``rrt_connect=True`` and roboplan's defaults otherwise
(``collision_check_step_size`` 0.05 rad, unweighted joint distance;
``max_connection_distance`` 3.0; goal biasing 0.15), ``max_nodes`` raised to 10^6 so that
only the time limit (``max_planning_time``, wall clock) stops it. The returned path is not
shortcut.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import roboplan.core as rc
import roboplan.rrt as rr

sys.path.insert(0, str(Path(__file__).parent))
from protocol import serve, time_checks, timed

SCENES: dict[str, dict] = {}
COLOR = np.array([0.6, 0.6, 0.65, 1.0])


def load(req):
    scene = rc.Scene(req["scene"], req["urdf"], req["srdf"], req["package_dirs"])
    for o in req["environment"]:
        T = np.asarray(o["T"], dtype=float)
        if o["shape"] == "box":
            scene.addBoxGeometry(o["name"], "universe", rc.Box(*o["size"]), T, COLOR)
        elif o["shape"] == "cylinder":
            scene.addCylinderGeometry(o["name"], "universe", rc.Cylinder(*o["size"]), T, COLOR)
        elif o["shape"] == "sphere":
            scene.addSphereGeometry(o["name"], "universe", rc.Sphere(*o["size"]), T, COLOR)
        else:
            raise ValueError(f"unknown primitive {o['shape']}")
    names = [o["name"] for o in req["environment"]]
    for i, a in enumerate(names):  # roboplan pairs obstacles with each other; foliation does not
        for b in names[i + 1:]:
            scene.setCollisions(a, b, False)
        for body in req.get("fixed_bodies", []):
            scene.setCollisions(body, a, False)
    SCENES[req["scene"]] = {"scene": scene, "q_init": np.asarray(req["q_init"], dtype=float),
                            "q_goal": np.asarray(req["q_goal"], dtype=float),
                            "joints": scene.getJointNames()}
    return {"ok": True, "joints": scene.getJointNames()}


def plan(req):
    s = SCENES[req["scene"]]
    scene = s["scene"]
    opts = rr.RRTOptions()
    opts.rrt_connect = True
    opts.max_nodes = 1_000_000
    opts.max_planning_time = float(req["budget"])
    scene.setRngSeed(int(req["seed"]))
    planner = rr.RRT(scene, opts)
    planner.setRngSeed(int(req["seed"]))
    start = rc.JointConfiguration(s["joints"], s["q_init"])
    goal = rc.JointConfiguration(s["joints"], s["q_goal"])

    def run():
        try:
            return planner.plan(start, goal)
        except RuntimeError as exc:  # roboplan reports a failure by raising
            return exc

    path, cpu, wall = timed(run)
    if isinstance(path, Exception) or path is None or not len(path.positions):
        return {"solved": False, "cpu_s": cpu, "wall_s": wall, "waypoints": [],
                "message": str(path) if isinstance(path, Exception) else "empty path"}
    nodes = sum(len(t) for t in planner.getNodes())
    return {"solved": True, "cpu_s": cpu, "wall_s": wall, "nodes": nodes,
            "waypoints": [np.asarray(q, dtype=float).tolist() for q in path.positions]}


def collisions(req):
    scene = SCENES[req["scene"]]["scene"]
    return {"in_collision": [bool(scene.hasCollisions(np.asarray(q, dtype=float))) for q in req["qs"]]}


def checks(req):
    scene = SCENES[req["scene"]]["scene"]
    qs = [np.asarray(q, dtype=float) for q in req["qs"]]
    return time_checks(scene.hasCollisions, qs, int(req["repeats"]))


if __name__ == "__main__":
    serve({"load": load, "plan": plan, "collisions": collisions, "time_checks": checks})
    sys.stderr.flush()
    os._exit(0)  # roboplan 0.5.0 can crash at interpreter exit
