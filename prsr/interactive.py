"""An interactive view of a decision: one self-contained HTML page (plotly).

:func:`decision_figure` builds a plotly figure of the scene: every box a 3D mesh
coloured by its expected cost, hovering over it shows its id, expected cost,
P(best) and P(cost 0); the support relations whose posterior marginal is at least
a threshold are lines from the supporting box's centre to the supported box's,
hovering shows the probability, with a cone pointing at the supported box.
:func:`decision_html` writes it as a page with plotly.js embedded, so it opens
without a network.
"""

from __future__ import annotations

import numpy as np

from ._validation import check_decision
from .exceptions import InvalidInputError
from .scene import check_boxes

__all__ = ["decision_figure", "decision_html"]

#: ``id`` of the plot's ``<div>`` in the page written by :func:`decision_html`.
DIV_ID = "prsr-decision"

# Triangles of a box over Box.corners (order (sx, sy, sz) in {-1, 1}^3, sz fastest).
_TRIANGLES = np.array(
    [
        (0, 1, 3), (0, 3, 2),  # x-
        (4, 6, 7), (4, 7, 5),  # x+
        (0, 4, 5), (0, 5, 1),  # y-
        (2, 3, 7), (2, 7, 6),  # y+
        (0, 2, 6), (0, 6, 4),  # z-
        (1, 5, 7), (1, 7, 3),  # z+
    ]
)  # fmt: skip
# Edges of a box for its outline, as pairs of corner indices.
_EDGES = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7),
          (0, 4), (1, 5), (2, 6), (3, 7)]  # fmt: skip


def _fmt(value) -> str:
    return "n/a" if value is None else f"{float(value):.3f}"


def decision_figure(boxes, decision, labels=None, points=None, threshold: float = 0.5,
                    max_points: int = 5000):  # fmt: skip
    """The scene as a plotly figure, boxes coloured by expected cost.

    Parameters
    ----------
    boxes : sequence of Box, length n
    decision : prsr.Decision
        Its ``expected_costs``, ``action``, ``prob_best``, ``prob_zero_cost`` and
        ``posterior.marginals`` (``marginals[i, j]`` = P(i supports j)) are shown.
    labels : sequence of str, optional
        Box ids (default: indices).
    points : array_like of shape (N, 3), optional
        Drawn as small grey markers (an evenly strided subset of ``max_points``).
    threshold : float, default 0.5
        Support relations with a marginal at least this are drawn.
    max_points : int, default 5000

    Returns
    -------
    plotly.graph_objects.Figure
        One ``Mesh3d`` trace per box, named by its id (listed in the legend), in
        box order; then the chosen box's outline, the ids at the box centres, the
        support lines and cones, and the cloud.

    Examples
    --------
    >>> from prsr import Box, decide
    >>> boxes = [Box((0.6, 0.4, 0.4), (0, 1, 0.2)), Box((0.6, 0.4, 0.4), (0, 1, 0.6))]
    >>> fig = decision_figure(boxes, decide([[0, 0.9], [0.05, 0]]), labels=["A", "B"])
    >>> [t.name for t in fig.data[:2]]
    ['A', 'B']
    """
    import plotly.graph_objects as go

    boxes = check_boxes(boxes)
    check_decision(decision, "decision_figure")
    n = len(boxes)
    names = [str(k) for k in range(n)] if labels is None else [str(v) for v in labels]
    if len(names) != n:
        raise InvalidInputError(f"labels must have one entry per box ({n}); got {len(names)}.")
    if not 0.0 <= threshold <= 1.0:
        raise InvalidInputError(f"threshold must be in [0, 1]; got {threshold!r}.")
    ec = np.asarray(decision.expected_costs, dtype=np.float64)
    marg = np.asarray(decision.posterior.marginals, dtype=np.float64)
    pbest, pzero = decision.prob_best, decision.prob_zero_cost
    top = max(1.0, float(ec.max())) if n else 1.0
    action = int(decision.action)
    fig = go.Figure()
    for k, box in enumerate(boxes):
        c = box.corners
        hover = (
            f"<b>{names[k]}</b>{' (chosen)' if k == action else ''}<br>"
            f"expected cost {_fmt(ec[k])}<br>"
            f"P(best) {_fmt(None if pbest is None else pbest[k])}<br>"
            f"P(cost 0) {_fmt(None if pzero is None else pzero[k])}"
        )
        fig.add_trace(
            go.Mesh3d(
                x=c[:, 0], y=c[:, 1], z=c[:, 2],
                i=_TRIANGLES[:, 0], j=_TRIANGLES[:, 1], k=_TRIANGLES[:, 2],
                intensity=np.full(8, ec[k]), intensitymode="vertex",
                colorscale="Viridis", cmin=0.0, cmax=top,
                showscale=k == 0, colorbar={"title": {"text": "expected cost"}},
                opacity=0.75, flatshading=True, name=names[k], showlegend=True,
                hovertext=hover, hoverinfo="text",
            )
        )  # fmt: skip
    if n:
        c = boxes[action].corners
        xs, ys, zs = [], [], []
        for a, b in _EDGES:
            xs += [c[a, 0], c[b, 0], None]
            ys += [c[a, 1], c[b, 1], None]
            zs += [c[a, 2], c[b, 2], None]
        fig.add_trace(
            go.Scatter3d(x=xs, y=ys, z=zs, mode="lines", line={"color": "red", "width": 6},
                         name=f"chosen: {names[action]}", hoverinfo="skip")
        )  # fmt: skip
    centres = np.array([b.position for b in boxes]).reshape(-1, 3)
    if n:
        fig.add_trace(
            go.Scatter3d(x=centres[:, 0], y=centres[:, 1], z=centres[:, 2], mode="text",
                         text=names, textfont={"size": 13, "color": "black"}, name="box ids",
                         hoverinfo="skip")
        )  # fmt: skip
    edges = [(i, j) for i in range(n) for j in range(n) if i != j and marg[i, j] >= threshold]
    if edges:
        xs, ys, zs, text = [], [], [], []
        for i, j in edges:
            label = f"{names[i]} supports {names[j]}: {marg[i, j]:.3f}"
            for axis, out in enumerate((xs, ys, zs)):
                out += [centres[i, axis], centres[j, axis], None]
            text += [label, label, None]
        fig.add_trace(
            go.Scatter3d(x=xs, y=ys, z=zs, mode="lines", line={"color": "black", "width": 4},
                         name=f"support, marginal ≥ {threshold:g}", text=text,
                         hoverinfo="text")
        )  # fmt: skip
        tips = np.array([centres[i] + 0.8 * (centres[j] - centres[i]) for i, j in edges])
        dirs = np.array([centres[j] - centres[i] for i, j in edges])
        fig.add_trace(
            go.Cone(x=tips[:, 0], y=tips[:, 1], z=tips[:, 2],
                    u=dirs[:, 0], v=dirs[:, 1], w=dirs[:, 2], sizemode="absolute", sizeref=0.08,
                    anchor="tip", showscale=False, colorscale=[[0, "black"], [1, "black"]],
                    hoverinfo="skip", name="support direction")
        )  # fmt: skip
    if points is not None:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts):
            sub = pts[:: max(1, int(np.ceil(len(pts) / max_points)))]
            fig.add_trace(
                go.Scatter3d(x=sub[:, 0], y=sub[:, 1], z=sub[:, 2], mode="markers",
                             marker={"size": 1.5, "color": "grey", "opacity": 0.4},
                             name="point cloud", hoverinfo="skip")
            )  # fmt: skip
    chosen = names[action] if n else "-"
    fig.update_layout(
        title=f"prsr decision: remove {chosen} first (expected cost "
        f"{_fmt(ec[action] if n else None)}, P(best) {_fmt(decision.prob_chosen_best)})",
        scene={"aspectmode": "data", "xaxis_title": "x [m]", "yaxis_title": "y [m]",
               "zaxis_title": "z [m]", "camera": {"eye": {"x": -0.6, "y": -1.8, "z": 0.8}}},
        legend={"itemsizing": "constant", "x": 0.0, "y": 1.0, "xanchor": "left",
                "bgcolor": "rgba(255, 255, 255, 0.7)"},
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
    )  # fmt: skip
    return fig


def decision_html(boxes, decision, labels=None, points=None, threshold: float = 0.5) -> str:
    """A self-contained HTML page of :func:`decision_figure` (plotly.js embedded).

    Returns
    -------
    str
        The page; the plot's ``<div>`` has ``id="prsr-decision"`` (:data:`DIV_ID`).
        No script or style is fetched from the network.

    >>> from prsr import Box, decide
    >>> page = decision_html([Box((1, 1, 1), (0, 1, 0.5))], decide([[0.0]]), labels=["A"])
    >>> 'id="prsr-decision"' in page and "<script src=" not in page  # no script fetched
    True
    """
    fig = decision_figure(boxes, decision, labels=labels, points=points, threshold=threshold)
    return fig.to_html(include_plotlyjs=True, full_html=True, div_id=DIV_ID)
