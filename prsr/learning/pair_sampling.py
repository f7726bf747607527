"""A paper-like class mix: keep every SUPP pair and a seeded sample of the not-SUPP ones.

The paper's Fig. 5a data set holds 913 not-SUPP and 457 SUPP pairs: 2 : 1 to one
pair, which suggests that not-SUPP pairs were subsampled (the paper does not say
so; its 1370 pairs are not a multiple of the 20 ordered pairs of a 5-box set, and
Fig. 5a shows 586 validation pairs where 30 % of 1370 is 411).  Incomplete sets
of 5 random detected boxes hold 5 % SUPP pairs.  :func:`subsample_not_supp`
rebuilds the paper's mix so that its per-class rates and balanced error are
compared at the same class balance.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_random_state
from ..exceptions import InvalidInputError

__all__ = ["subsample_not_supp"]


def subsample_not_supp(data, not_supp_per_supp: float = 2.0, random_state=None):
    """Every SUPP pair and ``not_supp_per_supp`` times as many not-SUPP pairs, drawn at random.

    Parameters
    ----------
    data : prsr.training.PairDataset
        Labelled pairs (``y`` True = SUPP).
    not_supp_per_supp : float, default 2.0
        Wanted not-SUPP pairs per SUPP pair (the paper's data set: 913 / 457 = 2.0).
        ``round(ratio * SUPP pairs)`` not-SUPP pairs are drawn without replacement;
        all of them are kept when there are fewer.
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    PairDataset
        The kept pairs, in their original order.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> data = SimpleNamespace(y=np.arange(30) < 5, subset=lambda m: np.flatnonzero(m))
    >>> kept = subsample_not_supp(data, 2.0, random_state=0)
    >>> len(kept), int(np.sum(kept < 5))
    (15, 5)
    """
    if not (isinstance(not_supp_per_supp, (int, float)) and math.isfinite(not_supp_per_supp)):
        raise InvalidInputError(
            f"not_supp_per_supp must be a finite number > 0; got {not_supp_per_supp!r}."
        )
    if not_supp_per_supp <= 0:
        raise InvalidInputError(
            f"not_supp_per_supp must be a finite number > 0; got {not_supp_per_supp!r} "
            "(the paper's mix is 2)."
        )
    y = np.asarray(data.y, dtype=bool)
    supp, not_supp = np.flatnonzero(y), np.flatnonzero(~y)
    want = min(len(not_supp), round(not_supp_per_supp * len(supp)))
    kept = check_random_state(random_state).choice(not_supp, size=want, replace=False)
    mask = np.zeros(len(y), dtype=bool)
    mask[supp] = True
    mask[kept] = True
    return data.subset(mask)
