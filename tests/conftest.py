"""Shared fixtures.  Importing pracmln_fastexact applies the compat layer."""

import random

import pracmln_fastexact  # noqa: F401

import pytest


@pytest.fixture(autouse=True)
def _isolated_pracmln_home(tmp_path, monkeypatch):
    """Keep pracmln's GUI settings file (under XDG_DATA_HOME) out of the user's home."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    random.seed(0)
    yield
