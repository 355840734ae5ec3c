"""The package as a user without this repository gets it:
the wheel holds the examples, the type markers and the licence, installs
non-editable into a fresh virtual environment, and its commands work there
without pracmln -- those that need it say in one line how to install it."""

from __future__ import annotations

import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pracmln_fastexact", "memory_builder", "queries", "sim_eval", "robot_memory_cli")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out), str(ROOT)], check=True)
    (path,) = out.glob("robot_memory-*.whl")
    return path


@pytest.mark.slow
def test_the_wheel_holds_what_the_package_needs(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {
        "pracmln_fastexact/examples/pizza.mln",
        "pracmln_fastexact/examples/pizza.db",
        "robot_memory_cli/install_pracmln.py",
    } <= names
    assert {f"{package}/py.typed" for package in PACKAGES} <= names
    metadata = next(n for n in names if n.endswith(".dist-info/METADATA"))
    text = zipfile.ZipFile(wheel).read(metadata).decode()
    assert "Requires-Python: <3.12,>=3.11" in text and "License-Expression: BSD-3-Clause" in text
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "Provides-Extra: sim" in text and "Requires-Dist: pybullet" not in text.split("Provides-Extra")[0]


@pytest.mark.slow
def test_a_fresh_non_editable_install_works_without_pracmln(wheel, tmp_path):
    env = tmp_path / "venv"
    venv.create(env, with_pip=True)
    python, command = env / "bin" / "python", env / "bin" / "robot-memory"
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-compile", str(wheel)], check=True)
    assert subprocess.run([str(command), "--help"], capture_output=True, text=True, check=True).stdout
    script = (
        "import sys\nfrom memory_builder import learn\nfrom memory_builder.designator import Designator\n"
        "from memory_builder.log_writer import Goal, write_goals\n"
        "mug = {'?OBJ': Designator('object', (('TYPE', 'MUG'), ('COLOR', 'RED')))}\n"
        "learn([write_goals(sys.argv[1] + '/ep', [Goal([['OBJECT-IN-HAND', '?OBJ']], mug)])], sys.argv[1] + '/m')\n"
        "assert 'pracmln' not in sys.modules\n"
    )
    subprocess.run([str(python), "-c", script, str(tmp_path)], check=True)  # learning needs no pracmln
    done = subprocess.run(
        [
            str(command),
            "success",
            "--memory",
            str(tmp_path / "m"),
            "--task",
            "ACHIEVE",
            "--goal",
            "OBJECT-IN-HAND ?OBJ",
            "--parameter",
            "?OBJ=(:type :mug)",
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "robot-memory install-pracmln" in done.stderr and len(done.stderr.strip().splitlines()) == 1
