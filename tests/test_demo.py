"""`prsr demo` end to end, on a small container."""

import re

import pytest

from prsr.cli import main


def _table(out):
    rows = re.findall(r"^\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+(\d+)", out, flags=re.M)
    return [(int(b), float(h), float(ec), int(tc)) for b, h, ec, tc in rows]


def test_demo_small_container(tmp_path, capsys):
    assert main(["demo", "--boxes", "12", "--seed", "2", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    rows = _table(out)
    assert len(rows) == 5
    chosen = re.search(r"remove box (\d+): true cost (\d+)", out)
    assert chosen, out
    box, cost = int(chosen.group(1)), int(chosen.group(2))
    by_box = {r[0]: r for r in rows}
    assert by_box[box][3] == cost  # the reported true cost is the table's
    # the chosen box has the smallest expected cost in the table
    assert by_box[box][2] == min(r[2] for r in rows)
    assert "method exact" in out
    assert (tmp_path / "demo.png").stat().st_size > 10_000


def test_demo_every_detectable_box_uses_the_sampler(tmp_path, capsys):
    code = main(
        [
            "demo",
            "--boxes",
            "14",
            "--seed",
            "2",
            "--set-size",
            "all",
            "--no-figure",
            "--quiet",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    rows = _table(out)
    if len(rows) <= 7:
        pytest.fail(f"expected more than 7 detectable boxes, got {len(rows)}")
    assert "method mcmc" in out and "max R-hat" in out
    assert not (tmp_path / "demo.png").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--set-size", "0"], "--set-size must be a positive integer"),
        (["--set-size", "20"], "--set-size 20: the container holds 4 boxes (--boxes)"),
        # known only after simulating: 13 of the 15 boxes of seed 0 are detectable
        (["--boxes", "15", "--set-size", "14"], "between 1 and the 13 detectable boxes"),
        (["--set-size", "many"], "--set-size must be a positive integer"),
        (["--boxes", "1"], "--boxes must be an integer >= 2"),
        (["--seed", "-3"], "--seed must be a non-negative"),
        (["--set-size", "9", "--method", "exact"], "--method exact takes at most 8 boxes"),
        (["--set-size", "65"], "--method auto takes at most 64 boxes"),
        (["--boxes", "1000"], "--boxes 1000: min_boxes=1000 cartons cannot fit"),
    ],
)
def test_demo_bad_options(argv, message, tmp_path, capsys):
    assert main(["demo", "--boxes", "4", "--no-figure", "--quiet", *argv]) == 2
    assert message in capsys.readouterr().err
