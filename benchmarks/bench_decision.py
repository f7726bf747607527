"""One decision of a 26-box detected set, this checkout against another, side by side.

Issue 16's target "one decision < 0.5 s on two cores" is sampler time (features and
classifier 0.03 s). For each version, in its own child process (imports and numba
compilation first, not timed), the first scan of ``generate_scene(SEED, min_boxes=35,
max_boxes=35)`` (26 detected boxes) is decided ``--repeat`` times (seeds 0..repeat-1)
by the recommended maker and by the paper's payoff maker with the sampler's defaults,
and the payoff maker, where the checkout has it, with ``settle=5`` (stop once the best
box's expected cost is 5 MCSEs below the runner-up's).  ``settle`` reads the posterior's
own expected costs, the payoff maker's; the recommended maker decides on other costs
(unseen load, a tie window and heights), so it is not timed with it.  The versions
take turns, ``--turns`` times, so that both see about the same load; each line gives
the load average.

Run: ``python benchmarks/bench_decision.py [--before DIR] [--repeat 5] [--turns 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

_CHILD = """
import json, sys, time, warnings
import numpy as np
warnings.simplefilter("ignore")
import prsr
from prsr.policies import PayoffDecisionMaker, recommended
from prsr.sim import generate_scene
from prsr.inference import SamplerOptions
repeat = int(sys.argv[1])
scene = generate_scene(0, min_boxes=35, max_boxes=35)
boxes = [scene.boxes[i] for i in scene.detectable]
makers = {"recommended": lambda **o: recommended(**o),
          "payoff": lambda **o: PayoffDecisionMaker(**o)}
options = {"defaults": {}}
if "settle" in SamplerOptions.__dataclass_fields__:
    options["settle=5"] = {"settle": 5.0}
for name, make in makers.items():
    for label, opts in options.items():
        if name == "recommended" and opts:
            continue
        maker = make(**opts)
        maker.choose(boxes, scene.points, random_state=0)  # compile / load, this size
        times, actions = [], []
        for k in range(repeat):
            t0 = time.perf_counter()
            actions.append(int(maker.choose(boxes, scene.points, random_state=k).action))
            times.append(time.perf_counter() - t0)
        print(json.dumps(dict(path=prsr.__file__, maker=name, options=label, n=len(boxes),
                              times=times, actions=actions)), flush=True)
"""

# As in bench_mcmc: drop an editable install's import hook so PYTHONPATH picks the checkout.
_UNHOOK = (
    "import sys; sys.meta_path[:] = [f for f in sys.meta_path "
    "if not getattr(f, '__module__', '').startswith('__editable__')]\n"
)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", help="checkout of the old code to time side by side")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--turns", type=int, default=2)
    args = parser.parse_args(argv)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    versions = [("after", here)] + ([("before", args.before)] if args.before else [])
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        for turn in range(args.turns):
            for version, path in versions:
                env = dict(os.environ, PYTHONPATH=path, PYTHONDONTWRITEBYTECODE="1",
                           NUMBA_CACHE_DIR=os.path.join(tmp, version))  # fmt: skip
                out = subprocess.run([sys.executable, "-c", _UNHOOK + _CHILD, str(args.repeat)],
                                     cwd=tmp, env=env, capture_output=True, text=True,
                                     check=True)  # fmt: skip
                for line in out.stdout.splitlines():
                    r = json.loads(line)
                    real = os.path.realpath(r["path"])
                    assert real.startswith(os.path.realpath(path)), r  # the checkout given
                    t = sorted(r["times"])
                    print(f"turn {turn} {version:>6} {r['maker']:>11} {r['options']:>8}: "
                          f"n = {r['n']}, median {t[len(t) // 2]:.3f} s, min {t[0]:.3f} s, "
                          f"max {t[-1]:.3f} s over {len(t)}, boxes {r['actions']}, "
                          f"load {os.getloadavg()[0]:.2f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
