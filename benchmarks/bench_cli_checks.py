"""How long the command line takes to refuse bad input, from a cold start.

Each case runs ``python -m prsr ...`` as a fresh process (imports included, as a
user sees it), ``--repeats`` times; prints the best and median wall-clock
seconds, the child's user CPU seconds, its peak memory, and the one line it
printed.  For scale, the same is measured for ``prsr --version`` (the start-up
floor).  The cases are those of ``tests/test_cli_checks.py``, where each used to
run the classifier, the simulator or inference first (issue 11).

Run:  .venv/bin/python benchmarks/bench_cli_checks.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _grid_scene(path: Path, n: int, size: float = 0.1) -> str:
    step = size * 1.1
    nx, ny = int(2.2 // step), int(3.9 // step)
    boxes = [
        {
            "id": f"b{k}",
            "size": [size] * 3,
            "position": [
                -1.1 + step * (k % nx + 0.5),
                step * ((k // nx) % ny + 0.5),
                size * (k // (nx * ny) + 0.5),
            ],
        }
        for k in range(n)
    ]
    path.write_text(json.dumps({"schema": "prsr.scene/1", "boxes": boxes}))
    return str(path)


def _cases(d: Path) -> dict:
    cloud = d / "cloud.npy"
    np.save(cloud, np.random.default_rng(0).uniform([-1, 0, 0], [1, 4, 2], (20_000, 3)))
    (d / "taken").write_text("a file\n")
    big, two = _grid_scene(d / "s.json", 2000), _grid_scene(d / "t.json", 2)
    refused = ["--out", "/proc/r.json"]
    return {
        "prsr --version (start-up floor)": ["--version"],
        "decide, 2000 boxes with a cloud": ["decide", big, "--points", str(cloud)],
        "decide, --out /proc/r.json": ["decide", two, "--points", str(cloud), *refused],
        "train --C 0 (data to simulate)": ["train", "--data", str(d / "new"), "--C", "0"],
        "train --data FILE": ["train", "--data", str(d / "taken")],
        "simulate --out FILE": ["simulate", "--scenes", "1", "--out", str(d / "taken")],
        "unload, 1000 boxes": ["unload", "--min-boxes", "1000", "--max-boxes", "1000"],
        "unload --model missing": ["unload", "--model", str(d / "missing.skops")],
    }


def _run(argv):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "prsr", *argv], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    user = after.ru_utime - before.ru_utime
    return wall, user, after.ru_maxrss, proc


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; load average before {os.getloadavg()[0]:.2f}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        cases = _cases(Path(tmp))
        print(f"{'case':<34}{'best s':>8}{'median s':>10}{'user s':>8}  exit  line")
        for name, argv in cases.items():
            walls, users = [], []
            for _ in range(args.repeats):
                wall, user, _rss, proc = _run(argv)
                walls.append(wall)
                users.append(user)
            line = (proc.stderr or proc.stdout).strip().splitlines()
            print(
                f"{name:<34}{min(walls):>8.2f}{statistics.median(walls):>10.2f}"
                f"{statistics.median(users):>8.2f}  {proc.returncode:>4}  "
                f"{(line[0] if line else '')[:70]}"
            )
    print(f"load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
