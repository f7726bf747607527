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


# issue 12 item 2: no module over 400 lines, and module-level imports
MAX_LINES = 400
#: A file longer than MAX_LINES says so in its module docstring, with the reason after it.
KERNEL_MARKER = "Kernel file, longer than the 400-line rule on purpose"
#: Optional heavy dependencies, imported where they are used so that ``import prsr`` and the
#: CLI start without them (docs/architecture.md).
LAZY_ALLOWED = ("matplotlib", "mpl_toolkits", "plotly", "networkx", "plyfile", "pypcd4")
LAZY_ALLOWED += ("pybullet", "torch", "pyro")
#: Files whose function bodies may import anything: the CLI starts light on purpose (bad
#: arguments are refused before numpy and scikit-learn load, tests/test_cli_checks.py),
#: the numba warm-up imports what it compiles, and ``decide`` loads only the method it runs.
LAZY_FILES = ("prsr/cli.py", "prsr/inference/_warmup.py", "prsr/decision/_decide.py")
LAZY_FOLDERS = ("prsr/_commands/",)


def _long_modules(root: Path) -> list[str]:
    import ast

    long = []
    for path in sorted((root / "prsr").rglob("*.py")):
        text = path.read_text()
        lines = len(text.splitlines())
        if lines <= MAX_LINES:
            continue
        doc = ast.get_docstring(ast.parse(text)) or ""
        reason = doc.partition(KERNEL_MARKER)[2].strip(" :.\n")
        kernel = KERNEL_MARKER in doc and len(reason) > 20 and "numba" in text
        if not kernel:
            long.append(f"{path.relative_to(root)}: {lines} lines")
    return long


def _function_body_imports(root: Path) -> list[str]:
    import ast

    found = []
    for path in sorted((root / "prsr").rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel in LAZY_FILES or rel.startswith(LAZY_FOLDERS):
            continue
        for func in ast.walk(ast.parse(path.read_text())):
            if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(func):
                if isinstance(node, ast.Import):
                    names = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and not node.level:
                    names = [node.module]
                elif isinstance(node, ast.ImportFrom):  # relative: a module of prsr itself
                    names = ["." * node.level + (node.module or "")]
                else:
                    continue
                for name in names:
                    if name.split(".")[0] not in LAZY_ALLOWED:
                        found.append(f"{rel}:{node.lineno} in {func.name}(): {name}")
    return found


def test_no_module_is_over_400_lines():
    long = _long_modules(ROOT)
    assert not long, long
    # the one excused file is excused by its marker, not by its name
    assert len((ROOT / "prsr/inference/_mcmc_kernels.py").read_text().splitlines()) > MAX_LINES


def test_the_line_rule_sees_a_long_module_and_honours_only_a_kernel_marker(tmp_path):
    (tmp_path / "prsr").mkdir()
    body = "x = 1\n" * MAX_LINES
    (tmp_path / "prsr" / "long.py").write_text('"""A module."""\n' + body)
    (tmp_path / "prsr" / "short.py").write_text('"""A module."""\n' + "x = 1\n" * 10)
    marked = f'"""Kernels.\n\n{KERNEL_MARKER}: one numba kernel file, split it reads worse."""\n'
    (tmp_path / "prsr" / "kernels.py").write_text(marked + "import numba\n" + body)
    # the marker as a comment, not in the docstring, does not count
    (tmp_path / "prsr" / "comment.py").write_text(f"# {KERNEL_MARKER}: numba\n" + body)
    assert _long_modules(tmp_path) == [
        f"prsr/comment.py: {MAX_LINES + 1} lines",
        f"prsr/long.py: {MAX_LINES + 1} lines",
    ]


def test_imports_are_at_module_level_except_optional_heavy_ones():
    lazy = _function_body_imports(ROOT)
    assert not lazy, lazy


def test_the_import_rule_sees_imports_in_function_bodies(tmp_path):
    (tmp_path / "prsr" / "_commands").mkdir(parents=True)
    (tmp_path / "prsr" / "m.py").write_text(
        "import numpy\n\n\ndef f():\n    import matplotlib.pyplot as plt\n"
        "    from scipy import stats\n\n\nclass C:\n    def g(self):\n"
        "        from .x import y\n        from plotly import graph_objects\n"
    )
    (tmp_path / "prsr" / "_commands" / "c.py").write_text("def run():\n    import sklearn\n")
    assert _function_body_imports(tmp_path) == [
        "prsr/m.py:6 in f(): scipy",
        "prsr/m.py:11 in g(): .x",
    ]
