import subprocess
import sys

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, Rectangle
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from prsr import plotting
from prsr.exceptions import InvalidInputError
from prsr.geometry import Box


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture
def boxes():
    return [
        Box((0.6, 0.4, 0.4), (0.0, 1.0, 0.2)),
        Box((0.6, 0.4, 0.4), (0.6, 1.0, 0.2)),
        Box((0.6, 0.4, 0.4), (0.3, 1.0, 0.6)),
    ]


def test_import_does_not_load_matplotlib():
    code = "import sys, prsr.plotting; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_plot_scene_artists(boxes, rng):
    pts = rng.uniform(-0.3, 0.9, size=(5000, 3))
    point_box = rng.integers(-1, 3, size=5000)
    ax = plotting.plot_scene(
        boxes,
        pts,
        point_box,
        costs=[1.0, 0.5, 0.0],
        chosen=2,
        labels=["A", "B", "C"],
        max_points=1000,
    )
    polys = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    assert len(polys) == 3
    assert [p.get_label() for p in polys] == ["A", "B", "C"]
    # Six faces per box (projected when drawn); the chosen box has a thicker edge.
    ax.figure.canvas.draw()
    assert all(len(p.get_paths()) == 6 for p in polys)
    widths = [p.get_linewidth()[0] for p in polys]
    assert widths[2] > widths[0] == widths[1]
    scatter = [c for c in ax.collections if c.get_label() == "point cloud"]
    assert len(scatter) == 1
    assert len(scatter[0].get_offsets()) == 1000  # every 5th of 5000 points
    texts = [t.get_text() for t in ax.texts]
    assert texts == ["A", "B", "C\n(chosen)"]
    # Colour encodes cost: the costliest box is the top of the colormap.
    cmap = matplotlib.colormaps["viridis"]
    np.testing.assert_allclose(polys[0].get_facecolor()[0][:3], cmap(1.0)[:3])
    np.testing.assert_allclose(polys[2].get_facecolor()[0][:3], cmap(0.0)[:3])
    assert len(ax.figure.axes) == 2  # the scene and its colour bar


def test_plot_scene_minimal_and_bad_input(boxes):
    ax = plotting.plot_scene(boxes)
    assert len(ax.collections) == 3 and len(ax.figure.axes) == 1
    with pytest.raises(InvalidInputError, match=r"costs must have shape \(3,\)"):
        plotting.plot_scene(boxes, costs=[1, 2])
    with pytest.raises(InvalidInputError, match="chosen must be a box index"):
        plotting.plot_scene(boxes, chosen=3)
    with pytest.raises(InvalidInputError, match="one entry per object"):
        plotting.plot_scene(boxes, labels=["a"])


def test_plot_support_graph_edges():
    P = np.array(
        [[0.0, 0.9, 0.3, 0.01], [0.2, 0.0, 0.7, 0.0], [0.0, 0.0, 0.0, 0.5], [0.0, 0.0, 0.0, 0.0]]
    )
    ax = plotting.plot_support_graph(P, labels="ABCD", threshold=0.5, min_probability=0.05)
    g = ax.support_graph
    # Edges at or above 0.05 only: 0->1, 0->2, 1->0, 1->2, 2->3.
    assert sorted(g.edges) == [(0, 1), (0, 2), (1, 0), (1, 2), (2, 3)]
    assert g.edges[0, 1]["probability"] == 0.9
    arrows = [p for p in ax.patches if isinstance(p, FancyArrowPatch)]
    assert len(arrows) == 5
    solid = [a for a in arrows if a.get_linestyle() == "solid"]
    assert len(solid) == 3  # 0.9, 0.7, 0.5 reach the threshold
    # Width grows with probability.
    assert max(a.get_linewidth() for a in solid) > max(
        a.get_linewidth() for a in arrows if a not in solid
    )
    node_labels = {t.get_text() for t in ax.texts}
    assert {"A", "B", "C", "D"} <= node_labels
    assert "0.90" in node_labels  # edge labels by default for small n


def test_plot_support_graph_positions_and_errors():
    P = np.full((3, 3), 0.6)
    ax = plotting.plot_support_graph(P, pos=[[0, 0], [1, 0], [0, 1]], edge_labels=False)
    assert len(ax.support_graph.edges) == 6
    assert not any(t.get_text() == "0.60" for t in ax.texts)
    with pytest.raises(InvalidInputError, match=r"pos must have shape \(3, 2\)"):
        plotting.plot_support_graph(P, pos=[[0, 0]])
    with pytest.raises(InvalidInputError, match="square"):
        plotting.plot_support_graph(np.zeros((2, 3)))


def test_plot_marginals_heatmap():
    M = np.array([[0.0, 0.25], [0.75, 0.0]])
    ax = plotting.plot_marginals(M, labels=["A", "B"])
    img = ax.images[0].get_array()
    assert img.mask.tolist() == [[True, False], [False, True]]  # blank diagonal
    assert img[1, 0] == 0.75
    assert sorted(t.get_text() for t in ax.texts) == ["0.25", "0.75"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["A", "B"]


def test_plot_payoff_matrix():
    class Payoff:
        probabilities = np.array([0.2, 0.5, 0.3])
        costs = np.array([[3, 2, 0, 1], [0, 1, 2, 0], [1, 1, 1, 1]])

    ax = plotting.plot_payoff_matrix(Payoff, labels="ABCD", max_worlds=2)
    img = np.asarray(ax.images[0].get_array())
    # The two likeliest worlds first, then the expected cost over all three (Eq. 13).
    np.testing.assert_array_equal(img[0], [0, 1, 2, 0])
    np.testing.assert_array_equal(img[1], [1, 1, 1, 1])
    np.testing.assert_allclose(img[2], [0.2 * 3 + 0.3, 0.4 + 0.5 + 0.3, 1.0 + 0.3, 0.2 + 0.3])
    (rect,) = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_label() == "decision"]
    assert rect.get_x() == pytest.approx(3 - 0.5)  # D has the minimum expected cost, 0.5
    assert "decision: remove D" in ax.get_title()
    ylabels = [t.get_text() for t in ax.get_yticklabels()]
    assert ylabels[0].startswith("w2  p=0.500") and "(+1 more)" in ylabels[1]


def test_plot_confusion_matrix():
    ax = plotting.plot_confusion_matrix([[145, 40], [50, 351]])
    texts = [t.get_text() for t in ax.texts]
    assert texts == ["145\n78.4%", "40\n21.6%", "50\n12.5%", "351\n87.5%"]
    assert ax.get_ylabel() == "actual class"
    with pytest.raises(InvalidInputError, match="non-negative"):
        plotting.plot_confusion_matrix([[1, -1], [0, 1]])


def _binned_mse_loop(x, dmc, mpc, edges):
    # Direct reference: each set falls in the bin [e_k, e_k+1), the last one closed.
    out, counts = [], []
    for k in range(len(edges) - 1):
        lo, hi = edges[k], edges[k + 1]
        last = k == len(edges) - 2
        members = [s for s in range(len(x)) if lo <= x[s] and (x[s] < hi or (last and x[s] <= hi))]
        counts.append(len(members))
        out.append(np.mean([(dmc[s] - mpc[s]) ** 2 for s in members]) if members else np.nan)
    return np.array(out), np.array(counts)


def test_binned_mse_against_loop(rng):
    x = rng.uniform(size=300)
    x[:3] = [0.0, 1.0, 0.5]  # edges themselves
    mpc = rng.integers(0, 3, size=300)
    dmc = mpc + rng.integers(0, 3, size=300)
    edges, mse, counts = plotting.binned_mse(x, dmc, mpc, bins=7, range=(0.0, 1.0))
    ref, ref_counts = _binned_mse_loop(x, dmc, mpc, edges)
    np.testing.assert_array_equal(counts, ref_counts)
    np.testing.assert_allclose(mse, ref)
    assert counts.sum() == 300


def test_binned_mse_empty_bins_and_errors():
    _, mse, counts = plotting.binned_mse([0.1, 0.15], [2, 0], [0, 0], bins=2, range=(0, 1))
    assert counts.tolist() == [2, 0] and mse[0] == 2.0 and np.isnan(mse[1])
    with pytest.raises(InvalidInputError, match="one value per set"):
        plotting.binned_mse([0.1], [1, 2], [0, 0])


def test_plot_binned_mse(rng):
    x = rng.uniform(size=100)
    mpc = np.zeros(100)
    ax_mse, ax_hist = plotting.plot_binned_mse(
        x,
        {"SVM+payoff": np.zeros(100), "random": np.full(100, 2.0)},
        mpc,
        bins=5,
        xlabel="BER",
    )
    assert [line.get_label() for line in ax_mse.lines] == ["SVM+payoff", "random"]
    np.testing.assert_allclose(ax_mse.lines[1].get_ydata(), 4.0)
    np.testing.assert_allclose(ax_mse.lines[0].get_ydata(), 0.0)
    bars = ax_hist.patches
    assert len(bars) == 5
    assert sum(b.get_height() for b in bars) == pytest.approx(100.0)
    assert ax_hist.get_xlabel() == "BER"
    with pytest.raises(InvalidInputError, match="decision-maker names"):
        plotting.plot_binned_mse(x, [np.zeros(100)], mpc)


def test_plots_compose_on_given_axes():
    _, axes = plt.subplots(1, 2)
    M = np.array([[0.0, 0.8], [0.1, 0.0]])
    assert plotting.plot_marginals(M, ax=axes[0]) is axes[0]
    assert plotting.plot_support_graph(M, ax=axes[1]) is axes[1]
    assert len(plt.get_fignums()) == 1
