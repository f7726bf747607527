"""Hand-built configurations with the support labels a person gives them (private module).

Used by the tests of the labellers and by the label study of
``benchmarks/bench_sim.py``.  Each case is settled first (a leaning plank finds
its own resting pose), so the labels are those of a resting state.
"""

from __future__ import annotations

import math

import numpy as np

from ..scene.geometry import Box

CUBE = (0.4, 0.4, 0.4)
PLANK = (0.1, 0.4, 0.8)
Y = 2.0  # mid depth of the default container


def _cube(x, z, size=CUBE, mass=5.0) -> Box:
    return Box(size=size, position=(x, Y, z), mass=mass)


def _tilted(size, degrees: float, mass: float) -> Box:
    """A box turned about the y axis (positive: its top leans towards +x), on the floor."""
    t = math.radians(degrees)
    box = Box(
        size=size,
        position=(0.0, Y, 0.0),
        orientation=(0.0, math.sin(t / 2), 0.0, math.cos(t / 2)),
        mass=mass,
    )
    return box.moved(position=(0.0, Y, -box.aabb[2] + 0.001))


def _shifted_x(box: Box, dx: float) -> Box:
    x, y, z = box.position
    return box.moved(position=(x + dx, y, z))


def _labels(n: int, edges) -> np.ndarray:
    out = np.zeros((n, n), dtype=bool)
    for i, j in edges:
        out[i, j] = True
    return out


def hand_built_cases() -> dict[str, tuple[list[Box], np.ndarray, str]]:
    """name -> (boxes before settling, a person's support labels, description).

    Labels: ``support[i, j]`` = box i supports box j.
    """
    upright = _cube(0.0, 0.4, size=(0.4, 0.4, 0.8), mass=10.0)
    leaner = _tilted(PLANK, 20.0, 3.0)  # top leans towards +x, onto the upright's left face
    leaner = _shifted_x(leaner, -0.2 - 0.001 - leaner.aabb[3])
    left = _tilted(PLANK, 10.0, 3.0)
    left = _shifted_x(left, -left.aabb[3])
    right = _tilted(PLANK, -10.0, 3.0)
    right = _shifted_x(right, -right.aabb[0])
    return {
        "tower": (
            [_cube(0.0, 0.2), _cube(0.0, 0.6), _cube(0.0, 1.0)],
            _labels(3, [(0, 1), (0, 2), (1, 2)]),
            "three cubes stacked: each supports all above it",
        ),
        "bridge": (
            [_cube(-0.5, 0.2), _cube(0.5, 0.2), Box((1.4, 0.4, 0.1), (0.0, Y, 0.45), mass=3.0)],
            _labels(3, [(0, 2), (1, 2)]),
            "a plank on two cubes: both cubes support it",
        ),
        "side by side": (
            [_cube(-0.4005, 0.2), _cube(0.0, 0.2), _cube(0.4005, 0.2)],
            _labels(3, []),
            "three cubes on the floor, faces touching: no support",
        ),
        "leaning": (
            [upright, leaner],
            _labels(2, [(0, 1)]),
            "a plank leaning on a tall box's side: the tall box supports it",
        ),
        "pinned under a load": (
            [
                _cube(0.0, 0.15, size=(0.3, 0.3, 0.3), mass=5.0),
                Box((0.6, 0.4, 0.4), (0.0, Y, 0.501), mass=10.0),
            ],
            _labels(2, [(0, 1)]),
            "a heavy carton on a small one: the small one supports it, not the reverse",
        ),
        "leaning on each other": (
            [left, right],
            _labels(2, [(0, 1), (1, 0)]),
            "two planks leaning on each other (an A-frame): each supports the other",
        ),
    }
