"""What the OWL file itself knows is learned: annotated
parameters, goalContext, taskSuccess false, and files that are not semrec
CRAM logs refused clearly."""

from __future__ import annotations

import pytest

from memory_builder import LogError, Memory, learn
from memory_builder.designator import Designator
from memory_builder.episodes import EpisodeSource, read_episode
from memory_builder.format_check import check_cram_log
from memory_builder.log_writer import Episode
from memory_builder.mln_design import NO_FAILURE, NO_GOAL_PATTERN, TaskFormula, TasklessFormula
from memory_builder.owl_reader import read_owl
from memory_builder.task_tree import ANNOTATION_KEY, UNNAMED_FAILURE, build_tree, context_pattern, iter_tasks


def _owl_only(ep: Episode, folder) -> EpisodeSource:
    return EpisodeSource(ep.write(folder, bson_file=False, json_file=False), None)


def _pick(seed: int, obj: str, failure: str | None) -> Episode:
    """A REPLACEABLE-FUNCTION-PICK with OBJECT=obj (semrec's annotation), failing or not."""
    ep = Episode(seed=seed)
    pick = ep.begin_task("REPLACEABLE-FUNCTION-PICK", 1.0)
    ep.annotate(pick, "parameter-OBJECT", obj)
    ep.annotate(pick, "CALLPATTERN", "(PICK ?OBJECT)")
    if failure:
        ep.fail(pick, failure, 1.5)
    ep.end_task(pick, 2.0, success=failure is None)
    return ep


def test_annotated_parameters_become_the_tasks_parameters(tmp_path):
    sources = [
        _owl_only(_pick(0, "cheese", None), tmp_path / "a"),
        _owl_only(_pick(1, "cheese", "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"), tmp_path / "b"),
    ]
    results = [read_episode(s) for s in sources]
    assert [r.record.unresolved for r in results] == [0, 0]  # parameterAnnotation links are not looked up
    pair = TasklessFormula(("object.CALLPATTERN", "(PICK ?OBJECT)"), ("object.OBJECT", "cheese"))
    assert set(results[0].counts.task) == {
        TaskFormula("REPLACEABLE-FUNCTION-PICK", NO_FAILURE, NO_GOAL_PATTERN, ANNOTATION_KEY, pair)
    }
    assert set(results[1].counts.task) == {
        TaskFormula(
            "REPLACEABLE-FUNCTION-PICK", "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND", NO_GOAL_PATTERN, ANNOTATION_KEY, pair
        )
    }
    assert set(results[0].counts.taskless) == {pair}


def test_annotations_of_dropped_contexts_move_to_the_kept_ancestor(tmp_path):
    """As in the real spoon runs: the annotations sit on a WITH-FAILURE-HANDLING
    inside the goal they describe; the goal learns them, with its failure."""
    ep = Episode(seed=3)
    outer = ep.begin_task("WITH-FAILURE-HANDLING", 0.5)
    goal = ep.begin_task("GOAL-ACHIEVE", 1.0, parent=outer, goal_pattern=[["OBJECT-PUT", "?OBJ", "?LOC"]])
    designators = ep.begin_task("WITH-DESIGNATORS", 1.1, parent=goal)
    handler = ep.begin_task("WITH-FAILURE-HANDLING", 1.2, parent=designators)
    ep.annotate(handler, "OBJECT-TYPE", "SPOON")
    ep.annotate(handler, "DISTANCE-2D", "0.736184")
    put = ep.begin_task("GOAL-PERFORM", 1.3, parent=handler)
    ep.fail(put, "CRAM-PLAN-FAILURES:MANIPULATION-FAILURE", 1.4)
    ep.catch(outer, put)
    path = ep.write(tmp_path / "ep", bson_file=False, json_file=False)
    annotated = [t for t in read_owl(path).tasks.values() if t.annotations]
    assert [t.annotations for t in annotated] == [[("DISTANCE-2D", "0.736184"), ("OBJECT-TYPE", "SPOON")]]
    result = read_episode(EpisodeSource(path, None))
    achieve = {f for f in result.counts.task if f.name == "ACHIEVE"}
    pair = TasklessFormula(("object.DISTANCE-2D", "0.736"), ("object.OBJECT-TYPE", "SPOON"))
    assert achieve == {
        TaskFormula("ACHIEVE", "CRAM-PLAN-FAILURES:MANIPULATION-FAILURE", "OBJECT-PUT ?OBJ ?LOC", ANNOTATION_KEY, pair)
    }


def test_book_keeping_annotations_are_not_parameters(tmp_path):
    ep = Episode(seed=4)
    task = ep.begin_task("TAG", 1.0)
    ep.annotate(task, "TAGNAME", "MAIN-TASK")
    ep.end_task(task, 2.0)
    log = read_owl(ep.write(tmp_path / "ep", bson_file=False, json_file=False))
    (raw,) = log.tasks.values()
    assert raw.annotations == [("TAGNAME", "MAIN-TASK")]  # _time_created is listed but left out
    # a literal whose name nobody lists is not a parameter either
    text = (
        (tmp_path / "ep" / "log.owl")
        .read_text()
        .replace("<knowrob:TAGNAME>", "<knowrob:NOTE>unlisted</knowrob:NOTE><knowrob:TAGNAME>")
    )
    (tmp_path / "ep" / "log.owl").write_text(text)
    (raw,) = read_owl(tmp_path / "ep" / "log.owl").tasks.values()
    assert raw.annotations == [("TAGNAME", "MAIN-TASK")]


def test_goal_context_is_the_fallback_goal_pattern():
    assert context_pattern("(OBJECT-IN-HAND ?OBJ)") == "OBJECT-IN-HAND ?OBJ"
    assert context_pattern("  (LOC  ROBOT\n ?LOC) ") == "LOC ROBOT ?LOC"
    assert context_pattern("(ARMS-PARKED)") == "ARMS-PARKED"
    assert context_pattern("()") is None and context_pattern(None) is None


def test_a_task_that_says_it_failed_is_never_a_success(tmp_path):
    ep = Episode(seed=5)
    root = ep.begin_task("REPLACEABLE-FUNCTION-DEMO", 1.0)
    perceive = ep.begin_task("UIMA-PERCEIVE", 1.1, parent=root)
    ep.end_task(perceive, 1.2, success=False)  # no failure individual
    retry = ep.begin_task("GOAL-PERCEIVE-OBJECT", 1.3, parent=root)
    ep.fail(retry, "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND", 1.4)  # nobody catches it (first retry)
    ep.end_task(retry, 1.5)
    ep.end_task(root, 2.0)
    path = ep.write(tmp_path / "ep", bson_file=False, json_file=False)
    tasks = {t.context: t for t in iter_tasks(build_tree(read_owl(path)))}
    assert tasks["UIMA-PERCEIVE"].failure == UNNAMED_FAILURE
    assert tasks["GOAL-PERCEIVE-OBJECT"].failure == "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"
    assert tasks["REPLACEABLE-FUNCTION-DEMO"].failure is None


def test_an_episode_with_no_task_left_is_reported(tmp_path):
    ep = Episode(seed=6)
    handler = ep.begin_task("WITH-FAILURE-HANDLING", 1.0)
    ep.end_task(ep.begin_task("GOAL-PERFORM", 1.1, parent=handler), 1.2)
    ep.end_task(handler, 1.3)
    path = ep.write(tmp_path / "ep")
    with pytest.warns(UserWarning, match="none of its 2 tasks is left"):
        summary = learn([path], tmp_path / "mem")
    assert summary.failed and not summary.learned
    assert Memory.open(tmp_path / "mem").stats()["episodes"] == 0


@pytest.mark.parametrize(
    "contexts, expected",
    [
        (None, "no individual has a knowrob:taskContext"),
        (["TableSetting"] * 3, "cram_cloud_logger"),
        (["Contact-Table-Cup", "Grasp_Spoon_1"], "none of its 2 task contexts is a CRAM context"),
        (["GOAL-ACHIEVE", "Contact-Table-Cup"], None),
    ],
)
def test_look_alike_files_are_refused(tmp_path, contexts, expected):
    ep = Episode(seed=7)
    for i, context in enumerate(contexts or ["GOAL-ACHIEVE"]):
        ep.end_task(ep.begin_task(context, float(i)), i + 0.5)
    path = ep.write(tmp_path / "ep", bson_file=False, json_file=False)
    if contexts is None:
        path.write_text("\n".join(line for line in path.read_text().splitlines() if "taskContext" not in line))
    log = read_owl(path)
    if expected is None:  # one CRAM context is enough
        check_cram_log(log)
        return
    with pytest.raises(LogError, match="not a semrec CRAM log") as info:
        check_cram_log(log)
    assert expected in str(info.value) and str(path) in str(info.value)


def test_annotated_names_must_be_xml_names():
    ep = Episode()
    task = ep.begin_task("TAG", 1.0)
    with pytest.raises(ValueError, match="XML name"):
        ep.annotate(task, "two words", "x")
    assert Designator("object", (("OBJECT", "cheese"),)).flatten() == (("object.OBJECT", "cheese"),)
