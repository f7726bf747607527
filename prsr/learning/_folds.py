"""How many cross-validation folds a labelled set can score: each test fold needs pairs
of both classes, and folds by scene never split a scene, so there can be no more folds
than scenes holding the rarer class."""

from __future__ import annotations

import numpy as np


def fold_count(y, groups, cv: int) -> int:
    """``cv``, or fewer where the classes (``groups``: the scenes holding each class) are
    too few for ``cv`` folds with both classes in each.

    >>> fold_count([0, 0, 1, 1, 0, 1], None, 5)
    3
    >>> fold_count([0, 0, 1, 1, 0, 0], [0, 0, 1, 1, 2, 2], 5)  # SUPP in one scene only
    1
    """
    y = np.asarray(y)
    if groups is None:
        holding = [int(np.sum(y == c)) for c in np.unique(y)]
    else:
        groups = np.asarray(groups)
        holding = [len(np.unique(groups[y == c])) for c in np.unique(y)]
    return min(int(cv), *holding)
