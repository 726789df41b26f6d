"""Every docstring example in the package runs and shows what it says (the examples are the
first thing a reader copies: one that fails here is a broken promise in the docs)."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import sss_canonical_ros

# Every module but the ``__main__`` ones (importing those runs their command).
MODULES = sorted(m.name for m in pkgutil.walk_packages(sss_canonical_ros.__path__,
                                                       "sss_canonical_ros.")
                 if not m.name.endswith(".__main__"))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an example that writes a relative path writes it here
    module = importlib.import_module(name)
    failed, _ = doctest.testmod(module, optionflags=doctest.ELLIPSIS, verbose=False)
    assert failed == 0, f"{name}: {failed} docstring example(s) failed (run pytest " \
                        f"--doctest-modules {module.__file__} to see them)"


def test_the_walk_finds_the_package_and_its_examples():
    finder = doctest.DocTestFinder()
    examples = sum(len(t.examples) for n in MODULES
                   for t in finder.find(importlib.import_module(n)))
    assert len(MODULES) > 80 and "sss_canonical_ros.core.intensity" in MODULES
    assert examples > 100
