"""``prsr evaluate``: rerun the paper's decision-making experiments (section V.B).

The simulated evaluation (Fig. 4) and the real configuration rebuilt in
simulation (Fig. 6), for every decision maker of :mod:`prsr.policies`; writes
``results.json``, ``results.md`` and the figures to ``--out``
(:func:`prsr.evaluation.reproduce`).
"""

from __future__ import annotations

import sys

from . import _cluster
from ._args import processes

HELP = "reproduce the paper's decision-making results (Fig. 4 and Fig. 6) against baselines"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help=HELP,
        description=(
            "Simulate test containers, the rebuilt 7-box real configuration and five drawn "
            "piles, train the classifiers, let every decision maker (SVM+payoff, independent, "
            "height, random, oracle) choose in every incomplete set, and write results.json, "
            "results.md (with paired tests) and figures/eval_fig4.png (eval_fig4_local.png "
            "for local sets), figures/eval_fig6.png, figures/eval_fig6_piles.png to --out. "
            "Seeded: the same command "
            "gives the same numbers. Simulated scenes are cached under OUT/cache."
        ),
    )
    p.add_argument("--out", metavar="DIR", default="prsr-evaluation", help="output folder")
    p.add_argument("--seed", type=int, default=0, help="seed of every random step (default 0)")
    p.add_argument(
        "--small", action="store_true", help="reduced run (a few scenes; a minute or two)"
    )
    p.add_argument(
        "--classifier",
        choices=("auto", "default", "train"),
        default="auto",
        help="classifier of the simulated evaluation: the shipped default model, one trained "
        "here on fresh scenes, or auto (default model if it loads, else train)",
    )
    p.add_argument(
        "--protocol",
        choices=("random", "local", "both"),
        default="both",
        help="incomplete sets of the simulated evaluation: random detected boxes (the "
        "paper's), local ones (a detected box and its 4 nearest detected neighbours), or "
        "both side by side (default)",
    )
    p.add_argument(
        "--processes", type=processes, default=None, metavar="N", help="simulation worker processes"
    )
    p.add_argument(
        "--recommended",
        action="store_true",
        help="also evaluate the recommended decision maker (as it is and without unseen load) "
        "in the simulated evaluation; the paper's makers' numbers do not change",
    )
    _cluster.add_option(p, "simulations")
    p.add_argument("--quiet", action="store_true", help="no progress bars or summary")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..exceptions import InvalidInputError
    from ..experiments.reproduction import markdown_report, reproduce

    if args.seed < 0:
        raise InvalidInputError(f"--seed must be a non-negative integer; got {args.seed}.")
    if args.processes is not None and args.processes < 1:
        raise InvalidInputError(f"--processes must be >= 1; got {args.processes}.")
    from ..io import check_output_folder

    _cluster.check_options(args, "--processes")
    client = _cluster.connect(args.scheduler) if args.scheduler else None
    check_output_folder(args.out, "--out")  # after the scheduler answered: nothing made in vain
    with _cluster.executor(client) as cluster:
        results = reproduce(
            args.out,
            small=args.small,
            random_state=args.seed,
            classifier=args.classifier,
            protocol=args.protocol,
            processes=args.processes,
            quiet=args.quiet,
            executor=cluster,
            recommended=args.recommended,
        )
    if not args.quiet:
        sys.stdout.write(markdown_report(results))
        print(f"\nwritten to {args.out}/ (results.json, results.md, figures/)")
    return 0
