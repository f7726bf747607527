"""Scene files (``prsr.scene/1``): the detected boxes with their ids, read and written."""

from __future__ import annotations

import difflib
import json
import math
import numbers
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .._files import atomic_write_text, input_file, output_path
from ..exceptions import InvalidInputError, SceneError
from ..scene.geometry import Box
from ._schema import SCENE_SCHEMA

#: Largest magnitude (m) of a box coordinate or size in a scene file: far beyond any
#: container, small enough that squared distances stay finite in float64.
MAX_COORDINATE = 1e4

#: Quaternions whose norm is within this of 1 are renormalised on load (files
#: written from float32 or with few digits); anything further off is an error.
QUATERNION_TOLERANCE = 1e-3

_SCENE_KEYS = {"schema", "frame", "boxes", "metadata"}
_FRAME_KEYS = {"width", "length", "height"}
_BOX_KEYS = {"id", "size", "position", "orientation", "mass"}
_BOX_REQUIRED = ("id", "size", "position")


@dataclass(frozen=True)
class Scene:
    """Detected boxes with their ids, as read from a scene file.

    Attributes
    ----------
    ids : tuple of str
        Unique box ids, in file order; ``ids[k]`` names ``boxes[k]`` and row and
        column ``k`` of every support-probability matrix built from this scene.
    boxes : tuple of Box
    frame : dict or None
        Optional container interior dimensions ``{"width", "length", "height"}``
        in metres (the world frame of :mod:`prsr.sim`: x in [-width/2, width/2],
        y in [0, length] from the door, z in [0, height] from the floor).
        ``prsr decide`` refuses boxes outside it (``docs/schema.md``).
    metadata : dict
        Free-form JSON object carried along unchanged (e.g. the sensor, a time stamp).

    Examples
    --------
    >>> s = Scene(ids=("A",), boxes=(Box(size=(1, 1, 1), position=(0, 0, 0.5)),))
    >>> len(s), s.index("A")
    (1, 0)
    """

    ids: tuple[str, ...]
    boxes: tuple[Box, ...]
    frame: dict | None = None
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("ids", "boxes"):
            value = getattr(self, name)
            if isinstance(value, str) or not isinstance(value, Iterable):
                raise InvalidInputError(
                    f"Scene {name} must be a sequence (one per box); got {value!r}."
                )
        ids = tuple(self.ids)
        boxes = tuple(self.boxes)
        if len(ids) != len(boxes):
            raise InvalidInputError(
                f"Scene needs one id per box; got {len(ids)} ids for {len(boxes)} boxes."
            )
        for k, (i, b) in enumerate(zip(ids, boxes)):
            if not isinstance(i, str) or not i:
                raise InvalidInputError(f"Scene ids[{k}] must be a non-empty string; got {i!r}.")
            if not isinstance(b, Box):
                raise InvalidInputError(
                    f"Scene boxes[{k}] must be a prsr.Box; got {type(b).__name__}."
                )
        if len(set(ids)) != len(ids):
            dup = next(i for i in ids if ids.count(i) > 1)
            raise InvalidInputError(f"Scene ids must be unique; {dup!r} appears more than once.")
        object.__setattr__(self, "ids", ids)
        object.__setattr__(self, "boxes", boxes)

    def __len__(self) -> int:
        return len(self.boxes)

    def index(self, box_id: str) -> int:
        """Position of the box called ``box_id``."""
        try:
            return self.ids.index(box_id)
        except ValueError:
            raise InvalidInputError(
                f"no box with id {box_id!r}; the scene has {list(self.ids)}."
            ) from None


# --------------------------------------------------------------------------- scene files


def quote(value) -> str:
    """A value as it would appear in JSON, shortened, for error messages."""
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


class _Reader:
    """Checks one decoded JSON document, naming every error by its field path."""

    def __init__(self, source: str | None):
        self.prefix = f"{source}: " if source else ""

    def fail(self, where: str, message: str):
        raise SceneError(f"{self.prefix}{where}: {message}")

    def keys(self, obj, where: str, allowed: set, required: Sequence[str] = ()):
        if not isinstance(obj, Mapping):
            self.fail(where, f"must be a JSON object; got {quote(obj)}")
        for key in obj:
            if key not in allowed:
                close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail(
                    f"{where}.{key}" if where != "(top level)" else key,
                    f"unknown field{hint}; allowed fields are {sorted(allowed)}",
                )
        for key in required:
            if key not in obj:
                self.fail(where, f"missing required field {key!r}")

    def vector(self, value, where: str, length: int, bounded: bool = False) -> list[float]:
        check = _is_real if bounded else _is_number
        ok = isinstance(value, list) and len(value) == length and all(check(v) for v in value)
        if not ok:
            self.fail(where, f"must be a list of {length} numbers; got {quote(value)}")
        for k, v in enumerate(value if bounded else ()):
            # abs() of an int is exact: a 400-digit integer is out of range, not an overflow
            if not abs(v) <= MAX_COORDINATE:
                self.fail(
                    f"{where}[{k}]",
                    f"out of range: coordinates and sizes must lie within +/-{MAX_COORDINATE:g} "
                    f"m; got {quote(v)}. Are the units metres?",
                )
        return [float(v) for v in value]

    def positive(self, value, where: str) -> float:
        if not _is_number(value) or not value > 0:
            self.fail(where, f"must be a positive number; got {quote(value)}")
        return float(value)


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _is_number(value) -> bool:
    if not _is_real(value):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an integer beyond float range
        return False


def scene_from_dict(data, source: str | None = None) -> Scene:
    """Build a :class:`Scene` from a decoded ``prsr.scene/1`` document.

    Parameters
    ----------
    data : dict
        The decoded JSON object.
    source : str, optional
        Name of the file it came from, used as the prefix of error messages.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        If a field is missing, unknown or invalid; the message names its path
        (``boxes[2].orientation``) and the value found.

    Examples
    --------
    >>> s = scene_from_dict({"schema": "prsr.scene/1", "boxes": [
    ...     {"id": 7, "size": [1, 1, 1], "position": [0, 0, 0.5]}]})
    >>> s.ids
    ('7',)
    >>> scene_from_dict({"schema": "prsr.scene/1", "boxes": [
    ...     {"id": "A", "size": [1, 1, 1], "position": [0, 0, 0.5], "colour": "red"}]})
    Traceback (most recent call last):
    ...
    prsr.exceptions.SceneError: boxes[0].colour: unknown field; allowed fields are \
['id', 'mass', 'orientation', 'position', 'size']
    """
    r = _Reader(source)
    r.keys(data, "(top level)", _SCENE_KEYS, required=("schema", "boxes"))
    if data["schema"] != SCENE_SCHEMA:
        r.fail(
            "schema",
            f"must be {SCENE_SCHEMA!r}; got {quote(data['schema'])}. "
            "This version of prsr reads only that format.",
        )

    frame = None
    if "frame" in data:
        r.keys(data["frame"], "frame", _FRAME_KEYS)
        frame = {k: r.positive(v, f"frame.{k}") for k, v in data["frame"].items()}

    metadata = data.get("metadata", {})
    if not isinstance(metadata, Mapping):
        r.fail("metadata", f"must be a JSON object; got {quote(metadata)}")

    raw = data["boxes"]
    if not isinstance(raw, list) or not raw:
        r.fail("boxes", f"must be a non-empty list of box objects; got {quote(raw)}")

    ids: list[str] = []
    boxes: list[Box] = []
    seen: dict[str, int] = {}
    for k, entry in enumerate(raw):
        where = f"boxes[{k}]"
        r.keys(entry, where, _BOX_KEYS, required=_BOX_REQUIRED)
        box_id = entry["id"]
        if isinstance(box_id, bool) or not isinstance(box_id, (str, int)) or box_id == "":
            r.fail(
                f"{where}.id",
                f"must be a non-empty string or an integer; got {quote(box_id)}",
            )
        box_id = str(box_id)
        if box_id in seen:
            r.fail(
                f"{where}.id",
                f"duplicate id {quote(box_id)} (also boxes[{seen[box_id]}].id); ids must be unique",
            )
        seen[box_id] = k

        size = r.vector(entry["size"], f"{where}.size", 3, bounded=True)
        if min(size) <= 0:
            r.fail(
                f"{where}.size",
                f"must be positive along every axis; got {quote(entry['size'])}",
            )
        position = r.vector(entry["position"], f"{where}.position", 3, bounded=True)
        q = [0.0, 0.0, 0.0, 1.0]
        if "orientation" in entry:
            q = r.vector(entry["orientation"], f"{where}.orientation", 4)
            norm = math.sqrt(sum(v * v for v in q))
            if abs(norm - 1.0) > QUATERNION_TOLERANCE:
                r.fail(
                    f"{where}.orientation",
                    f"must be a unit quaternion (x, y, z, w); got {quote(entry['orientation'])} "
                    f"with norm {norm:.6g}",
                )
            if abs(norm - 1.0) > 1e-9:  # leave unit quaternions bit-identical (round trips)
                q = [v / norm for v in q]
        mass = 1.0
        if "mass" in entry:
            mass = r.positive(entry["mass"], f"{where}.mass")
        ids.append(box_id)
        boxes.append(Box(size=size, position=position, orientation=q, mass=mass))

    return Scene(ids=tuple(ids), boxes=tuple(boxes), frame=frame, metadata=dict(metadata))


def scene_to_dict(scene: Scene) -> dict:
    """The ``prsr.scene/1`` document of a scene (inverse of :func:`scene_from_dict`).

    Examples
    --------
    >>> s = Scene(ids=("A",), boxes=(Box(size=(1, 1, 1), position=(0, 0, 0.5)),))
    >>> scene_to_dict(s)["boxes"][0]["orientation"]
    [0.0, 0.0, 0.0, 1.0]
    """
    if not isinstance(scene, Scene):
        raise InvalidInputError(f"scene must be a prsr.io.Scene; got {type(scene).__name__}.")
    out: dict = {"schema": SCENE_SCHEMA}
    if scene.frame is not None:
        out["frame"] = dict(scene.frame)
    out["boxes"] = [{"id": i, **b.to_dict()} for i, b in zip(scene.ids, scene.boxes)]
    if scene.metadata:
        out["metadata"] = dict(scene.metadata)
    return out


def _reject_constant(name):
    raise ValueError(f"{name} is not valid JSON")


def _no_duplicate_keys(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r} in one object")
        out[key] = value
    return out


def _read_text(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")  # tolerate a byte-order mark
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: could not read the {what} file ({exc}).") from None


def load_scene(path) -> Scene:
    """Read a ``prsr.scene/1`` JSON file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    Scene
        Ids and boxes in file order.

    Raises
    ------
    InvalidInputError
        If the file is missing or not JSON (the message gives line and column).
    SceneError
        If a field is missing, unknown or invalid (the message gives its path and value).

    See Also
    --------
    save_scene, scene_from_dict
    """
    path = input_file(path, "scene")
    text = _read_text(path, "scene")
    try:
        data = json.loads(
            text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicate_keys
        )
    except json.JSONDecodeError as exc:
        raise InvalidInputError(
            f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}."
        ) from None
    except ValueError as exc:
        raise InvalidInputError(f"{path}: not valid JSON: {exc}.") from None
    except RecursionError:
        raise InvalidInputError(
            f"{path}: JSON nested too deeply for this reader (more than about "
            f"{sys.getrecursionlimit()} levels of arrays or objects); flatten the data."
        ) from None
    return scene_from_dict(data, source=str(path))


def save_scene(path, scene: Scene | tuple) -> Path:
    """Write a scene as ``prsr.scene/1`` JSON, atomically.

    Parameters
    ----------
    path : str or path-like
    scene : Scene or (ids, boxes)

    Returns
    -------
    Path
        The file written.
    """
    path = output_path(path, "scene")
    if not isinstance(scene, Scene):
        try:
            ids, boxes = scene
            scene = Scene(ids=tuple(str(i) for i in ids), boxes=tuple(boxes))
        except (TypeError, ValueError):
            raise InvalidInputError(
                f"scene must be a prsr.io.Scene or an (ids, boxes) pair; got {quote(scene)}."
            ) from None
    return atomic_write_text(path, json.dumps(scene_to_dict(scene), indent=2) + "\n")


# The temporary file's name keeps at most this many characters of the target's, so
