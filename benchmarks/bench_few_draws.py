"""An adaptive sampler run of few draws: the stop at R-hat's noise against the run without it.

Run: ``python benchmarks/bench_few_draws.py``.

Prints, measured side by side in one run, for n = 4, 10, 26 and 40 objects (uniform
P in [0, 0.4], seed 1) and ``num_samples`` 20, 50, 100, 300 and the default: the
seconds, the sweeps per chain, the final thinning, the largest R-hat and the warning
of ``prsr.sample_posterior`` (``random_state=0``), with the stop
(``prsr.inference._stopping.too_few_draws``, shipped) and without it (the function
patched to False: the run of before, which thinned on until R-hat passed or
``max_sweeps``).  The default draws never meet the rule, so their two rows agree
bit for bit; the script says whether they do.  Each case runs once per version (the
stop first for n = 4, 10, 26, last for n = 40), after a warm-up run that compiles the
kernels; the default rows after a throwaway run of the same P.
"""

from __future__ import annotations

import os
import platform
import time
import warnings

import numpy as np


def _run(P, num_samples):
    from prsr import sample_posterior

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        post = sample_posterior(P, num_samples=num_samples, random_state=0)
        seconds = time.perf_counter() - t0
    d = post.diagnostics
    said = [str(w.message)[:40] for w in caught]
    return seconds, d["num_sweeps"], d["thin"], d["max_rhat"], said, post.marginals


def main() -> None:
    from prsr.inference import _stopping

    print(
        f"python {platform.python_version()}, {os.cpu_count()} cores, load average "
        f"{tuple(round(x, 1) for x in os.getloadavg())}"
    )
    rng = np.random.default_rng(1)
    shipped = _stopping.too_few_draws
    _run(np.full((4, 4), 0.3) * (1 - np.eye(4)), None)  # compile the kernels
    for n in (4, 10, 26, 40):
        P = rng.uniform(0, 0.4, (n, n))
        np.fill_diagonal(P, 0)
        for num_samples in (20, 50, 100, 300, None):
            rows = {}
            versions = [("stop", shipped), ("no stop", lambda *args: False)]
            if num_samples is None:
                _run(P, None)  # the first run of a new P pays for its allocations: warm it
            for label, rule in versions if n % 20 else versions[::-1]:  # either order
                _stopping.too_few_draws = rule
                try:
                    rows[label] = _run(P, num_samples)
                finally:
                    _stopping.too_few_draws = shipped
            for label, (s, sweeps, thin, rhat, said, _) in rows.items():
                print(
                    f"n = {n:2d}, num_samples {num_samples or 'default'!s:>7}, {label:7}: "
                    f"{s:7.3f} s, {sweeps:9d} sweeps, thin {thin:6d}, max R-hat {rhat:.4f}, "
                    f"warned: {said[0] + '...' if said else 'no'}"
                )
            a, b = rows["stop"], rows["no stop"]
            same = a[1] == b[1] and np.array_equal(a[5], b[5])
            print(f"        time ratio stop / no stop {a[0] / b[0]:.3g}; the same run: {same}")
    print(f"load average at the end {tuple(round(x, 1) for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
