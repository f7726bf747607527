"""How long ``prsr decide`` takes from a cold start, as a user runs it.

Run: ``python benchmarks/bench_cli_decide.py [--repeats 5] [--before CHECKOUT]``.

The scene is the first scan of a 35-box container (``prsr.sim.generate_scene(0)``),
its 26 visible boxes detected, written as a scene file and a PLY cloud (18,947 points).
Each repeat runs ``prsr decide SCENE --points CLOUD --quiet`` in a fresh Python process
(imports, the classifier's loading, numba's cache, the decision, the report), with this
checkout and, given ``--before``, with another one, in turns (the order alternating).
Prints the wall-clock seconds (median, min), the paired ratio, whether torch was
imported (``prsr decide`` needs none), and whether the reports are the same but for
their timings.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

# An editable install's import hook would load the installed prsr whatever PYTHONPATH
# says; the child drops it, so that PYTHONPATH picks the checkout to time.
_CHILD = """
import sys
sys.meta_path[:] = [f for f in sys.meta_path
                    if not getattr(f, '__module__', '').startswith('__editable__')]
import prsr
from prsr.cli import main
code = main(["decide", sys.argv[1], "--points", sys.argv[2], "--quiet", "--out", sys.argv[3]])
print(prsr.__file__, "torch" in sys.modules, code)
"""


def _timings(report: dict) -> dict:
    """The report without its timing fields (they differ from run to run)."""
    if isinstance(report, dict):
        return {k: _timings(v) for k, v in report.items() if k != "seconds"}
    if isinstance(report, list):
        return [_timings(v) for v in report]
    return report


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--before", help="another checkout, timed in turns with this one")
    args = parser.parse_args(argv)

    from prsr.io import Scene, save_points, save_scene
    from prsr.sim import generate_scene

    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    versions = [("this checkout", here)] + ([("before", args.before)] if args.before else [])
    print(
        f"python {platform.python_version()}, {os.cpu_count()} cores, load average "
        f"{tuple(round(x, 1) for x in os.getloadavg())}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        scan = generate_scene(0, min_boxes=35, max_boxes=35)
        boxes = [scan.boxes[i] for i in scan.detectable]
        scene, cloud = os.path.join(tmp, "scene.json"), os.path.join(tmp, "cloud.ply")
        save_scene(scene, Scene(ids=tuple(f"b{k}" for k in range(len(boxes))), boxes=tuple(boxes)))
        save_points(cloud, scan.points)
        times = {name: [] for name, _ in versions}
        seen = {}
        for k in range(args.repeats):
            for name, path in versions if k % 2 == 0 else versions[::-1]:
                out = os.path.join(tmp, f"{k}-{len(times[name])}-{name}.json")
                env = dict(os.environ, PYTHONPATH=path, PYTHONDONTWRITEBYTECODE="1")
                t0 = time.perf_counter()
                done = subprocess.run([sys.executable, "-c", _CHILD, scene, cloud, out],
                                      env=env, cwd=tmp, capture_output=True, text=True,
                                      check=True)  # fmt: skip
                times[name].append(time.perf_counter() - t0)
                file, torch, code = done.stdout.split()
                assert os.path.realpath(file).startswith(os.path.realpath(path)), file
                with open(out) as f:
                    seen[name] = (torch, code, _timings(json.load(f)))
    print(f"prsr decide on {len(boxes)} boxes and {len(scan.points)} points, fresh process:")
    for name, _ in versions:
        t = times[name]
        print(f"  {name}: median {statistics.median(t):.2f} s, min {min(t):.2f} s over "
              f"{len(t)}; torch imported: {seen[name][0]}; exit {seen[name][1]}")  # fmt: skip
    if args.before:
        ratio = [a / b for a, b in zip(times["this checkout"], times["before"])]
        same = seen["this checkout"][2] == seen["before"][2]
        print(f"  paired ratio median {statistics.median(ratio):.2f} (range {min(ratio):.2f}-"
              f"{max(ratio):.2f}), faster in {sum(r < 1 for r in ratio)} of {len(ratio)}; "
              f"the same report but for its timings: {same}")  # fmt: skip
    print(f"load average at the end: {tuple(round(x, 1) for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
