"""Physics simulation of container scenes (pybullet): the only part of prsr using pybullet.

Random stacks of cartons (:func:`generate_scene`) or given boxes
(:func:`simulate_configuration`) are settled under gravity, scanned by a simulated
range sensor at the door (:func:`scan`) and labelled with ground-truth support
relations (:func:`support_ground_truth`: resting contact forces checked by removal
tests, closed transitively), following Section V of Mojtahedzadeh et al. (ICRA 2014).
Data sets of many scenes are written and read by :func:`generate_dataset` and
:func:`load_dataset`.  The scene data (:class:`SimulatedScene`, :func:`derive_seed`,
:func:`incomplete_sets`, :func:`load_dataset`, the option classes) live in the
pybullet-free :mod:`prsr.scene` and are re-exported here.

Frame: metres, z up; container interior x in [-W/2, W/2], y in [0, L] (door at
y = 0, back wall at y = L), z in [0, H] with the floor top at z = 0.
"""

from ..scene.dataset import (
    SimulatedDataset,
    dataset_pairs,
    labelled_pairs,
    load_dataset,
    nontransitive_fraction,
)
from ..scene.incomplete import incomplete_sets
from ..scene.options import (
    Container,
    GroundTruthOptions,
    LayoutOptions,
    PhysicsOptions,
    SensorOptions,
)
from ..scene.simulated import SimulatedScene, derive_seed
from ..scene.simulation_options import SimulationOptions
from .dataset import generate_dataset
from .labels import GroundTruth, support_ground_truth
from .physics import RemovalResult, SettleResult, removal_test, remove_box, settle
from .scene import (
    draw_layout,
    generate_scene,
    simulate_configuration,
    versions,
)
from .sensor import kinect_axial_sigma, kinect_lateral_sigma, scan

__all__ = [
    "Container",
    "GroundTruth",
    "GroundTruthOptions",
    "LayoutOptions",
    "PhysicsOptions",
    "RemovalResult",
    "SensorOptions",
    "SettleResult",
    "SimulatedDataset",
    "SimulatedScene",
    "SimulationOptions",
    "dataset_pairs",
    "derive_seed",
    "draw_layout",
    "generate_dataset",
    "generate_scene",
    "incomplete_sets",
    "kinect_axial_sigma",
    "kinect_lateral_sigma",
    "labelled_pairs",
    "load_dataset",
    "nontransitive_fraction",
    "removal_test",
    "remove_box",
    "scan",
    "settle",
    "simulate_configuration",
    "support_ground_truth",
    "versions",
]
