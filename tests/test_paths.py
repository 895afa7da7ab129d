"""Straight paths and path vectors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from foliation.paths import PathVector, StraightPath

ATOL = 1e-9


def assert_same(space, q0, q1, atol=ATOL):
    np.testing.assert_allclose(space.difference(q0, q1), np.zeros(space.nv), atol=atol)


@pytest.fixture
def three(pokeball_space, rng):
    return [pokeball_space.random(rng) for _ in range(3)]


def test_straight_path_length_and_ends(pokeball_space, three):
    space = pokeball_space
    q0, q1, _ = three
    p = StraightPath(space, q0, q1)
    assert p.length == pytest.approx(space.distance(q0, q1))
    assert p.length > 0
    assert_same(space, p(0.0), q0)
    assert_same(space, p(p.length), q1)
    assert_same(space, p.initial, q0)
    assert_same(space, p.end, q1)
    # evaluation is clipped to the parameter interval
    assert_same(space, p(-1.0), q0)
    assert_same(space, p(p.length + 1.0), q1)
    # the parameter is the distance travelled
    for t in (0.1 * p.length, 0.5 * p.length, 0.9 * p.length):
        assert space.distance(q0, p(t)) == pytest.approx(t, abs=1e-9)
    # the path keeps copies of its ends
    q0[0] += 1.0
    assert_same(space, p.initial, three[0] - np.r_[1.0, np.zeros(12)])


def test_zero_length_path(pokeball_space, three):
    p = StraightPath(pokeball_space, three[0], three[0])
    assert p.length == 0.0
    assert_same(pokeball_space, p(0.3), three[0])
    t, q = p.sample(0.1)
    assert t.shape == (1,) and q.shape == (1, 13)


@settings(max_examples=60, deadline=None)
@given(a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0), seed=st.integers(0, 2**32 - 1))
def test_extract_is_the_sub_path(pokeball_space, a, b, seed):
    space = pokeball_space
    rng = np.random.default_rng(seed)
    p = StraightPath(space, space.random(rng), space.random(rng))
    t0, t1 = a * p.length, b * p.length
    e = p.extract(t0, t1)
    assert e.length == pytest.approx(abs(t1 - t0), abs=1e-12)
    assert_same(space, e.initial, p(t0), atol=1e-8)
    assert_same(space, e.end, p(t1), atol=1e-8)
    for s in (0.25, 0.5, 0.75):
        # same point as on the original path (reversed when t1 < t0)
        assert_same(space, e(s * e.length), p(t0 + s * (t1 - t0)), atol=1e-7)


def test_reversed(pokeball_space, three):
    space = pokeball_space
    p = StraightPath(space, three[0], three[1])
    r = p.reversed()
    assert r.length == pytest.approx(p.length)
    for s in (0.0, 0.3, 0.5, 1.0):
        assert_same(space, r(s * p.length), p((1 - s) * p.length), atol=1e-8)
    assert_same(space, r.reversed()(0.2 * p.length), p(0.2 * p.length), atol=1e-8)


def test_path_vector_concatenation(pokeball_space, three):
    space = pokeball_space
    a, b, c = three
    p1, p2 = StraightPath(space, a, b), StraightPath(space, b, c)
    pv = PathVector(space, [p1, p2])
    assert len(pv) == 2
    assert pv.length == pytest.approx(p1.length + p2.length)
    assert pv.segment_bounds() == [(0.0, p1.length), (p1.length, p1.length + p2.length)]
    assert_same(space, pv.initial, a)
    assert_same(space, pv(p1.length), b)
    assert_same(space, pv.end, c, atol=1e-8)
    for t in (0.3 * p1.length, 0.9 * p1.length):
        assert_same(space, pv(t), p1(t))
    for t in (0.2 * p2.length, 0.7 * p2.length):
        assert_same(space, pv(p1.length + t), p2(t))
    # nested vectors are flattened
    nested = PathVector(space, [pv, StraightPath(space, c, a)])
    assert len(nested) == 3
    assert all(isinstance(p, StraightPath) for p in nested.paths)
    assert nested.length == pytest.approx(pv.length + space.distance(c, a))
    with pytest.raises(ValueError):
        PathVector(space)(0.0)


def test_path_vector_extract_and_reverse(pokeball_space, three):
    space = pokeball_space
    a, b, c = three
    pv = PathVector(space, [StraightPath(space, a, b), StraightPath(space, b, c)])
    L1 = pv.paths[0].length
    t0, t1 = 0.5 * L1, L1 + 0.5 * pv.paths[1].length
    e = pv.extract(t0, t1)
    assert len(e) == 2
    assert e.length == pytest.approx(t1 - t0)
    for s in np.linspace(0, 1, 7):
        assert_same(space, e(s * e.length), pv(t0 + s * (t1 - t0)), atol=1e-8)
    inside = pv.extract(0.1 * L1, 0.6 * L1)
    assert len(inside) == 1 and inside.length == pytest.approx(0.5 * L1)
    r = pv.reversed()
    assert r.length == pytest.approx(pv.length)
    for s in np.linspace(0, 1, 7):
        assert_same(space, r(s * pv.length), pv((1 - s) * pv.length), atol=1e-8)
    back = pv.extract(t1, t0)
    for s in np.linspace(0, 1, 5):
        assert_same(space, back(s * back.length), pv(t1 - s * (t1 - t0)), atol=1e-8)
    point = pv.extract(L1, L1)
    assert point.length == 0.0
    assert_same(space, point.initial, b)


@settings(max_examples=60, deadline=None)
@given(step=st.floats(0.01, 5.0), seed=st.integers(0, 2**32 - 1))
def test_sample_includes_both_ends(pokeball_space, step, seed):
    space = pokeball_space
    rng = np.random.default_rng(seed)
    a, b, c = (space.random(rng) for _ in range(3))
    for path in (StraightPath(space, a, b),
                 PathVector(space, [StraightPath(space, a, b), StraightPath(space, b, c)])):
        t, q = path.sample(step)
        assert t[0] == 0.0 and t[-1] == pytest.approx(path.length)
        assert q.shape == (len(t), space.nq)
        assert np.all(np.diff(t) <= step + 1e-12) and np.all(np.diff(t) > 0)
        assert len(t) >= 2
        assert_same(space, q[0], path.initial)
        assert_same(space, q[-1], path.end, atol=1e-8)
        k = len(t) // 2
        assert_same(space, q[k], path(t[k]))


def test_sample_rejects_bad_steps(pokeball_space, three):
    p = StraightPath(pokeball_space, three[0], three[1])
    for step in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            p.sample(step)
