"""The exceptions and warnings prsr raises.

Each error class also inherits the built-in it refines, so ``except ValueError``
keeps working for callers that do not know prsr (as scikit-learn's
``NotFittedError(ValueError, AttributeError)``).
"""


class PrsrError(Exception):
    """Base class of every error raised by prsr."""


class InvalidInputError(PrsrError, ValueError):
    """An argument does not meet its requirement (shape, type, range, option)."""


class TooLargeError(InvalidInputError):
    """The problem is too large for the requested method (e.g. exact inference)."""


class InconsistentEvidenceError(InvalidInputError):
    """Hard 0/1 evidence leaves no consistent (transitive) world with positive probability."""


class SceneError(InvalidInputError):
    """A scene description is invalid (overlapping boxes, box outside the container, ...)."""


class SimulationError(PrsrError, RuntimeError):
    """The physics simulation failed (a scene did not settle, a control test moved, ...)."""


class ModelFileError(PrsrError, ValueError):
    """A saved classifier file is missing, corrupt, or of an incompatible version."""


class NotFittedError(PrsrError, ValueError, AttributeError):
    """An estimator was used before ``fit``."""


class ConvergenceWarning(UserWarning):
    """A sampler run did not converge (split R-hat above its threshold)."""


class SceneWarning(UserWarning):
    """A scene is decided, but something in it looks wrong (e.g. sizes in millimetres)."""


class ModelVersionWarning(UserWarning):
    """A saved model was written by another version of prsr or scikit-learn."""
