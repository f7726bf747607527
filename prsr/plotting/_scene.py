"""Figures: the scene in 3D, the support graph, marginals, the payoff matrix, the paper's plots.

matplotlib (and networkx) are imported inside the functions, so ``import prsr``
stays light and works on machines without a display.  Every function draws on
the ``ax`` it is given (or on a new figure) and returns the axes it drew on, so
figures compose: ``plot_marginals(M, ax=axes[0]); plot_support_graph(P, ax=axes[1])``.
Matrices follow the library's convention: ``M[i, j]`` is about object i
supporting object j.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .exceptions import InvalidInputError

__all__ = [
    "binned_mse",
    "plot_binned_mse",
    "plot_confusion_matrix",
    "plot_decision",
    "plot_marginals",
    "plot_payoff_matrix",
    "plot_scene",
    "plot_support_graph",
]

# Box faces as indices into Box.corners, whose order is (sx, sy, sz) in {-1, 1}^3
# with sz varying fastest.
_FACES = (
    (0, 1, 3, 2),  # x-
    (4, 5, 7, 6),  # x+
    (0, 1, 5, 4),  # y-
    (2, 3, 7, 6),  # y+
    (0, 2, 6, 4),  # z-
    (1, 3, 7, 5),  # z+
)


def _new_axes(ax, projection=None, figsize=(6.0, 5.0)):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    # Constrained layout clips the labels of 3D axes; keep it for 2D ones.
    fig = plt.figure(figsize=figsize, layout=None if projection else "constrained")
    return fig.add_subplot(projection=projection)


def _square_matrix(matrix, name: str) -> np.ndarray:
    arr = np.asarray(matrix, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise InvalidInputError(f"{name} must be a square (n, n) matrix; got shape {arr.shape}.")
    return arr


def _labels(labels, n: int, name: str = "labels") -> list[str]:
    if labels is None:
        return [str(k) for k in range(n)]
    labels = [str(v) for v in labels]
    if len(labels) != n:
        raise InvalidInputError(f"{name} must have one entry per object ({n}); got {len(labels)}.")
    return labels


def plot_scene(
    boxes,
    points=None,
    point_box=None,
    costs=None,
    chosen: int | None = None,
    labels=None,
    ax=None,
    max_points: int = 8000,
    cmap: str = "viridis",
):
    """Draw boxes in 3D with the point cloud, coloured by expected cost.

    Parameters
    ----------
    boxes : sequence of Box
    points : array_like of shape (N, 3), optional
        The scene's point cloud.
    point_box : array_like of shape (N,), optional
        Index of the box each point hit (-1: container); box points are then
        drawn dark and container points light, else all by depth.
    costs : array_like of shape (n,), optional
        Expected cost per box (Eq. 13); boxes are coloured by it with a colour bar.
    chosen : int, optional
        Index of the chosen box, drawn with a thick red outline and labelled.
    labels : sequence of str, optional
        Box names written at the box centres (default: indices).
    ax : mpl_toolkits.mplot3d.Axes3D, optional
    max_points : int, default 8000
        At most this many points are drawn (an evenly strided subset: deterministic).
    cmap : str, default "viridis"

    Returns
    -------
    Axes3D
        One ``Poly3DCollection`` per box in ``ax.collections`` (in box order),
        followed by the points' scatter if any.
    """
    import matplotlib as mpl
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    boxes = list(boxes)
    n = len(boxes)
    names = _labels(labels, n)
    if costs is not None:
        costs = np.asarray(costs, dtype=np.float64)
        if costs.shape != (n,):
            raise InvalidInputError(f"costs must have shape ({n},); got {costs.shape}.")
    if chosen is not None and not 0 <= int(chosen) < n:
        raise InvalidInputError(f"chosen must be a box index in [0, {n}); got {chosen}.")

    ax = _new_axes(ax, projection="3d", figsize=(7.0, 6.0))
    colormap = mpl.colormaps[cmap]
    norm = None
    if costs is not None:
        top = max(1.0, float(np.nanmax(costs))) if n else 1.0
        norm = mpl.colors.Normalize(vmin=0.0, vmax=top)

    corners_all = []
    for k, box in enumerate(boxes):
        corners = box.corners
        corners_all.append(corners)
        faces = [corners[list(f)] for f in _FACES]
        face = colormap(norm(costs[k])) if costs is not None else (0.78, 0.62, 0.42, 1.0)
        is_chosen = chosen is not None and k == int(chosen)
        poly = Poly3DCollection(
            faces,
            facecolors=[(*face[:3], 0.6)],
            edgecolors="red" if is_chosen else "0.25",
            linewidths=2.5 if is_chosen else 0.6,
            label=names[k],
        )
        ax.add_collection3d(poly)
        text = f"{names[k]}\n(chosen)" if is_chosen else names[k]
        ax.text(
            *box.position,
            text,
            ha="center",
            va="center",
            fontsize=9,
            zorder=10,
            color="red" if is_chosen else "black",
            bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none", "pad": 1.0},
        )

    extent = [np.concatenate(corners_all)] if corners_all else []
    if points is not None:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        step = max(1, int(np.ceil(len(pts) / max_points))) if len(pts) else 1
        idx = np.arange(0, len(pts), step)
        if len(idx):
            sub = pts[idx]
            if point_box is not None:
                pb = np.asarray(point_box).reshape(-1)[idx]
                # Points on boxes dark, on the container light: the box colours carry the costs.
                colours = np.where((pb >= 0)[:, None], (0.1, 0.1, 0.1, 0.35), (0.6,) * 3 + (0.12,))
            else:
                colours = mpl.colormaps["Greys"](0.4 + 0.5 * _unit(sub[:, 1]))
                colours[:, 3] = 0.3
            ax.scatter(
                sub[:, 0],
                sub[:, 1],
                sub[:, 2],
                s=0.5,
                c=colours,
                depthshade=False,
                label="point cloud",
            )
            extent.append(sub)

    if extent:
        allpts = np.concatenate(extent)
        lo, hi = allpts.min(axis=0), allpts.max(axis=0)
        span = np.maximum(hi - lo, 1e-3)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(span)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    # Look from the door (y = 0) towards the back wall, slightly from above.
    ax.view_init(elev=20, azim=-110)
    if costs is not None:
        sm = mpl.cm.ScalarMappable(norm=norm, cmap=colormap)
        ax.figure.colorbar(sm, ax=ax, shrink=0.6, pad=0.1, label="expected cost")
    return ax


def _unit(x: np.ndarray) -> np.ndarray:
    span = x.max() - x.min()
    return (x - x.min()) / span if span > 0 else np.zeros_like(x)


def plot_support_graph(
    matrix,
    labels=None,
    threshold: float = 0.5,
    min_probability: float = 0.05,
    pos=None,
    edge_labels: bool | None = None,
    ax=None,
):
    """Draw support probabilities as a directed graph (networkx).

    An edge i -> j is drawn for every ``matrix[i, j] >= min_probability``; its
    width and opacity grow with the probability, and it is solid when
    ``matrix[i, j] >= threshold`` and dashed below, as in the paper's Fig. 2.

    Parameters
    ----------
    matrix : array_like of shape (n, n)
        ``matrix[i, j]`` = probability that object i supports object j (P or
        the posterior marginals); the diagonal is ignored.
    labels : sequence of str, optional
    threshold : float, default 0.5
    min_probability : float, default 0.05
        Edges below this are not drawn.
    pos : dict or array_like of shape (n, 2), optional
        Node positions (e.g. the boxes' x and z, a front view); default a circle.
    edge_labels : bool, optional
        Write the probability on each edge; default when n <= 6.
    ax : Axes, optional

    Returns
    -------
    Axes
        One ``FancyArrowPatch`` per drawn edge in ``ax.patches``; the graph
        itself is ``ax.support_graph`` (a ``networkx.DiGraph`` with edge
        attribute ``probability``).
    """
    import networkx as nx

    M = _square_matrix(matrix, "matrix")
    n = M.shape[0]
    names = _labels(labels, n)
    if not 0.0 <= threshold <= 1.0 or not 0.0 <= min_probability <= 1.0:
        raise InvalidInputError(
            f"threshold and min_probability must be in [0, 1]; got {threshold}, {min_probability}."
        )
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    for i in range(n):
        for j in range(n):
            if i != j and M[i, j] >= min_probability and M[i, j] > 0:
                graph.add_edge(i, j, probability=float(M[i, j]))

    if pos is None:
        layout = nx.circular_layout(graph) if n > 1 else {0: np.zeros(2)}
    elif isinstance(pos, Mapping):
        layout = {k: np.asarray(pos[k], dtype=float) for k in range(n)}
    else:
        arr = np.asarray(pos, dtype=np.float64)
        if arr.shape != (n, 2):
            raise InvalidInputError(f"pos must have shape ({n}, 2); got {arr.shape}.")
        layout = {k: arr[k] for k in range(n)}

    ax = _new_axes(ax)
    nx.draw_networkx_nodes(
        graph, layout, ax=ax, node_color="#f2d7a6", edgecolors="0.2", node_size=600
    )
    nx.draw_networkx_labels(graph, layout, labels=dict(enumerate(names)), ax=ax, font_size=9)
    for style, keep in (("solid", lambda p: p >= threshold), ("dashed", lambda p: p < threshold)):
        edges = [(i, j) for i, j, p in graph.edges(data="probability") if keep(p)]
        if not edges:
            continue
        probs = np.array([graph.edges[e]["probability"] for e in edges])
        nx.draw_networkx_edges(
            graph,
            layout,
            edgelist=edges,
            ax=ax,
            width=0.5 + 3.0 * probs,
            alpha=list(0.25 + 0.75 * probs),
            style=style,
            arrows=True,
            arrowsize=14,
            node_size=600,
            connectionstyle="arc3,rad=0.12",
        )
    if edge_labels is None:
        edge_labels = n <= 6
    if edge_labels and graph.number_of_edges():
        nx.draw_networkx_edge_labels(
            graph,
            layout,
            ax=ax,
            font_size=7,
            connectionstyle="arc3,rad=0.12",
            edge_labels={(i, j): f"{p:.2f}" for i, j, p in graph.edges(data="probability")},
        )
    ax.set_title(f"support graph (solid: p ≥ {threshold:g}, dashed: below)", fontsize=10)
    ax.set_axis_off()
    ax.support_graph = graph
    return ax


def oblique_layout(boxes, depth: float = 0.35) -> dict:
    """2D node positions from box centres: the view from the door, depth receding.

    x across and z up as seen from the door, with the depth y drawn receding up
    and to the right (a cabinet projection: ``depth`` x y at 30 degrees), so boxes
    one behind the other do not land on the same spot.

    >>> from prsr import Box
    >>> pos = oblique_layout([Box((1, 1, 1), (0, 0, 0.5)), Box((1, 1, 1), (0, 2, 0.5))])
    >>> tuple(round(float(v), 3) for v in pos[0]), tuple(round(float(v), 3) for v in pos[1])
    ((0.0, 0.5), (0.606, 0.85))
    """
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    return {
        k: (b.position[0] + depth * c * b.position[1], b.position[2] + depth * s * b.position[1])
        for k, b in enumerate(boxes)
    }


def plot_decision(boxes, decision, points=None, labels=None, threshold: float = 0.5, fig=None):
    """A decision in two panels: the scene in 3D and the support graph, same box names.

    Left, :func:`plot_scene`: the boxes coloured by expected cost, the chosen one
    outlined in red, the cloud if given.  Right, :func:`plot_support_graph` of the
    posterior marginals laid out by box position (x across, z up: the view from
    the door, depth receding: :func:`oblique_layout`), solid where the marginal is
    at least ``threshold``.

    Parameters
    ----------
    boxes : sequence of Box, length n
    decision : prsr.Decision
        Its ``expected_costs``, ``action`` and ``posterior.marginals``
        (``marginals[i, j]`` = P(i supports j)) are drawn; P(best) goes in the title
        when known.
    points : array_like of shape (N, 3), optional
    labels : sequence of str, optional
        Box names, written in both panels (default: indices).
    threshold : float, default 0.5
    fig : matplotlib Figure, optional
        Drawn on (default: a new 14 x 6 inch figure).

    Returns
    -------
    Figure
        ``fig.axes`` holds the 3D axes, its colour bar, then the graph's axes
        (whose ``support_graph`` is the drawn ``networkx.DiGraph``).  Save it with
        ``fig.savefig(path)``: PNG, PDF or SVG by the path's extension.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from prsr import Box, decide
    >>> boxes = [Box((0.6, 0.4, 0.4), (0, 1, 0.2)), Box((0.6, 0.4, 0.4), (0, 1, 0.6))]
    >>> fig = plot_decision(boxes, decide([[0, 0.9], [0.01, 0]]), labels=["A", "B"])
    >>> sorted(t.get_text() for t in fig.axes[-1].texts if t.get_text() in ("A", "B"))
    ['A', 'B']
    >>> list(fig.axes[-1].support_graph.edges)
    [(0, 1)]
    """
    import matplotlib.pyplot as plt

    boxes = list(boxes)
    names = _labels(labels, len(boxes))
    if fig is None:
        fig = plt.figure(figsize=(14, 6))
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    plot_scene(
        boxes, points, costs=decision.expected_costs, chosen=decision.action, labels=names, ax=ax3d
    )
    chosen = names[int(decision.action)]
    title = f"remove {chosen} first (expected cost {decision.expected_costs[decision.action]:.3f}"
    prob = getattr(decision, "prob_chosen_best", None)
    if prob is not None:
        title += f", P(best) {prob:.2f}"
    ax3d.set_title(title + ")", fontsize=10)
    ax = fig.add_subplot(1, 2, 2)
    plot_support_graph(
        decision.posterior.marginals,
        labels=names,
        pos=oblique_layout(boxes),
        threshold=threshold,
        ax=ax,
    )
    ax.set_title(
        f"posterior support relations, seen from the door (solid: p ≥ {threshold:g})",
        fontsize=10,
    )
    return fig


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
    arr = _square_matrix(M, "M").copy()
    n = arr.shape[0]
    names = _labels(labels, n)
    np.fill_diagonal(arr, np.nan)
    ax = _new_axes(ax)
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

    from .posterior import argmin_cost

    probs = np.asarray(payoff.probabilities, dtype=np.float64)
    costs = np.asarray(payoff.costs, dtype=np.float64)
    if costs.ndim != 2 or probs.shape != (costs.shape[0],):
        raise InvalidInputError(
            f"payoff must have probabilities (q',) and costs (q', n); got {probs.shape} and "
            f"{costs.shape}."
        )
    n = costs.shape[1]
    names = _labels(labels, n)
    expected = probs @ costs
    order = np.argsort(-probs, kind="stable")[:max_worlds]
    data = np.vstack([costs[order], expected[None, :]])
    rows = [f"w{k + 1}  p={probs[k]:.3f}" for k in order] + ["expected cost"]
    if len(order) < len(probs):
        rows[-2] += f"  (+{len(probs) - len(order)} more)"
    ax = _new_axes(ax, figsize=(3.5 + 0.6 * n, 1.5 + 0.3 * len(rows)))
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
    counts = _square_matrix(cm, "cm")
    if np.any(counts < 0):
        raise InvalidInputError("cm must hold non-negative counts.")
    names = _labels(labels, counts.shape[0])
    totals = counts.sum(axis=1, keepdims=True)
    rates = np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)
    ax = _new_axes(ax, figsize=(4.5, 3.8))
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
