"""The unloading study of ``docs/unloading.md`` (``prsr unload --report``): the table, the
sweeps over detection rate and pose noise, and their figures."""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .._validation import recorded_seed, seed_alias
from ..io import atomic_write_text
from ._unload_plot import plot_unloading
from .detection import DetectionModel
from .stats import format_ci, format_table
from .study import container_scenes, unload_containers
from .unload import POLICIES as ALL_POLICIES
from .unload import STAGES


def process_executor(jobs: int):
    """A process pool of ``jobs`` workers started with spawn; None for one job (serial)."""
    if jobs == 1:
        return None
    # spawn: pybullet and numba are not fork-safe once used
    return ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"))


#: Detection rates of the report's sweep (1.0 is perfect detection, 0.5 the table's
#: incomplete detection).
REPORT_RATES = (0.25, 0.5, 1.0)


#: Pose-noise levels s of the sweep: position std s metres, yaw std 150 s degrees,
#: size std s / 2 metres (s = 0.02 is the table's "noisy" detection).
REPORT_NOISE = (0.0, 0.02, 0.05)


def _noise_model(s: float):

    return DetectionModel(pos_noise=s, yaw_noise=150.0 * s, size_noise=s / 2)


def _sweep_plot(rows, policies, xs, xlabel, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.8), layout="constrained")
    for k, policy in enumerate(policies):
        pts = [rows[(policy, x)] for x in xs]
        mean = [p[0] for p in pts]
        err = [[p[0] - p[1] for p in pts], [p[2] - p[0] for p in pts]]
        # small horizontal offsets so the error bars do not hide each other
        dx = (k - (len(policies) - 1) / 2) * 0.008 * (max(xs) - min(xs))
        ax.errorbar([x + dx for x in xs], mean, yerr=err, marker="o", capsize=3, label=policy)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("damage: boxes moved per container")
    ax.set_title(title, fontsize=10)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


@seed_alias
def write_report(
    out: Path,
    *,
    containers: int,
    random_state,
    jobs: int,
    scene_options: dict,
    progress: bool,
    classifier=None,
    executor=None,
) -> dict:
    """Run the study of docs/unloading.md and write its tables and figures to ``out``.

    Every policy unloads every container under each detection model of the table
    (perfect, incomplete, noisy) and of the sweeps (:data:`REPORT_RATES`,
    :data:`REPORT_NOISE`).  Files: ``unload_report.md`` (tables),
    ``unload_report.json`` (every run), ``unload_damage_vs_rate.png``,
    ``unload_damage_vs_noise.png``, ``unload_frames.png``.  The containers run on
    ``executor`` when given (e.g. a Dask cluster's), else on ``jobs`` processes.
    ``random_state`` (int, or a Generator from which one int is drawn with
    ``integers(2**63)``; ``seed=`` is a deprecated alias) seeds the containers and
    the loops.  Returns the wall-clock seconds of its parts.
    """

    seed = recorded_seed(random_state)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # the report of docs/unloading.md: the paper's policies and its baselines, as
    # documented (the recommended policy has its own study, docs/decisions.md)
    POLICIES = tuple(p for p in ALL_POLICIES if not p.startswith("recommended"))
    out.mkdir(parents=True, exist_ok=True)
    clock = {}
    load_before = os.getloadavg()
    perfect, incomplete, noisy = DetectionModel(), DetectionModel(rate=0.5), _noise_model(0.02)
    table_models = [perfect, incomplete, noisy]
    sweep_models = [DetectionModel(rate=r) for r in REPORT_RATES if r not in (0.5, 1.0)]
    sweep_models += [_noise_model(s) for s in REPORT_NOISE if s not in (0.0, 0.02)]
    own = executor is None
    executor = process_executor(jobs) if own else executor
    try:
        t0 = time.perf_counter()
        scenes = container_scenes(
            containers, random_state=seed, scene_options=scene_options, executor=executor
        )
        clock["containers"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        study = unload_containers(
            scenes,
            POLICIES,
            table_models + sweep_models,
            random_state=seed,
            classifier=classifier,
            record_frames=True,
            executor=executor,
            progress=container_progress("unloading") if progress else None,
        )
        clock["unloading"] = time.perf_counter() - t0
    finally:
        if own and executor is not None:
            executor.shutdown()

    summary = study.summary()
    labels = [m.label for m in table_models]
    sizes = [sc.n for sc in scenes]
    lines = [
        f"{containers} containers of {min(sizes)}-{max(sizes)} boxes (seed {seed}, scene "
        f"options {scene_options or 'default'}); every policy unloads every container.",
        "",
        format_table([r for lab in labels for r in summary if r["detection"] == lab]),
        "",
        "Paired differences in damage (policy minus baseline on the same containers; "
        "mean and 95 % CI):",
        "",
        "| detection | policy | baseline | difference |",
        "|---|---|---|---|",
    ]
    pairs = [("payoff", "random"), ("payoff", "height"), ("payoff", "independent")]
    pairs += [("oracle", "payoff"), ("oracle", "random")]
    for lab in labels:
        for a, b in pairs:
            m, lo, hi = study.paired_difference("damage", a, b, lab)
            lines.append(f"| {lab} | {a} | {b} | {m:+.2f} [{lo:+.2f}, {hi:+.2f}] |")
    lines += [
        "",
        "Mean seconds per step by stage (perfect detection):",
        "",
        "| policy | " + " | ".join(STAGES) + " |",
        "|---|" + "---|" * len(STAGES),
    ]
    for r in summary:
        if r["detection"] == perfect.label:
            cells = " | ".join(f"{r['stages'][s]:.3f}" for s in STAGES)
            lines.append(f"| {r['policy']} | {cells} |")
    by = {(r["policy"], r["detection"]): r["damage"] for r in summary}
    rate_rows = {
        (p, x): by[(p, DetectionModel(rate=x).label)] for p in POLICIES for x in REPORT_RATES
    }
    noise_rows = {(p, x): by[(p, _noise_model(x).label)] for p in POLICIES for x in REPORT_NOISE}
    for title, rows, xs, name in (
        ("Damage against detection rate", rate_rows, REPORT_RATES, "rate"),
        ("Damage against pose noise s", noise_rows, REPORT_NOISE, "s [m]"),
    ):
        lines += ["", f"{title}:", "", f"| {name} | " + " | ".join(POLICIES) + " |"]
        lines.append("|---|" + "---|" * len(POLICIES))
        for x in xs:
            lines.append(
                f"| {x:g} | " + " | ".join(format_ci(rows[(p, x)], 1) for p in POLICIES) + " |"
            )
    payoff_steps = [s for r in study.select("payoff") for s in r.steps]
    sampled = [s for s in payoff_steps if s.info["method"] == "mcmc"]
    tested = [s.info["tested"] for r in study.select("oracle") for s in r.steps]
    lines += [
        "",
        f"Payoff decisions: {len(payoff_steps) - len(sampled)} exact, {len(sampled)} by the "
        f"sampler ({sum(not s.info['converged'] for s in sampled)} with split R-hat > 1.01 on "
        f"some edge). Oracle: {np.mean(tested):.2f} removal tests per step on average.",
        "",
        f"Runs that failed in the simulator: {len(study.failures)}.",
    ]
    lines += [f"- {f}" for f in study.failures]
    lines += [
        "",
        "Wall-clock seconds: "
        + ", ".join(f"{k} {v:.0f}" for k, v in clock.items())
        + f" ({jobs} processes); load average before {load_before[0]:.2f}, after "
        f"{os.getloadavg()[0]:.2f}.",
    ]
    title = f"{containers} containers, mean and 95 % CI"
    _sweep_plot(
        rate_rows,
        POLICIES,
        REPORT_RATES,
        "detection rate (share of the visible boxes detected)",
        out / "unload_damage_vs_rate.png",
        title,
    )
    _sweep_plot(
        noise_rows,
        POLICIES,
        REPORT_NOISE,
        "pose noise s: position std s m, yaw std 150 s deg, size std s/2 m",
        out / "unload_damage_vs_noise.png",
        title,
    )
    fig = plot_unloading(study.select("payoff", perfect.label)[0])
    fig.savefig(out / "unload_frames.png", dpi=110)
    plt.close(fig)
    atomic_write_text(out / "unload_report.md", "\n".join(lines) + "\n")
    atomic_write_text(out / "unload_report.json", json.dumps(study.to_dict(), indent=1))
    return clock


def container_progress(desc: str):
    """A tqdm progress bar over containers, on stderr."""

    return partial(tqdm, desc=desc, unit="container", file=sys.stderr)
