"""Local incomplete sets: a detected box and its nearest detected neighbours.

The paper draws its incomplete sets (ISets) of 5 detected boxes at random
(:func:`prsr.sim.incomplete_sets`).  Five boxes at random out of some 26 detected
ones in a container are mostly far apart: 5-8 % of their ordered pairs are SUPP,
where the paper's data set holds 33 %.  A *local* set is one detected box (its
*anchor*) and the ``size - 1`` detected boxes whose centres lie nearest to the
anchor's: neighbours rest on, under and beside each other, so local sets hold
support chains and many more SUPP pairs, and the decision task is hard enough to
matter.  Both kinds are strict subsets of the detected boxes, as the paper's
ISets are.

Pure numpy: the functions take box centres (or a scene) and a ``random_state``.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_positive_int, check_random_state
from ..exceptions import InvalidInputError

__all__ = ["local_incomplete_sets", "local_sets"]


def _centres(centres) -> np.ndarray:
    if len(centres) and hasattr(centres[0], "position"):
        centres = [b.position for b in centres]
    c = np.asarray(centres, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 3 or not np.all(np.isfinite(c)):
        raise InvalidInputError(
            "centres must be finite box centres of shape (n, 3) (or a sequence of prsr.Box); "
            f"got shape {c.shape}."
        )
    return c


def _detected(detected, n: int) -> np.ndarray:
    d = np.asarray(detected)
    if d.dtype == bool:
        if d.shape != (n,):
            raise InvalidInputError(
                f"detected as a mask must have shape ({n},) for the {n} centres; got {d.shape}."
            )
        return np.flatnonzero(d)
    d = d.astype(np.int64).reshape(-1)
    if d.size and (d.min() < 0 or d.max() >= n):
        raise InvalidInputError(
            f"detected must list indices in 0..{n - 1} of the centres; got {d.tolist()}."
        )
    if len(np.unique(d)) != d.size:
        raise InvalidInputError(f"detected lists a box twice: {d.tolist()}.")
    return np.sort(d)


def local_sets(
    centres, detected, size: int = 5, num_sets: int | None = None, random_state=None
) -> list[np.ndarray]:
    """Distinct local sets: each a detected box and its ``size - 1`` nearest detected ones.

    Every detected box anchors one set: itself and the ``size - 1`` other detected
    boxes nearest to it (Euclidean distance between centres; ties go to the lower
    index).  Two anchors can give the same set; it is kept once, for the first
    anchor in the order drawn.

    Parameters
    ----------
    centres : array_like of shape (n, 3), or sequence of prsr.Box
        Centres of all the scene's boxes (Boxes: their ``position``).
    detected : array_like of int, or bool mask of shape (n,)
        The detected boxes (indices into ``centres``); sets hold only these.
    size : int, default 5
        Boxes per set; smaller than the number of detected boxes (an incomplete set
        is a strict subset).
    num_sets : int, optional
        Sets wanted.  None: every distinct local set, in the anchors' index order
        (no randomness).  An int: that many distinct sets, their anchors drawn
        uniformly without replacement by ``random_state``; it must not exceed the
        number of distinct local sets (``len(local_sets(centres, detected, size))``).
    random_state : None, int or numpy.random.Generator
        Seeds the anchor order when ``num_sets`` is given.

    Returns
    -------
    list of ndarray of int
        Sorted indices (into ``centres``) of each set's boxes, distinct sets.

    Examples
    --------
    Two towers of three boxes, 3 m apart: a box's 2 nearest neighbours are its tower.

    >>> centres = [(x, 0.0, z) for x in (0.0, 3.0) for z in (0.2, 0.6, 1.0)]
    >>> [s.tolist() for s in local_sets(centres, range(6), size=3)]
    [[0, 1, 2], [3, 4, 5]]
    >>> [s.tolist() for s in local_sets(centres, [0, 1, 3, 4, 5], size=3)]
    [[0, 1, 3], [0, 1, 4], [3, 4, 5]]
    """
    c = _centres(centres)
    det = _detected(detected, len(c))
    size = check_positive_int(size, "size", minimum=1)
    if size >= len(det):
        raise InvalidInputError(
            f"size must be smaller than the {len(det)} detected boxes (an incomplete set is a "
            f"strict subset); got size={size}."
        )
    pts = c[det]
    dist = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    # nearest first, ties by index; the anchor itself (distance 0) sorts first but a
    # coincident centre could tie with it, so put the anchor first explicitly
    np.fill_diagonal(dist, -1.0)
    order = np.argsort(dist, axis=1, kind="stable")[:, :size]
    anchors = np.arange(len(det))
    if num_sets is not None:
        num_sets = check_positive_int(num_sets, "num_sets", minimum=1)
        anchors = check_random_state(random_state).permutation(len(det))
    seen: set[tuple] = set()
    out = []
    for a in anchors:
        members = tuple(sorted(det[order[a]].tolist()))
        if members not in seen:
            seen.add(members)
            out.append(np.array(members, dtype=np.int64))
    if num_sets is not None:
        if num_sets > len(out):
            raise InvalidInputError(
                f"num_sets={num_sets} exceeds the {len(out)} distinct local sets of {size} "
                f"among {len(det)} detected boxes; ask for at most {len(out)} (or None: all)."
            )
        out = out[:num_sets]
    return out


def local_incomplete_sets(scene, size: int = 5, num_sets: int = 1, random_state=None):
    """Local sets of a scene's detectable boxes, with the signature of ``incomplete_sets``.

    A drop-in for :func:`prsr.sim.incomplete_sets` (``draw_sets`` arguments of
    :mod:`prsr.training` and :mod:`prsr.evaluation`): :func:`local_sets` of the
    centres of ``scene.boxes`` among ``scene.detectable``.

    Parameters
    ----------
    scene : object with ``boxes`` and ``detectable``
        A :class:`prsr.sim.SimulatedScene` or alike.
    size : int, default 5
    num_sets : int or None, default 1
        None: all distinct local sets.
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    list of ndarray of int
    """
    return local_sets(
        scene.boxes, scene.detectable, size=size, num_sets=num_sets, random_state=random_state
    )
