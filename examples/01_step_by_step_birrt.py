"""Bi-RRT written with the step-by-step primitives (the course's first exercise).

Run: python examples/01_step_by_step_birrt.py [--seed N]
"""

from __future__ import annotations

import argparse

import numpy as np

from foliation.paths import PathVector
from foliation.planners import Roadmap
from foliation.problems import load_problem, resolve_problem


def birrt(problem, rng, max_iterations=5000):
    """Grow a tree from the start and one from the goal until they meet."""
    roadmap = Roadmap(problem.space)
    start = roadmap.add_node(problem.q_init)
    goal = roadmap.add_node(problem.q_goals[0])
    trees = [start, goal]
    for it in range(max_iterations):
        q_rand = problem.sample(rng)
        a, b = trees[it % 2], trees[(it + 1) % 2]
        # extend tree a towards the sample, keep the valid prefix
        near = roadmap.nearest(q_rand, component=a)[0]
        res = problem.direct_path(roadmap.configuration(near), q_rand)
        if res.prefix.length == 0:
            continue
        new = roadmap.add_node(res.prefix.end)
        roadmap.add_edge(near, new, res.prefix)
        # try to join tree b to the new node
        near_b = roadmap.nearest(res.prefix.end, component=b)[0]
        res = problem.direct_path(roadmap.configuration(near_b), res.prefix.end)
        if res.valid:
            roadmap.add_edge(near_b, new, res.path)
        if roadmap.connected(start, goal):
            return roadmap.path(start, goal), roadmap
    return None, roadmap


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    problem = load_problem(resolve_problem("ur5-obstacles")).build()
    path, roadmap = birrt(problem, np.random.default_rng(args.seed))
    if path is None:
        print("not solved")
        return 1
    print(f"solved: {len(path)} segments, length {path.length:.3f}, {len(roadmap)} nodes, "
          f"{roadmap.n_components} component(s)")
    assert isinstance(path, PathVector)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
