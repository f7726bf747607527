"""Argument checks shared by the experiments (private)."""

from __future__ import annotations

import math
import numbers

from ..exceptions import InvalidInputError


def real_in_range(name: str, value, *, low: float, high: float = math.inf, low_open: bool = False):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise InvalidInputError(f"{name} must be a finite number; got {value!r}.")
    value = float(value)
    if (value <= low if low_open else value < low) or value > high:
        lo = "(" if low_open else "["
        raise InvalidInputError(f"{name} must be in {lo}{low}, {high}]; got {value!r}.")
    return value
