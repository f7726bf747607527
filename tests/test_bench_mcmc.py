"""The summary of ``benchmarks/bench_mcmc.py``'s part 8: issue 14's 2 s target on the hard
40-box P, counted over single runs and over each case's fastest turn."""


def _row(seconds):
    return {"seconds": seconds, "rhat": 1.005, "rounds": 2, "action": 3, "warned": False}


def test_the_hard_target_counts_runs_and_each_cases_fastest_turn(benchmark_scripts, capsys):
    bench = benchmark_scripts(bench="bench_mcmc").bench
    rows = {
        ("hard 0", "0"): {"after": _row(2.5), "before": _row(1.0)},
        ("hard 0", "0'"): {"after": _row(1.5), "before": _row(3.0)},
        ("hard 0", "0''"): {"after": _row(2.2), "before": _row(3.1)},
        ("hard 1", "4"): {"after": _row(2.1), "before": _row(1.9)},
        ("stacked 0", "0"): {"after": _row(9.0), "before": _row(9.0)},  # not a hard case
    }
    bench._hard_target(rows, ["after", "before"])
    out = capsys.readouterr().out.splitlines()
    assert out == [
        "  after: hard P under 2 s in 1 of 4 runs; in 1 of 2 cases by their fastest turn "
        "(slowest 2.10 s)",
        "  before: hard P under 2 s in 2 of 4 runs; in 2 of 2 cases by their fastest turn "
        "(slowest 1.90 s)",
    ]
