"""The layout of issue 12: the import contract (import-linter), the old module paths, and
the pybullet-free scene package."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import prsr._moved

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = shutil.which("lint-imports", path=str(Path(sys.executable).parent))


def _lint_imports(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [LINT_IMPORTS, "--no-cache", *args],
        cwd=cwd,
        env={"PYTHONPATH": str(cwd), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.skipif(LINT_IMPORTS is None, reason="import-linter is not installed")
def test_the_import_contracts_hold():
    result = _lint_imports(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout, result.stdout


@pytest.mark.skipif(LINT_IMPORTS is None, reason="import-linter is not installed")
@pytest.mark.parametrize(
    ("module", "bad_import", "reported"),
    [
        # pybullet through the simulator into the pybullet-free scene data
        ("scene/points.py", "from ..sim import generate_scene", "prsr.scene.points -> prsr.sim"),
        # a stage importing an experiment that is built on it
        (
            "learning/features.py",
            "from ..experiments import unload",
            "prsr.learning.features -> prsr.experiments",
        ),
    ],
)
def test_a_bad_import_breaks_the_contract(tmp_path, module, bad_import, reported):
    # a copy of the package with one import against the rule
    shutil.copytree(ROOT / "prsr", tmp_path / "prsr", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    path = tmp_path / "prsr" / module
    path.write_text(path.read_text() + f"\n{bad_import}  # noqa\n")
    result = _lint_imports(tmp_path)
    assert result.returncode != 0, result.stdout
    assert reported in result.stdout, result.stdout


@pytest.mark.parametrize(("old", "new"), sorted(prsr._moved.MOVED.items()))
def test_old_module_paths_are_the_moved_modules(old, new):
    assert importlib.import_module(old) is importlib.import_module(new)


@pytest.mark.parametrize(
    "module",
    [
        "prsr.experiments.evaluation",
        "prsr.experiments.unload",
        "prsr.learning.classifier",
        "prsr.learning.training",
        "prsr.scene.options",
    ],
)
def test_names_moved_out_of_a_split_module_still_resolve(module):
    mod = importlib.import_module(module)
    assert mod._MOVED
    for name, home in mod._MOVED.items():
        assert getattr(mod, name) is getattr(importlib.import_module(home), name), name
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        mod.no_such_name


def test_scene_data_loads_without_pybullet_or_scikit_learn():
    code = (
        "import sys, prsr.scene, prsr.scene.dataset;"
        "print(sorted(m for m in ('pybullet', 'sklearn', 'prsr.sim') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.strip() == "[]"


def test_sim_reexports_the_scene_data():
    import prsr.scene as scene
    import prsr.sim as sim

    for name in ("SimulatedScene", "derive_seed", "incomplete_sets", "load_dataset"):
        assert getattr(sim, name) is getattr(scene, name)


# both halves of issue 12: arch-a's packages and commands, and arch-b's
MY_HALF = ("scene", "sim", "learning", "experiments", "inference", "decision", "io", "plotting")
MY_COMMANDS = (
    *("simulate", "train", "evaluate", "unload", "demo", "_cluster", "_user_scene"),
    "decide",
)


def _imported_names(path: Path, package: str):
    import ast

    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            yield node.lineno, base
            for alias in node.names:
                yield node.lineno, f"{base}.{alias.name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name


def test_old_path_detector_sees_a_relative_import(tmp_path):
    path = tmp_path / "m.py"
    path.write_text("from ..geometry import Box\nfrom . import unload\n")
    names = {name for _, name in _imported_names(path, "prsr.experiments")}
    assert {"prsr.geometry", "prsr.experiments.unload"} <= names


def test_code_inside_prsr_imports_the_new_paths():
    # old paths are for users; the import contract cannot see through them
    old = []
    files = [p for sub in MY_HALF for p in sorted((ROOT / "prsr" / sub).rglob("*.py"))]
    files += [ROOT / "prsr" / "_commands" / f"{name}.py" for name in MY_COMMANDS]
    files += [ROOT / "prsr" / "interactive.py"]
    assert len(files) > 40
    for path in files:
        package = ".".join(path.relative_to(ROOT).parts[:-1])
        old += [
            f"{path.relative_to(ROOT)}:{line}: {name}"
            for line, name in _imported_names(path, package)
            if name in prsr._moved.MOVED
        ]
    assert not old, old
