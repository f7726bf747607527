"""Helpers shared by the figures: axes, square matrices, labels."""

import numpy as np

from .._validation import float_array
from ..exceptions import InvalidInputError


def new_axes(ax, projection=None, figsize=(6.0, 5.0)):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    # Constrained layout clips the labels of 3D axes; keep it for 2D ones.
    fig = plt.figure(figsize=figsize, layout=None if projection else "constrained")
    return fig.add_subplot(projection=projection)


def square_matrix(matrix, name: str) -> np.ndarray:
    arr = float_array(matrix, f"{name} must be a square (n, n) matrix of numbers")
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise InvalidInputError(f"{name} must be a square (n, n) matrix; got shape {arr.shape}.")
    return arr


def matrix_labels(labels, n: int, name: str = "labels") -> list[str]:
    if labels is None:
        return [str(k) for k in range(n)]
    labels = [str(v) for v in labels]
    if len(labels) != n:
        raise InvalidInputError(f"{name} must have one entry per object ({n}); got {len(labels)}.")
    return labels
