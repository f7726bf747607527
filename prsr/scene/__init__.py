"""Scene data, free of pybullet: boxes and their geometry, point clouds, simulated scenes,
seeds of sub-streams, incomplete sets of detected boxes, data sets on disk, the options
of a simulated container, and checks of a user's scene.

Frame: metres, z up; container interior x in [-W/2, W/2], y in [0, L] (door at
y = 0), z in [0, H] with the floor top at z = 0.
"""

from .dataset import (
    SimulatedDataset,
    dataset_pairs,
    labelled_pairs,
    load_dataset,
    nontransitive_fraction,
)
from .geometry import Box, box_arrays, overlapping_pairs, quaternion_matrix, yaw_quaternion
from .incomplete import incomplete_sets
from .options import Container, GroundTruthOptions, LayoutOptions, PhysicsOptions, SensorOptions
from .points import check_points
from .simulated import SimulatedScene, derive_seed
from .simulation_options import SimulationOptions, make_options

__all__ = [
    "Box",
    "Container",
    "GroundTruthOptions",
    "LayoutOptions",
    "PhysicsOptions",
    "SensorOptions",
    "SimulatedDataset",
    "SimulatedScene",
    "SimulationOptions",
    "box_arrays",
    "check_points",
    "dataset_pairs",
    "derive_seed",
    "incomplete_sets",
    "labelled_pairs",
    "load_dataset",
    "make_options",
    "nontransitive_fraction",
    "overlapping_pairs",
    "quaternion_matrix",
    "yaw_quaternion",
]
