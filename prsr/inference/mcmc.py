r"""Constrained MCMC over consistent worlds, and a rejection-sampling baseline.

The target is the model of :mod:`prsr.model` (the paper's Eq. 8-10): independent
Bernoulli priors ``P[i, j]`` on the support variables, restricted to transitive
worlds (preorders).  Exact enumeration stops near n = 8; a container holds 30-40
boxes, so :func:`sample_posterior` estimates the marginals by Markov chain Monte
Carlo instead.  One sweep of the default kernel is

1. an exact single-edge Gibbs update of every ordered pair (i, j): S_ij is
   redrawn from Bernoulli(P[i, j]) when both values keep the world transitive,
   and left alone (forced) otherwise;
2. one Metropolis *module reversal*, which transposes every relation inside
   the smallest module of a random pair (the whole world, often: W -> W^T), so
   that modes many edges apart, such as the two of a frustrated posterior, are
   one step apart;
3. ``ceil(n / 4)`` rounds of Metropolis-Hastings *twin split/merge* proposals,
   which merge two classes of mutually supporting objects that relate
   identically to all other objects, or split a class in two, and of
   reinsertions of a class or of one object.

Single-edge updates alone cannot create or dissolve a class of three or more
mutually supporting objects, so that chain is not irreducible and its marginals
are biased (``kernel="single-edge"`` keeps it as an ablation).  The split/merge
move restores irreducibility; ``docs/sampler.md`` gives the proposal
probabilities, the detailed-balance argument and the proof.

Marginals are Rao-Blackwellised: every kept draw contributes, for each edge,
its exact conditional probability given the rest of the world (P[i, j] if both
values are legal, else the forced 0 or 1).

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014.
.. [2] A. Vehtari et al., "Rank-normalization, folding, and localization: An
   improved R-hat for assessing convergence of MCMC", Bayesian Analysis, 2021.
"""

from __future__ import annotations

import time

import numpy as np
from tqdm.auto import tqdm

from .._validation import check_flag, check_positive_int, check_random_state
from . import _mcmc_kernels as K
from ._compile_ahead import compile_ahead
from ._cost_draws import sampled_cost_summaries
from ._mcmc_options import (  # noqa: F401 - the options' old home
    DEFAULT_NUM_CHAINS,
    DEFAULT_NUM_SAMPLES,
    DEFAULT_NUM_SAMPLES_SMALL,
    DEFAULT_NUM_WARMUP,
    DEFAULT_TARGET_MCSE,
    INITS,
    KERNELS,
    SMALL_N,
    _check_target_mcse,
    _move_set,
    check_sweeps,
    work_budget,
)
from ._mcmc_summaries import (  # noqa: F401
    MODE_DEFICIT,
    RHAT_THRESHOLD,
    _acceptance,
    _code_table,
    _mode_check,
    _rb_marginals,
    _Run,
    _stats,
    _warn_if_unconverged,
    plan_round,
    reads_ess,
    run_diagnostics,
)
from ._settle import check_settle, is_settled
from ._starts import check_draws, initial_worlds, spread_starts, world_model_of  # noqa: F401
from ._stopping import adaptive_done
from ._tempering import Rungs, switch_on, tempering_plan
from ._threads import run_threads
from .posterior import Posterior
from .rejection import rejection_posterior

__all__ = ["rejection_posterior", "sample_posterior", "sample_worlds", "work_budget"]


#: Largest number of objects the bitset kernels hold (one uint64 word per object).
MAX_N = K.MAX_N


# fmt: off
def _run(P, *, num_samples, num_warmup, num_chains, thin, target_mcse, max_sweeps,
         random_state, init, kernel, progress, diagnose=True, moves=None,
         settle=None, tempering=None) -> _Run:
    # fmt: on
    model = world_model_of(P)
    if num_samples is None:
        num_samples = DEFAULT_NUM_SAMPLES_SMALL if model.n <= SMALL_N else DEFAULT_NUM_SAMPLES
    num_warmup = check_positive_int(num_warmup, "num_warmup", 0)
    num_samples, num_chains = check_draws(num_samples, num_chains, model.n)
    adaptive = thin is None
    thin = 1 if adaptive else check_positive_int(thin, "thin", 1)
    check_sweeps(num_warmup, num_samples, thin)
    target_mcse = _check_target_mcse(target_mcse)
    move_set = _move_set(kernel, model.P)
    settle = check_settle(settle)
    ladder, auto = tempering_plan(tempering)
    rng = check_random_state(random_state)
    start, n = time.perf_counter(), model.n
    budget = work_budget(n)
    if max_sweeps is None:
        max_sweeps = 10 * max(budget, num_warmup + 2 * num_samples)
    else:
        max_sweeps = check_positive_int(max_sweeps, "max_sweeps", 1)
    compile_ahead(move_set)  # on a cold numba cache, half the kernels on a second core
    worlds, references = initial_worlds(init, model, num_chains, rng)
    succ, pred = (np.zeros((num_chains, n), dtype=np.uint64) for _ in range(2))
    for c in range(num_chains):
        succ[c], pred[c] = K.masks_from_world(worlds[c])
    states = rng.integers(0, 2**64, size=(num_chains, 4), dtype=np.uint64, endpoint=False)
    states[:, 0] |= np.uint64(1)  # xoshiro's state must not be all zero
    counts = np.zeros((num_chains, K.NUM_COUNTERS), dtype=np.int64)
    codes = np.zeros((num_chains, num_samples, n, n), dtype=np.int8)
    kept = np.zeros((num_chains, num_samples, n), dtype=np.uint64)
    moves = -(-n // 4) if moves is None else moves
    rungs = None if ladder is None or auto else Rungs(model, ladder, succ, pred, kept)
    table, picks = _code_table(model), (K.pick_weights(model.P), K.near_masks(model.P))
    bar = None
    if check_flag(progress, "progress"):
        bar = tqdm(desc="mcmc sweeps per chain", unit="sweep")

    def advance(sweeps, every, record, offset):
        # Blocks of at most ~0.1 s keep the progress bar alive.
        step = (
            max(every, (200_000 // max(n * n, 1)) // every * every) if bar is not None else sweeps
        )
        done = 0
        while done < sweeps:
            todo = min(step, sweeps - done)
            first = offset + done // every

            def chain(c, todo=todo, first=first):
                # private copies of the hot rows: shared ones false-share cache lines
                own = [a[c].copy() for a in (succ, pred, states, counts)]
                out = (codes[c], kept[c]) if record else (codes[c, :0], kept[c, :0])
                fac = K.lookahead_scratch(move_set, n)
                args = (todo, every, moves, move_set, reverse_p, record, first, *out, fac, *picks)
                if rungs is None:
                    K.advance_chain(own[0], own[1], model.p_on, model.p_off, model.log_odds,
                                    own[2], own[3], *args)  # fmt: skip
                else:
                    rungs.advance(c, *own, *args)
                succ[c], pred[c], states[c], counts[c] = own

            run_threads(chain, range(num_chains))
            if rungs is not None:
                rungs.phase += todo
            done += todo
            if bar is not None:
                bar.update(todo)

    reverse_p = 1.0
    advance(num_warmup, 1, False, 0)
    reverse_p = K.reverse_probability(counts)  # adapted on the warm-up only
    advance(num_samples * thin, thin, True, 0)
    sweeps, rounds = num_warmup + num_samples * thin, 1
    off = ~np.eye(n, dtype=bool).ravel()

    def finished(stats, draws):
        spent = sweeps >= num_warmup + budget
        return adaptive_done(stats[off], draws, num_chains, target_mcse, spent, RHAT_THRESHOLD,
                             held_all=draws == num_samples)  # fmt: skip

    stats, full, settled = None, False, False
    filled = num_samples  # draws held per chain: num_samples, or fewer after a shorter round
    while adaptive and num_samples >= 4:
        # R-hat alone (cheap) decides while it fails, once the budget is spent and when a
        # settled decision ends the run: ESS and MCSE only when read, and at the end.
        held = codes[:, :filled]
        partial = sweeps >= num_warmup + budget
        stats = _stats(held, table, rhat_only=True)
        rhat_ok = bool(np.all(stats[off, 0] <= RHAT_THRESHOLD))
        full = reads_ess(rhat_ok, partial)
        if settle is not None and full and rhat_ok and is_settled(held, model.p_on, settle):
            full, settled = False, True
            break
        if full:
            stats = _stats(held, table)
        if finished(stats, filled):
            break
        plan = plan_round(stats[off], target_mcse, filled, num_samples, num_chains, thin,
                          sweeps, num_warmup, max_sweeps, partial)  # fmt: skip
        if plan is None:
            break
        if auto and rungs is None and switch_on(model, stats[off, 0],
                                                sweeps + num_samples * thin <= max_sweeps):
            rungs, plan = Rungs(model, ladder, succ, pred, kept, True), (num_samples, 0, thin)
        add, start_at, thin = plan
        if start_at < filled:  # keep every other draw, continue at twice the thinning
            codes[:, :start_at] = codes[:, 1::2][:, :start_at]
            kept[:, :start_at] = kept[:, 1::2][:, :start_at]
        advance(add * thin, thin, True, start_at)
        sweeps += add * thin
        filled = start_at + add
        rounds += 1
        stats = None
    if filled < num_samples:
        codes, kept = codes[:, :filled].copy(), kept[:, :filled].copy()
    if (diagnose or adaptive) and (stats is None or not full):
        stats = _stats(codes, table)
    if bar is not None:
        bar.close()
    return _Run(model, codes, kept, counts, thin, sweeps, rounds, stats,
                time.perf_counter() - start, references, settled, rungs)  # fmt: skip


def sample_posterior(
    P,
    *,
    num_samples: int | None = None,
    num_warmup: int = DEFAULT_NUM_WARMUP,
    num_chains: int = DEFAULT_NUM_CHAINS,
    thin: int | None = None,
    target_mcse: float = DEFAULT_TARGET_MCSE,
    max_sweeps: int | None = None,
    random_state=None,
    init="spread",
    kernel: str = "full",
    progress: bool = False,
    settle: float | None = None,
    tempering=None,
) -> Posterior:
    r"""Posterior support marginals by constrained MCMC over consistent worlds.

    The target is the paper's posterior over consistent worlds (Eq. 8-10),
    scored through :func:`prsr.model.edge_log_factors`; see
    ``docs/sampler.md`` for the moves and why the chain is correct.

    Parameters
    ----------
    P : array_like of shape (n, n) or WorldModel
        ``P[i, j]`` = prior probability that object i supports object j
        (SUPP(i, j)); diagonal ignored; 0/1 entries are hard evidence.  n <= 64.
        A :class:`~prsr.inference.model.WorldModel` is used as it is.
    num_samples : int or None, default None
        Draws kept per chain; None means 8000 for n <= 10 and 4000 beyond.
        With 4 chains an MCSE of 0.005 on a marginal near 1/2 needs about
        2500 nearly independent draws per chain.
    num_warmup : int, default 500
        Sweeps discarded per chain before the first kept draw.
    num_chains : int, default 4
        Independent chains, run in parallel threads.
    thin : int or None, default None
        Sweeps between kept draws.  None runs adaptively: start with thin = 1
        and, while the run is not done, double its length (keep every other
        draw, continue at twice the thinning).  It is done when every edge has
        split R-hat <= 1.01 and either MCSE <= ``target_mcse``, or the ESS of
        the edges above it is already half the number of kept draws (more
        thinning cannot help), or the work budget (:func:`work_budget`, about
        5e6 single-edge updates per chain) is spent; it also stops before
        exceeding ``max_sweeps``.  An int runs
        exactly ``num_warmup + num_samples * thin`` sweeps.
    target_mcse : float, default 0.005
        Monte Carlo standard error wanted on every marginal (adaptive runs).
    max_sweeps : int or None
        Most sweeps per chain of an adaptive run (its last round is cut to fit); default
        10x the larger of the work budget and the warm-up plus two rounds of draws.
    random_state : None, int or numpy.random.Generator
        Seed: the same seed gives the same result, whatever the thread count.
    init : {"spread", "empty", "full", "random"} or array of shape (n, n) or (num_chains, n, n)
        Starting worlds.  ``"spread"``: pairs of chains start from a box order and
        its reverse (the score order, then random orders), each in a local mode
        whose edges all point forward in its order, so the two starts of a pair
        share no edge and disagreement shows in R-hat.  ``"empty"``: the
        empty relation, ``"full"``: a single class (everything supports
        everything), ``"random"``: random consistent worlds.  Hard evidence is always
        respected: "empty" is the closure of the certain edges, "full" the
        largest world the impossible edges allow.  Arrays must be consistent
        worlds compatible with the hard evidence.
    kernel : {"full", "single-edge"}, default "full"
        ``"full"``: every move of docs/sampler.md.  ``"single-edge"`` keeps
        only the single-edge Gibbs updates: that chain is not irreducible and
        is biased whenever classes of three or more mutually supporting
        objects matter (an ablation).
    progress : bool, default False
        Show a tqdm progress bar.
    settle : float or None, default None
        Adaptive runs only: also stop at the end of a round when every edge has
        split R-hat <= 1.01 and the runner-up's expected cost exceeds the best
        object's by at least ``settle`` MCSEs of their per-draw difference (ESS
        >= 400), however large the MCSE of other edges: the decision is taken,
        the marginals may be coarser than ``target_mcse`` (docs/sampler.md).
    tempering : None, int or sequence of float, default None
        Parallel tempering (docs/sampler.md): every chain carries a ladder of rungs
        that target the posterior with its log-odds scaled by beta (hard evidence
        stays hard) and exchange worlds after every sweep; only the rung beta = 1 is
        kept.  None: no tempering (the chains of before, bit for bit); an int R: R
        rungs, beta geometric from 1 down to 0.5; a sequence: the betas, strictly
        decreasing from 1; ``"auto"``: an adaptive run whose first round leaves some
        R-hat above 1.02 discards it, goes on tempered (docs/sampler.md).  A rung costs a sweep.

    Returns
    -------
    Posterior
        ``method="mcmc"``, ``num_worlds`` = kept draws over all chains, and
        ``diagnostics`` with ``"rhat"``, ``"ess"``, ``"mcse"`` (n, n) (split
        rank-normalised R-hat, bulk ESS and Monte Carlo standard error of each
        Rao-Blackwellised marginal; the diagonal counts as a constant),
        ``"max_rhat"``, ``"min_ess"``, ``"max_mcse"``, ``"acceptance"`` (rates
        of each move), ``"num_chains"``, ``"num_samples"``, ``"num_warmup"``,
        ``"thin"``, ``"num_sweeps"`` (per chain), ``"rounds"``, ``"kernel"``,
        ``"mode_check"`` (expected and observed visits of the reference worlds,
        see Warns), ``"settled"`` (stopped by ``settle``), ``"seconds"``,
        ``"tempering"`` (the betas, or None) and ``"swap_acceptance"`` (accepted
        exchanges of each adjacent pair of rungs, over all chains);
        ``prob_best``, ``prob_zero_cost``, ``expected_cost_mcse`` and
        ``margin_mcse`` from the kept draws (their
        MCSEs in ``"prob_best_mcse"``, ``"prob_zero_cost_mcse"``).

    Warns
    -----
    ConvergenceWarning
        When the split R-hat of some edge exceeds 1.01, saying what to increase;
        when adjacent tempered rungs never exchange; and when a reference world
        (a local mode found from a box order, the empty or the full world, or a
        world a hot rung held) should have been kept at least 20 times, by the
        visits of the well-visited worlds, but was kept at most a twentieth of
        that: a mode every chain missed, which R-hat cannot see (docs/sampler.md).

    References
    ----------
    .. [1] Mojtahedzadeh et al., ICRA 2014, Eq. 8-10 and 13.
    .. [2] Vehtari et al., Bayesian Analysis 2021 (R-hat, ESS).

    Examples
    --------
    Two objects: every world is consistent, so the marginals are the priors.

    >>> post = sample_posterior([[0, 0.8], [0.3, 0]], random_state=0)
    >>> post.marginals.round(2)
    array([[0. , 0.8],
           [0.3, 0. ]])
    """
    run = _run(P, num_samples=num_samples, num_warmup=num_warmup, num_chains=num_chains,
               thin=thin, target_mcse=target_mcse, max_sweeps=max_sweeps,
               random_state=random_state, init=init, kernel=kernel, progress=progress,
               settle=settle, tempering=tempering)  # fmt: skip
    C, D = run.codes.shape[:2]
    marginals = _rb_marginals(run.codes, run.model.p_on)
    diagnostics = run_diagnostics(run, num_warmup, kernel)
    _warn_if_unconverged(diagnostics)
    costs = sampled_cost_summaries(run.codes, run.succ, run.model.p_on, marginals.sum(axis=1))
    diagnostics.update(costs.pop("diagnostics"))
    return Posterior(marginals, method="mcmc", num_worlds=C * D, diagnostics=diagnostics, **costs)


def sample_worlds(
    P,
    *,
    num_samples: int | None = None,
    num_warmup: int = DEFAULT_NUM_WARMUP,
    num_chains: int = DEFAULT_NUM_CHAINS,
    thin: int | None = 1,
    target_mcse: float = DEFAULT_TARGET_MCSE,
    max_sweeps: int | None = None,
    random_state=None,
    init="spread",
    kernel: str = "full",
    progress: bool = False,
    tempering=None,
) -> np.ndarray:
    """The worlds kept by the chains of :func:`sample_posterior` (same arguments).

    Unlike :func:`sample_posterior`, ``thin`` defaults to 1 (a fixed-length
    run); pass ``thin=None`` for the adaptive run, whose final draws these are.

    Returns
    -------
    ndarray of shape (num_chains, num_samples, n, n), bool
        ``worlds[c, d, i, j]`` = i supports j in kept draw d of chain c.

    >>> w = sample_worlds([[0, 0.9, 0.9], [0.9, 0, 0.9], [0.9, 0.9, 0]], num_samples=5,
    ...                   random_state=1)
    >>> w.shape
    (4, 5, 3, 3)
    """
    run = _run(P, num_samples=num_samples, num_warmup=num_warmup, num_chains=num_chains,
               thin=thin, target_mcse=target_mcse, max_sweeps=max_sweeps,
               random_state=random_state, init=init, kernel=kernel, progress=progress,
               diagnose=False, tempering=tempering)  # fmt: skip
    C, D, n = run.succ.shape
    return K.worlds_from_masks(run.succ.reshape(C * D, n), n).reshape(C, D, n, n)
