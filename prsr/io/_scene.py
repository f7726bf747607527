"""Files in and out: scene descriptions (JSON), point clouds and decision reports.

A *scene file* is the user's own detections: boxes with an id, size, position and
orientation in the world frame of :mod:`prsr.geometry` (metres, z up, quaternions
in pybullet's (x, y, z, w) order).  Its format, ``prsr.scene/1``, is documented in
``docs/schema.md`` and as a JSON Schema in ``prsr/data/scene.schema.json``::

    {"schema": "prsr.scene/1",
     "boxes": [{"id": "A", "size": [0.6, 0.4, 0.4], "position": [0, 1, 0.2],
                "orientation": [0, 0, 0, 1]}]}

Every error raised here is a :class:`~prsr.exceptions.InvalidInputError` whose
message starts with the file and the path of the offending field, e.g.
``scene.json: boxes[2].orientation: must be a unit quaternion (x, y, z, w);
got [0, 0, 0, 2]``.  Files are written atomically (a temporary file in the same
folder, then :func:`os.replace`), so a failed write never leaves half a file.
"""

from __future__ import annotations

import contextlib
import difflib
import json
import math
import numbers
import os
import secrets
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .exceptions import InvalidInputError, SceneError
from .geometry import Box

SCENE_SCHEMA = "prsr.scene/1"
DECISION_SCHEMA = "prsr.decision/1"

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

__all__ = [
    "DECISION_SCHEMA",
    "SCENE_SCHEMA",
    "Scene",
    "atomic_write_text",
    "check_output_folder",
    "check_writable",
    "decision_to_dict",
    "json_schema",
    "load_points",
    "load_probabilities",
    "load_scene",
    "save_points",
    "save_scene",
    "scene_from_dict",
    "scene_to_dict",
]


def json_schema(name: str = "scene") -> dict:
    """The JSON Schema (draft 2020-12) of ``prsr.scene/1`` or ``prsr.decision/1``.

    Parameters
    ----------
    name : {"scene", "decision"}

    Returns
    -------
    dict

    Examples
    --------
    >>> json_schema("scene")["properties"]["schema"]["const"]
    'prsr.scene/1'
    """
    from importlib.resources import files

    if name not in ("scene", "decision"):
        raise InvalidInputError(f"name must be 'scene' or 'decision'; got {name!r}.")
    text = files("prsr").joinpath("data", f"{name}.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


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


def _fmt(value) -> str:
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
            self.fail(where, f"must be a JSON object; got {_fmt(obj)}")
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
            self.fail(where, f"must be a list of {length} numbers; got {_fmt(value)}")
        for k, v in enumerate(value if bounded else ()):
            # abs() of an int is exact: a 400-digit integer is out of range, not an overflow
            if not abs(v) <= MAX_COORDINATE:
                self.fail(
                    f"{where}[{k}]",
                    f"out of range: coordinates and sizes must lie within +/-{MAX_COORDINATE:g} "
                    f"m; got {_fmt(v)}. Are the units metres?",
                )
        return [float(v) for v in value]

    def positive(self, value, where: str) -> float:
        if not _is_number(value) or not value > 0:
            self.fail(where, f"must be a positive number; got {_fmt(value)}")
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
            f"must be {SCENE_SCHEMA!r}; got {_fmt(data['schema'])}. "
            "This version of prsr reads only that format.",
        )

    frame = None
    if "frame" in data:
        r.keys(data["frame"], "frame", _FRAME_KEYS)
        frame = {k: r.positive(v, f"frame.{k}") for k, v in data["frame"].items()}

    metadata = data.get("metadata", {})
    if not isinstance(metadata, Mapping):
        r.fail("metadata", f"must be a JSON object; got {_fmt(metadata)}")

    raw = data["boxes"]
    if not isinstance(raw, list) or not raw:
        r.fail("boxes", f"must be a non-empty list of box objects; got {_fmt(raw)}")

    ids: list[str] = []
    boxes: list[Box] = []
    seen: dict[str, int] = {}
    for k, entry in enumerate(raw):
        where = f"boxes[{k}]"
        r.keys(entry, where, _BOX_KEYS, required=_BOX_REQUIRED)
        box_id = entry["id"]
        if isinstance(box_id, bool) or not isinstance(box_id, (str, int)) or box_id == "":
            r.fail(f"{where}.id", f"must be a non-empty string or an integer; got {_fmt(box_id)}")
        box_id = str(box_id)
        if box_id in seen:
            r.fail(
                f"{where}.id",
                f"duplicate id {_fmt(box_id)} (also boxes[{seen[box_id]}].id); ids must be unique",
            )
        seen[box_id] = k

        size = r.vector(entry["size"], f"{where}.size", 3, bounded=True)
        if min(size) <= 0:
            r.fail(f"{where}.size", f"must be positive along every axis; got {_fmt(entry['size'])}")
        position = r.vector(entry["position"], f"{where}.position", 3, bounded=True)
        q = [0.0, 0.0, 0.0, 1.0]
        if "orientation" in entry:
            q = r.vector(entry["orientation"], f"{where}.orientation", 4)
            norm = math.sqrt(sum(v * v for v in q))
            if abs(norm - 1.0) > QUATERNION_TOLERANCE:
                r.fail(
                    f"{where}.orientation",
                    f"must be a unit quaternion (x, y, z, w); got {_fmt(entry['orientation'])} "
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
    if not path.exists():
        raise InvalidInputError(f"{path}: {what} file not found.")
    if path.is_dir():
        raise InvalidInputError(f"{path}: expected a {what} file; got a folder.")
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
    path = Path(path)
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
    if not isinstance(scene, Scene):
        ids, boxes = scene
        scene = Scene(ids=tuple(str(i) for i in ids), boxes=tuple(boxes))
    return atomic_write_text(path, json.dumps(scene_to_dict(scene), indent=2) + "\n")


# The temporary file's name keeps at most this many characters of the target's, so
# that it stays within the file system's name limit whenever the target's name does.
_TMP_NAME_CHARS = 200


def _create_temporary(folder: Path, name: str, suffix: str) -> Path:
    """Create an empty new file next to the target, with mode 0o666 less the umask.

    ``tempfile.mkstemp`` creates 0o600 files, and :func:`os.replace` keeps that mode;
    opening with 0o666 lets the kernel apply the umask (and a folder's default ACL)
    exactly as for a file the user's shell would create.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = folder / f".{name[:_TMP_NAME_CHARS]}.{secrets.token_hex(4)}{suffix}"
        try:
            os.close(os.open(tmp, flags, 0o666))
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(f"no free temporary name next to {folder / name}")  # pragma: no cover


def check_writable(path, option: str = "--out") -> Path:
    """Check, before any work, that a file can be written (atomically) at ``path``.

    Creates and removes a temporary file in the target folder, the way
    :func:`atomic_write_text` will, so that a read-only file system, a folder
    without write permission, a name too long or a path the system refuses is
    reported now rather than after the work.  ``path`` itself is not touched.

    Raises
    ------
    InvalidInputError
        Naming ``option``, the path and the reason.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        _check_writable(path, folder, option)
    except OSError as exc:  # a stat the system refuses (name too long, loop, ...)
        raise InvalidInputError(
            f"{option} {path}: cannot write there ({exc.strerror or exc}); choose another path."
        ) from None
    return path


def _check_writable(path: Path, folder: Path, option: str) -> None:
    size = len(os.fsencode(path.name))
    try:
        name_max = os.pathconf(folder if folder.is_dir() else "/", "PC_NAME_MAX")
    except (OSError, ValueError):  # pragma: no cover - no limit reported
        name_max = None
    if name_max and size > name_max:
        raise InvalidInputError(
            f"{option} {path.name[:40]}...: the file name has {size} bytes; this file system "
            f"allows {name_max}. Give a shorter name."
        )
    if path.is_dir():
        raise InvalidInputError(f"{option} {path}: is a folder; give a file name.")
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise InvalidInputError(f"{option} {path}: the folder {folder} {what}; create it first.")
    try:
        os.unlink(_create_temporary(folder, path.name, ".tmp"))
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise InvalidInputError(
            f"{option} {path}: cannot write in {folder} ({reason}); choose another path."
        ) from None


def check_output_folder(path, option: str = "--out") -> Path:
    """Create the output folder ``path`` now (parents too) and check a file can be written in it.

    Raises
    ------
    InvalidInputError
        ``path`` is a file, lies below a file, or cannot be created or written.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InvalidInputError(
            f"{option} {path}: is a file, not a folder; give a folder name (it is created)."
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        if isinstance(exc, (FileExistsError, NotADirectoryError)):
            reason = "a part of the path is a file"
        raise InvalidInputError(
            f"{option} {path}: cannot create the folder ({reason}); choose another path."
        ) from None
    check_writable(path / "prsr-write-test", option=option)
    return path


@contextlib.contextmanager
def _atomic_target(path: Path, suffix: str = ".tmp"):
    """Yield a temporary path next to ``path``; on success rename it over ``path``.

    On any error the temporary file is removed and ``path`` is left as it was.
    The new file has mode ``0o666`` less the umask, also when it replaces an
    existing file (whose own mode is not kept).
    """
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InvalidInputError(f"{path}: the folder {folder} does not exist; create it first.")
    tmp = _create_temporary(folder, path.name, suffix)
    try:
        yield os.fspath(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and :func:`os.replace`.

    Readers see either the old file or the complete new one, never a partial
    write; on error the temporary file is removed and ``path`` is untouched.
    The file gets mode ``0o666`` less the process's umask (``0o644`` with the
    usual umask 022), whether it is new or replaces one (its old mode is not kept).
    """
    path = Path(path)
    with _atomic_target(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    return path


def atomic_write_bytes(path, data: bytes) -> Path:
    """:func:`atomic_write_text` for bytes (a figure, say)."""
    path = Path(path)
    with _atomic_target(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    return path


# --------------------------------------------------------------------------- point clouds

_POINT_SUFFIXES = (".npy", ".npz", ".ply", ".pcd", ".xyz", ".csv", ".txt")
_SAVE_SUFFIXES = (".npy", ".npz", ".ply")
_TEXT_SUFFIXES = (".xyz", ".csv", ".txt")

#: A text cloud (.xyz, .csv, .txt) may start with at most this many header lines.
MAX_HEADER_LINES = 100


def _point_file(path, suffixes=_POINT_SUFFIXES) -> tuple[Path, str]:
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in suffixes:
        raise InvalidInputError(
            f"{path}: unknown point-cloud format {path.suffix!r}; use one of {', '.join(suffixes)}."
        )
    return path, suffix


def load_points(path, *, return_dropped: bool = False):
    """Read a point cloud as an (N, 3) float64 array of x, y, z in metres.

    Rows with a NaN or infinite coordinate (the pixels without a return of a real
    sensor's organised cloud) are dropped; ``return_dropped=True`` also returns
    how many.

    Parameters
    ----------
    path : str or path-like
        ``.npy`` (an (N, 3) array, or an organised (H, W, 3) one), ``.npz`` (the
        array ``"points"``, or the only array in the file), ``.ply`` (ASCII or
        binary; the ``x``, ``y``, ``z`` properties of the ``vertex`` element), ``.pcd``
        (PCL's format, ASCII, binary or binary_compressed, read by ``pypcd4``; fields
        ``x``, ``y``, ``z``) or a text table ``.xyz``, ``.csv`` or ``.txt`` (one point
        per line, the first three columns, separated by commas, semicolons or
        whitespace; header lines before the first numeric row and lines starting
        with ``#`` or ``//`` are skipped).  Other columns and properties, such as
        colour or intensity, are ignored.
    return_dropped : bool, default False
        Also return the number of rows dropped for a non-finite coordinate.

    Returns
    -------
    points : ndarray of shape (N, 3)
        An empty cloud (N = 0) is allowed: features then see no points.
    dropped : int
        Only with ``return_dropped=True``.

    Raises
    ------
    InvalidInputError
        Missing file, unknown extension, an unreadable file or an array of another
        shape; the message names the file and the problem.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "cloud.csv"
    >>> _ = path.write_text("x,y,z,intensity\\n0,1,0.5,7\\nnan,nan,nan,0\\n0.2,1,0.5,9\\n")
    >>> points, dropped = load_points(path, return_dropped=True)
    >>> points.tolist(), dropped
    ([[0.0, 1.0, 0.5], [0.2, 1.0, 0.5]], 1)
    """
    path, suffix = _point_file(path)
    if not path.exists():
        raise InvalidInputError(f"{path}: point-cloud file not found.")
    if path.is_dir():
        raise InvalidInputError(f"{path}: expected a point-cloud file; got a folder.")
    if suffix == ".ply":
        arr = _read_ply(path)
    elif suffix == ".pcd":
        arr = _read_pcd(path)
    elif suffix in _TEXT_SUFFIXES:
        arr = _read_text_table(path)
    else:
        arr = _read_numpy(path, "points", "point-cloud")
    points, dropped = _check_points(arr, path, drop_nonfinite=True)
    return (points, dropped) if return_dropped else points


def _read_numpy(path: Path, key: str, what: str) -> np.ndarray:
    try:
        loaded = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise InvalidInputError(f"{path}: could not read the {what} file ({exc}).") from None
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        return loaded
    with loaded:
        names = list(loaded.files)
        if key in names:
            name = key
        elif len(names) == 1:
            name = names[0]
        else:
            raise InvalidInputError(
                f"{path}: the .npz file holds {names}; store the {what} as {key!r} "
                "(or as its only array)."
            )
        try:
            return loaded[name]
        except (OSError, ValueError, EOFError) as exc:
            raise InvalidInputError(f"{path}: could not read array {name!r} ({exc}).") from None


def _read_ply(path: Path) -> np.ndarray:
    from plyfile import PlyData, PlyListProperty

    try:
        ply = PlyData.read(str(path))
    except Exception as exc:  # plyfile raises several types for malformed files
        raise InvalidInputError(f"{path}: could not read the PLY file ({exc}).") from None
    names = [e.name for e in ply.elements]
    if "vertex" not in names:
        raise InvalidInputError(
            f"{path}: the PLY file has no 'vertex' element (elements: {names})."
        )
    vertex = ply["vertex"]
    props = [p.name for p in vertex.properties]
    missing = [c for c in ("x", "y", "z") if c not in props]
    if missing:
        raise InvalidInputError(
            f"{path}: the PLY vertex element lacks {missing} (properties: {props})."
        )
    lists = [
        p.name
        for p in vertex.properties
        if p.name in ("x", "y", "z") and isinstance(p, PlyListProperty)
    ]
    if lists:
        raise InvalidInputError(
            f"{path}: the PLY vertex properties {lists} are lists; x, y and z must be scalar "
            "properties (e.g. 'property float x'), one value per vertex."
        )
    data = vertex.data
    return np.column_stack([np.asarray(data[c], dtype=np.float64) for c in "xyz"]).reshape(-1, 3)


def _read_pcd(path: Path) -> np.ndarray:
    from pypcd4 import PointCloud

    try:
        cloud = PointCloud.from_path(path)
        fields = tuple(cloud.fields)
    except Exception as exc:  # pypcd4 raises several types (pydantic, struct, lzf) when malformed
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InvalidInputError(f"{path}: could not read the PCD file ({reason}).") from None
    missing = [c for c in "xyz" if c not in fields]
    if missing:
        raise InvalidInputError(f"{path}: the PCD file lacks fields {missing} (fields: {fields}).")
    if cloud.points == 0:
        return np.zeros((0, 3))
    return np.column_stack([np.asarray(cloud.pc_data[c], dtype=np.float64) for c in "xyz"])


def _is_number_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _read_text_table(path: Path) -> np.ndarray:
    """The first three columns of a text table; header lines before the data skipped."""
    skip, delimiter = 0, None
    try:
        with open(path, encoding="utf-8-sig") as fh:
            for lineno, line in enumerate(fh):
                stripped = line.strip()
                if not stripped or stripped.startswith(("#", "//")):
                    continue
                delimiter = "," if "," in stripped else ";" if ";" in stripped else None
                fields = [f.strip() for f in stripped.split(delimiter)][:3]
                if len(fields) == 3 and all(_is_number_text(f) for f in fields):
                    skip = lineno
                    break
                if lineno >= MAX_HEADER_LINES:
                    raise InvalidInputError(
                        f"{path}: no row of three numbers (x, y, z) in the first "
                        f"{MAX_HEADER_LINES} lines; line {lineno + 1} reads {_fmt(stripped)}."
                    )
            else:
                return np.zeros((0, 3))  # header only: an empty cloud
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: could not read the point-cloud file ({exc}).") from None
    try:
        return np.loadtxt(
            path,
            delimiter=delimiter,
            skiprows=skip,
            usecols=(0, 1, 2),
            comments=("#", "//"),
            ndmin=2,
            encoding="utf-8-sig",
        )
    except (ValueError, IndexError) as exc:
        reason = str(exc).splitlines()[0]
        raise InvalidInputError(
            f"{path}: could not read the point-cloud table ({reason}); every row after the "
            "header needs x, y, z as its first three columns."
        ) from None


def _check_points(arr, path: Path, *, drop_nonfinite: bool) -> tuple[np.ndarray, int]:
    """The cloud as an (N, 3) float64 array, and how many non-finite rows were dropped."""
    arr = np.asarray(arr)
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise InvalidInputError(
            f"{path}: point coordinates must be real numbers; got an array of dtype {arr.dtype}."
        )
    if arr.ndim == 3 and arr.shape[2] == 3:
        arr = arr.reshape(-1, 3)  # an organised (H, W, 3) cloud: one point per pixel
    if arr.ndim != 2 or arr.shape[1] != 3:
        if arr.size == 0:
            return np.zeros((0, 3)), 0
        raise InvalidInputError(
            f"{path}: a point cloud must have shape (N, 3) (x, y, z per row) or (H, W, 3) (an "
            f"organised cloud); got shape {arr.shape}."
            + (" Keep the first three columns." if arr.ndim == 2 else "")
        )
    arr = arr.astype(np.float64)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        if not drop_nonfinite:
            k = int(np.flatnonzero(bad)[0])
            raise InvalidInputError(
                f"{path}: point {k} is not finite ({arr[k].tolist()}); {int(bad.sum())} of "
                f"{len(arr)} points are NaN or infinite. Drop them first."
            )
        arr = arr[~bad]
    return arr, int(bad.sum())


def save_points(path, points, *, binary: bool = True) -> Path:
    """Write an (N, 3) point cloud as ``.npy``, ``.npz`` (key ``"points"``) or ``.ply``.

    Parameters
    ----------
    path : str or path-like
    points : array_like of shape (N, 3)
    binary : bool, default True
        PLY only: binary little-endian if True, ASCII otherwise.

    Returns
    -------
    Path
    """
    path, suffix = _point_file(path, _SAVE_SUFFIXES)
    pts, _ = _check_points(
        np.asarray(points, dtype=np.float64), Path("points"), drop_nonfinite=False
    )
    with _atomic_target(path, suffix=suffix) as tmp:
        if suffix == ".npy":
            np.save(tmp, pts)
        elif suffix == ".npz":
            np.savez(tmp, points=pts)
        else:
            from plyfile import PlyData, PlyElement

            vertex = np.empty(len(pts), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
            vertex["x"], vertex["y"], vertex["z"] = pts.T
            PlyData([PlyElement.describe(vertex, "vertex")], text=not binary).write(tmp)
    return path


# --------------------------------------------------------------------------- probabilities


def load_probabilities(path, n: int | None = None) -> np.ndarray:
    """Read a support-probability matrix ``P`` (``P[i, j]`` = P(i supports j)).

    Parameters
    ----------
    path : str or path-like
        ``.npy``, ``.npz`` (array ``"P"`` or the only array) or ``.csv``
        (comma-separated rows).
    n : int, optional
        Expected number of boxes; the matrix must then be (n, n).

    Returns
    -------
    ndarray of shape (n, n)
        Validated, float64, diagonal set to 0.
    """
    from ._validation import check_probability_matrix

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".npy", ".npz", ".csv"):
        raise InvalidInputError(
            f"{path}: unknown probability-matrix format {path.suffix!r}; use .npy, .npz or .csv."
        )
    if not path.exists():
        raise InvalidInputError(f"{path}: probability-matrix file not found.")
    if suffix == ".csv":
        try:
            arr = np.loadtxt(path, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise InvalidInputError(f"{path}: could not read the CSV file ({exc}).") from None
    else:
        arr = _read_numpy(path, "P", "probability-matrix")
    try:
        P = check_probability_matrix(arr, name=str(path))
    except InvalidInputError as exc:
        raise InvalidInputError(str(exc)) from None
    if n is not None and P.shape != (n, n):
        raise InvalidInputError(
            f"{path}: the probability matrix must be ({n}, {n}), one row and column per box "
            f"of the scene in file order; got shape {P.shape}."
        )
    return P


# --------------------------------------------------------------------------- decisions


def _json_value(value, ids: Sequence[str]):
    """JSON form of a diagnostic: (n, n) arrays keyed by id, other arrays as lists, NaN null."""
    n = len(ids)
    if isinstance(value, np.ndarray) or (
        isinstance(value, (list, tuple)) and value and isinstance(value[0], (list, tuple))
    ):
        arr = np.asarray(value)
        if arr.dtype.kind in "biuf":
            # Only (n, n) arrays are keyed by id: a 1-D array of length n may just as
            # well be per chain, so it stays a list.
            if arr.shape == (n, n):
                return _pair_dict(arr, ids)
        return _nan_to_none(arr.tolist())
    if isinstance(value, Mapping):
        return {str(k): _json_value(v, ids) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_value(v, ids) for v in value]
    return _json_scalar(value)


def _json_scalar(value):
    if isinstance(value, (np.generic,)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def _nan_to_none(obj):
    if isinstance(obj, list):
        return [_nan_to_none(v) for v in obj]
    return _json_scalar(obj)


def _pair_dict(arr: np.ndarray, ids: Sequence[str]) -> dict:
    """``{ids[i]: {ids[j]: arr[i, j]}}`` over i != j (the diagonal means nothing)."""
    return {
        a: {b: _json_scalar(arr[i, j].item()) for j, b in enumerate(ids) if j != i}
        for i, a in enumerate(ids)
    }


def _per_box(values, ids: Sequence[str]) -> dict | None:
    if values is None:
        return None
    return {i: _json_scalar(float(v)) for i, v in zip(ids, np.asarray(values, dtype=np.float64))}


def decision_to_dict(
    decision, ids: Sequence[str], P, *, probabilities_source: str, domain_warnings=()
) -> dict:
    """The ``prsr.decision/1`` report of a :class:`~prsr.posterior.Decision`.

    Parameters
    ----------
    decision : Decision
    ids : sequence of str
        Box ids in the order of the rows of ``P``.
    P : ndarray of shape (n, n)
        The support probabilities the decision was made from, ``P[i, j]`` =
        P(i supports j).
    probabilities_source : str
        Where ``P`` came from (``"classifier"`` or the file it was read from).
    domain_warnings : sequence of DomainWarning, optional
        What in the scene lies outside the classifier's training data
        (``prsr._domain.domain_warnings``); box indices are written as ids.

    Returns
    -------
    dict
        JSON-ready: finite floats, NaN written as null, matrices keyed by id.
    """
    from . import __version__

    ids = [str(i) for i in ids]
    post = decision.posterior
    diagnostics = _json_value(dict(post.diagnostics), ids)
    if post.num_worlds is not None:
        diagnostics.setdefault("num_worlds", int(post.num_worlds))
    if post.log_normalizer is not None:
        diagnostics.setdefault("log_normalizer", _json_scalar(float(post.log_normalizer)))
    runner_up = decision.runner_up
    prob_chosen = decision.prob_chosen_best
    return {
        "schema": DECISION_SCHEMA,
        "prsr_version": __version__,
        "chosen": ids[int(decision.action)],
        "method": str(decision.method),
        "ids": ids,
        "expected_costs": {
            i: _json_scalar(float(c)) for i, c in zip(ids, np.asarray(decision.expected_costs))
        },
        "expected_cost_mcse": _per_box(decision.expected_cost_mcse, ids),
        "prob_best": _per_box(decision.prob_best, ids),
        "prob_zero_cost": _per_box(decision.prob_zero_cost, ids),
        "choice": {
            "runner_up": None if runner_up is None else ids[int(runner_up)],
            "margin": None if decision.margin is None else _json_scalar(float(decision.margin)),
            "margin_mcse": None
            if decision.margin_mcse is None
            else _json_scalar(float(decision.margin_mcse)),
            "prob_chosen_best": None if prob_chosen is None else _json_scalar(prob_chosen),
            "close_call": bool(decision.is_close_call),
        },
        "domain_warnings": [
            {"kind": w.kind, "boxes": [ids[int(k)] for k in w.boxes], "message": w.message}
            for w in domain_warnings
        ],
        "marginals": _pair_dict(np.asarray(post.marginals, dtype=np.float64), ids),
        "probabilities": _pair_dict(np.asarray(P, dtype=np.float64), ids),
        "probabilities_source": probabilities_source,
        "diagnostics": diagnostics,
    }
