"""Checks of given box configurations, and pushing interpenetrating boxes apart (private)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..exceptions import InvalidInputError, SceneError
from ..scene.geometry import Box, overlapping_pairs
from ..scene.options import Container

_FACES = (
    (0, -1, "left wall (x = -width/2)"),
    (1, -1, "door plane (y = 0)"),
    (2, -1, "floor (z = 0)"),
    (0, +1, "right wall (x = +width/2)"),
    (1, +1, "back wall (y = length)"),
    (2, +1, "roof (z = height)"),
)


def as_boxes(boxes, *, allow_empty: bool = False) -> list[Box]:
    """The boxes as a list of :class:`prsr.Box`; dicts (``Box.to_dict`` form) are accepted."""
    if isinstance(boxes, (str, bytes, Mapping)):
        raise InvalidInputError(
            f"boxes must be a sequence of prsr.Box (or dicts with size, position, orientation, "
            f"mass); got {type(boxes).__name__}."
        )
    try:
        items = list(boxes)
    except TypeError:
        raise InvalidInputError(
            f"boxes must be a sequence of prsr.Box; got {type(boxes).__name__}."
        ) from None
    if not items and not allow_empty:
        raise InvalidInputError("boxes must hold at least one box; got an empty sequence.")
    out = []
    for k, b in enumerate(items):
        if isinstance(b, Box):
            out.append(b)
            continue
        if not isinstance(b, Mapping):
            raise InvalidInputError(
                f"boxes[{k}] must be a prsr.Box or a dict with size, position, orientation, mass; "
                f"got {type(b).__name__}."
            )
        unknown = sorted(set(b) - {"size", "position", "orientation", "mass"})
        if unknown:
            raise InvalidInputError(
                f"boxes[{k}] has unknown key(s) {unknown}; valid keys are size, position, "
                "orientation, mass."
            )
        try:
            out.append(Box(**b))
        except TypeError as exc:
            raise InvalidInputError(f"boxes[{k}]: {exc}") from None
        except InvalidInputError as exc:
            raise InvalidInputError(f"boxes[{k}]: {exc}") from None
    return out


def _wall_excess(boxes: list[Box], container: Container) -> np.ndarray:
    """(n, 6) how far each box pokes beyond each face of the interior (>0: outside)."""
    bounds = np.asarray(container.bounds)
    aabbs = np.array([b.aabb for b in boxes])
    out = np.empty((len(boxes), 6))
    out[:, :3] = bounds[:3] - aabbs[:, :3]
    out[:, 3:] = aabbs[:, 3:] - bounds[3:]
    return out


def _cm(x: float) -> str:
    return f"{100 * x:.1f} cm"


def check_configuration(boxes: list[Box], container: Container, tol: float) -> None:
    """Raise :class:`SceneError` for a box outside the container or two overlapping boxes."""
    bounds = np.asarray(container.bounds)
    excess = _wall_excess(boxes, container)
    for k, b in enumerate(boxes):
        c = np.asarray(b.position)
        if np.any(c < bounds[:3]) or np.any(c > bounds[3:]):
            centre = tuple(round(float(v), 3) for v in c)
            raise SceneError(
                f"boxes[{k}] lies outside the container: its centre {centre} is "
                f"not in the interior x in [{bounds[0]}, {bounds[3]}], y in [0, {bounds[4]}], "
                f"z in [0, {bounds[5]}] (y = 0 is the door, z = 0 the floor)."
            )
        f = int(np.argmax(excess[k]))
        if excess[k, f] > tol:
            raise SceneError(
                f"boxes[{k}] pokes {_cm(excess[k, f])} through the container's {_FACES[f][2]} "
                f"(tolerance {_cm(tol)}). Move it inside, or pass separate=True to push "
                "registered boxes back in."
            )
    pairs = overlapping_pairs(boxes, tol)
    if pairs:
        i, j, depth, _ = max(pairs, key=lambda t: t[2])
        raise SceneError(
            f"boxes[{i}] and boxes[{j}] interpenetrate by {_cm(depth)} (tolerance {_cm(tol)}); "
            f"{len(pairs)} pair(s) overlap. Fix the poses, or pass separate=True to push "
            "registered boxes apart before settling."
        )


def separate_boxes(
    boxes: list[Box],
    container: Container,
    max_separation: float,
    *,
    gap: float = 5e-4,
    max_iterations: int = 500,
) -> tuple[list[Box], np.ndarray]:
    """Translate interpenetrating boxes apart and back into the container.

    Each iteration moves every box by the sum of half the depth (plus ``gap``) of
    each of its overlaps along the separating axis, then back inside the walls and
    above the floor.  Returns the moved boxes and the distance (m) each moved.
    Raises :class:`SceneError` when a box would move more than ``max_separation``
    or the overlaps do not resolve.
    """
    start = np.array([b.position for b in boxes])
    pos = start.copy()
    current = list(boxes)
    bounds = np.asarray(container.bounds)
    for _ in range(max_iterations):
        pairs = overlapping_pairs(current, 0.0)
        excess = _wall_excess(current, container)
        if not pairs and np.all(excess <= 1e-9):
            break
        shift = np.zeros_like(pos)
        for i, j, depth, axis in pairs:
            push = 0.5 * (depth + gap) * axis
            shift[i] -= push
            shift[j] += push
        pos += shift
        # back inside: the walls and floor do not move
        half = np.array([b.half_extents_world for b in current])
        pos = np.clip(pos, bounds[:3] + half, np.maximum(bounds[3:] - half, bounds[:3] + half))
        current = [b.moved(position=x) for b, x in zip(current, pos, strict=True)]
    else:
        pairs = overlapping_pairs(current, 1e-4)
        if pairs:
            i, j, depth, _ = pairs[0]
            raise SceneError(
                f"separate=True could not push boxes[{i}] and boxes[{j}] apart (still "
                f"{_cm(depth)} deep after {max_iterations} iterations); the poses overlap too "
                "much to be a registration error."
            )
    moved = np.linalg.norm(pos - start, axis=1)
    k = int(np.argmax(moved))
    if moved[k] > max_separation:
        raise SceneError(
            f"separate=True would move boxes[{k}] by {_cm(moved[k])}, more than max_separation="
            f"{_cm(max_separation)}; the poses overlap too much to be a registration error "
            "(raise max_separation if they truly are)."
        )
    return current, moved
