"""The documentation builds without warnings, and what it shows is what the code does."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _schema import check_against_schema

from prsr import count_consistent_worlds, io
from prsr.exceptions import SceneError

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _blocks(page: str, lang: str) -> list[str]:
    text = (DOCS / page).read_text(encoding="utf-8")
    return re.findall(rf"^```{lang}\n(.*?)^```", text, flags=re.MULTILINE | re.DOTALL)


def test_mkdocs_build_strict(tmp_path):
    # --strict turns every warning (broken link or anchor, page missing from the nav,
    # unparsable docstring) into a failure.
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "mkdocs",
            "build",
            "--strict",
            "--site-dir",
            str(tmp_path),
            "--config-file",
            str(ROOT / "mkdocs.yml"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert result.returncode == 0, result.stderr
    assert "WARNING" not in result.stderr, result.stderr
    api = (tmp_path / "api" / "index.html").read_text(encoding="utf-8")
    for name in ("prsr.decision.decide", "prsr.io.load_scene", "prsr.plotting.plot_scene"):
        assert f'id="{name}"' in api, name
    schema = (tmp_path / "schema" / "index.html").read_text(encoding="utf-8")
    assert "exclusiveMinimum" in schema  # the JSON Schema files were included


def test_getting_started_python_example_runs():
    (code,) = _blocks("getting-started.md", "python")
    namespace: dict = {}
    exec(compile(code, "getting-started.md", "exec"), namespace)
    assert namespace["d"].action == 2  # as the page's comment says


def test_scene_examples_load():
    examples = _blocks("schema.md", "json")[:1] + _blocks("getting-started.md", "json")
    assert len(examples) == 2
    scenes = [io.scene_from_dict(json.loads(text)) for text in examples]
    for text in examples:
        check_against_schema(json.loads(text), "scene")
    assert scenes[0].ids == ("A", "B", "7")
    assert scenes[1].ids == ("base", "top")


def test_decision_example_is_consistent():
    report = json.loads(_blocks("schema.md", "json")[1])
    assert set(report) == set(io.json_schema("decision")["required"])
    check_against_schema(report, "decision")
    for box, cost in report["expected_costs"].items():
        # Eq. 13 through linearity: the row sum of the marginals (shown to 3 decimals).
        assert cost == pytest.approx(sum(report["marginals"][box].values()), abs=1.5e-3)
    assert report["chosen"] == min(report["expected_costs"], key=report["expected_costs"].get)


def test_decision_example_is_what_decide_prints(tmp_path, capsys):
    from prsr import cli

    (tmp_path / "scene.json").write_text(_blocks("schema.md", "json")[0])
    shown = json.loads(_blocks("schema.md", "json")[1])
    np.save(tmp_path / "P.npy", np.array([[0, 0.9, 0.1], [0.05, 0, 0.04], [0.03, 0.02, 0]]))
    args = ["decide", str(tmp_path / "scene.json"), "--probabilities", str(tmp_path / "P.npy")]
    assert cli.main([*args, "--policy", "payoff", "--quiet"]) == 0
    real = json.loads(capsys.readouterr().out)
    assert real["chosen"] == shown["chosen"] and real["ids"] == shown["ids"]
    for key in (
        "expected_costs",
        "expected_cost_mcse",
        "prob_best",
        "prob_zero_cost",
        "choice",
        "domain_warnings",
        "marginals",
        "probabilities",
    ):
        assert _rounded(real[key]) == shown[key], key
    assert _rounded(real["diagnostics"]) == shown["diagnostics"]


def _rounded(value):
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    return round(value, 3) if isinstance(value, float) else value


def test_quoted_error_messages_are_the_real_ones():
    text = (DOCS / "schema.md").read_text(encoding="utf-8")
    boxes = [
        {"id": k, "size": [1, 1, 1], "position": [2.0 * i, 0, 0.5]} for i, k in enumerate("ABCD")
    ]
    cases = [
        lambda b: b[2].update(orientation=[0, 0, 0, 2]),
        lambda b: b[0].update(positon=b[0].pop("position")),
        lambda b: b[3].update(id="A"),
    ]
    for mutate in cases:
        doc = {"schema": "prsr.scene/1", "boxes": [dict(b) for b in boxes]}
        mutate(doc["boxes"])
        with pytest.raises(SceneError) as err:
            io.scene_from_dict(doc, source="scene.json")
        assert str(err.value) in text


def test_concepts_counts_table():
    text = (DOCS / "concepts.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| (\d) \| ([\d,]+) \| ([\d,]+) \|", text, flags=re.MULTILINE)
    assert [int(n) for n, _, _ in rows] == list(range(1, 9))
    for n, q, q_prime in rows:
        n = int(n)
        assert int(q.replace(",", "")) == 2 ** (n * (n - 1))
        expected = [1, 4, 29, 355, 6942, 209527, 9535241, 642779354][n - 1]
        assert int(q_prime.replace(",", "")) == expected
        if n <= 7:  # n = 8 takes seconds; its count is checked in tests/test_worlds.py
            assert count_consistent_worlds(n) == expected


def test_every_page_is_in_the_nav():
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    listed = set(re.findall(r":\s*([\w-]+\.md)\s*$", nav, flags=re.MULTILINE))
    assert listed == {p.name for p in DOCS.glob("*.md")}
    assert np.all([(DOCS / p).is_file() for p in listed])


#: The lines git writes around a conflict ("=======" alone is also a setext heading).
_CONFLICT = re.compile(r"^(<{7}|>{7}) ", re.MULTILINE)


def _conflict_markers(paths) -> list[str]:
    return [
        f"{path.name}:{text[: m.start()].count(chr(10)) + 1}: {m.group(0).strip()}"
        for path in paths
        for text in [path.read_text()]
        for m in _CONFLICT.finditer(text)
    ]


def test_no_git_conflict_markers_in_the_docs():
    pages = [*sorted(DOCS.glob("*.md")), ROOT / "README.md"]
    assert len(pages) > 5
    found = _conflict_markers(pages)
    assert not found, found


def test_the_conflict_check_sees_markers(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "text\n<<<<<<< HEAD\nours\n=======\ntheirs\n>>>>>>> main\n"
        "a heading\n=======\n"  # a setext heading, not a marker
        "`<<<<<<< ` inside a line is fine\n"
    )
    assert _conflict_markers([page]) == [
        "page.md:2: <<<<<<<",
        "page.md:6: >>>>>>>",
    ]
