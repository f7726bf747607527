"""Old module paths of the modules that issue 12 moved into packages.

``import prsr.mcmc`` (or ``from prsr.policies import PayoffDecisionMaker``) keeps
working: a finder on :data:`sys.meta_path` answers for the old name with the module
at its new place, the same object, so there is one definition and no copy to keep in
sync.  No file stays at the old path, so that git follows every move when the
branches of that time are merged.  Nothing is imported before it is asked for.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys

#: Old module path -> new module path.
MOVED = {
    f"prsr.{old}": f"prsr.{new}"
    for old, new in {
        "model": "inference.model",
        "worlds": "inference.worlds",
        "exact": "inference.exact",
        "mcmc": "inference.mcmc",
        "reference": "inference.reference",
        "pyro_model": "inference.pyro_model",
        "diagnostics": "inference.diagnostics",
        "posterior": "inference.posterior",
        "policies": "decision.policies",
        # private modules, for code written before the move
        "_exact_kernels": "inference._exact_kernels",
        "_mcmc_kernels": "inference._mcmc_kernels",
        "_cost_draws": "inference._cost_draws",
        "_threads": "inference._threads",
        "_warmup": "inference._warmup",
        "geometry": "scene.geometry",
        "_scene_checks": "scene._checks",
        "sim._options": "scene.options",
        "features": "learning.features",
        "classifier": "learning.classifier",
        "training": "learning.training",
        "_domain": "learning._domain",
        "evaluation": "experiments.evaluation",
        "unload": "experiments.unload",
        "metrics": "experiments.metrics",
    }.items()
}


class _Alias(importlib.abc.Loader):
    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec):
        return None  # a placeholder module, replaced in exec_module

    def exec_module(self, module):
        # The import system returns whatever sys.modules holds under the name once
        # exec_module is done: the module at its new place.
        sys.modules[module.__name__] = importlib.import_module(self.target)


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds the modules of :data:`MOVED` under their old names."""

    def find_spec(self, fullname, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


def install() -> None:
    """Put the finder on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, MovedModuleFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedModuleFinder())
