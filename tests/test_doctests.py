"""Every ``>>>`` example in the packages' docstrings runs and shows what it
says.  Examples marked ``# doctest: +SKIP`` need a learned
memory or a display and are shown, not run."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

PACKAGES = ("pracmln_fastexact", "memory_builder", "queries", "sim_eval", "robot_memory_cli")


def _modules() -> list[str]:
    names = []
    for package in PACKAGES:
        names.append(package)
        module = importlib.import_module(package)
        names += [info.name for info in pkgutil.walk_packages(module.__path__, f"{package}.")]
    return sorted(names)


MODULES = _modules()


def test_the_modules_with_examples_are_found():
    with_examples = [
        m
        for m in MODULES
        if ">>>" in (importlib.import_module(m).__doc__ or "")
        or any(">>>" in (getattr(v, "__doc__", "") or "") for v in vars(importlib.import_module(m)).values())
    ]
    assert len(with_examples) >= 13


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS, verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {name} fail (run doctest -v)"
