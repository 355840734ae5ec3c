"""The public real robot logs, read from ``../shared/reallogs`` beside the
project (never copied into it).  Looked for, in order: ``ROBOT_MEMORY_REALLOGS``,
``../shared/reallogs`` beside this checkout, and beside the repository a
local clone was made from (``git clone /work/main /tmp/x`` puts the checkout
elsewhere).  A test that needs them fails with a message saying where they
were looked for: CI has the folder, so their absence is an error, not a
reason to skip.  The tests' fixture ``reallogs`` (tests/real_logs/conftest.py)
is :func:`reallogs_folder`."""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

import pytest
from rdflib import Graph

REPOSITORY = Path(__file__).resolve().parents[2]
RELATIVE = Path("..") / "shared" / "reallogs"

#: the semrec runs of reallogs/README.md, each one OWL file in its folder
SEMREC_RUNS = (
    "kd-chemlab-dna0",
    "kd-chemlab-dna_extraction_0",
    "kd-pick-and-place",
    "kd-pick-and-place-raw",
    "kd-robohow-pnp0",
    "kd-robohow-pnp0-raw",
    "kd-robohow-rolling1",
    "kd-robohow-spoon0",
    "kd-robohow-spoon1",
    "kd-robosherlock-table-top",
    "kd-saphari-intrusion_0",
    "kd-saphari-intrusion_0-raw",
    "kd-saphari-intrusion_1",
    "kd-saphari-intrusion_1-raw",
    "kd-saphari-intrusion_2",
    "kd-saphari-intrusion_2-raw",
)
#: the look-alike files and what the refusal must say about each (the
#: cram_cloud_logger files that were here are NEEMs, in neems/)
OTHER_FORMATS = {
    "kd-sim-pizza0": "knowrob_sim (Gazebo)",
    "kd-tablesetting-sim_exp1": "knowrob_sim (Gazebo)",
    "kr-perceive-no-details": "no individual has a knowrob:taskContext",
    "robcog-u_0": "Unreal (RobCoG)",
}


def _candidates() -> list[Path]:
    if "ROBOT_MEMORY_REALLOGS" in os.environ:
        return [Path(os.environ["ROBOT_MEMORY_REALLOGS"])]
    found = [REPOSITORY / RELATIVE]
    try:
        origin = subprocess.run(
            ["git", "-C", str(REPOSITORY), "remote", "get-url", "origin"], capture_output=True, text=True, timeout=10
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        origin = ""
    if origin and "://" not in origin and Path(origin).is_dir():
        found.append(Path(origin).resolve() / RELATIVE)
    return found


def reallogs_folder() -> Path:
    candidates = _candidates()
    for folder in candidates:
        if (folder / "semrec").is_dir() and (folder / "other-formats").is_dir():
            return folder.resolve()
    pytest.fail(
        f"the real robot logs are not at {' nor '.join(map(str, candidates))} (expected semrec/ and "
        "other-formats/ there, as in CI); set ROBOT_MEMORY_REALLOGS to their folder",
        pytrace=False,
    )


def owl_of(folder: Path) -> Path:
    (owl,) = sorted(folder.glob("*.owl"))
    return owl


def owl_triples(path: str | Path) -> tuple[tuple, ...]:
    """Return the triples of an OWL file as the tests read it themselves, with rdflib.

    Parsed once per test process: several tests check the learner against
    the same files, and rdflib takes seconds for the larger ones.  The
    learner under test parses each file itself, every time.
    """
    return _parsed(Path(path).resolve())  # one entry per file, however its path is written


@functools.cache
def _parsed(path: Path) -> tuple[tuple, ...]:
    return tuple(Graph().parse(str(path), format="xml"))
