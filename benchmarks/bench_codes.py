"""The sampler's diagnostics on the draws of real decisions, this checkout against another.

A warm decision of the sampler on an easy stacked 40-box wall spends most of its time
outside the chains in three calls on the kept draws: ``summarize_codes(...,
rhat_only=True)`` (R-hat after the round), ``summarize_codes`` (R-hat, ESS, MCSE of the
1600 edges) and ``sampled_cost_summaries`` (P(best), MCSEs of the costs).  This script
records those draws once, from ``sample_posterior(stacked_scene_matrix(40, wall)[0],
random_state=0)`` and of ``--hard`` hard 40-box P (``hard_container_matrix(40,
random_state=k)``, 4-5 rounds) on this checkout (the chains are the same on both
versions), then times the three calls on them in child processes of this checkout and of ``--before
DIR``, in turns (``--turns``), so that both see about the same load.  Each child first
calls everything once untimed (numba compiles, or loads its cache, there), then takes
the best of ``--repeat`` calls.  Both children's results are compared: the largest
relative difference of R-hat, ESS and MCSE is printed.

Run: ``python benchmarks/bench_codes.py [--before DIR] [--walls 5] [--hard 1] [--repeat 5]
[--turns 3]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

_CHILD = """
import json, sys, time
import numpy as np
import prsr
from prsr.inference.diagnostics import summarize_codes
from prsr.inference._cost_draws import sampled_cost_summaries
files, repeat, out = sys.argv[1].split(","), int(sys.argv[2]), sys.argv[3]
data = [dict(np.load(f)) for f in files]
calls = {
    "rhat": lambda d: summarize_codes(d["codes"], d["table"], rhat_only=True),
    "full": lambda d: summarize_codes(d["codes"], d["table"]),
    "costs": lambda d: sampled_cost_summaries(d["ccodes"], d["succ"], d["p_on"], d["ec"]),
}
for d in data:  # compile or load numba's cache, untimed
    for call in calls.values():
        call(d)
times = {name: [] for name in calls}
for d in data:
    for name, call in calls.items():
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            call(d)
            best = min(best, time.perf_counter() - t0)
        times[name].append(best)
np.save(out, np.stack([calls["full"](d) for d in data]))
print(json.dumps(dict(path=prsr.__file__, times=times)))
"""

# As in bench_mcmc: drop an editable install's import hook so PYTHONPATH picks the checkout.
_UNHOOK = (
    "import sys; sys.meta_path[:] = [f for f in sys.meta_path "
    "if not getattr(f, '__module__', '').startswith('__editable__')]\n"
)


def record_draws(walls: int, hard: int, folder: str) -> list[str]:
    """Save the draws of the last diagnostics of one decision per P; their paths."""
    from prsr._synthetic import hard_container_matrix, stacked_scene_matrix
    from prsr.inference import mcmc

    matrices = [stacked_scene_matrix(40, wall)[0] for wall in range(walls)]
    matrices += [hard_container_matrix(40, random_state=k) for k in range(hard)]
    files = []
    for k, P in enumerate(matrices):
        seen = {}
        summarize, costs = mcmc.summarize_codes, mcmc.sampled_cost_summaries

        def keep_codes(codes, table, rhat_only=False, seen=seen, summarize=summarize):
            seen.update(codes=codes.copy(), table=table.copy())
            return summarize(codes, table, rhat_only=rhat_only)

        def keep_costs(codes, succ, p_on, expected_costs=None, seen=seen, costs=costs):
            seen.update(ccodes=codes.copy(), succ=succ.copy(), p_on=p_on.copy(),
                        ec=np.asarray(expected_costs, dtype=float))  # fmt: skip
            return costs(codes, succ, p_on, expected_costs)

        mcmc.summarize_codes, mcmc.sampled_cost_summaries = keep_codes, keep_costs
        try:
            mcmc.sample_posterior(P, random_state=0)
        finally:
            mcmc.summarize_codes, mcmc.sampled_cost_summaries = summarize, costs
        files.append(os.path.join(folder, f"draws{k}.npz"))
        np.savez(files[-1], **seen)
    return files


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", help="checkout of the old code to time side by side")
    parser.add_argument("--walls", type=int, default=5, help="stacked 40-box walls 0..walls-1")
    parser.add_argument("--hard", type=int, default=1, help="hard 40-box P, matrices 0..hard-1")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--turns", type=int, default=3)
    args = parser.parse_args(argv)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    versions = [("after", here)] + ([("before", args.before)] if args.before else [])
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        files = record_draws(args.walls, args.hard, tmp)
        d = np.load(files[0])
        print(f"draws: stacked 40-box walls 0-{args.walls - 1}, then hard 40-box P "
              f"0-{args.hard - 1}, seed 0, codes {d['codes'].shape} (chains, draws, "
              f"edges) each; best seconds per P, in that order", flush=True)  # fmt: skip
        results, sums = {}, {}
        for turn in range(args.turns):
            for version, path in versions:
                out = os.path.join(tmp, f"{version}.npy")
                env = dict(os.environ, PYTHONPATH=path, PYTHONDONTWRITEBYTECODE="1",
                           NUMBA_CACHE_DIR=os.path.join(tmp, "numba-" + version))  # fmt: skip
                run = subprocess.run(
                    [sys.executable, "-c", _UNHOOK + _CHILD, ",".join(files),
                     str(args.repeat), out],
                    cwd=tmp, env=env, capture_output=True, text=True, check=True,
                )  # fmt: skip
                r = json.loads(run.stdout.splitlines()[-1])
                real = os.path.realpath(r["path"])
                assert real.startswith(os.path.realpath(path)), r  # the checkout given
                results[version] = np.load(out)
                t = r["times"]
                total = sum(sum(v) for v in t.values())
                sums.setdefault(version, []).append(total)
                per = "  ".join(
                    f"{name} " + " ".join(f"{x:.3f}" for x in v) for name, v in t.items()
                )
                print(f"turn {turn} {version:>6}: {per}  | sum {total:.3f} s, "
                      f"load {os.getloadavg()[0]:.2f}", flush=True)  # fmt: skip
        if args.before:
            a, b = results["after"], results["before"]
            same_nan = bool(np.array_equal(np.isnan(a), np.isnan(b)))
            both = ~np.isnan(a) & ~np.isnan(b) & (b != 0)
            rel = float(np.max(np.abs(a[both] - b[both]) / np.abs(b[both])))
            ratios = [x / y for x, y in zip(sums["after"], sums["before"])]
            print("after / before, sum of the best times, by turn: "
                  + ", ".join(f"{x:.2f}" for x in ratios))  # fmt: skip
            print(f"results (rhat, ess, mcse of every edge): largest relative difference "
                  f"{rel:.1e}, NaN in the same places: {same_nan}")  # fmt: skip


if __name__ == "__main__":
    main()
