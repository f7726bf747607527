# %% [markdown]
# # 02 · Learning support relations
#
# The paper's section III.A: for every ordered pair (X, Y) of detected boxes, a feature
# vector of 19 values — centroid distance, the difference of the axis-aligned bounding
# boxes, and point-density (DBAF) features at six points around each centroid — and an
# SVM with calibrated probabilities giving `P[i, j]`, the probability that box i supports
# box j.
#
# Set `PRSR_SMOKE=1` for the small mode the test suite uses.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

from prsr.classifier import SupportClassifier, load_default_classifier, support_probabilities
from prsr.features import FEATURE_NAMES, pair_features
from prsr.plotting import plot_confusion_matrix, plot_marginals
from prsr.sim import generate_scene, incomplete_sets
from prsr.training import classification_report, pair_dataset, positive_probabilities

SMOKE = os.environ.get("PRSR_SMOKE") == "1"
num_train, num_test = (4, 2) if SMOKE else (24, 8)
options = {"min_boxes": 12, "max_boxes": 16} if SMOKE else {}

# %% [markdown]
# ## Features of one incomplete set

# %%
scene = generate_scene(random_state=100, **options)
subset = incomplete_sets(scene, size=5, num_sets=1, random_state=0)[0]
boxes = [scene.boxes[i] for i in subset]
F = pair_features(boxes, scene.points)
print(F.shape, FEATURE_NAMES[:4])
# dcc is symmetric and the bounding-box difference antisymmetric
assert np.allclose(F[..., 0], F[..., 0].T)
assert np.allclose(F[..., 1:7], -F.transpose(1, 0, 2)[..., 1:7])

# %% [markdown]
# ## Train on some containers, test on others
# A small version of the paper's protocol (Fig. 5a): incomplete sets of 5 detected boxes,
# train and test split by container.

# %%
train_scenes = [generate_scene(random_state=s, **options) for s in range(num_train)]
test_scenes = [generate_scene(random_state=1000 + s, **options) for s in range(num_test)]


def sets_of(scenes, seed):
    return [incomplete_sets(sc, size=5, num_sets=4, random_state=seed + k)
            for k, sc in enumerate(scenes)]


train = pair_dataset(train_scenes, sets_of(train_scenes, 0))
test = pair_dataset(test_scenes, sets_of(test_scenes, 1))
print(f"train: {len(train)} pairs ({train.y.mean():.0%} SUPP); test: {len(test)} pairs")
clf = SupportClassifier(param_grid={"C": [10.0, 1000.0], "gamma": [0.001, 0.01]}, cv=3,
                        class_weight="balanced", random_state=0)
clf.fit(train.X, train.y)
report = classification_report(test.y, positive_probabilities(clf, test.X))
print({k: report[k] for k in ("supp_success", "not_supp_success", "balanced_error_rate")})
assert report["balanced_error_rate"] < 0.5  # better than guessing
plot_confusion_matrix(report["confusion"])

# %% [markdown]
# ## The shipped default model
# Trained by `prsr train` on 200 simulated containers (see docs/learning.md).

# %%
default = load_default_classifier()
P = support_probabilities(boxes, scene.points, default)
assert P.shape == (5, 5) and np.all(np.diag(P) == 0) and np.all((P >= 0) & (P <= 1))
truth = scene.support[np.ix_(subset, subset)]
print("ground truth:\n", truth.astype(int))
fig, axes = plt.subplots(1, 2, figsize=(9, 4))
plot_marginals(P, ax=axes[0])
axes[0].set_title("P from the default model")
plot_marginals(truth.astype(float), ax=axes[1])
axes[1].set_title("ground truth")
