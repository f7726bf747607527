"""``skops.io``, imported without importing torch (private).

skops builds its list of trusted types at import from scikit-learn's
``all_estimators()``, which walks every scikit-learn package with ``pkgutil`` and so
imports ``sklearn.externals.array_api_compat.torch``, which imports torch when it is
installed (it is, for Pyro): about 1.3 s of every ``prsr decide`` that loads no tensor.
While ``skops.io`` loads, a finder on ``sys.meta_path`` refuses torch, so the walk
skips that package (``pkgutil`` passes over packages that fail with ImportError); the
trusted types are the same (``tests/test_learning_skops_import.py``).  The finder is
removed at once: torch imports as usual afterwards, for Pyro or for scikit-learn's
array API.  Where torch is already imported nothing is refused.
"""

from __future__ import annotations

import importlib.abc
import sys


class _NoTorch(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "torch" or name.startswith("torch."):
            raise ModuleNotFoundError(f"No module named {name!r} (while skops.io loads)", name=name)
        return None


_finder = None if "torch" in sys.modules else _NoTorch()
if _finder is not None:
    sys.meta_path.insert(0, _finder)
try:
    import skops.io as sio  # after the finder, on purpose
finally:
    if _finder is not None:
        sys.meta_path.remove(_finder)

__all__ = ["sio"]
