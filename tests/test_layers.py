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
    (pkg / "__init__.py").write_text("def f():\n    import sim.physics.scene\n    return sim\n")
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


# -- the module graph: no cycles, and function-level imports only where they defer weight --
PACKAGES = ("planner", "sim", "envs", "probe_cli")
#: Dependencies that cost start-up time or are optional, so deferring their import into the
#: function that needs them is worth a function-level import (matplotlib alone ~0.4 s).
HEAVY = {
    "matplotlib",
    "pybullet",
    "pybullet_data",
    "trimesh",
    "ezdxf",
    "svgelements",
    "dask",
    "distributed",
    "OCP",
    "gymnasium",
    "mpl_toolkits",
    "networkx",
    "pybullet_utils",
}


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph(root: Path, packages=PACKAGES):
    """Every import of the packages' modules: ``(importer, target, at_function_level)``.

    A target is the longest prefix of the imported name that is one of the packages'
    modules (``from planner.cover import solve`` -> ``planner.cover``), else the
    third-party top-level name. Imports under ``if TYPE_CHECKING:`` never run and are
    skipped; everything else counts, at any depth.
    """
    paths = {
        _module_name(p, root): p for pkg in packages for p in sorted((root / pkg).rglob("*.py"))
    }
    edges: list[tuple[str, str, bool]] = []
    for mod, path in paths.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for name, lazy in _imports(tree, mod, path.name == "__init__.py", False):
            target = name
            while target and target not in paths:
                target = target.rpartition(".")[0]
            target = target or name.split(".")[0]
            if target != mod:
                edges.append((mod, target, lazy))
    return set(paths), edges


def _is_type_checking(test) -> bool:
    """``if TYPE_CHECKING:`` or ``if typing.TYPE_CHECKING:`` exactly (not its negation)."""
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(node, mod: str, is_pkg: bool, in_function: bool):
    """(imported name, inside a function) for every import statement below ``node``."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.If) and _is_type_checking(child.test):
            # Only the body never runs; its else branch does (found by review).
            for branch in child.orelse:
                yield from _imports(ast.Module([branch], []), mod, is_pkg, in_function)
            continue
        if isinstance(child, ast.Call) and _call_name(child) in _DYNAMIC_IMPORTS:
            if child.args and isinstance(child.args[0], ast.Constant):
                yield str(child.args[0].value), in_function  # importlib / __import__
        deeper = in_function or isinstance(
            child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)
        )
        if isinstance(child, ast.Import):
            yield from ((a.name, deeper) for a in child.names)
        elif isinstance(child, ast.ImportFrom):
            base = child.module or ""
            if child.level:
                here = mod.split(".") if is_pkg else mod.split(".")[:-1]
                here = here[: len(here) - child.level + 1]
                base = ".".join(here + ([child.module] if child.module else []))
            # ``from pkg import sub`` imports the submodule when there is one.
            yield from ((f"{base}.{a.name}", deeper) for a in child.names)
        yield from _imports(child, mod, is_pkg, deeper)


def _cycles(modules: set[str], edges) -> list[list[str]]:
    import networkx as nx

    graph = nx.DiGraph()
    graph.add_nodes_from(modules)
    graph.add_edges_from((a, b) for a, b, _ in edges if b in modules)
    return sorted(sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1)


def _heavy_modules(modules: set[str], edges) -> set[str]:
    """Modules whose import (at module level, transitively) loads a HEAVY dependency."""
    heavy = set()
    top = [(a, b) for a, b, lazy in edges if not lazy]
    changed = True
    while changed:
        changed = False
        for a, b in top:
            if a not in heavy and (b in heavy or b.split(".")[0] in HEAVY):
                heavy.add(a)
                changed = True
    return heavy


def test_no_import_cycles_counting_imports_inside_functions():
    modules, edges = _import_graph(ROOT)
    assert len(modules) > 100 and len(edges) > 300, "the graph is too small to be the project's"
    assert _cycles(modules, edges) == []


def test_function_level_imports_only_defer_heavy_dependencies():
    modules, edges = _import_graph(ROOT)
    heavy = _heavy_modules(modules, edges)
    light = sorted(
        f"{a} -> {b}"
        for a, b, lazy in edges
        if lazy
        and b not in heavy
        and b.split(".")[0] not in HEAVY
        # The command line imports its subcommands inside main's interrupt handling, so a
        # Ctrl-C during the ~1 s of imports is one line and exit 130 (test_cli_interrupt).
        and not (a == "probe_cli.main" and b.startswith("probe_cli."))
    )
    assert light == []


def test_the_graph_checks_can_fail(tmp_path):
    # A cycle closed by a function-level import, and a lazy import of a light module.
    pkg = tmp_path / "fakepkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from fakepkg.sub import b\n")
    (pkg / "sub" / "b.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from fakepkg import c\n"
        "def f():\n    from ..a import x\n    import matplotlib\n    return x\n"
    )
    (pkg / "c.py").write_text("import numpy\ndef g():\n    from fakepkg.sub import b\n")
    # Cycles the review hid from an earlier version: importlib with a constant name,
    # __import__, the else branch of TYPE_CHECKING, and its negation.
    (pkg / "d.py").write_text(
        "import importlib\ndef f():\n    importlib.import_module('fakepkg.e')\n"
    )
    (pkg / "e.py").write_text("def f():\n    __import__('fakepkg.d')\n")
    (pkg / "g.py").write_text(
        "import typing\nif typing.TYPE_CHECKING:\n    pass\nelse:\n    from fakepkg import h\n"
    )
    (pkg / "h.py").write_text("import typing\nif not typing.TYPE_CHECKING:\n    import fakepkg.g\n")
    modules, edges = _import_graph(tmp_path, ("fakepkg",))
    assert _cycles(modules, edges) == [
        ["fakepkg.a", "fakepkg.sub.b"],
        ["fakepkg.d", "fakepkg.e"],
        ["fakepkg.g", "fakepkg.h"],
    ]
    assert ("fakepkg.sub.b", "fakepkg.c", False) not in edges  # TYPE_CHECKING never runs
    assert ("fakepkg.sub.b", "matplotlib", True) in edges
    assert _heavy_modules(modules, edges) == set()  # matplotlib is imported only lazily
    assert ("fakepkg.c", "fakepkg.sub.b", True) in edges
