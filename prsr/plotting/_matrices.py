"""Figures of matrices and of the paper's results: marginals, the payoff matrix, a confusion
matrix, the binned MSE of Fig. 6."""

from collections.abc import Mapping, Sequence

import numpy as np

from ..exceptions import InvalidInputError
from ..inference.posterior import argmin_cost
from ._common import matrix_labels, new_axes, square_matrix


def _heatmap(ax, data, row_labels, col_labels, fmt, cmap, vmin, vmax, annotate, cbar_label):
    im = ax.imshow(data, cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto")
    ax.set_xticks(range(data.shape[1]), labels=col_labels)
    ax.set_yticks(range(data.shape[0]), labels=row_labels)
    if annotate:
        mid = (vmin + vmax) / 2.0
        for (r, c), v in np.ndenumerate(data):
            if np.isnan(v):
                continue
            ax.text(
                c,
                r,
                fmt(v),
                ha="center",
                va="center",
                fontsize=8,
                color="white" if v > mid else "black",
            )
    ax.figure.colorbar(im, ax=ax, label=cbar_label)
    return im


def plot_marginals(
    M,
    labels=None,
    ax=None,
    title: str = "posterior support marginals",
    annotate: bool | None = None,
    cmap: str = "Blues",
):
    """Heat map of a support matrix (marginals or P), rows supporting columns.

    Parameters
    ----------
    M : array_like of shape (n, n)
        ``M[i, j]`` = probability that object i supports object j; the diagonal
        is left blank.
    labels : sequence of str, optional
    ax : Axes, optional
    title : str
    annotate : bool, optional
        Write each value in its cell; default when n <= 12.
    cmap : str, default "Blues"

    Returns
    -------
    Axes
        The image is ``ax.images[0]``; its array holds M with a NaN diagonal.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> ax = plot_marginals([[0, 0.8], [0.1, 0]], labels=["A", "B"])
    >>> [t.get_text() for t in ax.texts]  # off-diagonal cells, row by row
    ['0.80', '0.10']
    >>> plt.close(ax.figure)
    """
    arr = square_matrix(M, "M").copy()
    n = arr.shape[0]
    names = matrix_labels(labels, n)
    np.fill_diagonal(arr, np.nan)
    ax = new_axes(ax)
    _heatmap(
        ax,
        arr,
        names,
        names,
        lambda v: f"{v:.2f}",
        cmap,
        0.0,
        1.0,
        n <= 12 if annotate is None else annotate,
        "P(row supports column)",
    )
    ax.set_xlabel("supported object j")
    ax.set_ylabel("supporting object i")
    ax.set_title(title, fontsize=10)
    return ax


def plot_payoff_matrix(payoff, labels=None, max_worlds: int = 20, ax=None):
    """The paper's Table II as a heat map: costs of each action in the likeliest worlds.

    Rows are consistent worlds sorted by probability (the ``max_worlds`` likeliest;
    their probability in the row label), columns the actions "remove j first",
    cells the cost c_ij (Eq. 11).  A last row gives the expected cost of each
    action over *all* worlds (Eq. 13), with the minimum (the decision, Eq. 12)
    outlined.

    Parameters
    ----------
    payoff : PayoffMatrix
        Anything with ``.probabilities`` (q',) and ``.costs`` (q', n), such as
        :func:`prsr.exact.payoff_matrix`'s result.
    labels : sequence of str, optional
    max_worlds : int, default 20
    ax : Axes, optional

    Returns
    -------
    Axes
        ``ax.images[0]`` holds the shown costs with the expected-cost row last.
    """
    import matplotlib.patches as mpatches

    if not (hasattr(payoff, "probabilities") and hasattr(payoff, "costs")):
        raise InvalidInputError(
            f"payoff must be a prsr.PayoffMatrix (prsr.payoff_matrix(P)); got "
            f"{type(payoff).__name__}."
        )
    probs = np.asarray(payoff.probabilities, dtype=np.float64)
    costs = np.asarray(payoff.costs, dtype=np.float64)
    if costs.ndim != 2 or probs.shape != (costs.shape[0],):
        raise InvalidInputError(
            f"payoff must have probabilities (q',) and costs (q', n); got {probs.shape} and "
            f"{costs.shape}."
        )
    n = costs.shape[1]
    names = matrix_labels(labels, n)
    expected = probs @ costs
    order = np.argsort(-probs, kind="stable")[:max_worlds]
    data = np.vstack([costs[order], expected[None, :]])
    rows = [f"w{k + 1}  p={probs[k]:.3f}" for k in order] + ["expected cost"]
    if len(order) < len(probs):
        rows[-2] += f"  (+{len(probs) - len(order)} more)"
    ax = new_axes(ax, figsize=(3.5 + 0.6 * n, 1.5 + 0.3 * len(rows)))
    _heatmap(
        ax,
        data,
        rows,
        names,
        lambda v: f"{v:.0f}" if float(v).is_integer() else f"{v:.2f}",
        "Oranges",
        0.0,
        max(1.0, n - 1.0),
        True,
        "cost (objects supported)",
    )
    ax.axhline(len(order) - 0.5, color="black", linewidth=1.5)
    best = argmin_cost(expected)
    ax.add_patch(
        mpatches.Rectangle(
            (best - 0.5, len(order) - 0.5),
            1,
            1,
            fill=False,
            edgecolor="red",
            linewidth=2.5,
            label="decision",
        )
    )
    ax.set_xlabel("action: remove this object first")
    ax.set_title(
        f"payoff matrix: {len(probs)} consistent worlds, decision: remove {names[best]}",
        fontsize=10,
    )
    return ax


def plot_confusion_matrix(
    cm, labels: Sequence[str] = ("SUPP", "¬SUPP"), ax=None, title: str | None = None
):
    """Confusion matrix with counts and row percentages, as in the paper's Fig. 5.

    Parameters
    ----------
    cm : array_like of shape (k, k)
        ``cm[a, p]`` = number of instances of actual class a predicted as p.
    labels : sequence of str, default ("SUPP", "¬SUPP")
    ax : Axes, optional
    title : str, optional

    Returns
    -------
    Axes
        The image holds the row-normalised rates; each cell's text is
        ``"count\\nrate%"``.

    Examples
    --------
    The paper's Fig. 5a:

    >>> import matplotlib.pyplot as plt
    >>> ax = plot_confusion_matrix([[145, 40], [50, 351]])
    >>> ax.texts[0].get_text().split()
    ['145', '78.4%']
    >>> plt.close(ax.figure)
    """
    counts = square_matrix(cm, "cm")
    if np.any(counts < 0):
        raise InvalidInputError("cm must hold non-negative counts.")
    names = matrix_labels(labels, counts.shape[0])
    totals = counts.sum(axis=1, keepdims=True)
    rates = np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)
    ax = new_axes(ax, figsize=(4.5, 3.8))
    im = ax.imshow(rates, cmap="Greens", vmin=0.0, vmax=1.0)
    for (a, p), c in np.ndenumerate(counts):
        ax.text(
            p,
            a,
            f"{c:.0f}\n{100 * rates[a, p]:.1f}%",
            ha="center",
            va="center",
            color="white" if rates[a, p] > 0.5 else "black",
        )
    ax.set_xticks(range(len(names)), labels=names)
    ax.set_yticks(range(len(names)), labels=names)
    ax.set_xlabel("predicted class")
    ax.set_ylabel("actual class")
    ax.figure.colorbar(im, ax=ax, label="share of actual class")
    if title:
        ax.set_title(title, fontsize=10)
    return ax


def binned_mse(criterion, chosen_costs, min_costs, bins=10, range=None):
    """MSE(cost) (Eq. 14) of the sets falling in each bin of a criterion.

    Parameters
    ----------
    criterion : array_like of shape (s,)
        One value per incomplete set (the classifier's success rate, BER or
        average entropy on that set).
    chosen_costs : array_like of shape (s,)
        DMC: true cost of the box the decision maker chose in each set.
    min_costs : array_like of shape (s,)
        MPC: minimum true cost in each set.
    bins : int or sequence of float, default 10
        Number of equal-width bins, or the bin edges.
    range : (float, float), optional
        Range of the equal-width bins; default the criterion's range.

    Returns
    -------
    edges : ndarray of shape (b + 1,)
    mse : ndarray of shape (b,)
        Mean of (DMC - MPC)^2 over the sets in each bin; NaN for empty bins.
    counts : ndarray of shape (b,)
        Number of sets per bin.

    Examples
    --------
    >>> edges, mse, counts = binned_mse([0.1, 0.2, 0.9], [1, 3, 0], [0, 1, 0], bins=2,
    ...                                 range=(0, 1))
    >>> mse.tolist(), counts.tolist()
    ([2.5, 0.0], [2, 1])
    """
    x = np.asarray(criterion, dtype=np.float64).reshape(-1)
    dmc = np.asarray(chosen_costs, dtype=np.float64).reshape(-1)
    mpc = np.asarray(min_costs, dtype=np.float64).reshape(-1)
    if not (x.shape == dmc.shape == mpc.shape):
        raise InvalidInputError(
            "criterion, chosen_costs and min_costs need one value per set; got lengths "
            f"{x.size}, {dmc.size}, {mpc.size}."
        )
    if not np.all(np.isfinite(x)):
        raise InvalidInputError("criterion must be finite for every set.")
    edges = np.histogram_bin_edges(x, bins=bins, range=range)
    # Right-closed last bin, as numpy.histogram does.
    which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    inside = (x >= edges[0]) & (x <= edges[-1])
    sq = (dmc - mpc) ** 2
    counts = np.bincount(which[inside], minlength=len(edges) - 1)
    sums = np.bincount(which[inside], weights=sq[inside], minlength=len(edges) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mse = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return edges, mse, counts


def plot_binned_mse(
    criterion,
    chosen_costs: Mapping[str, Sequence[float]],
    min_costs,
    bins=10,
    range=None,
    xlabel: str = "classifier success rate",
    axes=None,
):
    """The paper's Fig. 4: MSE(cost) per bin of a criterion, with the sets per bin below.

    Parameters
    ----------
    criterion : array_like of shape (s,)
        Per-set value of the criterion (success rate, BER or average entropy).
    chosen_costs : mapping of str to array_like of shape (s,)
        For each decision maker (its name is the line's label), the true cost
        of the box it chose in each set (DMC).
    min_costs : array_like of shape (s,)
        Minimum true cost in each set (MPC).
    bins, range
        As in :func:`binned_mse`.
    xlabel : str
    axes : (Axes, Axes), optional
        Where to draw the MSE lines and the histogram.

    Returns
    -------
    (Axes, Axes)
        The MSE axes (one line per decision maker, in ``ax.lines``) and the
        histogram axes (one bar per bin: the percentage of sets).
    """
    if not isinstance(chosen_costs, Mapping) or not chosen_costs:
        raise InvalidInputError(
            "chosen_costs must map decision-maker names to per-set chosen costs, e.g. "
            "{'SVM+payoff': dmc_svm, 'random': dmc_random}."
        )
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(
            2,
            1,
            sharex=True,
            figsize=(5.5, 4.5),
            gridspec_kw={"height_ratios": [3, 1]},
            layout="constrained",
        )
    ax_mse, ax_hist = axes
    edges = counts = None
    for name, dmc in chosen_costs.items():
        edges, mse, counts = binned_mse(criterion, dmc, min_costs, bins=bins, range=range)
        centres = 0.5 * (edges[:-1] + edges[1:])
        ax_mse.plot(centres, mse, marker="o", label=str(name))
    ax_mse.set_ylabel("MSE(cost)")
    ax_mse.set_ylim(bottom=0)
    ax_mse.legend(fontsize=8)
    ax_mse.grid(alpha=0.3)
    share = 100.0 * counts / max(1, counts.sum())
    ax_hist.bar(edges[:-1], share, width=np.diff(edges), align="edge", color="0.6", edgecolor="0.3")
    ax_hist.set_ylabel("% of sets")
    ax_hist.set_xlabel(xlabel)
    return ax_mse, ax_hist
