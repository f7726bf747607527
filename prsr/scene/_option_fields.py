"""Field checks and the base class of the simulation option groups (private)."""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import fields

from .._validation import check_flag as _check_flag
from ..exceptions import InvalidInputError


def check_number(owner: str, name: str, value, *, low=None, high=None, low_open=False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInputError(f"{owner}.{name} must be a number; got {value!r}.")
    value = float(value)
    if not math.isfinite(value):
        raise InvalidInputError(f"{owner}.{name} must be finite; got {value!r}.")
    if low is not None and (value <= low if low_open else value < low):
        rel = ">" if low_open else ">="
        raise InvalidInputError(f"{owner}.{name} must be {rel} {low}; got {value!r}.")
    if high is not None and value > high:
        raise InvalidInputError(f"{owner}.{name} must be <= {high}; got {value!r}.")
    return value


def check_integer(owner: str, name: str, value, *, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise InvalidInputError(f"{owner}.{name} must be an integer >= {low}; got {value!r}.")
    return int(value)


def check_vector(owner: str, name: str, value, length: int, **bounds) -> tuple[float, ...]:
    try:
        items = tuple(value)
    except TypeError:
        items = ()
    if len(items) != length:
        raise InvalidInputError(f"{owner}.{name} must be {length} numbers; got {value!r}.")
    return tuple(check_number(owner, name, v, **bounds) for v in items)


def check_flag(owner: str, name: str, value) -> bool:
    return _check_flag(value, f"{owner}.{name}")


def jsonable(value):
    if isinstance(value, (tuple, list)):
        return [jsonable(v) for v in value]
    return value


class OptionGroup:
    """Common behaviour: a JSON-able dict and construction from one."""

    def to_dict(self) -> dict:
        """Plain-JSON form (tuples become lists)."""
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, data) -> OptionGroup:
        if isinstance(data, cls):
            return data
        if not isinstance(data, dict):
            raise InvalidInputError(
                f"{cls.__name__} must be given as a {cls.__name__} or a dict; got {data!r}."
            )
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InvalidInputError(
                f"unknown {cls.__name__} option(s) {unknown}; valid ones are {sorted(names)}."
            )
        return cls(**data)

    def replace(self, **changes) -> OptionGroup:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)
