"""Statistics of the experiments: means with Student-t confidence intervals, paired
differences, and their formatting."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats

from ..exceptions import InvalidInputError
from ._checks import real_in_range


def mean_ci(values, confidence: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student-t confidence interval of the mean.

    Parameters
    ----------
    values : array_like of shape (m,)
        One value per container (independent draws).
    confidence : float in (0, 1), default 0.95

    Returns
    -------
    mean, low, high : float
        ``mean -/+ t_{(1+confidence)/2, m-1} * s / sqrt(m)``; the bounds are NaN
        for fewer than two values, equal to the mean when all values agree.

    Examples
    --------
    >>> mean, low, high = mean_ci([1.0, 2.0, 3.0])
    >>> mean, round(low, 3), round(high, 3)  # 2 -/+ 4.303 * 1 / sqrt(3)
    (2.0, -0.484, 4.484)
    """

    confidence = real_in_range("confidence", confidence, low=0.0, high=1.0, low_open=True)
    if confidence >= 1.0:
        raise InvalidInputError(f"confidence must be below 1; got {confidence}.")
    x = np.asarray(values, dtype=np.float64).reshape(-1)
    if not len(x):
        raise InvalidInputError("mean_ci needs at least one value; got none.")
    mean = float(x.mean())
    if len(x) < 2:
        return mean, math.nan, math.nan
    half = float(stats.t.ppf(0.5 + confidence / 2, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
    return mean, mean - half, mean + half


def format_ci(triple, digits: int) -> str:
    mean, lo, hi = triple
    if math.isnan(lo):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def format_table(rows: Sequence[dict]) -> str:
    """A Markdown table of :meth:`UnloadStudy.summary` rows.

    Columns: detection, policy, containers, damage (distinct boxes moved), sum of
    their displacements (m), steps, unreachable boxes -- each a mean with its 95 %
    confidence interval in brackets -- and the mean seconds per step.

    Examples
    --------
    >>> row = {"detection": "perfect", "policy": "height", "containers": 2,
    ...        "damage": (1.0, 0.0, 2.0), "displacement_sum": (0.5, 0.1, 0.9),
    ...        "steps": (3.0, 3.0, 3.0), "unreachable": (0.0, 0.0, 0.0),
    ...        "seconds_per_step": (0.25, 0.2, 0.3)}
    >>> format_table([row]).splitlines()[2].split(" | ")[2:5]
    ['2', '1.0 [0.0, 2.0]', '0.50 [0.10, 0.90]']
    """
    lines = [
        "| detection | policy | containers | damage (boxes moved) | displacement sum [m] "
        "| steps | unreachable | s / step |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['detection']} | {r['policy']} | {r['containers']} | "
            f"{format_ci(r['damage'], 1)} | {format_ci(r['displacement_sum'], 2)} | "
            f"{format_ci(r['steps'], 1)} | {format_ci(r['unreachable'], 1)} | "
            f"{r['seconds_per_step'][0]:.2f} |"
        )
    return "\n".join(lines)
