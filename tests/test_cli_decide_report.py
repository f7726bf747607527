"""prsr decide's planner report: P(best), P(cost 0), MCSE, margin, domain warnings, views."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from _brute import inserted_worlds
from _schema import check_against_schema

from prsr import cli
from prsr.sim import scan

SCENE = {
    "schema": "prsr.scene/1",
    "boxes": [
        {"id": "base", "size": [0.6, 0.4, 0.4], "position": [0.0, 3.0, 0.2]},
        {"id": "top", "size": [0.6, 0.4, 0.4], "position": [0.0, 3.0, 0.6]},
        {"id": "side", "size": [0.4, 0.3, 0.3], "position": [0.7, 3.0, 0.15]},
    ],
}
IDS = ["base", "top", "side"]
P_TEST = np.array([[0.0, 0.9, 0.2], [0.1, 0.0, 0.05], [0.3, 0.4, 0.0]])


def brute(P):
    """Expected costs, P(best) (ties count for every tied box) and P(cost 0) over all worlds."""
    n = len(P)
    worlds = inserted_worlds(n)
    off = ~np.eye(n, dtype=bool)
    w = np.where(worlds, P, 1 - P)[:, off].prod(axis=1)
    w /= w.sum()
    cost = worlds.sum(axis=2)
    return w @ cost, w @ (cost == cost.min(axis=1, keepdims=True)), w @ (cost == 0)


def run_cli(capsys, *args):
    # these tests check the paper's payoff path; test_recommended_cli checks the default
    policy = () if "--policy" in args else ("--policy", "payoff")
    code = cli.main(["decide", *map(str, args), *policy])
    out, err = capsys.readouterr()
    if code == 0 and out.strip():  # every report on stdout holds to the shipped schema
        check_against_schema(json.loads(out), "decision")
    return code, out, err


@pytest.fixture
def files(tmp_path):
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(SCENE))
    np.save(tmp_path / "P.npy", P_TEST)
    return scene, tmp_path / "P.npy"


def test_exact_report_has_the_planner_fields(capsys, files):
    scene, P = files
    code, out, err = run_cli(capsys, scene, "--probabilities", P)
    assert code == 0, err
    report = json.loads(out)
    ec, best, zero = brute(P_TEST)
    for k, box in enumerate(IDS):
        assert report["prob_best"][box] == pytest.approx(best[k], abs=1e-12)
        assert report["prob_zero_cost"][box] == pytest.approx(zero[k], abs=1e-12)
    assert report["expected_cost_mcse"] is None
    order = np.argsort(ec, kind="stable")
    choice = report["choice"]
    assert report["chosen"] == IDS[order[0]] and choice["runner_up"] == IDS[order[1]]
    assert choice["margin"] == pytest.approx(ec[order[1]] - ec[order[0]], abs=1e-12)
    assert choice["margin_mcse"] is None
    assert choice["prob_chosen_best"] == pytest.approx(best[order[0]], abs=1e-12)
    assert choice["close_call"] is False  # margin 0.1 > 0.05
    assert report["domain_warnings"] == []  # no classifier ran
    assert "close call" not in err


def test_sampled_report_has_monte_carlo_errors(capsys, files):
    scene, P = files
    code, out, err = run_cli(capsys, scene, "--probabilities", P, "--method", "mcmc", "--quiet")
    assert code == 0, err
    report = json.loads(out)
    ec, best, zero = brute(P_TEST)
    mcse = report["expected_cost_mcse"]
    for k, box in enumerate(IDS):
        assert 0 < mcse[box] < 0.02
        assert abs(report["expected_costs"][box] - ec[k]) <= 5 * mcse[box] + 1e-3
        pb_mcse = report["diagnostics"]["prob_best_mcse"][k]
        assert abs(report["prob_best"][box] - best[k]) <= 5 * pb_mcse + 1e-3
        pz_mcse = report["diagnostics"]["prob_zero_cost_mcse"][k]
        assert abs(report["prob_zero_cost"][box] - zero[k]) <= 5 * pz_mcse + 1e-3
    assert 0 < report["choice"]["margin_mcse"] < 0.02


def test_close_call_is_said_on_stderr(capsys, tmp_path, files):
    scene, _ = files
    # base and side nearly equal: expected costs differ by about 0.01 boxes
    P = np.array([[0.0, 0.02, 0.1], [0.5, 0.0, 0.5], [0.11, 0.02, 0.0]])
    np.save(tmp_path / "close.npy", P)
    code, out, err = run_cli(capsys, scene, "--probabilities", tmp_path / "close.npy")
    assert code == 0, err
    report = json.loads(out)
    ec, _, _ = brute(P)
    assert report["choice"]["close_call"] is True
    assert report["choice"]["margin"] == pytest.approx(abs(ec[2] - ec[0]), abs=1e-12)
    assert {report["chosen"], report["choice"]["runner_up"]} == {"base", "side"}
    (line,) = [x for x in err.splitlines() if "close call" in x]
    assert "'base' and 'side'" in line or "'side' and 'base'" in line
    p = report["choice"]["prob_chosen_best"]
    assert f"is best) = {p:.2f}" in line


def test_a_tie_sent_to_the_higher_box_is_said_as_such(capsys, tmp_path):
    """The recommended maker takes the higher of two boxes whose costs lie within 0.05:
    the runner-up has the lower cost, and the note says why the chosen box won."""
    boxes = [
        {"id": "tall", "size": [0.6, 0.4, 0.6], "position": [-0.8, 3.0, 0.3]},  # top 0.6
        {"id": "base", "size": [0.6, 0.4, 0.4], "position": [0.0, 3.0, 0.2]},
        {"id": "high", "size": [0.6, 0.4, 0.4], "position": [0.0, 3.0, 0.6]},  # on base
    ]
    scene = tmp_path / "tie.json"
    scene.write_text(json.dumps({"schema": "prsr.scene/1", "boxes": boxes}))
    P = np.zeros((3, 3))
    P[1, 2] = 0.9  # base holds high
    P[2, 0] = 0.03  # high might hold tall (not ruled out: high's bottom is below tall's top)
    np.save(tmp_path / "tie.npy", P)
    args = ("--probabilities", tmp_path / "tie.npy", "--policy", "recommended-nophysics")
    code, out, err = run_cli(capsys, scene, *args)
    assert code == 0, err
    report = json.loads(out)
    assert report["chosen"] == "high" and report["choice"]["runner_up"] == "tall"
    margin = report["choice"]["margin"]
    assert -0.05 < margin < 0
    # the shipped schema's bounds hold for the choice block (they said margin >= 0)
    from prsr.io import json_schema

    for key, spec in json_schema("decision")["properties"]["choice"]["properties"].items():
        value = report["choice"][key]
        if value is not None and "minimum" in spec:
            assert value >= spec["minimum"], key
    (line,) = [x for x in err.splitlines() if "close call" in x]
    assert line.endswith(
        f"close call: 'tall' and 'high' tie on expected costs ('tall' lower by {-margin:.3f}, "
        "within 0.05); 'high' is taken as the higher box"
    )


def _cloud(boxes_json, resolution=(160, 120)):
    from prsr import Box

    boxes = [Box(b["size"], b["position"], b.get("orientation", (0, 0, 0, 1))) for b in boxes_json]
    points, _ = scan(boxes, random_state=0, resolution=resolution)
    return points


def test_domain_warnings_in_report_and_on_stderr(capsys, tmp_path):
    odd = json.loads(json.dumps(SCENE))
    odd["boxes"][2]["size"] = [0.5, 0.35, 0.25]  # a carton unlike the training types
    scene = tmp_path / "odd.json"
    scene.write_text(json.dumps(odd))
    np.save(tmp_path / "sparse.npy", _cloud(odd["boxes"], resolution=(51, 38)))
    code, out, err = run_cli(capsys, scene, "--points", tmp_path / "sparse.npy")
    assert code == 0, err
    report = json.loads(out)
    found = {w["kind"]: w for w in report["domain_warnings"]}
    assert set(found) == {"box_size", "cloud_density"}
    assert found["box_size"]["boxes"] == ["side"]
    assert found["cloud_density"]["boxes"] == [] and "sparser" in found["cloud_density"]["message"]
    warned = [x for x in err.splitlines() if x.startswith("prsr decide: warning: ")]
    assert [w["message"] for w in report["domain_warnings"]] == [
        x.removeprefix("prsr decide: warning: ") for x in warned
    ]
    # the same scene with training cartons and a training-like cloud: no warning
    scene.write_text(json.dumps(SCENE))
    np.save(tmp_path / "cloud.npy", _cloud(SCENE["boxes"]))
    code, out, err = run_cli(capsys, scene, "--points", tmp_path / "cloud.npy")
    assert code == 0, err
    assert json.loads(out)["domain_warnings"] == [] and "warning" not in err


@pytest.mark.parametrize("cloud", ["zeros", "one point"])
def test_repeated_cloud_points_are_reported_not_a_crash(capsys, files, cloud):
    """A sensor that writes its pixels without a return as (0, 0, 0): the domain check
    divided by a zero spacing and the command died with a traceback."""
    scene, _ = files
    points = _cloud(SCENE["boxes"])
    if cloud == "zeros":
        points = np.vstack([points, np.zeros((len(points) // 2, 3))])
    else:
        points = np.tile(points[:1], (50, 1))
    np.save(scene.parent / "c.npy", points)
    code, out, err = run_cli(capsys, scene, "--points", scene.parent / "c.npy")
    assert code == 0, err
    assert "Traceback" not in err
    found = {w["kind"]: w["message"] for w in json.loads(out)["domain_warnings"]}
    if cloud == "zeros":
        assert set(found) == {"cloud_duplicates"}
        assert "[0.0, 0.0, 0.0]" in found["cloud_duplicates"]
    else:
        assert set(found) == {"cloud_duplicates", "cloud_density"}
        assert "fewer than two distinct points" in found["cloud_density"]


def test_without_a_cloud_the_boxes_are_still_checked_against_the_training_domain(capsys, tmp_path):
    odd = json.loads(json.dumps(SCENE))
    odd["boxes"][2]["size"] = [0.5, 0.35, 0.25]  # a carton unlike the training types
    scene = tmp_path / "odd.json"
    scene.write_text(json.dumps(odd))
    code, out, err = run_cli(capsys, scene)
    assert code == 0, err
    report = json.loads(out)
    # the missing cloud is said once, by the input checks; the odd carton by the domain
    assert [w["kind"] for w in report["domain_warnings"]] == ["box_size"]
    assert report["domain_warnings"][0]["boxes"] == ["side"]
    assert any("no point cloud given" in w for w in report["input"]["warnings"])
    assert f"warning: {report['domain_warnings'][0]['message']}" in err
    scene.write_text(json.dumps(SCENE))  # training cartons: no domain warning
    code, out, err = run_cli(capsys, scene)
    assert code == 0 and json.loads(out)["domain_warnings"] == [], err


def test_a_scene_in_millimetres_is_refused_and_allowed_with_a_warning(capsys, tmp_path):
    mm = json.loads(json.dumps(SCENE))
    for b in mm["boxes"]:
        b["size"] = [1000 * v for v in b["size"]]
        b["position"] = [1000 * v for v in b["position"]]
    scene = tmp_path / "mm.json"
    scene.write_text(json.dumps(mm))
    code, out, err = run_cli(capsys, scene, "--probabilities", _p_file(tmp_path))
    assert code == 2 and out == ""
    assert "box 'base' (boxes[0]) is 600 m long" in err and "3 boxes are over 12.1 m" in err
    code, out, err = run_cli(capsys, scene, "--probabilities", _p_file(tmp_path), "--allow-outside")
    assert code == 0, err
    (warning,) = [w for w in json.loads(out)["input"]["warnings"] if "600 m long" in w]
    assert warning.endswith("Allowed by --allow-outside.")


def _p_file(tmp_path):
    path = tmp_path / "P.npy"
    np.save(path, P_TEST)
    return path


@pytest.mark.parametrize("suffix", [".png", ".svg", ".pdf"])
def test_figure_by_extension(capsys, tmp_path, files, suffix):
    scene, P = files
    path = tmp_path / f"decision{suffix}"
    code, _, err = run_cli(capsys, scene, "--probabilities", P, "--figure", path, "--quiet")
    assert code == 0, err
    head = path.read_bytes()[:16]
    magic = {".png": b"\x89PNG", ".pdf": b"%PDF"}.get(suffix)
    if magic is not None:
        assert head.startswith(magic)
    else:
        text = path.read_text()
        assert "<svg" in text
        # the same box ids in both panels: each id is drawn twice (3D label, graph node)
        for box in IDS:
            assert text.count(f"<!-- {box} -->") >= 2, box


def test_html_is_written_and_self_contained(capsys, tmp_path, files):
    scene, P = files
    path = tmp_path / "decision.html"
    code, out, err = run_cli(capsys, scene, "--probabilities", P, "--html", path)
    assert code == 0, err
    page = path.read_text()
    assert 'id="prsr-decision"' in page and "<script src=" not in page
    report = json.loads(out)
    for box in IDS:
        assert f"\\u003cb\\u003e{box}\\u003c\\u002fb\\u003e" in page  # hover title
        assert f"P(best) {report['prob_best'][box]:.3f}" in page


@pytest.mark.parametrize(
    ("option", "value", "fragment"),
    [
        ("--figure", "decision.jpg", "--figure decision.jpg: the extension must be one of"),
        ("--figure", "no/such/folder/d.png", "does not exist"),
        ("--html", "decision.txt", "--html decision.txt: the extension must be one of .html"),
        ("--html", "decision", "(got no extension); e.g. --html decision.html."),
        ("--html", ".", "is a folder"),
        ("--edge-threshold", "1.5", "--edge-threshold must be a probability in [0, 1]; got 1.5"),
        ("--edge-threshold", "nan", "--edge-threshold must be a probability"),
    ],
)
def test_bad_view_options_exit_2_before_any_work(
    capsys, tmp_path, files, monkeypatch, option, value, fragment
):
    scene, P = files
    monkeypatch.chdir(tmp_path)
    start = time.perf_counter()
    code, out, err = run_cli(capsys, scene, "--probabilities", P, option, value)
    assert time.perf_counter() - start < 1.0
    assert code == 2 and out == ""
    assert err.startswith("prsr decide: error: ") and fragment in err
    assert len(err.strip().splitlines()) == 1


def test_a_nonzero_diagonal_of_the_users_p_is_ignored_with_a_warning(capsys, tmp_path, files):
    from prsr.io import load_probabilities

    shifted = P_TEST.copy()
    shifted[1, 1], shifted[2, 2] = 0.8, 0.3
    path = tmp_path / "P.npy"
    np.save(path, shifted)
    P, diagonal = load_probabilities(path, n=3, return_diagonal=True)
    np.testing.assert_array_equal(np.diag(P), 0.0)
    np.testing.assert_array_equal(diagonal, [0.0, 0.8, 0.3])
    code, out, err = run_cli(capsys, tmp_path / "scene.json", "--probabilities", path)
    assert code == 0, err
    report = json.loads(out)
    (warning,) = [w for w in report["input"]["warnings"] if "diagonal" in w]
    assert "2 of its 3 entries are not 0 ('top': 0.8, 'side': 0.3)" in warning
    assert f"warning: {warning}" in err
    np.save(path, P_TEST)  # a zero diagonal: no such warning, the same decision
    code, out2, err = run_cli(capsys, tmp_path / "scene.json", "--probabilities", path)
    assert code == 0 and "diagonal" not in err
    assert json.loads(out2)["chosen"] == report["chosen"]


def test_the_recommended_margin_is_that_of_the_score_the_check_decided():
    """A box of lower expected cost that the removal check saw move a box is no close
    call: the margin is that of C + m, which the maker minimised."""
    from prsr import Box
    from prsr.decision.recommended import RecommendedDecisionMaker

    class Check:  # the removal check's movers, made up: box 0 moves one box
        def __call__(self, boxes, candidates, random_state=None):
            return np.array([1.0 if k == 0 else 0.0 for k in candidates])

    boxes = [Box((0.4, 0.4, 0.4), (x, 3.0, 0.2)) for x in (-0.5, 0.0)]
    P = np.array([[0.0, 0.0], [0.2, 0.0]])  # C = (0, 0.2): box 0 the lower cost
    d = RecommendedDecisionMaker(removal_check=Check()).decide(P, boxes, random_state=0)
    assert d.action == 1 and d.expected_costs[0] < d.expected_costs[1]
    assert d.runner_up == 0
    assert d.margin == pytest.approx((0.0 + 1.0) - 0.2)  # scores C + m: 1.0 against 0.2
    assert not d.is_close_call
