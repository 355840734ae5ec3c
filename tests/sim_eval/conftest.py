"""The ``robot-memory sim run`` the sim_eval tests read, run once per test session
(per pytest-xdist worker).  It is read only: a test that writes into it takes
:func:`sim_run_copy`.  The modules that read it carry ``xdist_group("sim-run")``,
so ``--dist loadgroup`` runs them in one worker, which runs the simulation once."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

#: two seeds of two training kitchens, one test kitchen and one estimate kitchen, of three objects each
SIM_RUN = ["--train", "2", "--test", "1", "--estimate", "1", "--objects", "3", "--seeds", "2", "--quiet"]


@pytest.fixture(scope="session")
def sim_run(tmp_path_factory) -> Path:
    """``robot-memory sim run --out OUT`` with :data:`SIM_RUN`: ``OUT/seed-0`` and
    ``OUT/seed-1``, table 7.4 (on the first seed) and the statistics over both."""
    from robot_memory_cli.main import main

    out = tmp_path_factory.mktemp("sim-run")
    assert main(["sim", "run", "--out", str(out), *SIM_RUN]) == 0
    return out


@pytest.fixture
def sim_run_copy(sim_run, tmp_path) -> Path:
    """A copy of :func:`sim_run` of the test's own, to write into."""
    copy = tmp_path / "sim-run"
    shutil.copytree(sim_run, copy)
    return copy
