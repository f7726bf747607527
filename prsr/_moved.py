"""Old module paths of moved modules (issue 12), kept importable.

``import prsr.evaluation`` (or ``from prsr.classifier import SupportClassifier``) gives
the module at its new place, the very same module object, so a monkeypatch or an
``isinstance`` check sees one module, not a copy.  The old files are gone rather than
left as re-export stubs so that git follows the renames when other branches that edited
them are merged.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys

#: old module path -> new module path
MOVED = {
    "prsr.geometry": "prsr.scene.geometry",
    "prsr._scene_checks": "prsr.scene._checks",
    "prsr.sim._options": "prsr.scene.options",
    "prsr.features": "prsr.learning.features",
    "prsr.classifier": "prsr.learning.classifier",
    "prsr.training": "prsr.learning.training",
    "prsr._domain": "prsr.learning._domain",
    "prsr.evaluation": "prsr.experiments.evaluation",
    "prsr.unload": "prsr.experiments.unload",
    "prsr.metrics": "prsr.experiments.metrics",
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname, path=None, target=None):
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        return None  # a blank module, replaced in exec_module

    def exec_module(self, module):
        # the import system returns whatever sys.modules holds under the old name
        sys.modules[module.__name__] = importlib.import_module(MOVED[module.__name__])


def install() -> None:
    """Put the finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
        sys.meta_path.insert(0, _MovedModules())
