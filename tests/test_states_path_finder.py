"""The task-level planner (states-path-finder): walks of the graph, their waypoints solved
together, the motions; solutions checked independently of the planner."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from foliation.cli.main import main
from foliation.errors import PlanningError
from foliation.manipulation.graph import Chain
from foliation.manipulation.states_path_finder import (
    StatesPathFinder,
    Walk,
    WalkEnumerator,
    WaypointSolver,
)
from foliation.planners.result import PlannerOptions, Status
from foliation.problems import load_problem, parse_problem, resolve_problem
from foliation.validation.validators import validate_configuration


@pytest.fixture(scope="module")
def spheres():
    return load_problem(resolve_problem("ur3-spheres")).build()


def _walk(pb, prefixes):
    """The walk from the initial state through the steps whose names start with ``prefixes``."""
    g = pb.graph
    s, steps = g.state_of(pb.q_init), []
    for p in prefixes:
        step = next(c for c in g.selectable(s) if c.source is not c.target and c.name.startswith(p))
        steps.append(step)
        s = step.target
    return Walk(tuple(steps))


def _pick_place(*spheres):
    out = []
    for k in spheres:
        out += [f"ur3/gripper > sphere{k}", f"ur3/gripper < sphere{k}"]
    return out


def _required(pb):
    planner = StatesPathFinder(pb)
    return planner._required(pb.q_goals[0])


def test_walks_come_shortest_first_and_leave_every_constraint_the_goal_changes(spheres):
    g = spheres.graph
    free = g.state_of(spheres.q_init)
    required = _required(spheres)
    # the swap changes both spheres' places: both placements' complements
    assert sorted(c.name for c in required) == ["place_sphere0/complement", "place_sphere1/complement"]
    enum = WalkEnumerator(g, free, [free], required, max_steps=6, rng=np.random.default_rng(0))
    assert enum.shortest() == 4
    walks = list(enum)
    lengths = [len(w.steps) for w in walks]
    assert lengths == sorted(lengths)
    # two spheres, each picked and placed: 2 walks of 4 steps, 6 of 6 (three pick-and-places,
    # each sphere at least once)
    assert lengths.count(4) == 2 and lengths.count(6) == 6 and set(lengths) == {4, 6}
    for w in walks:
        assert w.steps[0].source is free and w.steps[-1].target is free
        for a, b in zip(w.steps, w.steps[1:], strict=False):
            assert a.target is b.source and a.source is not a.target
        for c in required:  # some transition of the walk does not keep it
            assert any(c.name not in {x.name for x in t.constraints} for t in w.transitions)


def test_a_dead_prefix_is_never_enumerated_again(spheres):
    g = spheres.graph
    free = g.state_of(spheres.q_init)
    enum = WalkEnumerator(g, free, [free], _required(spheres), max_steps=6)
    first = next(iter(enum))
    enum.dead_prefixes.add((first.steps[0].name,))
    assert all(w.steps[0].name != first.steps[0].name for w in enum)
    assert enum.is_dead(first)


def _check_waypoints(pb, walk, qs):
    """Independently of the solver: each waypoint in its state and valid for the
    transitions it ends and starts; consecutive ones on their transition's leaf."""
    m, g = pb.motions, pb.graph
    ts = walk.transitions
    assert len(qs) == len(ts) + 1
    assert np.array_equal(qs[0], pb.q_init)
    for i, t in enumerate(ts, start=1):
        assert m.same_leaf(t, qs[i - 1], qs[i]), t.name
        assert m.state_solver(t.target).error(qs[i]) <= 1e-4, t.target.name
        for u in (t, ts[i] if i < len(ts) else None):
            if u is not None:
                assert validate_configuration(pb.space, m.motion(u).checker, qs[i]) is None
    assert g.state_of(qs[-1]) is g.state_of(pb.q_goals[0])


def test_the_waypoints_of_a_feasible_walk_are_solved_together(spheres):
    # sphere1 out of the way, sphere0 to its place, sphere1 to sphere0's: what the goal
    # fixes (the final places) travels back to the releases that set them
    walk = _walk(spheres, _pick_place(1, 0, 1))
    ws = WaypointSolver(spheres.motions)
    solved = 0
    for seed in range(5):  # random starts: most succeed, every success is a solution
        res = ws.solve(walk.transitions, spheres.q_init, spheres.q_goals[0], (), np.random.default_rng(seed))
        if res.waypoints is not None:
            solved += 1
            _check_waypoints(spheres, walk, res.waypoints)
            assert np.allclose(res.waypoints[-1], spheres.q_goals[0])
    assert solved >= 2


def test_an_infeasible_walk_is_refused(spheres):
    # sphere0 straight to sphere1's place while sphere1 is still there
    walk = _walk(spheres, _pick_place(0, 1))
    ws = WaypointSolver(spheres.motions)
    for seed in range(3):
        res = ws.solve(walk.transitions, spheres.q_init, spheres.q_goals[0], (), np.random.default_rng(seed))
        assert res.waypoints is None


def _changes(result, graph):
    """Changes of state along a solution, counted from its edges' transitions."""
    states = []
    for e in result.edges:
        t = graph.transition(e.label)
        for s in (t.source, t.target):
            if not s.waypoint and (not states or states[-1] is not s):
                states.append(s)
    return len(states) - 1


def test_it_solves_the_swap_with_six_changes_the_same_way_twice(spheres):
    runs = []
    for _ in range(2):
        pl = spheres.make_planner("states-path-finder", PlannerOptions(time_limit=60))
        assert isinstance(pl, StatesPathFinder)
        res = pl.solve(np.random.default_rng(1))
        assert res.status is Status.SOLVED
        assert _changes(res, spheres.graph) == 6
        runs.append((pl.walks_tried, [e.label for e in res.edges], res.path.end))
    # the same seed, the same walks and path (the leaf RRTs are bounded by iterations)
    assert runs[0][:2] == runs[1][:2] and np.array_equal(runs[0][2], runs[1][2])


def test_the_command_line_solves_with_it_and_the_path_checks(tmp_path, capsys):
    out = tmp_path / "p.json"
    assert main(["solve", "ur3-spheres", "--planner", "states-path-finder", "--seed", "1",
                 "--no-shortcut", "-o", str(out), "-q"]) == 0
    assert main(["check", "ur3-spheres", str(out)]) == 0
    assert "certified collision free, constraints satisfied" in capsys.readouterr().out


def test_a_goal_given_as_constraints_leaves_the_last_waypoint_free():
    d = yaml.safe_load(resolve_problem("ur3-spheres").read_text())
    # sphere0 where sphere1 lies, sphere1 anywhere: sphere1 must be moved first
    d["constraints"]["sphere0_there"] = {"type": "transformation", "frame1": "world",
                                         "frame2": "sphere0/root_joint", "target": [0.3, 0, 0.02, 0, 0, 0, 1],
                                         "mask": [1, 1, 0, 0, 0, 0]}
    d["goals"] = [{"constraints": ["sphere0_there"], "state": "free"}]
    pb = parse_problem(d, resolve_problem("ur3-spheres")).build()
    pl = pb.make_planner("states-path-finder", PlannerOptions(time_limit=60))
    res = pl.solve(np.random.default_rng(2))
    assert res.status is Status.SOLVED
    end = res.path.end
    assert pb.goal_sets[0].contains(end)
    assert np.allclose(end[6:8], [0.3, 0.0], atol=1e-4)
    # sphere1 left somewhere else, not on sphere0
    assert np.linalg.norm(end[13:15] - end[6:8]) > 0.05
    assert _changes(res, pb.graph) == 4


def test_manipulation_rrt_settings_are_refused_for_the_task_planner(spheres, tmp_path, capsys):
    with pytest.raises(PlanningError, match="leaf_sampling is a setting of the Manipulation RRT, "
                                            "not of states-path-finder"):
        spheres.make_planner("states-path-finder", leaf_sampling=0.5)
    d = yaml.safe_load(resolve_problem("ur3-spheres").read_text())
    d["planner"] = {"name": "states-path-finder", "local_targets": 0.2}
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump(d))
    assert main(["solve", str(f), "-o", str(tmp_path / "o.json")]) == 2
    assert "planner.local_targets: is a setting of the Manipulation RRT, not of states-path-finder" \
        in capsys.readouterr().err
    assert main(["solve", "ur5-obstacles", "--planner", "states-path-finder",
                 "-o", str(tmp_path / "x.json")]) == 2
    assert "not 'states-path-finder'" in capsys.readouterr().err


def test_a_walk_flattens_its_chains(spheres):
    walk = _walk(spheres, _pick_place(0))
    assert all(isinstance(s, Chain) for s in walk.steps)
    assert len(walk.transitions) == sum(len(s.transitions) for s in walk.steps)
    assert walk.states == ["free", "ur3/gripper grasps sphere0/handle", "free"]
