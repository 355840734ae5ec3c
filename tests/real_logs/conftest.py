"""The public real robot logs, read from ``../shared/reallogs`` beside the
project (never copied into it; ``ROBOT_MEMORY_REALLOGS`` names another place).
A test that needs them fails with a message saying where they were looked
for: CI has the folder, so their absence is an error, not a reason to skip."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

DEFAULT = Path(__file__).resolve().parents[2].parent / "shared" / "reallogs"

#: the semrec runs of reallogs/README.md, each one OWL file in its folder
SEMREC_RUNS = ("kd-chemlab-dna0", "kd-chemlab-dna_extraction_0", "kd-pick-and-place", "kd-pick-and-place-raw",
               "kd-robohow-pnp0", "kd-robohow-pnp0-raw", "kd-robohow-rolling1", "kd-robohow-spoon0",
               "kd-robohow-spoon1", "kd-robosherlock-table-top", "kd-saphari-intrusion_0",
               "kd-saphari-intrusion_0-raw", "kd-saphari-intrusion_1", "kd-saphari-intrusion_1-raw",
               "kd-saphari-intrusion_2", "kd-saphari-intrusion_2-raw")
#: the look-alike files and what the refusal must say about each
OTHER_FORMATS = {"kd-sim-pizza0": "knowrob_sim (Gazebo)", "kd-tablesetting-sim_exp1": "knowrob_sim (Gazebo)",
                 "kr-perceive-no-details": "no individual has a knowrob:taskContext",
                 "n2v-1551794276507338": "cram_cloud_logger", "robcog-u_0": "Unreal (RobCoG)",
                 "webtools-cooccurrence": "cram_cloud_logger"}


def reallogs_folder() -> Path:
    folder = Path(os.environ.get("ROBOT_MEMORY_REALLOGS", DEFAULT))
    if not (folder / "semrec").is_dir() or not (folder / "other-formats").is_dir():
        pytest.fail(f"the real robot logs are not at {folder} (expected semrec/ and other-formats/ there, "
                    "as in CI); set ROBOT_MEMORY_REALLOGS to their folder", pytrace=False)
    return folder


def owl_of(folder: Path) -> Path:
    (owl,) = sorted(folder.glob("*.owl"))
    return owl


@pytest.fixture(scope="session")
def reallogs() -> Path:
    return reallogs_folder()
