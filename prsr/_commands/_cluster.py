"""``--scheduler ADDRESS``: run a command's scenes on an existing Dask cluster (private).

The library takes any :class:`concurrent.futures.Executor`; a Dask
``distributed.Client(address).get_executor()`` is one.  This module adds the
option to a command's parser, refuses combinations that make no sense, and
connects (with a short timeout) before any work starts, so that a wrong address
fails within seconds with one line.  Dask is an optional extra
(``pip install 'prsr[dask]'``).
"""

from __future__ import annotations

import contextlib
import importlib.metadata

from ..exceptions import InvalidInputError

#: Seconds to wait for the scheduler to answer, and then for a first worker.
CONNECT_TIMEOUT = 3.0
WORKER_TIMEOUT = 10.0
#: Packages whose versions must agree between here and the workers: the scenes are
#: bit-identical to a serial run only with the same prsr, physics engine and numpy.
SAME_VERSIONS = ("prsr", "pybullet", "numpy")


def add_option(parser, what: str) -> None:
    """Add ``--scheduler ADDRESS`` to a command's parser."""
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help=f"run the {what} on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 "
        "(needs the dask extra: pip install 'prsr[dask]')",
    )


def check_options(args, local: str) -> None:
    """Refuse ``--scheduler`` together with the local process-count option ``local``.

    The cluster decides how many scenes run at once (its workers and their
    threads); a local process count then means nothing.
    """
    dest = local.lstrip("-").replace("-", "_")
    value = getattr(args, dest, None)
    if args.scheduler is None or value is None:
        return
    if dest == "jobs" and value == 1:  # --jobs defaults to 1: nothing was asked for
        return
    raise InvalidInputError(
        f"--scheduler runs the work on the cluster's workers, so {local} {value} has no "
        f"meaning there; drop {local} (add workers to the cluster with `dask worker "
        f"{args.scheduler}` instead)."
    )


def _distributed():
    try:
        import distributed
    except ImportError:
        raise InvalidInputError(
            "--scheduler needs Dask's distributed package, which is not installed; install "
            "the extra with: pip install 'prsr[dask]' (or run without --scheduler)."
        ) from None
    return distributed


def connect(address: str):
    """A ``distributed.Client`` of the scheduler at ``address``, checked.

    Raises :class:`InvalidInputError` (one line) when distributed is missing, the
    address does not answer within :data:`CONNECT_TIMEOUT` seconds, the cluster
    has no worker within :data:`WORKER_TIMEOUT` seconds, or the workers run other
    versions of :data:`SAME_VERSIONS`.
    """
    distributed = _distributed()
    _probe(address)
    try:
        client = distributed.Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise _unreachable(address, exc) from None
    try:
        _check_workers(client, address)
    except BaseException:
        client.close()
        raise
    return client


def _unreachable(address: str, exc: BaseException) -> InvalidInputError:
    reason = " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(exc, ConnectionRefusedError):
        problem = f"no Dask scheduler answered: nothing listens there ({reason})"
    elif isinstance(exc, (OSError, TimeoutError)):
        problem = f"no Dask scheduler answered within {CONNECT_TIMEOUT:g} s ({reason})"
    elif isinstance(exc, ValueError):
        problem = f"not an address of a Dask scheduler ({reason})"
    else:  # bytes that are not Dask's protocol
        problem = "what answered there is not a Dask scheduler"
    return InvalidInputError(
        f"--scheduler {address}: {problem}. Start one with `dask scheduler` and give the "
        "address it prints (tcp://HOST:8786), or run without --scheduler."
    )


def _refused(address: str) -> None:
    """A TCP address where nothing listens fails at once (Dask retries until its timeout,
    as a scheduler may be starting)."""
    import socket

    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(address)
        if scheme != "tcp":
            return
        host, port = parse_host_port(location)
    except (ValueError, TypeError):
        return  # the Client's own parser says what is wrong
    try:
        socket.create_connection((host, port), timeout=CONNECT_TIMEOUT).close()
    except ConnectionRefusedError as exc:
        raise _unreachable(address, exc) from None
    except OSError:
        return  # unreachable, unknown host, ...: Dask's connect reports it


def _probe(address: str) -> None:
    """Ask ``address`` who it is before a Client is made: a Client that fails to start
    leaves a half-open object behind that blocks the exit for seconds and prints
    tracebacks; a malformed address or something other than a Dask scheduler is
    refused here with one line."""
    import asyncio

    if not isinstance(address, str) or not address.strip():
        raise InvalidInputError(
            f"--scheduler must be an address such as tcp://HOST:8786; got {address!r}."
        )

    _refused(address.strip())

    async def identity():
        from distributed.comm import connect

        comm = await connect(address, timeout=CONNECT_TIMEOUT)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await asyncio.wait_for(comm.read(), CONNECT_TIMEOUT)
        finally:
            comm.abort()

    async def bounded():
        # the whole exchange: a server that accepts and stays silent must not hang us
        return await asyncio.wait_for(identity(), 2 * CONNECT_TIMEOUT)

    try:
        reply = asyncio.run(bounded())
    except Exception as exc:  # refused, timed out, bad scheme, garbage on the wire, ...
        raise _unreachable(address, exc) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise _unreachable(address, RuntimeError(f"it answered {str(reply)[:60]!r}"))


def _check_workers(client, address: str) -> None:
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
    except (TimeoutError, OSError):
        raise InvalidInputError(
            f"--scheduler {address}: the cluster has no worker after {WORKER_TIMEOUT:g} s; "
            f"start one with `dask worker {address}`."
        ) from None
    for package in SAME_VERSIONS:
        here = importlib.metadata.version(package)
        try:
            there = client.run(importlib.metadata.version, package)
        except importlib.metadata.PackageNotFoundError:
            raise InvalidInputError(
                f"--scheduler {address}: a worker has no {package} installed; install prsr "
                "(the same version as here) where the workers run."
            ) from None
        other = {w: v for w, v in there.items() if v != here}
        if other:
            worker, version = next(iter(other.items()))
            raise InvalidInputError(
                f"--scheduler {address}: worker {worker} runs {package} {version}, this "
                f"process {here}; install the same versions on the workers (results must "
                "not depend on where a scene ran)."
            )


@contextlib.contextmanager
def executor(client):
    """The cluster as a :class:`concurrent.futures.Executor` (None: yields None);
    closes the client afterwards."""
    if client is None:
        yield None
        return
    try:
        # pure=False: every task runs, even two with equal arguments
        yield client.get_executor(pure=False)
    finally:
        client.close()
