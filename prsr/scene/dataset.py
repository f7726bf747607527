"""Data sets of simulated scenes on disk: reading them, and their labelled pairs.

Layout on disk (documented in ``docs/simulation.md``; :func:`prsr.sim.generate_dataset`
writes it)::

    out_dir/
        manifest.json        format, parameters, seeds, versions, one entry per scene
        scene_00000.npz      one SimulatedScene per file (SimulatedScene.to_npz)
        scene_00001.npz
        ...
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._files import as_path
from .._validation import check_random_state
from ..exceptions import InvalidInputError
from .incomplete import incomplete_sets
from .options import GroundTruthOptions
from .simulated import SimulatedScene
from .simulation_options import with_labeller

DATASET_FORMAT = "prsr.sim.dataset"
DATASET_FORMAT_VERSION = 1
MANIFEST_NAME = "manifest.json"


def scene_file_name(index: int) -> str:
    """File name of scene ``index`` in a data set directory.

    >>> scene_file_name(7)
    'scene_00007.npz'
    """
    return f"scene_{index:05d}.npz"


def read_manifest(directory) -> dict:
    """The parsed ``manifest.json`` of a data set directory, or InvalidInputError."""
    directory = as_path(directory, "directory must be a data set folder's path")
    if directory.is_file():
        raise InvalidInputError(
            f"{directory} is a file; a prsr data set is the folder that holds its "
            f"{MANIFEST_NAME} and scenes: pass {str(directory.parent)!r}."
        )
    path = directory / MANIFEST_NAME
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise InvalidInputError(
            f"{directory} is not a prsr data set: no {MANIFEST_NAME} (make one with "
            "prsr.sim.generate_dataset or `prsr simulate`)."
        ) from None
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != DATASET_FORMAT:
        raise InvalidInputError(f"{path} is not a prsr data set manifest.")
    if manifest.get("format_version", 0) > DATASET_FORMAT_VERSION:
        raise InvalidInputError(
            f"{path} has data set format version {manifest['format_version']}; this prsr "
            f"reads up to {DATASET_FORMAT_VERSION}. Upgrade prsr."
        )
    manifest["params"] = with_labeller(manifest.get("params", {}))
    manifest["labeller"] = manifest["params"]["ground_truth"]["labeller"]
    return manifest


class SimulatedDataset(Sequence):
    """The scenes of a data set directory, loaded on access.

    Attributes
    ----------
    directory : Path
    manifest : dict
        The parsed ``manifest.json``.
    """

    def __init__(self, directory, manifest: dict):
        self.directory = Path(directory)
        self.manifest = manifest
        self._entries = list(manifest["scenes"])

    @property
    def seed(self) -> int:
        return int(self.manifest["seed"])

    @property
    def params(self) -> dict:
        return self.manifest["params"]

    @property
    def labeller(self) -> str:
        """The rule that labelled the scenes' support relations."""
        return str(self.manifest["labeller"])

    @property
    def complete(self) -> bool:
        return bool(self.manifest["complete"])

    def __len__(self) -> int:
        return len(self._entries)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        entry = self._entries[k]
        return SimulatedScene.from_npz(self.directory / entry["file"])

    def __repr__(self) -> str:
        return (
            f"SimulatedDataset({str(self.directory)!r}, {len(self)} of "
            f"{self.manifest['num_scenes']} scenes, seed={self.seed})"
        )


def load_dataset(directory, *, accept_labeller: str | None = None) -> SimulatedDataset:
    """Open a data set written by :func:`generate_dataset`.

    Parameters
    ----------
    directory : path
    accept_labeller : str, optional
        Labels made by another rule than the default ``labeller`` of
        :class:`GroundTruthOptions` are refused unless this names that rule: mixing
        rules is an explicit choice.

    Returns
    -------
    SimulatedDataset

    Raises
    ------
    InvalidInputError
        The directory has no valid manifest, or its labels were made by another rule
        than the default and ``accept_labeller``.
    """
    manifest = read_manifest(directory)
    directory = Path(directory)
    default = GroundTruthOptions().labeller
    if accept_labeller is not None:
        GroundTruthOptions(labeller=accept_labeller)  # an unknown name is refused
    if manifest["labeller"] not in (default, accept_labeller):
        raise InvalidInputError(
            f"{directory} was labelled with labeller={manifest['labeller']!r}, but this prsr "
            f"labels with labeller={default!r}; pass accept_labeller="
            f"{manifest['labeller']!r} (command line: --accept-labeller "
            f"{manifest['labeller']}) to use it, or simulate it again."
        )
    return SimulatedDataset(directory, manifest)


def labelled_pairs(scene: SimulatedScene, subset) -> np.ndarray:
    """Ordered pairs (i, j, label) of a set of boxes, label = ``scene.support[i, j]``.

    Parameters
    ----------
    scene : SimulatedScene
    subset : sequence of int
        Distinct box indices (e.g. one of :func:`incomplete_sets`).

    Returns
    -------
    ndarray of int, shape (k (k - 1), 3)
        Rows (i, j, 1 if i supports j else 0) over ordered pairs i != j of ``subset``,
        in the order of ``subset``.
    """
    idx = np.asarray(subset)
    if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
        raise InvalidInputError(f"subset must be a 1-d sequence of box indices; got {subset!r}.")
    if len(np.unique(idx)) != len(idx):
        raise InvalidInputError(f"subset must hold distinct box indices; got {idx.tolist()}.")
    if len(idx) and (idx.min() < 0 or idx.max() >= scene.n):
        raise InvalidInputError(
            f"subset indices must be in [0, {scene.n - 1}] for a scene of {scene.n} boxes; "
            f"got {idx.tolist()}."
        )
    rows = [(i, j, int(scene.support[i, j])) for i in idx for j in idx if i != j]
    return np.array(rows, dtype=np.int64).reshape(-1, 3)


def dataset_pairs(
    dataset: Sequence[SimulatedScene], size: int = 5, sets_per_scene: int = 1, random_state=None
) -> np.ndarray:
    """Labelled ordered pairs of incomplete sets over a whole data set.

    Returns an int array of shape (m, 5): rows (scene, set, i, j, label), scenes in
    data set order, ``sets_per_scene`` sets of ``size`` detectable boxes per scene.
    Scenes with too few detectable boxes are skipped.

    References
    ----------
    Mojtahedzadeh et al., ICRA 2014, Section V-A (training data of the classifier).
    """
    rng = check_random_state(random_state)
    rows = []
    for s_idx, scene in enumerate(dataset):
        if len(scene.detectable) <= size:
            continue
        for k, d in enumerate(incomplete_sets(scene, size, sets_per_scene, rng)):
            pairs = labelled_pairs(scene, d)
            rows.append(
                np.column_stack([np.full(len(pairs), s_idx), np.full(len(pairs), k), pairs])
            )
    return np.concatenate(rows).astype(np.int64) if rows else np.zeros((0, 5), np.int64)


def nontransitive_fraction(support) -> float:
    """Fraction of support chains i -> j -> k whose shortcut i -> k is missing.

    Over ordered triples of distinct boxes with ``support[i, j]`` and
    ``support[j, k]``, the fraction where ``support[i, k]`` is False.  The paper's
    world model makes support transitive; removal-test ground truth need not be
    (removing i can let j settle a little without freeing k).  NaN without chains.

    >>> S = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0]], dtype=bool)
    >>> nontransitive_fraction(S)
    1.0
    """
    s = np.asarray(support, dtype=bool).copy()
    if s.ndim != 2 or s.shape[0] != s.shape[1]:
        raise InvalidInputError(f"support must be a square (n, n) array; got shape {s.shape}.")
    np.fill_diagonal(s, False)
    chains = s.astype(np.int64) @ s.astype(np.int64)  # chains[i, k] = #j with i->j->k
    np.fill_diagonal(chains, 0)
    total = int(chains.sum())
    if total == 0:
        return float("nan")
    return float(chains[~s].sum()) / total
