"""MkDocs hook: ``<!-- include: PATH -->`` on a line of its own inserts a repository file.

The JSON Schemas live once, in ``prsr/data/`` (shipped with the package); the
schema page shows them through this hook instead of keeping a copy that could
drift.  A missing file fails the build.
"""

from __future__ import annotations

import re
from pathlib import Path

_INCLUDE = re.compile(r"^<!-- include: (?P<path>\S+) -->$", re.MULTILINE)
_LANG = {".json": "json", ".py": "python", ".yml": "yaml", ".yaml": "yaml"}


def on_page_markdown(markdown, page, config, files):
    root = Path(config["config_file_path"]).parent

    def insert(match):
        path = root / match["path"]
        if not path.is_file():
            raise FileNotFoundError(f"{page.file.src_path}: include of missing file {path}")
        lang = _LANG.get(path.suffix, "")
        return f"```{lang}\n{path.read_text(encoding='utf-8').rstrip()}\n```"

    return _INCLUDE.sub(insert, markdown)
