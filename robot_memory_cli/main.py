"""The ``robot-memory`` command line.

Each package contributes its subcommands through a ``register(subparsers)``
function in its ``cli`` module; this module only assembles them.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import sys
from collections.abc import Sequence

from memory_builder.escaping import lines_for_terminal

#: Modules providing ``register(subparsers)``; one line per package.  Registering
#: imports neither pracmln nor pybullet: a subcommand does when it runs.
SUBCOMMAND_MODULES: tuple[str, ...] = (
    "robot_memory_cli.demo",
    "robot_memory_cli.gui",
    "robot_memory_cli.install_pracmln",
    "memory_builder.cli",
    "queries.cli",
    "sim_eval.cli",
)


def build_parser() -> argparse.ArgumentParser:
    """Return the ``robot-memory`` argument parser with the subcommands of :data:`SUBCOMMAND_MODULES`."""
    parser = argparse.ArgumentParser(
        prog="robot-memory",
        description="Robot memory for everyday manipulation: learn Markov logic "
        "networks from CRAM plan logs and query them with FastExact.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {importlib.metadata.version('robot-memory')}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``robot-memory`` command line ``argv`` (None: the process's arguments); return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 0
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of the output went away (``| head``): nothing more to say
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that flushing stdout at exit does not raise again
        return 141
    except ImportError as exc:  # pracmln (or pybullet for the simulation) is not installed
        missing = getattr(exc, "name", None) or ""
        if missing.split(".")[0] not in ("pracmln", "pybullet", "matplotlib") and "pracmln" not in str(exc):
            raise
        print(f"robot-memory {args.command}: error: {lines_for_terminal(str(exc))}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
