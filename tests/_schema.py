"""Reports checked against the JSON schemas prsr ships (``prsr.io.json_schema``)."""

import jsonschema

from prsr import io


def check_against_schema(document: dict, name: str) -> None:
    """Raise ``jsonschema.ValidationError`` if ``document`` breaks the shipped schema ``name``."""
    schema = io.json_schema(name)
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.Draft202012Validator(schema).validate(document)
