"""Stopping an adaptive run once the decision it feeds is settled (private).

A decision takes the object of least expected cost (the row sums of the
marginals, the paper's Eq. 13).  It no longer depends on the Monte Carlo error
once the runner-up's expected cost exceeds the best one's by many standard
errors of their difference, whatever the error left on edges that do not
touch the choice.  :func:`is_settled` tests that on the kept draws: the
Rao-Blackwellised cost of each object in each draw, the per-draw difference
of the two best, its ESS (split chains, Geyer, :mod:`prsr.inference._ess`) and
its MCSE.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import is_positive_number
from ..exceptions import InvalidInputError
from ._cost_draws import mcse_ess_columns, rb_costs
from .posterior import best_two

#: The difference of the two best costs needs at least this ESS before its MCSE is
#: trusted (Vehtari et al. 2021 recommend 400 for R-hat and MCSE).
SETTLE_MIN_ESS = 400.0


def check_settle(value) -> float | None:
    """None (off) or a positive number of standard errors."""
    if value is None:
        return None
    if not is_positive_number(value):
        raise InvalidInputError(
            f"settle must be None or a positive number of Monte Carlo standard errors (the "
            f"margin of the best object over the runner-up at which a run may stop); got "
            f"{value!r}. Use e.g. settle=5."
        )
    return float(value)


def settled_margin(codes: np.ndarray, p_on: np.ndarray) -> tuple[float, float, float]:
    """Margin of the runner-up's expected cost over the best's, its MCSE and its ESS.

    ``codes`` (C, D, n, n) Rao-Blackwell codes of the kept draws; ``p_on[i, j]`` the
    conditional probability that i supports j when the edge is free.  One object:
    (inf, 0, C D).  A difference constant over every draw: MCSE 0.
    """
    c, d, n, _ = codes.shape
    if n < 2:
        return math.inf, 0.0, float(c * d)
    rb = rb_costs(codes, p_on)
    first, second = best_two(rb.mean(axis=(0, 1)))
    diff = rb[:, :, second] - rb[:, :, first]
    mcse, ess = mcse_ess_columns(diff[:, :, None])
    return float(diff.mean()), float(mcse[0]), float(ess[0])


def is_settled(codes: np.ndarray, p_on: np.ndarray, settle: float) -> bool:
    """Whether the best object's margin is at least ``settle`` MCSEs, on an ESS >= 400.

    >>> codes = np.zeros((2, 8, 2, 2), dtype=np.int8)
    >>> codes[:, :, 1, 0] = 2    # object 1 always supports object 0: costs 0 and 1
    >>> is_settled(codes, np.zeros((2, 2)), 5.0)
    True
    """
    margin, mcse, ess = settled_margin(codes, p_on)
    if mcse == 0.0:
        return True
    return ess >= SETTLE_MIN_ESS and margin >= settle * mcse
