"""``robot-memory install-pracmln``: install pracmln 1.2.4 into this Python.

pracmln's ``setup.py`` is broken on modern pip (docs/pracmln-on-python311.md,
section "Installing"): it imports pip, so build isolation must be off, and it
subclasses ``distutils.command.install`` without importing it, so a
``sitecustomize`` on an *absolute* ``PYTHONPATH`` imports it first.
``--no-deps`` keeps its bogus ``Image`` requirement (a Django app) out; the
dependencies it really imports come with this package.  ``--no-cache-dir``
makes every run build the sdist, so a cached wheel never hides a broken
build (and the build is what puts pracmln's examples and toulbar2 into its
data folder).

    python -m robot_memory_cli.install_pracmln      # the same, without the console script
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

VERSION = "1.2.4"


def install(python: str = sys.executable, quiet: bool = True) -> int:
    """Run the recipe with ``python``'s pip; pip's exit status."""
    flags = ["-q"] if quiet else []
    done = subprocess.run([python, "-m", "pip", "install", *flags, "wheel", "appdirs"])
    if done.returncode:
        return done.returncode
    with tempfile.TemporaryDirectory() as shim:
        (Path(shim) / "sitecustomize.py").write_text("import distutils.command.install\n", encoding="utf-8")
        env = dict(os.environ, PYTHONPATH=os.path.abspath(shim))
        return subprocess.run(
            [
                python,
                "-m",
                "pip",
                "install",
                *flags,
                "--no-cache-dir",
                "--no-build-isolation",
                "--no-deps",
                f"pracmln=={VERSION}",
            ],
            env=env,
        ).returncode


def _command(args: argparse.Namespace) -> int:
    code = install(quiet=not args.verbose)
    if code:
        print(f"robot-memory install-pracmln: pip failed (exit {code})", file=sys.stderr)
        return code
    check = subprocess.run([sys.executable, "-c", "import pracmln_fastexact"], capture_output=True, text=True)
    if check.returncode:
        print(f"robot-memory install-pracmln: pracmln installed but does not import:\n{check.stderr}", file=sys.stderr)
        return 1
    print(f"pracmln {VERSION} is installed and works with robot-memory")
    return 0


def register(subparsers) -> None:
    """Add the ``install-pracmln`` command to ``subparsers``."""
    parser = subparsers.add_parser("install-pracmln", help=f"install pracmln {VERSION} (its installer is broken)")
    parser.add_argument("-v", "--verbose", action="store_true", help="show pip's output")
    parser.set_defaults(handler=_command)


if __name__ == "__main__":
    raise SystemExit(_command(argparse.Namespace(verbose="-v" in sys.argv[1:])))
