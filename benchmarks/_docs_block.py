"""Write a generated block of Markdown into a docs page, between two HTML comments.

The benchmark scripts that regenerate a docs section call :func:`replace_block`;
it is kept apart from them so that the scripts share one definition of the
markers and ``tests/test_benchmark_scripts.py`` can check it.
"""

from __future__ import annotations

from pathlib import Path


def markers(name: str) -> tuple[str, str]:
    """The start and end comments of block ``name``."""
    return f"<!-- {name}:start -->", f"<!-- {name}:end -->"


def replace_block(path, name: str, body: str) -> None:
    """Put ``body`` between the markers of block ``name`` in the file at ``path``.

    The text outside the markers is kept byte for byte; without the markers the
    block is appended.  Markers present more than once, or the end before the
    start, are an error (the page would be ambiguous).

    >>> import tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), "page.md")
    >>> _ = open(f, "w").write("head\\n<!-- t:start -->\\nold\\n<!-- t:end -->\\ntail\\n")
    >>> replace_block(f, "t", "new")
    >>> open(f).read()
    'head\\n<!-- t:start -->\\n\\nnew\\n\\n<!-- t:end -->\\ntail\\n'
    """
    path = Path(path)
    text = path.read_text() if path.exists() else ""
    start, end = markers(name)
    block = f"{start}\n\n{body.strip()}\n\n{end}"
    n_start, n_end = text.count(start), text.count(end)
    if (n_start, n_end) == (0, 0):
        text = (text.rstrip("\n") + "\n\n" if text else "") + block + "\n"
    elif (n_start, n_end) == (1, 1) and text.index(start) < text.index(end):
        text = text[: text.index(start)] + block + text[text.index(end) + len(end) :]
    else:
        raise SystemExit(
            f"{path}: the markers {start} / {end} must appear once each, start first; "
            f"found {n_start} / {n_end}. Fix the page by hand."
        )
    path.write_text(text)
