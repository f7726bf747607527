"""Every True/False argument of the public API refuses anything else (a string such as "no"
is truthy and would silently mean True), and says so before any work."""

from __future__ import annotations

import numpy as np
import pytest

from prsr import sample_posterior
from prsr.exceptions import InvalidInputError
from prsr.experiments.reproduction import reproduce
from prsr.experiments.study import unload_containers
from prsr.io import Scene, load_points, load_probabilities, save_points
from prsr.policies import recommended
from prsr.scene._checks import check_scene
from prsr.scene.geometry import Box
from prsr.scene.phantoms import check_phantom_options
from prsr.sim import generate_dataset, remove_box, simulate_configuration

P = np.full((3, 3), 0.3)
BOXES = [Box((0.4, 0.4, 0.4), (0.0, 1.0, 0.2))]
SCENE = Scene(ids=("A",), boxes=tuple(BOXES))

# (call with the flag set to "yes", its name): files named need not exist, and the
# simulations are never reached: the flag is checked first.
CALLS = [
    (lambda v: sample_posterior(P, progress=v), "progress"),
    (lambda v: load_points("missing.ply", return_dropped=v), "return_dropped"),
    (lambda v: save_points("out.ply", np.zeros((1, 3)), binary=v), "binary"),
    (lambda v: load_probabilities("missing.npy", return_diagonal=v), "return_diagonal"),
    (lambda v: recommended(physics=v), "physics"),
    (lambda v: recommended(risk=v), "risk"),
    (lambda v: recommended(rule_out_above=v), "rule_out_above"),
    (lambda v: check_scene(SCENE, allow_outside=v), "allow_outside"),
    (lambda v: check_scene(SCENE, allow_overlap=v), "allow_overlap"),
    (lambda v: check_phantom_options(split=v), "phantom option split"),
    (lambda v: generate_dataset("data", 1, 0, progress=v), "progress"),
    (lambda v: simulate_configuration(BOXES, settle=v), "settle"),
    (lambda v: remove_box(BOXES, 0, require_settled=v), "require_settled"),
    (lambda v: unload_containers(1, ["height"], ["perfect"], record_frames=v), "record_frames"),
    (lambda v: reproduce("unused", small=v), "small"),
    (lambda v: reproduce("unused", quiet=v), "quiet"),
    (lambda v: reproduce("unused", recommended=v), "recommended"),
]


@pytest.mark.parametrize(
    "call, name", CALLS, ids=[f"{i}-{name}" for i, (_, name) in enumerate(CALLS)]
)
def test_a_flag_given_a_string_is_refused_by_name(call, name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InvalidInputError, match=rf"^{name} must be True or False; got 'yes'\.$"):
        call("yes")
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_numpy_bools_are_flags_too():
    post = sample_posterior(P, progress=np.False_, random_state=0)
    assert post.marginals.shape == (3, 3)
    assert recommended(physics=np.False_).removal_check is None
