"""What a run's kept draws say: Rao-Blackwellised marginals, per-edge R-hat/ESS/MCSE,
acceptance rates, the mode check and the convergence warnings."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import ConvergenceWarning
from . import _mcmc_kernels as K
from ._diagnostic_codes import summarize_codes
from ._starts import log_weight
from ._stopping import few_draws_message

if TYPE_CHECKING:  # pragma: no cover
    from .model import WorldModel

#: R-hat above this on any edge triggers a :class:`~prsr.exceptions.ConvergenceWarning`.
RHAT_THRESHOLD = 1.01

#: The smaller step of an adaptive run (growth_factor): 1.5 tries 1.5x the length
#: before twice where the worst edge is predicted to pass by then.  Off (2: every round
#: doubles, the chains and draws of before, bit for bit): on the hard 40-box P it saved
#: 10 % of the sweeps (423,500 against 471,500 over 15 runs, the same box in each), on
#: 26-box walls nothing (their MCSE after the first round is too far from the target),
#: and every changed run changes the payoff maker's draws (docs/benchmarks.md, fourth pass).
#: Measured before RHAT_SIZED, which now sizes every round once the work budget is spent.
GROWTH_STEP = 2.0


def growth_factor(stats: np.ndarray, target_mcse: float, draws: int, rhat_only: bool) -> float:
    """How much longer an adaptive run that is not done should get: GROWTH_STEP or 2.

    ``stats`` (edges, 3): R-hat, ESS and MCSE of the off-diagonal edges; ``draws``
    kept over all chains.  R-hat - 1 falls about as 1 / length and the MCSE as
    1 / sqrt(length) (docs/benchmarks.md, fourth pass), so 1.5x the run is predicted
    to be enough when every R-hat is at most 1 + 1.5 (RHAT_THRESHOLD - 1) and (unless
    ``rhat_only``, once the work budget is spent) every edge that misses the MCSE
    target, with an ESS below half the draws, misses it by at most sqrt(1.5).
    Always 2 while GROWTH_STEP is 2 (the default).

    >>> monkeypatch = getfixture("monkeypatch")
    >>> monkeypatch.setattr("prsr.inference._mcmc_summaries.GROWTH_STEP", 1.5)
    >>> stats = np.array([[1.012, 900.0, 0.004], [1.003, 2000.0, 0.001]])
    >>> growth_factor(stats, 0.005, 4000, False)
    1.5
    >>> growth_factor(stats * [1, 1, 2], 0.005, 4000, False)  # MCSE 0.008: twice
    2.0
    >>> growth_factor(stats * [1, 1, 2], 0.005, 4000, True)  # the budget is spent: R-hat only
    1.5
    """
    if GROWTH_STEP >= 2.0 or np.any(stats[:, 0] > 1.0 + GROWTH_STEP * (RHAT_THRESHOLD - 1.0)):
        return 2.0
    if not rhat_only:
        short = (stats[:, 2] > target_mcse) & (stats[:, 1] < 0.5 * draws)
        if np.any(stats[short, 2] > np.sqrt(GROWTH_STEP) * target_mcse):
            return 2.0
    return GROWTH_STEP


def reads_ess(rhat_ok: bool, rhat_only: bool) -> bool:
    """Whether the end of an adaptive round reads the edges' ESS and MCSE: only within
    the work budget (not ``rhat_only``), when R-hat passed (the MCSE target decides) or
    when :func:`growth_factor` may choose GROWTH_STEP < 2 from them."""
    return not rhat_only and (rhat_ok or GROWTH_STEP < 2.0)


def next_round(filled, num_samples, thin, sweeps, num_warmup, max_sweeps, factor):
    """The next round of an adaptive run: (draws to add, index of the first, thin), or None
    when it would pass ``max_sweeps``.

    With all ``num_samples`` draws held, every other draw is kept and the run goes on at
    twice the thinning, to twice its length (``factor`` 2) or 1.5x (3/4 of the draws
    held); from there the next round completes the draws, to twice the last full run.

    >>> next_round(8, 8, 1, 108, 100, 10**6, 2.0), next_round(8, 8, 1, 108, 100, 10**6, 1.5)
    ((4, 4, 2), (2, 4, 2))
    >>> next_round(6, 8, 2, 112, 100, 10**6, 2.0), next_round(8, 8, 1, 108, 100, 115, 2.0)
    ((2, 6, 2), None)
    """
    if filled < num_samples:
        add = num_samples - filled
        return None if sweeps + add * thin > max_sweeps else (add, filled, thin)
    half = num_samples // 2
    if factor < 2.0:
        add = max(1, (num_samples - half) // 2)
        over = sweeps + add * 2 * thin > max_sweeps
    else:  # as before the 1.5x step, bit for bit
        add = num_samples - half
        over = num_warmup + 2 * (sweeps - num_warmup) > max_sweeps
    return None if over else (add, half, 2 * thin)


#: Rounds sized to R-hat: once the work budget is spent R-hat alone decides, and a round
#: that fails it grows the run by the factor that (R-hat - 1) ~ length**-ROUND_DECAY
#: predicts for the worst edge, between ROUND_MIN and 2, instead of doubling it.  On the
#: hard 40-box P (R-hat - 1 fell 2.3-3.5x from 16,500 to 32,500 sweeps) decay 1.5 took
#: 0.75x the sweeps of doubling over 45 runs, the longest 26,564 against 32,500
#: (docs/benchmarks.md, "Rounds sized to R-hat").  False: doubling, bit for bit as before.
RHAT_SIZED = True
ROUND_DECAY = 1.5
ROUND_MIN = 1.25


def sized_factor(rhat: np.ndarray) -> float:
    """The growth of a run whose off-diagonal split R-hat ``rhat`` failed, budget spent.

    >>> round(sized_factor(np.array([1.004, 1.016])), 3), sized_factor(np.array([1.012]))
    (1.368, 1.25)
    >>> sized_factor(np.array([1.03]))  # at most twice
    2.0
    """
    excess = float(np.max(rhat)) - 1.0
    growth = (excess / (RHAT_THRESHOLD - 1.0)) ** (1.0 / ROUND_DECAY)
    return float(np.clip(growth, ROUND_MIN, 2.0))


def sized_round(filled, num_samples, thin, sweeps, max_sweeps, factor):
    """:func:`next_round` for a run grown by ``factor`` (at most 2) of its length: more
    draws at the same thinning while they fit, else every other draw kept and the rest
    at twice the thinning; an even number of draws held, so that a later halving keeps
    them evenly spaced.  A round that would pass ``max_sweeps`` is cut to the sweeps
    left if they hold at least half of it (the last round: the user's budget used up
    before the run gives up), else there is none.

    >>> sized_round(8, 8, 1, 108, 10**6, 1.5), sized_round(4, 8, 2, 108, 10**6, 1.5)
    ((2, 4, 2), (2, 4, 2))
    >>> sized_round(6, 8, 2, 112, 10**6, 1.3), sized_round(6, 8, 2, 112, 10**6, 1.6)
    ((2, 6, 2), (3, 3, 4))
    >>> sized_round(6, 8, 2, 112, 115, 1.3)  # 2 draws planned, room for 1: cut
    (1, 6, 2)
    >>> sized_round(8, 8, 1, 108, 111, 1.6)  # 4 draws at thin 2 planned, room for 1: none

    """
    want = 2 * int(np.ceil(filled * factor / 2))
    if want <= num_samples:
        add, start_at = want - filled, filled
    else:
        thin, start_at = 2 * thin, filled // 2
        add = max(1, min(num_samples, 2 * int(np.ceil(filled * factor / 4))) - start_at)
    cut = min(add, (max_sweeps - sweeps) // thin)
    return (cut, start_at, thin) if cut > 0 and 2 * cut >= add else None


def plan_round(stats, target_mcse, filled, num_samples, num_chains, thin, sweeps, num_warmup,
               max_sweeps, rhat_only):  # fmt: skip
    """The next round of an adaptive run that is not done (:func:`next_round`): sized to
    R-hat (:func:`sized_factor`) where it alone decides, if RHAT_SIZED."""
    if RHAT_SIZED and rhat_only:
        factor = sized_factor(stats[:, 0])
        return sized_round(filled, num_samples, thin, sweeps, max_sweeps, factor)
    factor = growth_factor(stats, target_mcse, filled * num_chains, rhat_only)
    return next_round(filled, num_samples, thin, sweeps, num_warmup, max_sweeps, factor)


def _code_table(model: WorldModel) -> np.ndarray:
    """Value of each Rao-Blackwell code per edge: forced off 0, free p_on, forced on 1."""
    m = model.n * model.n
    return np.stack([np.zeros(m), model.p_on.ravel(), np.ones(m)], axis=1)


def _stats(codes: np.ndarray, table: np.ndarray, rhat_only: bool = False) -> np.ndarray:
    C, D, n, _ = codes.shape
    return summarize_codes(codes.reshape(C, D, n * n), table, rhat_only=rhat_only)


@dataclass
class _Run:
    model: WorldModel
    codes: np.ndarray  # (C, D, n, n) int8 Rao-Blackwell codes of the kept draws
    succ: np.ndarray  # (C, D, n) uint64 successor masks of the kept worlds
    counts: np.ndarray  # (C, NUM_COUNTERS)
    thin: int
    num_sweeps: int  # per chain, warm-up included
    rounds: int
    stats: np.ndarray | None  # (n * n, 3) rhat, ess, mcse of the last round
    seconds: float
    references: np.ndarray  # (R, n) successor masks of the mode check's reference worlds
    settled: bool = False  # stopped by ``settle``: the decision's margin is many MCSEs
    rungs: object = None  # the tempered rungs (prsr.inference._tempering.Rungs) or None


def _rb_marginals(codes: np.ndarray, p_on: np.ndarray) -> np.ndarray:
    """Average over chains and draws of each edge's conditional probability."""
    C, D = codes.shape[:2]
    free = (codes == 1).sum(axis=(0, 1))
    forced_on = (codes == 2).sum(axis=(0, 1))
    marginals = (free * p_on + forced_on) / (C * D)
    np.fill_diagonal(marginals, 0.0)
    return marginals


def run_diagnostics(run: _Run, num_warmup: int, kernel) -> dict:
    """The ``diagnostics`` of :func:`~prsr.sample_posterior` (before the cost summaries)."""
    n = run.model.n
    C, D = run.codes.shape[:2]
    rhat, ess, mcse = (run.stats[:, k].reshape(n, n) for k in range(3))
    off = ~np.eye(n, dtype=bool)
    return {
        "rhat": rhat,
        "ess": ess,
        "mcse": mcse,
        "max_rhat": float(rhat[off].max()) if n > 1 else 1.0,
        "min_ess": float(ess[off].min()) if n > 1 else float(C * D),
        "max_mcse": float(mcse[off].max()) if n > 1 else 0.0,
        "acceptance": _acceptance(run.counts),
        "num_chains": C,
        "num_samples": D,
        "num_warmup": int(num_warmup),
        "thin": run.thin,
        "num_sweeps": run.num_sweeps,
        "rounds": run.rounds,
        "kernel": kernel,
        "mode_check": _mode_check(run),
        "settled": run.settled,
        "seconds": run.seconds,
        "tempering": None if run.rungs is None else tuple(float(b) for b in run.rungs.betas),
        "swap_acceptance": () if run.rungs is None else run.rungs.swap_rates(),
    }


def _rate(num, den) -> float:
    return float(num) / float(den) if den else float("nan")


def _acceptance(counts: np.ndarray) -> dict:
    c = counts.sum(axis=0)
    return {
        "gibbs_flip": _rate(c[K.GIBBS_FLIP], c[K.GIBBS_FREE]),
        "merge": _rate(c[K.MERGE_ACCEPTED], c[K.MERGE_VALID]),
        "merge_twins": _rate(c[K.MERGE_VALID], c[K.MERGE_TRIED]),
        "split": _rate(c[K.SPLIT_ACCEPTED], c[K.SPLIT_TRIED]),
        "class_reinsert": _rate(c[K.CLASS_ACCEPTED], c[K.CLASS_TRIED]),
        "class_reinsert_moved": _rate(c[K.CLASS_MOVED], c[K.CLASS_TRIED]),
        "node_reinsert": _rate(c[K.NODE_ACCEPTED], c[K.NODE_TRIED]),
        "node_reinsert_moved": _rate(c[K.NODE_MOVED], c[K.NODE_TRIED]),
        "local_reinsert": _rate(c[K.LOCAL_ACCEPTED], c[K.LOCAL_TRIED]),
        "local_reinsert_moved": _rate(c[K.LOCAL_MOVED], c[K.LOCAL_TRIED]),
        "reverse": _rate(c[K.REVERSE_ACCEPTED], c[K.REVERSE_CHANGED]),
        "reverse_nontrivial": _rate(c[K.REVERSE_CHANGED], c[K.REVERSE_TRIED]),
    }


#: Worlds kept at least this many times estimate the visits per unit of weight ...
MODE_MIN_VISITS = 50


#: ... and the mode check flags a reference world expected at least this many times
#: among the kept draws ...
MODE_MIN_EXPECTED = 20.0


#: ... but seen at most 1 / MODE_DEFICIT as often.
MODE_DEFICIT = 20.0


def _mode_check(run: _Run) -> dict:
    """Compare the visits to each reference world (local modes found from box orders,
    the empty and the full world) with the visits their weight predicts; with tempering,
    do the same for every world the hot rungs held at a kept draw.

    Under the target a world of weight w is kept about N w / Z times; the worlds kept
    at least MODE_MIN_VISITS times estimate N / Z (their visits over their summed
    weight).  A reference world expected at least MODE_MIN_EXPECTED times and kept at
    most 1/MODE_DEFICIT of that carries mass the chains never reached: a mode they
    all missed, which R-hat cannot see when the chains agree.  A hot-rung world flagged
    so is posterior mass the flatter rungs found and the exchanges did not bring to the
    cold chain ("hot_missed"; "hot_expected" and "hot_observed" of the one expected most
    often).  Without well-visited worlds (large n, flat posteriors) the check does not
    apply.
    """
    model = run.model
    C, D, n = run.succ.shape
    none = {
        "applied": False,
        "expected": np.zeros(0),
        "observed": np.zeros(0, np.int64),
        "missed": 0,
        "hot_missed": 0,
        "hot_expected": float("nan"),
        "hot_observed": 0,
    }
    if C * D == 0:
        return none
    worlds, counts = np.unique(run.succ.reshape(C * D, n), axis=0, return_counts=True)
    well = counts >= MODE_MIN_VISITS
    if not well.any():
        return none
    lw = log_weight(model, worlds[well])
    top = lw.max()
    rate = counts[well].sum() / np.exp(lw - top).sum()  # visits per unit of weight e^top
    index = {w.tobytes(): k for k, w in enumerate(worlds)}
    refs = np.unique(run.references, axis=0)
    hot = np.zeros((0, n), np.uint64) if run.rungs is None else run.rungs.hot[:, :, :D]
    hot = np.unique(hot.reshape(-1, n), axis=0)
    hot_lw = log_weight(model, hot)  # of these, the worlds expected MODE_MIN_EXPECTED times or more
    keep = hot_lw - top >= np.log(MODE_MIN_EXPECTED / rate)
    hot, hot_lw = hot[keep], hot_lw[keep]

    def visits(ref, lw):  # expected and observed visits of each reference world, and the flags
        with np.errstate(over="ignore"):
            expected = rate * np.exp(lw - top)
        observed = np.array([counts[index[r.tobytes()]] if r.tobytes() in index else 0
                             for r in ref], dtype=np.int64)  # fmt: skip
        return (
            expected,
            observed,
            (expected >= MODE_MIN_EXPECTED) & (observed * MODE_DEFICIT <= expected),
        )

    expected, observed, missed = visits(refs, log_weight(model, refs))
    hot_expected, hot_observed, hot_missed = visits(hot, hot_lw)
    worst = int(np.argmax(np.where(hot_missed, hot_expected, -np.inf))) if hot_missed.any() else -1
    return {
        "applied": True,
        "expected": expected,
        "observed": observed,
        "missed": int(missed.sum()),
        "hot_missed": int(hot_missed.sum()),
        "hot_expected": float(hot_expected[worst]) if worst >= 0 else float("nan"),
        "hot_observed": int(hot_observed[worst]) if worst >= 0 else 0,
    }


def _warn_if_unconverged(d: dict) -> None:
    max_rhat, rhat = d["max_rhat"], d["rhat"]
    advice = (
        f"Increase num_samples (now {d['num_samples']}) and num_warmup (now {d['num_warmup']}), "
        f"or max_sweeps (this run: {d['num_sweeps']} sweeps per chain)"
    )
    if np.isnan(max_rhat):
        warnings.warn(
            f"cannot assess convergence with num_samples={d['num_samples']} draws per chain "
            f"(split R-hat needs at least 4). {advice}.",
            ConvergenceWarning,
            stacklevel=3,
        )
    elif max_rhat > RHAT_THRESHOLD:
        masked = np.where(np.isnan(rhat), -np.inf, rhat)
        i, j = (int(v) for v in np.unravel_index(np.argmax(masked), rhat.shape))
        few = few_draws_message(max_rhat, d["num_samples"], d["num_chains"], rhat.shape[0],
                                RHAT_THRESHOLD)  # fmt: skip
        if few:
            warnings.warn(f"{few} (worst: SUPP({i}, {j})).", ConvergenceWarning, stacklevel=3)
            return _warn_rungs_and_modes(d, advice)
        warnings.warn(
            f"the sampler has not converged: split R-hat of SUPP({i}, {j}) is {max_rhat:.4g} > "
            f"{RHAT_THRESHOLD} ({int((rhat > RHAT_THRESHOLD).sum())} edges above). {advice}, "
            f"e.g. 4x; check that kernel='full' (got {d['kernel']!r}).",
            ConvergenceWarning,
            stacklevel=3,
        )
    _warn_rungs_and_modes(d, advice)


def _warn_rungs_and_modes(d: dict, advice: str) -> None:
    swaps = d.get("swap_acceptance") or ()
    stuck = [k for k, rate in enumerate(swaps) if rate == 0.0]
    if stuck:
        k = stuck[0]
        warnings.warn(
            f"the tempered rungs never exchanged: no swap between beta {d['tempering'][k]:.3g} "
            f"and {d['tempering'][k + 1]:.3g} was accepted, so what the flatter rungs see never "
            "reaches the cold chain and cannot be told apart from a mode it missed. Use rungs "
            "closer together (more of them, or tempering='auto'), or tempering=None.",
            ConvergenceWarning,
            stacklevel=3,
        )
    check = d["mode_check"]
    if check["hot_missed"]:
        warnings.warn(
            f"the tempered rungs found mass the cold chain missed: {check['hot_missed']} "
            f"world(s) held by a flatter rung should have appeared about "
            f"{check['hot_expected']:.3g} times among the kept draws (judging by the most "
            f"visited world) but appeared {check['hot_observed']} times, so the exchanges have "
            f"not carried them down. Run longer ({advice.lower()}), use rungs closer together, "
            "or exact inference (n <= 8).",
            ConvergenceWarning,
            stacklevel=3,
        )
    if check["missed"]:
        k = int(np.argmax(np.where(check["observed"] * MODE_DEFICIT <= check["expected"],
                                   check["expected"], -np.inf)))  # fmt: skip
        warnings.warn(
            f"the sampler missed a mode: {check['missed']} local mode(s) found from box orders "
            f"should have appeared about {check['expected'][k]:.3g} times among the kept draws "
            f"(judging by the most visited world) but appeared {int(check['observed'][k])} "
            f"times; the chains agree with each other but not with the posterior. Raise "
            f"num_chains (now {d['num_chains']}) and num_warmup, or use exact inference "
            "(n <= 8).",
            ConvergenceWarning,
            stacklevel=3,
        )
