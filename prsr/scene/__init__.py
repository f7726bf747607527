"""Scene data, free of pybullet: boxes and their geometry, point clouds, simulated scenes,
seeds, incomplete sets of detected boxes, data set loading and checks of a user's scene."""

from .points import check_points

__all__ = ["check_points"]
