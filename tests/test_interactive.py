"""The interactive HTML view, rendered by a real headless browser (Debian's chromium).

CI (CI=true) installs chromium in .ci/run and fails here without it; elsewhere the
browser tests skip with the reason when no chromium is installed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest

from prsr import Box, cli, decide
from prsr.interactive import DIV_ID, decision_figure, decision_html

IDS = ["crate-A", "crate-B", "tote-7"]
SCENE = {
    "schema": "prsr.scene/1",
    "boxes": [
        {"id": IDS[0], "size": [0.6, 0.4, 0.4], "position": [0.0, 3.0, 0.2]},
        {"id": IDS[1], "size": [0.6, 0.4, 0.4], "position": [0.0, 3.0, 0.6]},
        {"id": IDS[2], "size": [0.4, 0.3, 0.3], "position": [0.7, 3.0, 0.15]},
    ],
}
P_TEST = np.array([[0.0, 0.9, 0.2], [0.1, 0.0, 0.05], [0.3, 0.4, 0.0]])


def _chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("CI") == "true":
        pytest.fail("chromium is not installed; .ci/run installs it (apt-get install chromium)")
    pytest.skip("no chromium on PATH: install Debian's chromium to run the browser tests")


def _browse(page, tmp_path, *args) -> subprocess.CompletedProcess:
    profile = tmp_path / "profile"
    profile.mkdir(exist_ok=True)
    return subprocess.run(
        [
            _chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", f"--user-data-dir={profile}",
            # no name resolves: a page that needed the network could not load its scripts
            "--host-resolver-rules=MAP * ~NOTFOUND",
            "--virtual-time-budget=15000", "--window-size=1200,900",
            *args, page.as_uri(),
        ],
        capture_output=True, text=True, timeout=180, check=False,
    )  # fmt: skip


class _Elements(HTMLParser):
    """Tags with their classes and ids, and the text inside each non-script element."""

    def __init__(self):
        super().__init__()
        self.tags, self.texts, self.fetched, self._open = [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, (a.get("class") or "").split(), a.get("id")))
        if (tag == "script" and a.get("src")) or (tag == "link" and a.get("href")):
            self.fetched.append(a.get("src") or a.get("href"))
        self._open.append((tag, a.get("class") or ""))

    def handle_endtag(self, tag):
        while self._open:
            if self._open.pop()[0] == tag:
                break

    def handle_data(self, data):
        if self._open and self._open[-1][0] not in ("script", "style") and data.strip():
            self.texts.append((self._open[-1][1], data.strip()))


@pytest.fixture
def page(tmp_path):
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(SCENE))
    np.save(tmp_path / "P.npy", P_TEST)
    path = tmp_path / "decision.html"
    argv = ["decide", str(scene), "--probabilities", str(tmp_path / "P.npy"), "--quiet"]
    assert cli.main([*argv, "--html", str(path), "--edge-threshold", "0.5"]) == 0
    return path


@pytest.mark.slow
def test_plotly_renders_in_headless_chromium(page, tmp_path):
    result = _browse(page, tmp_path, "--dump-dom")
    assert result.returncode == 0, result.stderr[-2000:]
    dom = _Elements()
    dom.feed(result.stdout)
    graph = [t for t in dom.tags if t[2] == DIV_ID]
    assert graph and "js-plotly-plot" in graph[0][1]  # plotly.js ran on the div
    classes = [c for _, cs, _ in dom.tags for c in cs]
    assert classes.count("main-svg") >= 1  # plotly drew its SVG layers
    assert "gl-container" in classes and any(t[0] == "canvas" for t in dom.tags)  # the 3D scene
    legend = [text for cls, text in dom.texts if "legendtext" in cls]
    for box in IDS:
        assert box in legend, (box, legend)
    title = [text for cls, text in dom.texts if "gtitle" in cls]
    assert title and "remove" in title[0]


@pytest.mark.slow
def test_screenshot_is_not_blank(page, tmp_path):
    import matplotlib.image as mpimg

    shot = tmp_path / "shot.png"
    result = _browse(page, tmp_path, f"--screenshot={shot}")
    assert result.returncode == 0, result.stderr[-2000:]
    pixels = mpimg.imread(shot)[..., :3].reshape(-1, 3)
    colours = np.unique((pixels * 255).astype(np.uint8), axis=0)
    assert len(colours) > 200  # a rendered scene, not an empty or error page
    # the chosen box's red outline is drawn
    red = (pixels[:, 0] > 0.8) & (pixels[:, 1] < 0.2) & (pixels[:, 2] < 0.2)
    assert red.sum() > 100


def test_figure_traces_and_hover():
    boxes = [Box(b["size"], b["position"]) for b in SCENE["boxes"]]
    d = decide(P_TEST)
    fig = decision_figure(boxes, d, labels=IDS, threshold=0.5)
    meshes = [t for t in fig.data if t.type == "mesh3d"]
    assert [t.name for t in meshes] == IDS
    for k, t in enumerate(meshes):
        assert f"expected cost {d.expected_costs[k]:.3f}" in t.hovertext
        assert f"P(best) {d.prob_best[k]:.3f}" in t.hovertext
        assert f"P(cost 0) {d.prob_zero_cost[k]:.3f}" in t.hovertext
        assert t.intensity[0] == pytest.approx(d.expected_costs[k])
    # support lines: exactly the marginals >= threshold
    marg = d.posterior.marginals
    want = sorted(f"{IDS[i]} supports {IDS[j]}" for i, j in zip(*np.nonzero(marg >= 0.5)))
    lines = [t for t in fig.data if t.type == "scatter3d" and t.name.startswith("support")]
    got = sorted({s.split(":")[0] for s in lines[0].text if s}) if lines else []
    assert got == want and want  # at least the base -> top relation
    none = decision_figure(boxes, d, labels=IDS, threshold=1.0)
    assert not [t for t in none.data if t.name and t.name.startswith("support")]


def test_html_embeds_plotly_js():
    boxes = [Box(b["size"], b["position"]) for b in SCENE["boxes"]]
    page = decision_html(boxes, decide(P_TEST), labels=IDS)
    assert f'id="{DIV_ID}"' in page
    parsed = _Elements()
    parsed.feed(page)
    assert parsed.fetched == []  # no script or stylesheet loaded from elsewhere
    scripts = [t for t in parsed.tags if t[0] == "script"]
    assert scripts and len(page) > 1_000_000  # plotly.min.js itself is in the page
