"""Static collision checking against pinocchio's own collision calls."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import make_space

from foliation.collision import CollisionChecker, CollisionReport
from foliation.model import CompositeRobot

N_CONFIGS = 300


def reference(robot: CompositeRobot):
    """A fresh pinocchio Data / GeometryData pair, independent of the checker."""
    return robot.model.createData(), pin.GeometryData(robot.collision_model)


def colliding_pairs(robot: CompositeRobot, q: np.ndarray, mask=None) -> set[int]:
    """Indices of the colliding pairs, one fresh computeCollision per pair."""
    data, gdata = reference(robot)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, q)
    n = len(robot.collision_model.collisionPairs)
    return {k for k in range(n)
            if (mask is None or mask[k]) and pin.computeCollision(robot.collision_model, gdata, k)}


def random_configurations(robot, n, seed):
    space = make_space(robot)
    rng = np.random.default_rng(seed)
    return [space.random(rng) for _ in range(n)]


@pytest.mark.parametrize("scene", ["ur5_obstacles", "ur5_pokeball"])
def test_check_agrees_with_pinocchio(scene, request):
    robot: CompositeRobot = request.getfixturevalue(scene)
    checker = CollisionChecker(robot)
    data, gdata = reference(robot)
    n_colliding = 0
    for q in random_configurations(robot, N_CONFIGS, seed=1):
        expected = pin.computeCollisions(robot.model, data, robot.collision_model, gdata, q, True)
        assert checker.in_collision(q) == expected
        report = checker.check(q)
        assert (report is not None) == expected
        if report is None:
            continue
        n_colliding += 1
        assert isinstance(report, CollisionReport)
        assert checker.first_report() == report  # the report of the last check
        k = report.pair.index
        # the reported pair really collides, checked on its own in fresh data
        fresh, fresh_g = reference(robot)
        pin.updateGeometryPlacements(robot.model, fresh, robot.collision_model, fresh_g, q)
        assert pin.computeCollision(robot.collision_model, fresh_g, k)
        cp = robot.collision_model.collisionPairs[k]
        names = {robot.collision_model.geometryObjects[cp.first].name,
                 robot.collision_model.geometryObjects[cp.second].name}
        assert names == {report.pair.first, report.pair.second}
        # one of the colliding pairs (the broadphase's first, not always the lowest index)
        assert k in colliding_pairs(robot, q)
        assert report.penetration <= 0
        assert report.pair.first in str(report) and report.pair.second in str(report)
    assert checker.calls == 2 * N_CONFIGS
    # the sample exercises both outcomes
    assert 0.1 * N_CONFIGS < n_colliding < 0.95 * N_CONFIGS


@pytest.mark.parametrize("scene", ["ur5_obstacles", "ur5_pokeball"])
def test_all_collisions_lists_every_colliding_pair(scene, request):
    robot: CompositeRobot = request.getfixturevalue(scene)
    checker = CollisionChecker(robot)
    several = 0
    for q in random_configurations(robot, 60, seed=2):
        found = {r.pair.index for r in checker.all_collisions(q)}
        assert found == colliding_pairs(robot, q)
        several += len(found) > 1
        # a stop-at-first check after an all-pairs one reports a current collision
        rep = checker.check(q)
        assert (rep is None) == (not found)
        if rep is not None:
            assert rep.pair.index in found
    assert several > 0


def test_inactive_pairs_are_not_checked(ur5_pokeball):
    robot = ur5_pokeball
    checker = CollisionChecker(robot)
    ball = [("pokeball/" in p.first) or ("pokeball/" in p.second) for p in robot.collision_pairs]
    checker.set_active(ball)
    np.testing.assert_array_equal(checker.active, ball)
    np.testing.assert_array_equal(checker.active_indices(), np.nonzero(ball)[0])
    n_ball = 0
    for q in random_configurations(robot, 150, seed=3):
        expected = colliding_pairs(robot, q, mask=ball)
        rep = checker.check(q)
        assert (rep is not None) == bool(expected)
        if rep is not None:
            n_ball += 1
            assert rep.pair.index in expected
        assert {r.pair.index for r in checker.all_collisions(q)} == expected
    assert n_ball > 0
    checker.set_active([False] * len(robot.collision_pairs))
    q = random_configurations(robot, 1, seed=4)[0]
    assert checker.check(q) is None
    with pytest.raises(ValueError, match=str(len(robot.collision_pairs))):
        checker.set_active([True, False])


def test_inactive_pairs_at_construction(ur5_obstacles):
    mask = np.zeros(len(ur5_obstacles.collision_pairs), dtype=bool)
    checker = CollisionChecker(ur5_obstacles, active=mask)
    assert not any(checker.in_collision(q) for q in random_configurations(ur5_obstacles, 20, seed=5))


@pytest.mark.parametrize("scene", ["ur5_obstacles", "ur5_pokeball"])
def test_distance_lower_bounds_are_below_exact_distances(scene, request):
    """What certified validation relies on: coal's bound never exceeds the distance."""
    robot: CompositeRobot = request.getfixturevalue(scene)
    checker = CollisionChecker(robot)
    data, gdata = reference(robot)
    gm = robot.collision_model
    free = 0
    for q in random_configurations(robot, 120, seed=6):
        report, bounds = checker.distance_lower_bounds(q)
        if report is not None:
            assert bounds.size == 0
            assert pin.computeCollisions(robot.model, data, gm, gdata, q, True)
            continue
        free += 1
        assert bounds.shape == (len(robot.collision_pairs),)
        pin.updateGeometryPlacements(robot.model, data, gm, gdata, q)
        exact = np.array([pin.computeDistance(gm, gdata, k).min_distance for k in range(len(gm.collisionPairs))])
        assert np.all(bounds > 0)
        assert np.all(bounds <= exact + 1e-9), np.max(bounds - exact)
        if free >= 25:
            break
    assert free >= 10


def test_distance_lower_bounds_do_not_depend_on_previous_calls(ur5_obstacles):
    checker = CollisionChecker(ur5_obstacles)
    qs = [q for q in random_configurations(ur5_obstacles, 200, seed=8) if not checker.in_collision(q)]
    checker = CollisionChecker(ur5_obstacles)
    _, first = checker.distance_lower_bounds(qs[0])
    for q in qs[1:20]:
        checker.distance_lower_bounds(q)
    _, again = checker.distance_lower_bounds(qs[0])
    np.testing.assert_array_equal(again, first)
