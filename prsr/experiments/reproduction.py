"""The reduced and full reproduction of the paper's experiments (``prsr evaluate``)."""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .._validation import check_flag, recorded_seed, seed_alias
from ..exceptions import InvalidInputError, ModelFileError
from ..learning.model_file import load_default_classifier, save_classifier
from ..learning.training import train_classifier
from ..scene.incomplete import PROTOCOLS
from ..scene.simulated import derive_seed
from ..scene.support import true_costs
from ..sim.batch import generate_scenes
from ._report import fig4_figure, fig6_figure, markdown_report
from ._reproduction_steps import piles_step, progress_bar, registration_step, serial_numba
from .evaluation import CRITERIA, default_makers, recommended_makers
from .isets import evaluate_sets, sets_from_scene
from .paired_stats import compare_makers
from .paper import (
    MOCKUP_OPTIONS,
    PAPER_REAL,
    REAL_BOX_TYPES,
    REAL_TRAINING_LAYOUT,
    real_configuration_experiment,
    real_configuration_scene,
    simulated_experiment,
)

#: Settings of :func:`reproduce`: the full run and the reduced one (``small=True``).
REPRODUCTION_SETTINGS = {
    "full": {
        "sim_test_scenes": 50,
        "sim_num_sets": 493,
        "sim_train_scenes": 40,
        "sim_train_sets_per_scene": 5,
        "sim_layout": {},
        "real_train_scenes": 20,
        "registration_noise": [[0.01, 2.0], [0.02, 5.0], [0.04, 10.0]],
        "registration_draws": 10,
        "piles": 5,
        "pile_registration": [0.02, 5.0, 0.02],
        "pile_sensor": {},
        "classifier_options": {},
    },
    "small": {
        "sim_test_scenes": 4,
        "sim_num_sets": 40,
        "sim_train_scenes": 6,
        "sim_train_sets_per_scene": 5,
        "sim_layout": {},
        "real_train_scenes": 6,
        "registration_noise": [[0.02, 5.0]],
        "registration_draws": 2,
        "piles": 2,
        "pile_registration": [0.02, 5.0, 0.02],
        "pile_sensor": {"resolution": [320, 240]},
        "classifier_options": {"param_grid": {"C": [1.0, 10.0], "gamma": [0.01, 0.1]}, "cv": 3},
    },
}


_SCENE_STREAMS = {"sim_test": 1, "sim_train": 2, "real_train": 3}


def scene_seeds(seed: int, stream: str, count: int) -> list[int]:
    """Seeds of the scenes of one stream of the reproduction (disjoint streams).

    Derived with :func:`prsr.sim.derive_seed` from (``seed``, stream, k), reduced
    to 63 bits so that they fit int64 arrays.

    >>> scene_seeds(0, "sim_test", 2) == scene_seeds(0, "sim_test", 2) != scene_seeds(
    ...     0, "sim_train", 2)
    True
    """

    return [derive_seed(seed, _SCENE_STREAMS[stream], k) % 2**63 for k in range(count)]


def _metadata_seeds(meta) -> set[int]:
    """Every integer listed under a key naming seeds anywhere in a model's metadata."""
    found: set[int] = set()
    if isinstance(meta, Mapping):
        for key, value in meta.items():
            if "seed" in str(key).lower():
                values = value if isinstance(value, (list, tuple)) else [value]
                found.update(int(v) for v in values if isinstance(v, (int, np.integer)))
            found |= _metadata_seeds(value)
    elif isinstance(meta, (list, tuple)):
        for value in meta:
            found |= _metadata_seeds(value)
    return found


def _options_key(options: Mapping) -> str:
    """A short digest of simulator options: cached scenes are kept per option set."""

    text = json.dumps(dict(options), sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:10]


@seed_alias
def reproduce(
    out_dir,
    *,
    small: bool = False,
    settings: Mapping | None = None,
    random_state=0,
    classifier: str = "auto",
    protocol: str = "both",
    processes: int | None = None,
    quiet: bool = False,
    executor=None,
    recommended: bool = False,
) -> dict:
    """Run the paper's section V.B experiments and write the numbers and figures.

    Steps: (1) the simulated evaluation (Fig. 4): test configurations of 30-40
    cartons, never used in training, ``sim_num_sets`` incomplete sets of 5; (2)
    the real configuration rebuilt (Fig. 6): a classifier trained on
    configurations of 10-20 cartons of its four sizes in the mock-up container,
    every set of r = 3, 4, 5 of its 7 boxes; (3) Fig. 6 on ``piles`` piles drawn in
    advance (:func:`prsr.sim.piles.accepted_piles`: kept by their cost structure
    only), scanned by another sensor than the training scenes', every set of r =
    3, 4, 5 of every pile, once with the exact boxes and once with registration
    errors in pose and size (``pile_registration``: position m, yaw degrees, size m).

    Parameters
    ----------
    out_dir : path
        Receives ``results.json``, ``results.md``, ``figures/eval_fig4.png``,
        ``figures/eval_fig4_local.png``, ``figures/eval_fig6.png``,
        ``figures/eval_fig6_piles.png``, and the simulated scenes under ``cache/``
        (a rerun reuses them).
    small : bool, default False
        The reduced run of :data:`REPRODUCTION_SETTINGS` (a minute or two).
    settings : mapping, optional
        Overrides of the chosen :data:`REPRODUCTION_SETTINGS` entries (e.g.
        ``{"sim_test_scenes": 10}``; ``sim_layout`` holds simulator options of the
        simulated scenes, default the paper's 30-40 cartons of two sizes).
    random_state : int or numpy.random.Generator, default 0
        Seeds every scene, set draw, classifier and the random decision maker: an
        int, recorded in ``results.json`` as ``settings.seed``, or a Generator, from
        which one int is drawn (``integers(2**63)``) and used and recorded in the
        same way.  ``seed=`` is a deprecated alias.
    classifier : {"auto", "default", "train"}, default "auto"
        Classifier of the simulated evaluation: the shipped default model, one
        trained here on ``sim_train_scenes`` fresh configurations, or "auto" (the
        default model where it loads, else train).
    protocol : {"random", "local", "both"}, default "both"
        The incomplete sets of the simulated evaluation: random detected boxes (the
        paper's), local ones (a detected box and its 4 nearest detected neighbours,
        :mod:`prsr.scene.local_sets`), or both on the same test scenes.  A classifier
        trained here is trained on sets of the same kind.  Results of the local sets
        are under ``simulated_local`` and in ``figures/eval_fig4_local.png``.
    processes : int, optional
        Simulation worker processes (default: the number of cores).
    quiet : bool, default False
        No progress bars.
    executor : concurrent.futures.Executor, optional
        Simulates the scenes instead of a process pool (e.g. a Dask cluster's
        ``client.get_executor()``); ``processes`` must then be None.
    recommended : bool, default False
        Also evaluate the recommended decision maker in the simulated evaluation,
        as it is and without unseen load
        (:func:`prsr.experiments.evaluation.recommended_makers`), after the paper's
        makers: their numbers do not change.

    Returns
    -------
    dict
        What ``results.json`` holds.
    """

    seed = recorded_seed(random_state)
    if classifier not in ("auto", "default", "train"):
        raise InvalidInputError(
            f"classifier must be 'auto', 'default' or 'train'; got {classifier!r}."
        )
    if protocol not in (*PROTOCOLS, "both"):
        raise InvalidInputError(f"protocol must be 'random', 'local' or 'both'; got {protocol!r}.")
    protocols = PROTOCOLS if protocol == "both" else (protocol,)
    small, quiet = check_flag(small, "small"), check_flag(quiet, "quiet")
    preset = REPRODUCTION_SETTINGS["small" if small else "full"]
    unknown = sorted(set(settings or {}) - set(preset))
    if unknown:
        raise InvalidInputError(
            f"unknown settings {unknown}; valid: {sorted(preset)} (REPRODUCTION_SETTINGS)."
        )
    settings = {**preset, **(settings or {})}
    recommended = check_flag(recommended, "recommended")
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    timing: dict[str, float] = {}

    def scenes(stream, count, options):
        seeds = scene_seeds(seed, stream, count)
        return generate_scenes(
            seeds,
            options,
            processes=processes,
            executor=executor,
            cache_dir=out / "cache" / f"{stream}-{_options_key(options)}",
            progress=progress_bar(quiet, f"simulating {stream} scenes", len(seeds)),
        )

    # (1) the simulated evaluation, for each kind of incomplete set
    default_clf = None
    if classifier in ("auto", "default"):
        try:
            default_clf = load_default_classifier()
        except (ModelFileError, FileNotFoundError):
            if classifier == "default":
                raise
    train, test, simulated = None, None, {}
    for kind in protocols:
        tag = "" if kind == "random" else f"_{kind}"
        t0 = time.perf_counter()
        if default_clf is not None:
            clf, source = default_clf, "default model"
        else:
            if train is None:
                train = scenes("sim_train", settings["sim_train_scenes"], settings["sim_layout"])
            clf, source = (
                train_classifier(
                    train,
                    random_state=seed,
                    pairs="sets",
                    sets_per_scene=settings["sim_train_sets_per_scene"],
                    protocol=kind,
                    **settings["classifier_options"],
                ),
                "trained",
            )
            save_classifier(
                clf, out / f"classifier-simulated{tag}.skops", metadata={"training": clf.training_}
            )
        timing[f"simulated{tag}: classifier"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        if test is None:
            test = scenes("sim_test", settings["sim_test_scenes"], settings["sim_layout"])
            timing["simulated: test scenes"] = time.perf_counter() - t0
            t0 = time.perf_counter()
        used = {
            "metadata": getattr(clf, "metadata_", None),
            "training": getattr(clf, "training_", None),
        }
        overlap = _metadata_seeds(used) & {s.seed for s in test}
        if overlap:
            raise InvalidInputError(
                f"test scenes {sorted(overlap)} were used to train the classifier; pass "
                "another seed or classifier='train'."
            )
        with serial_numba():
            sim = simulated_experiment(
                test,
                clf,
                num_sets=settings["sim_num_sets"],
                protocol=kind,
                random_state=seed,
                progress=progress_bar(
                    quiet, f"deciding (simulated, {kind} sets)", settings["sim_num_sets"]
                ),
                extra_makers=recommended_makers(clf) if recommended else None,
            )
        fig4_figure(sim, out / "figures" / f"eval_fig4{tag}.png", kind)
        timing[f"simulated{tag}: evaluation"] = time.perf_counter() - t0
        simulated[f"simulated{tag}"] = {
            "protocol": kind,
            "classifier": {"source": source, **getattr(clf, "training_", {})},
            "scene_seeds": [s.seed for s in test],
            "summary": sim.summary(),
            "paired": compare_makers(sim, random_state=seed),
            "binned": {
                crit: {
                    name: dict(
                        zip(
                            ("edges", "mse", "counts"), (a.tolist() for a in sim.binned(crit, name))
                        )
                    )
                    for name in sim.makers
                }
                for crit in CRITERIA
            },
            "sets": sim.to_dict(),
        }

    # (2) the real configuration, rebuilt
    t0 = time.perf_counter()
    real_train = scenes(
        "real_train", settings["real_train_scenes"], {**MOCKUP_OPTIONS, **REAL_TRAINING_LAYOUT}
    )
    real_clf = train_classifier(real_train, random_state=seed, **settings["classifier_options"])
    save_classifier(
        real_clf,
        out / "classifier-real.skops",
        metadata={"training": real_clf.training_, "box_types": [list(t) for t in REAL_BOX_TYPES]},
    )
    timing["real: classifier"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    pile = real_configuration_scene(random_state=seed)
    with serial_numba():
        per_size = real_configuration_experiment(pile, real_clf, random_state=seed)
        full = evaluate_sets(
            sets_from_scene(pile, [range(len(pile.boxes))], pile.seed),
            default_makers(real_clf, seed),
        )
    fig6_figure(pile, per_size, out / "figures" / "eval_fig6.png")
    timing["real: evaluation"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    registration = registration_step(pile, real_clf, settings, seed)
    timing["real: registration errors"] = time.perf_counter() - t0

    # (3) Fig. 6 on piles nobody tuned: drawn in advance, kept by their cost structure
    piles_result = piles_step(settings, seed, real_clf, out, timing)

    results = {
        "settings": {
            "small": small,
            "seed": seed,
            "protocol": protocol,
            **({"recommended": True} if recommended else {}),
            **settings,
        },
        **simulated,
        "real": {
            "classifier": {
                "training": getattr(real_clf, "training_", {}),
                "best_params": dict(real_clf.best_params_),
            },
            "true_costs": true_costs(pile.support).tolist(),
            "support": pile.support.astype(int).tolist(),
            "all_pairs_classifier": full.classifier_summary(),
            "per_size": {
                str(r): {
                    "summary": ev.summary(),
                    "paired": compare_makers(ev, random_state=seed),
                }
                for r, ev in per_size.items()
            },
            "worst_mse": {
                "SVM+payoff": max(ev.mse("SVM+payoff") for ev in per_size.values()),
                "random": max(ev.mse("random") for ev in per_size.values()),
                "random_expected": max(
                    float(ev.random_expected.mean()) for ev in per_size.values()
                ),
            },
            "registration_errors": registration,
            "paper": PAPER_REAL,
        },
        **({"piles": piles_result} if piles_result is not None else {}),
        "timing_s": timing,
    }
    (out / "results.json").write_text(json.dumps(results, indent=1, default=float))
    (out / "results.md").write_text(markdown_report(results))
    return results
