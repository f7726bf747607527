"""Progress bars and messages of every command, in a real terminal (the standard ``pty``).

The sampler's progress bar used to crash `prsr decide` whenever it ran with the
bar on; the tests ran it only quietly.  Here each command runs as a subprocess
whose standard output and standard error are two separate pseudo-terminals, so
tqdm draws as it does for a user, and each stream is checked on its own.
"""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import numpy as np
import pytest

# tqdm's elapsed-time block, "[00:01<00:02, 3.1it/s]" or "[00:01, 3.1sweep/s]"
BAR = re.compile(r"\r.*\[\d\d:\d\d(<|,|\])")
BANNER = "pybullet build time"


def run_in_pty(argv, cwd, timeout=240):
    """Run ``python -m prsr ARGV`` on two terminals; return (exit code, stdout, stderr)."""
    masters, slaves = [], []
    for _ in range(2):
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
        masters.append(master)
        slaves.append(slave)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("COLUMNS", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "prsr", *argv],
        stdin=subprocess.DEVNULL,
        stdout=slaves[0],
        stderr=slaves[1],
        cwd=cwd,
        env=env,
    )
    for fd in slaves:
        os.close(fd)
    data = {fd: b"" for fd in masters}
    live = set(masters)
    deadline = time.monotonic() + timeout
    try:
        while live:
            left = deadline - time.monotonic()
            if left <= 0:
                proc.kill()
                pytest.fail(f"prsr {' '.join(argv)} ran over {timeout} s")
            ready, _, _ = select.select(list(live), [], [], left)
            for fd in ready:
                try:
                    chunk = os.read(fd, 1 << 16)
                except OSError:  # EIO: every writer of the terminal has closed it
                    chunk = b""
                if chunk:
                    data[fd] += chunk
                else:
                    live.discard(fd)
        code = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        if proc.poll() is None:
            proc.kill()
        for fd in masters:
            os.close(fd)
    out, err = (data[fd].decode("utf-8", "replace") for fd in masters)
    return code, out, err


def _scene(path, n, size=0.3):
    boxes = [
        {
            "id": f"b{k}",
            "size": [size] * 3,
            "position": [-0.9 + 0.35 * (k % 6), 3.0 + 0.35 * (k // 6), size / 2],
        }
        for k in range(n)
    ]
    path.write_text(json.dumps({"schema": "prsr.scene/1", "boxes": boxes}))
    return str(path)


def _cloud(path, scene):
    rng = np.random.default_rng(0)
    boxes = json.loads(Path(scene).read_text())["boxes"]
    # points on each box's face towards the door (y smaller)
    pts = [
        np.asarray(b["position"]) + rng.uniform(-0.15, 0.15, (100, 3)) * [1, 0, 1] - [0, 0.15, 0]
        for b in boxes
    ]
    np.save(path, np.concatenate(pts))
    return str(path)


def _probabilities(path, n):
    P = np.random.default_rng(1).uniform(0.0, 0.4, (n, n))
    np.fill_diagonal(P, 0.0)
    np.savetxt(path, P, delimiter=",")
    return str(path)


def _check(code, out, err, argv):
    assert code == 0, err[-3000:]
    assert "Traceback" not in out + err
    assert BANNER not in out + err  # pybullet's start-up banner never reaches the user
    assert BAR.search(err), f"no progress bar on stderr of prsr {' '.join(argv)}:\n{err[-2000:]}"
    assert not BAR.search(out), out[-2000:]


def test_decide_sampler_progress_with_the_classifier(tmp_path):
    scene = _scene(tmp_path / "s.json", 12)
    argv = ["decide", scene, "--points", _cloud(tmp_path / "c.npy", scene)]
    code, out, err = run_in_pty(argv, tmp_path)
    _check(code, out, err, argv)
    assert "features and support probabilities of 12 boxes from 1200 points" in err
    report = json.loads(out)  # stdout holds the report and nothing else
    assert report["method"] == "mcmc" and len(report["ids"]) == 12


def test_decide_method_mcmc_progress(tmp_path):
    scene = _scene(tmp_path / "s.json", 3)
    argv = ["decide", scene, "--probabilities", _probabilities(tmp_path / "P.csv", 3)]
    argv += ["--method", "mcmc", "--samples", "500"]
    code, out, err = run_in_pty(argv, tmp_path)
    _check(code, out, err, argv)
    assert json.loads(out)["method"] == "mcmc"


def test_decide_quiet_is_silent(tmp_path):
    scene = _scene(tmp_path / "s.json", 9)
    argv = ["decide", scene, "--probabilities", _probabilities(tmp_path / "P.csv", 9), "--quiet"]
    code, out, err = run_in_pty(argv, tmp_path)
    assert code == 0 and err == "", err
    assert json.loads(out)["method"] == "mcmc"


DEMO = ["demo", "--boxes", "6", "--seed", "2", "--set-size", "3", "--method", "mcmc"]


def test_demo_progress_on_stderr_and_report_on_stdout(tmp_path):
    argv = [*DEMO, "--no-figure"]
    code, out, err = run_in_pty(argv, tmp_path)
    _check(code, out, err, argv)
    for stage in ("simulating container", "features and support probabilities of 3 boxes"):
        assert stage in err and stage not in out
    assert "remove box" in out and "method mcmc" in out


def test_demo_quiet_silences_everything_on_stderr(tmp_path):
    code, out, err = run_in_pty([*DEMO, "--no-figure", "--quiet"], tmp_path)
    assert code == 0, err
    assert err == ""  # no progress, no pybullet banner
    assert "remove box" in out and BANNER not in out


SIMULATE = ["simulate", "--scenes", "1", "--min-boxes", "2", "--max-boxes", "2"]
SIMULATE += ["--resolution", "24x18", "--workers", "1"]


def test_simulate_progress(tmp_path):
    argv = [*SIMULATE, "--out", "ds"]
    code, out, err = run_in_pty(argv, tmp_path)
    _check(code, out, err, argv)
    assert "1 scenes in ds" in out


def test_simulate_quiet_is_silent(tmp_path):
    code, out, err = run_in_pty([*SIMULATE, "--out", "ds", "--quiet"], tmp_path)
    assert code == 0, err
    assert out == "" and err == ""
    assert (tmp_path / "ds" / "manifest.json").exists()


def test_unload_progress(tmp_path):
    argv = ["unload", "--containers", "1", "--min-boxes", "3", "--max-boxes", "3"]
    argv += ["--max-steps", "1"]
    code, out, err = run_in_pty(argv, tmp_path)
    _check(code, out, err, argv)
    assert "payoff" in out  # the table


def test_ctrl_c_stops_simulate_in_one_line_and_the_rerun_resumes(tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) ended `prsr simulate`
    with a KeyboardInterrupt traceback; now one line, exit 130, and the scenes written
    so far are kept and resumed from."""
    import signal

    out = tmp_path / "data"
    argv = ["simulate", "--scenes", "12", "--workers", "2", "--out", str(out)]

    def own_group():  # a shell started without job control would ignore SIGINT
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.setpgrp()

    proc = subprocess.Popen(
        [sys.executable, "-m", "prsr", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=own_group,
    )
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("scene_*.npz")) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert err.splitlines()[-1].startswith("prsr simulate: interrupted; the files it wrote")
    manifest = json.loads((out / "manifest.json").read_text())
    done = len(manifest["scenes"])
    assert not manifest["complete"] and 1 <= done < 12
    rerun = subprocess.run(
        [sys.executable, "-m", "prsr", *argv, "--quiet"], capture_output=True, text=True
    )
    assert rerun.returncode == 0, rerun.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["complete"] and len(manifest["scenes"]) == 12
