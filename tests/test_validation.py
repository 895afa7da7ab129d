"""Configuration and path validation.

The certified validator is checked against an independent dense reference written here
against pinocchio and coal only: a straight path is sampled so finely that no point of
any collision geometry moves more than 0.5 mm between two consecutive samples, and every
sample is checked. Paths are short random straight paths that graze a 2 mm thick plate,
moving all joints at once (and the free-flying ball in the pokeball scene).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import make_space

from foliation.collision import CollisionChecker
from foliation.model import CompositeRobot
from foliation.model.reach import ancestors
from foliation.paths import PathVector, StraightPath
from foliation.validation import (
    CertifiedValidator,
    DiscretizedValidator,
    FailureReason,
    validate_configuration,
)

DENSE_STEP = 5e-4  # metres: the most any point of a body moves between two dense samples


# -- the independent reference ----------------------------------------------------------
class DenseChecker:
    """Collision check of a straight path at 0.5 mm resolution, with pinocchio and coal.

    Each geometry is enclosed in its bounding sphere (centre ``c``, radius ``r`` in the
    geometry frame). Between two placements ``(R_a, t_a)`` and ``(R_b, t_b)`` a point
    ``x`` of the geometry moves by at most ``|c_b - c_a| + ||R_b - R_a||_F r`` (world
    centre displacement plus the rotation acting on ``x - c``). The path is subdivided
    until that bound is below :data:`DENSE_STEP` for every geometry and every step.
    """

    def __init__(self, robot: CompositeRobot, space):
        self.robot, self.space = robot, space
        self.model, self.gm = robot.model, robot.collision_model
        self.data, self.gdata = self.model.createData(), pin.GeometryData(self.gm)
        centres, radii = [], []
        for go in self.gm.geometryObjects:
            go.geometry.computeLocalAABB()
            centres.append(np.asarray(go.geometry.aabb_center, dtype=float))
            radii.append(float(go.geometry.aabb_radius))
        self.centres, self.radii = centres, np.array(radii)

    def _placements(self, qs):
        G = self.gm.ngeoms
        C, R = np.empty((len(qs), G, 3)), np.empty((len(qs), G, 3, 3))
        for i, q in enumerate(qs):
            pin.updateGeometryPlacements(self.model, self.data, self.gm, self.gdata, q)
            for g in range(G):
                M = self.gdata.oMg[g]
                C[i, g] = M.act(self.centres[g])
                R[i, g] = M.rotation
        return C, R

    def samples(self, q0, q1):
        """``(u, q)``: parameters in [0, 1] and configurations, fine enough."""
        n = 16
        while True:
            us = np.linspace(0.0, 1.0, n + 1)
            qs = [self.space.interpolate(q0, q1, u) for u in us]
            C, R = self._placements(qs)
            moves = (np.linalg.norm(np.diff(C, axis=0), axis=2)
                     + np.linalg.norm(np.diff(R, axis=0), axis=(2, 3)) * self.radii)
            worst = float(moves.max())
            if worst < DENSE_STEP:
                return us, qs
            n = int(np.ceil(n * worst / DENSE_STEP * 1.1))

    def first_collision(self, q0, q1) -> float | None:
        """Parameter ``u`` of the first colliding sample, ``None`` if all are free."""
        for u, q in zip(*self.samples(q0, q1)):
            if pin.computeCollisions(self.model, self.data, self.gm, self.gdata, q, True):
                return float(u)
        return None


class PathMaker:
    """Random short straight paths near the plate, all joints moving."""

    def __init__(self, robot: CompositeRobot, space, rng):
        self.robot, self.space, self.rng = robot, space, rng
        self.plate = np.array(["plate/" in p.first or "plate/" in p.second for p in robot.collision_pairs])
        self.all = CollisionChecker(robot)
        self.plate_only = CollisionChecker(robot, active=self.plate)
        self.data, self.gdata = robot.model.createData(), pin.GeometryData(robot.collision_model)

    def direction(self):
        d = self.rng.standard_normal(self.space.nv)
        return d / np.linalg.norm(d * self.space.weights)  # unit weighted length

    def free(self, q):
        return self.space.within_bounds(q) and not self.all.in_collision(q)

    def plate_distance(self, q):
        gm = self.robot.collision_model
        pin.updateGeometryPlacements(self.robot.model, self.data, gm, self.gdata, q)
        return min(pin.computeDistance(gm, self.gdata, int(k)).min_distance for k in np.nonzero(self.plate)[0])

    def touching(self):
        """A free configuration within 1e-4 (weighted) of touching the plate, by bisection."""
        sp = self.space
        while True:
            qc = sp.random(self.rng)
            if not self.plate_only.in_collision(qc):
                continue
            qf = sp.integrate(qc, 0.3 * self.direction())
            if not sp.within_bounds(qf) or self.plate_only.in_collision(qf):
                continue
            lo, hi = 0.0, 1.0  # lo in contact with the plate, hi not
            while hi - lo > 1e-4:
                mid = 0.5 * (lo + hi)
                if self.plate_only.in_collision(sp.interpolate(qc, qf, mid)):
                    lo = mid
                else:
                    hi = mid
            q = sp.interpolate(qc, qf, hi)
            if self.free(q):
                return q

    def grazing(self):
        """A path through a configuration touching the plate, free at both ends."""
        while True:
            qm = self.touching()
            for _ in range(20):
                d = self.direction()
                a, b = self.rng.uniform(0.005, 0.04, 2)
                q0, q1 = self.space.integrate(qm, -a * d), self.space.integrate(qm, b * d)
                if self.free(q0) and self.free(q1):
                    return q0, q1

    def near(self):
        """A path of length 0.02 to 0.1 starting within 3 cm of the plate, free at both ends."""
        while True:
            q0 = self.space.random(self.rng)
            if not self.free(q0) or self.plate_distance(q0) > 0.03:
                continue
            q1 = self.space.integrate(q0, self.rng.uniform(0.02, 0.1) * self.direction())
            if self.free(q1):
                return q0, q1


SCENES = {"ur5_plate": (150, 100), "pokeball_plate": (80, 60)}  # grazing, near paths


@pytest.fixture(scope="module", params=list(SCENES))
def plate_cases(request):
    """Paths near the plate, their dense verdict and the certified validator's results."""
    robot = request.getfixturevalue(request.param)
    space = make_space(robot)
    maker = PathMaker(robot, space, np.random.default_rng(11))
    n_grazing, n_near = SCENES[request.param]
    grazing = [maker.grazing() for _ in range(n_grazing)]
    near = [maker.near() for _ in range(n_near)]
    dense = DenseChecker(robot, space)
    checker = CollisionChecker(robot)
    validator = CertifiedValidator(robot, space, checker)
    cases = []
    for kind, ends in [("grazing", e) for e in grazing] + [("near", e) for e in near]:
        path = StraightPath(space, *ends)
        cases.append(dict(kind=kind, path=path, dense=dense.first_collision(*ends),
                          result=validator.validate(path)))
    return dict(robot=robot, space=space, checker=checker, dense=dense, cases=cases)


def test_certified_never_accepts_a_colliding_path(plate_cases):
    colliding = [c for c in plate_cases["cases"] if c["dense"] is not None]
    # the scenario is a real test: many paths graze the plate between free ends
    assert len(colliding) >= 0.3 * len([c for c in plate_cases["cases"] if c["kind"] == "grazing"])
    accepted = [c for c in colliding if c["result"].valid]
    assert not accepted, f"{len(accepted)} colliding paths certified, e.g. {accepted[0]['path'].q0}"


def test_certified_accepts_most_free_paths(plate_cases):
    free = [c for c in plate_cases["cases"] if c["kind"] == "near" and c["dense"] is None]
    assert len(free) >= 20
    accepted = sum(c["result"].valid for c in free)
    assert accepted > 0.5 * len(free)


def test_discretized_validation_misses_thin_obstacles(plate_cases):
    """What the certified validator is for: a coarse discretization lets some through."""
    space, checker = plate_cases["space"], plate_cases["checker"]
    coarse = DiscretizedValidator(space, checker, step=0.05)
    missed = [c for c in plate_cases["cases"] if c["dense"] is not None and coarse.validate(c["path"]).valid]
    assert missed


def test_certified_failures_name_the_pair_and_keep_a_free_prefix(plate_cases):
    robot, dense = plate_cases["robot"], plate_cases["dense"]
    names = {(p.first, p.second) for p in robot.collision_pairs}
    refused = [c for c in plate_cases["cases"] if not c["result"].valid]
    assert refused
    for c in refused:
        res, path = c["result"], c["path"]
        f = res.failure
        assert f.reason in (FailureReason.COLLISION, FailureReason.CLEARANCE)
        assert f.collision is not None
        pair = f.collision.pair
        assert (pair.first, pair.second) in names
        assert pair.first in f.message and pair.second in f.message
        assert 0.0 <= res.valid_until <= f.t + 1e-12 <= path.length + 1e-12
        assert res.prefix.length == pytest.approx(res.valid_until, abs=1e-12)
        assert res.collision_calls > 0
        if c["kind"] == "grazing":
            assert "plate/" in pair.first or "plate/" in pair.second
    for c in refused[:25]:
        prefix = c["result"].prefix
        if prefix.length > 0:
            assert dense.first_collision(prefix.initial, prefix.end) is None


def test_certified_validation_of_path_vectors(plate_cases):
    space = plate_cases["space"]
    validator = CertifiedValidator(plate_cases["robot"], space, plate_cases["checker"])
    free = [c["path"] for c in plate_cases["cases"] if c["kind"] == "near" and c["result"].valid]
    bad = next(c["path"] for c in plate_cases["cases"] if c["dense"] is not None)
    a = free[0]
    link = StraightPath(space, a.end, bad.initial)
    pv = PathVector(space, [a, link, bad])
    res = validator.validate(pv)
    direct = validator.validate(link)
    if direct.valid:
        second = validator.validate(bad)
        assert not res.valid
        offset = a.length + link.length
        assert res.valid_until == pytest.approx(offset + second.valid_until)
        assert res.failure.t == pytest.approx(offset + second.failure.t)
    assert not res.valid
    assert res.prefix.length == pytest.approx(res.valid_until)
    whole = validator.validate(PathVector(space, [a, a.reversed()]))
    assert whole.valid and whole.valid_until == pytest.approx(2 * a.length)


# -- velocity bounds of certified validation --------------------------------------------
def body_points(go) -> np.ndarray:
    """Points of a collision geometry in its own frame (vertices, corners, sphere poles)."""
    g = go.geometry
    if hasattr(g, "vertices"):
        return np.asarray(g.vertices())
    if hasattr(g, "halfSide"):
        h = np.asarray(g.halfSide)
        return np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    if hasattr(g, "halfLength"):  # cylinder along z: points on both rims
        a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        rim = np.c_[g.radius * np.cos(a), g.radius * np.sin(a)]
        return np.vstack([np.c_[rim, np.full(16, z)] for z in (-g.halfLength, g.halfLength)])
    if hasattr(g, "radius"):  # sphere
        return g.radius * np.vstack([np.eye(3), -np.eye(3)])
    raise AssertionError(f"no sample points for {type(g).__name__}")


@pytest.mark.parametrize("scene", ["ur5_obstacles", "ur5_pokeball"])
def test_velocity_bounds_exceed_observed_speeds(scene, request):
    """Every point of A moves relative to B no faster than the bound of pair (A, B).

    Speeds are measured in the frame of the deepest joint carrying both bodies, by finite
    differences of actual placements; the bound must exceed the sum of the fastest point
    speeds of the two bodies.
    """
    robot: CompositeRobot = request.getfixturevalue(scene)
    space = make_space(robot)
    checker = CollisionChecker(robot)
    validator = CertifiedValidator(robot, space, checker)
    model, gm = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gm)
    points = [body_points(go) for go in gm.geometryObjects]
    rng = np.random.default_rng(5)
    du = 1e-6

    def world_points(q):
        pin.updateGeometryPlacements(model, data, gm, gdata, q)
        oMi = [M.copy() for M in data.oMi]
        return oMi, [pts @ gdata.oMg[g].rotation.T + gdata.oMg[g].translation for g, pts in enumerate(points)]

    for _ in range(6):
        q0, q1 = space.random(rng), space.random(rng)
        V = validator.velocity_bounds(q0, q1)
        assert V.shape == (len(robot.collision_pairs),) and np.all(V > 0)
        for u in (0.1, 0.6):
            oMi_a, Pa = world_points(space.interpolate(q0, q1, u))
            oMi_b, Pb = world_points(space.interpolate(q0, q1, u + du))
            for k, p in enumerate(robot.collision_pairs):
                common = set(ancestors(model, p.first_joint)) & set(ancestors(model, p.second_joint))
                c = max(common) if common else 0  # ancestors of a joint have smaller ids
                speed = 0.0
                for name in (p.first, p.second):
                    g = gm.getGeometryId(name)
                    # positions in the common joint's frame
                    ra = (Pa[g] - oMi_a[c].translation) @ oMi_a[c].rotation
                    rb = (Pb[g] - oMi_b[c].translation) @ oMi_b[c].rotation
                    speed += np.max(np.linalg.norm(rb - ra, axis=1)) / du
                assert speed <= V[k] * (1 + 1e-4) + 1e-6, (str(p), speed, V[k])


def test_velocity_bounds_of_fixed_pairs_are_zero(ur5_pokeball):
    space = make_space(ur5_pokeball)
    checker = CollisionChecker(ur5_pokeball)
    validator = CertifiedValidator(ur5_pokeball, space, checker)
    q0 = space.random(np.random.default_rng(1))
    q1 = q0.copy()
    q1[6:9] += [0.05, 0.0, 0.0]  # only the ball moves (a translation)
    V = validator.velocity_bounds(q0, q1)
    for k, p in enumerate(ur5_pokeball.collision_pairs):
        if "pokeball/" in p.first or "pokeball/" in p.second:
            assert V[k] == pytest.approx(0.05)
        else:
            assert V[k] == 0.0


# -- discretized validation -------------------------------------------------------------
def first_colliding_sample(robot, path, step):
    """Index and parameters of the discretized samples, computed here with pinocchio."""
    L = path.length
    n = max(int(np.ceil(L / step - 1e-12)), 1)
    ts = [L * i / n for i in range(n + 1)]
    data, gdata = robot.model.createData(), pin.GeometryData(robot.collision_model)
    for i, t in enumerate(ts):
        if pin.computeCollisions(robot.model, data, robot.collision_model, gdata, path(t), True):
            return i, ts
    return None, ts


def colliding_path(robot, space, rng, checker):
    """A straight path between two free configurations through a collision."""
    while True:
        q0, q1 = space.random(rng), space.random(rng)
        if checker.in_collision(q0) or checker.in_collision(q1):
            continue
        p = StraightPath(space, q0, q1)
        i, _ = first_colliding_sample(robot, p, 0.01)
        if i is not None:
            return p


def free_path(space, rng, checker, length=0.3):
    while True:
        q0 = space.random(rng)
        d = rng.standard_normal(space.nv)
        q1 = space.integrate(q0, length * d / np.linalg.norm(d * space.weights))
        if not space.within_bounds(q1):
            continue
        p = StraightPath(space, q0, q1)
        if all(not checker.in_collision(q) for q in p.sample(0.002)[1]):
            return p


def test_discretized_returns_the_prefix_before_the_first_colliding_sample(ur5_obstacles):
    space = make_space(ur5_obstacles)
    checker = CollisionChecker(ur5_obstacles)
    rng = np.random.default_rng(2)
    for step in (0.05, 0.2):
        validator = DiscretizedValidator(space, checker, step)
        for _ in range(10):
            path = colliding_path(ur5_obstacles, space, rng, checker)
            k, ts = first_colliding_sample(ur5_obstacles, path, step)
            res = validator.validate(path)
            if k is None:  # the collision falls between samples
                assert res.valid and res.collision_calls == len(ts)
                continue
            assert k > 0  # both ends are free
            assert not res.valid
            assert res.valid_until == pytest.approx(ts[k - 1])
            assert res.failure.t == pytest.approx(ts[k])
            assert res.failure.reason is FailureReason.COLLISION
            np.testing.assert_allclose(space.difference(res.failure.q, path(ts[k])), 0.0, atol=1e-12)
            assert res.collision_calls == k + 1
            assert res.prefix.length == pytest.approx(ts[k - 1])
            np.testing.assert_allclose(space.difference(res.prefix.end, path(ts[k - 1])), 0.0, atol=1e-9)
            # the report names a pair that really collides at the failing sample
            pair = res.failure.collision.pair
            assert pair.first in res.failure.message and pair.second in res.failure.message
            gdata = pin.GeometryData(ur5_obstacles.collision_model)
            pin.updateGeometryPlacements(ur5_obstacles.model, ur5_obstacles.model.createData(),
                                         ur5_obstacles.collision_model, gdata, res.failure.q)
            assert pin.computeCollision(ur5_obstacles.collision_model, gdata, pair.index)


def test_certified_refuses_paths_into_obstacles_at_the_probed_collision(ur5_obstacles):
    """A path whose probes hit an obstacle is refused with that collision (a real one),
    after few checks, and keeps a certified prefix that stops short of the obstacle."""
    space = make_space(ur5_obstacles)
    checker = CollisionChecker(ur5_obstacles)
    validator = CertifiedValidator(ur5_obstacles, space, checker)
    dense = DenseChecker(ur5_obstacles, space)
    rng = np.random.default_rng(5)
    probed = 0
    for _ in range(12):
        path = colliding_path(ur5_obstacles, space, rng, checker)
        k, ts = first_colliding_sample(ur5_obstacles, path, validator.probe_step)
        res = validator.validate(path)
        assert not res.valid
        if k is None:  # the collision falls between probes: found by the advancement
            continue
        probed += 1
        f = res.failure
        assert f.reason is FailureReason.COLLISION
        assert f.t == pytest.approx(ts[k])  # the first colliding probe
        gdata = pin.GeometryData(ur5_obstacles.collision_model)
        pin.updateGeometryPlacements(ur5_obstacles.model, ur5_obstacles.model.createData(),
                                     ur5_obstacles.collision_model, gdata, f.q)
        assert pin.computeCollision(ur5_obstacles.collision_model, gdata, f.collision.pair.index)
        assert res.valid_until < f.t
        if res.prefix.length > 0:
            assert dense.first_collision(res.prefix.initial, res.prefix.end) is None
        # the probes up to the hit, then an advancement that stops before the contact
        assert res.collision_calls < k + 60
    assert probed >= 6


def test_discretized_accepts_free_paths(ur5_obstacles):
    space = make_space(ur5_obstacles)
    checker = CollisionChecker(ur5_obstacles)
    path = free_path(space, np.random.default_rng(3), checker)
    for step in (0.05, 0.013):
        res = DiscretizedValidator(space, checker, step).validate(path)
        assert res.valid and res.failure is None
        assert res.valid_until == path.length and res.prefix is path
        assert res.collision_calls == int(np.ceil(path.length / step)) + 1
    res = CertifiedValidator(ur5_obstacles, space, checker).validate(path)
    assert res.valid and res.valid_until == path.length and res.collision_calls >= 1


def test_discretized_validation_of_path_vectors(ur5_obstacles):
    space = make_space(ur5_obstacles)
    checker = CollisionChecker(ur5_obstacles)
    rng = np.random.default_rng(4)
    good = free_path(space, rng, checker)
    bad = colliding_path(ur5_obstacles, space, rng, checker)
    pv = PathVector(space, [good, StraightPath(space, good.end, bad.initial), bad])
    validator = DiscretizedValidator(space, checker, 0.01)
    res = validator.validate(pv)
    first = validator.validate(pv.paths[1])
    offset = good.length
    if first.valid:
        second = validator.validate(bad)
        offset += pv.paths[1].length
        first = second
    assert not res.valid
    assert res.valid_until == pytest.approx(offset + first.valid_until)
    assert res.failure.t == pytest.approx(offset + first.failure.t)
    assert isinstance(res.prefix, PathVector)
    assert res.prefix.length == pytest.approx(res.valid_until)


def test_bounds_failures(ur5_obstacles):
    space = make_space(ur5_obstacles)
    checker = CollisionChecker(ur5_obstacles)
    rng = np.random.default_rng(6)
    upper = space.upper[0]
    while True:  # a collision-free path whose end is just beyond the first joint's bound
        q0 = space.random(rng)
        q0[0] = upper - 0.02
        q_out = q0.copy()
        q_out[0] = upper + 0.01
        out = StraightPath(space, q0, q_out)
        if all(not checker.in_collision(q) for q in out.sample(0.001)[1]):
            break
    t_out = out.length * 2 / 3  # where the bound is crossed
    disc = DiscretizedValidator(space, checker, out.length / 6)
    res = disc.validate(out)
    assert not res.valid and res.failure.reason is FailureReason.BOUNDS
    assert res.failure.t > t_out >= res.valid_until - 1e-12
    cert = CertifiedValidator(ur5_obstacles, space, checker)
    res2 = cert.validate(out)
    assert not res2.valid and res2.failure.reason is FailureReason.BOUNDS
    for r in (res, res2):
        assert "ur5/shoulder_pan_joint" in r.failure.message
        assert r.failure.collision is None
    f = validate_configuration(space, checker, q_out, t=1.5)
    assert f.reason is FailureReason.BOUNDS and f.t == 1.5
    assert validate_configuration(space, checker, q0) is None


def test_paths_starting_in_collision(ur5_obstacles):
    space = make_space(ur5_obstacles)
    checker = CollisionChecker(ur5_obstacles)
    rng = np.random.default_rng(7)
    q0 = space.random(rng)
    while not checker.in_collision(q0):
        q0 = space.random(rng)
    path = StraightPath(space, q0, space.random(rng))
    for validator in (DiscretizedValidator(space, checker, 0.05), CertifiedValidator(ur5_obstacles, space, checker)):
        res = validator.validate(path)
        assert not res.valid and res.valid_until == 0.0 and res.failure.t == 0.0
        assert res.failure.reason is FailureReason.COLLISION
        assert res.prefix.length == 0.0
    f = validate_configuration(space, checker, q0)
    assert f.reason is FailureReason.COLLISION and str(f.collision) in f.message


def test_validator_options_are_checked(ur5_obstacles):
    space = make_space(ur5_obstacles)
    checker = CollisionChecker(ur5_obstacles)
    with pytest.raises(ValueError, match="step"):
        DiscretizedValidator(space, checker, 0.0)
    with pytest.raises(ValueError, match="min_clearance"):
        CertifiedValidator(ur5_obstacles, space, checker, min_clearance=0.0)
    with pytest.raises(ValueError, match="probe_step"):
        CertifiedValidator(ur5_obstacles, space, checker, probe_step=-0.1)


def test_validators_of_one_robot_share_their_speed_tables(ur5_obstacles):
    """Every transition's validator uses the same read-only speed-bound tables, and a
    validator on another space of the robot gets its own."""
    space = make_space(ur5_obstacles)
    a = CertifiedValidator(ur5_obstacles, space, CollisionChecker(ur5_obstacles))
    b = CertifiedValidator(ur5_obstacles, space, CollisionChecker(ur5_obstacles))
    assert a._A_rot_all is b._A_rot_all and not a._A_rot_all.flags.writeable
    other = CertifiedValidator(ur5_obstacles, make_space(ur5_obstacles), CollisionChecker(ur5_obstacles))
    assert other._A_rot_all is not a._A_rot_all
    np.testing.assert_array_equal(other._A_rot_all, a._A_rot_all)
    rng = np.random.default_rng(4)
    q0, q1 = space.random(rng), space.random(rng)
    np.testing.assert_array_equal(a.velocity_bounds(q0, q1), other.velocity_bounds(q0, q1))
