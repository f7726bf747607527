# %% [markdown]
# # 04 · The constrained sampler against exact inference
#
# Exact enumeration of the consistent worlds (preorders) stops at n = 8 boxes; a
# container holds 30-40. `prsr.sample_posterior` runs a constrained MCMC sampler over
# consistent worlds (single-edge Gibbs plus moves that reach worlds where three or more
# boxes support each other). Here we check it against exact inference where both run,
# show why the single-edge kernel alone is biased, and run a whole container.
#
# Set `PRSR_SMOKE=1` for the small mode the test suite uses.

# %%
import os
import time

import matplotlib.pyplot as plt
import numpy as np

import prsr
from prsr.plotting import plot_marginals

SMOKE = os.environ.get("PRSR_SMOKE") == "1"
rng = np.random.default_rng(4)

# %% [markdown]
# ## Sampler and exact marginals on six boxes
# `P[i, j]` is the probability that box i supports box j.

# %%
n = 6
P = rng.uniform(0.05, 0.95, (n, n))
exact = prsr.exact_posterior(P)
mcmc = prsr.sample_posterior(P, random_state=0)
err = np.abs(mcmc.marginals - exact.marginals)
print(f"max |mcmc - exact| = {err.max():.4f}; max MCSE = {mcmc.diagnostics['mcse'].max():.4f}; "
      f"max R-hat = {mcmc.diagnostics['max_rhat']:.4f}")
assert err.max() < 0.02

fig, axes = plt.subplots(1, 2, figsize=(10, 4))
plot_marginals(exact.marginals, ax=axes[0])
axes[0].set_title("exact")
plot_marginals(mcmc.marginals, ax=axes[1])
axes[1].set_title("sampler")
fig.tight_layout()

# %% [markdown]
# ## Why single-edge moves are not enough
# When every prior is 0.9, the likeliest worlds put several boxes in one class (they all
# support each other). Single-edge Gibbs cannot enter or leave such a class: every single
# flip of its edges breaks transitivity. The `kernel="single-edge"` ablation shows the bias.

# %%
n = 5
P = np.full((n, n), 0.9)
exact = prsr.exact_posterior(P)
full = prsr.sample_posterior(P, random_state=1)
import warnings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # the ablation may not converge: that is the point
    single = prsr.sample_posterior(P, random_state=1, kernel="single-edge", init="empty")
bias_full = np.abs(full.marginals - exact.marginals).max()
bias_single = np.abs(single.marginals - exact.marginals).max()
print(f"max error, full kernel: {bias_full:.4f}; single-edge kernel: {bias_single:.4f}")
assert bias_full < 0.02 < bias_single

# %% [markdown]
# ## A whole container: 40 boxes
# A sparse P like the classifier's on a real container: most pairs do not touch.

# %%
n = 40
P = rng.uniform(0.01, 0.1, (n, n))
for j in range(1, n):  # each box rests on one or two boxes below it
    for i in rng.choice(j, size=min(j, 2), replace=False):
        P[i, j] = rng.uniform(0.6, 0.95)
t0 = time.perf_counter()
d = prsr.decide(P, random_state=0)
seconds = time.perf_counter() - t0
print(f"method={d.method}; remove box {d.action}; {seconds:.2f} s; "
      f"max R-hat {d.diagnostics['max_rhat']:.4f}; min ESS {d.diagnostics['min_ess']:.0f}")
assert d.method == "mcmc" and d.diagnostics["max_rhat"] <= 1.01
