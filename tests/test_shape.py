"""One shape for every problem: one problem base, one planner base, one result, motions."""

from __future__ import annotations

import numpy as np
import pytest

from foliation.cli.main import main
from foliation.manipulation import ManipulationResult, ManipulationRRT
from foliation.optimization.solution import OptimizationOptions, solution
from foliation.planners import Motion, Planner, PlannerOptions, PlanningResult, Problem, QueryError
from foliation.planners.rrt import BiRRT
from foliation.problems import load_problem, resolve_problem


@pytest.fixture(scope="module")
def grasp_ball():
    return load_problem(resolve_problem("grasp-ball")).build()


@pytest.fixture(scope="module")
def obstacles():
    return load_problem(resolve_problem("ur5-obstacles")).build()


def test_every_problem_makes_its_planner_and_results_share_one_base(grasp_ball, obstacles):
    for pb, cls in ((grasp_ball, ManipulationRRT), (obstacles, BiRRT)):
        assert isinstance(pb, Problem)
        planner = pb.make_planner(None, PlannerOptions(time_limit=30))
        assert isinstance(planner, cls) and isinstance(planner, Planner)
    res = grasp_ball.make_planner(None, PlannerOptions(time_limit=30)).solve(np.random.default_rng(1))
    assert isinstance(res, ManipulationResult) and isinstance(res, PlanningResult)
    assert res.solved and res.details["transitions"]["transfer"]["chosen"] > 0
    # the statistics are the run's, not the graph's
    assert not hasattr(grasp_ball.graph.transition("transfer"), "stats")
    again = grasp_ball.make_planner(None, PlannerOptions(time_limit=30)).solve(np.random.default_rng(1))
    assert again.transition_stats == res.transition_stats


def test_a_problem_refuses_a_planner_of_another_family(grasp_ball, obstacles):
    with pytest.raises(Exception, match="solved by manipulation-rrt, states-path-finder, not 'birrt'"):
        grasp_ball.make_planner("birrt")
    with pytest.raises(Exception, match="unknown planner 'birtt'; did you mean 'birrt'"):
        obstacles.make_planner("birtt")


def test_cli_names_the_planner_mismatch(capsys):
    assert main(["solve", "grasp-ball", "--planner", "prm", "-q"]) == 2
    assert "solved by manipulation-rrt, states-path-finder, not 'prm'" in capsys.readouterr().err


def test_each_transition_is_one_motion(grasp_ball):
    m = grasp_ball.motions.motion("transfer")
    assert isinstance(m, Motion) and m.solver is grasp_ball.motions.path_solver("transfer")
    assert m.checker is grasp_ball.motions.collision_checker("transfer")
    q0 = grasp_ball.q_init
    rng = np.random.default_rng(0)
    grasp = grasp_ball.motions.motion("grasp-ball")
    target = next(r for r in (grasp.generate_target(q0, grasp_ball.space.random(rng)) for _ in range(200))
                  if r.success)
    assert grasp.same_leaf(q0, target.q)                      # the ball where it lies
    res = grasp_ball.motions.validate_transition_path("grasp-ball", q0, target.q)
    assert res.prefix.length <= res.path.length + 1e-12
    assert (res.failure is None) == res.valid


def test_a_plain_problem_is_one_motion_without_constraints(obstacles):
    m = obstacles.motion_of(None)
    assert m is obstacles.motion and m.solver is None and m.leaf(obstacles.q_init) is None
    a, b = obstacles.q_init, obstacles.q_goals[0]
    r1, r2 = m.direct_path(a, b), obstacles.direct_path(a, b)
    assert r1.valid == r2.valid and r1.prefix.length == pytest.approx(r2.prefix.length, rel=1e-9)
    with pytest.raises(Exception, match="has no transitions"):
        obstacles.motion_of("transit")


def test_query_errors_carry_their_key(obstacles):
    from foliation.planners import PlanningProblem

    bad = obstacles.q_goals[0].copy()
    bad[0] = 100.0   # far out of its bounds
    pb = PlanningProblem(obstacles.robot, obstacles.space, obstacles.checker, obstacles.validator,
                         obstacles.q_init, [obstacles.q_goals[0], bad])
    with pytest.raises(QueryError) as exc:
        pb.check_queries()
    assert exc.value.key == "goals" and exc.value.index == 1
    assert "goal configuration 1 is invalid" in str(exc.value)


def test_solutions_of_both_families(grasp_ball, obstacles):
    rng = np.random.default_rng(2)
    for pb in (obstacles, grasp_ball):
        res = pb.make_planner(None, PlannerOptions(time_limit=30)).solve(rng)
        sol = solution(pb, res, rng, OptimizationOptions(5, 5))
        assert sol.path.length <= sol.length_before_optimization + 1e-9
        assert sol.optimization_cpu_s is not None
        if pb is grasp_ball:
            names = {t.name for t in pb.graph.transitions}
            assert sol.labels and all(lab["transition"] in names for lab in sol.labels)
            assert len(sol.piece_transitions()) == len(sol.path.paths)
        else:
            assert sol.labels is None and sol.piece_transitions() is None


def test_verification_along_a_piece_agrees_with_the_residual_at_each_sample(grasp_ball):
    """Solver.satisfied_along (constraints whose variables do not move are skipped) says
    what the worst residual at each sample says, for pieces between projected points."""
    from foliation.paths.sampling import straight_fractions

    rng = np.random.default_rng(5)
    space, m = grasp_ball.space, grasp_ball.motions
    agree = {True: 0, False: 0}
    for name in ("transfer", "transit", "grasp-ball"):
        solver = m.path_solver(name)
        for _ in range(30):
            q0 = m.project_onto_state(space.random(rng), "placement" if name != "transfer" else "grasp")
            if not q0.success:
                continue
            rhs = solver.leaf(q0.q)
            q1 = solver.solve(space.random(rng), rhs)
            if not q1.success:
                continue
            a = q0.q.copy()
            b = space.interpolate(a, q1.q, float(rng.uniform(0.02, 1.0)))  # off the leaf in general
            us = straight_fractions(space, a, b)[1:-1]
            for tol in (1e-3, 1e-1):
                want = all(solver.error(space.interpolate(a, b, u), rhs) <= tol for u in us)
                assert solver.satisfied_along(a, b, us, rhs, tol) == want
                agree[want] += 1
    assert agree[True] > 5 and agree[False] > 5   # both outcomes exercised
