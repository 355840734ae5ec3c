"""memory_builder on the public real robot logs: every
semrec run learns as one episode, what the OWL holds reaches the formulas,
and look-alike formats are refused with a message, the memory untouched."""

from __future__ import annotations

import pytest
from rdflib import Literal

from memory_builder import Memory, learn
from memory_builder.mln_design import NO_FAILURE
from memory_builder.normalise import DEFAULT_DROPPED_CONTEXTS, normalise_text
from memory_builder.owl_reader import local_name
from memory_builder.task_tree import ANNOTATION_KEY
from robot_memory_cli.main import main
from tests.helpers.real_logs import OTHER_FORMATS, SEMREC_RUNS, owl_of, owl_triples

pytestmark = pytest.mark.slow  # 16 real robot runs, seconds each


def _snapshot(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file() and p.name != ".lock"}


class _Owl:
    """The file's tasks as the test reads them itself, with rdflib: context,
    parent, taskSuccess and annotated literals."""

    def __init__(self, path):
        self.context, self.parent, self.success, self.literals, self.listed = {}, {}, {}, {}, {}
        for s, p, o in owl_triples(path):
            s, p = local_name(str(s)), local_name(str(p))
            if p == "taskContext":
                self.context[s] = str(o)
            elif p == "subAction":
                self.parent[local_name(str(o))] = s
            elif p == "taskSuccess":
                self.success[s] = str(o) == "true"
            elif p == "annotatedParameterType":
                self.listed.setdefault(s, set()).add(str(o))
            elif isinstance(o, Literal):
                self.literals.setdefault(s, []).append((p, str(o)))
        self.parent = {c: p for c, p in self.parent.items() if p in self.context}

    def kept(self, task):
        return self.context[task].upper() not in DEFAULT_DROPPED_CONTEXTS

    def kept_ancestor(self, task):
        while task is not None and not self.kept(task):
            task = self.parent.get(task)
        return task

    def name(self, task):
        context = self.context[task]
        return context[5:] if context.startswith("GOAL-") else context

    def annotations(self):
        """(task, key, text) of every annotated parameter on a task."""
        return [
            (task, key, text)
            for task in self.context
            for key, text in self.literals.get(task, ())
            if key in self.listed.get(task, ()) and not key.startswith("_")
        ]


def test_the_folder_holds_the_files_these_tests_name(reallogs):
    assert sorted(p.name for p in (reallogs / "semrec").iterdir() if p.is_dir()) == sorted(SEMREC_RUNS)
    assert sorted(p.name for p in (reallogs / "other-formats").iterdir() if p.is_dir()) == sorted(OTHER_FORMATS)


@pytest.mark.parametrize("run", SEMREC_RUNS)
def test_every_semrec_run_learns_as_one_episode(reallogs, tmp_path, run):
    owl = owl_of(reallogs / "semrec" / run)
    summary = learn([owl], tmp_path / "mem")
    assert summary.learned == [str(owl)] and not summary.failed and summary.tasks > 0
    memory = Memory.open(tmp_path / "mem")
    read = _Owl(owl)
    # no documents exist for these runs: every link is unresolved, and counted
    assert summary.unresolved_designators == memory.stats()["unresolved_designators"] > 0
    assert summary.tasks == sum(read.kept(t) for t in read.context)
    # what the OWL knows: every annotated parameter is a property of a formula of its kept task
    properties = {
        (f.name, key, value) for f in memory.task_counts if f.parameter == ANNOTATION_KEY for key, value in f.properties
    }
    expected = {
        (read.name(read.kept_ancestor(task)), f"object.{key}", normalise_text(text))
        for task, key, text in read.annotations()
    }
    assert expected <= properties
    assert bool(expected) == (run.startswith(("kd-robohow-pnp0", "kd-robohow-spoon", "kd-saphari")))
    # a kept task that says taskSuccess false contributes only failed databases
    failed = sum(1 for t, ok in read.success.items() if ok is False and read.kept(t))
    assert sum(n for f, n in memory.task_counts.items() if f.failure != NO_FAILURE) >= failed


def _run_of(path):
    """The file's task individuals with their start and end time points, as
    the test reads them itself with rdflib."""
    triples = owl_triples(path)
    tasks = {local_name(str(s)) for s, p, _ in triples if local_name(str(p)) == "taskContext"}
    times = {
        (local_name(str(s)), local_name(str(p))): local_name(str(o))
        for s, p, o in triples
        if local_name(str(p)) in ("startTime", "endTime")
    }
    return frozenset((t, times.get((t, "startTime")), times.get((t, "endTime"))) for t in tasks)


def test_all_semrec_runs_learn_together_each_robot_run_once(reallogs, tmp_path):
    """The five runs in the folder twice (``-raw``: as first committed, and
    edited by hand) are learned once: their files differ, their tasks and
    times do not."""
    runs = {}
    for owl in sorted(owl_of(reallogs / "semrec" / run) for run in SEMREC_RUNS):
        runs.setdefault(_run_of(owl), []).append(owl)
    twice = [files for files in runs.values() if len(files) > 1]
    assert sorted(sorted(f.parent.name for f in files) for files in twice) == sorted(
        [run.removesuffix("-raw"), run] for run in SEMREC_RUNS if run.endswith("-raw")
    )
    assert all(files[0].read_bytes() != files[1].read_bytes() for files in twice)
    summary = learn([reallogs / "semrec"], tmp_path / "mem")  # in path order, the first of a run is learned
    assert summary.learned == [str(files[0]) for files in sorted(runs.values())] and not summary.failed
    assert sorted(summary.already_known) == sorted(str(files[1]) for files in twice)
    same = sorted(n for n in summary.notices if "the same robot run as" in n)
    assert all(any(n.startswith(f"{f[1]}: the same robot run as {f[0]} ") for f in twice) for n in same)
    assert len(same) == len(twice) and len(summary.notices) == len(runs) + len(twice)  # + one per unresolved links
    assert Memory.open(tmp_path / "mem").stats()["episodes"] == len(runs)
    # the memory is the one of the first file of each run alone
    learn([files[0] for files in runs.values()], tmp_path / "first")
    assert _snapshot(tmp_path / "first") == _snapshot(tmp_path / "mem")


@pytest.mark.parametrize("name", sorted(OTHER_FORMATS))
def test_other_formats_are_refused_with_their_message(reallogs, tmp_path, capsys, name):
    learn([owl_of(reallogs / "semrec" / "kd-robohow-spoon1")], tmp_path / "mem")
    before = _snapshot(tmp_path / "mem")
    owl = owl_of(reallogs / "other-formats" / name)
    assert main(["learn", str(owl), "--memory", str(tmp_path / "mem")]) == 1
    err = capsys.readouterr().err
    assert f"skipped {owl}: not a semrec CRAM log" in err and OTHER_FORMATS[name] in err
    assert _snapshot(tmp_path / "mem") == before
