# %% [markdown]
# # 01 · Simulating and sensing a container
#
# `prsr.sim` builds the paper's simulated data (section V): a random stack of carton
# boxes in a 20-ft container, settled under gravity in pybullet, scanned by a Kinect-like
# range sensor at the open door, and labelled by removal tests (X supports Y when removing
# X makes Y move).
#
# Set `PRSR_SMOKE=1` for the small mode the test suite uses.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

from prsr import Box
from prsr.plotting import plot_scene, plot_support_graph
from prsr.sim import generate_scene, nontransitive_fraction, simulate_configuration

SMOKE = os.environ.get("PRSR_SMOKE") == "1"
options = {"min_boxes": 8, "max_boxes": 10} if SMOKE else {}

# %% [markdown]
# ## A random container
# Frame: metres, z up, the door at y = 0, the back wall at y = L.

# %%
scene = generate_scene(random_state=3, **options)
print(f"{scene.n} boxes, {len(scene.points)} points, {len(scene.detectable)} detectable")
frac = nontransitive_fraction(scene.support)  # NaN when no chain i -> j -> k exists
print(f"{scene.support.sum()} support relations; non-transitive chains in the ground truth: "
      + ("none to test" if np.isnan(frac) else f"{frac:.1%}"))
assert len(scene.detectable) <= scene.n
assert set(np.unique(scene.point_box)) <= set(range(-1, scene.n))

ax = plot_scene(scene.boxes, scene.points, scene.point_box)
ax.set_title("settled container and its scan")

# %% [markdown]
# ## Points lie on the surfaces they hit
# With the sensor noise switched off, every point of a box lies on that box's surface.

# %%
quiet = generate_scene(random_state=3, noise=False, **options)
on_box = quiet.point_box >= 0
k = int(quiet.point_box[on_box][0])
box = quiet.boxes[k]
local = (quiet.points[quiet.point_box == k] - box.position) @ box.rotation
gap = np.abs(np.abs(local) - 0.5 * np.asarray(box.size)).min(axis=1)
print(f"box {k}: largest distance of its points to its surface {gap.max():.2e} m")
assert gap.max() < 1e-4

# %% [markdown]
# ## A configuration whose support relations we know
# A tower of three boxes: the bottom supports both, the middle supports the top.

# %%
tower = [Box(size=(0.6, 0.4, 0.4), position=(0.0, 1.5, 0.2 + 0.4 * k)) for k in range(3)]
t = simulate_configuration(tower, random_state=0)
print(t.support.astype(int))
assert t.support.tolist() == [[False, True, True], [False, False, True], [False, False, False]]
fig, ax = plt.subplots()
plot_support_graph(t.support.astype(float), labels=["bottom", "middle", "top"], ax=ax)
