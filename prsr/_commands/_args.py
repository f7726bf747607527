"""Argument types shared by the sub-commands (private)."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings

#: The largest count a command takes (a C int: process pools and index arrays hold no
#: more); anything above is a typo, and failed deep inside the work before.
MAX_COUNT = 2**31 - 1


def count(text: str) -> int:
    """argparse type of a count option (boxes, scenes, samples, processes): an integer
    of at most :data:`MAX_COUNT`; the commands check the lower bounds.

    >>> count("40")
    40
    >>> count("99999999999999999999")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be an integer of at most 2147483647; got 99999999999999999999
    """
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer; got {text!r}") from None
    if abs(value) > MAX_COUNT:
        raise argparse.ArgumentTypeError(f"must be an integer of at most {MAX_COUNT}; got {text}")
    return value


#: The most worker processes a command starts on this machine (a pool's queues are
#: sized by it; more than this many is a typo, not a machine).
MAX_PROCESSES = 1024


def processes(text: str) -> int:
    """argparse type of a process count (``--workers``, ``--jobs``, ``--processes``): a
    :func:`count` of at most :data:`MAX_PROCESSES`.

    >>> processes("2")
    2
    """
    value = count(text)
    if value > MAX_PROCESSES:
        raise argparse.ArgumentTypeError(
            f"must be at most {MAX_PROCESSES} processes (this machine has "
            f"{os.cpu_count() or 1} cores); got {value}"
        )
    return value


def check_samples_fit(samples: int | None, n: int) -> None:
    """Refuse ``--samples`` whose kept draws for ``n`` boxes would not fit in memory
    (:func:`prsr.inference._starts.check_draws`), before any work; None passes."""
    if samples is None:
        return
    from ..exceptions import InvalidInputError
    from ..inference._starts import check_draws
    from ..inference.options import DEFAULT_NUM_CHAINS

    try:
        check_draws(samples, DEFAULT_NUM_CHAINS, n)
    except InvalidInputError as exc:
        raise InvalidInputError(f"--samples {samples}: {exc}") from None


@contextlib.contextmanager
def sampler_warnings(command: str, quiet: bool, hint: str):
    """Around a command's inference: the sampler's convergence warning said in the
    command's words when the block ends (its advice names the API's options; ``hint``
    says what the command offers), on stderr unless ``quiet``; any other warning as
    Python shows it."""
    from ..exceptions import ConvergenceWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        yield
    for w in caught:
        if not issubclass(w.category, ConvergenceWarning):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
        elif not quiet:
            print(f"prsr {command}: warning: {w.message} {hint}", file=sys.stderr)
