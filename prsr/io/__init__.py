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

from ._files import _atomic_target as _atomic_target
from ._files import (
    atomic_write_bytes,
    atomic_write_text,
    check_output_folder,
    check_writable,
)
from ._points import MAX_HEADER_LINES, load_points, save_points
from ._probabilities import load_probabilities
from ._report import decision_to_dict
from ._scene import (
    MAX_COORDINATE,
    QUATERNION_TOLERANCE,
    Scene,
    load_scene,
    save_scene,
    scene_from_dict,
    scene_to_dict,
)
from ._schema import DECISION_SCHEMA, SCENE_SCHEMA, json_schema

__all__ = [
    "DECISION_SCHEMA",
    "MAX_COORDINATE",
    "MAX_HEADER_LINES",
    "QUATERNION_TOLERANCE",
    "SCENE_SCHEMA",
    "Scene",
    "atomic_write_bytes",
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
