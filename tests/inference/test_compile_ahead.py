"""The sampler's kernels compiled ahead in a second process on a cold numba cache
(prsr.inference._compile_ahead): the types it compiles for are those the sampler runs
with, it writes them to the cache, and it starts only where it can help."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

from prsr.exceptions import ConvergenceWarning
from prsr.inference import _compile_ahead as A
from prsr.inference._mcmc_kernels import MOVE_LOOKAHEAD, lookahead_pays
from prsr.inference._warmup import lookahead_matrix
from prsr.inference.mcmc import sample_posterior

ROOT = Path(__file__).resolve().parents[2]


def _fresh(code: str, cache: Path, ahead: str) -> dict:
    """Run ``code`` in a fresh process on the numba cache ``cache``; its last line, JSON."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PRSR_COMPILE_AHEAD=ahead)
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


def test_the_types_compiled_ahead_are_those_the_sampler_runs_with(tmp_path):
    # In one process: compile ahead for both specialisations, then run the sampler on a
    # plain and on a look-ahead P.  A type that differed would add a signature.
    assert lookahead_pays(lookahead_matrix())
    code = """
import json, warnings
import numpy as np
warnings.simplefilter("ignore")
from prsr.inference import _compile_ahead as A, _mcmc_kernels as K
from prsr.inference._warmup import lookahead_matrix
from prsr.inference.mcmc import sample_posterior
A.compile_kernels(lookahead=False)
A.compile_kernels(lookahead=True)
before = {name: len(getattr(K, name).signatures) for name in A.AHEAD}
P = np.full((5, 5), 0.3)
np.fill_diagonal(P, 0.0)
for Q in (P, lookahead_matrix()):
    sample_posterior(Q, num_samples=20, num_warmup=5, thin=1, random_state=0)
print(json.dumps([before, {name: len(getattr(K, name).signatures) for name in A.AHEAD}]))
"""
    before, after = _fresh(code, tmp_path / "cache", "0")
    # reinsert takes the look-ahead's scratch (an array or None): two specialisations
    expected = {name: 2 if name == "reinsert" else 1 for name in A.AHEAD}
    assert before == expected
    assert after == expected


def test_a_cold_cache_gets_the_kernels_from_a_second_process_once(tmp_path):
    cache = tmp_path / "cache"
    code = """
import json
from prsr.inference import _compile_ahead as A
first, again = A.compile_ahead(0), A.compile_ahead(0)
A.wait()
print(json.dumps([first is not None, again is not None, first.returncode if first else None]))
"""
    started, again, returncode = _fresh(code, cache, "1")
    assert (started, again, returncode) == (True, False, 0)
    written = {p.name.split(".")[1].split("-")[0] for p in cache.rglob("*.nbi")}
    assert set(A.AHEAD) <= written
    assert "advance_chain" not in written  # only the kernels of AHEAD (and their helpers)
    # switched off: nothing starts, nothing is written
    off = tmp_path / "off"
    assert _fresh(code, off, "0")[:2] == [False, False]
    assert not list(off.rglob("*.nbi"))


@pytest.fixture
def first_run(monkeypatch):
    """This process as if no sampler had run yet; starting a process is an error."""
    monkeypatch.setattr(A, "_looked", False)
    monkeypatch.setattr(A, "_child", None)
    monkeypatch.delenv(A.ENV, raising=False)

    def refused(*args, **kwargs):
        raise AssertionError("no second process expected")

    monkeypatch.setattr(A.subprocess, "Popen", refused)
    return monkeypatch


def test_nothing_starts_where_the_kernels_are_compiled_or_switched_off(first_run):
    P = np.full((4, 4), 0.3)
    np.fill_diagonal(P, 0.0)
    first_run.setattr(A, "_looked", True)  # as if started: this run compiles or loads
    with warnings.catch_warnings():  # 20 draws: not converged, and not the point here
        warnings.simplefilter("ignore", ConvergenceWarning)
        sample_posterior(P, num_samples=20, num_warmup=5, thin=1, random_state=0)
    first_run.setattr(A, "_looked", False)
    assert A.compile_ahead(0) is None and A._looked and A._child is None  # compiled: no more
    first_run.setattr(A, "_looked", False)
    first_run.setenv(A.ENV, "0")
    assert A.compile_ahead(MOVE_LOOKAHEAD) is None


def test_one_core_a_worker_a_frozen_app_or_a_failed_start_leave_the_sampler_to_compile(
    first_run,
):
    cold = types.SimpleNamespace(
        advance_chain=types.SimpleNamespace(signatures=[]), MOVE_LOOKAHEAD=MOVE_LOOKAHEAD
    )
    first_run.setattr(A, "K", cold)
    first_run.setattr(A, "_cache_is_cold", lambda: True)
    first_run.setattr(A.numba, "get_num_threads", lambda: 1)
    assert A.compile_ahead(0) is None  # one core: nothing to gain
    first_run.setattr(A, "_looked", False)
    first_run.setattr(A.numba, "get_num_threads", lambda: 2)
    first_run.setattr(A.multiprocessing, "parent_process", lambda: object())
    assert A.compile_ahead(0) is None  # a pool's worker: its siblings use the cores
    first_run.setattr(A, "_looked", False)
    first_run.setattr(A.multiprocessing, "parent_process", lambda: None)
    first_run.setattr(A.sys, "frozen", True, raising=False)
    assert A.compile_ahead(0) is None  # a frozen application: its executable is itself
    first_run.delattr(A.sys, "frozen")

    def no_process(*args, **kwargs):
        raise OSError("no processes left")

    first_run.setattr(A.subprocess, "Popen", no_process)
    assert A.compile_ahead(0) is None
    A.wait()  # nothing to wait for
