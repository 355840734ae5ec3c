"""A save is one atomic step: after ``kill -9`` of ``learn``
at random moments, or a full disk, the memory opens and answers exactly as
before an episode or as after it, never a mixture, and the next writer
leaves no temporary file behind."""

from __future__ import annotations

import errno
import os
import random
import shutil
import signal
import time
from pathlib import Path

import pytest

from memory_builder import Memory, learn
from memory_builder.designator import Designator
from memory_builder.log_writer import Goal, write_goals
from memory_builder.storage import GENERATIONS, PARTIAL, StorageError
from queries import RobotMemory

pytestmark = pytest.mark.slow  # twenty kills, each a learning run

KILLS = 20
EPISODES = 6
MUG = {"?OBJ": Designator("object", (("TYPE", "MUG"), ("COLOR", "RED")))}


def _episodes(root: Path) -> list[Path]:
    """Episodes that each change the answer: mugs picked up and dropped in turn,
    with enough other objects that a save takes a while."""
    episodes = []
    for i in range(EPISODES):
        goals = [Goal([["OBJECT-IN-HAND", "?OBJ"]], MUG, "DROPPED" if i % 2 else None)]
        goals += [
            Goal(
                [["OBJECT-IN-HAND", "?OBJ"]],
                {
                    "?OBJ": Designator(
                        "object", (("TYPE", f"THING-{i}-{j}"), ("COLOR", f"C{j % 7}"), ("SIZE", f"S{j % 5}"))
                    )
                },
            )
            for j in range(60)
        ]
        episodes.append(write_goals(root / f"episode-{i}", goals, seed=i))
    return episodes


def _state(directory: Path) -> tuple:
    """What the memory says: its counts, and the answer to a success query."""
    memory = Memory.open(directory)
    assert memory.damaged() == [], "every derived file matches its memory.json"
    estimate = RobotMemory(directory).success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ", MUG)
    return tuple(sorted(memory.task_counts.items())), round(estimate.success, 12)


def _leftovers(directory: Path) -> list[str]:
    names = [p.name for p in (directory / GENERATIONS).iterdir() if p.name.startswith(PARTIAL)]
    return names + [p.name for p in directory.glob(".*.link")]


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    root = tmp_path_factory.mktemp("crash")
    episodes = _episodes(root)
    learn(episodes[:1], root / "base")
    states = [_state(root / "base")]
    shutil.copytree(root / "base", root / "reference", symlinks=True)
    for episode in episodes[1:]:  # the state after each further episode, one save each
        learn([episode], root / "reference")
        states.append(_state(root / "reference"))
    assert len(set(states)) == len(states)
    return root, episodes, states


def _learner(directory: Path, episodes: list[Path]) -> int:
    """A child process (forked: everything is imported already) learning the
    episodes one at a time, one save each; its pid."""
    pid = os.fork()
    if pid == 0:  # the child: learn, then leave without running the parent's cleanups
        try:
            for episode in episodes:
                learn([episode], directory, jobs=1)
        finally:
            os._exit(0)
    return pid


def test_kill_9_at_random_moments_leaves_a_whole_memory(prepared):
    root, episodes, states = prepared
    shutil.copytree(root / "base", root / "timing", symlinks=True)
    start = time.perf_counter()
    os.waitpid(_learner(root / "timing", episodes[1:]), 0)
    duration = time.perf_counter() - start
    rng = random.Random(18)
    mid_save, outcomes = 0, []
    for kill in range(KILLS):
        directory = root / f"killed-{kill}"
        shutil.copytree(root / "base", directory, symlinks=True)
        pid = _learner(directory, episodes[1:])
        time.sleep(rng.uniform(0.0, 1.05) * duration)
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        state = _state(directory)  # opens, every file whole, and answers ...
        assert state in states, f"kill {kill}: a state that no prefix of the episodes gives"  # ... as one prefix
        outcomes.append(states.index(state))
        mid_save += bool(_leftovers(directory))
        learn([], directory)  # the next writer removes what the killed save left
        assert _leftovers(directory) == [] and Memory.open(directory).task_counts == dict(state[0])
    print(
        f"{KILLS} kills after 0-{duration:.2f} s: episodes learned {outcomes}; "
        f"{mid_save} killed saves left a partial generation"
    )
    assert len(set(outcomes)) > 1  # the kills landed at different moments


@pytest.mark.parametrize(
    "failing, after", [("write", 2), ("write", 9), ("mkdir", 1), ("rename", 0), ("replace", 0), ("link", 0)]
)
def test_a_full_disk_leaves_the_memory_unchanged(prepared, tmp_path, monkeypatch, failing, after):
    """ENOSPC at the n-th write, while making the generation's directory, at
    its rename or at the switch of ``current``; a failing link of an unnamed
    file falls back to writing the file by name."""
    root, episodes, states = prepared
    directory = tmp_path / "memory"
    shutil.copytree(root / "base", directory, symlinks=True)
    import memory_builder.storage as storage

    real = getattr(os, failing)
    calls = []

    def full(*args, **kwargs):
        calls.append(args)
        if len(calls) > after:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(storage.os, failing, full)
    if failing == "link":
        learn(episodes[1:2], directory)
        monkeypatch.undo()
        assert calls and _state(directory) == states[1] and _leftovers(directory) == []
        return
    with pytest.raises(StorageError, match="No space left on device.*the memory is unchanged"):
        learn(episodes[1:2], directory)
    monkeypatch.undo()
    assert _state(directory) == states[0]
    assert _leftovers(directory) == [] and not list(tmp_path.rglob("*.tmp"))
    learn(episodes[1:2], directory)
    assert _state(directory) == states[1]


def test_the_cli_reports_a_full_disk_without_a_traceback(prepared, tmp_path, monkeypatch, capsys):
    import memory_builder.storage as storage
    from robot_memory_cli.main import main

    root, episodes, _ = prepared
    shutil.copytree(root / "base", tmp_path / "memory", symlinks=True)

    def full(*args):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(storage, "_write_unnamed", full)
    assert main(["learn", str(episodes[1]), "--memory", str(tmp_path / "memory")]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "unchanged" in err and "Traceback" not in err


def test_memories_of_the_layout_before_generations_are_read_and_moved(prepared, tmp_path):
    """Files written straight into the directory (the layout before generations) are read,
    and the next save moves the memory to generations."""
    root, episodes, states = prepared
    old = tmp_path / "old"
    old.mkdir()
    generation = Memory.open(root / "base").generation
    for path in generation.iterdir():
        shutil.copy(path, old / path.name)
    assert _state(old) == states[0]
    learn(episodes[1:2], old)
    assert (old / "current").is_symlink() and (old / "memory.json").is_symlink()
    assert _state(old) == states[1]


def test_a_killed_first_save_leaves_a_directory_the_next_learn_uses(prepared, tmp_path):
    """A kill -9 during the very first save leaves only ``generations/.partial-...``:
    no memory yet, so the next learn starts one (and removes the leftover)
    instead of calling the directory damaged."""
    _, episodes, states = prepared
    directory = tmp_path / "memory"
    (directory / GENERATIONS / f"{PARTIAL}000001").mkdir(parents=True)
    (directory / GENERATIONS / f"{PARTIAL}000001" / "memory.mln").write_text("half")
    learn(episodes[:1], directory)
    assert _state(directory) == states[0] and _leftovers(directory) == []


def test_a_learner_that_finds_another_ones_first_save_under_way_waits_for_it(prepared, tmp_path):
    """Between the rename of a first generation and the switch of ``current`` the
    directory holds a generation but no memory.json; a second learner that looks
    then waits for the writer's lock and looks again, instead of failing."""
    import subprocess
    import sys

    root, episodes, states = prepared
    directory = tmp_path / "memory"
    source = Memory.open(root / "base").generation
    with Memory.lock(directory):  # the first learner, mid-save
        shutil.copytree(source, directory / GENERATIONS / source.name)
        script = "import sys; from memory_builder import learn; learn([sys.argv[2]], sys.argv[1])"
        second = subprocess.Popen([sys.executable, "-c", script, str(directory), str(episodes[1])])
        time.sleep(1.5)
        assert second.poll() is None  # waiting for the lock, not failed
        os.symlink(f"{GENERATIONS}/{source.name}", directory / "current")  # the first save ends
    assert second.wait(timeout=300) == 0
    assert _state(directory) == states[1]
