"""The sampler's options: defaults, the kernels and their moves, and the checks of each value."""

from __future__ import annotations

import numpy as np

from .._validation import is_positive_number
from ..exceptions import InvalidInputError
from . import _mcmc_kernels as K
from .options import (  # noqa: F401 - re-exported for mcmc
    DEFAULT_NUM_CHAINS,
    DEFAULT_NUM_SAMPLES,
    DEFAULT_NUM_SAMPLES_SMALL,
    DEFAULT_NUM_WARMUP,
    DEFAULT_TARGET_MCSE,
    SMALL_N,
)

INITS = ("spread", "empty", "full", "random")


#: Public kernels and their move sets; the others exist for the tests of each move.
KERNELS = {
    "full": K.MOVES_FULL,
    "single-edge": K.MOVE_GIBBS,
}


_MOVE_NAMES = {
    "gibbs": K.MOVE_GIBBS,
    "split-merge": K.MOVE_SPLIT_MERGE,
    "class": K.MOVE_CLASS,
    "node": K.MOVE_NODE,
    "reverse": K.MOVE_REVERSE,
    "lookahead": K.MOVE_LOOKAHEAD,  # the reinsertions' look-ahead, not a move of its own
    "local": K.MOVE_LOCAL,  # most single-object reinsertions local, not a move of its own
}


def _move_set(kernel, P=None) -> int:
    """Public kernel name, or (for the tests of single moves) 'gibbs+class' and the like.
    The full kernel reinserts with the look-ahead where ``K.lookahead_pays(P)``."""
    if isinstance(kernel, str):
        if kernel in KERNELS:
            if kernel == "full" and P is not None and K.lookahead_pays(P):
                return KERNELS[kernel] | K.MOVE_LOOKAHEAD
            return KERNELS[kernel]
        parts = kernel.split("+")
        if all(p in _MOVE_NAMES for p in parts):
            return sum({_MOVE_NAMES[p] for p in parts})
    raise InvalidInputError(f"kernel must be one of {tuple(KERNELS)}; got {kernel!r}.")


_BUDGET_EDGE_UPDATES = 5_000_000


def work_budget(n: int) -> int:
    """Sweeps per chain after which an adaptive run stops once converged (about 5e6 edge updates).

    >>> work_budget(7), work_budget(40)
    (119048, 3206)
    """
    return int(np.ceil(_BUDGET_EDGE_UPDATES / max(n * (n - 1), 1)))


def _check_target_mcse(value) -> float:
    if not is_positive_number(value):
        raise InvalidInputError(
            f"target_mcse must be a positive number (the Monte Carlo standard error to reach on "
            f"every marginal); got {value!r}."
        )
    return float(value)


def check_sweeps(num_warmup: int, num_samples: int, thin: int) -> None:
    """Refuse a run whose sweeps per chain the kernels' int64 counters cannot hold."""
    if num_warmup + num_samples * thin >= 2**62:
        raise InvalidInputError(
            f"num_warmup + num_samples x thin must be below 2**62 sweeps per chain; got "
            f"{num_warmup} + {num_samples} x {thin}."
        )
