"""Training pairs of the support classifier: the labelled ordered pairs of detected boxes of
some scenes, with their features (:class:`PairDataset`), and their split by configuration.

A *scene* is anything with ``boxes`` (n prsr.Box), ``points`` (N, 3), ``support``
((n, n) bool, ``support[i, j]`` = i supports j) and ``detectable`` (indices), as
:class:`prsr.scene.SimulatedScene`.  Nothing here imports the simulator.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validation import check_random_state
from ..exceptions import InvalidInputError
from ..scene.incomplete import draw_incomplete_sets
from .features import NUM_FEATURES, check_feature_params, ordered_pairs, pair_features


@dataclass
class PairDataset:
    """Labelled ordered pairs of boxes.

    Attributes
    ----------
    X : ndarray of shape (m, 19)
        Pair features F[i, j] (:func:`prsr.features.pair_features`).
    y : ndarray of bool, shape (m,)
        True where box i supports box j.
    scene : ndarray of int, shape (m,)
        Index of the pair's scene in the list given to :func:`pair_dataset`.
    pairs : ndarray of int, shape (m, 2)
        (i, j) as indices into that scene's boxes.
    set_id : ndarray of int, shape (m,)
        Running number of the incomplete set the pair came from (-1: all pairs).
    """

    X: np.ndarray
    y: np.ndarray
    scene: np.ndarray
    pairs: np.ndarray
    set_id: np.ndarray
    feature_params: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.y)

    def subset(self, mask) -> PairDataset:
        """The pairs selected by a boolean mask or index array."""
        return PairDataset(
            self.X[mask],
            self.y[mask],
            self.scene[mask],
            self.pairs[mask],
            self.set_id[mask],
            dict(self.feature_params),
        )

    def unique(self) -> PairDataset:
        """Each (scene, i, j) once (ISets of one scene share pairs)."""
        keys = np.column_stack([self.scene, self.pairs])
        _, first = np.unique(keys, axis=0, return_index=True)
        return self.subset(np.sort(first))


def _check_scene(scene, k: int):
    for name in ("boxes", "points", "support", "detectable"):
        if not hasattr(scene, name):
            raise InvalidInputError(
                f"scenes[{k}] has no attribute {name!r}: a scene needs boxes, points, support "
                "and detectable (as prsr.sim.SimulatedScene)."
            )
    n = len(scene.boxes)
    support = np.asarray(scene.support)
    if support.shape != (n, n):
        raise InvalidInputError(
            f"scenes[{k}].support must have shape ({n}, {n}) for its {n} boxes; got "
            f"{support.shape}."
        )
    return support.astype(bool)


def pair_dataset(
    scenes: Sequence,
    sets: Sequence[Sequence[Sequence[int]]] | None = None,
    *,
    d: float = 1.0,
    sigma: float = 0.5,
    normaliser: str = "density",
    progress: Callable | None = None,
) -> PairDataset:
    """Features and labels of the ordered pairs of boxes in incomplete sets.

    Parameters
    ----------
    scenes : sequence of scenes
        Objects with ``boxes``, ``points``, ``support`` and ``detectable``.
    sets : sequence, optional
        ``sets[k]`` lists the incomplete sets of ``scenes[k]`` (each a sequence of
        box indices, e.g. from ``prsr.sim.incomplete_sets``).  None takes every
        ordered pair of the scene's detectable boxes as one set.
    d, sigma, normaliser
        Feature parameters (:func:`prsr.features.dbaf`).
    progress : callable, optional
        Wraps the scene iterator (e.g. ``tqdm``).

    Returns
    -------
    PairDataset

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from prsr import Box
    >>> tower = SimpleNamespace(
    ...     boxes=[Box((1, 1, 1), (0, 1, 0.5)), Box((1, 1, 1), (0, 1, 1.5))],
    ...     points=np.zeros((0, 3)), support=np.array([[False, True], [False, False]]),
    ...     detectable=np.array([0, 1]))
    >>> data = pair_dataset([tower])
    >>> data.pairs.tolist(), data.y.tolist()
    ([[0, 1], [1, 0]], [True, False])
    """
    params = check_feature_params(d, sigma, normaliser)
    scenes = list(scenes)
    if sets is not None and len(sets) != len(scenes):
        raise InvalidInputError(
            f"sets must list the incomplete sets of each of the {len(scenes)} scenes; got "
            f"{len(sets)} entries."
        )
    X, y, scene_ids, pairs, set_ids = [], [], [], [], []
    running = 0
    iterator = range(len(scenes)) if progress is None else progress(range(len(scenes)))
    for k in iterator:
        scene = scenes[k]
        support = _check_scene(scene, k)
        n = len(scene.boxes)
        if sets is None:
            scene_sets = [np.asarray(scene.detectable, dtype=np.int64)]
            numbered = False
        else:
            scene_sets = [np.asarray(s, dtype=np.int64) for s in sets[k]]
            numbered = True
        members = np.unique(np.concatenate(scene_sets)) if scene_sets else np.zeros(0, int)
        if len(members) and (members.min() < 0 or members.max() >= n):
            raise InvalidInputError(
                f"sets[{k}] names box indices outside 0..{n - 1}: {members.tolist()}."
            )
        # DBAF depends only on the box and the cloud: compute once per scene
        F = pair_features([scene.boxes[i] for i in members], scene.points, **params)
        where = {int(b): a for a, b in enumerate(members)}
        for s in scene_sets:
            if len(np.unique(s)) != len(s):
                raise InvalidInputError(f"sets[{k}] has a set with repeated boxes: {s.tolist()}.")
            rows, cols = ordered_pairs(len(s))
            local = np.array([where[int(b)] for b in s], dtype=np.int64)
            X.append(F[local[rows], local[cols]])
            y.append(support[s[rows], s[cols]])
            pairs.append(np.column_stack([s[rows], s[cols]]))
            scene_ids.append(np.full(len(rows), k))
            set_ids.append(np.full(len(rows), running if numbered else -1))
            running += 1
    if not X:
        return PairDataset(
            np.zeros((0, NUM_FEATURES)),
            np.zeros(0, bool),
            np.zeros(0, int),
            np.zeros((0, 2), int),
            np.zeros(0, int),
            params,
        )
    return PairDataset(
        np.concatenate(X),
        np.concatenate(y),
        np.concatenate(scene_ids),
        np.concatenate(pairs),
        np.concatenate(set_ids),
        params,
    )


def split_by_configuration(
    num_scenes: int, test_fraction: float = 0.3, random_state=None
) -> tuple[np.ndarray, np.ndarray]:
    """Random train / test split of scene indices (the paper's 70/30, by configuration).

    >>> train, test = split_by_configuration(10, 0.3, random_state=0)
    >>> len(train), len(test), sorted([*train, *test]) == list(range(10))
    (7, 3, True)
    """
    if not 0.0 < test_fraction < 1.0:
        raise InvalidInputError(f"test_fraction must be in (0, 1); got {test_fraction!r}.")
    if num_scenes < 2:
        raise InvalidInputError(f"a split needs at least 2 scenes; got {num_scenes}.")
    order = check_random_state(random_state).permutation(num_scenes)
    n_test = min(num_scenes - 1, max(1, round(test_fraction * num_scenes)))
    return np.sort(order[n_test:]), np.sort(order[:n_test])


def training_pairs(
    scenes,
    *,
    pairs="sets",
    set_size=5,
    num_sets=1,
    random_state=None,
    draw_sets=None,
    progress=None,
    **feature_params,
) -> PairDataset:
    """The training pairs of some scenes: from incomplete sets (the paper) or all pairs.

    ``pairs="sets"`` takes the distinct ordered pairs of ``num_sets`` ISets of
    ``set_size`` detected boxes per scene; ``pairs="all"`` every ordered pair of
    detected boxes (the same distribution of pairs, more of them).
    """
    if pairs not in ("sets", "all"):
        raise InvalidInputError(f"pairs must be 'sets' or 'all'; got {pairs!r}.")
    sets = None
    if pairs == "sets":
        sets = draw_incomplete_sets(
            scenes,
            set_size=set_size,
            num_sets=num_sets,
            random_state=random_state,
            draw_sets=draw_sets,
        )
    return pair_dataset(scenes, sets, progress=progress, **feature_params).unique()
