"""The two base classes of every decision maker: :class:`DecisionMaker` (choose from
the boxes and the cloud) and :class:`ProbabilityDecisionMaker` (choose from the
support probabilities ``P[i, j]`` = P(box i supports box j) that a classifier gives).
The makers themselves are in :mod:`prsr.decision.policies` and
:mod:`prsr.decision.recommended`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import check_probability_matrix
from ..exceptions import InvalidInputError
from ..learning.model_file import load_default_classifier
from ..learning.probabilities import check_classifier, support_probabilities
from ..scene import Box, check_boxes, check_points
from ..scene._frame import warn_frame
from ..scene.geometry import warn_overlapping
from ._result import Decision

__all__ = ["DecisionMaker", "ProbabilityDecisionMaker"]


class DecisionMaker:
    """Base class: ``choose(boxes, points)`` returns the box to remove first.

    Subclasses implement :meth:`choose`.  ``name`` labels the maker in tables
    and figures.
    """

    name = "decision maker"

    def choose(
        self,
        boxes: Sequence[Box],
        points,
        *,
        random_state=None,
        support=None,
    ) -> Decision:
        """Choose the box of ``boxes`` to remove first.

        Parameters
        ----------
        boxes : sequence of prsr.Box, length n
            The detected boxes of the incomplete set.
        points : array_like of shape (N, 3)
            The scene's point cloud (may be empty).
        random_state : None, int or numpy.random.Generator
            For makers that draw at random (random choice, the sampler).
        support : array_like of bool, shape (n, n), optional
            Ground truth of the set (``support[i, j]``: box i supports box j).
            Read only by :class:`OracleDecisionMaker`; the others ignore it.

        Returns
        -------
        Decision
        The box to remove first (``action``, also ``index``) and what the maker
        minimised, where it has it (``expected_costs``, ``P``, ``posterior``).
        """
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class ProbabilityDecisionMaker(DecisionMaker):
    """A decision maker that reads the support probabilities P of the set.

    ``choose`` estimates P with :func:`prsr.classifier.support_probabilities`
    (``classifier=None``: the default model, loaded once) and passes it to
    :meth:`choose_from_probabilities`.  A maker whose ``reads_points`` is True also
    reads the cloud there (``points=``), as the recommended maker does.
    """

    #: Whether :meth:`choose_from_probabilities` takes ``points=`` (the scene's cloud).
    reads_points = False

    def __init__(self, classifier=None):
        self.classifier = check_classifier(classifier)
        self._loaded = None

    def _get_classifier(self):
        if self.classifier is not None:
            return self.classifier
        if self._loaded is None:
            self._loaded = load_default_classifier()
        return self._loaded

    def probabilities(self, boxes: Sequence[Box], points) -> np.ndarray:
        """Support probabilities ``P[i, j]`` = P(box i supports box j) of the set."""
        boxes = check_boxes(boxes)
        return support_probabilities(boxes, check_points(points), self._get_classifier())

    def choose(self, boxes, points, *, random_state=None, support=None) -> Decision:
        boxes = check_boxes(boxes)
        self._check_decidable(len(boxes))  # before the features of every pair
        warn_overlapping(boxes)
        warn_frame(boxes)
        return self.choose_from_probabilities(
            self.probabilities(boxes, points), boxes, random_state=random_state
        )

    def _check_decidable(self, n: int) -> None:
        """Refuse a set of n boxes too large for this maker's inference (none by default)."""

    def choose_from_probabilities(self, P, boxes=None, *, random_state=None) -> Decision:
        """Choose from precomputed support probabilities.

        Parameters
        ----------
        P : array_like of shape (n, n)
            ``P[i, j]`` = probability that object i supports object j.
        boxes : sequence of prsr.Box, optional
            The set's boxes (unused by the makers that read P only; checked for
            length when given).
        random_state : None, int or numpy.random.Generator

        Returns
        -------
        Decision
        """
        P = check_probability_matrix(P)
        if boxes is not None and len(check_boxes(boxes)) != P.shape[0]:
            raise InvalidInputError(
                f"P describes {P.shape[0]} objects but {len(boxes)} boxes were given; pass the "
                "P of this set."
            )
        return self._choose(P, random_state)

    def _choose(self, P: np.ndarray, random_state) -> Decision:
        raise NotImplementedError
