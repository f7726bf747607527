"""``random_state`` of the functions whose seed is the recorded identity of a result.

Each takes an int (used and recorded as it is), or a Generator (one draw of
``integers(2**63)``, used and recorded), refuses anything else, and keeps ``seed=`` as a
deprecated alias (a FutureWarning; both at once is an error).
"""

import json

import numpy as np
import pytest

from prsr import Box
from prsr._validation import recorded_seed
from prsr.exceptions import InvalidInputError
from prsr.experiments.paper import real_configuration_scene
from prsr.experiments.reproduction import reproduce
from prsr.experiments.study import container_scenes, unload_containers
from prsr.experiments.unload import unload
from prsr.experiments.unload_report import write_report
from prsr.sim import generate_dataset, generate_scene, simulate_configuration
from prsr.sim.piles import accepted_piles, pile_scene

TINY = {"min_boxes": 3, "max_boxes": 3, "resolution": (24, 18)}
CARTON = (0.4, 0.3, 0.3)


def _same(a, b):
    return (
        a.seed == b.seed
        and np.array_equal(a.points, b.points)
        and np.array_equal(a.point_box, b.point_box)
        and np.array_equal(a.support, b.support)
        and [x.position for x in a.boxes] == [x.position for x in b.boxes]
    )


@pytest.fixture(scope="module")
def scene():
    return generate_scene(5, **TINY)


def _strip_times(d):
    if isinstance(d, dict):
        return {
            k: _strip_times(v)
            for k, v in d.items()
            if "seconds" not in k and k not in ("times", "stages")
        }
    if isinstance(d, list):
        return [_strip_times(v) for v in d]
    return d


def _without_times(d) -> str:
    """A result's plain data without its wall-clock timings, as JSON (NaN == NaN)."""
    return json.dumps(_strip_times(d), sort_keys=True)


def _tower():
    return [Box(CARTON, (0.0, 2.5, 0.15)), Box(CARTON, (0.0, 2.5, 0.45))]


def test_recorded_seed_takes_ints_as_they_are():
    assert recorded_seed(0) == 0
    assert recorded_seed(np.int64(12)) == 12
    assert type(recorded_seed(np.int64(12))) is int


def test_recorded_seed_draws_one_int_from_a_generator():
    g = np.random.default_rng(3)
    first, second = recorded_seed(g), recorded_seed(g)
    # the documented rule, applied by hand to an independent generator of the same seed
    ref = np.random.default_rng(3)
    assert [first, second] == [int(ref.integers(2**63)), int(ref.integers(2**63))]
    assert first != second  # the generator advanced
    assert 0 <= first < 2**63


@pytest.mark.parametrize(
    "value, message",
    [
        (None, "None is not accepted"),
        (-1, "non-negative int"),
        (1.5, "got 1.5 of type float"),
        (True, "got True of type bool"),
        ("0", "got '0' of type str"),
        (np.random.RandomState(0), "of type RandomState"),
    ],
)
def test_recorded_seed_refuses_anything_else(value, message):
    with pytest.raises(InvalidInputError, match=message) as info:
        recorded_seed(value)
    assert "random_state" in str(info.value)
    assert "\n" not in str(info.value)


def test_generate_scene_int_generator_and_alias(scene):
    g = np.random.default_rng(11)
    drawn = int(np.random.default_rng(11).integers(2**63))
    from_generator = generate_scene(g, **TINY)
    assert from_generator.seed == drawn
    assert _same(from_generator, generate_scene(random_state=drawn, **TINY))
    with pytest.warns(FutureWarning, match=r"generate_scene\(seed=\.\.\.\) is deprecated.*"):
        old = generate_scene(seed=5, **TINY)
    assert _same(old, scene) and old.seed == 5


def test_simulate_configuration_alias_and_generator():
    new = simulate_configuration(_tower(), random_state=4, resolution=(24, 18))
    with pytest.warns(FutureWarning, match="pass random_state=4 instead"):
        old = simulate_configuration(_tower(), seed=4, resolution=(24, 18))
    assert _same(new, old) and new.seed == 4
    drawn = simulate_configuration(
        _tower(), random_state=np.random.default_rng(2), resolution=(24, 18)
    )
    assert drawn.seed == int(np.random.default_rng(2).integers(2**63))


def test_unload_alias_gives_the_same_run(scene):
    new = unload(scene, "random", "incomplete+noisy", random_state=7)
    with pytest.warns(FutureWarning, match=r"unload\(seed=\.\.\.\)"):
        old = unload(scene, "random", "incomplete+noisy", seed=7)
    assert _without_times(new.to_dict()) == _without_times(old.to_dict())
    assert new.seed == 7
    g = unload(scene, "random", "incomplete+noisy", random_state=np.random.default_rng(1))
    assert g.seed == int(np.random.default_rng(1).integers(2**63))
    again = unload(scene, "random", "incomplete+noisy", random_state=g.seed)
    assert _without_times(g.to_dict()) == _without_times(again.to_dict())


def test_unload_containers_alias_gives_the_same_study():
    new = unload_containers(2, ["height", "random"], random_state=1, scene_options=TINY)
    with pytest.warns(FutureWarning, match="unload_containers"):
        old = unload_containers(2, ["height", "random"], seed=1, scene_options=TINY)
    assert _without_times(new.to_dict()) == _without_times(old.to_dict()) and new.seed == 1
    with pytest.warns(FutureWarning, match="container_scenes"):
        scenes = container_scenes(2, seed=1, scene_options=TINY)
    assert all(
        _same(a, b) for a, b in zip(scenes, container_scenes(2, random_state=1, scene_options=TINY))
    )


CALLS = {
    "generate_scene": lambda **kw: generate_scene(**kw, **TINY),
    "simulate_configuration": lambda **kw: simulate_configuration(_tower(), **kw),
    "pile_scene": lambda **kw: pile_scene(_tower(), **kw),
    "accepted_piles": lambda **kw: accepted_piles(**kw, count=1),
    "real_configuration_scene": lambda **kw: real_configuration_scene(**kw),
    "generate_dataset": lambda **kw: generate_dataset("never-written", 1, **kw),
    "unload": lambda **kw: unload(generate_scene(5, **TINY), **kw),
    "container_scenes": lambda **kw: container_scenes(1, **kw),
    "unload_containers": lambda **kw: unload_containers(1, **kw),
    "write_report": lambda **kw: write_report(
        "never-written", containers=1, jobs=1, scene_options={}, progress=False, **kw
    ),
    "reproduce": lambda **kw: reproduce("never-written", **kw),
}


@pytest.mark.parametrize("name", sorted(CALLS))
def test_both_names_at_once_are_refused(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InvalidInputError, match=f"{name}: got both random_state=0 and seed=1"):
        CALLS[name](random_state=0, seed=1)
    assert not (tmp_path / "never-written").exists()


@pytest.mark.parametrize("name", sorted(CALLS))
def test_none_is_refused_before_any_work(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InvalidInputError, match=r"random_state must be .*None is not accepted"):
        CALLS[name](random_state=None)
    with pytest.warns(FutureWarning), pytest.raises(InvalidInputError, match="random_state"):
        CALLS[name](seed=None)
    assert not (tmp_path / "never-written").exists()
