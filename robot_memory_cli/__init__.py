"""The ``robot-memory`` command line: one subcommand module per package.

:mod:`~robot_memory_cli.main` builds the command from each package's
``register(subparsers)`` (``memory_builder.cli``, ``queries.cli``, ``sim_eval.cli``,
and the modules here): :mod:`~robot_memory_cli.demo` (``make demo``),
:mod:`~robot_memory_cli.gui` (pracmln's GUIs on a memory) and
:mod:`~robot_memory_cli.install_pracmln`.
"""
