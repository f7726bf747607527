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
import warnings
from dataclasses import dataclass

import numpy as np

from .._validation import check_positive_int, check_probability_matrix, check_random_state
from ..exceptions import ConvergenceWarning, InvalidInputError, TooLargeError
from . import _mcmc_kernels as K
from ._cost_draws import sampled_cost_summaries
from ._threads import run_threads
from .diagnostics import summarize_codes
from .model import check_hard_evidence, edge_log_factors, is_consistent, transitive_closure
from .posterior import Posterior

__all__ = ["rejection_posterior", "sample_posterior", "sample_worlds", "work_budget"]

#: Largest number of objects the bitset kernels hold (one uint64 word per object).
MAX_N = K.MAX_N
#: R-hat above this on any edge triggers a :class:`~prsr.exceptions.ConvergenceWarning`.
RHAT_THRESHOLD = 1.01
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
}


def _move_set(kernel) -> int:
    """Public kernel name, or (for the tests of single moves) 'gibbs+class' and the like."""
    if isinstance(kernel, str):
        if kernel in KERNELS:
            return KERNELS[kernel]
        parts = kernel.split("+")
        if all(p in _MOVE_NAMES for p in parts):
            return sum({_MOVE_NAMES[p] for p in parts})
    raise InvalidInputError(f"kernel must be one of {tuple(KERNELS)}; got {kernel!r}.")


#: Draws kept per chain by default: more for small problems, where sweeps are cheap and
#: the marginals are checked to 0.02, fewer for whole containers, where time counts.
DEFAULT_NUM_SAMPLES_SMALL = 8000
DEFAULT_NUM_SAMPLES = 4000
SMALL_N = 10
DEFAULT_NUM_WARMUP = 500
DEFAULT_NUM_CHAINS = 4
DEFAULT_TARGET_MCSE = 0.005
_BUDGET_EDGE_UPDATES = 5_000_000


@dataclass(frozen=True)
class _Model:
    """The shared model definition in the form the kernels use."""

    P: np.ndarray
    log_odds: np.ndarray  # log_on - log_off of prsr.model.edge_log_factors, +-inf if hard
    p_on: np.ndarray  # normalised edge factors: the conditional probability of an edge
    p_off: np.ndarray  # whose both values are legal, and its complement
    certain: np.ndarray  # P == 1 off the diagonal
    impossible: np.ndarray  # P == 0 off the diagonal

    @property
    def n(self) -> int:
        return self.P.shape[0]


def _model(P) -> _Model:
    P = check_probability_matrix(P)
    n = P.shape[0]
    if n > MAX_N:
        raise TooLargeError(
            f"the sampler's bit-set kernels hold at most {MAX_N} objects; got P of shape "
            f"{P.shape}. Split the scene into independent groups of at most {MAX_N} objects."
        )
    check_hard_evidence(P)
    log_on, log_off = edge_log_factors(P)
    with np.errstate(invalid="ignore"):
        log_odds = log_on - log_off
    np.fill_diagonal(log_odds, 0.0)
    with np.errstate(over="ignore"):
        p_on = 1.0 / (1.0 + np.exp(-log_odds))
        p_off = 1.0 / (1.0 + np.exp(log_odds))
    off = ~np.eye(n, dtype=bool)
    return _Model(P, log_odds, p_on, p_off, (P == 1.0) & off, (P == 0.0) & off)


def _greedy_world(model: _Model, pairs: np.ndarray, take: np.ndarray) -> np.ndarray:
    """Close the certain edges, then add each chosen pair with its closure unless that
    closure contains an impossible edge.  Always consistent and compatible with P."""
    n = model.n
    R = transitive_closure(model.certain)
    np.fill_diagonal(R, True)  # reflexive form: adding i -> j adds down(i) x up(j)
    for (i, j), t in zip(pairs, take):
        if not t or R[i, j]:
            continue
        new = np.outer(R[:, i], R[j, :])
        if not (new & model.impossible).any():
            R |= new
    np.fill_diagonal(R, False)
    if n and not is_consistent(R):  # pragma: no cover - guards the construction itself
        raise RuntimeError("internal error: greedy initial world is not transitive")
    return R


def _all_pairs(n: int) -> np.ndarray:
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    return np.stack([i, j], axis=1)


def _finite_log_odds(model: _Model) -> np.ndarray:
    """Log-odds with the hard edges at 0: every world of the support has the same hard
    edges, so a world's log-weight is, up to one constant, the sum over its edges."""
    return np.where(np.isfinite(model.log_odds), model.log_odds, 0.0)


def log_weight(model: _Model, succ: np.ndarray) -> np.ndarray:
    """Unnormalised log-posterior of worlds given as (..., n) successor masks, up to a constant."""
    n = model.n
    bits = (succ[..., None] >> np.arange(n, dtype=np.uint64)) & np.uint64(1)
    return np.einsum("...ij,ij->...", bits.astype(np.float64), _finite_log_odds(model))


def _order_mode(model: _Model, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local modes reached from a box order, as successor masks.

    The greedy world whose new edges point forward in ``order``
    (:func:`prsr._mcmc_kernels.order_world`), climbed by single-edge flips that
    keep every new edge forward (the start), and then by any flip (a local mode).
    """
    n = model.n
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(n)
    lo = model.log_odds
    i, j = np.nonzero((pos[:, None] < pos[None, :]) & (lo > 0) & ~model.certain)
    best = np.argsort(-lo[i, j], kind="stable")
    succ, pred = K.masks_from_world(transitive_closure(model.certain))
    K.order_world(succ, pred, lo, n, pos, i[best], j[best])
    K.climb(succ, pred, lo, n, pos, True)
    start = succ.copy()
    K.climb(succ, pred, lo, n, pos, False)
    return start, succ


def _score_order(model: _Model) -> np.ndarray:
    """Boxes by how much more they are expected to support than to be supported (bottom first)."""
    lo = _finite_log_odds(model)
    return np.argsort(-(lo.sum(axis=1) - lo.sum(axis=0)), kind="stable")


#: Local modes from this many box orders (each with its reverse) serve as reference
#: worlds of the mode check, besides the chains' own starts.
NUM_REFERENCE_ORDERS = 4


def _spread_starts(model: _Model, num_chains: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """Successor masks of the chains' starts and of the reference modes, (C, n) and (R, n).

    Chains come in pairs started from an order and its reverse: the score order
    first, then random orders.  Outside the closure of the certain edges, every
    edge of the start of an order points forward in it, so the two starts of a
    pair share none of those edges (docs/sampler.md).  The references are the
    starts, the local modes climbed from them without that restriction, the
    empty and the full world (as in ``init="empty"`` and ``"full"``).
    """
    n = model.n
    orders = [_score_order(model)]
    pairs = max(-(-num_chains // 2), NUM_REFERENCE_ORDERS)
    orders += [rng.permutation(n) for _ in range(pairs - 1)]
    starts, modes = [], []
    for order in orders:
        for o in (order, order[::-1]):
            start, mode = _order_mode(model, np.ascontiguousarray(o))
            starts.append(start)
            modes.append(mode)
    starts = np.stack(starts)[:num_chains]
    extremes = [transitive_closure(model.certain), _greedy_world(model, _all_pairs(n),
                np.ones(n * (n - 1), dtype=bool))]  # fmt: skip
    return starts, np.concatenate([starts, np.stack(modes), _masks(np.stack(extremes))])


def _initial_worlds(init, model: _Model, num_chains: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """The chains' starting worlds (C, n, n) and the reference worlds of the mode check."""
    n = model.n
    pairs = _all_pairs(n)
    empty = transitive_closure(model.certain)
    if isinstance(init, str) and init == "spread":
        starts, refs = _spread_starts(model, num_chains, rng)
        return K.worlds_from_masks(starts, n), refs
    if isinstance(init, str):
        if init not in INITS:
            raise InvalidInputError(
                f"init must be one of {INITS} or an array of worlds; got {init!r}."
            )
        full = _greedy_world(model, pairs, np.ones(len(pairs), dtype=bool))

        def random_world():
            density = rng.uniform()
            order = rng.permutation(len(pairs))
            return _greedy_world(model, pairs[order], rng.uniform(size=len(pairs)) < density)

        worlds = []
        for _ in range(num_chains):
            if init == "empty":
                worlds.append(empty)
            elif init == "full":
                worlds.append(full)
            else:
                worlds.append(random_world())
        worlds = np.stack(worlds) if worlds else np.zeros((0, n, n), dtype=bool)
        return worlds, _references(model, worlds, rng)
    W = np.asarray(init)
    if W.dtype == object or not (np.issubdtype(W.dtype, np.number) or W.dtype == bool):
        raise InvalidInputError(
            f"init must be one of {INITS} or a boolean array of worlds; got dtype {W.dtype}."
        )
    if W.shape == (n, n):
        W = np.broadcast_to(W, (num_chains, n, n))
    if W.shape != (num_chains, n, n):
        raise InvalidInputError(
            f"init as an array must have shape (n, n) = ({n}, {n}) or (num_chains, n, n) = "
            f"({num_chains}, {n}, {n}); got {W.shape}."
        )
    if not np.all((W == 0) | (W == 1)):
        raise InvalidInputError("init worlds must hold only 0/1 (False/True) entries.")
    W = W.astype(bool).copy()
    for c in range(num_chains):
        np.fill_diagonal(W[c], False)
        if not is_consistent(W[c]):
            raise InvalidInputError(
                f"init world {c} is not transitive (not a consistent world); pass "
                "prsr.transitive_closure(world) or init='spread'."
            )
        bad = (W[c] & model.impossible) | (~W[c] & model.certain)
        if bad.any():
            i, j = (int(v) for v in np.argwhere(bad)[0])
            raise InvalidInputError(
                f"init world {c} contradicts the hard evidence: it has SUPP({i}, {j}) = "
                f"{bool(W[c][i, j])} but P[{i}, {j}] = {model.P[i, j]}."
            )
    return W, _references(model, W, rng)


def _references(model: _Model, worlds: np.ndarray, rng) -> np.ndarray:
    """The chains' starts and the local modes of the spread starts: the mode check's worlds."""
    return np.concatenate([_masks(worlds), _spread_starts(model, 0, rng)[1]])


def _masks(worlds: np.ndarray) -> np.ndarray:
    n = worlds.shape[-1]
    out = np.zeros((len(worlds), n), dtype=np.uint64)
    for c, W in enumerate(worlds):
        out[c] = K.masks_from_world(np.ascontiguousarray(W))[0]
    return out


@dataclass
class _Run:
    model: _Model
    codes: np.ndarray  # (C, D, n, n) int8 Rao-Blackwell codes of the kept draws
    succ: np.ndarray  # (C, D, n) uint64 successor masks of the kept worlds
    counts: np.ndarray  # (C, NUM_COUNTERS)
    thin: int
    num_sweeps: int  # per chain, warm-up included
    rounds: int
    stats: np.ndarray | None  # (n * n, 3) rhat, ess, mcse of the last round
    seconds: float
    references: np.ndarray  # (R, n) successor masks of the mode check's reference worlds


def work_budget(n: int) -> int:
    """Sweeps per chain after which an adaptive run stops once converged (about 5e6 edge updates).

    >>> work_budget(7), work_budget(40)
    (119048, 3206)
    """
    return int(np.ceil(_BUDGET_EDGE_UPDATES / max(n * (n - 1), 1)))


def _code_table(model: _Model) -> np.ndarray:
    """Value of each Rao-Blackwell code per edge: forced off 0, free p_on, forced on 1."""
    m = model.n * model.n
    return np.stack([np.zeros(m), model.p_on.ravel(), np.ones(m)], axis=1)


def _stats(codes: np.ndarray, table: np.ndarray, rhat_only: bool = False) -> np.ndarray:
    C, D, n, _ = codes.shape
    return summarize_codes(codes.reshape(C, D, n * n), table, rhat_only=rhat_only)


def _run(
    P,
    *,
    num_samples,
    num_warmup,
    num_chains,
    thin,
    target_mcse,
    max_sweeps,
    random_state,
    init,
    kernel,
    progress,
    diagnose=True,
    moves=None,
) -> _Run:
    model = _model(P)
    if num_samples is None:
        num_samples = DEFAULT_NUM_SAMPLES_SMALL if model.n <= SMALL_N else DEFAULT_NUM_SAMPLES
    num_samples = check_positive_int(num_samples, "num_samples", 1)
    num_warmup = check_positive_int(num_warmup, "num_warmup", 0)
    num_chains = check_positive_int(num_chains, "num_chains", 1)
    adaptive = thin is None
    thin = 1 if adaptive else check_positive_int(thin, "thin", 1)
    target_mcse = _check_target_mcse(target_mcse)
    move_set = _move_set(kernel)
    rng = check_random_state(random_state)
    start = time.perf_counter()
    n = model.n
    budget = work_budget(n)
    if max_sweeps is None:
        max_sweeps = 8 * max(budget, num_warmup + 2 * num_samples)
    else:
        max_sweeps = check_positive_int(max_sweeps, "max_sweeps", 1)
    worlds, references = _initial_worlds(init, model, num_chains, rng)
    succ = np.zeros((num_chains, n), dtype=np.uint64)
    pred = np.zeros((num_chains, n), dtype=np.uint64)
    for c in range(num_chains):
        succ[c], pred[c] = K.masks_from_world(worlds[c])
    states = rng.integers(0, 2**64, size=(num_chains, 4), dtype=np.uint64, endpoint=False)
    states[:, 0] |= np.uint64(1)  # xoshiro's state must not be all zero
    counts = np.zeros((num_chains, K.NUM_COUNTERS), dtype=np.int64)
    codes = np.zeros((num_chains, num_samples, n, n), dtype=np.int8)
    kept = np.zeros((num_chains, num_samples, n), dtype=np.uint64)
    moves = -(-n // 4) if moves is None else moves
    table = _code_table(model)
    bar = None
    if progress:
        from tqdm.auto import tqdm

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
                K.advance_chain(
                    succ[c], pred[c], model.p_on, model.p_off, model.log_odds, states[c],
                    counts[c], todo, every, moves, move_set, record, first,
                    codes[c] if record else codes[c, :0], kept[c] if record else kept[c, :0],
                )  # fmt: skip

            run_threads(chain, range(num_chains))
            done += todo
            if bar is not None:
                bar.update(todo)

    advance(num_warmup, 1, False, 0)
    advance(num_samples * thin, thin, True, 0)
    sweeps = num_warmup + num_samples * thin
    rounds = 1
    off = ~np.eye(n, dtype=bool).ravel()

    def finished(stats):
        rhat_ok = bool(np.all(stats[off, 0] <= RHAT_THRESHOLD))
        if not rhat_ok:
            return False
        if sweeps >= num_warmup + budget:
            return True
        short = stats[off, 2] > target_mcse
        # Thinning cannot push the ESS above the number of kept draws.
        return not short.any() or bool(
            np.all(stats[off, 1][short] >= 0.5 * num_chains * num_samples)
        )

    stats, partial = None, False
    while adaptive and num_samples >= 4:
        # Once the work budget is spent only R-hat decides, and R-hat alone is cheap:
        # the ESS of slowly mixing edges is computed for the last round only.
        partial = sweeps >= num_warmup + budget
        stats = _stats(codes, table, rhat_only=partial)
        if finished(stats) or num_warmup + 2 * (sweeps - num_warmup) > max_sweeps:
            break
        # Double the run: keep every other draw, then continue at twice the thinning.
        half = num_samples // 2
        codes[:, :half] = codes[:, 1::2][:, :half]
        kept[:, :half] = kept[:, 1::2][:, :half]
        thin *= 2
        advance((num_samples - half) * thin, thin, True, half)
        sweeps += (num_samples - half) * thin
        rounds += 1
        stats = None
    if (diagnose or adaptive) and (stats is None or partial):
        stats = _stats(codes, table)
    if bar is not None:
        bar.close()
    return _Run(
        model,
        codes,
        kept,
        counts,
        thin,
        sweeps,
        rounds,
        stats,
        time.perf_counter() - start,
        references,
    )


def _check_target_mcse(value) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating, np.integer))
        or not np.isfinite(value)
        or value <= 0
    ):
        raise InvalidInputError(
            f"target_mcse must be a positive number (the Monte Carlo standard error to reach on "
            f"every marginal); got {value!r}."
        )
    return float(value)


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
    the empty and the full world) with the visits their weight predicts.

    Under the target a world of weight w is kept about N w / Z times; the worlds kept
    at least MODE_MIN_VISITS times estimate N / Z (their visits over their summed
    weight).  A reference world expected at least MODE_MIN_EXPECTED times and kept at
    most 1/MODE_DEFICIT of that carries mass the chains never reached: a mode they
    all missed, which R-hat cannot see when the chains agree.  Without well-visited
    worlds (large n, flat posteriors) the check does not apply.
    """
    model = run.model
    C, D, n = run.succ.shape
    refs = np.unique(run.references, axis=0)
    none = {"applied": False, "expected": np.zeros(0), "observed": np.zeros(0, np.int64)}
    if C * D == 0 or len(refs) == 0:
        return {**none, "missed": 0}
    worlds, counts = np.unique(run.succ.reshape(C * D, n), axis=0, return_counts=True)
    well = counts >= MODE_MIN_VISITS
    if not well.any():
        return {**none, "missed": 0}
    lw = log_weight(model, worlds[well])
    top = lw.max()
    rate = counts[well].sum() / np.exp(lw - top).sum()  # visits per unit of weight e^top
    with np.errstate(over="ignore"):
        expected = rate * np.exp(log_weight(model, refs) - top)
    index = {w.tobytes(): k for k, w in enumerate(worlds)}
    observed = np.array([counts[index[r.tobytes()]] if r.tobytes() in index else 0 for r in refs])
    missed = (expected >= MODE_MIN_EXPECTED) & (observed * MODE_DEFICIT <= expected)
    return {
        "applied": True,
        "expected": expected,
        "observed": observed,
        "missed": int(missed.sum()),
    }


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
) -> Posterior:
    r"""Posterior support marginals by constrained MCMC over consistent worlds.

    The target is the paper's posterior over consistent worlds (Eq. 8-10),
    scored through :func:`prsr.model.edge_log_factors`; see
    ``docs/sampler.md`` for the moves and why the chain is correct.

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = prior probability that object i supports object j
        (SUPP(i, j)); diagonal ignored; 0/1 entries are hard evidence.  n <= 64.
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
        Most sweeps per chain of an adaptive run; default 8x the work budget.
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
        see Warns), ``"seconds"``; ``prob_best``, ``prob_zero_cost``,
        ``expected_cost_mcse`` and ``margin_mcse`` from the kept draws (their
        MCSEs in ``"prob_best_mcse"``, ``"prob_zero_cost_mcse"``).

    Warns
    -----
    ConvergenceWarning
        When the split R-hat of some edge exceeds 1.01, saying what to increase;
        and when a reference world (a local mode found from a box order, the
        empty or the full world) should have been kept at least 20 times, by the
        visits of the well-visited worlds and the ratio of weights, but was kept
        at most a twentieth of that: a mode every chain missed, which R-hat
        cannot see (docs/sampler.md).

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
               random_state=random_state, init=init, kernel=kernel, progress=progress)  # fmt: skip
    model = run.model
    n = model.n
    C, D = run.codes.shape[:2]
    marginals = _rb_marginals(run.codes, model.p_on)
    rhat, ess, mcse = (run.stats[:, k].reshape(n, n) for k in range(3))
    off = ~np.eye(n, dtype=bool)
    diagnostics = {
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
        "seconds": run.seconds,
    }
    _warn_if_unconverged(diagnostics)
    costs = sampled_cost_summaries(run.codes, run.succ, model.p_on, marginals.sum(axis=1))
    diagnostics.update(costs.pop("diagnostics"))
    return Posterior(marginals, method="mcmc", num_worlds=C * D, diagnostics=diagnostics, **costs)


def _rb_marginals(codes: np.ndarray, p_on: np.ndarray) -> np.ndarray:
    """Average over chains and draws of each edge's conditional probability."""
    C, D = codes.shape[:2]
    free = (codes == 1).sum(axis=(0, 1))
    forced_on = (codes == 2).sum(axis=(0, 1))
    marginals = (free * p_on + forced_on) / (C * D)
    np.fill_diagonal(marginals, 0.0)
    return marginals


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
        warnings.warn(
            f"the sampler has not converged: split R-hat of SUPP({i}, {j}) is {max_rhat:.4g} > "
            f"{RHAT_THRESHOLD} ({int((rhat > RHAT_THRESHOLD).sum())} edges above). {advice}, "
            f"e.g. 4x; check that kernel='full' (got {d['kernel']!r}).",
            ConvergenceWarning,
            stacklevel=3,
        )
    check = d["mode_check"]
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
               diagnose=False)  # fmt: skip
    C, D, n = run.succ.shape
    return K.worlds_from_masks(run.succ.reshape(C * D, n), n).reshape(C, D, n, n)


def rejection_posterior(
    P,
    *,
    num_samples: int = 10_000,
    max_proposals: int = 10_000_000,
    random_state=None,
) -> Posterior:
    """Exact i.i.d. baseline: draw every edge from Bernoulli(P), keep the transitive worlds.

    The kept worlds are exact independent draws from the posterior (Eq. 9-10),
    but the acceptance rate (the total prior mass of consistent worlds) falls
    super-exponentially with n.  After every batch of proposals the call
    refuses as soon as ``num_samples`` acceptances would need more than
    ``max_proposals`` proposals even at an optimistic (upper-bound) rate.

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = prior probability that object i supports object j.
    num_samples : int, default 10000
        Accepted worlds wanted; every accepted world of the last batch is kept,
        so ``num_worlds`` may be larger.
    max_proposals : int, default 10000000
        Most proposals to draw.
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    Posterior
        ``method="rejection"``, ``num_worlds`` = accepted draws, diagnostics
        ``"acceptance_rate"``, ``"num_proposed"``, ``"mcse"`` (n, n) (binomial
        standard error) and ``"seconds"``.

    Raises
    ------
    TooLargeError
        When the projected number of proposals exceeds ``max_proposals``.

    >>> post = rejection_posterior([[0, 0.5], [0.5, 0]], num_samples=1000, random_state=0)
    >>> post.diagnostics["acceptance_rate"]     # every 2-object world is consistent
    1.0
    """
    model = _model(P)
    num_samples = check_positive_int(num_samples, "num_samples", 1)
    max_proposals = check_positive_int(max_proposals, "max_proposals", 1)
    rng = check_random_state(random_state)
    start = time.perf_counter()
    n = model.n
    batch = int(max(1000, min(200_000, 4_000_000 // max(n * n, 1))))
    kept_sum = np.zeros((n, n))
    accepted = 0
    proposed = 0
    while accepted < num_samples:
        size = min(batch, max_proposals - proposed)
        if size <= 0:
            break
        draws = rng.random((size, n, n)) < model.P
        ok = K.transitive_draws(K.pack_rows(draws), n)
        proposed += size
        keep = draws[ok]
        kept_sum += keep.sum(axis=0)
        accepted += int(ok.sum())
        # Refuse as soon as even an optimistic rate (about a 95% upper bound)
        # cannot deliver num_samples within max_proposals.
        optimistic = (accepted + 3.0) / proposed
        needed = proposed + (num_samples - accepted) / optimistic
        if accepted < num_samples and needed > max_proposals:
            raise TooLargeError(
                f"rejection sampling would need about {needed:.3g} proposals for "
                f"num_samples={num_samples} at n={n}: {accepted} of {proposed} independent "
                "draws were transitive so far. Use sample_posterior(P) (MCMC), exact "
                f"inference for n <= 8, or lower num_samples / raise max_proposals (now "
                f"{max_proposals})."
            )
    if accepted < num_samples:
        raise TooLargeError(
            f"rejection sampling accepted only {accepted} of {proposed} proposals "
            f"(max_proposals={max_proposals}) but num_samples={num_samples} were wanted; "
            "raise max_proposals or use sample_posterior(P)."
        )
    marginals = kept_sum / accepted
    np.fill_diagonal(marginals, 0.0)
    mcse = np.sqrt(marginals * (1.0 - marginals) / accepted)
    diagnostics = {
        "acceptance_rate": accepted / proposed,
        "num_proposed": proposed,
        "mcse": mcse,
        "seconds": time.perf_counter() - start,
    }
    return Posterior(marginals, method="rejection", num_worlds=accepted, diagnostics=diagnostics)
