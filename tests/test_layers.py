"""The layers are enforced: planner <- sim <- envs <- probe_cli, and nothing imports the CLI.

Two independent checks. At import time, every module of a package is imported in a
fresh interpreter and ``sys.modules`` is inspected for the layers above it. Lazy
imports (inside functions) escape that check, so every import statement of the
package's source, at any depth, is read from its syntax tree as well.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Package -> top-level modules it must never import.
FORBIDDEN = {
    "planner": {"sim", "envs", "probe_cli", "pybullet", "pybullet_data", "gymnasium"},
    "sim": {"envs", "probe_cli", "gymnasium"},
    "envs": {"probe_cli"},
}

_IMPORT_ALL = """
import importlib, json, pkgutil, sys
pkg = importlib.import_module(sys.argv[1])
names = [pkg.__name__]
for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
    importlib.import_module(info.name)
    names.append(info.name)
print(json.dumps({"modules": names, "loaded": sorted({m.split(".")[0] for m in sys.modules})}))
"""


def _imported_at_runtime(package: str) -> tuple[list[str], set[str]]:
    r = subprocess.run(
        [sys.executable, "-c", _IMPORT_ALL, package],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout.strip().splitlines()[-1])
    return data["modules"], set(data["loaded"])


# Calls that import a module named by a string: importlib's and the builtin.
_DYNAMIC_IMPORTS = {"import_module", "__import__"}


def _call_name(node: ast.Call) -> str:
    func = node.func
    return func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")


def _imported_in_source(package: str) -> dict[str, set[str]]:
    """Top-level names of every import statement in each source file of ``package``."""
    found: dict[str, set[str]] = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        names = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
            elif isinstance(node, ast.Call) and _call_name(node) in _DYNAMIC_IMPORTS:
                if node.args and isinstance(node.args[0], ast.Constant):
                    names.add(str(node.args[0].value).split(".")[0])
        found[str(path.relative_to(ROOT))] = names
    return found


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_importing_every_module_loads_no_higher_layer(package):
    modules, loaded = _imported_at_runtime(package)
    assert len(modules) > 1, "the walk found no modules: the check would be empty"
    assert package in loaded
    bad = sorted(loaded & FORBIDDEN[package])
    assert not bad, f"importing {package} loads {bad}"


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_import_statement_reaches_a_higher_layer(package):
    found = _imported_in_source(package)
    assert found, f"no source files under {package}"
    bad = {path: sorted(names & FORBIDDEN[package]) for path, names in found.items()}
    bad = {path: names for path, names in bad.items() if names}
    assert not bad, f"{package} imports a higher layer: {bad}"


def test_the_source_check_sees_lazy_imports(tmp_path, monkeypatch):
    # The checker itself must be able to fail: a function-level import is caught.
    pkg = tmp_path / "fakepkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("def f():\n    import sim.scene\n    return sim\n")
    (pkg / "dyn.py").write_text(
        "from importlib import import_module\n"
        "def f():\n    return import_module('envs.active'), __import__('probe_cli')\n"
    )
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert _imported_in_source("fakepkg") == {
        "fakepkg/__init__.py": {"sim"},
        "fakepkg/dyn.py": {"importlib", "envs", "probe_cli"},
    }


def test_probe_and_python_m_behave_the_same():
    exe = Path(sys.executable).with_name("probe")
    runs = [
        subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
        for cmd in (
            [sys.executable, "-m", "probe_cli", "plan", "nosuch"],
            [str(exe), "plan", "nosuch"] if exe.exists() else None,
        )
        if cmd
    ]
    for r in runs:
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert len({r.stderr for r in runs}) == 1
