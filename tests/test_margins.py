"""Security margins (HPP's SecurityMargins): a pair of models' bodies kept a distance
apart, in collision checks, in every distance the checker returns, in certified and
discretized validation, and dropped by the factory where bodies touch (a gripper and what
it grasps, a resting object and its support). Checked against exact distances."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from foliation.cli.main import main
from foliation.collision import CollisionChecker
from foliation.collision.margins import SecurityMargins
from foliation.paths import StraightPath
from foliation.problems import load_problem, resolve_problem
from foliation.validation import CertifiedValidator, DiscretizedValidator

M = 0.02


@pytest.fixture(scope="module")
def scene():
    problem = load_problem(resolve_problem("construction-set")).build()
    return problem


def _exact(robot, checker_free, q) -> np.ndarray:
    """Exact distance of every pair (coal, no margin)."""
    checker_free.place(q)
    return np.array([checker_free.exact_distance(k) for k in range(len(robot.collision_pairs))])


def _random_configurations(space, rng, n):
    out = []
    for _ in range(n):
        q = space.random(rng)
        for k in range(4):  # the objects near the arms
            sl = slice(12 + 7 * k, 12 + 7 * k + 3)
            q[sl] = rng.uniform([-0.4, -0.4, 0.0], [0.4, 0.4, 0.4])
        out.append(q)
    return out


def _geoms(robot, model):
    return [g for g in range(robot.collision_model.ngeoms) if robot.model_of_geometry(g) == model]


def _pair(robot, a, b):
    for k, p in enumerate(robot.collision_pairs):
        if {p.first.split("/")[0], p.second.split("/")[0]} == {a, b}:
            return k
    raise AssertionError(f"no pair {a} / {b}")


def test_margins_between_models_and_inside_one():
    m = SecurityMargins(default=M, between=(("r0", "r1", 0.05), ("r0", "r0", 0.01)))
    assert m.margin("r1", "r0") == 0.05 and m.margin("r0", "r0") == 0.01
    assert m.margin("sphere0", "r1") == M and m.margin("r1", "r1") == 0.0
    with pytest.raises(ValueError, match="finite number >= 0"):
        SecurityMargins(default=-0.01)


def test_lower_bounds_with_a_margin_are_lower_bounds_of_the_distance_minus_the_margin(scene):
    robot, space = scene.robot, scene.space
    margins = SecurityMargins(default=M).pair_margins(robot)
    ck = CollisionChecker(robot, margins=margins)
    free = CollisionChecker(robot)
    rng = np.random.default_rng(3)
    n_free = n_hit = 0
    for q in _random_configurations(space, rng, 30):
        exact = _exact(robot, free, q)
        rep, lb = ck.distance_lower_bounds(q)
        if rep is None:
            n_free += 1
            assert (lb <= exact - margins + 1e-6).all()
            assert (exact >= margins - 1e-6).all()
        else:
            n_hit += 1
            k = rep.pair.index
            assert exact[k] < margins[k] + 1e-6  # a pair within its margin, never a false alarm
        # per-pair calls, hulls and exact distances too
        ck.place(q)
        for k in range(0, len(robot.collision_pairs), 7):
            if exact[k] <= margins[k]:  # within the margin: reported in collision
                assert ck.pair_lower_bound(k) <= 0
                continue
            assert ck.pair_lower_bound(k) <= exact[k] - margins[k] + 1e-6
            assert ck.hull_distance(k) <= exact[k] - margins[k] + 1e-6
            assert ck.exact_distance(k) == pytest.approx(exact[k] - margins[k], abs=1e-9)
    assert n_free >= 3 and n_hit >= 3


def _sphere_path(scene, gap: float):
    """sphere0 passing sphere1 (radius 0.02) at a surface distance ``gap``, both 0.1 m up."""
    q0 = scene.q_init.copy()
    q0[19 + 2] = 0.1  # sphere1 at (-0.05, -0.16, 0.1)
    q1 = q0.copy()
    y = -0.16 + 0.04 + gap
    q0[12:15] = [0.1, y, 0.1]
    q1[12:15] = [-0.2, y, 0.1]
    return StraightPath(scene.space, q0, q1)


def _sphere_margins(robot):
    return SecurityMargins(between=(("sphere0", "sphere1", M),)).pair_margins(robot)


@pytest.mark.parametrize("method", ["certified", "discretized"])
def test_a_path_closer_than_the_margin_is_refused(scene, method):
    robot, space = scene.robot, scene.space
    path = _sphere_path(scene, 0.015)

    def validator(margins):
        ck = CollisionChecker(robot, margins=margins)
        if method == "certified":
            return CertifiedValidator(robot, space, ck)
        return DiscretizedValidator(space, ck, step=0.002)

    assert validator(None).validate(path).valid
    res = validator(_sphere_margins(robot)).validate(path)
    assert not res.valid
    pair = res.failure.collision.pair
    assert {pair.first, pair.second} == {"sphere0/base_link_0", "sphere1/base_link_0"}
    # farther than the margin: accepted, and the oracle agrees
    wide = _sphere_path(scene, 0.025)
    assert validator(_sphere_margins(robot)).validate(wide).valid


def test_certified_paths_keep_the_margin_by_a_dense_oracle(scene):
    robot, space = scene.robot, scene.space
    resting = [(_geoms(robot, o), _geoms(robot, "ground"))
               for o in ("sphere0", "sphere1", "cylinder0", "cylinder1")]
    margins = SecurityMargins(default=M).pair_margins(robot, resting)
    ck = CollisionChecker(robot, margins=margins)
    validator = CertifiedValidator(robot, space, ck)
    free = CollisionChecker(robot)
    rng = np.random.default_rng(5)
    checked = 0
    q_init = scene.q_init
    for _ in range(10):
        q1 = q_init.copy()
        q1[:12] += rng.uniform(-0.6, 0.6, 12)
        q1[:12] = np.clip(q1[:12], space.lower[:12], space.upper[:12])
        path = StraightPath(space, q_init, q1)
        res = validator.validate(path)
        end = res.valid_until
        if end <= 0:
            continue
        checked += 1
        if checked > 5:
            break
        for t in np.linspace(0, end, 6):
            d = _exact(robot, free, path(t))
            assert (d >= margins - 1e-6).all()
    assert checked >= 3


def test_the_factory_drops_the_margin_where_bodies_touch(scene):
    robot, graph = scene.robot, scene.graph
    grip = _pair_by_link(robot, "r0/wrist_3_link", "sphere0")
    arm = _pair_by_link(robot, "r0/upper_arm_link", "sphere0")
    ground = _pair(robot, "sphere0", "ground")
    spheres = _pair(robot, "sphere0", "sphere1")
    free = graph.state("free").margins
    assert free[ground] == 0 and free[spheres] == M and free[grip] == M
    held = graph.state("r0/gripper grasps sphere0/handle").margins
    assert held[grip] == 0 and held[arm] == M and held[ground] == M
    # the approach to the pregrasp keeps it; the leg that makes the grasp drops it
    assert graph.transition("r0/gripper > sphere0/handle | f_01").margins[grip] == M
    assert graph.transition("r0/gripper > sphere0/handle | f_12").margins[grip] == 0
    # leaving the ground (intersection -> preplacement) drops the support's margin
    assert graph.transition("r0/gripper > sphere0/handle | f_23").margins[ground] == 0
    magnet = graph.state("cylinder0/magnet0 grasps sphere0/magnet").margins
    assert magnet[_pair(robot, "sphere0", "cylinder0")] == 0
    assert magnet[_pair(robot, "sphere1", "cylinder0")] == M


def _pair_by_link(robot, link, model):
    for k, p in enumerate(robot.collision_pairs):
        if (p.first_link == link and p.second.startswith(model + "/")) or \
                (p.second_link == link and p.first.startswith(model + "/")):
            return k
    raise AssertionError(f"no pair {link} / {model}")


def _edited(tmp_path, edit) -> str:
    path = resolve_problem("construction-set")
    d = yaml.safe_load(path.read_text())
    for m in d["models"]:
        for key in ("urdf", "srdf"):
            if key in m and m[key].startswith("package://foliation/"):
                m[key] = str(path.parent / m[key].removeprefix("package://foliation/"))
    edit(d)
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return str(p)


def test_unknown_model_names_are_refused_with_close_matches(tmp_path, capsys):
    p = _edited(tmp_path, lambda d: d["factory"]["security_margins"].update(
        between=[{"models": ["r0", "spehre1"], "margin": 0.01}]))
    assert main(["solve", p, "-q"]) == 2
    err = capsys.readouterr().err
    assert "factory.security_margins.between[0].models[1]" in err and "sphere1" in err
    assert "Traceback" not in err
    p = _edited(tmp_path, lambda d: d["factory"]["placements"]["sphere0"].update(support=["grund"]))
    assert main(["solve", p, "-q"]) == 2
    err = capsys.readouterr().err
    assert "factory.placements.sphere0.support[0]" in err and "ground" in err


def test_negative_margins_are_refused(tmp_path, capsys):
    p = _edited(tmp_path, lambda d: d["factory"]["security_margins"].update(default=-0.1))
    assert main(["solve", p, "-q"]) == 2
    assert "factory.security_margins.default" in capsys.readouterr().err


def test_without_the_support_exemption_the_resting_spheres_are_within_the_margin(tmp_path, capsys):
    # a resting sphere is 1.5 cm above the ground, under the 2 cm margin
    def edit(d):
        for o in d["factory"]["placements"].values():
            o.pop("support")
    assert main(["solve", _edited(tmp_path, edit), "-q"]) == 2
    err = capsys.readouterr().err
    assert "initial configuration is invalid" in err and "ground/ground_base_0" in err
