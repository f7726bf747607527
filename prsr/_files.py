"""Files written atomically (a temporary file in the target folder, then :func:`os.replace`),
the checks, before any work, that they can be written and that an input file is one,
and numpy's reason for a file it cannot read put in a person's words.

Below every layer (like :mod:`prsr.exceptions`): the model files of :mod:`prsr.learning`
and the reports of :mod:`prsr.io` and :mod:`prsr.experiments` are all written through it;
:mod:`prsr.io` re-exports it."""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

from .exceptions import InvalidInputError

_TMP_NAME_CHARS = 200


def _create_temporary(folder: Path, name: str, suffix: str) -> Path:
    """Create an empty new file next to the target, with mode 0o666 less the umask.

    ``tempfile.mkstemp`` creates 0o600 files, and :func:`os.replace` keeps that mode;
    opening with 0o666 lets the kernel apply the umask (and a folder's default ACL)
    exactly as for a file the user's shell would create.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = folder / f".{name[:_TMP_NAME_CHARS]}.{secrets.token_hex(4)}{suffix}"
        try:
            os.close(os.open(tmp, flags, 0o666))
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(f"no free temporary name next to {folder / name}")  # pragma: no cover


def check_writable(path, option: str = "--out") -> Path:
    """Check, before any work, that a file can be written (atomically) at ``path``.

    Creates and removes a temporary file in the target folder, the way
    :func:`atomic_write_text` will, so that a read-only file system, a folder
    without write permission, a name too long or a path the system refuses is
    reported now rather than after the work.  ``path`` itself is not touched.

    Raises
    ------
    InvalidInputError
        Naming ``option``, the path and the reason.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        _check_writable(path, folder, option)
    except OSError as exc:  # a stat the system refuses (name too long, loop, ...)
        raise InvalidInputError(
            f"{option} {path}: cannot write there ({exc.strerror or exc}); choose another path."
        ) from None
    return path


def _check_writable(path: Path, folder: Path, option: str) -> None:
    size = len(os.fsencode(path.name))
    try:
        name_max = os.pathconf(folder if folder.is_dir() else "/", "PC_NAME_MAX")
    except (OSError, ValueError):  # pragma: no cover - no limit reported
        name_max = None
    if name_max and size > name_max:
        raise InvalidInputError(
            f"{option} {path.name[:40]}...: the file name has {size} bytes; this file system "
            f"allows {name_max}. Give a shorter name."
        )
    if path.is_dir():
        raise InvalidInputError(f"{option} {path}: is a folder; give a file name.")
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise InvalidInputError(f"{option} {path}: the folder {folder} {what}; create it first.")
    try:
        os.unlink(_create_temporary(folder, path.name, ".tmp"))
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise InvalidInputError(
            f"{option} {path}: cannot write in {folder} ({reason}); choose another path."
        ) from None


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file: the same resolved path, or (both existing) the
    same inode, so that a hard link or a symbolic link is caught too."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except (OSError, ValueError):  # a path the system refuses: check_writable says why
        return False


def check_distinct_outputs(outputs: dict, inputs: dict) -> None:
    """Check, before any work, that no output file would replace an input or another output.

    ``outputs`` and ``inputs`` map an option's name (``"--out"``, ``"SCENE.json"``) to its
    path, or to None when it was not given.  ``prsr decide scene.json --out scene.json``
    would otherwise replace the user's scene with the report.

    Raises
    ------
    InvalidInputError
        Naming both options, the path and a way out.

    >>> check_distinct_outputs({"--out": "r.json"}, {"SCENE.json": "s.json"})
    >>> check_distinct_outputs({"--out": "s.json"}, {"SCENE.json": "s.json"})
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: --out s.json: is the file of SCENE.json (s.json);
    writing there would replace it. Give --out another file name.
    """
    given_out = [(k, Path(v)) for k, v in outputs.items() if v is not None]
    given_in = [(k, Path(v)) for k, v in inputs.items() if v is not None]
    for n, (option, path) in enumerate(given_out):
        for other, other_path in given_in + given_out[:n]:
            if _same_file(path, other_path):
                what = (
                    "writing there would replace it"
                    if (other, other_path) in given_in
                    else "one would overwrite the other"
                )
                raise InvalidInputError(
                    f"{option} {path}: is the file of {other} ({other_path}); {what}. "
                    f"Give {option} another file name."
                )


def as_path(value, requirement: str) -> Path:
    """``value`` as a :class:`~pathlib.Path` if it is a str or path-like, else
    InvalidInputError saying ``requirement`` and the value (an int or None given as a path
    is Python's TypeError deep inside otherwise).

    >>> as_path(3, "directory must be a folder's path")
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: directory must be a folder's path; got 3.
    """
    if not isinstance(value, (str, os.PathLike)):
        raise InvalidInputError(f"{requirement}; got {value!r}.")
    return Path(value)


def input_file(path, what: str, allowed: tuple | None = None, hint: str | None = None) -> Path:
    """``path`` as a :class:`~pathlib.Path` to an existing ``what`` file, checked in the
    order a person reads the answers: not a path; a folder (before the extension: a
    folder has none); an extension not in ``allowed`` (``hint`` follows "use", by default
    the list); not found.

    >>> input_file(None, "scene")
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: path must be a scene file's path; got None.
    >>> input_file("cloud.las", "point-cloud", (".npy", ".ply"))
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: cloud.las: unknown point-cloud format '.las'; use one
    of .npy, .ply.
    """
    path = as_path(path, f"path must be a {what} file's path")
    if path.is_dir():
        raise InvalidInputError(f"{path}: expected a {what} file; got a folder.")
    if allowed is not None and path.suffix.lower() not in allowed:
        hint = hint or f"one of {', '.join(allowed)}"
        raise InvalidInputError(f"{path}: unknown {what} format {path.suffix!r}; use {hint}.")
    if not path.exists():
        raise InvalidInputError(f"{path}: {what} file not found.")
    return path


def check_output_folder(path, option: str = "--out") -> Path:
    """Create the output folder ``path`` now (parents too) and check a file can be written in it.

    Raises
    ------
    InvalidInputError
        ``path`` is not a path, is a file, lies below a file, or cannot be created or
        written.
    """
    path = as_path(path, f"{option} must be a folder's path")
    if path.exists() and not path.is_dir():
        raise InvalidInputError(
            f"{option} {path}: is a file, not a folder; give a folder name (it is created)."
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        if isinstance(exc, (FileExistsError, NotADirectoryError)):
            reason = "a part of the path is a file"
        raise InvalidInputError(
            f"{option} {path}: cannot create the folder ({reason}); choose another path."
        ) from None
    check_writable(path / "prsr-write-test", option=option)
    return path


@contextlib.contextmanager
def atomic_target(path: Path, suffix: str = ".tmp"):
    """Yield a temporary path next to ``path``; on success rename it over ``path``.

    On any error the temporary file is removed and ``path`` is left as it was.
    The new file has mode ``0o666`` less the umask, also when it replaces an
    existing file (whose own mode is not kept).
    """
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InvalidInputError(f"{path}: the folder {folder} does not exist; create it first.")
    tmp = _create_temporary(folder, path.name, suffix)
    try:
        yield os.fspath(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def output_path(path, what: str = "file") -> Path:
    """``path`` as a :class:`~pathlib.Path` if it is one (or a str), else InvalidInputError.

    >>> output_path(3, "scene")
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: path must be the scene file's path to write; got 3.
    """
    return as_path(path, f"path must be the {what} file's path to write")


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and :func:`os.replace`.

    Readers see either the old file or the complete new one, never a partial
    write; on error the temporary file is removed and ``path`` is untouched.
    The file gets mode ``0o666`` less the process's umask (``0o644`` with the
    usual umask 022), whether it is new or replaces one (its old mode is not kept).
    """
    path = output_path(path)
    with atomic_target(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    return path


def atomic_write_bytes(path, data: bytes) -> Path:
    """:func:`atomic_write_text` for bytes (a figure, say)."""
    path = output_path(path)
    with atomic_target(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    return path


def numpy_load_reason(exc: Exception, expected: str) -> str:
    """Why ``np.load`` failed, for a person: numpy takes a file that is neither ``.npy``
    nor a zip archive for a pickle and says so, with a hint to load it unsafely;
    that becomes "it is not ``expected``".

    >>> numpy_load_reason(ValueError("This file contains pickled (object) data."), "a .npy file")
    'it is not a .npy file'
    """
    return f"it is not {expected}" if "pickled" in str(exc) else str(exc)
