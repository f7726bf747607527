"""The simulator's pybullet clients (prsr.sim._world.physics_client): reused clients are
emptied first, so a run gives the same bits in a reused client as in a new one."""

from __future__ import annotations

import multiprocessing
import os

import numpy as np
import pytest

from prsr import Box
from prsr.sim import _world, removal_test
from prsr.sim._pybullet import pybullet as p


def _cube(x, y, z, s=0.4):
    return Box(size=(s, s, s), position=(x, y, z))


TOWER = [_cube(0, 3.0, 0.2), _cube(0, 3.0, 0.6), _cube(0.1, 3.0, 1.0), _cube(-0.8, 3.0, 0.2)]


def _drop_idle_clients():
    while _world._IDLE:
        p.disconnect(physicsClientId=_world._IDLE.pop())


def _same(a, b):
    np.testing.assert_array_equal(a.displacement, b.displacement)
    np.testing.assert_array_equal(a.rotation, b.rotation)
    for x, y in zip(a.boxes, b.boxes, strict=True):
        np.testing.assert_array_equal(x.position, y.position)
        np.testing.assert_array_equal(x.orientation, y.orientation)


def test_a_reused_client_gives_the_bits_of_a_new_one():
    _drop_idle_clients()
    new = removal_test(TOWER, remove=0)  # runs in a newly opened client
    assert len(_world._IDLE) == 1  # ... which is kept for the next run
    removal_test(TOWER[1:], remove=1)  # another world in that client in between
    reused = removal_test(TOWER, remove=0)
    assert new.moved.any()  # the comparison is about a run where boxes fall
    _same(new, reused)


def test_nested_uses_get_different_empty_clients():
    _drop_idle_clients()
    with _world.physics_client() as a:
        _world.add_boxes(a, TOWER, None)
        with _world.physics_client() as b:
            assert b != a
            assert p.getNumBodies(physicsClientId=b) == 0
        assert p.getNumBodies(physicsClientId=a) == len(TOWER)
    with _world.physics_client() as c:  # an idle one, emptied
        assert c in (a, b)
        assert p.getNumBodies(physicsClientId=c) == 0


def test_a_client_whose_use_raised_is_closed_not_kept():
    _drop_idle_clients()
    with pytest.raises(RuntimeError), _world.physics_client() as cid:
        raise RuntimeError("boom")
    assert cid not in _world._IDLE
    assert p.getConnectionInfo(physicsClientId=cid)["isConnected"] == 0


def _idle_clients_seen_by_a_child():
    with _world.physics_client() as cid:  # in the child: a client of its own
        pass
    return cid, len(_world._IDLE)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork on this platform")
def test_a_forked_child_does_not_reuse_its_parents_clients():
    _drop_idle_clients()
    with _world.physics_client() as parent:
        pass
    assert _world._IDLE == [parent]
    with multiprocessing.get_context("fork").Pool(1) as pool:
        child, idle = pool.apply(_idle_clients_seen_by_a_child)
    assert child != parent  # it opened its own (the parent's id is taken in its memory)
    assert idle == 1  # ... which went back to its own, emptied, idle list
    assert _world._IDLE == [parent]  # the parent's is untouched and still usable
    with _world.physics_client() as again:
        assert again == parent and p.getNumBodies(physicsClientId=again) == 0
