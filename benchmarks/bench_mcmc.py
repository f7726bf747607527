"""The constrained sampler: ESS per second, accuracy against exact inference, baselines.

Prints, measured side by side in one run:

1. ESS per second at n = 10, 20, 40 (stacked-container P), full kernel and the
   single-edge ablation, fixed-length runs of 4 chains x 2000 draws;
2. accuracy against exact inference at n = 7 as the run grows (the adaptive
   default last);
3. the rejection sampler's acceptance rate against the exact prior mass of the
   consistent worlds (n = 3..9);
4. the single-edge ablation's bias against exact marginals (n = 5..7);
5. the whole-container decision at n = 40 with the defaults: time (and the part
   spent in the convergence diagnostics) and R-hat, on stacked-container P and on
   a harder P with random support chains, warm, and in fresh processes with an
   empty and a filled numba cache (JIT compilation time);
6. one thread against two for the 4 chains;
7. issue 14, frustrated two-group posteriors (n = 6, 7, 8; eps 0.01, 0.03, 0.1;
   10 seeds each): max marginal error, warnings and silent failures (error > 0.02
   without a ConvergenceWarning), with the defaults and, for n = 6, 7, with the
   kernel and starts of before issue 14 (no module reversal; empty, full and two
   random starts; max_sweeps 20000 so that the warned runs end);
8. issue 14, the hard 40-box P (``prsr._synthetic.hard_container_matrix``):
   decide time (min of 3 runs for seed 0), R-hat and chosen box for 5 seeds on each
   of 3 matrices, five easy stacked 40-box scenes (min of 3 runs each), and n = 64
   at all-0.5; with ``--before DIR`` (a checkout of the old
   code, e.g. ``git worktree add /tmp/before 2d0021f``) the same in a child process on
   that code, side by side (the versions take turns, one group of cases each), and the
   fresh-process times of both.  ``--groups n64 --turns 2`` times only those cases (no
   fresh-process lines), each group twice in turn (the later turns' rows marked ', '');
   last, per version, how many runs and how many cases (by their fastest turn) of the
   hard P took under 2 s, the target.

9. the cost of one sweep (µs, one chain, one thread, 4000 sweeps from the empty world,
   best of 3) at n = 40 on a stacked, a uniform and the hard P, and of one sweep followed
   by a kept draw (``sample_worlds``, thin 1, 1000 draws: the first round of an adaptive
   run records every sweep), and with ``--before DIR`` the same on the old code, each
   version twice in turn.

10. the compilation on the first decision in a fresh process with an empty numba cache:
   wall and CPU seconds, and the compile CPU seconds of each module's numba functions
   (the exclusive time of each, from numba's compile events), with the kernels compiled
   ahead in a second process (the default, ``prsr.inference._compile_ahead``; its CPU
   seconds beside) and without (``PRSR_COMPILE_AHEAD=0``), ``--turns`` times in turn.

11. the doubling rounds (seeded, so independent of the load) the hard 40-box P needs with
   seeds 5-14 on each of its 3 matrices, and with ``--before DIR`` the same on the old
   code, with a sign test on the paired rounds.

12. matrix 2 of the hard 40-box P, whose chosen box changes with the seed: the three best
   boxes, their expected costs, the margin and its MCSE and P(best) for seeds 5-14 with the
   defaults, and one long run (thin 16) for the margin's reference.

13. ``settle=5`` against the defaults on stacked walls of 20, 26, 32 and 40 boxes (walls
   0-3, seed 0): rounds, whether the run settled, the chosen box, seconds, side by side.

14. the optional 1.5x round (``prsr.inference._mcmc_summaries.GROWTH_STEP = 1.5``)
   against doubling on the hard 40-box P (3 matrices x seeds 0-4) and stacked walls of
   26 and 40 boxes: sweeps per chain, rounds, box and R-hat (seeded, independent of the load).
   Since RHAT_SIZED it applies within the work budget only (before, to every round).

15. parallel tempering (``tempering=``, issue 14) against the default on the hard 40-box
   P, in one warm process, the configurations taking turns case by case (the first of
   each case alternating): a few ladders on 3 matrices x seeds 5-9 to choose one (the
   least total time), then the chosen ladder against the default on seeds 0-4 (part 8's)
   as the report: seconds, rounds, max R-hat, chosen box, swap rates; then stacked
   40-box scenes (min of 3), n = 64 at all-0.5 (a fixed-length run: the ladder's cost
   where nothing is tempered) and part 7's frustrated family with the chosen ladder.
   ``--ladders`` picks the candidates by name (see TEMPERING_LADDERS).

Run:  .venv/bin/python benchmarks/bench_mcmc.py [--before DIR] [--only 7,8]
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import warnings

import numba
import numpy as np
import scipy.stats

from prsr import mcmc
from prsr._synthetic import (
    frustrated_matrix,
    hard_container_matrix,
    regime_matrix,
    stacked_scene_matrix,
)
from prsr.decision import decide
from prsr.exact import exact_posterior
from prsr.exceptions import ConvergenceWarning, TooLargeError
from prsr.mcmc import rejection_posterior, sample_posterior


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return fn(*args, **kwargs)


def offdiag(a):
    n = a.shape[0]
    return a[~np.eye(n, dtype=bool)]


def ess_per_second():
    print("\n1. ESS per second, stacked-container P, 4 chains x 2000 draws (thin 1, 500 warm-up)")
    print(
        f"{'n':>3} {'kernel':>12} {'seconds':>8} {'max R-hat':>10} {'min ESS':>8} "
        f"{'median ESS':>10} {'min ESS/s':>10} {'median ESS/s':>12}"
    )
    for n in (10, 20, 40):
        P, _ = stacked_scene_matrix(n, 0)
        for kernel in ("full", "single-edge"):
            t0 = time.perf_counter()
            post = quiet(sample_posterior, P, num_samples=2000, thin=1, kernel=kernel,
                         random_state=0)  # fmt: skip
            dt = time.perf_counter() - t0
            d = post.diagnostics
            ess = offdiag(d["ess"])
            print(
                f"{n:>3} {kernel:>12} {dt:>8.2f} {d['max_rhat']:>10.4f} {ess.min():>8.0f} "
                f"{np.median(ess):>10.0f} {ess.min() / dt:>10.0f} {np.median(ess) / dt:>12.0f}"
            )


def accuracy_vs_time():
    print("\n2. Accuracy against exact inference at n = 7, 4 chains x 8000 draws (n <= 10 default)")
    print(
        f"{'regime':>10} {'thin':>6} {'sweeps':>8} {'seconds':>8} {'max|err|':>9} "
        f"{'max MCSE':>9} {'max R-hat':>10}"
    )
    for regime in ("uniform", "confident", "hard"):
        P = regime_matrix(regime, 7, 107)
        exact = exact_posterior(P).marginals
        for thin in (1, 4, 16, None):
            t0 = time.perf_counter()
            post = quiet(sample_posterior, P, thin=thin, random_state=0)
            dt = time.perf_counter() - t0
            d = post.diagnostics
            err = np.abs(post.marginals - exact).max()
            label = "auto" if thin is None else str(thin)
            print(
                f"{regime:>10} {label:>6} {d['num_sweeps']:>8} {dt:>8.2f} {err:>9.4f} "
                f"{d['max_mcse']:>9.4f} {d['max_rhat']:>10.4f}"
            )


def rejection_rates():
    print(
        "\n3. Rejection sampler: acceptance rate against the exact prior mass of consistent worlds"
    )
    print(f"{'n':>3} {'regime':>8} {'accepted':>9} {'proposed':>10} {'rate':>10} {'exact':>10} "
          f"{'seconds':>8}")  # fmt: skip
    for regime in ("sparse", "uniform"):
        for n in range(3, 10):
            P = regime_matrix(regime, n, 1)
            exact = float(np.exp(exact_posterior(P).log_normalizer)) if n <= 8 else float("nan")
            t0 = time.perf_counter()
            try:
                post = rejection_posterior(P, num_samples=2000, random_state=0)
            except TooLargeError as exc:
                print(f"{n:>3} {regime:>8}  refused: {str(exc)[:70]}... ({exact:.2e} exact)")
                continue
            d = post.diagnostics
            print(
                f"{n:>3} {regime:>8} {post.num_worlds:>9} {d['num_proposed']:>10} "
                f"{d['acceptance_rate']:>10.2e} {exact:>10.2e} {time.perf_counter() - t0:>8.2f}"
            )


def ablation_bias():
    print("\n4. Single-edge ablation against the full kernel: max |error| vs exact marginals")
    print(f"{'n':>3} {'regime':>10} {'full':>8} {'single-edge':>12} {'its max R-hat':>14}")
    for n in (5, 6, 7):
        for regime in ("dense", "uniform", "confident"):
            P = regime_matrix(regime, n, 5)
            exact = exact_posterior(P).marginals
            full = quiet(sample_posterior, P, random_state=0)
            single = quiet(sample_posterior, P, kernel="single-edge", random_state=0)
            print(
                f"{n:>3} {regime:>10} {np.abs(full.marginals - exact).max():>8.4f} "
                f"{np.abs(single.marginals - exact).max():>12.4f} "
                f"{single.diagnostics['max_rhat']:>14.3g}"
            )


_CHILD = """
import time, warnings
t0 = time.perf_counter()
from prsr._synthetic import stacked_scene_matrix
from prsr.decision import decide
P, _ = stacked_scene_matrix(40, {seed})
d = decide(P, method="mcmc", random_state=0)
print(f"{{time.perf_counter() - t0:.2f}} {{d.diagnostics['max_rhat']:.4f}}")
"""


def random_parents_matrix(n, seed):
    """A harder P than a stacked wall: every box rests on two random lower-numbered
    boxes (long support chains, dense transitive closures), background U(0.01, 0.1)."""
    rng = np.random.default_rng(seed)
    P = rng.uniform(0.01, 0.1, (n, n))
    for j in range(1, n):
        for i in rng.choice(j, size=min(j, 2), replace=False):
            P[i, j] = rng.uniform(0.6, 0.95)
    np.fill_diagonal(P, 0.0)
    return P


def _timed_diagnostics():
    """Wrap the sampler's diagnostics to time them; returns (list of seconds, undo)."""
    spent = []
    original = mcmc.summarize_codes

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        out = original(*args, **kwargs)
        spent.append(time.perf_counter() - t0)
        return out

    mcmc.summarize_codes = timed
    return spent, lambda: setattr(mcmc, "summarize_codes", original)


def whole_container():
    for label, make in (
        ("stacked-container P", lambda seed: stacked_scene_matrix(40, seed)[0]),
        ("random-parents P (harder)", lambda seed: random_parents_matrix(40, seed)),
    ):
        print(f"\n5. Whole container, n = 40 {label}, decide(P, method='mcmc') defaults")
        print(
            f"{'scene':>5} {'seconds':>8} {'diagnostics':>11} {'max R-hat':>10} "
            f"{'sweeps':>7} {'rounds':>6} {'action':>6}"
        )
        for seed in range(5):
            P = make(seed)
            spent, undo = _timed_diagnostics()
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", ConvergenceWarning)
                    dec = decide(P, method="mcmc", random_state=0)
            finally:
                undo()
            dt = time.perf_counter() - t0
            d = dec.diagnostics
            flag = "  (warned)" if caught else ""
            print(
                f"{seed:>5} {dt:>8.2f} {sum(spent):>11.2f} {d['max_rhat']:>10.4f} "
                f"{d['num_sweeps']:>7} {d['rounds']:>6} {dec.action:>6}{flag}"
            )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("empty numba cache (compiles)", "filled numba cache"):
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", _CHILD.format(seed=0)], env=env,
                                 capture_output=True, text=True, check=True)  # fmt: skip
            wall = time.perf_counter() - t0
            inner, rhat = out.stdout.split()
            print(f"  fresh process, {label}: {wall:.1f} s wall "
                  f"({inner} s from import to decision), max R-hat {rhat}")  # fmt: skip


def threads():
    print("\n6. Chains in parallel: 4 chains, n = 40, 2000 draws, numba threads 1 vs 2")
    P, _ = stacked_scene_matrix(40, 0)
    times = {}
    default = numba.get_num_threads()
    for k in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        numba.set_num_threads(k)
        t0 = time.perf_counter()
        post = quiet(sample_posterior, P, num_samples=2000, thin=1, random_state=0)
        times[k] = time.perf_counter() - t0
        print(f"  {k} thread(s): {times[k]:.2f} s, marginal[0, 1] = {post.marginals[0, 1]:.6f}")
    numba.set_num_threads(default)
    if len(times) == 2:
        print(f"  speed-up {times[1] / times[2]:.2f}x (same result: per-chain generators)")


OLD_FULL = "gibbs+split-merge+class+node"  # the full kernel before issue 14


def _old_spread(P, seed):
    """The starts of init="spread" before issue 14: empty, full, then random worlds."""
    model = mcmc.world_model_of(P)
    rng = np.random.default_rng(seed)
    worlds = [mcmc.initial_worlds(name, model, 1, rng)[0][0]
              for name in ("empty", "full", "random", "random")]  # fmt: skip
    return np.stack(worlds)


def frustrated():
    print("\n7. Frustrated two-group posteriors (issue 14), 10 seeds per row")
    print(f"{'n':>3} {'eps':>5} {'version':>7} {'max|err|':>9} {'warned':>7} {'silent':>7} "
          f"{'seconds':>8}")  # fmt: skip
    for n in (6, 7, 8):
        for eps in (0.01, 0.03, 0.1):
            P = frustrated_matrix(n, eps)
            exact = exact_posterior(P).marginals
            versions = ["after", "before"] if n <= 7 else ["after"]
            for version in versions:
                errs, warned = [], []
                t0 = time.perf_counter()
                for seed in range(10):
                    options = {}
                    if version == "before":
                        options = dict(kernel=OLD_FULL, init=_old_spread(P, seed),
                                       max_sweeps=20000)  # fmt: skip
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always", ConvergenceWarning)
                        post = sample_posterior(P, random_state=seed, **options)
                    errs.append(np.abs(post.marginals - exact).max())
                    warned.append(bool(caught))
                silent = sum(e > 0.02 and not w for e, w in zip(errs, warned))
                print(f"{n:>3} {eps:>5} {version:>7} {max(errs):>9.4f} {sum(warned):>7} "
                      f"{silent:>7} {time.perf_counter() - t0:>8.1f}", flush=True)  # fmt: skip


_HARD_CHILD = """
import json, sys, time, warnings
import numpy as np
from prsr.decision import decide
from prsr.exceptions import ConvergenceWarning
from prsr._synthetic import regime_matrix
import prsr
print(json.dumps(dict(path=prsr.__file__)), flush=True)
def hard(n, seed):  # prsr._synthetic.hard_container_matrix, inlined for old checkouts
    rng = np.random.default_rng(seed)
    P = rng.uniform(0.001, 0.03, (n, n))
    off = np.flatnonzero(~np.eye(n, dtype=bool))
    chosen = rng.choice(off, size=120, replace=False)
    doubtful = rng.random(chosen.size) < 0.5
    P.flat[chosen] = np.where(doubtful, rng.uniform(0.3, 0.7, chosen.size),
                              rng.uniform(0.85, 0.99, chosen.size))
    np.fill_diagonal(P, 0.0)
    return P
def run(P, seed):
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        d = decide(P, method="mcmc", random_state=seed)
    g = d.diagnostics
    return dict(seconds=time.perf_counter() - t0, action=d.action, rhat=g["max_rhat"],
                sweeps=g["num_sweeps"], rounds=g["rounds"], warned=bool(caught))
decide(regime_matrix("uniform", 5, 0), method="mcmc", num_samples=20)  # compile / load
group = sys.argv[1]  # which cases this child times
if group == "stacked":
    from prsr._synthetic import stacked_scene_matrix
    for m in range(5):  # easy whole containers: min of 3 decisions each
        P = stacked_scene_matrix(40, m)[0]
        r = run(P, 0)
        r["seconds"] = min([r["seconds"]] + [run(P, 0)["seconds"] for _ in range(2)])
        print(json.dumps(dict(case=f"stacked {m}", seed=0, **r)), flush=True)
elif group.startswith("rounds"):  # more seeds, one decision each: rounds, R-hat, box
    m = int(group[6:])
    P = hard(40, m)
    for seed in range(5, 15):
        print(json.dumps(dict(case=f"hard {m}", seed=seed, **run(P, seed))), flush=True)
elif group.startswith("hard"):
    m = int(group[4:])
    P = hard(40, m)
    for seed in range(5):
        r = run(P, seed)
        if seed == 0:
            r["seconds"] = min([r["seconds"]] + [run(P, 0)["seconds"] for _ in range(2)])
        print(json.dumps(dict(case=f"hard {m}", seed=seed, **r)), flush=True)
else:
    P = np.full((64, 64), 0.5)
    np.fill_diagonal(P, 0.0)
    print(json.dumps(dict(case="n=64 all 0.5", seed=0, **run(P, 0))), flush=True)
"""


# An editable install's import hook would load the installed prsr whatever PYTHONPATH
# says; the children drop it, and run outside any checkout, so that PYTHONPATH picks
# the checkout to time.
_UNHOOK = (
    "import sys; sys.meta_path[:] = [f for f in sys.meta_path "
    "if not getattr(f, '__module__', '').startswith('__editable__')]\n"
)


def _child_env(path, cache):
    env = dict(os.environ, PYTHONPATH=path, PYTHONDONTWRITEBYTECODE="1")
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = cache
    return env


HARD_GROUPS = ("stacked", "hard0", "hard1", "hard2", "n64")


def hard_posteriors(before, groups=None, turns=1):
    print("\n8. Hard posteriors (issue 14): decide(P, method='mcmc'), defaults, warm process")
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    versions = [("after", here)] + ([("before", before)] if before else [])
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for version, path in versions if groups is None else []:  # --groups: no fresh lines
            cache = os.path.join(tmp, version)
            for label in ("empty numba cache", "filled numba cache"):
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                out = subprocess.run([sys.executable, "-c", _UNHOOK + _CHILD.format(seed=0)],
                                     env=_child_env(path, cache), capture_output=True,
                                     text=True, check=True, cwd=tmp)  # fmt: skip
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
                print(f"  {version}: fresh process, {label}: {time.perf_counter() - t0:.1f} s "
                      f"wall ({cpu:.1f} s CPU) to the first decision (n = 40 stacked), "
                      f"load {os.getloadavg()[0]:.2f}")  # fmt: skip
        # The versions take turns, one group of cases at a time, so that both see
        # about the same load on a shared machine.
        for group, turn in [(g, t) for g in groups or HARD_GROUPS for t in range(turns)]:
            for version, path in versions:
                cache = os.path.join(tmp, version)
                out = subprocess.run([sys.executable, "-c", _UNHOOK + _HARD_CHILD, group],
                                     cwd=tmp, env=_child_env(path, cache),
                                     capture_output=True, text=True, check=True)  # fmt: skip
                for line in out.stdout.splitlines():
                    r = json.loads(line)
                    if "path" in r:  # the child must time the checkout it was given
                        assert os.path.realpath(r["path"]).startswith(os.path.realpath(path)), r
                        continue
                    key = (r["case"], f"{r['seed']}" + "'" * turn)  # a later turn: own row
                    rows.setdefault(key, {})[version] = r
                print(f"  ({group}, {version}: load {os.getloadavg()[0]:.2f} at the end)",
                      flush=True)  # fmt: skip
    head = "".join(f" {v + ' s':>9} {'R-hat':>7} {'rounds':>6} {'box':>4}" for v, _ in versions)
    print(f"{'case':>13} {'seed':>4}{head}")
    for (case, seed), by in rows.items():
        cells = ""
        for version, _ in versions:
            r = by[version]
            flag = "!" if r["warned"] else " "
            cells += (f" {r['seconds']:>9.2f} {r['rhat']:>7.4f} {r['rounds']:>6} "
                      f"{r['action']:>3}{flag}")  # fmt: skip
        print(f"{case:>13} {seed:>4}{cells}")
    print("  (seed 0: min of 3 runs; ! = ConvergenceWarning)")
    _hard_target(rows, [v for v, _ in versions])


def _hard_target(rows, versions, limit=2.0):
    """Issue 14's target on the hard 40-box P: each case (matrix, seed) under ``limit``
    seconds, counted over the single runs and over each case's fastest turn."""
    for version in versions:
        runs = [(c, str(s).rstrip("'"), by[version]["seconds"])
                for (c, s), by in rows.items() if c.startswith("hard")]  # fmt: skip
        if not runs:
            return
        best = {}
        for case, seed, sec in runs:
            best[case, seed] = min(sec, best.get((case, seed), sec))
        print(f"  {version}: hard P under {limit:g} s in {sum(t < limit for *_, t in runs)} of "
              f"{len(runs)} runs; in {sum(t < limit for t in best.values())} of {len(best)} "
              f"cases by their fastest turn (slowest {max(best.values()):.2f} s)")  # fmt: skip


_SWEEP_CHILD = """
import warnings, time
warnings.simplefilter("ignore")
from prsr._synthetic import stacked_scene_matrix, regime_matrix, hard_container_matrix
from prsr.mcmc import sample_posterior, sample_worlds
for label, P in [("stacked", stacked_scene_matrix(40, 0)[0]),
                 ("uniform", regime_matrix("uniform", 40, 0)),
                 ("hard", hard_container_matrix(40, random_state=0))]:
    sample_posterior(P, num_samples=10, thin=1, num_warmup=0, num_chains=1)
    best = 1e9
    for _ in range(3):
        t = time.perf_counter()
        sample_posterior(P, num_samples=4, thin=1000, num_warmup=0, num_chains=1,
                         random_state=0, init="empty")
        best = min(best, time.perf_counter() - t)
    kept = 1e9  # a kept draw after every sweep (its codes and world recorded), no diagnostics
    for _ in range(3):
        t = time.perf_counter()
        sample_worlds(P, num_samples=1000, thin=1, num_warmup=0, num_chains=1,
                      random_state=0, init="empty")
        kept = min(kept, time.perf_counter() - t)
    print(f"{label} {best / 4000 * 1e6:.1f} {kept / 1000 * 1e6:.1f}", end=" ")
"""


def hard_rounds(before):
    print("\n11. Hard 40-box P, seeds 5-14 on each of the 3 matrices: doubling rounds to "
          "R-hat <= 1.01, R-hat, box")  # fmt: skip
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    versions = [("after", here)] + ([("before", before)] if before else [])
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for m in range(3):
            for version, path in versions:
                out = subprocess.run([sys.executable, "-c", _UNHOOK + _HARD_CHILD, f"rounds{m}"],
                                     cwd=tmp, env=_child_env(path, os.path.join(tmp, version)),
                                     capture_output=True, text=True, check=True)  # fmt: skip
                for line in out.stdout.splitlines():
                    r = json.loads(line)
                    if "path" in r:
                        assert os.path.realpath(r["path"]).startswith(os.path.realpath(path)), r
                        continue
                    rows.setdefault((r["case"], r["seed"]), {})[version] = r
    for version, _ in versions:
        rounds = [by[version]["rounds"] for by in rows.values()]
        bad = sum(by[version]["rhat"] > 1.01 for by in rows.values())
        boxes = sorted({(case, by[version]["action"]) for (case, _), by in rows.items()})
        print(f"  {version}: rounds {sum(rounds)} over {len(rounds)} runs "
              f"(histogram {dict(sorted(collections.Counter(rounds).items()))}), "
              f"R-hat > 1.01 in {bad}, boxes {boxes}")  # fmt: skip
    if before:
        more = sum(by["after"]["rounds"] > by["before"]["rounds"] for by in rows.values())
        fewer = sum(by["after"]["rounds"] < by["before"]["rounds"] for by in rows.values())
        print(f"  after needs more rounds in {more} runs, fewer in {fewer}; sign test "
              f"p = {scipy.stats.binomtest(more, more + fewer).pvalue:.3f}"
              if more + fewer else "  same rounds in every run")  # fmt: skip


def sweep_cost(before):
    print("\n9. One sweep at n = 40, one chain, one thread (µs, best of 3 x 4000 sweeps; in "
          "brackets best of 3 x 1000 sweeps, each followed by a kept draw)")  # fmt: skip
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    versions = [("after", here)] + ([("before", before)] if before else [])
    with tempfile.TemporaryDirectory() as tmp:
        for version, path in versions * 2:
            env = dict(_child_env(path, os.path.join(tmp, version)), NUMBA_NUM_THREADS="1")
            out = subprocess.run([sys.executable, "-c", _UNHOOK + _SWEEP_CHILD], env=env,
                                 cwd=tmp, capture_output=True, text=True, check=True)  # fmt: skip
            cells = out.stdout.split()
            print(f"  {version:>6}: stacked P {cells[1]} µs ({cells[2]} recording every sweep), "
                  f"uniform P {cells[4]} ({cells[5]}), hard P {cells[7]} ({cells[8]}), "
                  f"load {os.getloadavg()[0]:.2f}")  # fmt: skip


_COMPILE_CHILD = """
import collections, json, time
from numba.core import event
spent = collections.defaultdict(float)
stack = []
class Timer(event.Listener):  # exclusive CPU seconds of the compiling thread (robust to
    def on_start(self, ev):  # load); a callee's compile is taken out of its caller's
        f = ev.data["dispatcher"].py_func
        stack.append([time.thread_time(), f.__module__ + "." + f.__qualname__])
    def on_end(self, ev):
        t, name = stack.pop()
        dt = time.thread_time() - t
        spent[name] += dt
        if stack:
            spent[stack[-1][1]] -= dt
event.register("numba:compile", Timer())
t0 = time.perf_counter()
from prsr._synthetic import stacked_scene_matrix
from prsr.decision import decide
decide(stacked_scene_matrix(40, 0)[0], method="mcmc", random_state=0)
total, cpu = time.perf_counter() - t0, time.process_time()
try:  # the second process of prsr.inference._compile_ahead, if one ran: its CPU too
    from prsr.inference._compile_ahead import wait
    wait()
except ImportError:  # the code before it
    pass
import resource
r = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps(dict(total=total, cpu=cpu, ahead=r.ru_utime + r.ru_stime, spent=spent)))
"""


def compile_cost(before, turns=1):
    print("\n10. Compilation on the first decision, fresh process, empty numba cache (n = 40 "
          "stacked)")  # fmt: skip
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    versions = [("after", here, "1"), ("after, no compile-ahead", here, "0")]
    versions += [("before", before, "1")] if before else []
    for version, path, ahead in [v for _ in range(turns) for v in versions]:
        with tempfile.TemporaryDirectory() as cache:
            env = dict(_child_env(path, cache), PRSR_COMPILE_AHEAD=ahead)
            out = subprocess.run([sys.executable, "-c", _UNHOOK + _COMPILE_CHILD], cwd=cache,
                                 env=env, capture_output=True, text=True, check=True)  # fmt: skip
        r = json.loads(out.stdout.splitlines()[-1])
        groups = {}
        for name, dt in r["spent"].items():
            key = (name.rsplit(".", 1)[0].rsplit(".", 1)[-1] if name.startswith("prsr.")
                   else "numba's numpy functions")  # fmt: skip
            groups[key] = groups.get(key, 0.0) + dt
        print(f"  {version}: import to decision {r['total']:.1f} s wall, {r['cpu']:.1f} s CPU "
              f"(+ {r['ahead']:.1f} s in the compile-ahead process); "
              f"compiling {sum(groups.values()):.1f} s CPU, load {os.getloadavg()[0]:.2f}: "
              + ", ".join(f"{k} {v:.2f}" for k, v in sorted(groups.items(),
                                                             key=lambda kv: -kv[1])))  # fmt: skip
        top = sorted(r["spent"].items(), key=lambda kv: -kv[1])[:8]
        print("    largest: " + ", ".join(f"{k.rsplit('.', 1)[-1]} {v:.2f}" for k, v in top))


def hard_near_tie():
    from prsr._synthetic import hard_container_matrix

    print("\n12. Hard 40-box P, matrix 2: the best boxes, margin +- MCSE, P(best), by seed")
    P = hard_container_matrix(40, random_state=2)

    def row(label, post, seconds):
        ec, pb = post.expected_costs, post.prob_best
        top = np.argsort(ec, kind="stable")[:3]
        likely = {int(k): round(float(pb[k]), 3) for k in np.argsort(-pb, kind="stable")[:3]}
        print(f"  {label:>9}: boxes {top.tolist()}, expected costs {np.round(ec[top], 4).tolist()} "
              f"(MCSE {np.round(post.expected_cost_mcse[top], 4).tolist()}), margin "
              f"{post.margin:.4f} +- {post.margin_mcse:.4f}, P(best) {likely}, rounds "
              f"{post.diagnostics['rounds']}, R-hat {post.diagnostics['max_rhat']:.4f}, "
              f"{seconds:.1f} s", flush=True)  # fmt: skip

    for seed in range(5, 15):
        t0 = time.perf_counter()
        post = quiet(sample_posterior, P, random_state=seed)
        row(f"seed {seed}", post, time.perf_counter() - t0)
    t0 = time.perf_counter()
    post = quiet(sample_posterior, P, random_state=99, num_samples=4000, thin=16)
    row("thin 16", post, time.perf_counter() - t0)


def settle_walls():
    print("\n13. settle=5 against the defaults, stacked walls, seed 0")
    print(f"{'n':>3} {'wall':>4} {'rounds':>6} {'settled':>7} {'box':>4} {'seconds':>8}"
          f" {'default rounds':>14} {'box':>4} {'seconds':>8} {'speed-up':>8}")  # fmt: skip
    for n in (20, 26, 32, 40):
        for m in range(4):
            P = stacked_scene_matrix(n, m)[0]
            t0 = time.perf_counter()
            fast = quiet(sample_posterior, P, random_state=0, settle=5.0)
            t1 = time.perf_counter()
            plain = quiet(sample_posterior, P, random_state=0)
            t2 = time.perf_counter()
            print(f"{n:>3} {m:>4} {fast.diagnostics['rounds']:>6} "
                  f"{fast.diagnostics['settled']!s:>7} {fast.best_two[0]:>4} {t1 - t0:>8.2f} "
                  f"{plain.diagnostics['rounds']:>14} {plain.best_two[0]:>4} {t2 - t1:>8.2f} "
                  f"{(t2 - t1) / (t1 - t0):>8.2f} load {os.getloadavg()[0]:.2f}",
                  flush=True)  # fmt: skip


def growth_steps():
    from prsr.inference import _mcmc_summaries

    print("\n14. The 1.5x round (GROWTH_STEP 1.5) against doubling (2, the default): sweeps "
          "per chain, rounds, box, R-hat, same seeds")  # fmt: skip
    hard_P = [hard_container_matrix(40, 120, random_state=m) for m in range(3)]
    cases = [(f"hard {m}", hard_P[m], seed) for m in range(3) for seed in range(5)]
    cases += [(f"stacked {n} wall {w}", stacked_scene_matrix(n, w)[0], 0)
              for n in (26, 40) for w in range(4)]  # fmt: skip
    total = collections.Counter()
    try:
        for label, P, seed in cases:
            cells = []
            for step in (2.0, 1.5):
                _mcmc_summaries.GROWTH_STEP = step
                d = quiet(sample_posterior, P, random_state=seed)
                g = d.diagnostics
                total[step, label.split()[0]] += g["num_sweeps"]
                cells.append(f"{g['num_sweeps']:>6} {g['rounds']:>2} {d.best_two[0]:>3} "
                             f"{g['max_rhat']:.4f}")  # fmt: skip
            print(f"{label:>18} seed {seed}: " + " | ".join(cells), flush=True)
    finally:
        _mcmc_summaries.GROWTH_STEP = 2.0
    for kind in ("hard", "stacked"):
        print(f"  {kind}: {total[2.0, kind]} sweeps doubling, {total[1.5, kind]} with 1.5x")


#: Part 15's candidates: name -> (tempering=, TEMPER_ABOVE, AUTO_LADDER).  "all": every
#: finite log-odds is scaled (docs/sampler.md); "likely": only those of P > 1/2; "auto":
#: tempering="auto", the ladder switched on after a first round with R-hat above 1.01.
TEMPERING_LADDERS = {
    "all 2x0.6": ((1.0, 0.6), -np.inf, None),
    "all 3x0.94": ((1.0, 0.97, 0.94), -np.inf, None),
    "likely 3x0.45": ((1.0, 0.7, 0.45), 0.0, None),
    "auto all 3x0.94": ("auto", -np.inf, (1.0, 0.97, 0.94)),
    "auto likely 3x0.45": ("auto", 0.0, (1.0, 0.7, 0.45)),
}


@contextlib.contextmanager
def _ladder(name):
    from prsr.inference import _tempering as T

    saved = T.TEMPER_ABOVE, T.AUTO_ABOVE, T.AUTO_LADDER
    tempering, above, auto = (None, -np.inf, None) if name is None else TEMPERING_LADDERS[name]
    if auto is None:
        T.TEMPER_ABOVE = above
    else:
        T.AUTO_ABOVE, T.AUTO_LADDER = above, auto
    try:
        yield tempering
    finally:
        T.TEMPER_ABOVE, T.AUTO_ABOVE, T.AUTO_LADDER = saved


def _tempered_decision(P, seed, ladder, **options):
    with _ladder(ladder) as tempering:
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            d = decide(P, method="mcmc", random_state=seed, tempering=tempering, **options)
        seconds = time.perf_counter() - t0
    g = d.diagnostics
    return dict(seconds=seconds, rounds=g["rounds"], rhat=g["max_rhat"], box=d.action,
                swaps=g["swap_acceptance"], warned=bool(caught))  # fmt: skip


def _tempering_table(cases, configs):
    """Every config on every case, in turns (the first config of a case alternating)."""
    rows = []
    for k, (label, P, seed) in enumerate(cases):
        order = configs if k % 2 == 0 else configs[::-1]
        by = {c: _tempered_decision(P, seed, c) for c in order}
        cells = []
        for c in configs:
            r = by[c]
            swaps = "/".join(f"{x:.2f}" for x in r["swaps"]) or "-"
            cells.append(f"{r['seconds']:>6.2f} {r['rounds']:>2} {r['rhat']:.4f} "
                         f"{r['box']:>3}{'!' if r['warned'] else ' '} {swaps:>9}")  # fmt: skip
        print(f"{label:>9} {seed:>4}: " + " | ".join(cells), flush=True)
        rows.append(by)
    for c in configs:
        t = [by[c]["seconds"] for by in rows]
        print(f"  {c or 'default':>14}: total {sum(t):7.2f} s, worst {max(t):6.2f} s, rounds "
              f"{sum(by[c]['rounds'] for by in rows)}, max R-hat "
              f"{max(by[c]['rhat'] for by in rows):.4f}, boxes "
              f"{sorted({(lab, by[c]['box']) for (lab, _, _), by in zip(cases, rows)})}, "
              f"load {os.getloadavg()[0]:.2f}")  # fmt: skip
    return rows


def tempering(ladders=None):
    names = ladders or list(TEMPERING_LADDERS)
    print("\n15. Parallel tempering (issue 14) against the default: decide(P, method='mcmc'), "
          "warm, configurations in turns; cells: seconds, rounds, max R-hat, box (! = "
          "ConvergenceWarning), swap rates of the adjacent pairs")  # fmt: skip
    for name in names:
        tempering_arg, above, auto = TEMPERING_LADDERS[name]
        print(f"  {name}: tempering={tempering_arg!r}, tempered edges: log-odds above {above}"
              + (f", AUTO_LADDER={auto}" if auto else ""))  # fmt: skip
    hard_P = [hard_container_matrix(40, random_state=m) for m in range(3)]
    print(f"choosing: hard 40-box P, seeds 5-9; columns: default | {' | '.join(names)} "
          f"(load {os.getloadavg()[0]:.2f})")  # fmt: skip
    cases = [(f"hard {m}", hard_P[m], seed) for m in range(3) for seed in range(5, 10)]
    rows = _tempering_table(cases, [None, *names]) if len(names) > 1 else []  # one: report
    total = {c: sum(by[c]["seconds"] for by in rows) for c in names}
    chosen = [min(names, key=total.get)]
    autos = [c for c in names if TEMPERING_LADDERS[c][0] == "auto"]
    if autos and chosen[0] not in autos:  # the best rule that could be a default, too
        chosen.append(min(autos, key=total.get))
    print(f"chosen (least total time): {chosen[0]}; best auto: {chosen[-1]}")
    print(f"report: hard 40-box P, seeds 0-4 (part 8); default | {' | '.join(chosen)}")
    cases = [(f"hard {m}", hard_P[m], seed) for m in range(3) for seed in range(5)]
    _tempering_table(cases, [None, *chosen])
    print(f"stacked 40-box scenes, seed 0, min of 3: default | {' | '.join(chosen)}")
    for m in range(5):
        P = stacked_scene_matrix(40, m)[0]
        best = {}
        for turn in range(3):
            for c in [None, *chosen] if turn % 2 == 0 else [*chosen[::-1], None]:
                r = _tempered_decision(P, 0, c)
                if c not in best or r["seconds"] < best[c]["seconds"]:
                    best[c] = r
        print(f"  stacked {m}: " + " | ".join(
            f"{best[c]['seconds']:.2f} s {best[c]['rounds']} rounds box {best[c]['box']} "
            f"swaps {'/'.join(f'{x:.2f}' for x in best[c]['swaps']) or '-'}"
            for c in (None, *chosen)), flush=True)  # fmt: skip
    P = np.full((64, 64), 0.5)
    np.fill_diagonal(P, 0.0)
    for c in [None, *chosen, None, *chosen]:
        r = _tempered_decision(P, 0, c, num_samples=500, thin=1)
        print(f"  n = 64 all 0.5, 500 draws thin 1, {c or 'default'}: {r['seconds']:.2f} s, "
              f"swaps {r['swaps']}", flush=True)  # fmt: skip
    frustrated_with(chosen[-1])


def frustrated_with(name):
    print(f"part 7's frustrated family with {name}, 10 seeds per row")
    for n in (6, 7, 8):
        for eps in (0.01, 0.03, 0.1):
            P = frustrated_matrix(n, eps)
            exact = exact_posterior(P).marginals
            errs, warned, tempered = [], [], 0
            t0 = time.perf_counter()
            for seed in range(10):
                with _ladder(name) as tempering, warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", ConvergenceWarning)
                    post = sample_posterior(P, random_state=seed, tempering=tempering)
                errs.append(np.abs(post.marginals - exact).max())
                warned.append(bool(caught))
                tempered += post.diagnostics["tempering"] is not None
            silent = sum(e > 0.02 and not w for e, w in zip(errs, warned))
            print(f"{n:>3} {eps:>5} max|err| {max(errs):.4f} warned {sum(warned)} silent "
                  f"{silent} tempered {tempered} {time.perf_counter() - t0:.1f} s",
                  flush=True)  # fmt: skip


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--before", help="checkout of the old code to time side by side")
    parser.add_argument("--only", help="comma-separated part numbers to run, e.g. 7,8")
    parser.add_argument("--groups", help=f"part 8's case groups only, of {','.join(HARD_GROUPS)}")
    parser.add_argument("--turns", type=int, default=1,
                        help="parts 8 and 10: turns of each group / version")  # fmt: skip
    parser.add_argument("--ladders", help="part 15's candidate ladders, comma-separated names")
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"numba threads {numba.get_num_threads()}, load {os.getloadavg()[0]:.2f}"
    )
    # warm-up: numba compilation (cached on disk after the first run)
    quiet(sample_posterior, regime_matrix("uniform", 4, 0), num_samples=50, thin=1)
    rejection_posterior(regime_matrix("uniform", 3, 0), num_samples=10)
    exact_posterior(regime_matrix("uniform", 4, 0))
    parts = {1: ess_per_second, 2: accuracy_vs_time, 3: rejection_rates, 4: ablation_bias,
             5: whole_container, 6: threads, 7: frustrated,
             8: lambda: hard_posteriors(args.before, groups, args.turns),
             9: lambda: sweep_cost(args.before),
             10: lambda: compile_cost(args.before, args.turns),
             11: lambda: hard_rounds(args.before), 12: hard_near_tie,
             13: settle_walls, 14: growth_steps,
             15: lambda: tempering(args.ladders.split(",") if args.ladders else None)}  # fmt: skip
    only = {int(k) for k in args.only.split(",")} if args.only else set(parts)
    groups = args.groups.split(",") if args.groups else None
    for k, part in parts.items():
        if k in only:
            part()
    print(f"\nload average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
