import importlib
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def benchmark_scripts():
    """``benchmark_scripts(alias="module", ...)``: modules of ``benchmarks/`` by name,
    importable while the test module runs (``benchmarks/`` is not a package)."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        yield lambda **names: SimpleNamespace(
            **{alias: importlib.import_module(name) for alias, name in names.items()}
        )
    finally:
        sys.path.remove(str(BENCHMARKS))
