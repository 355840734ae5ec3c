"""Fixtures of the GUI tests: an Xvfb server started by the tests, a Tk root on
it, and a memory learned with memory_builder from synthetic episodes."""

from __future__ import annotations

import contextlib
from pathlib import Path

import pytest

from tests.helpers.gui_support import XvfbError, learn_memory
from tests.helpers.gui_support import xvfb as start_xvfb

SCREEN = "1400x1500x24"


@pytest.fixture(scope="session")
def xvfb():
    """A private Xvfb server for the session; yields its display name (":N")."""
    server, problem = start_xvfb(SCREEN), None
    try:
        display = server.__enter__()
    except XvfbError as exc:
        problem = str(exc)
    if problem:  # outside the except block: one clear message, no chained traceback
        pytest.fail(problem, pytrace=False)
    try:
        yield display
    finally:
        server.__exit__(None, None, None)


@pytest.fixture(autouse=True)
def _display(xvfb, monkeypatch):
    """Every GUI test talks to the private Xvfb."""
    monkeypatch.setenv("DISPLAY", xvfb)


@pytest.fixture
def root(xvfb):
    """A Tk root window on the private display, destroyed after the test."""
    import tkinter

    tk = tkinter.Tk()
    yield tk
    with contextlib.suppress(tkinter.TclError):  # the test closed it already
        tk.destroy()


@pytest.fixture(scope="session")
def memory_dir(tmp_path_factory) -> Path:
    """A memory learned by memory_builder from the episodes of tests.helpers.gui_support.RUNS (read only)."""
    return learn_memory(tmp_path_factory.mktemp("gui-memory"))
