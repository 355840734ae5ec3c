"""The ``robot-memory`` command line.

Each package contributes its subcommands through a ``register(subparsers)``
function in its ``cli`` module; this module only assembles them.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from pracmln_fastexact import __version__

#: Modules providing ``register(subparsers)``; one line per package.
SUBCOMMAND_MODULES: tuple[str, ...] = (
    "robot_memory_cli.demo",
    "robot_memory_cli.gui",
    "memory_builder.cli",
    "queries.cli",
    "sim_eval.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robot-memory",
        description="Robot memory for everyday manipulation: learn Markov logic "
                    "networks from CRAM plan logs and query them with FastExact.")
    parser.add_argument("--version", action="version",
                        version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
