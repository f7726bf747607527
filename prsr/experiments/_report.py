"""Figures and the markdown report of a reproduction (private to :mod:`reproduction`)."""

from __future__ import annotations

import numpy as np

from ..plotting import plot_scene
from .evaluation import CRITERIA, Evaluation
from .paired_stats import comparison_table
from .paper import PAPER_REAL


def fig4_figure(ev: Evaluation, path, protocol: str = "random") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        2,
        3,
        figsize=(15, 4.8),
        sharex="col",
        gridspec_kw={"height_ratios": [3, 1]},
        layout="constrained",
    )
    for col, (criterion, tag) in enumerate(zip(CRITERIA, "abc")):
        ax_mse, _ = ev.plot(criterion, axes=(axes[0, col], axes[1, col]))
        ax_mse.set_title(f"({tag}) MSE(cost) by {CRITERIA[criterion][0]}")
    fig.suptitle(f"Simulated evaluation: {ev.num_sets} {protocol} incomplete sets of 5 boxes")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig6_axes(ax, ax2, x, sizes) -> None:
    """Ticks, labels, grid and legends of a Fig. 6c pair: MSE (ax) and correct rate (ax2)."""
    for a, ylabel in ((ax, "MSE(cost)"), (ax2, "correct selections (%)")):
        a.set_xticks(x, [f"r = {r}" for r in sizes])
        a.set_ylabel(ylabel)
        a.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, loc="upper left")
    ax2.legend(fontsize=7, loc="lower left", framealpha=0.9)
    ax2.set_ylim(0, 105)


def fig6_figure(scene, results: dict[int, Evaluation], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(15, 4.6), layout="constrained")
    ax3d = fig.add_subplot(1, 3, 1, projection="3d")
    labels = [str(k + 1) for k in range(len(scene.boxes))]
    plot_scene(scene.boxes, scene.points, scene.point_box, labels=labels, ax=ax3d)
    ax3d.view_init(elev=15, azim=-95)
    ax3d.set_title("(a, b) rebuilt configuration and its scan")
    sizes = sorted(results)
    makers = results[sizes[0]].makers
    width = 0.8 / len(makers)
    ax = fig.add_subplot(1, 3, 2)
    ax2 = fig.add_subplot(1, 3, 3)
    for k, name in enumerate(makers):
        x = np.arange(len(sizes)) + (k - (len(makers) - 1) / 2) * width
        ax.bar(x, [results[r].mse(name) for r in sizes], width, label=name)
        ax2.bar(x, [100 * results[r].correct_rate(name) for r in sizes], width, label=name)
    x = np.arange(len(sizes))
    ax.plot(
        x,
        [results[r].random_expected.mean() for r in sizes],
        "k_",
        ms=30,
        mew=2,
        label="random (expected)",
    )
    paper = PAPER_REAL["correct_rate"]
    ax2.plot(
        x,
        [100 * paper.get(r, np.nan) for r in sizes],
        "r_",
        ms=30,
        mew=2,
        label="paper, SVM+payoff",
    )
    _fig6_axes(ax, ax2, x, sizes)
    ax.set_title("(c) MSE(cost), all sets of r of the 7 boxes")
    ax2.set_title("correct selections (minimum true cost)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: Where the paper's numbers are quoted, what in them does not add up (issue 15).
PAPER_INCONSISTENCIES = (
    "The paper's Fig. 5a data set holds 913 not-SUPP and 457 SUPP pairs, exactly 2 : 1, "
    "which suggests subsampled not-SUPP pairs (the paper does not say so); its 1370 pairs "
    "are not a multiple of the 20 ordered pairs of a 5-box set; Fig. 5a shows 586 "
    "validation pairs where 30 % of 1370 is 411; its Fig. 6 rates 90.5 %, 81 % and 62 % "
    "are 19/21, 17/21 and 13/21 while there are 35, 35 and 21 sets of r = 3, 4, 5."
)


def _simulated_markdown(sim: dict) -> list[str]:
    kind = sim.get("protocol", "random")
    lines = [f"## Simulated evaluation, {kind} sets ({sim['summary']['sets']} sets of 5 boxes)\n"]
    share = sim["summary"]["transitive_truth_share"]
    lines.append(
        "| decision maker | MSE(cost) | correct selections | MSE(cost), the "
        f"{100 * share:.1f} % of sets with transitive ground truth |"
    )
    lines.append("|---|---|---|---|")
    for name, m in sim["summary"]["makers"].items():
        lines.append(
            f"| {name} | {m['mse']:.3f} | {100 * m['correct_rate']:.1f} % | "
            f"{m['mse_transitive_truth']:.3f} |"
        )
    lines.append(
        f"| random, closed-form expectation | {sim['summary']['random_expected_mse']:.3f} | | |"
    )
    c = sim["summary"]["classifier"]
    if c:
        lines.append(
            f"\nClassifier ({sim['classifier'].get('source', '?')}) on the {c['pairs']} pairs of "
            f"these sets ({c['supp_pairs']} SUPP, {100 * c['supp_pairs'] / max(1, c['pairs']):.1f}"
            f" %): SUPP {100 * c['supp_success']:.1f} %, not-SUPP "
            f"{100 * c['not_supp_success']:.1f} % correct at P > 0.5, pooled BER "
            f"{c['pooled_balanced_error_rate']:.3f}; per set: mean success "
            f"rate {c['mean_set_success_rate']:.3f}, mean BER "
            f"{c['mean_set_balanced_error_rate']:.3f}, mean average entropy "
            f"{c['mean_set_average_entropy']:.3f} nats."
        )
    if sim.get("paired"):
        lines.append(
            "\nPaired comparisons, set by set (difference of squared cost gaps; percentile "
            "bootstrap CI over the sets; sign test on the sets where the two differ; Wilcoxon "
            "signed-rank test without the ties):\n"
        )
        lines.append(comparison_table(sim["paired"]))
    return lines


def fig6_piles_figure(results: dict[int, Evaluation], path, count: int, noise) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = sorted(results)
    makers = results[sizes[0]].makers
    width = 0.8 / len(makers)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    x = np.arange(len(sizes))
    for k, name in enumerate(makers):
        xs = x + (k - (len(makers) - 1) / 2) * width
        ax.bar(xs, [results[r].mse(name) for r in sizes], width, label=name)
        ax2.bar(xs, [100 * results[r].correct_rate(name) for r in sizes], width, label=name)
    ax.plot(x, [results[r].random_expected.mean() for r in sizes], "k_", ms=30, mew=2,
            label="random (expected)")  # fmt: skip
    paper = PAPER_REAL["correct_rate"]
    ax2.plot(x, [100 * paper.get(r, np.nan) for r in sizes], "r_", ms=30, mew=2,
             label="paper, SVM+payoff")  # fmt: skip
    _fig6_axes(ax, ax2, x, sizes)
    pos, yaw, size = noise
    fig.suptitle(
        f"Fig. 6c on {count} drawn piles, 640 x 480 sensor, registration errors "
        f"{100 * pos:.0f} cm / {yaw:.0f} deg / size {100 * size:.0f} cm (sd)"
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _per_size_table(per: dict) -> list[str]:
    """Rows of MSE / correct rate per set size r for every maker, beside the paper's rate."""
    makers = list(next(iter(per.values()))["summary"]["makers"])
    lines = [
        "| r | sets | " + " | ".join(f"{m} MSE / correct" for m in makers) + " | paper |",
        "|---" * (len(makers) + 3) + "|",
    ]
    for r, entry in per.items():
        s = entry["summary"]["makers"]
        cells = [f"{s[m]['mse']:.3f} / {100 * s[m]['correct_rate']:.1f} %" for m in makers]
        paper = PAPER_REAL["correct_rate"].get(int(r))
        lines.append(
            f"| {r} | {entry['summary']['sets']} | "
            + " | ".join(cells)
            + (f" | {100 * paper:.1f} % |" if paper is not None else " | |")
        )
    return lines


def _piles_markdown(piles: dict) -> list[str]:
    rule = piles["acceptance_rule"]
    lines = [
        f"\n## Fig. 6 on {len(piles['piles'])} drawn piles (7 cartons of 4 sizes)\n",
        "Acceptance rule (fixed before any pile was evaluated): largest true cost >= "
        f"{rule['min_largest_cost']}, random's expected MSE(cost) over the sets of r = 5 in "
        f"[{rule['random_mse_r5'][0]}, {rule['random_mse_r5'][1]}], every box detected, at rest "
        f"as drawn. Sensor: {piles['sensor']['resolution'][0]} x "
        f"{piles['sensor']['resolution'][1]} at {tuple(piles['sensor']['camera_position'])}, "
        f"pitch {piles['sensor']['camera_pitch']}.\n",
        "| pile | candidate | true costs | random's expected MSE, r = 5 |",
        "|---|---|---|---|",
    ]
    for k, p in enumerate(piles["piles"]):
        lines.append(
            f"| {k + 1} | {p['candidate']} | {p['true_costs']} | {p['random_mse_r5']:.3f} |"
        )
    for name, cond in piles["conditions"].items():
        pos, yaw, size = cond["registration"]
        lines.append(
            f"\n### {name} (sd: position {100 * pos:.0f} cm, yaw {yaw:.0f} deg, size "
            f"{100 * size:.0f} cm)\n"
        )
        per = cond["per_size"]
        lines.extend(_per_size_table(per))
        worst = {
            m: max(max(entry["per_pile_mse"][m]) for entry in per.values())
            for m in ("SVM+payoff", "random")
        }
        lines.append(
            f"\nWorst-case MSE(cost) over piles and r: SVM+payoff {worst['SVM+payoff']:.3f} "
            f"(paper ~0.5), random {worst['random']:.3f} (paper ~3.5)."
        )
        for r, entry in per.items():
            lines.append(
                f"\nPaired comparisons, the {entry['summary']['sets']} sets of r = {r} of all "
                "piles (subsets of a few piles: not independent draws):\n"
            )
            lines.append(comparison_table(entry["paired"]))
    return lines


def markdown_report(results: dict) -> str:
    lines = []
    for key in ("simulated", "simulated_local"):
        if key in results:
            lines.extend(_simulated_markdown(results[key]))
            lines.append("")
    real = results["real"]
    lines.append("\n## Real configuration, rebuilt (7 boxes, 4 sizes)\n")
    lines.extend(_per_size_table(real["per_size"]))
    for r, entry in real["per_size"].items():
        if entry.get("paired"):
            lines.append(
                f"\nPaired comparisons on the {entry['summary']['sets']} sets of r = {r} (all "
                "subsets of one pile: the sets are not independent draws, so these tests "
                "describe this pile only):\n"
            )
            lines.append(comparison_table(entry["paired"]))
    w = real["worst_mse"]
    lines.append(
        f"\nWorst-case MSE(cost) over r: SVM+payoff {w['SVM+payoff']:.3f} (paper ~0.5), "
        f"random {w['random']:.3f} (paper ~3.5; closed-form expectation "
        f"{w['random_expected']:.3f})."
    )
    if real.get("registration_errors"):
        lines.append(
            "\nWith registration errors (the boxes the makers see are perturbed; truth "
            "unchanged), mean correct selections over the draws:\n"
        )
        names = ("SVM+payoff", "independent", "height")
        lines.append("| position / yaw error (sd) | draws | r | " + " | ".join(names) + " |")
        lines.append("|---" * (len(names) + 3) + "|")
        for entry in real["registration_errors"]:
            for r, per in entry["per_size"].items():
                cells = [f"{100 * per[m]['correct_rate']:.1f} %" for m in names]
                lines.append(
                    f"| {100 * entry['position_sigma']:.0f} cm / {entry['yaw_sigma']:.0f} deg | "
                    f"{entry['draws']} | {r} | " + " | ".join(cells) + " |"
                )
    if results.get("piles"):
        lines.extend(_piles_markdown(results["piles"]))
    lines.append(f"\nNote on the paper's numbers: {PAPER_INCONSISTENCIES}")
    t = results["timing_s"]
    lines.append("\nWall time (s): " + ", ".join(f"{k} {v:.0f}" for k, v in t.items()))
    return "\n".join(lines) + "\n"
