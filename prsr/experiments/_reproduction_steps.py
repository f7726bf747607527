"""Two steps of :func:`~prsr.experiments.reproduction.reproduce`: registration errors, piles.

Private to :mod:`prsr.experiments.reproduction`, kept apart so that each file reads as
one piece: the context manager that runs numba serially on the small sets, the progress
bars, the registration-error runs on the rebuilt real configuration, and Fig. 6 on the
piles drawn in advance.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from functools import partial

import numba
import numpy as np
from tqdm import tqdm

from .._validation import check_random_state
from ..scene.support import true_costs
from ..sim.piles import PILE_ACCEPTANCE, PILE_SENSOR, accepted_piles
from ._report import fig6_piles_figure
from .paired_stats import compare_makers
from .paper import piles_experiment, real_configuration_experiment


def progress_bar(quiet: bool, desc: str, total: int | None = None):
    if quiet:
        return None

    return partial(tqdm, desc=desc, total=total, leave=False)


@contextmanager
def serial_numba():
    """Run numba's parallel kernels on one thread for the duration (restored after).

    The sets hold at most 7 boxes, where exact inference takes well under a
    millisecond serially; its parallel kernel then costs more in thread start-up
    than it saves, hundreds of times more on a loaded machine (measured 0.27 s
    against 0.5 ms per 5-box set at load average 8 on 2 cores).
    """

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def registration_step(pile, real_clf, settings, seed) -> list[dict]:
    """The real configuration with registration errors: ``registration_draws`` runs each."""
    registration = []
    draws = check_random_state(seed)
    for position_sigma, yaw_sigma in settings["registration_noise"]:
        with serial_numba():
            runs = [
                real_configuration_experiment(
                    pile,
                    real_clf,
                    registration_noise=(position_sigma, yaw_sigma),
                    random_state=draws,
                )
                for _ in range(settings["registration_draws"])
            ]
        registration.append(
            {
                "position_sigma": position_sigma,
                "yaw_sigma": yaw_sigma,
                "draws": len(runs),
                "per_size": {
                    str(r): {
                        name: {
                            "mse": float(np.mean([run[r].mse(name) for run in runs])),
                            "correct_rate": float(
                                np.mean([run[r].correct_rate(name) for run in runs])
                            ),
                        }
                        for name in runs[0][r].makers
                    }
                    for r in runs[0]
                },
            }
        )
    return registration


def piles_step(settings, seed, real_clf, out, timing) -> dict | None:
    """Fig. 6 on ``settings["piles"]`` accepted piles (None without piles); adds to ``timing``."""
    t0 = time.perf_counter()
    if not settings["piles"]:
        return None
    sensor = {**PILE_SENSOR, **settings["pile_sensor"]}
    drawn = accepted_piles(random_state=seed, count=settings["piles"], **sensor)
    piles = [scene for _, scene, _ in drawn]
    timing["piles: simulation"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    conditions = {
        "exact boxes": (0.0, 0.0, 0.0),
        "registration errors": tuple(settings["pile_registration"]),
    }
    piles_result = {
        "acceptance_rule": PILE_ACCEPTANCE,
        "sensor": sensor,
        "piles": [
            {
                "candidate": k,
                "seed": int(scene.seed),
                "true_costs": true_costs(scene.support).tolist(),
                "support": scene.support.astype(int).tolist(),
                "points": len(scene.points),
                **record,
            }
            for k, scene, record in drawn
        ],
        "conditions": {},
    }
    for name, noise in conditions.items():
        with serial_numba():
            per = piles_experiment(piles, real_clf, registration=noise, random_state=seed)
        piles_result["conditions"][name] = {
            "registration": list(noise),
            "per_size": {
                str(r): {
                    "summary": ev.summary(),
                    "paired": compare_makers(ev, random_state=seed),
                    "per_pile_mse": {
                        m: [ev.subset(ev.scene == p.seed).mse(m) for p in piles] for m in ev.makers
                    },
                }
                for r, ev in per.items()
            },
        }
        if name == "registration errors":
            fig6_piles_figure(per, out / "figures" / "eval_fig6_piles.png", len(piles), noise)
    timing["piles: evaluation"] = time.perf_counter() - t0
    return piles_result
