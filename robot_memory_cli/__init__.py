"""The ``robot-memory`` command line: one subcommand module per package."""
