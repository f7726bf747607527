"""The published JSON Schemas of the scene file and the decision report (``prsr/data/``)."""

from __future__ import annotations

import json
from importlib.resources import files

from ..exceptions import InvalidInputError

SCENE_SCHEMA = "prsr.scene/1"
DECISION_SCHEMA = "prsr.decision/1"


def json_schema(name: str = "scene") -> dict:
    """The JSON Schema (draft 2020-12) of ``prsr.scene/1`` or ``prsr.decision/1``.

    Parameters
    ----------
    name : {"scene", "decision"}

    Returns
    -------
    dict

    Examples
    --------
    >>> json_schema("scene")["properties"]["schema"]["const"]
    'prsr.scene/1'
    """
    if name not in ("scene", "decision"):
        raise InvalidInputError(f"name must be 'scene' or 'decision'; got {name!r}.")
    text = files("prsr").joinpath("data", f"{name}.schema.json").read_text(encoding="utf-8")
    return json.loads(text)
