"""Parallel tempering for the constrained sampler (private; docs/sampler.md, issue 14).

Each chain carries a ladder of ``R`` rungs, ``1 = beta_0 > beta_1 > ... > beta_{R-1} > 0``.
Rung r runs the sweep of :func:`prsr.inference._mcmc_kernels.advance_chain` on the
model with every log-odds scaled by ``beta_r`` (``p_on = sigmoid(beta_r * lo)``; hard
evidence, ``lo = +-inf``, stays hard), whose target is ``pi_r(W) ∝ 1[W in S]
exp(beta_r E(W))`` with ``E(W)`` the sum of the finite log-odds of the edges of ``W``.
After every sweep of every rung, adjacent rungs propose to exchange their worlds,
accepted with ``min(1, exp((beta_a - beta_b) (E_b - E_a)))``: even sweeps try the pairs
(0, 1), (2, 3), ..., odd sweeps (1, 2), (3, 4), ... (with two rungs, the one pair on
every sweep).  Only rung 0 (``beta = 1``, the posterior) is recorded.  All rungs of a
chain draw from the chain's one generator, so a seed gives the same result whatever
the thread count.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numba import njit

from ..exceptions import InvalidInputError
from . import _mcmc_kernels as K

#: Smallest beta of the ladder that ``tempering=K`` (an int) spaces geometrically.
DEFAULT_BETA_MIN = 0.5

#: Most rungs of a ladder: every rung is a whole sampler run of its own (a ladder of a
#: million rungs took numpy's "Maximum allowed size exceeded" before the check).
MAX_RUNGS = 64

#: The rungs scale the log-odds of the edges whose log-odds exceed this (every finite one
#: by default).  A larger value, e.g. 0 (only P > 1/2), tempers the likely edges alone: the
#: energy of the swaps then sums over those edges only (the others keep beta = 1 on every
#: rung and cancel), which keeps exchanges possible on a 40-box P whose 1500 unlikely
#: edges make the energy of whole worlds too wide for any coarse ladder (benchmarks,
#: part 15).  The swap rule is valid for any value: every rung is still a target whose
#: rung 0 is the posterior.
TEMPER_ABOVE = -np.inf


#: ``tempering="auto"``: an adaptive run whose first round leaves some edge's split R-hat
#: above AUTO_RHAT (and which has a tempered edge of nonzero log-odds) continues on this
#: ladder, tempering the edges of log-odds above AUTO_ABOVE (0: the likely ones), with the
#: untempered draws discarded as warm-up.  Chosen on the hard 40-box P, seeds 5-9, among
#: five ladders (benchmarks, part 15): the least total time.
AUTO_LADDER = (1.0, 0.7, 0.45)
AUTO_ABOVE = 0.0

#: The first round's R-hat above which "auto" tempers: after one round the hard 40-box P
#: has 1.03-1.14 (30 seeds), stacked 40-box scenes 1.005-1.013 (benchmarks, part 15).
AUTO_RHAT = 1.02


def tempering_plan(value) -> tuple[np.ndarray | None, bool]:
    """The ladder of ``tempering`` (None: off) and whether it waits for the rule of "auto"."""
    if isinstance(value, str) and value == "auto":
        return np.asarray(AUTO_LADDER, dtype=float), True
    return check_tempering(value), False


def switch_on(model, rhat, fits: bool, threshold: float | None = None) -> bool:
    """Rule of ``tempering="auto"`` at the end of a round: some R-hat (off-diagonal edges)
    above ``threshold`` (default AUTO_RHAT), a tempered round of the same length ``fits``
    in max_sweeps, and some edge of log-odds above AUTO_ABOVE is finite and nonzero (else
    every rung is the posterior itself)."""
    threshold = AUTO_RHAT if threshold is None else threshold
    lo = model.log_odds
    tempered = np.isfinite(lo) & (lo > AUTO_ABOVE) & (lo != 0)
    return fits and bool(np.any(rhat > threshold)) and bool(tempered.any())


def check_tempering(value) -> np.ndarray | None:
    """None (off), or the ladder of betas: an int R >= 1 (R rungs, geometric from 1 down to
    DEFAULT_BETA_MIN) or a strictly decreasing sequence of betas in (0, 1] starting at 1."""
    if value is None:
        return None
    if isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_)):
        if value < 1:
            raise InvalidInputError(
                f"tempering as an int is the number of rungs of the ladder and must be >= 1; "
                f"got {value}. Use tempering=None for no tempering, or e.g. tempering=3 or "
                f"'auto'."
            )
        if value > MAX_RUNGS:
            raise InvalidInputError(
                f"tempering as an int is the number of rungs of the ladder, at most {MAX_RUNGS} "
                f"(each rung costs a run of its own); got {value}. Use e.g. tempering=3 or 'auto'."
            )
        if value == 1:
            return np.ones(1)
        return DEFAULT_BETA_MIN ** (np.arange(int(value)) / (int(value) - 1))
    try:
        betas = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        betas = None
    if (
        betas is None
        or betas.ndim != 1
        or betas.size == 0
        or betas[0] != 1.0
        or not np.all(np.isfinite(betas))
        or not np.all(betas > 0)
        or not np.all(np.diff(betas) < 0)
        or betas.size > MAX_RUNGS
    ):
        raise InvalidInputError(
            f"tempering must be None, 'auto', an int >= 1 (rungs) or a strictly decreasing "
            f"sequence of at most {MAX_RUNGS} betas in (0, 1] starting at 1; got {value!r}. "
            f"Use e.g. tempering=(1.0, 0.7, 0.5)."
        )
    return betas


def rung_models(model, betas, above=None):
    """(p_on, p_off, log_odds) of shape (R, n, n) of the rungs, and the log-odds of the
    tempered edges (finite and above ``above``, default TEMPER_ABOVE; the others 0) that
    define the energy of the swaps.  Rung 0 is the model itself."""
    lo = model.log_odds
    above = TEMPER_ABOVE if above is None else above
    tempered = np.isfinite(lo) & (lo > above)
    R = betas.size
    p_on = np.empty((R, *lo.shape))
    p_off = np.empty_like(p_on)
    log_odds = np.empty_like(p_on)
    p_on[0], p_off[0], log_odds[0] = model.p_on, model.p_off, lo
    with np.errstate(over="ignore", invalid="ignore"):
        for r in range(1, R):
            scaled = np.where(tempered, betas[r] * lo, lo)  # +-inf stays, the diagonal 0
            log_odds[r] = scaled
            p_on[r] = 1.0 / (1.0 + np.exp(-scaled))
            p_off[r] = 1.0 / (1.0 + np.exp(scaled))
    energy_lo = np.where(tempered, lo, 0.0)
    return p_on, p_off, log_odds, energy_lo


class Rungs:
    """The hot rungs' state of every chain: worlds, counters, swap counts, and the hot
    rungs' worlds at the kept draws (``hot``, (C, R - 1, D, n) successor masks for the
    cold chain's ``kept`` (C, D, n), the first ``filled[c]`` of chain c written), which
    the mode check reads."""

    def __init__(self, model, betas, succ, pred, kept, auto: bool = False):
        C = succ.shape[0]
        self.betas = betas
        above = AUTO_ABOVE if auto else TEMPER_ABOVE
        self.p_on, self.p_off, self.log_odds, self.energy_lo = rung_models(model, betas, above)
        R = betas.size
        self.succ = np.repeat(succ[:, None, :], R - 1, axis=1)  # the cold chain's starts
        self.pred = np.repeat(pred[:, None, :], R - 1, axis=1)
        self.counts = np.zeros((C, R - 1, K.NUM_COUNTERS), dtype=np.int64)
        self.swaps = np.zeros((C, max(R - 1, 0), 2), dtype=np.int64)  # tried, accepted
        self.phase = 0  # sweeps done so far by every chain
        self.hot = np.zeros((C, R - 1, *kept.shape[1:]), dtype=np.uint64)
        self.filled = np.zeros(C, dtype=np.int64)

    def advance(self, c, succ, pred, state, counts, todo, every, moves, move_set, reverse_p,
                record, first, codes, kept, fac, pick, near):  # fmt: skip
        """Advance chain c by ``todo`` sweeps; ``succ``, ``pred``, ``counts`` are rung 0's
        rows (private copies, updated in place), ``state`` the chain's generator."""
        all_succ = np.concatenate([succ[None], self.succ[c]])
        all_pred = np.concatenate([pred[None], self.pred[c]])
        all_counts = np.concatenate([counts[None], self.counts[c]])
        swaps = self.swaps[c].copy()
        hot = self.hot[c, :, :0]
        if record:
            if first < self.filled[c]:  # the run kept every other draw and thins twice as much
                self.hot[c, :, :first] = self.hot[c, :, 1::2][:, :first]
            hot = self.hot[c]
            self.filled[c] = first + todo // every
        advance_tempered(
            all_succ, all_pred, self.p_on, self.p_off, self.log_odds, self.betas,
            self.energy_lo, state, all_counts, swaps, todo, every, moves, move_set,
            reverse_p, record, first, self.phase, codes, kept, hot, fac, pick, near,
        )  # fmt: skip
        succ[:], pred[:], counts[:] = all_succ[0], all_pred[0], all_counts[0]
        self.succ[c], self.pred[c], self.counts[c] = all_succ[1:], all_pred[1:], all_counts[1:]
        self.swaps[c] = swaps

    def swap_rates(self) -> tuple:
        """Accepted over proposed swaps of each adjacent pair (0, 1), (1, 2), ..., all chains."""
        total = self.swaps.sum(axis=0)
        return tuple(float(a) / float(t) if t else float("nan") for t, a in total)


@K._helper
def _energy(succ, energy_lo, n):
    total = 0.0
    for i in range(n):
        row = succ[i]
        if row != K._ZERO:
            for j in range(n):
                if ((row >> np.uint64(j)) & K._ONE) != K._ZERO:
                    total += energy_lo[i, j]
    return total


@njit(**K._OPTIONS, nogil=True)
def advance_tempered(succ, pred, p_on, p_off, log_odds, betas, energy_lo, s, counts, swaps,
                     num_sweeps, thin, moves, move_set, reverse_p, record, offset, phase,
                     codes_out, succ_out, hot_out, fac, pick, near):  # fmt: skip
    """:func:`~prsr.inference._mcmc_kernels.advance_chain` for a ladder of R rungs:
    ``succ``, ``pred`` (R, n), ``p_on``, ``p_off``, ``log_odds`` (R, n, n), ``counts``
    (R, NUM_COUNTERS), ``swaps`` (R - 1, 2) proposed and accepted exchanges of each
    adjacent pair.  Each sweep advances every rung by the sweep of ``advance_chain``,
    then proposes the exchanges of the module docstring; draws record rung 0's codes and
    world, and the other rungs' worlds in ``hot_out`` (R - 1, draws, n); ``fac`` the
    look-ahead's scratch (:func:`~prsr.inference._mcmc_kernels.lookahead_scratch`), ``pick``
    the reinsertions' weights (:func:`~prsr.inference._mcmc_kernels.pick_weights`, of the cold P)
    and ``near`` their near objects (:func:`~prsr.inference._mcmc_kernels.near_masks`, of the
    cold P, on every rung: any fixed sets will do).
    ``phase`` is the number of sweeps the chain made before (which pairs go first)."""
    R = succ.shape[0]
    n = succ.shape[1]
    order = np.empty(n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    full = K._ZERO
    for k in range(n):
        full |= K._bit(k)
    for t in range(num_sweeps):
        for r in range(R):
            K.sweep(succ[r], pred[r], p_on[r], p_off[r], log_odds[r], n, full, s, counts[r],
                    order, members, moves, move_set, reverse_p, fac, pick, near)  # fmt: skip
        a = 0 if R == 2 else (phase + t) % 2
        while a + 1 < R:
            log_ratio = (betas[a] - betas[a + 1]) * (
                _energy(succ[a + 1], energy_lo, n) - _energy(succ[a], energy_lo, n)
            )
            swaps[a, 0] += 1
            if log_ratio >= 0.0 or K.rng_uniform(s) < math.exp(log_ratio):
                swaps[a, 1] += 1
                for k in range(n):
                    x = succ[a, k]
                    succ[a, k] = succ[a + 1, k]
                    succ[a + 1, k] = x
                    y = pred[a, k]
                    pred[a, k] = pred[a + 1, k]
                    pred[a + 1, k] = y
            a += 2
        if record and (t + 1) % thin == 0:
            d = offset + (t + 1) // thin - 1
            K.record_codes(succ[0], pred[0], n, codes_out[d])
            for k in range(n):
                succ_out[d, k] = succ[0, k]
                for r in range(1, R):
                    hot_out[r - 1, d, k] = succ[r, k]
