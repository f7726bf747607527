"""prsr loads its model files without importing torch (prsr.learning._skops), and skops
trusts the same types as when torch is imported first."""

import json
import subprocess
import sys

_TRUSTED = """
import json
from skops.io import _trusted_types as T
print(json.dumps({k: sorted(map(str, v)) for k, v in vars(T).items()
                  if k.isupper() and k.endswith("_NAMES")}))
"""


def _child(code: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300
    )
    return done.stdout.strip().splitlines()


def test_the_default_models_load_without_torch_which_imports_afterwards():
    out = _child(
        "import sys\n"
        "from prsr.learning.model_file import load_default_classifier\n"
        "from prsr.learning.removal_risk import load_default_removal_risk\n"
        "load_default_classifier(), load_default_removal_risk()\n"
        "print('torch' in sys.modules)\n"
        "import torch\n"
        "import sklearn.externals.array_api_compat.torch\n"  # the package skops's walk skipped
        "print(float(torch.tensor([1.0, 2.0]).sum()))\n"
    )
    assert out == ["False", "3.0"]


def test_skops_trusts_the_same_types_as_with_torch_imported_first():
    guarded = json.loads(_child("import prsr.learning.model_file\n" + _TRUSTED)[-1])
    plain = json.loads(_child("import torch, prsr.learning.model_file\n" + _TRUSTED)[-1])
    assert guarded["SKLEARN_ESTIMATOR_TYPE_NAMES"]  # read the right module
    assert guarded == plain
