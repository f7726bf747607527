"""The figure and the interactive page of ``prsr decide`` (``--figure``, ``--html``):
their paths checked before any work, the files written after the decision."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..exceptions import InvalidInputError

_FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
_HTML_SUFFIXES = (".html", ".htm")


def check_views(args: argparse.Namespace) -> None:
    """--figure, --html and --edge-threshold, checked before any work."""
    import math

    from ..io import check_writable

    t = args.edge_threshold
    if not (math.isfinite(t) and 0.0 <= t <= 1.0):
        raise InvalidInputError(f"--edge-threshold must be a probability in [0, 1]; got {t}.")
    for option, value, suffixes in (
        ("--figure", args.figure, _FIGURE_SUFFIXES),
        ("--html", args.html, _HTML_SUFFIXES),
    ):
        if value is None:
            continue
        path = Path(value)
        if path.is_dir():
            raise InvalidInputError(f"{option} {path}: is a folder; give a file name.")
        if path.suffix.lower() not in suffixes:
            got = repr(path.suffix) if path.suffix else "no extension"
            raise InvalidInputError(
                f"{option} {path}: the extension must be one of {', '.join(suffixes)} "
                f"(got {got}); e.g. {option} decision{suffixes[0]}."
            )
        check_writable(path, option)


def write_views(args: argparse.Namespace, scene, points, decision) -> None:
    from ..io import atomic_write_bytes, atomic_write_text

    if args.figure is not None:
        import io

        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..plotting import plot_decision

        fig = plot_decision(
            scene.boxes, decision, points, labels=scene.ids, threshold=args.edge_threshold
        )
        buffer = io.BytesIO()
        fig.savefig(buffer, format=Path(args.figure).suffix.lower()[1:], dpi=110)
        plt.close(fig)
        atomic_write_bytes(args.figure, buffer.getvalue())
    if args.html is not None:
        from ..interactive import decision_html

        page = decision_html(
            scene.boxes, decision, labels=scene.ids, points=points, threshold=args.edge_threshold
        )
        atomic_write_text(args.html, page)
