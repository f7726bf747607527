"""The ``prsr`` command line: ``prsr <command> [options]``.

Each command lives in its own module under :mod:`prsr._commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func(args) -> int``.
Exit codes: 0 success, 2 bad input (a :class:`prsr.exceptions.InvalidInputError`
or a usage error), 1 any other failure, 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .exceptions import InvalidInputError, PrsrError

# Command modules, in the order `prsr --help` lists them.
COMMANDS = ["demo", "decide", "simulate", "train", "evaluate", "unload"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="prsr",
        description="Which carton box should a robot unload first? Probabilistic support "
        "relations under incomplete detection.",
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"prsr._commands.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        from . import __version__

        print(__version__)
        return 0
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InvalidInputError as exc:
        print(f"prsr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except PrsrError as exc:
        print(f"prsr {args.command}: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C: one line, as for any other stop
        print(
            f"\nprsr {args.command}: interrupted; the files it wrote are whole (each is "
            "written to a temporary name and renamed), and `prsr simulate` and `prsr train "
            "--data` resume from theirs when run again with the same arguments",
            file=sys.stderr,
        )
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
