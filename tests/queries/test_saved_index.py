"""The formula index saved with every generation (memory_builder.formula_store, queries.saved_index).

That its answers are those of the whole MLN is checked with the built index
in ``test_formula_index.py``; here: what it holds, and what happens when it
is missing, damaged or outlived.
"""

from __future__ import annotations

import json
import logging
import sqlite3
from collections import Counter
from pathlib import Path

import pytest

from memory_builder import Memory, MemoryFormatError, learn
from memory_builder.designator import Designator
from memory_builder.formula_store import FORMULA_STORE_FILE
from memory_builder.memory import CLOSED_FORM
from memory_builder.mln_design import NO_FAILURE, TaskFormula, TasklessFormula
from memory_builder.normalise import dropped_contexts
from queries import RobotMemory, saved_index

TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
MUG, RED, BLUE = ("object.TYPE", "MUG"), ("object.COLOR", "RED"), ("object.COLOR", "BLUE")


def _memory(directory: Path) -> Memory:
    memory = Memory(directory)
    memory.dropped_contexts = tuple(sorted(dropped_contexts()))  # what learn drops by default
    memory.set_weights(CLOSED_FORM)
    memory.task_counts = Counter(
        {
            TaskFormula(TASK, NO_FAILURE, GOAL, "?OBJ", TasklessFormula(RED, MUG)): 3,
            TaskFormula(TASK, "DROPPED", GOAL, "?OBJ", TasklessFormula(BLUE, MUG)): 2,
        }
    )
    memory.taskless_counts = Counter({TasklessFormula(RED, MUG): 3, TasklessFormula(BLUE, MUG): 2})
    with Memory.lock(directory):
        memory.save()
    return memory


def _answers(memory: RobotMemory) -> tuple:
    mug = Designator.from_flat((MUG, RED))
    return (
        memory.success_probability(TASK, GOAL, {"?OBJ": mug}).to_json(),
        memory.other_value([MUG], "object.COLOR", TASK, GOAL, "?OBJ", 0.0).to_json(),
        memory.other_value([MUG], "object.COLOR", None, None, None, 0.0).to_json(),
    )


def test_the_store_holds_every_formula_with_its_weight_and_count(tmp_path):
    memory = _memory(tmp_path / "m")
    db = sqlite3.connect(memory.generation / FORMULA_STORE_FILE)
    stored = db.execute("SELECT view, weight, count FROM formulas ORDER BY rowid").fetchall()
    task_weights = memory.task_mln.formula_weights()
    assert len(stored) == len(task_weights) + len(memory.taskless_mln.formula_weights())
    assert sorted(w for view, w, _ in stored if view == 0) == sorted(task_weights.values())
    assert sorted(n for view, _, n in stored if view == 1) == [2, 3]
    assert not memory.damaged()  # its digest is in memory.json like the other derived files


def test_answers_are_those_of_the_index_built_from_memory_json(tmp_path):
    _memory(tmp_path / "m")
    saved, built = RobotMemory(tmp_path / "m"), RobotMemory(tmp_path / "m", saved_index=False)
    assert saved._memory is None and saved.formula_count == built.formula_count == 2
    assert _answers(saved) == _answers(built)
    assert saved._memory is None  # nothing read memory.json


def test_a_damaged_store_is_reported_and_memory_json_answers(tmp_path, caplog):
    memory = _memory(tmp_path / "m")
    expected = _answers(RobotMemory(tmp_path / "m"))
    store = memory.generation / FORMULA_STORE_FILE
    store.chmod(0o644)
    store.write_bytes(b"not a database" * 100)
    assert Memory.open(tmp_path / "m").damaged() == [FORMULA_STORE_FILE]
    with caplog.at_level(logging.WARNING, logger="queries"):
        opened = RobotMemory(tmp_path / "m")
    assert f"{store}: not a readable formula store" in caplog.text and "answers from memory.json" in caplog.text
    assert opened._memory is not None and _answers(opened) == expected


def test_a_generation_removed_by_later_saves_still_answers_and_is_named_where_memory_json_is_needed(tmp_path):
    _memory(tmp_path / "m")
    opened = RobotMemory(tmp_path / "m")
    first = RobotMemory(tmp_path / "m", saved_index=False)
    for _ in range(3):  # later saves remove the generation opened
        memory = Memory.open(tmp_path / "m")
        memory.task_counts[next(iter(memory.task_counts))] += 1
        with Memory.lock(tmp_path / "m"):
            memory.save()
    if opened.generation.exists():
        pytest.fail(f"{opened.generation} outlived three saves; the test needs another way to remove it")
    with pytest.raises(MemoryFormatError, match="opened before is gone"):
        opened.memory  # noqa: B018
    # the store is still read, from the file it holds open, also by a process forked since, which
    # makes its own connection (as if the store had never been read in this one); it answers as
    # the first generation did, not as the new one
    store = opened.task_view.index.store  # type: ignore[union-attr]
    store._pid = -1
    assert _answers(opened) == _answers(first) != _answers(RobotMemory(tmp_path / "m"))


def test_learn_writes_the_store_into_a_memory_saved_before_it(tmp_path):
    memory = _memory(tmp_path / "m")
    manifest = memory.memory_path
    data = json.loads(manifest.read_text())
    del data["files"][FORMULA_STORE_FILE]  # as a memory saved before the store has it
    for path in (manifest, memory.generation / FORMULA_STORE_FILE):
        path.chmod(0o644)
    manifest.write_text(json.dumps(data))
    (memory.generation / FORMULA_STORE_FILE).unlink()
    assert RobotMemory(tmp_path / "m")._memory is not None  # answered from memory.json
    summary = learn([], tmp_path / "m")
    assert any(f"saved before {FORMULA_STORE_FILE}" in notice for notice in summary.notices)
    assert RobotMemory(tmp_path / "m")._memory is None


def test_values_never_seen_do_not_grow_the_store_without_end(tmp_path, monkeypatch):
    """A question with a value no formula names adds a text's number and a known
    property to what the store keeps; past :data:`KEPT_TEXTS` it starts again,
    and answers what a memory opened afresh answers."""
    monkeypatch.setattr(saved_index, "KEPT_TEXTS", 10)
    _memory(tmp_path / "m")
    memory = RobotMemory(tmp_path / "m", cached_answers=0)
    store = memory.task_view.index.store
    sizes = []
    for n in range(40):
        designator = Designator.from_flat((MUG, RED, ("object.SERIAL", f"S{n}")))
        answer = memory.success_probability(TASK, GOAL, {"?OBJ": designator}).to_json()
        fresh = RobotMemory(tmp_path / "m", cached_answers=0).success_probability(TASK, GOAL, {"?OBJ": designator})
        assert answer == fresh.to_json()
        sizes.append(max(len(store._ids), len(store._known)))
    assert max(sizes) <= 10 + 4  # the bound, and what one question adds beyond it
    assert any(later < earlier for earlier, later in zip(sizes, sizes[1:]))  # it started again
