"""The simulator's pybullet clients (prsr.sim._world.physics_client): reused clients are
emptied first, so a run gives the same bits in a reused client as in a new one."""

from __future__ import annotations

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


def test_clients_inherited_from_another_process_are_not_reused(monkeypatch):
    _drop_idle_clients()
    with _world.physics_client() as cid:
        pass
    assert _world._IDLE == [cid]
    monkeypatch.setattr(_world, "_IDLE_PID", [-1])  # as in a forked child
    with _world.physics_client() as other:
        assert other != cid
    assert _world._IDLE == [other]
    p.disconnect(physicsClientId=cid)  # the "parent's" client, forgotten by the pool
