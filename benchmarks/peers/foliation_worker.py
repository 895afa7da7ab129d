"""foliation's side of ``bench_peers.py``: bi-RRT, a warm process (``protocol.py``).

Runs with the driver's interpreter and ``PYTHONPATH``, so it measures the foliation tree
the driver imports. Public API only: ``load_problem(file).build(ValidationSettings(...))``,
``make_planner("birrt", problem, PlannerOptions(time_limit, clock="cpu"))``,
``CollisionChecker(robot).in_collision``. One problem per scene, built once; each run
draws from ``numpy.random.default_rng(seed)``. The returned path is not shortcut.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).parent))
from protocol import serve, time_checks, timed

from foliation.collision import CollisionChecker
from foliation.paths.path import PathVector
from foliation.planners import PlannerOptions, make_planner
from foliation.problems import ValidationSettings, load_problem

SCENES: dict[str, dict] = {}


def load(req):
    spec = load_problem(req["problem_file"])
    settings = ValidationSettings(method=req.get("validation", "certified"), step=req.get("step", 0.05))
    problem = spec.build(settings)
    robot = problem.robot
    checker = CollisionChecker(robot)
    model, gm = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gm)
    SCENES[req["scene"]] = {"problem": problem, "checker": checker,
                            "raw": lambda q: pin.computeCollisions(model, data, gm, gdata, q, True)}
    return {"ok": True, "pairs": len(robot.collision_pairs)}


def _waypoints(path) -> list[list[float]]:
    pieces: list = []

    def flatten(p):
        if isinstance(p, PathVector):
            for sub in p.paths:
                flatten(sub)
        else:
            pieces.append(p)

    flatten(path)
    return [np.asarray(pieces[0].initial).tolist()] + [np.asarray(p.end).tolist() for p in pieces]


def plan(req):
    s = SCENES[req["scene"]]
    options = PlannerOptions(time_limit=float(req["budget"]), clock="cpu")
    planner = make_planner("birrt", s["problem"], options)
    rng = np.random.default_rng(int(req["seed"]))
    res, cpu, wall = timed(lambda: planner.solve(rng))
    out = {"solved": bool(res.solved), "cpu_s": cpu, "wall_s": wall, "nodes": res.stats.nodes,
           "collision_checks": res.stats.collision_checks, "planner_cpu_s": res.stats.cpu_time_s,
           "waypoints": []}
    if res.solved:
        out["waypoints"] = _waypoints(res.path)
    return out


def collisions(req):
    c = SCENES[req["scene"]]["checker"]
    return {"in_collision": [bool(c.in_collision(np.asarray(q, dtype=float))) for q in req["qs"]]}


def checks(req):
    s = SCENES[req["scene"]]
    fn = s["checker"].in_collision if req.get("variant", "in_collision") == "in_collision" else s["raw"]
    qs = [np.asarray(q, dtype=float) for q in req["qs"]]
    return time_checks(fn, qs, int(req["repeats"]))


if __name__ == "__main__":
    serve({"load": load, "plan": plan, "collisions": collisions, "time_checks": checks})
