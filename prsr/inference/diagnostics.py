r"""Convergence diagnostics for Markov chains: rank-normalised split R-hat, bulk ESS, MCSE.

The estimators follow Vehtari, Gelman, Simpson, Carpenter and Bürkner (2021).
Draws are split in half (the middle draw of an odd-length chain is dropped),
pooled and replaced by normal scores of their average ranks,

.. math::

    z = \Phi^{-1}\!\left(\frac{r - 3/8}{S + 1/4}\right),

so ties (binary or Rao-Blackwellised edge draws) share one score.  R-hat is
the larger of the bulk value (on ``z``) and the tail value (on the folded draws
``|x - median(x)|``); the effective sample size uses Geyer's initial monotone
sequence on the same ``z``; the Monte Carlo standard error of the mean is the
standard deviation over the ESS of the raw (not rank-normalised) split draws.

Degenerate inputs never raise: a quantity constant over every draw of every
chain has R-hat 1, ESS equal to the number of draws and MCSE 0; one that is
constant inside each chain but differs between chains (chains that never
flip) has R-hat ``inf``; fewer than 4 draws per chain give NaN.

References
----------
.. [1] A. Vehtari, A. Gelman, D. Simpson, B. Carpenter, P.-C. Bürkner,
   "Rank-normalization, folding, and localization: An improved R-hat for
   assessing convergence of MCMC", Bayesian Analysis 16(2), 2021.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInputError
from ._diagnostic_codes import summarize_codes as summarize_codes
from ._diagnostic_kernels import summarize_columns

__all__ = ["ess_bulk", "mcse_mean", "split_rhat", "summary"]


def _check_draws(draws) -> np.ndarray:
    x = np.asarray(draws)
    if x.dtype == object or not (np.issubdtype(x.dtype, np.number) or x.dtype == bool):
        raise InvalidInputError(f"draws must be a numeric array; got dtype {x.dtype}.")
    if x.ndim < 2:
        raise InvalidInputError(
            f"draws must have shape (chains, draws, ...); got shape {x.shape}. "
            "Wrap a single chain as draws[None]."
        )
    if x.shape[0] < 1 or x.shape[1] < 1:
        raise InvalidInputError(f"draws needs at least one chain and one draw; got {x.shape}.")
    x = x.astype(np.float64)
    if not np.all(np.isfinite(x)):
        raise InvalidInputError("draws must be finite; found NaN or infinity.")
    return x


def summary(draws) -> dict:
    """Rank-normalised split R-hat, bulk ESS and MCSE of the mean of every quantity.

    Parameters
    ----------
    draws : array_like of shape (chains, draws, ...)
        Markov chain draws; trailing axes index the quantities.

    Returns
    -------
    dict
        ``"rhat"``, ``"ess"`` and ``"mcse"``, each of shape ``draws.shape[2:]``.

    References
    ----------
    .. [1] Vehtari et al. (2021), see :mod:`prsr.diagnostics`.

    Examples
    --------
    A quantity that never changes has R-hat 1 and no Monte Carlo error; chains
    stuck at different values have R-hat infinity:

    >>> import numpy as np
    >>> s = summary(np.zeros((4, 100)))
    >>> float(s["rhat"]), float(s["ess"]), float(s["mcse"])
    (1.0, 400.0, 0.0)
    >>> float(split_rhat([[0.0] * 50, [1.0] * 50]))
    inf
    """
    x = _check_draws(draws)
    shape = x.shape[2:]
    flat = np.ascontiguousarray(x.reshape(x.shape[0], x.shape[1], -1))
    out = summarize_columns(flat)
    return {
        "rhat": out[:, 0].reshape(shape),
        "ess": out[:, 1].reshape(shape),
        "mcse": out[:, 2].reshape(shape),
    }


def split_rhat(draws) -> np.ndarray:
    """Rank-normalised split R-hat (max of bulk and tail) of every quantity.

    Parameters
    ----------
    draws : array_like of shape (chains, draws, ...)

    Returns
    -------
    ndarray of shape ``draws.shape[2:]``
        Values near 1 (say <= 1.01) indicate that the chains agree.

    >>> import numpy as np
    >>> x = np.random.default_rng(0).normal(size=(4, 1000))
    >>> bool(abs(split_rhat(x) - 1.0) < 0.01)
    True
    """
    return summary(draws)["rhat"]


def ess_bulk(draws) -> np.ndarray:
    """Bulk effective sample size (rank-normalised split chains) of every quantity.

    >>> import numpy as np
    >>> x = np.random.default_rng(0).normal(size=(4, 1000))   # independent draws
    >>> bool(3000 < ess_bulk(x) < 5000)
    True
    """
    return summary(draws)["ess"]


def mcse_mean(draws) -> np.ndarray:
    """Monte Carlo standard error of the mean of every quantity: sd / sqrt(ESS of the mean).

    >>> import numpy as np
    >>> x = np.random.default_rng(0).normal(size=(4, 2500))   # sd 1, 10000 draws
    >>> bool(0.009 < mcse_mean(x) < 0.011)
    True
    """
    return summary(draws)["mcse"]
