"""Episodes whose designator dump is partial or absent: a
missing document costs only itself; --strict restores skipping."""

from __future__ import annotations

import json
import warnings

import pytest

from memory_builder import EpisodeSkipped, LogError, Memory, UnresolvedDesignators, learn
from memory_builder.episodes import EpisodeSource, read_episode
from memory_builder.mln_design import NO_PARAMETER
from robot_memory_cli.main import main
from tests.helpers.log_samples import GOAL_DOC, GRASP_DOCS, UNRELATED_DOC, generated_episode, write_raw_episode


def _snapshot(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file() and p.name != ".lock"}


def _learn_quietly(paths, memory, **options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = learn(paths, memory, **options)
    return summary, [w for w in caught if issubclass(w.category, UnresolvedDesignators)]


def test_one_missing_document_costs_only_its_designator(tmp_path):
    full = write_raw_episode(tmp_path / "full")
    partial = write_raw_episode(tmp_path / "partial", docs=[GOAL_DOC, GRASP_DOCS[0], UNRELATED_DOC])
    complete, _ = _learn_quietly([full], tmp_path / "complete", keep_goal_perform=True)
    summary, caught = _learn_quietly([partial], tmp_path / "mem", keep_goal_perform=True)
    assert summary.learned == [str(partial / "log.owl")] and not summary.failed
    assert summary.unresolved_designators == 1 and len(caught) == 1
    assert "1 of 3 designator links unresolved" in str(caught[0].message)
    full_counts = Memory.open(tmp_path / "complete").task_counts
    partial_counts = Memory.open(tmp_path / "mem").task_counts
    # the second PERFORM lost its action designator and only that: it becomes parameterless
    lost = {f for f in full_counts if f.name == "PERFORM" and f.failure == " "}
    assert lost and not lost & set(partial_counts)
    assert {f for f in full_counts if f.name != "PERFORM" or f.failure != " "} <= set(partial_counts)
    assert any(f.name == "PERFORM" and f.failure == " " and f.parameter == NO_PARAMETER for f in partial_counts)


def test_no_designators_file_learns_the_owl_alone(tmp_path):
    episodes = []
    for seed in range(3):
        owl = generated_episode(seed, fail=seed == 1).write(tmp_path / f"ep{seed}")
        (owl.parent / "logged_designators.bson").unlink()
        (owl.parent / "logged_designators.json").unlink()
        episodes.append(owl)
    summary, caught = _learn_quietly(episodes, tmp_path / "mem")
    assert len(summary.learned) == 3 and not summary.failed
    assert len(caught) == 3  # one warning per episode, not one per link
    assert all("no designator documents" in str(w.message) for w in caught)
    counts = Memory.open(tmp_path / "mem").task_counts
    # goals keep their goal pattern (goalContext) and their failure, but no parameters
    achieve = {f for f in counts if f.name == "ACHIEVE"}
    assert {f.goal_pattern for f in achieve} == {"OBJECT-IN-HAND ?OBJ"}
    assert {f.parameter for f in achieve} == {NO_PARAMETER}
    stats = Memory.open(tmp_path / "mem").stats()
    assert stats["unresolved_designators"] == summary.unresolved_designators > 0
    assert f"{summary.unresolved_designators} unresolved designator links" in summary.line()


def test_conflicting_duplicates_leave_that_designator_unresolved(tmp_path):
    other = GOAL_DOC.replace('"MUG"', '"CUP"')
    folder = write_raw_episode(tmp_path / "dup", docs=[GOAL_DOC, other, *GRASP_DOCS])
    result = read_episode(EpisodeSource(folder / "log.owl", folder / "logged_designators.json"))
    assert result.record.unresolved == 1 and result.record.tasks == 1
    assert any("action_Hk2PzR8sLw4TqX" in n and "Q2" in n for n in result.notices)
    (achieve,) = {f.goal_pattern for f in result.counts.task}
    assert achieve == "OBJECT-IN-HAND ?OBJ"  # from goalContext, as the goal document is unresolved
    assert {f.parameter for f in result.counts.task} == {NO_PARAMETER}


def test_strict_mode_skips_or_aborts_and_keeps_the_memory(tmp_path):
    good = generated_episode(0).write(tmp_path / "good")
    learn([good], tmp_path / "mem")
    before = _snapshot(tmp_path / "mem")
    partial = write_raw_episode(tmp_path / "partial", docs=GRASP_DOCS)
    with pytest.warns(EpisodeSkipped, match="strict"):
        summary = learn([partial], tmp_path / "mem", strict=True)
    assert [s for s, _ in summary.failed] == [str(partial / "log.owl")] and not summary.learned
    with pytest.raises(LogError, match="no designator document"):
        learn([partial], tmp_path / "mem", strict=True, on_error="abort")
    assert _snapshot(tmp_path / "mem") == before
    absent = generated_episode(1).write(tmp_path / "absent")
    (absent.parent / "logged_designators.bson").unlink()
    (absent.parent / "logged_designators.json").unlink()
    with pytest.raises(LogError, match="none of logged_designators.bson"):
        learn([absent], tmp_path / "mem", strict=True, on_error="abort")
    assert _snapshot(tmp_path / "mem") == before


def test_cli_reports_unresolved_links_and_strict(tmp_path, capsys):
    partial = write_raw_episode(tmp_path / "partial", docs=[GOAL_DOC])
    assert main(["learn", str(partial), "--memory", str(tmp_path / "mem"), "--json"]) == 0
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert data["unresolved_designators"] == 0  # both grasps are in dropped GOAL-PERFORMs
    assert main(["learn", str(partial), "--memory", str(tmp_path / "m2"), "--keep-goal-perform"]) == 0
    out, err = capsys.readouterr()
    assert "2 unresolved designator links" in out and err.count("designator links unresolved") == 1
    assert main(["info", "--memory", str(tmp_path / "m2"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["unresolved_designators"] == 2
    assert main(["learn", str(partial), "--memory", str(tmp_path / "m3"), "--keep-goal-perform", "--strict"]) == 1
    assert "strict" in capsys.readouterr().err
    assert (
        main(
            [
                "learn",
                str(partial),
                "--memory",
                str(tmp_path / "m4"),
                "--keep-goal-perform",
                "--strict",
                "--abort-on-error",
            ]
        )
        == 2
    )
    assert not (tmp_path / "m4" / "memory.json").exists()


def test_malformed_owl_is_still_skipped(tmp_path):
    learn([generated_episode(0).write(tmp_path / "good")], tmp_path / "mem")
    before = _snapshot(tmp_path / "mem")
    bad = generated_episode(1).write(tmp_path / "bad")
    bad.write_text(bad.read_text()[:-60])
    (bad.parent / "logged_designators.json").unlink()
    (bad.parent / "logged_designators.bson").unlink()
    with pytest.warns(EpisodeSkipped):
        summary = learn([bad], tmp_path / "mem")
    assert summary.failed and _snapshot(tmp_path / "mem") == before
