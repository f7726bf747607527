"""Every notebook runs top to bottom, as a script, in its small mode (PRSR_SMOKE=1).

Notebooks are jupytext percent-format scripts (``# %%`` cells), so running one is
running the file with Python: no Jupyter needed.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.py"))


def test_there_are_notebooks():
    assert any(p.name.startswith("03_") for p in NOTEBOOKS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path):
    text = path.read_text(encoding="utf-8")
    assert text.count("# %%") >= 2, "not a jupytext percent-format notebook"
    assert "PRSR_SMOKE" in text, "the notebook must have a small mode for the test suite"
    env = {**os.environ, "PRSR_SMOKE": "1", "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    # Run from an empty folder so a notebook cannot depend on (or litter) the checkout.
    result = subprocess.run(
        [sys.executable, str(path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, (
        f"{path.name} failed:\n{result.stdout[-3000:]}\n{result.stderr[-5000:]}"
    )
