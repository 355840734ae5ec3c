"""``robot-memory gui``: inspect a memory in pracmln's query (or learning) GUI.

pracmln 1.2.4's GUIs do not start on Python 3.11 by themselves; this starts
them with the compat layer applied and FastExact registered
(:mod:`pracmln_fastexact.gui`), on the memory's ``memory.pracmln`` project
(:mod:`memory_builder.project`).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path


def memory_project(memory_dir) -> Path | None:
    """Return the ``.pracmln`` project of the memory in ``memory_dir`` (None: no memory given).

    It is the link in the memory directory, so that pracmln remembers the
    memory, not one generation of it (:mod:`memory_builder.storage`).
    """
    if memory_dir is None:
        return None
    from memory_builder import Memory
    from memory_builder.memory import PROJECT_FILE

    memory = Memory.open(memory_dir)
    link = memory.directory / PROJECT_FILE
    return link if link.exists() else memory.project_path


def _gui(args: argparse.Namespace) -> int:
    from pracmln_fastexact import gui

    from memory_builder import MemoryFormatError, NotAMemoryError

    with warnings.catch_warnings():
        # settings problems are reported on stderr as one line, then the GUI starts
        warnings.simplefilter("always", gui.SettingsWarning)
        warnings.showwarning = _print_warning
        try:
            project = memory_project(args.memory)
        except (NotAMemoryError, MemoryFormatError) as exc:
            print(f"robot-memory gui: error: {exc}", file=sys.stderr)
            return 2
        try:
            return gui.run(project, learn=args.learn)
        except gui.GuiError as exc:
            print(f"robot-memory gui: error: {exc}", file=sys.stderr)
            return 1


def _print_warning(message, category, filename, lineno, file=None, line=None):
    print(f"robot-memory gui: warning: {message}", file=sys.stderr)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``gui`` command to ``subparsers``."""
    p = subparsers.add_parser(
        "gui",
        help="inspect a memory in pracmln's query GUI (FastExact selectable)",
        description="Start pracmln's MLN query GUI (or, with --learn, its learning GUI) with "
        "FastExact in the method list. With --memory, the memory's .pracmln project "
        "is opened with an evidence database for a success query "
        "(success-query.db) and the query preset to 'failure' with FastExact: "
        "press Start to see P(failure | task, designator). Needs an X display.",
    )
    p.add_argument("--memory", metavar="DIR", help="a memory directory (written by 'robot-memory learn')")
    p.add_argument("--learn", action="store_true", help="open pracmln's learning GUI instead")
    p.set_defaults(handler=_gui)
