"""Every public name is documented, with an example that runs (the guide's rule).

A public name is one in its module's ``__all__`` that the module itself defines (a
function or a class). Its docstring must have a NumPy-style ``Examples`` section with
at least one doctest line; ``--doctest-modules`` (in ``addopts``) then runs them.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil
import re

import pytest

PACKAGES = ("planner", "sim", "envs", "probe_cli")


def _modules():
    for name in PACKAGES:
        package = importlib.import_module(name)
        yield package
        for info in pkgutil.walk_packages(package.__path__, name + "."):
            if info.name.endswith("__main__"):
                continue  # running it is the command line itself
            yield importlib.import_module(info.name)


def _public(module):
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module.__name__:
            yield name, obj


MODULES = list(_modules())


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_every_module_declares_its_public_names(module):
    assert isinstance(getattr(module, "__all__", None), (list, tuple)), module.__name__
    missing = [n for n in module.__all__ if not hasattr(module, n)]
    assert not missing, f"{module.__name__}.__all__ names what it does not define: {missing}"


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_every_public_name_has_an_example(module):
    lacking = []
    for name, obj in _public(module):
        doc = inspect.getdoc(obj) or ""
        section = doc.split("Examples\n--------", 1)
        if len(section) != 2 or ">>> " not in section[1]:
            lacking.append(name)
    assert not lacking, f"{module.__name__}: no Examples section with a doctest: {lacking}"


# -- the package-level API: what users import first ---------------------------------------
API = [
    (pkg, name)
    for pkg in ("planner", "sim", "envs")
    for name in importlib.import_module(pkg).__all__
    if inspect.isfunction(getattr(importlib.import_module(pkg), name))
    or inspect.isclass(getattr(importlib.import_module(pkg), name))
]
_ONLY_FLAGS = re.compile(r"[\s(),\[\]]*((True|False)[\s(),\[\]]*)+")


def test_the_package_level_api_is_not_empty():
    assert {pkg for pkg, _ in API} == {"planner", "sim", "envs"}


@pytest.mark.parametrize(("pkg", "name"), API, ids=lambda x: str(x))
def test_package_level_examples_show_values_not_only_flags(pkg, name):
    # An example whose every answer is True/False shows a reader nothing of the result.
    doc = inspect.getdoc(getattr(importlib.import_module(pkg), name)) or ""
    answers = [e.want.strip() for e in doctest.DocTestParser().get_examples(doc)]
    assert any(a and not _ONLY_FLAGS.fullmatch(a) for a in answers), f"{pkg}.{name}"
