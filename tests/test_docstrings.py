"""Every module and every public function and class of the packages has a docstring.

Exempt: the ``register``/``run``/``main`` entry points of CLI commands and experiment scripts,
whose contract is documented once in ``research/commands/__init__.py`` and
``experiments/__init__.py``.
"""
import importlib
import inspect
import pkgutil

import pytest

PACKAGES = ("research", "models", "controllers", "experiments", "benchmarks")
ENTRY_POINTS = {"register", "run", "main"}


def _modules():
    for pkg in PACKAGES:
        package = importlib.import_module(pkg)
        yield package.__name__
        for info in pkgutil.walk_packages(package.__path__, pkg + "."):
            yield info.name


@pytest.mark.parametrize("name", sorted(set(_modules())))
def test_module_and_public_members_documented(name):
    module = importlib.import_module(name)
    assert module.__doc__ and module.__doc__.strip(), f"{name} has no module docstring"
    missing = []
    for attr, obj in vars(module).items():
        if attr.startswith("_") or not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if obj.__module__ != module.__name__:
            continue
        if attr in ENTRY_POINTS and (".commands." in name or name.startswith(("experiments.", "benchmarks."))):
            continue
        if not (obj.__doc__ and obj.__doc__.strip()):
            missing.append(attr)
    assert not missing, f"{name}: undocumented {missing}"
