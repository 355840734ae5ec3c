"""The ``robot-memory`` console script (issue: foundation)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pracmln_fastexact

SCRIPT = Path(sys.executable).with_name("robot-memory")


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(SCRIPT), *args], capture_output=True, text=True, timeout=120)


def test_version():
    done = run("--version")
    assert done.returncode == 0
    assert done.stdout.strip() == f"robot-memory {pracmln_fastexact.__version__}"


def test_help_lists_every_subcommand():
    done = run("--help")
    assert done.returncode == 0
    for command in ("learn", "info", "success", "expect", "complete", "query", "serve", "gui", "sim", "demo"):
        assert command in done.stdout, command


def test_unknown_subcommand_fails():
    assert run("no-such-command").returncode == 2
