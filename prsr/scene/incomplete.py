"""Incomplete sets of detected boxes (the paper's ISets): the one place that draws them."""

from __future__ import annotations

import itertools
import math

import numpy as np

from .._validation import check_positive_int, check_random_state
from ..exceptions import InvalidInputError
from .local_sets import local_incomplete_sets
from .simulated import SimulatedScene


def incomplete_sets(
    scene: SimulatedScene, size: int = 5, num_sets: int = 1, random_state=None
) -> list[np.ndarray]:
    """Draw incomplete sets of detectable boxes (the paper's ISets D, strict subsets of C).

    Parameters
    ----------
    scene : SimulatedScene
    size : int, default 5
        Boxes per set; must be smaller than the number of detectable boxes.
    num_sets : int, default 1
        Number of distinct sets.
    random_state : int, numpy Generator or None

    Returns
    -------
    list of ndarray of int
        Sorted box indices (into ``scene.boxes``), distinct sets.

    References
    ----------
    Mojtahedzadeh et al., ICRA 2014, Section V: "5 carton boxes, which have been
    detected by the simulated 3D range sensor are selected at random to create ISets".
    """
    if not hasattr(scene, "detectable"):
        raise InvalidInputError(
            f"scene must be a prsr.sim.SimulatedScene (it knows which boxes are detectable); "
            f"got {type(scene).__name__}."
        )
    size = check_positive_int(size, "size", minimum=1)
    num_sets = check_positive_int(num_sets, "num_sets", minimum=1)
    rng = check_random_state(random_state)
    c = scene.detectable
    if size >= len(c):
        raise InvalidInputError(
            f"size must be smaller than the {len(c)} detectable boxes of the scene (an "
            f"incomplete set is a strict subset); got size={size}."
        )
    total = math.comb(len(c), size)
    if num_sets > total:
        raise InvalidInputError(
            f"num_sets={num_sets} exceeds the {total} distinct sets of {size} among "
            f"{len(c)} detectable boxes."
        )
    if total <= 100_000:
        combos = list(itertools.combinations(c.tolist(), size))
        picks = rng.choice(total, size=num_sets, replace=False)
        return [np.array(combos[int(p)], dtype=np.int64) for p in picks]
    seen: set[tuple] = set()
    out = []
    while len(out) < num_sets:
        s = tuple(sorted(rng.choice(c, size=size, replace=False).tolist()))
        if s not in seen:
            seen.add(s)
            out.append(np.array(s, dtype=np.int64))
    return out


#: The two kinds of incomplete sets: random detected boxes (the paper's ISets) and
#: local ones, a detected box and its nearest detected neighbours (:mod:`prsr.scene.local_sets`).
PROTOCOLS = ("random", "local")


def check_protocol(protocol: str) -> str:
    """``protocol`` if it names a kind of incomplete set of :data:`PROTOCOLS`."""
    if protocol not in PROTOCOLS:
        raise InvalidInputError(f"protocol must be one of {list(PROTOCOLS)}; got {protocol!r}.")
    return protocol


def count_incomplete_sets(scene, size: int, protocol: str = "random") -> int:
    """Distinct incomplete sets of ``size`` boxes (strict subsets of the detectable ones)."""
    c = len(scene.detectable)
    if size >= c:
        return 0
    if protocol == "local":
        return len(local_incomplete_sets(scene, size=size, num_sets=None))
    return math.comb(c, size)


def draw_sets(
    scene, size: int, num_sets: int, random_state=None, protocol: str = "random"
) -> list[np.ndarray]:
    """Up to ``num_sets`` distinct incomplete sets of ``size`` detectable boxes of a scene.

    ``protocol="random"``: :func:`incomplete_sets` (the simulator's definition of the
    paper's ISets: random strict subsets of the detectable boxes); ``"local"``:
    :func:`prsr.scene.local_sets.local_incomplete_sets` (a detected box and its
    ``size - 1`` nearest detected neighbours).  Capped at the number of distinct sets
    the scene holds instead of refusing more.

    Parameters
    ----------
    scene : prsr.sim.SimulatedScene
    size : int
        Boxes per set (the paper: 5).
    num_sets : int
        Sets wanted; fewer come back when the scene has fewer distinct sets.
    random_state : None, int or numpy.random.Generator
    protocol : {"random", "local"}, default "random"

    Returns
    -------
    list of ndarray of int
        Sorted scene indices of each set's boxes.
    """
    check_protocol(protocol)
    size = check_positive_int(size, "size", minimum=1)
    num_sets = min(
        check_positive_int(num_sets, "num_sets", minimum=1),
        count_incomplete_sets(scene, size, protocol),
    )
    if num_sets == 0:
        return []
    if protocol == "local":
        draw = local_incomplete_sets
    else:
        draw = incomplete_sets
    return draw(scene, size=size, num_sets=num_sets, random_state=random_state)


def draw_incomplete_sets(scenes, *, set_size=5, num_sets=1, random_state=None, draw_sets=None):
    """Incomplete sets of detected boxes for every scene, from one seeded stream.

    ``draw_sets(scene, size=..., num_sets=..., random_state=...)`` defaults to
    :func:`incomplete_sets` (the simulator's definition of the paper's ISets).
    A scene with at most ``set_size`` detected boxes has no incomplete set of that
    size and gets none; one with fewer than ``num_sets`` distinct sets gets them all.
    """
    draw = incomplete_sets if draw_sets is None else draw_sets
    rng = check_random_state(random_state)
    out = []
    for scene in scenes:
        seen = len(scene.detectable)
        if seen <= set_size:  # no strict subset of this size: the scene gives no ISet
            out.append([])
            continue
        count = min(num_sets, math.comb(seen, set_size))
        out.append(
            [np.asarray(s) for s in draw(scene, size=set_size, num_sets=count, random_state=rng)]
        )
    return out
