"""The marks of a wrong frame in the boxes given to the API's decision makers (private).

``prsr decide`` reads a scene file and refuses or warns of them with the scene's ids
(:func:`prsr.scene._checks.check_scene`); ``choose(boxes, points)`` takes bare boxes, so
these warnings name ``boxes[k]`` and the decision goes on.
"""

from __future__ import annotations

import warnings

from ..exceptions import SceneWarning
from ._checks import ANOTHER_FRAME, FRAME_TOLERANCE, _cm, _outside, _wxyz_suspects, wxyz_reading

#: A box's bounding box may poke this share of its shortest side below the floor or in
#: front of the door before the API warns: its centre is then at or past the plane.  A
#: wrong frame (a camera's, y down) puts boxes a metre out; detection noise of a few
#: centimetres (the loop's noisy detections: 5 cm at most) stays inside.
FRAME_WARN_SHARE = 0.5


def warn_frame(boxes) -> None:
    """Warn (:class:`~prsr.exceptions.SceneWarning`, once) of the marks of a wrong frame that
    ``prsr decide`` refuses or warns of, for the API's decisions, which take boxes without a
    scene file: a box below the floor or in front of the door by more than
    :data:`FRAME_WARN_SHARE` of its shortest side (and :data:`FRAME_TOLERANCE`), or
    quaternions that read as (w, x, y, z).

    >>> import warnings
    >>> from prsr.scene.geometry import Box
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     warn_frame([Box((0.4, 0.4, 0.4), (0.0, 2.0, -0.8))])  # z down: a camera's frame?
    >>> print(str(w[0].message)[:62])
    boxes[0] pokes 100.0 cm through the container's floor (z = 0)
    """
    outside = [
        (k, excess, face)
        for k, excess, face in _outside(boxes, None, FRAME_TOLERANCE)
        if face[:5] in ("floor", "door ") and excess > FRAME_WARN_SHARE * min(boxes[k].size)
    ]
    wxyz = _wxyz_suspects(boxes)
    if outside:
        k, excess, face = outside[0]
        more = f"; {len(outside)} boxes are outside" if len(outside) > 1 else ""
        message = (
            f"boxes[{k}] pokes {_cm(excess)} through the container's {face} (position "
            f"{[round(v, 3) for v in boxes[k].position]}{more}): are {ANOTHER_FRAME} The "
            "decision goes on; its features and the unseen load read the container's frame."
        )
    elif wxyz:
        message = f"boxes[{wxyz[0]}]'s {wxyz_reading(boxes[wxyz[0]].orientation)}"
    else:
        return
    warnings.warn(message, SceneWarning, stacklevel=3)
