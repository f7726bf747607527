"""What the development-run scripts share: the seeds they may use, and a generated
block of Markdown written into a docs page between two HTML comments.

``benchmarks/ablation_recommended.py``, ``analyse_decisions.py`` and
``inset_recommended.py`` regenerate sections of ``docs/decisions.md`` with
:func:`replace_block` and read their containers with :func:`parse_seeds`.
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

#: Seeds that judge the recommended maker; never tune, ablate or analyse on them (2323:
#: drawn on 2026-12-25 by ``secrets.randbelow`` for the next evaluation, not yet run).
EVALUATION_SEEDS = (1616, 5150, 6143, 3907, 9431, 7135, 6967, 2323)


def finished_containers(path) -> set:
    """The containers a JSON-lines results file already holds (none if it does not exist),
    so that a run cut short goes on where it stopped."""
    try:
        with open(path) as fh:
            return {json.loads(line)["container"] for line in fh if line.strip()}
    except FileNotFoundError:
        return set()


def parse_seeds(text: str) -> list[tuple[int, int]]:
    """``"7:6,8:8"`` -> ``[(7, 6), (8, 8)]`` (seed, containers), refusing the evaluation seeds.

    >>> parse_seeds("7:6, 8:8")
    [(7, 6), (8, 8)]
    """
    out = []
    for item in text.split(","):
        try:
            seed, count = (int(x) for x in item.split(":"))
        except ValueError:
            raise SystemExit(
                f"--seeds must be SEED:CONTAINERS items separated by commas; got {item!r}."
            ) from None
        if seed in EVALUATION_SEEDS or count < 1 or seed < 0:
            raise SystemExit(
                f"--seeds: seed {seed} with {count} containers is refused (evaluation seeds "
                f"{EVALUATION_SEEDS} are never used for development; containers must be >= 1)."
            )
        out.append((seed, count))
    return out


def run_note(script: str, argv, where: str, seconds: float, processes: int) -> str:
    """How a generated block was made: the command, the data, the time and the load.

    ``argv`` is the script's arguments (``sys.argv[1:]``); the load average is read now.
    """
    load = os.getloadavg()
    command = f"python benchmarks/{script} " + " ".join(argv)
    return (
        f"`{command.strip()}`: {where}, {seconds / 60:.0f} min with {processes} process(es) "
        f"on {platform.node()} ({os.cpu_count()} cores, shared with other jobs; load average "
        f"at the end {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f})."
    )


def markers(name: str) -> tuple[str, str]:
    """The start and end comments of block ``name``."""
    return f"<!-- {name}:start -->", f"<!-- {name}:end -->"


def replace_block(path, name: str, body: str) -> None:
    """Put ``body`` between the markers of block ``name`` in the file at ``path``.

    The text outside the markers is kept byte for byte; without the markers the
    block is appended.  Markers present more than once, or the end before the
    start, are an error (the page would be ambiguous).

    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "page.md"
    >>> _ = f.write_text("head\\n<!-- t:start -->\\nold\\n<!-- t:end -->\\ntail\\n")
    >>> replace_block(f, "t", "new")
    >>> f.read_text()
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


def publish(body: str, note: str, records, *, json_path=None, out=None, block: str) -> None:
    """Print ``body``; write ``records`` with their ``note`` to ``json_path`` and ``body``
    into the ``block`` markers of the page ``out``, where given."""
    print(body)
    if json_path:
        with open(json_path, "w") as fh:
            json.dump({"note": note, "records": records}, fh, indent=1)
    if out:
        replace_block(out, block, body)
