# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 03: Possible worlds, the payoff matrix and the decision
#
# Sections III.B to IV of Mojtahedzadeh et al. (ICRA 2014). A classifier gives, for
# every ordered pair of detected boxes, the probability `P[i, j]` that box *i*
# supports box *j*. This notebook turns those independent numbers into a
# distribution over *consistent worlds* (support graphs that respect
# transitivity), builds the paper's payoff matrix (Table II) and takes the
# minimum-expected-cost decision (Eq. 12-13).
#
# It runs top to bottom as a script, too: `python notebooks/03_possible_worlds_and_decision.py`.
# With `PRSR_SMOKE=1` (what the test suite sets) it does the same on smaller sizes.

# %%
import os
import time

import matplotlib.pyplot as plt
import numpy as np

import prsr
from prsr import plotting
from prsr.exact import exact_posterior, payoff_matrix
from prsr.reference import filtered_worlds
from prsr.worlds import consistent_worlds, count_consistent_worlds

SMOKE = os.environ.get("PRSR_SMOKE") == "1"
MAX_N = 5 if SMOKE else 7

# %% [markdown]
# ## Worlds and consistent worlds
#
# A world assigns true or false to each of the $m = n(n-1)$ support variables: $2^m$
# worlds. Only the transitive ones are consistent; they are the *preorders* on the
# n boxes (OEIS A000798). `consistent_worlds` builds them directly; the paper filters
# all $2^m$ assignments, which we repeat for small n as an independent check.

# %%
print(f"{'n':>2} {'2^(n(n-1))':>16} {'consistent':>11} {'share':>9}  {'filter agrees':>13}")
for n in range(1, MAX_N + 1):
    q = 2 ** (n * (n - 1))
    q_consistent = count_consistent_worlds(n)
    agrees = ""
    if n <= 4:
        agrees = str(len(filtered_worlds(n)) == q_consistent)
    print(f"{n:>2} {q:>16,} {q_consistent:>11,} {q_consistent / q:>9.2%}  {agrees:>13}")

# %% [markdown]
# ## The paper's Fig. 2: one consistent and one inconsistent world
#
# Four boxes A, B, C, D. In Fig. 2b, A supports B, C and D, B supports C and D, and
# D supports C. The cost of removing a box first is the number of boxes it supports
# (Eq. 11): 3, 2, 0 and 1. Fig. 2c has A -> B and B -> D but not A -> D: not
# transitive, so not a consistent world.

# %%
labels = ["A", "B", "C", "D"]
A, B, C, D = range(4)
fig2b = np.zeros((4, 4), dtype=bool)
for i, j in [(A, B), (A, C), (A, D), (B, C), (B, D), (D, C)]:
    fig2b[i, j] = True
fig2c = fig2b.copy()
fig2c[A, D] = False

print("Fig. 2b consistent:", prsr.is_consistent(fig2b))
print("Fig. 2b removal costs:", dict(zip(labels, prsr.world_costs(fig2b).tolist())))
print("Fig. 2c consistent:", prsr.is_consistent(fig2c))
worlds4 = consistent_worlds(4)
print(f"Fig. 2b is one of the {len(worlds4)} consistent worlds of 4 boxes:",
      bool((worlds4 == fig2b).all(axis=(1, 2)).any()))
assert prsr.world_costs(fig2b).tolist() == [3, 2, 0, 1]

# %%
fig, axes = plt.subplots(1, 2, figsize=(9, 4), layout="constrained")
plotting.plot_support_graph(fig2b.astype(float), labels=labels, edge_labels=False, ax=axes[0])
axes[0].set_title("Fig. 2b: a consistent world")
plotting.plot_support_graph(fig2c.astype(float), labels=labels, edge_labels=False, ax=axes[1])
axes[1].set_title("Fig. 2c: not transitive (A -> B -> D, no A -> D)")

# %% [markdown]
# ## Uncertain support: from P to the payoff matrix
#
# Now the classifier is unsure. Here is a P for the same four boxes that leans
# towards Fig. 2b (`P[i, j]` = probability that i supports j). The payoff matrix
# (Table II) lists every consistent world with its probability (Eq. 9-10) and the
# cost of each action in it (Eq. 11).

# %%
P = np.array(
    [
        [0.00, 0.85, 0.40, 0.55],
        [0.10, 0.00, 0.45, 0.80],
        [0.05, 0.10, 0.00, 0.15],
        [0.05, 0.20, 0.75, 0.00],
    ]
)
pm = payoff_matrix(P)
print(f"{len(pm.probabilities)} consistent worlds; probabilities sum to {pm.probabilities.sum():.6f}")
order = np.argsort(-pm.probabilities)[:8]
print(f"{'world':>6} {'P(w)':>7}   " + "  ".join(f"c({s})" for s in labels))
for k in order:
    print(f"{k + 1:>6} {pm.probabilities[k]:>7.4f}   "
          + "  ".join(f"{c:>4d}" for c in pm.costs[k]))
likeliest = pm.worlds[order[0]]
print("the likeliest world is Fig. 2b:", bool((likeliest == fig2b).all()))

# %%
ax = plotting.plot_payoff_matrix(pm, labels=labels, max_worlds=12)

# %% [markdown]
# ## Expected cost and the decision
#
# The expected cost of removing box j first is $\mathrm{EC}(A_j) = \sum_i P(w_i) c_{ij}$
# (Eq. 13): the payoff matrix's probabilities times its costs. Since a cost is a sum of
# edge indicators, linearity of expectation gives the same number as the row sum of the
# posterior marginals, which is all exact inference (and the sampler) computes.

# %%
ec_table = pm.probabilities @ pm.costs
post = exact_posterior(P)
print("EC from the payoff matrix:   ", np.round(ec_table, 4))
print("EC from the marginals (Eq. 13 by linearity):", np.round(post.expected_costs, 4))
assert np.allclose(ec_table, post.expected_costs)

decision = prsr.decide(P)
print(f"decision: remove {labels[decision.action]} first "
      f"(expected cost {decision.expected_costs[decision.action]:.3f}, method {decision.method})")

# %% [markdown]
# Transitivity moves probability: the marginals are not the classifier's P. Compare the
# two matrices, and the support graph the posterior believes in.

# %%
fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), layout="constrained")
plotting.plot_marginals(P, labels=labels, ax=axes[0], title="classifier P (independent)")
plotting.plot_marginals(post.marginals, labels=labels, ax=axes[1],
                        title="posterior marginals (transitive)")
plotting.plot_support_graph(post.marginals, labels=labels, ax=axes[2])

# %% [markdown]
# The clearest case: B sits on A and C on B, but A and C do not touch, so the classifier
# says A supports C with probability only 0.05. Every consistent world with A -> B and
# B -> C must also have A -> C. The constraint pulls both ways: the posterior raises
# P(A supports C) and lowers its belief in A -> B and B -> C, because a world with all
# three edges pays for the unlikely A -> C.

# %%
P3 = np.array([[0.0, 0.9, 0.05], [0.05, 0.0, 0.9], [0.05, 0.05, 0.0]])
M3 = exact_posterior(P3).marginals
for (i, j), name in zip([(0, 2), (0, 1), (1, 2)], ["A -> C", "A -> B", "B -> C"]):
    print(f"P({name}): classifier {P3[i, j]:.2f}, posterior {M3[i, j]:.2f}")
assert M3[0, 2] > P3[0, 2] and M3[0, 1] < P3[0, 1] and M3[1, 2] < P3[1, 2]

# %% [markdown]
# ## How far exact inference goes
#
# Exact marginals need every consistent world, and their number grows super-exponentially.
# The enumeration here handles n = 7 (9.5 million worlds) in a fraction of a second and
# n = 8 (643 million) in seconds; `decide(P)` switches to the sampler beyond n = 7.

# %%
rng = np.random.default_rng(0)
for n in range(3, MAX_N + 1):
    Pn = rng.uniform(0.05, 0.95, size=(n, n))
    start = time.perf_counter()
    post_n = exact_posterior(Pn)
    seconds = time.perf_counter() - start
    print(f"n = {n}: {post_n.num_worlds:>10,} worlds in {seconds:.4f} s, "
          f"decision: box {prsr.decide(Pn).action}")
