"""The frame-by-frame figure of a container being unloaded (private to :mod:`unload`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .._validation import check_positive_int
from ..exceptions import InvalidInputError
from .detection import DetectionModel, detection_params
from .results import UnloadResult


def plot_unloading(result: UnloadResult, steps: Sequence[int] | None = None, *, ncols: int = 4):
    """Frame-by-frame figure of a container being unloaded, seen from the door.

    Each panel shows the boxes (front view: x across, z up; nearer boxes drawn
    over farther ones, one patch per box) before one step: the box about to be
    taken out filled and outlined in red, the boxes that will move in that step
    outlined in orange (outlines drawn on top of every box), boxes moved in
    earlier steps hatched.

    Parameters
    ----------
    result : UnloadResult
        From :func:`unload` with ``record_frames=True``.
    steps : sequence of int, optional
        The steps to draw (default: up to 8 evenly spaced ones and the end).
    ncols : int, default 4

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    if not isinstance(result, UnloadResult) or result.frames is None:
        raise InvalidInputError(
            "plot_unloading needs an UnloadResult made with record_frames=True."
        )
    last = len(result.steps)
    if steps is None:
        steps = sorted({*np.linspace(0, max(last - 1, 0), min(last, 7)).round().astype(int), last})
    steps = [int(s) for s in steps]
    bad = [s for s in steps if not 0 <= s <= last]
    if bad:
        raise InvalidInputError(f"steps must lie in [0, {last}]; got {bad}.")
    ncols = check_positive_int(ncols, "ncols", minimum=1)
    nrows = math.ceil(len(steps) / ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(3.2 * ncols, 3.0 * nrows), squeeze=False, layout="constrained"
    )
    all_boxes = list(result.frames[0].values())
    lo = np.min([b.aabb[:3] for b in all_boxes], axis=0)
    hi = np.max([b.aabb[3:] for b in all_boxes], axis=0)
    for ax, s in zip(axes.ravel(), steps, strict=False):
        frame = result.frames[s]
        record = result.steps[s] if s < last else None
        earlier = {i for r in result.steps[:s] for i in r.moved}
        # painter's order: far (large y) first
        for i, box in sorted(frame.items(), key=lambda kv: -kv[1].position[1]):
            c = box.corners
            # silhouette of the box in the x-z plane: convex hull of its corners
            hull = _hull_2d(c[:, [0, 2]])
            chosen = record is not None and i == record.chosen
            moving = record is not None and i in record.moved
            ax.add_patch(
                Polygon(
                    hull,
                    closed=True,
                    facecolor="tab:red" if chosen else (0.80, 0.65, 0.45),
                    edgecolor="tab:orange" if moving else "0.3",
                    linewidth=2.0 if moving else 0.6,
                    hatch="///" if i in earlier else None,
                )
            )
        # outlines on top, so that boxes in front do not hide the chosen or moving ones
        if record is not None:
            for i, colour in [(m, "tab:orange") for m in record.moved] + [
                (record.chosen, "tab:red")
            ]:
                if i in frame:
                    hull = _hull_2d(frame[i].corners[:, [0, 2]])
                    ring = np.vstack([hull, hull[:1]])
                    ax.plot(ring[:, 0], ring[:, 1], color=colour, linewidth=1.8)
        ax.set_xlim(min(lo[0], -1.2), max(hi[0], 1.2))
        ax.set_ylim(min(lo[2], 0.0) - 0.05, hi[2] + 0.1)
        ax.set_aspect("equal")
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        if record is None:
            title = f"end: {len(frame)} left"
        else:
            title = f"step {s}: take {record.chosen}, {len(record.moved)} move"
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(steps) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"{result.policy}, {DetectionModel(**detection_params(result.detection)).label}: "
        f"{result.metrics()['damage']} boxes moved in {len(result.steps)} steps",
        fontsize=10,
    )
    return fig


def _hull_2d(points: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    return points[ConvexHull(points).vertices]
