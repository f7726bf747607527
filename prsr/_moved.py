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
        # issue 15's modules, written before the layout landed
        "local_sets": "scene.local_sets",
        "paired_stats": "experiments.paired_stats",
        "thresholds": "learning.thresholds",
        "pair_sampling": "learning.pair_sampling",
    }.items()
}


#: Old module paths whose names now live in two places: ``prsr.posterior`` also held
#: :class:`~prsr.decision.Decision` (and ``CLOSE_MARGIN``), which moved up into
#: :mod:`prsr.decision`.  The old path gives a read-only view of both.
VIEWS = {"prsr.posterior": ("prsr.inference.posterior", "prsr.decision._result")}


class _View(importlib.abc.Loader):
    def __init__(self, targets: tuple[str, ...]):
        self.targets = targets

    def create_module(self, spec):
        return None

    def exec_module(self, module):
        modules = [importlib.import_module(t) for t in self.targets]

        def __getattr__(name):
            for m in modules:
                if hasattr(m, name):
                    return getattr(m, name)
            raise AttributeError(f"module {module.__name__!r} has no attribute {name!r}")

        module.__getattr__ = __getattr__
        module.__doc__ = f"Old path of {' and '.join(self.targets)} (see prsr._moved)."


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
    """Finds the modules of :data:`MOVED` and :data:`VIEWS` under their old names."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname in VIEWS:
            return importlib.machinery.ModuleSpec(fullname, _View(VIEWS[fullname]))
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


def install() -> None:
    """Put the finder on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, MovedModuleFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedModuleFinder())


def moved_names(module_name: str, table: dict):
    """A module ``__getattr__`` for names that left a split module.

    ``table`` maps each name to the module that now defines it; the name is looked
    up there on first use, so the old ``from module import name`` keeps working.
    """

    def __getattr__(name: str):
        if name in table:
            return getattr(importlib.import_module(table[name]), name)
        raise AttributeError(f"module {module_name!r} has no attribute {name!r}")

    return __getattr__
