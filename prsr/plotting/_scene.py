"""Figures of a scene: the boxes in 3D, the support graph, a decision."""

from collections.abc import Mapping

import numpy as np

from .._validation import check_decision
from ..exceptions import InvalidInputError
from ..scene import check_boxes
from ._common import matrix_labels, new_axes, square_matrix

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

    boxes = check_boxes(boxes)
    n = len(boxes)
    names = matrix_labels(labels, n)
    if costs is not None:
        costs = np.asarray(costs, dtype=np.float64)
        if costs.shape != (n,):
            raise InvalidInputError(f"costs must have shape ({n},); got {costs.shape}.")
    if chosen is not None and not 0 <= int(chosen) < n:
        raise InvalidInputError(f"chosen must be a box index in [0, {n}); got {chosen}.")

    ax = new_axes(ax, projection="3d", figsize=(7.0, 6.0))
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

    M = square_matrix(matrix, "matrix")
    n = M.shape[0]
    names = matrix_labels(labels, n)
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

    ax = new_axes(ax)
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

    boxes = check_boxes(boxes)
    check_decision(decision, "plot_decision")
    names = matrix_labels(labels, len(boxes))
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
