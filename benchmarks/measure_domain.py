"""What the default model's training scenes look like: tilts and cloud density.

The out-of-domain warnings of ``prsr decide`` (:mod:`prsr._domain`) compare a scene
with the training data of the classifier.  The model's metadata record the
simulator settings but not the settled scenes, so this script re-creates scenes
with those settings (layout, settling, scan; no ground truth, which the statistics
do not need) and prints, per scene, the fraction of boxes tilted more than
``prsr._domain.TILT_DEGREES`` from lying flat and the cloud's angular spacing
relative to the sensor's pixel pitch (``prsr._domain.angular_spacing_ratio``), also
for the same scene scanned with a tenth of the pixels and with 10x the pixels
(sqrt(10) times fewer or more columns and rows).

    .venv/bin/python benchmarks/measure_domain.py --scenes 20
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from prsr._domain import TILT_DEGREES, angular_spacing_ratio, box_tilts, training_domain
from prsr._validation import check_random_state
from prsr.classifier import load_default_classifier
from prsr.exceptions import SimulationError
from prsr.sim import SimulationOptions, draw_layout, scan, settle


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    meta = load_default_classifier().metadata_
    domain = training_domain(meta)
    opts = SimulationOptions.from_dict(meta["data"]["params"])
    res = opts.sensor.resolution
    dense = (round(res[0] * 10**0.5), round(res[1] * 10**0.5))
    sparse = (round(res[0] / 10**0.5), round(res[1] / 10**0.5))
    print(f"load average {os.getloadavg()[0]:.2f}; sensor {res}, scans {sparse} and {dense}")
    print(f"{'seed':>4} {'boxes':>5} {'tilted':>7} {'max tilt':>8} {'points':>6} "
          f"{'ratio':>6} {'1/10 px':>8} {'10x px':>7}")  # fmt: skip
    fractions, ratios, sparser, denser = [], [], [], []
    seed = args.seed
    while len(fractions) < args.scenes:
        boxes = draw_layout(check_random_state(seed), opts.container, opts.layout)
        try:
            settled = settle(boxes, container=opts.container, physics=opts.physics)
        except SimulationError:
            seed += 1
            continue
        # as generate_scene: boxes that fell out of the door are not part of the scene
        kept = [
            b for k, b in enumerate(settled.boxes) if not (k in settled.outside and b.aabb[5] < 0)
        ]
        tilts = box_tilts(kept)
        points, _ = scan(kept, random_state=seed, container=opts.container, sensor=opts.sensor)
        clouds = [points] + [
            scan(kept, random_state=seed, container=opts.container,
                 sensor=opts.sensor.replace(resolution=r))[0]
            for r in (sparse, dense)
        ]  # fmt: skip
        row = [angular_spacing_ratio(p, domain) for p in clouds]
        fractions.append(float(np.mean(tilts > TILT_DEGREES)))
        ratios.append(row[0]), sparser.append(row[1]), denser.append(row[2])
        print(f"{seed:>4} {len(kept):>5} {fractions[-1]:>7.3f} {tilts.max():>8.1f} "
              f"{len(points):>6} {row[0]:>6.3f} {row[1]:>8.3f} {row[2]:>7.3f}")  # fmt: skip
        seed += 1
    for name, v in (("tilted fraction", fractions), ("spacing ratio", ratios),
                    ("1/10 pixels", sparser), ("10x pixels", denser)):  # fmt: skip
        print(f"{name:>16}: min {min(v):.3f}  mean {np.mean(v):.3f}  max {max(v):.3f}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
