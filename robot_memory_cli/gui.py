"""``robot-memory gui``: inspect a memory in pracmln's query (or learning) GUI.

pracmln 1.2.4's GUIs do not start on Python 3.11 by themselves; this starts
them with the compat layer applied and FastExact registered
(:mod:`pracmln_fastexact.gui`).
"""
from __future__ import annotations

import argparse
import sys
import warnings


def _gui(args: argparse.Namespace) -> int:
    from pracmln_fastexact import gui

    with warnings.catch_warnings():
        # settings problems are reported on stderr as one line, then the GUI starts
        warnings.simplefilter("always", gui.SettingsWarning)
        warnings.showwarning = _print_warning
        try:
            return gui.run(args.memory, learn=args.learn)
        except gui.GuiError as exc:
            print(f"robot-memory gui: error: {exc}", file=sys.stderr)
            return 1
        except Exception as exc:  # NotAMemoryError / MemoryFormatError from memory_builder
            from memory_builder import MemoryFormatError, NotAMemoryError

            if isinstance(exc, (NotAMemoryError, MemoryFormatError)):
                print(f"robot-memory gui: error: {exc}", file=sys.stderr)
                return 2
            raise


def _print_warning(message, category, filename, lineno, file=None, line=None):
    print(f"robot-memory gui: warning: {message}", file=sys.stderr)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "gui", help="inspect a memory in pracmln's query GUI (FastExact selectable)",
        description="Start pracmln's MLN query GUI (or, with --learn, its learning GUI) with "
                    "FastExact in the method list. With --memory, the memory's .pracmln project "
                    "is opened with an evidence database for a success query "
                    "(success-query.db) and the query preset to 'failure' with FastExact: "
                    "press Start to see P(failure | task, designator). Needs an X display.")
    p.add_argument("--memory", metavar="DIR", help="a memory directory (written by 'robot-memory learn')")
    p.add_argument("--learn", action="store_true", help="open pracmln's learning GUI instead")
    p.set_defaults(handler=_gui)
