"""pybullet, imported without its start-up banner (private module).

``import pybullet`` writes ``pybullet build time: ...`` from C straight to the
process's standard error, where it would mix with a command's progress and
break ``--quiet``'s promise of silence.  The import runs with file descriptors
1 and 2 pointed at the null device (C's buffers are flushed before they are
restored); Python errors raised by the import still propagate as exceptions.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys


@contextlib.contextmanager
def _c_output_to_devnull(fds=(1, 2)):
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(AttributeError, OSError, ValueError):
            stream.flush()
    saved = {}
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:  # pragma: no cover - no null device: leave the output alone
        yield
        return
    try:
        for fd in fds:
            try:
                saved[fd] = os.dup(fd)
            except OSError:  # that descriptor is closed: nothing to protect
                continue
            os.dup2(devnull, fd)
        yield
    finally:
        with contextlib.suppress(Exception):
            ctypes.CDLL(None).fflush(None)  # pending C output goes to the null device
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


with _c_output_to_devnull():
    import pybullet

__all__ = ["pybullet"]
