"""The memory's two MLNs are two views of one interface (memory_builder.mln_views), weighed by
one strategy per weight mode (memory_builder.weight_modes)."""

from __future__ import annotations

import math
from collections import Counter

import pytest

from memory_builder.memory import BACKOFF, CALIBRATED, CLOSED_FORM, WEIGHT_MODES, EpisodeRecord, Memory
from memory_builder.mln_design import TasklessFormula
from memory_builder.training import Example, counts_of_examples

MUG, CUP, TABLE, SINK = ("object.TYPE", "MUG"), ("object.TYPE", "CUP"), ("object.AT", "table"), ("object.AT", "sink")
DISTANCE = [("object.DISTANCE", d) for d in ("0.2", "0.3", "1.4", "1.6")]


def _examples() -> Counter:
    rows = [((MUG, TABLE), " ", 4), ((MUG, SINK), "DROPPED", 2), ((CUP, TABLE), " ", 1), ((CUP, SINK), "DROPPED", 3)]
    rows += [((MUG, d), " " if float(d[1]) < 1 else "DROPPED", 2) for d in DISTANCE]
    return Counter(
        {
            Example("GRASP", "A ?OBJ", failure, (("?OBJ", TasklessFormula(*sorted(pair))),)): n
            for pair, failure, n in rows
        }
    )


def _memory(tmp_path, mode: str) -> Memory:
    memory = Memory(tmp_path / mode)
    memory.set_weights(mode)
    memory.add_episode(EpisodeRecord("h", "a/log.owl", 1, 1, 1, 0), counts_of_examples(_examples()))
    with Memory.lock(memory.directory):
        memory.save()
    return memory


@pytest.mark.parametrize("mode", WEIGHT_MODES)
def test_each_view_writes_its_own_files(tmp_path, mode):
    memory = _memory(tmp_path, mode)
    for view in memory.views:
        assert view.mln_path.read_text() == view.mln_text()
        assert view.db_path.read_text() == view.db_text()
        assert len(view.load_mln().predicates) == len(view.predicates)
        assert set(view.formulas()) == set(view.formula_weights())
        assert view.mln_text().startswith(f"// robot memory: {view.kind};")
    assert (memory.task_mln.mln_file, memory.taskless_mln.mln_file) == ("memory.mln", "memory-taskless.mln")


@pytest.mark.parametrize("mode", WEIGHT_MODES)
def test_the_taskless_view_is_the_closed_form_in_every_mode(tmp_path, mode):
    memory = _memory(tmp_path, mode)
    c = memory.constant
    counts = memory.taskless_mln.counts()
    assert counts and dict(memory.taskless_mln.formula_weights()) == {f: c + math.log(n) for f, n in counts.items()}


def test_the_task_view_follows_the_weight_mode(tmp_path):
    closed = _memory(tmp_path, CLOSED_FORM)
    backoff = _memory(tmp_path, BACKOFF)
    calibrated = _memory(tmp_path, CALIBRATED)
    c = closed.constant
    assert dict(closed.task_mln.formula_weights()) == {f: c + math.log(n) for f, n in closed.task_mln.counts().items()}
    assert set(backoff.task_mln.formulas()) > set(backoff.task_mln.counts())  # singles and goals besides the pairs
    assert "back-off" in backoff.task_mln.mln_text() and "calibrated" in calibrated.task_mln.mln_text()
    assert backoff.bins and not closed.bins  # only back-off bins numbers, in both views
    assert any("object.DISTANCE" in key for pair in backoff.taskless_mln.counts() for key, _ in pair)


def test_leaving_a_mode_forgets_its_parameters(tmp_path):
    memory = _memory(tmp_path, BACKOFF)
    assert memory.backoff.intercepts and memory.bins
    memory.set_weights(CALIBRATED)
    memory.fit()
    assert memory.parameters and not memory.backoff.intercepts and not memory.bins
    memory.set_weights(CLOSED_FORM)
    assert not memory.parameters and not memory.backoff.intercepts
    assert dict(memory.task_mln.formula_weights()) == dict(
        _memory(tmp_path / "again", CLOSED_FORM).task_mln.formula_weights()
    )
